//! Checks that catch a spec that is unrealizable for a trivial reason, or realizable for the
//! wrong one. Each finding names the clauses it is about.
//!
//! Before the game (cheap):
//! * `init_assumptions_unsatisfiable`: the initial assumptions contradict each other, so every
//!   controller wins vacuously;
//! * `no_initial_output`: for some allowed initial input no initial output satisfies the
//!   initial guarantees (the spec is unrealizable; no fixpoint needed);
//! * `forced_deadlock`: the environment can force, from the initial states, a state and an
//!   input after which no output satisfies the safety guarantees (the spec is unrealizable;
//!   found by the environment's attractor, with the play and the conflicting guarantees);
//! * `deadlock`: otherwise, a reachable state and an allowed input after which no output satisfies the
//!   safety guarantees, while other inputs leave the system a move (a controller must steer
//!   clear of the state; states with no move after any input are what a guarantee on the
//!   current state forbids, and are not reported).
//!
//! Vacuity:
//! * `assumption_never_holds`: an assumption that is false everywhere;
//! * `assumptions_unsatisfiable`: no run satisfies all assumptions (with any outputs): every
//!   controller wins vacuously;
//! * `implied_guarantee`: a guarantee implied by other guarantees (and the safety
//!   assumptions): it adds nothing; for liveness, one implied by another liveness guarantee
//!   or holding in every reachable state;
//! * `free_alarm`: an output of a `monitor` that the guarantees leave free in some reachable
//!   situation, so that a synthesized monitor may raise it with no cause.
//!
//! Well-separation (Maoz and Ringert, FSE 2016):
//! * `not_well_separated`: for an allowed initial input the system has an allowed initial
//!   output from which it can force the environment to violate its assumptions, so a controller may "win" by doing that instead
//!   of meeting its guarantees; reported for the assumptions as a whole and for each liveness
//!   assumption and the safety assumptions separately (`falsifiable_assumption`).

use super::conflict::{
    blocking_clauses, clause_names_or, conflict_clauses, state_invariant, unsat_core, Step,
};
use super::counter::{CounterStrategy, PlayEnd};
use super::pick::{assignment, pick_close, restrict_relation};
use super::table::{plain_value, play_table};
use crate::core::{ClauseKind, InitSemantics, Owner, Spec};
use crate::diag::{Diagnostic, Severity, Span};
use crate::encode::{ClauseBdds, Game};
use crate::solve::SolveError;
use biodivine_lib_bdd::Bdd;
use std::sync::atomic::{AtomicBool, Ordering};

/// One finding of the sanity checks.
#[derive(Clone, Debug)]
pub struct Finding {
    /// A stable identifier (`deadlock`, `implied_guarantee`, ...), listed in the module docs.
    pub kind: &'static str,
    /// Error (the spec is unrealizable for this reason) or warning.
    pub severity: Severity,
    /// The message.
    pub message: String,
    /// Where it applies: the first clause concerned, else the machine.
    pub span: Span,
    /// The clauses concerned (indices into [`Spec::clauses`]).
    pub clauses: Vec<usize>,
    /// A concrete situation (state, input) where it shows, if any.
    pub example: Option<String>,
}

impl Finding {
    fn new(
        spec: &Spec,
        kind: &'static str,
        severity: Severity,
        message: String,
        clauses: Vec<usize>,
    ) -> Finding {
        let span = clauses
            .first()
            .map(|&i| spec.clauses[i].span)
            .unwrap_or(spec.span);
        Finding {
            kind,
            severity,
            message,
            span,
            clauses,
            example: None,
        }
    }

    fn with_example(mut self, e: Option<String>) -> Finding {
        self.example = e;
        self
    }

    /// As a diagnostic: the message at the first clause, a note at each further clause and
    /// the example as a note.
    pub fn diagnostic(&self, spec: &Spec) -> Diagnostic {
        let mut d = Diagnostic {
            severity: self.severity,
            message: self.message.clone(),
            span: self.span,
            notes: Vec::new(),
        };
        for &i in self.clauses.iter().skip(1) {
            let c = &spec.clauses[i];
            d = d.with_note(format!("`{}` is involved", c.display_name()), Some(c.span));
        }
        if let Some(e) = &self.example {
            d = d.with_note(e.clone(), None);
        }
        d
    }

    /// As JSON.
    pub fn to_json(&self, spec: &Spec) -> serde_json::Value {
        serde_json::json!({
            "kind": self.kind,
            "severity": self.severity,
            "message": self.message,
            "line": self.span.line,
            "column": self.span.col + 1,
            "clauses": self.clauses.iter().map(|&i| spec.clauses[i].display_name()).collect::<Vec<_>>(),
            "example": self.example,
        })
    }
}

/// `name = value, ...` for the variables of `owner` (all if `None`), generated ones left out.
pub fn format_values(spec: &Spec, vals: &[i64], owner: Option<Owner>) -> String {
    spec.vars
        .iter()
        .enumerate()
        .filter(|(_, v)| !v.name.starts_with("__") && owner.is_none_or(|o| o == v.owner))
        .map(|(i, v)| format!("{} = {}", v.name, plain_value(spec, i, vals[i])))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What the checks work on: the spec, its clause BDDs and the game of all clauses.
pub struct Context<'a> {
    spec: &'a Spec,
    bank: &'a ClauseBdds,
    game: &'a Game,
    limit: usize,
    reach: Option<Bdd>,
    lo: Vec<i64>,
    cancel: Option<&'a AtomicBool>,
}

type R<T> = Result<T, SolveError>;

impl<'a> Context<'a> {
    /// A context over `game`, the game of all clauses of `spec` built from `bank`.
    pub fn new(spec: &'a Spec, bank: &'a ClauseBdds, game: &'a Game) -> Context<'a> {
        let lo = spec
            .vars
            .iter()
            .map(|v| *spec.domain_values(&v.domain).start())
            .collect();
        Context {
            spec,
            bank,
            game,
            limit: game.node_limit,
            reach: None,
            lo,
            cancel: None,
        }
    }

    /// The same context, stopping with [`SolveError::Cancelled`] once `cancel` is set.
    pub fn with_cancel(mut self, cancel: Option<&'a AtomicBool>) -> Self {
        self.cancel = cancel;
        self
    }

    fn poll(&self) -> R<()> {
        if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            Err(SolveError::Cancelled)
        } else {
            Ok(())
        }
    }

    /// The same context with a smaller node budget.
    pub fn with_limit(mut self, limit: usize) -> Self {
        self.limit = limit;
        self
    }

    fn clauses(&self, kind: ClauseKind) -> Vec<usize> {
        self.spec
            .clauses_of(kind)
            .filter(|(_, c)| !c.generated)
            .map(|(i, _)| i)
            .collect()
    }

    fn generated(&self, kind: ClauseKind) -> Bdd {
        let mut r = self.game.vars.mk_true();
        for (i, c) in self.spec.clauses_of(kind) {
            if c.generated {
                r = r.and(&self.bank.clauses[i]);
            }
        }
        r
    }

    /// A minimal subset of `cands` whose conjunction with `base` is empty.
    fn empty_core(&self, base: &Bdd, cands: &[usize]) -> Vec<usize> {
        unsat_core(base, cands, |i| &self.bank.clauses[i])
    }

    /// A state of `set` (over unprimed variables), values as close to the domains' first
    /// values as the set allows.
    fn state_in(&self, set: &Bdd) -> Option<Vec<i64>> {
        let env = pick_close(self.game, self.spec, set, Owner::Env, false, &self.lo, &[])?;
        let ea = assignment(self.game, self.spec, &env, false, Some(Owner::Env));
        pick_close(
            self.game,
            self.spec,
            &set.restrict(&ea),
            Owner::Sys,
            false,
            &env,
            &[],
        )
    }

    /// `Cex S = ∃x'. ρe ∧ ∀y'. (ρs → S')`.
    fn cex(&self, s: &Bdd) -> R<Bdd> {
        self.poll()?;
        let g = self.game;
        let escape = g.sys_trans.and_exists(&g.prime(s).not(), self.limit)?;
        Ok(g.env_trans.and_exists(&escape.not(), self.limit)?)
    }

    /// The states reachable under both transition relations from the initial states.
    #[doc(hidden)]
    pub fn reachable(&mut self) -> R<Bdd> {
        if let Some(r) = &self.reach {
            return Ok(r.clone());
        }
        let g = self.game;
        let unprimed: Vec<bool> = g
            .env_unprimed
            .iter()
            .zip(&g.sys_unprimed)
            .map(|(a, b)| *a || *b)
            .collect();
        let mut reach = g.env_init.and(&g.sys_init);
        let mut frontier = reach.clone();
        while !frontier.is_false() {
            self.poll()?;
            let mut img = frontier.clone();
            for c in g.env_trans.clusters.iter().chain(&g.sys_trans.clusters) {
                img = img.and(&c.bdd);
                if img.size() > self.limit {
                    return Err(crate::bdd::NodeLimitExceeded { limit: self.limit }.into());
                }
            }
            let img = crate::bdd::exists(&img, &unprimed, self.limit)?;
            let img = g.unprime(&img);
            frontier = img.and_not(&reach);
            reach = reach.or(&frontier);
        }
        self.reach = Some(reach.clone());
        Ok(reach)
    }

    /// Checks that need no fixpoint of the game: initial conditions and deadlocks.
    pub fn cheap_checks(&mut self) -> R<Vec<Finding>> {
        let spec = self.spec;
        let g = self.game;
        let mut out = Vec::new();
        if g.env_init.is_false() {
            let core = self.empty_core(
                &self.bank.domain(Owner::Env, false),
                &self.clauses(ClauseKind::EnvInit),
            );
            out.push(Finding::new(
                spec,
                "init_assumptions_unsatisfiable",
                Severity::Warning,
                format!(
                    "the initial assumptions cannot all hold ({}): every controller wins vacuously",
                    clause_names_or(spec, &core, "")
                ),
                core,
            ));
            return Ok(out);
        }
        // An initial output is legal when it satisfies the initial guarantees and the state
        // invariants (which the transition relation only checks on leaving the state). One
        // that breaks an invariant still wins if the environment then has no move at all.
        let invariant = state_invariant(spec, self.bank, &|_| true);
        let env_moves = g.env_trans.and_exists(&g.vars.mk_true(), self.limit)?;
        let winnable = g.sys_init.and(&invariant.or(&env_moves.not()));
        let has_output = crate::bdd::exists(&winnable, &g.sys_unprimed, self.limit)?;
        let stuck = g.env_init.and_not(&has_output);
        if spec.init != InitSemantics::All && !stuck.is_false() {
            if let Some(x0) = pick_close(g, spec, &stuck, Owner::Env, false, &self.lo, &[]) {
                let core = blocking_clauses(
                    spec,
                    g,
                    self.bank,
                    &|_| true,
                    Step::Initial {
                        env: &x0,
                        committed: None,
                    },
                );
                out.push(
                    Finding::new(
                        spec,
                        "no_initial_output",
                        Severity::Error,
                        format!(
                            "for an allowed initial input no initial output satisfies {}",
                            clause_names_or(spec, &core, "the initial guarantees")
                        ),
                        core,
                    )
                    .with_example(Some(format!(
                        "the initial input {}",
                        format_values(spec, &x0, Some(Owner::Env))
                    ))),
                );
            }
        }
        if spec.init == InitSemantics::All && g.env_init.and(&g.sys_init).is_false() {
            let mut cands = self.clauses(ClauseKind::EnvInit);
            cands.extend(self.clauses(ClauseKind::SysInit));
            let base = self
                .bank
                .domain(Owner::Env, false)
                .and(&self.bank.domain(Owner::Sys, false));
            let core = self.empty_core(&base, &cands);
            out.push(Finding::new(
                spec,
                "init_unsatisfiable",
                Severity::Warning,
                format!(
                    "no initial state satisfies {}: under `init = \"all\"` every controller wins vacuously",
                    clause_names_or(spec, &core, "")
                ),
                core,
            ));
        }
        // Can the environment force a state where no output satisfies the safety
        // guarantees? That is the first level of its counter-strategy with every liveness
        // set `true`: an attractor, cheap next to the game.
        let mut safety_game = g.clone();
        safety_game.sys_justice = vec![g.vars.mk_true()];
        safety_game.env_justice = vec![g.vars.mk_true()];
        let cs = CounterStrategy::until(&safety_game, self.cancel, |w| {
            CounterStrategy::wins_initially(&safety_game, spec.init, w)
        })?;
        if CounterStrategy::wins_initially(&safety_game, spec.init, cs.winning()) {
            let invariant = state_invariant(spec, self.bank, &|_| true);
            if let Ok(play) = cs.play(spec, spec.init, &invariant, 10_000) {
                if let PlayEnd::DeadEnd { env } = &play.end {
                    let last = play.steps.last().expect("a dead end follows a step");
                    let core = blocking_clauses(
                        spec,
                        g,
                        self.bank,
                        &|_| true,
                        Step::Next { prev: last, env },
                    );
                    let n = play.steps.len();
                    out.push(
                        Finding::new(
                            spec,
                            "forced_deadlock",
                            Severity::Error,
                            format!(
                                "the environment can force a deadlock: at step {n} no output satisfies {}",
                                clause_names_or(spec, &core, "the safety guarantees")
                            ),
                            core,
                        )
                        .with_example(Some(format!(
                            "{}at step {n} the environment moves to {}: a dead end",
                            play_table(spec, &play),
                            format_values(spec, env, Some(Owner::Env))
                        ))),
                    );
                    return Ok(out);
                }
            }
        }
        // Otherwise: a reachable state where the system can move after some allowed input
        // (`∃x'. ρe ∧ ∃y'. ρs`) but not after another (`∃x'. ρe ∧ ¬∃y'. ρs`), which the
        // controller must stay clear of. States with no move after any input are left out:
        // they are what a guarantee on the current state (`always !(a & b)`) forbids.
        let sys_moves = g.sys_trans.and_exists(&g.vars.mk_true(), self.limit)?;
        let live = g.env_trans.and_exists(&sys_moves, self.limit)?;
        let dead = g
            .env_trans
            .and_exists(&sys_moves.not(), self.limit)?
            .and(&live);
        if !dead.is_false() {
            let reach = self.reachable()?;
            let dead_reach = dead.and(&reach);
            if let Some(s) = self.state_in(&dead_reach) {
                let sa = assignment(g, spec, &s, false, None);
                let moves =
                    restrict_relation(g, &g.env_trans, &sa).and_not(&sys_moves.restrict(&sa));
                if let Some(x) = pick_close(g, spec, &moves, Owner::Env, true, &s, &[]) {
                    let mut fixed = sa.clone();
                    fixed.extend(assignment(g, spec, &x, true, Some(Owner::Env)));
                    let core = conflict_clauses(
                        spec,
                        self.bank,
                        &|_| true,
                        ClauseKind::SysSafety,
                        &fixed,
                        self.bank.domain(Owner::Sys, true),
                    );
                    out.push(
                        Finding::new(
                            spec,
                            "deadlock",
                            Severity::Warning,
                            format!(
                                "deadlock: in a reachable state an allowed input leaves no output that satisfies {}; a controller must never enter that state",
                                clause_names_or(spec, &core, "the safety guarantees")
                            ),
                            core,
                        )
                        .with_example(Some(format!(
                            "in the state {} the input {}",
                            format_values(spec, &s, None),
                            format_values(spec, &x, Some(Owner::Env))
                        ))),
                    );
                }
            }
        }
        Ok(out)
    }

    /// The states from which the environment can satisfy `env_safety` forever and visit
    /// every set of `justice` infinitely often, whatever the system does within its safety:
    /// `νZ. ∧_i μY. (E_i ∧ Cex Z) ∨ Cex Y`.
    fn env_can_comply(&self, justice: &[Bdd]) -> R<Bdd> {
        let g = self.game;
        let mut z = g.vars.mk_true();
        loop {
            let cz = self.cex(&z)?;
            let mut znew = z.clone();
            for e in justice {
                let start = e.and(&cz);
                let mut y = g.vars.mk_false();
                loop {
                    let yn = start.or(&self.cex(&y)?);
                    if yn.iff(&y).is_true() {
                        break;
                    }
                    y = yn;
                }
                znew = znew.and(&y);
            }
            if justice.is_empty() {
                znew = cz.and(&z);
            }
            if znew.iff(&z).is_true() {
                return Ok(z);
            }
            z = znew;
        }
    }

    /// Well-separation: the assumptions (as a whole, each liveness assumption, the safety
    /// assumptions) that the system can force the environment to violate.
    pub fn well_separation(&mut self) -> R<Vec<Finding>> {
        let spec = self.spec;
        let g = self.game;
        let mut out = Vec::new();
        let init = g.env_init.and(&g.sys_init);
        let justice: Vec<usize> = self.clauses(ClauseKind::EnvJustice);
        let safety: Vec<usize> = self.clauses(ClauseKind::EnvSafety);
        if justice.is_empty() && safety.is_empty() {
            return Ok(out);
        }
        let all = self.env_can_comply(&g.env_justice)?;
        if all.is_true() {
            return Ok(out);
        }
        // Only the initial states count: from a state inside the environment's region it can
        // always stay inside (the region is closed under its moves), so a reachable state
        // outside it was reached by the environment's own mistake.
        let where_ = |bad: &Bdd| -> Option<(&'static str, Bdd)> {
            let at_init = init.and_not(bad);
            (!at_init.is_false()).then_some(("from an initial state", at_init))
        };
        let Some((when, _)) = where_(&all) else {
            return Ok(out);
        };
        // Which assumptions, one by one.
        let mut blamed = Vec::new();
        let alive = self.env_can_comply(&[])?;
        if let Some((w, set)) = where_(&alive) {
            blamed.push(safety.clone());
            out.push(
                Finding::new(
                    spec,
                    "falsifiable_assumption",
                    Severity::Warning,
                    format!(
                        "{w} the system can drive the environment into a state where the safety assumptions allow no move"
                    ),
                    safety.clone(),
                )
                .with_example(self.state_in(&set).map(|s| format!("e.g. from {}", format_values(spec, &s, None)))),
            );
        }
        for &i in &justice {
            let e = self.bank.clauses[i].clone();
            let ok = self.env_can_comply(&[e])?;
            if let Some((w, set)) = where_(&ok) {
                blamed.push(vec![i]);
                out.push(
                    Finding::new(
                        spec,
                        "falsifiable_assumption",
                        Severity::Warning,
                        format!(
                            "{w} the system can keep the liveness assumption `{}` from ever holding again",
                            spec.clauses[i].display_name()
                        ),
                        vec![i],
                    )
                    .with_example(self.state_in(&set).map(|s| format!("e.g. from {}", format_values(spec, &s, None)))),
                );
            }
        }
        let mut clauses: Vec<usize> = safety.clone();
        clauses.extend(&justice);
        out.insert(
            0,
            Finding::new(
                spec,
                "not_well_separated",
                Severity::Warning,
                format!(
                    "the spec is not well-separated: {when} the system can force the environment to violate its assumptions, so a controller may win by doing that instead of meeting its guarantees"
                ),
                if blamed.is_empty() { clauses } else { blamed.concat() },
            ),
        );
        Ok(out)
    }

    /// The assumptions that make every controller win vacuously: one that is false
    /// everywhere (`assumption_never_holds`), or a set that no run satisfies
    /// (`assumptions_unsatisfiable`, with outputs free; contradicting initial assumptions
    /// are [`Context::cheap_checks`]' `init_assumptions_unsatisfiable`).
    #[doc(hidden)]
    pub fn vacuous_assumptions(&mut self) -> R<Vec<Finding>> {
        let spec = self.spec;
        let g = self.game;
        let mut out = Vec::new();
        let all_dom = self
            .bank
            .domain(Owner::Env, false)
            .and(&self.bank.domain(Owner::Env, true))
            .and(&self.bank.domain(Owner::Sys, false))
            .and(&self.bank.domain(Owner::Sys, true));
        // Assumptions that are false everywhere.
        for kind in [
            ClauseKind::EnvInit,
            ClauseKind::EnvSafety,
            ClauseKind::EnvJustice,
        ] {
            for i in self.clauses(kind) {
                if self.bank.clauses[i].and(&all_dom).is_false() {
                    out.push(Finding::new(
                        spec,
                        "assumption_never_holds",
                        Severity::Warning,
                        format!(
                            "the assumption `{}` never holds: every controller wins vacuously",
                            spec.clauses[i].display_name()
                        ),
                        vec![i],
                    ));
                }
            }
        }
        // No run satisfies all assumptions (outputs free).
        if !g.env_init.is_false() {
            let fair = self.fair_env(&g.env_justice)?;
            if g.env_init.and(&fair).is_false() {
                let mut cands = self.clauses(ClauseKind::EnvInit);
                cands.extend(self.clauses(ClauseKind::EnvSafety));
                cands.extend(self.clauses(ClauseKind::EnvJustice));
                // The smallest set of assumptions that already rules out every run.
                let mut core = cands.clone();
                let mut k = 0;
                while k < core.len() {
                    let mut trial = core.clone();
                    trial.remove(k);
                    if self.assumptions_unsat(&trial)? {
                        core = trial;
                    } else {
                        k += 1;
                    }
                }
                out.push(Finding::new(
                    spec,
                    "assumptions_unsatisfiable",
                    Severity::Warning,
                    format!(
                        "no run satisfies all the assumptions ({}): every controller wins vacuously",
                        clause_names_or(spec, &core, "")
                    ),
                    core,
                ));
            }
        }
        Ok(out)
    }

    /// Vacuity: assumptions that never hold or cannot all hold, guarantees that add nothing,
    /// alarms the guarantees leave free.
    #[doc(hidden)]
    pub fn vacuity(&mut self, winning: Option<&Bdd>) -> R<Vec<Finding>> {
        let spec = self.spec;
        let g = self.game;
        let mut out = self.vacuous_assumptions()?;
        let env_dom = self
            .bank
            .domain(Owner::Env, false)
            .and(&self.bank.domain(Owner::Env, true));
        // Implied guarantees.
        let env_ctx = {
            let mut r = env_dom.clone();
            for c in g.env_trans.clusters.iter() {
                r = r.and(&c.bdd);
                if r.size() > self.limit {
                    break;
                }
            }
            r
        };
        let sys_base = self
            .bank
            .domain(Owner::Sys, false)
            .and(&self.bank.domain(Owner::Sys, true));
        for kind in [ClauseKind::SysInit, ClauseKind::SysSafety] {
            let cs = self.clauses(kind);
            if cs.len() > 300 {
                continue;
            }
            let ctx = if kind == ClauseKind::SysInit {
                g.env_init.and(&self.bank.domain(Owner::Sys, false))
            } else {
                env_ctx
                    .and(&sys_base)
                    .and(&self.generated(ClauseKind::SysSafety))
            };
            // Latest first, so that of two equivalent clauses the first written is kept; a
            // clause found redundant is not used to explain others, so that all reported
            // clauses can be dropped together.
            let mut redundant: Vec<usize> = Vec::new();
            for &k in cs.iter().rev() {
                let others: Vec<usize> = cs
                    .iter()
                    .copied()
                    .filter(|&l| l != k && !redundant.contains(&l))
                    .collect();
                let neg = ctx.and_not(&self.bank.clauses[k]);
                if neg.is_false() {
                    redundant.push(k);
                    out.push(Finding::new(
                        spec,
                        "implied_guarantee",
                        Severity::Warning,
                        format!(
                            "the guarantee `{}` always holds (given the assumptions): it adds nothing",
                            spec.clauses[k].display_name()
                        ),
                        vec![k],
                    ));
                    continue;
                }
                let mut acc = neg.clone();
                for &l in &others {
                    acc = acc.and(&self.bank.clauses[l]);
                    if acc.is_false() || acc.size() > 1_000_000 {
                        break;
                    }
                }
                if !acc.is_false() {
                    continue;
                }
                let by = self.empty_core(&neg, &others);
                redundant.push(k);
                let mut cl = vec![k];
                cl.extend(&by);
                out.push(Finding::new(
                    spec,
                    "implied_guarantee",
                    Severity::Warning,
                    format!(
                        "the guarantee `{}` follows from {}: it adds nothing",
                        spec.clauses[k].display_name(),
                        clause_names_or(spec, &by, "")
                    ),
                    cl,
                ));
            }
        }
        // Liveness guarantees implied by another one, or holding in every reachable state.
        let js = self.clauses(ClauseKind::SysJustice);
        let reach = self.reachable().ok();
        for (pos, &k) in js.iter().enumerate() {
            let jk = &self.bank.clauses[k];
            if let Some(r) = &reach {
                if r.and_not(jk).is_false() {
                    out.push(Finding::new(
                        spec,
                        "implied_guarantee",
                        Severity::Warning,
                        format!(
                            "the liveness guarantee `{}` holds in every reachable state: it adds nothing",
                            spec.clauses[k].display_name()
                        ),
                        vec![k],
                    ));
                    continue;
                }
            }
            for (pos2, &l) in js.iter().enumerate() {
                if l == k {
                    continue;
                }
                let jl = &self.bank.clauses[l];
                let l_implies_k = jl.and_not(jk).and(&sys_base).is_false();
                let k_implies_l = jk.and_not(jl).and(&sys_base).is_false();
                if l_implies_k && (!k_implies_l || pos2 < pos) {
                    out.push(Finding::new(
                        spec,
                        "implied_guarantee",
                        Severity::Warning,
                        format!(
                            "the liveness guarantee `{}` follows from `{}` (wherever that holds, this holds): it adds nothing",
                            spec.clauses[k].display_name(),
                            spec.clauses[l].display_name()
                        ),
                        vec![k, l],
                    ));
                    break;
                }
            }
        }
        // Free alarms of a monitor.
        if spec.is_monitor {
            if let (Some(w), Some(reach)) = (winning, reach.as_ref()) {
                out.extend(self.free_alarms(w, reach)?);
            }
        }
        Ok(out)
    }

    fn assumptions_unsat(&self, keep: &[usize]) -> R<bool> {
        let g = self.game;
        let mut init = self.bank.domain(Owner::Env, false);
        let mut justice = Vec::new();
        let mut trans = self.bank.domain(Owner::Env, true);
        for (i, c) in self.spec.clauses.iter().enumerate() {
            if !(c.generated || keep.contains(&i)) || !c.kind.is_env() {
                continue;
            }
            let b = &self.bank.clauses[i];
            match c.kind {
                ClauseKind::EnvInit => init = init.and(b),
                ClauseKind::EnvSafety => trans = trans.and(b),
                _ => justice.push(b.clone()),
            }
        }
        if init.is_false() {
            return Ok(true);
        }
        let fair = self.fair_states(&trans, &justice)?;
        let _ = g;
        Ok(init.and(&fair).is_false())
    }

    fn fair_env(&self, justice: &[Bdd]) -> R<Bdd> {
        let mut trans = self.game.vars.mk_true();
        for c in &self.game.env_trans.clusters {
            trans = trans.and(&c.bdd);
        }
        self.fair_states(&trans, justice)
    }

    /// States with an infinite run under `trans` (outputs free) visiting every `justice`
    /// set infinitely often: `νZ. ∧_i μY. (E_i ∧ EX Z) ∨ EX Y`.
    fn fair_states(&self, trans: &Bdd, justice: &[Bdd]) -> R<Bdd> {
        let g = self.game;
        let primed: Vec<bool> = g
            .env_primed
            .iter()
            .zip(&g.sys_primed)
            .map(|(a, b)| *a || *b)
            .collect();
        let sys_dom = self.bank.domain(Owner::Sys, true);
        let ex = |s: &Bdd| -> R<Bdd> {
            self.poll()?;
            let t = g.prime(s).and(&sys_dom);
            Ok(crate::bdd::and_exists(trans, &t, &primed, self.limit)?)
        };
        let mut z = g.vars.mk_true();
        loop {
            let exz = ex(&z)?;
            let mut znew = exz.and(&z);
            for e in justice {
                let start = e.and(&exz);
                let mut y = g.vars.mk_false();
                loop {
                    let yn = start.or(&ex(&y)?);
                    if yn.iff(&y).is_true() {
                        break;
                    }
                    y = yn;
                }
                znew = znew.and(&y);
            }
            if znew.iff(&z).is_true() {
                return Ok(z);
            }
            z = znew;
        }
    }

    fn free_alarms(&self, winning: &Bdd, reach: &Bdd) -> R<Vec<Finding>> {
        let spec = self.spec;
        let g = self.game;
        let mut out = Vec::new();
        let wp = g.prime(winning);
        let env_moves = {
            let mut r = g.vars.mk_true();
            for c in &g.env_trans.clusters {
                r = r.and(&c.bdd);
            }
            r
        };
        for (v, var) in spec.vars_of(Owner::Sys) {
            if var.hidden || var.domain != crate::core::Domain::Bool {
                continue;
            }
            let bit = g.bdd_var(g.var_bits[v][0], true);
            let up = g.vars.mk_literal(bit, true);
            let can_raise = g.sys_trans.and_exists(&wp.and(&up), self.limit)?;
            let can_lower = g.sys_trans.and_exists(&wp.and_not(&up), self.limit)?;
            let free = can_raise
                .and(&can_lower)
                .and(&env_moves)
                .and(reach)
                .and(winning);
            if free.is_false() {
                continue;
            }
            let cur_set = crate::bdd::exists(&free, &g.env_primed, self.limit)?;
            let Some(s) = self.state_in(&cur_set) else {
                continue;
            };
            let sa = assignment(g, spec, &s, false, None);
            let x = pick_close(g, spec, &free.restrict(&sa), Owner::Env, true, &s, &[]);
            out.push(
                Finding::new(
                    spec,
                    "free_alarm",
                    Severity::Warning,
                    format!(
                        "the guarantees leave the alarm `{}` free: in a reachable state the monitor may raise it or not, so a synthesized monitor may raise it with no cause; define it, e.g. `always next({}) <-> ...`",
                        var.name, var.name
                    ),
                    Vec::new(),
                )
                .with_example(x.map(|x| {
                    format!(
                        "in the state {} with the input {}",
                        format_values(spec, &s, None),
                        format_values(spec, &x, Some(Owner::Env))
                    )
                })),
            );
            let last = out.last_mut().expect("pushed");
            last.span = var.span;
        }
        Ok(out)
    }
}
