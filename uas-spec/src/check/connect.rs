//! Connections between machines: the `connect` items of a file, checked against the checked
//! machines.

use crate::ast::{self, Ident};
use crate::core::{Domain, Owner, Spec};
use crate::diag::{Diagnostic, Span};
use std::collections::HashMap;

/// A checked `connect`: the output `from_var` of machine `from` feeds the input `to_var` of
/// machine `to` (indices into [`Checked::specs`](super::Checked::specs) and their [`Spec::vars`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Connection {
    /// The writing machine.
    pub from: usize,
    /// Its `sys` variable.
    pub from_var: usize,
    /// The reading machine.
    pub to: usize,
    /// Its `env` variable.
    pub to_var: usize,
}

/// Checks the `connect` items against the checked machines: both ends exist, the source is an
/// output (a `sys` variable, not `aux`) and the target an input (`env`), of the same type
/// (same range, or enums with the same variants in the same order).
pub(super) fn check_connections(
    file: &ast::File,
    specs: &[Spec],
    diags: &mut Vec<Diagnostic>,
) -> Vec<Connection> {
    let mut out = Vec::new();
    let mut fed: HashMap<(usize, usize), Span> = HashMap::new();
    for c in &file.connections {
        let end = |(m, v): &(Ident, Ident), owner: Owner, diags: &mut Vec<Diagnostic>| {
            let Some(mi) = specs.iter().position(|s| s.name == m.name) else {
                // A machine with errors of its own is not checked further.
                if !file.machines.iter().any(|x| x.name.name == m.name) {
                    diags.push(Diagnostic::error(
                        m.span,
                        format!("no machine named `{}`", m.name),
                    ));
                }
                return None;
            };
            let spec = &specs[mi];
            let Some(vi) = spec.vars.iter().position(|x| x.name == v.name) else {
                let msg = if spec.arrays.iter().any(|a| a.name == v.name) {
                    format!(
                        "`{}.{}` is an array; `connect` wires single variables",
                        m.name, v.name
                    )
                } else {
                    format!("machine `{}` has no variable `{}`", m.name, v.name)
                };
                diags.push(Diagnostic::error(v.span, msg));
                return None;
            };
            let var = &spec.vars[vi];
            if var.owner != owner || var.hidden {
                let want = if owner == Owner::Sys {
                    "an output (`sys` variable)"
                } else {
                    "an input (`env` variable)"
                };
                diags.push(
                    Diagnostic::error(v.span, format!("`{}.{}` is not {want}", m.name, v.name))
                        .with_note("declared here", Some(var.span)),
                );
                return None;
            }
            Some((mi, vi))
        };
        let from = end(&c.from, Owner::Sys, diags);
        let to = end(&c.to, Owner::Env, diags);
        let (Some((fm, fv)), Some((tm, tv))) = (from, to) else {
            continue;
        };
        if fm == tm {
            diags.push(Diagnostic::error(
                c.span,
                "a machine cannot feed its own input",
            ));
            continue;
        }
        let describe = |spec: &Spec, v: usize| match &spec.vars[v].domain {
            Domain::Bool => "bool".to_string(),
            Domain::Int { lo, hi } => format!("{lo}..={hi}"),
            Domain::Enum(e) => format!(
                "{} {{ {} }}",
                spec.enums[*e].name,
                spec.enums[*e].variants.join(", ")
            ),
        };
        let same = match (&specs[fm].vars[fv].domain, &specs[tm].vars[tv].domain) {
            (Domain::Bool, Domain::Bool) => true,
            (Domain::Int { lo: a, hi: b }, Domain::Int { lo: c2, hi: d }) => a == c2 && b == d,
            (Domain::Enum(a), Domain::Enum(b)) => {
                specs[fm].enums[*a].variants == specs[tm].enums[*b].variants
            }
            _ => false,
        };
        if !same {
            diags.push(
                Diagnostic::error(
                    c.span,
                    format!(
                        "`{}.{}` is {} but `{}.{}` is {}",
                        c.from.0.name,
                        c.from.1.name,
                        describe(&specs[fm], fv),
                        c.to.0.name,
                        c.to.1.name,
                        describe(&specs[tm], tv)
                    ),
                )
                .with_note("the output", Some(specs[fm].vars[fv].span))
                .with_note("the input", Some(specs[tm].vars[tv].span)),
            );
            continue;
        }
        if let Some(prev) = fed.insert((tm, tv), c.span) {
            diags.push(
                Diagnostic::error(
                    c.to.1.span,
                    format!("`{}.{}` is connected twice", c.to.0.name, c.to.1.name),
                )
                .with_note("first connected here", Some(prev)),
            );
            continue;
        }
        out.push(Connection {
            from: fm,
            from_var: fv,
            to: tm,
            to_var: tv,
        });
    }
    out
}
