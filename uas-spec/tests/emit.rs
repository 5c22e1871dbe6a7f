//! The code generator of `gr1!`: expansion snapshots (prettyplease-formatted, with insta), the
//! symbolic table against the engine (through the runtime's evaluator, `uas-table`), and the
//! cache.

use proc_macro2::TokenStream;
use std::str::FromStr;
use uas_spec::core::{ClauseKind, Owner, Spec};
use uas_spec::emit::TableModel;
use uas_spec::encode::Game;
use uas_spec::expand::{self, CacheUse, ExpandOptions};
use uas_spec::strategy::Symbolic;
use uas_table::Table;

fn pretty(tokens: TokenStream) -> String {
    let file: syn::File = syn::parse2(tokens).expect("the expansion is valid Rust");
    prettyplease::unparse(&file)
}

fn expand_text(src: &str) -> String {
    let opts = ExpandOptions::default();
    let e = expand::expand_with(TokenStream::from_str(src).unwrap(), &opts);
    pretty(e.tokens)
}

#[test]
fn snapshot_explicit_machine() {
    insta::assert_snapshot!(expand_text(
        r#"
        /// Copies its input.
        pub machine Echo {
            enum Mode { Idle, Busy }
            env { a: bool, level: 0..=2 }
            sys { b: bool, mode: Mode }
            assume { calm: always next(level) <= level + 1; }
            guarantee {
                always next(b) <-> next(a);
                always next(mode) == Mode::Busy <-> next(level) == 2;
            }
        }
        "#
    ));
}

#[test]
fn snapshot_symbolic_machine() {
    insta::assert_snapshot!(expand_text(
        r#"
        #[gr1(strategy = "symbolic")]
        machine Toggle {
            env { go: bool }
            sys { on: -1..=1 }
            assume { init !go; slow: always go -> !next(go); }
            guarantee {
                init on == -1;
                always go -> next(on) != on;
                up: infinitely_often on == 1;
            }
        }
        "#
    ));
}

#[test]
fn snapshot_stub_after_an_error() {
    insta::assert_snapshot!(expand_text(
        r#"
        machine Broken {
            enum Zone { Home, Field }
            env { a: bool, n: 0..=4 }
            sys { zone: Zone }
            guarantee { always next(zone) == Home <-> c; }
        }
        "#
    ));
}

#[test]
fn snapshot_expected_unrealizable() {
    insta::assert_snapshot!(expand_text(
        r#"
        #[gr1(expect = "unrealizable", export = "gr1")]
        machine Conflict {
            env { a: bool }
            sys { b: bool }
            guarantee { on: always next(b); off: always a -> !next(b); }
        }
        "#
    ));
}

#[test]
fn snapshot_array_machine() {
    // Array variables become array fields; the tables read and write them element by element.
    insta::assert_snapshot!(expand_text(
        r#"
        #[gr1(export = "gr1")]
        machine Arbiter {
            env { req: [bool; 2] }
            sys { grant: [bool; 2], level: [0..=2; 2] }
            guarantee {
                always forall i in 0..=1 { next(grant[i]) -> next(req[i]) };
                always count(next(grant)) <= 1;
                always forall i in 0..=1 { next(level[i]) == ite(next(grant[i]), 2, 0) };
            }
        }
        "#
    ));
}

#[test]
fn snapshot_symbolic_array_machine() {
    insta::assert_snapshot!(expand_text(
        r#"
        #[gr1(strategy = "symbolic")]
        machine Grid {
            enum Cell { Free, Busy }
            env { load: [[bool; 2]; 2], pick: 0..=1 }
            sys { cells: [Cell; 2] }
            assume { always !all(next(load[1])); }
            guarantee {
                always forall r in 0..=1 { next(cells[r]) == Cell::Busy <-> any(next(load[r])) };
                always next(load[pick][0]) -> next(cells[pick]) == Cell::Busy;
            }
        }
        "#
    ));
}

#[test]
fn a_stub_after_an_error_keeps_its_array_fields() {
    let text = expand_text(
        r#"
        const N: u32 = 3;
        machine Broken {
            enum Zone { Home, Field }
            env { req: [bool; N], grid: [[0..=3; 2]; N - 1] }
            sys { zones: [Zone; 2], bad: [bool; M] }
            guarantee { always zones[0] == Home <-> c; }
        }
        "#,
    );
    assert!(text.contains("compile_error"), "{text}");
    assert!(text.contains("pub req: [bool; 3],"), "{text}");
    assert!(
        text.contains("pub grid: [[::uas_runtime::Bounded<0, 3>; 2]; 2],"),
        "{text}"
    );
    assert!(text.contains("pub zones: [Zone; 2],"), "{text}");
    // An array whose length is unknown is a unit field, so the user's code sees the name.
    assert!(text.contains("pub bad: (),"), "{text}");
}

fn actuator() -> Spec {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/specs/example1_actuator.gr1"
    ))
    .unwrap();
    uas_spec::check::check_str(&text).unwrap().specs.remove(0)
}

/// Plays the runtime evaluator on the emitter's table of the Example 1 actuator against random
/// inputs: every move must satisfy every guarantee (by the reference semantics `Expr::eval`),
/// stay in the engine's winning region, and the goal counter must cycle.
#[test]
fn symbolic_table_agrees_with_the_engine() {
    let spec = actuator();
    let (game, sol) = uas_spec::solve_spec(&spec).unwrap();
    let sym = Symbolic::new(&game, &sol, spec.init).unwrap();
    let model = TableModel::build(&spec, &sym).unwrap();
    model.with_table(|table| play(&spec, &game, &sym, table));
}

fn play(spec: &Spec, game: &Game, sym: &Symbolic<'_>, table: &Table<'_>) {
    let n = spec.vars.len();
    let env: Vec<usize> = spec.vars_of(Owner::Env).map(|(v, _)| v).collect();
    let vals = |codes: &[u32]| -> Vec<i64> { codes.iter().map(|c| *c as i64).collect() };
    let in_winning = |codes: &[u32]| {
        let a: Vec<_> = (0..n)
            .flat_map(|v| game.encode_value(v, false, codes[v] as i64 + game.offsets[v]))
            .collect();
        sym.winning.restrict(&a).is_true()
    };
    // Every variable of the actuator starts at 0, so codes are values.
    assert!(game.offsets.iter().all(|o| *o == 0));
    let mut codes = vec![0u32; n];
    assert!(table.initial(&mut codes));
    let init_ok = spec
        .clauses_of(ClauseKind::SysInit)
        .all(|(_, c)| c.expr.holds(&vals(&codes), &vals(&codes)));
    assert!(init_ok && in_winning(&codes));
    let mut goal = 0;
    let mut advanced = vec![0usize; table.goals.len()];
    let mut seed = 0x5eed_u64;
    for _ in 0..5000 {
        let mut next = codes.clone();
        for &v in &env {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            next[v] = (seed >> 20) as u32 & 1;
        }
        // Keep the attack alarm off most of the time so the patrol matters.
        next[env[2]] &= (seed >> 40).is_multiple_of(50) as u32;
        let g = table.step(&codes, goal, &mut next).expect("a move");
        for (_, c) in spec.clauses_of(ClauseKind::SysSafety) {
            assert!(
                c.expr.holds(&vals(&codes), &vals(&next)),
                "{} broken",
                c.display_name()
            );
        }
        assert!(in_winning(&next));
        if g != goal {
            advanced[goal] += 1;
        }
        goal = g;
        codes = next;
        if codes[env[2]] == 1 {
            // The alarm latches RTL; start again to keep patrolling.
            codes = vec![0; n];
            assert!(table.initial(&mut codes));
            goal = 0;
        }
    }
    assert!(
        advanced.iter().all(|a| *a > 10),
        "goals advanced {advanced:?}"
    );
}

#[test]
fn cache_hits_skip_synthesis() {
    let dir = std::env::temp_dir().join(format!("uas-spec-cache-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let src = "machine CacheMe { env { a: bool } sys { b: bool } guarantee { always next(b) <-> next(a); } }";
    let disk = ExpandOptions::default().with_cache_dir(Some(dir.clone()));
    let run = |o: &ExpandOptions| expand::expand_with(TokenStream::from_str(src).unwrap(), o);
    let first = run(&disk);
    assert_eq!(first.cache, CacheUse::Synthesized);
    let second = run(&disk);
    assert_eq!(second.cache, CacheUse::Disk);
    assert_eq!(first.tokens.to_string(), second.tokens.to_string());
    let memo = ExpandOptions::default().with_memo(true);
    assert_eq!(run(&memo).cache, CacheUse::Synthesized);
    assert_eq!(run(&memo).cache, CacheUse::Memo);
    // Without caches every expansion synthesizes.
    assert_eq!(run(&ExpandOptions::default()).cache, CacheUse::Synthesized);
    // Errors are never cached.
    let bad = "machine Bad { env { a: bool } sys { b: bool } guarantee { always c; } }";
    let e = expand::expand_with(TokenStream::from_str(bad).unwrap(), &disk);
    assert_eq!(e.cache, CacheUse::Failed);
    assert!(e.tokens.to_string().contains("compile_error"));
    let files = std::fs::read_dir(&dir).unwrap().count();
    assert_eq!(files, 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn file_form_errors_point_into_the_file() {
    let opts = ExpandOptions::default().with_manifest_dir(Some(env!("CARGO_MANIFEST_DIR").into()));
    let input = r#"file = "../examples/specs/example1_actuator_paper.gr1""#;
    let e = expand::expand_with(TokenStream::from_str(input).unwrap(), &opts);
    assert_eq!(e.cache, CacheUse::Failed);
    let text = e.tokens.to_string();
    assert!(text.contains("include_str"), "{text}");
    assert!(
        text.contains("specification `ActuatorPaper` is unrealizable: these 4 guarantees conflict"),
        "{text}"
    );
    assert!(
        text.contains("\"../examples/specs/example1_actuator_paper.gr1:16:9: error: `r1`"),
        "{text}"
    );
    // The stub keeps the user's code compiling.
    assert!(text.contains("pub struct Inputs"), "{text}");
    let ok = r#"file = "../examples/specs/example1_actuator.gr1""#;
    let e = expand::expand_with(TokenStream::from_str(ok).unwrap(), &opts);
    assert_eq!(e.cache, CacheUse::Synthesized);
    pretty(e.tokens);
}

#[test]
fn time_limit_stops_synthesis_with_a_clear_error() {
    // GenBuf 16 takes about a second; a 1 ms budget stops it.
    let text = uas_families::genbuf_gr1(16);
    let with_limit = text.replacen("machine ", "#[gr1(time_limit = \"1ms\")]\nmachine ", 1);
    let out = expand_text(&with_limit);
    assert!(
        out.contains("synthesis took longer than the time limit of 1 ms"),
        "{}",
        &out[..out.len().min(2000)]
    );
    // A generous limit changes nothing.
    let small = "#[gr1(time_limit = 60)] machine M { env { x: bool } sys { y: bool } \
                 guarantee { always next(y) <-> next(x); } }";
    assert!(!expand_text(small).contains("compile_error"));
    // Bad values are spanned errors.
    let bad = "#[gr1(time_limit = \"soon\")] machine M { env { x: bool } sys { y: bool } }";
    assert!(expand_text(bad).contains("cannot read `soon` as a time limit"));
}

#[test]
fn attribute_value_errors() {
    let zero = "#[gr1(time_limit = 0)] machine M { env { x: bool } sys { y: bool } }";
    assert!(expand_text(zero).contains("`time_limit` must be positive"));
    let twice =
        "machine M { env { #[sense(|t| t.armed)] #[sense(|t| t.armed)] x: bool } sys { y: bool } }";
    assert!(expand_text(twice).contains("`#[sense(..)]` is given twice"));
}

/// The span of the `k`-th gr1 warning of an expansion: its `__gr1_warning_k` name, as
/// (line, column) of its start.
fn warning_place(tokens: &TokenStream, k: usize) -> Option<(usize, usize)> {
    let name = format!("__gr1_warning_{k}");
    expand::input_tokens(tokens).iter().find_map(|t| match t {
        proc_macro2::TokenTree::Ident(i) if *i == name => {
            let s = i.span().start();
            Some((s.line, s.column))
        }
        _ => None,
    })
}

/// Where the first token `word` of `input` starts.
fn token_place(input: &TokenStream, word: &str) -> (usize, usize) {
    let t = expand::input_tokens(input)
        .into_iter()
        .find(|t| matches!(t, proc_macro2::TokenTree::Ident(i) if *i == word))
        .unwrap_or_else(|| panic!("no `{word}` in the input"));
    let s = t.span().start();
    (s.line, s.column)
}

#[test]
fn a_cache_hit_puts_the_warnings_where_a_miss_does() {
    // A degenerate controller (never grants) and a vacuous win, whose warning has a note
    // with a line; the second input is the same tokens further down and indented, as the
    // same `gr1!` call moved in the user's file (the cache key is the token text).
    let spec = "machine Idle { env { req: bool } sys { grant: bool } \
        guarantee { only_on_request: always next(grant) -> next(req); } } \
        machine Vacuous { env { req: bool } sys { grant: bool } \
        assume { silent: always !next(req); asking: infinitely_often req; } \
        guarantee { always next(grant) <-> next(req); } }";
    let moved = format!(
        "\n\n\n        {}",
        spec.replace("} machine", "}\n\n    machine")
    );
    let dir = std::env::temp_dir().join(format!("uas-spec-cache-spans-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let disk = ExpandOptions::default().with_cache_dir(Some(dir.clone()));
    let memo = ExpandOptions::default().with_memo(true);
    let first_in = TokenStream::from_str(spec).unwrap();
    let first = expand::expand_with(first_in.clone(), &disk);
    assert_eq!(first.cache, CacheUse::Synthesized);
    assert_eq!(
        warning_place(&first.tokens, 0),
        Some(token_place(&first_in, "grant")),
        "a miss points at the output that never changes"
    );
    for (opts, want) in [
        (&disk, CacheUse::Disk),
        (&memo, CacheUse::Synthesized),
        (&memo, CacheUse::Memo),
    ] {
        let input = TokenStream::from_str(&moved).unwrap();
        let hit = expand::expand_with(input.clone(), opts);
        assert_eq!(hit.cache, want);
        assert_ne!(
            token_place(&input, "grant"),
            token_place(&first_in, "grant")
        );
        assert_eq!(
            warning_place(&hit.tokens, 0),
            Some(token_place(&input, "grant")),
            "{want:?}: the warning points at this input's `grant`"
        );
        assert_eq!(
            warning_place(&hit.tokens, 1),
            Some(token_place(&input, "silent")),
            "{want:?}: the vacuous-win warning points at this input's `silent`"
        );
        // The note's line is this input's line of `asking`.
        let (line, col) = token_place(&input, "asking");
        let text = hit.tokens.to_string();
        assert!(
            text.contains(&format!("`asking` is involved (line {line}:{})", col + 1)),
            "{want:?}: {text}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
