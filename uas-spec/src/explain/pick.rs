//! Choosing a play's values from BDDs: the literals of an assignment, a relation under a
//! partial assignment, and values picked close to a preferred row.

use crate::core::{Owner, Spec};
use crate::encode::{Game, Relation};
use biodivine_lib_bdd::{Bdd, BddVariable};

/// The BDD literals that fix the variables of `owner` (all if `None`) to `vals`.
pub(crate) fn assignment(
    g: &Game,
    spec: &Spec,
    vals: &[i64],
    primed: bool,
    owner: Option<Owner>,
) -> Vec<(BddVariable, bool)> {
    let mut a = Vec::new();
    for (v, var) in spec.vars.iter().enumerate() {
        if owner.is_some_and(|o| o != var.owner) {
            continue;
        }
        a.extend(g.encode_value(v, primed, vals[v]));
    }
    a
}

/// The conjunction of a relation's clusters under a partial assignment.
pub(crate) fn restrict_relation(g: &Game, rel: &Relation, a: &[(BddVariable, bool)]) -> Bdd {
    let mut acc = g.vars.mk_true();
    for c in &rel.clusters {
        if acc.is_false() {
            break;
        }
        acc = acc.and(&c.bdd.restrict(a));
    }
    acc
}

/// A preference applied before picking values: avoid a set when possible.
pub(crate) enum Prefer {
    /// Prefer values outside this set.
    Avoid(Bdd),
}

/// Picks values of `owner`'s variables (current or next copy) from `set`: first narrow the
/// set by the preferences that leave it non-empty, then, variable by variable, keep the value
/// in `prefer` when the set allows it. Returns `prefer` with the owner's entries replaced, or
/// `None` if `set` is empty.
pub(crate) fn pick_close(
    g: &Game,
    spec: &Spec,
    set: &Bdd,
    owner: Owner,
    primed: bool,
    prefer: &[i64],
    prefs: &[Prefer],
) -> Option<Vec<i64>> {
    let mut acc = set.clone();
    if acc.is_false() {
        return None;
    }
    for p in prefs {
        match p {
            Prefer::Avoid(b) => {
                let t = acc.and_not(b);
                if !t.is_false() {
                    acc = t;
                }
            }
        }
    }
    let mut out = prefer.to_vec();
    for (v, var) in spec.vars.iter().enumerate() {
        if var.owner != owner {
            continue;
        }
        let keep = g.encode_value(v, primed, prefer[v]);
        let t = acc.restrict(&keep);
        if !t.is_false() {
            acc = t;
            continue;
        }
        let w = acc.sat_witness()?;
        let val = g.decode(v, primed, &w);
        out[v] = val;
        acc = acc.restrict(&g.encode_value(v, primed, val));
    }
    Some(out)
}
