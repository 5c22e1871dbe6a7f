//! Step-by-step simulation of a deterministic spec (a monitor, or a spec whose guarantees fix
//! every output): the reference semantics [`Expr::holds`](uas_spec::core::Expr::holds), no BDDs.

use uas_spec::core::{ClauseKind, Owner, Spec};

/// The sys valuation forced at the next step: `prev` is the state before (none at step 0),
/// `env` the inputs now (by variable index, sys entries ignored). Exactly one valuation of
/// the sys variables (outputs and generated memory) must satisfy the initial guarantees
/// (step 0) or the safety guarantees from `prev`, together with the state invariants now.
pub fn step(spec: &Spec, prev: Option<&[i64]>, env: &[i64]) -> Result<Vec<i64>, String> {
    let sys: Vec<(usize, Vec<i64>)> = spec
        .vars_of(Owner::Sys)
        .map(|(v, var)| (v, spec.domain_values(&var.domain).collect()))
        .collect();
    let safety: Vec<_> = spec.clauses_of(ClauseKind::SysSafety).collect();
    let inits: Vec<_> = spec.clauses_of(ClauseKind::SysInit).collect();
    let total: usize = sys.iter().map(|(_, d)| d.len()).product();
    let mut found: Vec<Vec<i64>> = Vec::new();
    for mut code in 0..total {
        let mut s = env.to_vec();
        for (v, d) in &sys {
            s[*v] = d[code % d.len()];
            code /= d.len();
        }
        let now_ok = safety
            .iter()
            .all(|(_, c)| c.expr.mentions_next() || c.expr.holds(&s, &s));
        let ok = now_ok
            && match prev {
                None => inits.iter().all(|(_, c)| c.expr.holds(&s, &s)),
                Some(p) => safety.iter().all(|(_, c)| c.expr.holds(p, &s)),
            };
        if ok {
            found.push(s);
            if found.len() > 1 {
                break;
            }
        }
    }
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => Err("no sys valuation satisfies the guarantees".into()),
        _ => Err(format!(
            "several sys valuations satisfy the guarantees: {} and {}",
            super::show(spec, &found[0]),
            super::show(spec, &found[1])
        )),
    }
}
