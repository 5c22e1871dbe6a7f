//! Warnings about a synthesized controller that meets its spec in a way a user would not want:
//! the spec allowed something better, and the controller took the lazy way.
//!
//! The analysis runs on the controller that `gr1!` emits and `uas-spec synth` writes
//! ([`Controller`]: the least allowed move at every step), over its reachable states
//! (image computation on BDDs, never the explicit machine). A warning is given only where the
//! spec left the controller a choice: some reachable state and allowed input where a legal
//! move that stays in the winning region would have done otherwise. Kinds:
//!
//! * `constant_output`: an output (`sys` variable) that has the same value in every reachable
//!   state;
//! * `absorbing_mode`: a value of an enum output that the controller enters and never leaves:
//!   no reachable transition goes from a state with that value to one without it;
//! * `goal_met_by_staying_put`: a liveness guarantee that the controller meets by freezing
//!   the outputs the guarantee reads: from some reachable state on, on every path, those
//!   outputs never change again and the guarantee holds at every step.
//!
//! Each warning names the variable, value or guarantee, the first step where the controller
//! could have done otherwise, and a clause that would forbid what it does there, derived from
//! that state: `always battery == 3 -> mode != Mode::Land`, over the inputs that share a
//! clause with the output (all inputs if none does). The suggestion is checked: the spec with
//! it must stay realizable (if it does not, the message says so). `#[gr1(allow =
//! "degenerate")]` (or one kind) turns the warnings off.

use super::pick::{assignment, pick_close, restrict_relation};
use super::sanity::{format_values, Finding};
use super::table::plain_value;
use crate::core::{ClauseKind, Domain, Expr, Owner, Spec, VarId};
use crate::diag::Severity;
use crate::encode::{Cluster, Game};
use crate::solve::{Solution, SolveError, SolveOptions, Solver};
use crate::strategy::{Controller, Moves, Reachable, Symbolic};
use biodivine_lib_bdd::Bdd;
use std::sync::atomic::{AtomicBool, Ordering};

/// The most places a warning tries for a suggestion that keeps the spec realizable (one
/// realizability check each).
const MAX_CANDIDATES: usize = 8;

/// The kinds of warning, as `#[gr1(allow = "..")]` names them.
pub const KINDS: [&str; 3] = [
    "constant_output",
    "absorbing_mode",
    "goal_met_by_staying_put",
];

/// The values `#[gr1(allow = "..")]` accepts: `degenerate` (every kind), each kind, and
/// `vacuous` (the warnings that every controller wins vacuously).
pub const ALLOWABLE: [&str; 5] = [
    "degenerate",
    "constant_output",
    "absorbing_mode",
    "goal_met_by_staying_put",
    "vacuous",
];

/// Whether `spec` allows the warnings that every controller wins vacuously
/// (`#[gr1(allow = "vacuous")]`).
pub fn allows_vacuous(spec: &Spec) -> bool {
    spec.attrs.allow.iter().any(|a| a == "vacuous")
}

/// Whether `spec` allows warnings of `kind`.
fn allowed(spec: &Spec, kind: &str) -> bool {
    spec.attrs
        .allow
        .iter()
        .any(|a| a == "degenerate" || a == kind)
}

type R<T> = Result<T, SolveError>;

/// The degenerate-controller warnings for a realizable spec: `game` and `sol` are its game
/// and solution (with the strategy memory). A spec that allows every kind costs nothing. A
/// node budget of at most 4M nodes holds for every operation; past it the analysis stops with
/// [`SolveError::NodeLimit`].
pub fn degenerate_controller(
    spec: &Spec,
    game: &Game,
    sol: &Solution,
    cancel: Option<&AtomicBool>,
) -> R<Vec<Finding>> {
    if KINDS.iter().all(|k| allowed(spec, k)) {
        return Ok(Vec::new());
    }
    let mut g = game.clone();
    g.node_limit = game.node_limit.min(1 << 22);
    let Ok(sym) = Symbolic::new(&g, sol, spec.init) else {
        return Ok(Vec::new());
    };
    let ctrl = Controller::new(&sym)?;
    let poll = || -> R<()> {
        if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            Err(SolveError::Cancelled)
        } else {
            Ok(())
        }
    };
    let reach = ctrl.reachable(poll)?;
    let a = Analysis {
        spec,
        g: &g,
        sol,
        ctrl: &ctrl,
        moves: &reach.moves,
        reach: &reach,
        all: reach.all(),
        cancel,
        start: Vec::new(),
    };
    // Places are shown as close to an initial state as they can be.
    let lo: Vec<i64> = spec
        .vars
        .iter()
        .map(|v| *spec.domain_values(&v.domain).start())
        .collect();
    let start = pick_close(&g, spec, &ctrl.init, Owner::Env, false, &lo, &[])
        .and_then(|x| {
            let xa = assignment(&g, spec, &x, false, Some(Owner::Env));
            pick_close(
                &g,
                spec,
                &ctrl.init.restrict(&xa),
                Owner::Sys,
                false,
                &x,
                &[],
            )
        })
        .unwrap_or(lo);
    let a = Analysis { start, ..a };
    let mut out = Vec::new();
    let mut constant = Vec::new();
    for (v, var) in spec.vars_of(Owner::Sys) {
        if var.hidden {
            continue;
        }
        poll()?;
        let values = a.values(v);
        if values.len() == 1 && !allowed(spec, "constant_output") {
            constant.push(v);
            if let Some(f) = a.constant_output(v, values[0])? {
                out.push(f);
            }
        }
    }
    if !allowed(spec, "absorbing_mode") {
        for (v, var) in spec.vars_of(Owner::Sys) {
            if var.hidden || !matches!(var.domain, Domain::Enum(_)) || constant.contains(&v) {
                continue;
            }
            for val in a.values(v) {
                poll()?;
                if let Some(f) = a.absorbing(v, val)? {
                    out.push(f);
                }
            }
        }
    }
    if !allowed(spec, "goal_met_by_staying_put") {
        let goals: Vec<usize> = spec
            .clauses_of(ClauseKind::SysJustice)
            .map(|(i, _)| i)
            .collect();
        if goals.len() == g.sys_justice.len() {
            for (j, &i) in goals.iter().enumerate() {
                poll()?;
                if let Some(f) = a.staying_put(j, i)? {
                    out.push(f);
                }
            }
        }
    }
    Ok(out)
}

/// What the checks share.
struct Analysis<'a> {
    spec: &'a Spec,
    g: &'a Game,
    sol: &'a Solution,
    ctrl: &'a Controller<'a, 'a>,
    /// Per goal counter, the controller's moves from its reachable states.
    moves: &'a [Moves],
    reach: &'a Reachable,
    /// Every reachable state.
    all: Bdd,
    cancel: Option<&'a AtomicBool>,
    /// An initial state: places are picked with values as close to it as they can be.
    start: Vec<i64>,
}

/// A place where the controller could have done otherwise: the state, the input after it,
/// and the variable and value it kept where a legal move would have changed them.
struct Choice {
    step: usize,
    state: Vec<i64>,
    input: Vec<i64>,
    var: VarId,
    kept: i64,
    other: i64,
}

impl Analysis<'_> {
    /// `v == value`, current or next.
    fn is(&self, v: VarId, value: i64, primed: bool) -> Bdd {
        let g = self.g;
        g.encode_value(v, primed, value)
            .into_iter()
            .fold(g.vars.mk_true(), |acc, (b, val)| {
                acc.and(&g.vars.mk_literal(b, val))
            })
    }

    /// The values `v` takes in reachable states.
    fn values(&self, v: VarId) -> Vec<i64> {
        let spec = self.spec;
        spec.domain_values(&spec.vars[v].domain)
            .filter(|&c| !self.all.and(&self.is(v, c, false)).is_false())
            .collect()
    }

    /// Over the current state and the inputs' next values: from a state of `from` (over the
    /// current variables), after an allowed input, a legal move into the winning region
    /// leads to a state in `target` (over the current variables).
    fn can_reach(&self, from: &Bdd, target: &Bdd) -> R<Bdd> {
        let g = self.g;
        // Restricting to `from` (and the allowed inputs) first keeps every product small.
        let t = g
            .prime(&self.sol.winning.and(target))
            .and(from)
            .and(&self.ctrl.env_moves);
        Ok(g.sys_trans.and_exists(&t, g.node_limit)?)
    }

    /// The reachable states of `from` (over the current variables) with an allowed input
    /// after which a legal move into the winning region changes `v` (to a value of
    /// `others(kept)`, which must not contain the state's own value `kept`): the places where
    /// the controller could have done otherwise, earliest first, at most [`MAX_CANDIDATES`],
    /// each with another valuation of the inputs that share a clause with `v`.
    fn choices_in(&self, from: &Bdd, v: VarId, others: &dyn Fn(i64) -> Bdd) -> R<Vec<Choice>> {
        let (g, spec) = (self.g, self.spec);
        let mut options = g.vars.mk_false();
        for kept in self.values(v) {
            let here = from.and(&self.is(v, kept, false));
            if here.is_false() {
                continue;
            }
            options = options.or(&self.can_reach(&here, &others(kept))?);
        }
        let context = context_inputs(spec, v);
        let mut out = Vec::new();
        for (step, layer) in self.reach.layers.iter().enumerate() {
            let mut at = options.and(layer);
            let mut per_layer = 0;
            while !at.is_false() && per_layer < 4 && out.len() < MAX_CANDIDATES {
                let Some(ch) = self.choice_at(&at, v, others)? else {
                    break;
                };
                // The next candidate differs in the inputs a suggestion would name.
                let mut cube = g.vars.mk_true();
                for &e in &context {
                    cube = cube.and(&self.is(e, ch.input[e], true));
                }
                at = at.and_not(&cube);
                per_layer += 1;
                out.push(Choice { step, ..ch });
            }
            if out.len() >= MAX_CANDIDATES {
                break;
            }
        }
        Ok(out)
    }

    /// One place of `at` (over the current variables and the inputs' next values): a state,
    /// an input and the other value of `v` a legal winning move takes there.
    fn choice_at(&self, at: &Bdd, v: VarId, others: &dyn Fn(i64) -> Bdd) -> R<Option<Choice>> {
        let (g, spec) = (self.g, self.spec);
        let Some(env) = pick_close(g, spec, at, Owner::Env, false, &self.start, &[]) else {
            return Ok(None);
        };
        let ea = assignment(g, spec, &env, false, Some(Owner::Env));
        let Some(state) = pick_close(g, spec, &at.restrict(&ea), Owner::Sys, false, &env, &[])
        else {
            return Ok(None);
        };
        let sa = assignment(g, spec, &state, false, None);
        let Some(input) = pick_close(g, spec, &at.restrict(&sa), Owner::Env, true, &state, &[])
        else {
            return Ok(None);
        };
        let kept = state[v];
        // The other value: the least legal winning move after that input.
        let xa = assignment(g, spec, &input, true, Some(Owner::Env));
        let moves = restrict_relation(g, &g.sys_trans, &sa)
            .and(&g.prime(&self.sol.winning.and(&others(kept))))
            .restrict(&xa);
        let Some(next) = pick_close(g, spec, &moves, Owner::Sys, true, &input, &[]) else {
            return Ok(None);
        };
        Ok(Some(Choice {
            step: 0,
            state,
            input,
            var: v,
            kept,
            other: next[v],
        }))
    }

    /// `constant_output`: `v` is `c` in every reachable state.
    fn constant_output(&self, v: VarId, c: i64) -> R<Option<Finding>> {
        let others = |_: i64| self.is(v, c, false).not();
        let candidates = self.choices_in(&self.all, v, &others)?;
        let spec = self.spec;
        let name = &spec.vars[v].name;
        let message = |ch: &Choice| {
            format!(
                "the synthesized controller never changes `{name}`: it is `{}` in every reachable state, though the guarantees allow `{name} = {}` {}",
                plain_value(spec, v, c),
                plain_value(spec, v, ch.other),
                self.place(ch),
            )
        };
        self.finding("constant_output", &message, spec.vars[v].span, candidates)
    }

    /// `absorbing_mode`: once `v == val`, no reachable transition leaves it.
    fn absorbing(&self, v: VarId, val: i64) -> R<Option<Finding>> {
        let inside = self.is(v, val, false);
        for m in self.moves {
            let t = m.moves.and(&inside);
            if !t.and_not(&self.is(v, val, true)).is_false() {
                return Ok(None);
            }
        }
        let others = |_: i64| self.is(v, val, false).not();
        let candidates = self.choices_in(&self.all.and(&inside), v, &others)?;
        let spec = self.spec;
        let name = &spec.vars[v].name;
        let shown = plain_value(spec, v, val);
        let entered = self.reach.first_step(&self.all.and(&inside)).unwrap_or(0);
        let message = |ch: &Choice| {
            format!(
                "the synthesized controller enters `{name} = {shown}` (first at step {entered}) and never leaves it on any run, though the guarantees allow `{name} = {}` {}",
                plain_value(spec, v, ch.other),
                self.place(ch),
            )
        };
        self.finding("absorbing_mode", &message, spec.vars[v].span, candidates)
    }

    /// `goal_met_by_staying_put`: liveness guarantee `j` (clause `i`) holds at every step
    /// after some reachable state from which the outputs it reads never change.
    fn staying_put(&self, j: usize, i: usize) -> R<Option<Finding>> {
        let (g, spec) = (self.g, self.spec);
        let reads = goal_outputs(spec, &spec.clauses[i].expr);
        if reads.is_empty() {
            return Ok(None);
        }
        let mut same = g.vars.mk_true();
        for &v in &reads {
            for &slot in &g.var_bits[v] {
                let now = g.vars.mk_var(g.bdd_var(slot, false));
                let next = g.vars.mk_var(g.bdd_var(slot, true));
                same = same.and(&now.iff(&next));
            }
        }
        let primed: Vec<bool> = g
            .env_primed
            .iter()
            .zip(&g.sys_primed)
            .map(|(a, b)| *a || *b)
            .collect();
        let n = self.ctrl.goals();
        let goal = &g.sys_justice[j];
        // The greatest set of reachable states (with their goal counters) where the goal
        // holds and every move keeps the outputs it reads and stays in the set.
        let mut fix: Vec<Bdd> = self.reach.per_goal.iter().map(|r| r.and(goal)).collect();
        // The moves that keep the goal counter and those that advance it.
        let split: Vec<(Bdd, Bdd)> = (0..n)
            .map(|k| {
                let Moves { moves, advance } = &self.moves[k];
                (
                    moves.and_not(advance).and(&same),
                    moves.and(advance).and(&same),
                )
            })
            .collect();
        loop {
            if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(SolveError::Cancelled);
            }
            let mut changed = false;
            for k in 0..n {
                if fix[k].is_false() {
                    continue;
                }
                // A move that changes an output the goal reads, or leaves the set.
                let (keep, advance) = &split[k];
                let moves = self.moves[k].moves.and(&fix[k]);
                let mut bad = crate::bdd::and_not_exists(&moves, &same, &primed, g.node_limit)?;
                let limit = g.node_limit;
                let stay = keep.and(&fix[k]);
                bad = bad.or(&crate::bdd::and_not_exists(
                    &stay,
                    &g.prime(&fix[k]),
                    &primed,
                    limit,
                )?);
                let on = advance.and(&fix[k]);
                let next = g.prime(&fix[(k + 1) % n]);
                bad = bad.or(&crate::bdd::and_not_exists(&on, &next, &primed, limit)?);
                if !bad.is_false() {
                    fix[k] = fix[k].and_not(&bad);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let frozen = fix.iter().fold(g.vars.mk_false(), |a, b| a.or(b));
        if frozen.is_false() {
            return Ok(None);
        }
        // Where it could have moved one of those outputs instead.
        let mut candidates = Vec::new();
        for &v in &reads {
            let others = |kept: i64| self.is(v, kept, false).not();
            candidates.extend(self.choices_in(&frozen, v, &others)?);
        }
        candidates.sort_by_key(|c| c.step);
        candidates.truncate(MAX_CANDIDATES);
        let from = self.reach.first_step(&frozen).unwrap_or(0);
        let c = &spec.clauses[i];
        let names: Vec<String> = reads
            .iter()
            .map(|&v| format!("`{}`", spec.vars[v].name))
            .collect();
        let goal_name = c.display_name();
        let message = |ch: &Choice| {
            format!(
                "the synthesized controller meets `{goal_name}` by staying put: from step {from} on some runs it never changes {} again and `{goal_name}` holds at every step, though the guarantees allow `{} = {}` {}",
                names.join(", "),
                spec.vars[ch.var].name,
                plain_value(spec, ch.var, ch.other),
                self.place(ch),
            )
        };
        let mut f = self.finding("goal_met_by_staying_put", &message, c.span, candidates)?;
        if let Some(f) = &mut f {
            f.clauses = vec![i];
        }
        Ok(f)
    }

    /// "after step 1 (in_fence = true, ..; then in_fence = true, ..)": where a choice is.
    fn place(&self, ch: &Choice) -> String {
        let spec = self.spec;
        format!(
            "after step {} ({}; the inputs then {})",
            ch.step,
            format_values(spec, &ch.state, None),
            format_values(spec, &ch.input, Some(Owner::Env)),
        )
    }

    /// The finding at the first candidate whose suggestion keeps the spec realizable (else
    /// at the first candidate, saying that forbidding the choice makes it unrealizable); no
    /// finding without candidates (the spec left the controller no choice).
    fn finding(
        &self,
        kind: &'static str,
        message: &dyn Fn(&Choice) -> String,
        span: crate::diag::Span,
        candidates: Vec<Choice>,
    ) -> R<Option<Finding>> {
        let spec = self.spec;
        let Some(first) = candidates.first() else {
            return Ok(None);
        };
        let all_inputs: Vec<VarId> = spec.vars_of(Owner::Env).map(|(v, _)| v).collect();
        let mut found = None;
        'search: for ch in &candidates {
            let context = context_inputs(spec, ch.var);
            for inputs in [context.clone(), all_inputs.clone()] {
                if inputs != context && inputs.len() == context.len() {
                    continue;
                }
                if self.realizable_without(ch, &inputs)? {
                    found = Some((ch, inputs));
                    break 'search;
                }
            }
        }
        let (ch, help) = match found {
            Some((ch, inputs)) => {
                let name = &spec.vars[ch.var].name;
                let kept = plain_value(spec, ch.var, ch.kept);
                let cond: Vec<String> = inputs
                    .iter()
                    .map(|&e| {
                        format!(
                            "{} = {}",
                            spec.vars[e].name,
                            plain_value(spec, e, ch.input[e])
                        )
                    })
                    .collect();
                let clause = forbidding_clause(spec, &inputs, &ch.input, ch.var, ch.kept);
                let help = if cond.is_empty() {
                    format!("no guarantee forbids `{name} = {kept}`; add e.g. `{clause}`")
                } else {
                    format!(
                        "no guarantee forbids `{name} = {kept}` while {}; add e.g. `{clause}`",
                        cond.join(", ")
                    )
                };
                (ch, help)
            }
            None => {
                let name = &spec.vars[first.var].name;
                let kept = plain_value(spec, first.var, first.kept);
                (
                    first,
                    format!(
                        "forbidding `{name} = {kept}` where the controller keeps it makes the spec unrealizable: the guarantees leave it no other way to win"
                    ),
                )
            }
        };
        Ok(Some(Finding {
            kind,
            severity: Severity::Warning,
            message: message(ch),
            span,
            clauses: Vec::new(),
            example: Some(help),
        }))
    }

    /// Whether the spec stays realizable with `always cond -> var != kept`, `cond` fixing the
    /// `inputs` to their values in the choice's input.
    fn realizable_without(&self, ch: &Choice, inputs: &[VarId]) -> R<bool> {
        let g = self.g;
        let mut banned = self.is(ch.var, ch.kept, false);
        for &e in inputs {
            banned = banned.and(&self.is(e, ch.input[e], false));
        }
        let mut game = g.clone();
        game.sys_trans.clusters.insert(
            0,
            Cluster {
                bdd: banned.not(),
                quantify: vec![false; g.vars.num_vars() as usize],
            },
        );
        let sol = Solver::new(
            &game,
            SolveOptions {
                init: self.spec.init,
                keep_memory: false,
                cancel: self.cancel,
                ..Default::default()
            },
        )
        .solve();
        match sol {
            Ok(s) => Ok(s.realizable),
            Err(SolveError::NodeLimit(_)) => Ok(false),
            Err(e) => Err(e),
        }
    }
}

/// The variables a liveness guarantee reads that the system sets and the user declared
/// (outputs and `aux`), through the generated definition of a goal with `next`.
fn goal_outputs(spec: &Spec, e: &Expr) -> Vec<VarId> {
    let mut out = Vec::new();
    let mut todo = vec![e.clone()];
    let mut seen = Vec::new();
    while let Some(e) = todo.pop() {
        e.visit_vars(&mut |v, _| {
            let var = &spec.vars[v];
            if var.owner != Owner::Sys {
                return;
            }
            if var.name.starts_with("__live") {
                if !seen.contains(&v) {
                    seen.push(v);
                    // Its definition: `next(__liveN) <-> φ`.
                    for c in &spec.clauses {
                        if let Expr::Iff(a, b) = &c.expr {
                            if **a == (Expr::Var { var: v, next: true }) && c.generated {
                                todo.push((**b).clone());
                            }
                        }
                    }
                }
            } else if !var.name.starts_with("__") && !out.contains(&v) {
                out.push(v);
            }
        });
    }
    out.sort_unstable();
    out
}

/// The inputs that share a clause the user wrote with `v`; all inputs if none does.
fn context_inputs(spec: &Spec, v: VarId) -> Vec<VarId> {
    let mut out = Vec::new();
    for c in spec.clauses.iter().filter(|c| !c.generated) {
        let mut mentions = false;
        let mut inputs = Vec::new();
        c.expr.visit_vars(&mut |u, _| {
            if u == v {
                mentions = true;
            }
            if spec.vars[u].owner == Owner::Env {
                inputs.push(u);
            }
        });
        if mentions {
            out.extend(inputs);
        }
    }
    out.sort_unstable();
    out.dedup();
    if out.is_empty() {
        out = spec.vars_of(Owner::Env).map(|(u, _)| u).collect();
    }
    out
}

/// `always battery == 3 & in_fence -> mode != Mode::Land`, as the user writes it.
fn forbidding_clause(spec: &Spec, inputs: &[VarId], vals: &[i64], v: VarId, kept: i64) -> String {
    let lit = |u: VarId, val: i64, equal: bool| -> String {
        let name = &spec.vars[u].name;
        match spec.vars[u].domain {
            Domain::Bool => {
                if (val != 0) == equal {
                    name.clone()
                } else {
                    format!("!{name}")
                }
            }
            _ => format!(
                "{name} {} {}",
                if equal { "==" } else { "!=" },
                spec.format_value(u, val)
            ),
        }
    };
    let cond: Vec<String> = inputs.iter().map(|&u| lit(u, vals[u], true)).collect();
    let ban = lit(v, kept, false);
    if cond.is_empty() {
        format!("always {ban}")
    } else {
        format!("always {} -> {ban}", cond.join(" & "))
    }
}
