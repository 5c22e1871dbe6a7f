//! Hostile input to the front ends: the shapes that fuzzing (`fuzz/`, `docs/RELIABILITY.md`)
//! and its follow-up probes found to crash or hang, each now a spanned error. Every input
//! must end in `Ok` or `Err` with a message, never a panic, a hang or a stack overflow.
//!
//! Everything runs on a thread with an 8 MiB stack, the size of rustc's main thread, where
//! the `gr1!` macro runs (the CLI has a 512 MiB stack, so it is not the tight case). An
//! accepted spec also goes through the later stages that recurse over expressions: the
//! `.gr1` printer and a re-check, the slugs exporter, and encoding and solving under a small
//! node budget.

use uas_spec::{check, core::Spec, print, slugs};

/// Runs `f` on a thread with rustc's stack size; diagnostics come back rendered.
fn on_rustc_stack(f: impl FnOnce() -> Result<(), String> + Send + 'static) -> Result<(), String> {
    std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(f)
        .unwrap()
        .join()
        .expect("the front end panicked")
}

/// The later stages on an accepted spec.
fn downstream(spec: &mut Spec) -> Result<(), String> {
    let printed = print::to_gr1(spec);
    // Known limit (docs/RELIABILITY.md): a spec whose expansion nests deeper than the
    // parser's 256 levels prints as text the parser refuses.
    if let Err(e) = check::check_str(&printed) {
        let e = e.to_string();
        if !e.contains("nested too deeply (more than 256 levels)") {
            return Err(format!("the printed spec does not check: {e}"));
        }
    }
    let _ = slugs::export(spec);
    spec.node_limit = Some(20_000);
    let _ = uas_spec::solve_spec(spec);
    Ok(())
}

/// `.gr1` text through the parser, the checker and (if accepted) the later stages.
fn gr1(src: String) -> Result<(), String> {
    on_rustc_stack(move || {
        let checked = check::check_str(&src).map_err(|e| e.to_string())?;
        for mut spec in checked.specs {
            downstream(&mut spec)?;
        }
        Ok(())
    })
}

/// structuredslugs text through the importer, the checker and the later stages.
fn slugs(src: String) -> Result<(), String> {
    on_rustc_stack(move || {
        let file = slugs::import(&src, "S").map_err(|e| e.to_string())?;
        let checked = check::check_file(&file).map_err(|e| e.to_string())?;
        for mut spec in checked.specs {
            downstream(&mut spec)?;
        }
        Ok(())
    })
}

fn machine(items: &str) -> String {
    format!("machine M {{ env {{ a: bool }} sys {{ b: bool }} {items} }}")
}

fn assert_err(r: Result<(), String>, at: &str, msg: &str) {
    match r {
        Ok(()) => panic!("accepted; expected `{at}: error: {msg}..`"),
        Err(e) => assert!(
            e.lines().any(|l| l.starts_with(at) && l.contains(msg)),
            "expected `{at}: error: {msg}..`, got:\n{e}"
        ),
    }
}

/// `a -> a -> ..` is right-associative, so each `->` nests a level: the parser recursed once
/// per `->` without counting, and overflowed the stack (100 000 terms).
#[test]
fn long_implication_chain_is_an_error() {
    let chain = vec!["a"; 100_000].join(" -> ");
    let src = machine(&format!("guarantee {{ always b | ({chain}); }}"));
    // The 257th operand, after 256 `->` in the parentheses (one level), is too deep.
    let col = 1
        + "machine M { env { a: bool } sys { b: bool } guarantee { always b | (".len()
        + 255 * "a -> ".len();
    assert_err(
        gr1(src),
        &format!("1:{col}"),
        "expression nested too deeply (more than 256 levels)",
    );
    // Up to the limit it is accepted, and the later stages cope.
    let chain = vec!["a"; 250].join(" -> ");
    gr1(machine(&format!("guarantee {{ always b | ({chain}); }}"))).unwrap();
}

/// A chain of defines, each shallow, expands to one deep tree: the checker (and every stage
/// after it) recursed once per level and overflowed the stack (20 000 defines).
#[test]
fn long_define_chain_is_an_error() {
    let mut items = String::from("define d0 = a;\n");
    for i in 1..20_000 {
        items += &format!("define d{i} = !d{};\n", i - 1);
    }
    items += "guarantee { always b <-> d19999; }";
    assert_err(
        gr1(machine(&items)),
        "",
        "expression nested too deeply once defines are expanded (more than 2048 levels) (in define `d19999` and ",
    );
    // A long chain within the limit is accepted and goes through every stage.
    let mut items = String::from("define d0 = a;\n");
    for i in 1..900 {
        items += &format!("define d{i} = !d{};\n", i - 1);
    }
    items += "guarantee { always b <-> d899; }";
    gr1(machine(&items)).unwrap();
}

/// Arguments are copied into the body: `f(f(..f(a)..))` with a deep body `!!..!x` nests
/// body depth times call depth without the checker itself recursing that deep.
#[test]
fn deep_define_arguments_are_an_error() {
    let body = format!("{}x", "!".repeat(200));
    let call = format!("{}a{}", "f(".repeat(200), ")".repeat(200));
    let src = machine(&format!(
        "define f(x: bool) = {body}; guarantee {{ always b <-> {call}; }}"
    ));
    assert_err(
        gr1(src),
        "1:",
        "expression nested too deeply once defines are expanded",
    );
}

/// A define used twice in the next one doubles at each step: 2^40 nodes, which the checker
/// tried to build (a hang, then out of memory).
#[test]
fn exponential_define_expansion_is_an_error_not_a_hang() {
    let mut items = String::from("define d0 = a;\n");
    for i in 1..40 {
        items += &format!("define d{i} = d{} ^ d{};\n", i - 1, i - 1);
    }
    items += "guarantee { always b <-> d39; }";
    assert_err(
        gr1(machine(&items)),
        "",
        "the machine is too large once defines and loops are expanded (more than 4194304 expression nodes)",
    );
    // The same through a parameter used twice.
    let call = format!("{}a{}", "f(".repeat(40), ")".repeat(40));
    let src = machine(&format!(
        "define f(x: bool) = x & !x; guarantee {{ always b | {call}; }}"
    ));
    assert_err(
        gr1(src),
        "",
        "the machine is too large once defines and loops are expanded",
    );
}

/// Nested `for` loops multiply: 1000^3 clauses.
#[test]
fn exponential_for_expansion_is_an_error_not_a_hang() {
    let vals = (0..1000)
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let src = machine(&format!(
        "guarantee {{ for i in [{vals}] {{ for j in [{vals}] {{ for k in [{vals}] {{ always b | a; }} }} }} }}"
    ));
    assert_err(
        gr1(src),
        "1:",
        "the machine is too large once defines and loops are expanded",
    );
}

/// A `match` becomes an if-then-else chain, one level per arm.
#[test]
fn match_with_too_many_arms_is_an_error() {
    let arms: String = (0..20_000).map(|i| format!("{i} => a, ")).collect();
    let src = format!(
        "machine M {{ env {{ a: bool, n: 0..=65535 }} sys {{ b: bool }} \
         guarantee {{ always b <-> match n {{ {arms} _ => a }}; }} }}"
    );
    assert_err(
        gr1(src),
        "1:",
        "expression nested too deeply once defines are expanded",
    );
    // 300 arms are fine, through every stage.
    let arms: String = (0..300).map(|i| format!("{i} => a, ")).collect();
    gr1(format!(
        "machine M {{ env {{ a: bool, n: 0..=511 }} sys {{ b: bool }} \
         guarantee {{ always b <-> match n {{ {arms} _ => !a }}; }} }}"
    ))
    .unwrap();
}

/// Deeply nested `for` loops are fine (each level is one loop over one value).
#[test]
fn deeply_nested_for_loops_are_accepted() {
    let n = 3000;
    let open: String = (0..n).map(|i| format!("for i{i} in [0] {{ ")).collect();
    let body = format!("{open}always b | a;{}", " }".repeat(n));
    gr1(machine(&format!("guarantee {{ {body} }}"))).unwrap();
}

/// structuredslugs: the prefix ("Polish") reader built its tree on a stack without a depth
/// limit (`| a | a .. a`, 100 000 operators), and the checker overflowed on it.
#[test]
fn deep_slugs_prefix_formula_is_an_error() {
    let pre = "| a ".repeat(100_000);
    assert_err(
        slugs(format!("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n{pre}b'\n")),
        "6:",
        "formula nested too deeply (more than 256 levels)",
    );
    let pre = "& a ".repeat(200);
    slugs(format!("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n{pre}b'\n")).unwrap();
}

/// The infix reader already had its limit; keep it.
#[test]
fn deep_slugs_infix_formulas_are_errors() {
    let chain = vec!["a"; 100_000].join(" -> ");
    assert_err(
        slugs(format!("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n{chain}\n")),
        "6:",
        "formula nested too deeply (more than 256 levels)",
    );
    let pre = "! ".repeat(100_000);
    assert_err(
        slugs(format!("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n{pre}a\n")),
        "6:",
        "formula nested too deeply (more than 256 levels)",
    );
}
