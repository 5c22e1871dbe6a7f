//! Name resolution, type checking and desugaring: [`ast::File`] in, [`core::Spec`]s out.
//!
//! Every problem is collected with its span and reported together. Desugaring happens here
//! too because it needs the resolved names: `define`s are expanded at their use, `for`
//! clauses are instantiated, `match`, `in` and `topology` become plain expressions, a
//! `next` inside `infinitely_often` becomes a generated aux variable, and each past or
//! bounded operator (`prev`, `once`, .., `pending_for`) becomes a generated memory variable
//! with an initial and a step guarantee.
//!
//! The type rules: `next` in an assumption may only name env variables; an assumption's
//! `init` may only name env variables; no `init` may use `next`; `next` does not nest;
//! comparisons need operands of one type; `<`, `<=`, `>`, `>=`, `+`, `-` need integers; the
//! arguments of past and bounded operators are booleans without `next`, their sample count a
//! constant in `1..=65536`.
//!
//! The stages, one file each under `check/`:
//!
//! | file | what it does |
//! |---|---|
//! | `check.rs` | a file: pattern instances expanded, constants, machines, connections |
//! | `consts.rs` | `const` declarations evaluated |
//! | `machine.rs` | one machine in passes: attributes, enums and constants, variables, defines, clauses, unused names |
//! | `checker.rs` | the state shared by the stages: declarations so far, scopes, types, expansion limits |
//! | `resolve.rs` | names: variables, constants, variants, bound names, defines expanded at their use, calls |
//! | `types.rs` | expressions checked against the type rules and built; `match`, division, enum hints |
//! | `clauses.rs` | clause blocks: labels, `for`, `invariant`, `topology` |
//! | `lower_past.rs` | past and bounded operators (`held_for`, `once`, ..) lowered to memory variables: latches and counters |
//! | `arrays.rs` | arrays, indexing, aggregates and quantifiers lowered to their elements |
//! | `connect.rs` | `connect` items between machines |

use crate::ast::{self, ClauseBody, MachineItem};
use crate::core::{self, Spec};
use crate::diag::{Diagnostic, Diagnostics, Span};
use std::collections::HashMap;

mod arrays;
mod checker;
mod clauses;
mod connect;
mod consts;
mod lower_past;
mod machine;
mod resolve;
mod types;

use connect::check_connections;
pub use connect::Connection;
use consts::{eval_const_decl, ConstVal};
use machine::check_machine;

/// The result of checking a file: one spec per machine, plus warnings.
#[derive(Clone, Debug)]
pub struct Checked {
    /// The machines, in order.
    pub specs: Vec<Spec>,
    /// The checked `connect` items.
    pub connections: Vec<Connection>,
    /// Warnings (the input was accepted).
    pub warnings: Vec<Diagnostic>,
}

/// Checks a whole file (after expanding its pattern instances).
pub fn check_file(file: &ast::File) -> Result<Checked, Diagnostics> {
    let original = file;
    let expanded;
    let mut pattern_errors = Vec::new();
    let file = if file.machines.iter().any(|m| {
        m.items.iter().any(|it| {
            matches!(it, MachineItem::Assume(cs) | MachineItem::Guarantee(cs)
                if cs.iter().any(clause_uses_pattern))
        })
    }) {
        let mut f = file.clone();
        pattern_errors = crate::pattern::expand(&mut f);
        expanded = f;
        &expanded
    } else {
        file
    };
    let mut diags = pattern_errors;
    let mut globals: HashMap<String, (ConstVal, Span)> = HashMap::new();
    for c in &file.consts {
        let v = eval_const_decl(c, &globals, &mut diags);
        if let Some((_, prev)) = globals.get(&c.name.name) {
            diags.push(
                Diagnostic::error(
                    c.name.span,
                    format!("constant `{}` is defined twice", c.name.name),
                )
                .with_note("first defined here", Some(*prev)),
            );
        } else if let Some(v) = v {
            globals.insert(c.name.name.clone(), (v, c.name.span));
        }
    }
    let mut specs = Vec::new();
    let mut names: HashMap<String, Span> = HashMap::new();
    for (mi, m) in file.machines.iter().enumerate() {
        if let Some(prev) = names.insert(m.name.name.clone(), m.name.span) {
            diags.push(
                Diagnostic::error(
                    m.name.span,
                    format!("machine `{}` is defined twice", m.name.name),
                )
                .with_note("first defined here", Some(prev)),
            );
        }
        if let Some(mut s) = check_machine(m, &globals, &mut diags) {
            // The machine as written, for printing (`print::to_gr1`).
            let checked_size = (s.vars.len(), s.clauses.len());
            s.source = original.machines.get(mi).map(|m| {
                std::rc::Rc::new(core::Source {
                    consts: original.consts.clone(),
                    patterns: original.patterns.clone(),
                    machine: m.clone(),
                    checked_size,
                })
            });
            specs.push(s);
        }
    }
    let connections = check_connections(file, &specs, &mut diags);
    if diags.iter().any(|d| d.is_error()) {
        // Errors first, then warnings, each in source order.
        diags.sort_by_key(|d| (!d.is_error(), d.span.line, d.span.col));
        Err(Diagnostics(diags))
    } else {
        Ok(Checked {
            specs,
            connections,
            warnings: diags,
        })
    }
}

fn clause_uses_pattern(c: &ast::Clause) -> bool {
    match &c.body {
        ClauseBody::Use { .. } => true,
        ClauseBody::For { body, .. } => body.iter().any(clause_uses_pattern),
        _ => false,
    }
}

/// Parses and checks `.gr1` text.
pub fn check_str(text: &str) -> Result<Checked, Diagnostics> {
    check_file(&crate::parse::parse_str(text)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::InitSemantics;

    fn errors(text: &str) -> String {
        check_str(text).unwrap_err().to_string()
    }

    fn labels(text: &str) -> Vec<String> {
        check_str(text).unwrap().specs[0]
            .clauses
            .iter()
            .filter_map(|c| c.label.clone())
            .collect()
    }

    #[test]
    fn for_labels_use_values_and_outer_labels() {
        let l = labels(
            "const N: u32 = 2;
             machine M { sys { x: 0..=3 }
               guarantee {
                 reach: for k in [N, 1 + 2] { infinitely_often x == k; }
                 for k in [0] { own: infinitely_often x == k; }
               } }",
        );
        assert_eq!(l, vec!["reach[2]", "reach[3]", "own[0]"]);
    }

    #[test]
    fn duplicate_labels_are_errors() {
        let e = errors("machine M { sys { a: bool } guarantee { d: always a; d: always !a; } }");
        assert!(e.contains("label `d` is used twice"), "{e}");
        let e = errors(
            "machine M { sys { a: bool } guarantee { for k in [true, true] { d: always a == k; } } }",
        );
        assert!(e.contains("label `d[true]` is used twice"), "{e}");
    }

    #[test]
    fn unused_defines_are_checked() {
        let e = errors("machine M { sys { a: bool } define junk = zzz; guarantee { always a; } }");
        assert!(e.contains("unknown name `zzz`"), "{e}");
        let e = errors(
            "machine M { sys { a: bool } define f(x: bool) = x + 1; guarantee { always a; } }",
        );
        assert!(e.contains("`+` needs integers"), "{e}");
    }

    #[test]
    fn init_sugar_reads_the_variable_and_errors_hide_unused_warnings() {
        let c = check_str(
            "machine M { env { a: bool = false } sys { b: bool } guarantee { always b; } }",
        )
        .unwrap();
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
        let e = check_str(
            "machine M { env { a: bool } sys { b: bool } guarantee { always nope(a); } }",
        )
        .unwrap_err();
        assert!(e.0.iter().all(|d| d.is_error()), "{e}");
    }

    #[test]
    fn docs_before_clauses_inner_docs_and_pub_const_parse() {
        check_str(
            "//! A file doc.
             pub const N: u8 = 3;
             machine M { sys { x: 0..=N } guarantee { /// Goal.
               g: infinitely_often x == N; } }",
        )
        .unwrap();
    }

    #[test]
    fn constant_types_are_checked() {
        assert!(errors("const A: u8 = 300; machine M { sys { a: bool } }")
            .contains("does not fit its type `u8`"));
        assert!(errors("const A: foo = 1; machine M { sys { a: bool } }")
            .contains("unknown constant type `foo`"));
    }

    #[test]
    fn match_patterns() {
        check_str(
            "machine M { env { a: bool, b: bool } sys { x: -1..=1 }
               guarantee { always next(x) == match a & b { true => -1, false => 1 };
                           always match x { -1 => a, _ => b }; } }",
        )
        .unwrap();
        let e = errors("machine M { sys { n: 0..=1, b: bool } guarantee { always b == match n { 5 => true, _ => false }; } }");
        assert!(e.contains("pattern 5 is out of the range 0..=1"), "{e}");
    }

    #[test]
    fn shadowing_is_an_error() {
        let e = errors("const N: u32 = 1; machine M { const N: u32 = 2; sys { a: bool } }");
        assert!(e.contains("shadows a file-level constant"), "{e}");
        let e = errors("machine M { enum E { a, b } env { a: bool } sys { e: E } }");
        assert!(e.contains("has the name of a variant of enum `E`"), "{e}");
    }

    #[test]
    fn deep_nesting_is_an_error() {
        // As in the CLI and in rustc, with a stack of some megabytes (a test thread has 2).
        std::thread::Builder::new()
            .stack_size(16 << 20)
            .spawn(|| {
                for deep in [
                    "!".repeat(300) + "a",
                    "(".repeat(300) + "a" + &")".repeat(300),
                ] {
                    let e = errors(&format!(
                        "machine M {{ sys {{ a: bool }} guarantee {{ always {deep}; }} }}"
                    ));
                    assert!(
                        e.contains("expression nested too deeply (more than 256 levels)"),
                        "{e}"
                    );
                }
                let ok = format!(
                    "machine M {{ sys {{ a: bool }} guarantee {{ always {}a; }} }}",
                    "!".repeat(200)
                );
                check_str(&ok).unwrap();
            })
            .unwrap()
            .join()
            .unwrap();
    }

    #[test]
    fn zero_parameter_define_needs_parentheses() {
        let e = errors("machine M { sys { a: bool } define f() = a; guarantee { always f; } }");
        assert!(e.contains("write `f()`"), "{e}");
    }

    #[test]
    fn primes_get_a_hint() {
        let e = check_str("machine M { sys { a: bool } guarantee { always a' ; } }").unwrap_err();
        let text = e.0.iter().map(|d| format!("{d:?}")).collect::<String>();
        assert!(text.contains("write `next(x)`"), "{text}");
    }

    #[test]
    fn attributes_are_kept() {
        let s = check_str(
            "#[gr1(expect = \"unrealizable\", export = \"slugs\", strategy = \"symbolic\", init = \"all\", node_limit = 1000)]
             machine M { sys { a: bool } }",
        )
        .unwrap()
        .specs
        .remove(0);
        assert_eq!(s.attrs.expect_realizable, Some(false));
        assert_eq!(s.attrs.export, vec!["slugs"]);
        assert_eq!(s.attrs.strategy.as_deref(), Some("symbolic"));
        assert_eq!(s.init, InitSemantics::All);
        assert_eq!(s.node_limit, Some(1000));
        let e = errors("#[gr1(colour = \"red\")] machine M { sys { a: bool } }");
        assert!(e.contains("unknown `gr1` attribute `colour`"), "{e}");
    }
}
