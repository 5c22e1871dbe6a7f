//! Which guarantees leave the system no legal output: minimal conflicting sets of clauses at
//! a step of a play (shared by the core's play, the sanity checks and the degenerate checks).

use super::ddmin::ddmin;
use super::pick::assignment;
use crate::core::{ClauseKind, Owner, Spec};
use crate::encode::{ClauseBdds, Game};
use biodivine_lib_bdd::{Bdd, BddVariable};
use std::collections::HashMap;

/// A minimal set of the clauses of `kind` with `keep(i)` that no values satisfy under the
/// partial assignment `fixed` (empty if even all of them are satisfiable). Generated clauses
/// of that kind and `extra` (domain constraints) always count and are not reported.
pub(crate) fn conflict_clauses(
    spec: &Spec,
    bank: &ClauseBdds,
    keep: &dyn Fn(usize) -> bool,
    kind: ClauseKind,
    fixed: &[(BddVariable, bool)],
    extra: Bdd,
) -> Vec<usize> {
    let mut base = extra.restrict(fixed);
    for (i, c) in spec.clauses.iter().enumerate() {
        if keep(i) && c.kind == kind && c.generated {
            base = base.and(&bank.clauses[i].restrict(fixed));
        }
    }
    let cands: Vec<usize> = (0..spec.clauses.len())
        .filter(|&i| keep(i) && spec.clauses[i].kind == kind && !spec.clauses[i].generated)
        .collect();
    let restricted: HashMap<usize, Bdd> = cands
        .iter()
        .map(|&i| (i, bank.clauses[i].restrict(fixed)))
        .collect();
    unsat_core(&base, &cands, |i| &restricted[&i])
}

/// Whether clause `i` is a *state invariant*: a safety guarantee that reads only the current
/// state (`always battery == 0 -> mode == Mode::Land`). The transition relation checks such a
/// clause one step late (on the state it leaves), so a step's output must satisfy it at that
/// very step to be a legal move: at step 0 with the initial guarantees, later with the safety
/// guarantees from the step before.
pub fn is_state_invariant(spec: &Spec, i: usize) -> bool {
    let c = &spec.clauses[i];
    c.kind == ClauseKind::SysSafety && !c.expr.mentions_next()
}

/// The conjunction of the state invariants ([`is_state_invariant`]) with `keep(i)`: the
/// states whose outputs are legal where they are.
#[doc(hidden)]
pub fn state_invariant(spec: &Spec, bank: &ClauseBdds, keep: &dyn Fn(usize) -> bool) -> Bdd {
    let mut inv = bank.domain(Owner::Sys, false);
    for i in 0..spec.clauses.len() {
        if keep(i) && is_state_invariant(spec, i) {
            inv = inv.and(&bank.clauses[i]);
        }
    }
    inv
}

/// A step at which the system may have no legal output.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Step<'a> {
    /// Step 0: the initial input `env` (the env entries), and the initial output when it was
    /// fixed before the input (`exists_forall`, `all`).
    Initial {
        /// The initial input.
        env: &'a [i64],
        /// The fixed initial output, if any.
        committed: Option<&'a [i64]>,
    },
    /// A later step: the state before and the environment's move (its env entries).
    Next {
        /// The state before.
        prev: &'a [i64],
        /// The environment's move.
        env: &'a [i64],
    },
}

/// A minimal set of the guarantees with `keep(i)` that leaves no legal output at `step`: at
/// step 0 the initial guarantees and the state invariants under the initial input, later the
/// safety guarantees from the state before together with the state invariants at the new
/// state. Empty if some output is legal. Generated clauses and the domain constraints always
/// count and are not reported.
pub(crate) fn blocking_clauses(
    spec: &Spec,
    g: &Game,
    bank: &ClauseBdds,
    keep: &dyn Fn(usize) -> bool,
    step: Step<'_>,
) -> Vec<usize> {
    let mut base;
    let mut cands = Vec::new();
    let mut bdds: HashMap<usize, Bdd> = HashMap::new();
    match step {
        Step::Initial { env, committed } => {
            let mut fixed = assignment(g, spec, env, false, Some(Owner::Env));
            if let Some(y) = committed {
                fixed.extend(assignment(g, spec, y, false, Some(Owner::Sys)));
            }
            base = bank.domain(Owner::Sys, false).restrict(&fixed);
            for (i, c) in spec.clauses.iter().enumerate() {
                if !keep(i) || !(c.kind == ClauseKind::SysInit || is_state_invariant(spec, i)) {
                    continue;
                }
                let b = bank.clauses[i].restrict(&fixed);
                if c.generated {
                    base = base.and(&b);
                } else {
                    cands.push(i);
                    bdds.insert(i, b);
                }
            }
        }
        Step::Next { prev, env } => {
            let mut fixed = assignment(g, spec, prev, false, None);
            let moved = assignment(g, spec, env, true, Some(Owner::Env));
            fixed.extend(moved.iter().copied());
            base = bank.domain(Owner::Sys, true).restrict(&fixed);
            for (i, c) in spec.clauses.iter().enumerate() {
                if !keep(i) || c.kind != ClauseKind::SysSafety {
                    continue;
                }
                // A state invariant holds at `prev` (a legal step); at the new state it reads
                // the primed copy.
                let b = if is_state_invariant(spec, i) {
                    g.prime(&bank.clauses[i]).restrict(&moved)
                } else {
                    bank.clauses[i].restrict(&fixed)
                };
                if c.generated {
                    base = base.and(&b);
                } else {
                    cands.push(i);
                    bdds.insert(i, b);
                }
            }
        }
    }
    unsat_core(&base, &cands, |i| &bdds[&i])
}

/// A minimal subset of `cands` (sorted) whose BDDs, conjoined with `base`, are empty; empty
/// if even all of them together are satisfiable.
pub(crate) fn unsat_core<'b>(
    base: &Bdd,
    cands: &[usize],
    bdd: impl Fn(usize) -> &'b Bdd,
) -> Vec<usize> {
    let conflict = |s: &[usize]| {
        let mut acc = base.clone();
        for &i in s {
            acc = acc.and(bdd(i));
            if acc.is_false() {
                return true;
            }
        }
        acc.is_false()
    };
    if !conflict(cands) {
        return Vec::new();
    }
    let mut found = ddmin::<()>(cands, |s| Ok(conflict(s))).unwrap_or_default();
    found.sort_unstable();
    found
}

/// `` `a`, `b` `` for the clauses `is`, or `otherwise` when there are none.
pub(crate) fn clause_names_or(spec: &Spec, is: &[usize], otherwise: &str) -> String {
    if is.is_empty() {
        return otherwise.to_string();
    }
    is.iter()
        .map(|&i| format!("`{}`", spec.clauses[i].display_name()))
        .collect::<Vec<_>>()
        .join(", ")
}
