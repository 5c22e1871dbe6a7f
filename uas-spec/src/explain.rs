//! Why a spec is unrealizable, in the spec's own words: a minimal set of conflicting
//! guarantees (the *unrealizable core*), the environment's winning play against it, and the
//! sanity checks that catch specs that are realizable for the wrong reason
//! ([`sanity`]: vacuity, well-separation, deadlocks).
//!
//! The core is found by delta debugging ([`ddmin`](ddmin::ddmin)) over the user's
//! guarantees: each candidate subset is checked by the engine with every assumption and every
//! generated definition kept. All clauses are encoded once ([`ClauseBdds`]) and every subset's
//! game is assembled from those BDDs, so a check costs one fixpoint and no encoding. Known
//! results prune the search by monotonicity: fewer guarantees are easier for the system, so a
//! subset of a realizable set is realizable and a superset of an unrealizable set is not.
//!
//! Assumptions are not part of the core of an unrealizable spec: dropping an assumption only
//! helps the environment, so every assumption could be dropped and the spec would stay
//! unrealizable. Their counterpart is [`assumption_core`]: for a realizable spec, the minimal
//! set of assumptions the controller needs.

mod conflict;
mod ddmin;
mod pick;
mod table;

pub mod counter;
pub mod degenerate;
pub mod sanity;

use crate::core::{ClauseKind, InitSemantics, Owner, Spec, VarId};
use crate::diag::Diagnostic;
use crate::encode::{ClauseBdds, EncodeOptions, Game, OrderChoice};
use crate::solve::{Solution, SolveOptions, Solver};
use crate::EngineError;
use conflict::{blocking_clauses, clause_names_or, Step};
use counter::{CounterStrategy, Play, PlayEnd};
use std::collections::HashMap;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

pub use conflict::is_state_invariant;
#[doc(hidden)]
pub use conflict::state_invariant;
pub use ddmin::ddmin;
pub use table::{plain_value, play_table, render_table};

/// Settings of the explanation; build them with [`ExplainOptions::default`] and the `with_`
/// methods.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct ExplainOptions {
    /// Variable order of the shared encoding.
    pub order: OrderChoice,
    /// Node budget (default: the spec's own, else the encoder's default).
    pub node_limit: Option<usize>,
    /// Compute the environment's winning play on the core.
    pub play: bool,
    /// Longest play before it is cut (plays loop much sooner in practice).
    pub max_play_steps: usize,
    /// Set from another thread to stop.
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Default for ExplainOptions {
    fn default() -> Self {
        ExplainOptions {
            order: OrderChoice::Auto,
            node_limit: None,
            play: true,
            max_play_steps: 1000,
            cancel: None,
        }
    }
}

/// Builders: `ExplainOptions::default().with_play(false)`.
impl ExplainOptions {
    /// These options with the variable order `order` for the shared encoding.
    pub fn with_order(mut self, order: OrderChoice) -> Self {
        self.order = order;
        self
    }

    /// These options with the node budget `nodes` (`None`: the spec's own, else the
    /// encoder's default).
    pub fn with_node_limit(mut self, nodes: Option<usize>) -> Self {
        self.node_limit = nodes;
        self
    }

    /// These options computing the environment's winning play on the core, or not.
    pub fn with_play(mut self, play: bool) -> Self {
        self.play = play;
        self
    }

    /// These options cutting a play after `steps` steps.
    pub fn with_max_play_steps(mut self, steps: usize) -> Self {
        self.max_play_steps = steps;
        self
    }

    /// These options with the flag that stops the explanation when set (`None`: never).
    pub fn with_cancel(mut self, cancel: Option<Arc<AtomicBool>>) -> Self {
        self.cancel = cancel;
        self
    }
}

/// A minimal set of guarantees that cannot all hold against the environment.
#[derive(Clone, Debug)]
pub struct UnrealizableCore {
    /// The core, as indices into [`Spec::clauses`], in source order. Removing any one of them
    /// makes the spec (with all assumptions) realizable.
    pub guarantees: Vec<usize>,
    /// The environment's winning play against the core, when asked for and computable.
    pub play: Option<Play>,
    /// Why there is no play, when there is none.
    pub play_missing: Option<String>,
    /// For a looping play, the liveness guarantee (index into [`Spec::clauses`]) that never
    /// holds in the loop.
    pub starved: Option<usize>,
    /// For a play that ends in a dead end, a minimal set of guarantees (indices into
    /// [`Spec::clauses`]) that no output satisfies after the environment's last move.
    pub dead_end: Vec<usize>,
    /// Realizability checks the search ran (cache hits not counted).
    pub checks: usize,
    /// Time to the core (without the play).
    pub core_time: Duration,
    /// Time of the play.
    pub play_time: Duration,
}

/// The assumptions a realizable spec needs.
#[derive(Clone, Debug)]
pub struct AssumptionCore {
    /// A minimal set of assumptions (indices into [`Spec::clauses`]) under which the spec is
    /// still realizable.
    pub needed: Vec<usize>,
    /// The user's assumptions that are not needed.
    pub unneeded: Vec<usize>,
    /// Realizability checks the search ran.
    pub checks: usize,
}

/// Whether a clause is one the user wrote and may be blamed for (not a generated definition).
fn user_clause(spec: &Spec, i: usize, env: bool) -> bool {
    let c = &spec.clauses[i];
    !c.generated && c.kind.is_env() == env
}

/// Realizability of clause subsets of one spec, over one shared encoding, with caching.
pub struct SubsetSolver<'s> {
    spec: &'s Spec,
    bank: ClauseBdds,
    cancel: Option<Arc<AtomicBool>>,
    cache: HashMap<Vec<bool>, bool>,
    /// Clause masks known realizable / unrealizable (for pruning by monotonicity).
    known: Vec<(Vec<bool>, bool)>,
    /// Number of fixpoints computed.
    pub checks: usize,
}

impl<'s> SubsetSolver<'s> {
    /// Encodes every clause of `spec` once.
    pub fn new(spec: &'s Spec, opts: &ExplainOptions) -> Result<Self, EngineError> {
        let mut eo = EncodeOptions {
            order: opts.order.clone(),
            cancel: opts.cancel.clone(),
            ..Default::default()
        };
        if let Some(l) = opts.node_limit.or(spec.node_limit) {
            eo.node_limit = l;
        }
        Ok(SubsetSolver {
            spec,
            bank: ClauseBdds::new(spec, &eo)?,
            cancel: opts.cancel.clone(),
            cache: HashMap::new(),
            known: Vec::new(),
            checks: 0,
        })
    }

    /// The per-clause BDDs.
    pub fn bank(&self) -> &ClauseBdds {
        &self.bank
    }

    /// The game of the clauses with `keep[i]`.
    pub fn game(&self, keep: &[bool]) -> Result<Game, EngineError> {
        Ok(self.bank.game(self.spec, |i| keep[i])?)
    }

    /// Whether the spec restricted to the clauses with `keep[i]` is realizable.
    pub fn realizable(&mut self, keep: &[bool]) -> Result<bool, EngineError> {
        if let Some(&r) = self.cache.get(keep) {
            return Ok(r);
        }
        // `a` is at least as hard for the system as `b` when it keeps every guarantee of `b`
        // and no assumption that `b` drops.
        let harder = |a: &[bool], b: &[bool]| {
            self.spec.clauses.iter().enumerate().all(|(i, c)| {
                if c.kind.is_env() {
                    !a[i] || b[i]
                } else {
                    !b[i] || a[i]
                }
            })
        };
        for (k, r) in &self.known {
            if *r && harder(k, keep) {
                return Ok(true);
            }
            if !*r && harder(keep, k) {
                return Ok(false);
            }
        }
        let game = self.game(keep)?;
        let cancel = self.cancel.as_deref();
        let sol = Solver::new(
            &game,
            SolveOptions {
                init: self.spec.init,
                cancel,
                ..Default::default()
            },
        )
        .solve()?;
        self.checks += 1;
        self.cache.insert(keep.to_vec(), sol.realizable);
        self.known.push((keep.to_vec(), sol.realizable));
        Ok(sol.realizable)
    }
}

/// The unrealizable core of `spec`, or `None` if `spec` is realizable.
pub fn unrealizable_core(
    spec: &Spec,
    opts: &ExplainOptions,
) -> Result<Option<UnrealizableCore>, EngineError> {
    let t0 = Instant::now();
    let mut solver = SubsetSolver::new(spec, opts)?;
    core_with(&mut solver, opts, t0)
}

/// The core, over an existing subset solver (`t0`: when the search started, for timing).
fn core_with(
    solver: &mut SubsetSolver<'_>,
    opts: &ExplainOptions,
    t0: Instant,
) -> Result<Option<UnrealizableCore>, EngineError> {
    let spec = solver.spec;
    let n = spec.clauses.len();
    if solver.realizable(&vec![true; n])? {
        return Ok(None);
    }
    let candidates: Vec<usize> = (0..n).filter(|&i| user_clause(spec, i, false)).collect();
    let keep_of = |subset: &[usize]| -> Vec<bool> {
        let mut keep: Vec<bool> = (0..n).map(|i| !user_clause(spec, i, false)).collect();
        for &i in subset {
            keep[i] = true;
        }
        keep
    };
    let mut core = ddmin(&candidates, |s| solver.realizable(&keep_of(s)).map(|r| !r))?;
    core.sort_unstable();
    let core_time = t0.elapsed();
    let mut out = UnrealizableCore {
        guarantees: core.clone(),
        play: None,
        play_missing: None,
        starved: None,
        dead_end: Vec::new(),
        checks: solver.checks,
        core_time,
        play_time: Duration::ZERO,
    };
    if opts.play {
        let t1 = Instant::now();
        let keep = keep_of(&core);
        match core_play(spec, solver, &keep, opts) {
            Ok((play, starved, dead_end)) => {
                out.play = Some(play);
                out.starved = starved;
                out.dead_end = dead_end;
            }
            Err(e) => out.play_missing = Some(e),
        }
        out.play_time = t1.elapsed();
    }
    Ok(Some(out))
}

/// The environment's play on the game of `keep`, with the clauses that explain its end.
fn core_play(
    spec: &Spec,
    solver: &SubsetSolver<'_>,
    keep: &[bool],
    opts: &ExplainOptions,
) -> Result<(Play, Option<usize>, Vec<usize>), String> {
    let game = solver.game(keep).map_err(|e| e.to_string())?;
    let init = spec.init;
    let cs = CounterStrategy::until(&game, opts.cancel.as_deref(), |w| {
        CounterStrategy::wins_initially(&game, init, w)
    })
    .map_err(|e| e.to_string())?;
    if !CounterStrategy::wins_initially(&game, init, cs.winning()) {
        return Err(
            "internal: the environment's fixpoint does not cover the initial states".into(),
        );
    }
    let invariant = state_invariant(spec, solver.bank(), &|i| keep[i]);
    let play = cs.play(spec, init, &invariant, opts.max_play_steps)?;
    let justice: Vec<usize> = spec
        .clauses_of(ClauseKind::SysJustice)
        .filter(|(i, _)| keep[*i])
        .map(|(i, _)| i)
        .collect();
    let bank = solver.bank();
    let (starved, dead_end) = match &play.end {
        PlayEnd::Loop { starved, .. } => (justice.get(*starved).copied(), Vec::new()),
        PlayEnd::DeadEnd { env } => {
            let last = play.steps.last().expect("a dead end follows a step");
            let blocked = Step::Next { prev: last, env };
            (
                None,
                blocking_clauses(spec, &game, bank, &|i| keep[i], blocked),
            )
        }
        PlayEnd::NoInitialOutput { env, committed } => {
            let blocked = Step::Initial {
                env,
                committed: committed.as_deref(),
            };
            (
                None,
                blocking_clauses(spec, &game, bank, &|i| keep[i], blocked),
            )
        }
        PlayEnd::Truncated => (None, Vec::new()),
    };
    Ok((play, starved, dead_end))
}

/// The assumptions a realizable spec needs, or `None` if it is unrealizable.
pub fn assumption_core(
    spec: &Spec,
    opts: &ExplainOptions,
) -> Result<Option<AssumptionCore>, EngineError> {
    let mut solver = SubsetSolver::new(spec, opts)?;
    assumptions_with(&mut solver)
}

fn assumptions_with(solver: &mut SubsetSolver<'_>) -> Result<Option<AssumptionCore>, EngineError> {
    let spec = solver.spec;
    let n = spec.clauses.len();
    if !solver.realizable(&vec![true; n])? {
        return Ok(None);
    }
    let candidates: Vec<usize> = (0..n).filter(|&i| user_clause(spec, i, true)).collect();
    let keep_of = |subset: &[usize]| -> Vec<bool> {
        let mut keep: Vec<bool> = (0..n).map(|i| !user_clause(spec, i, true)).collect();
        for &i in subset {
            keep[i] = true;
        }
        keep
    };
    let mut needed = ddmin(&candidates, |s| solver.realizable(&keep_of(s)))?;
    needed.sort_unstable();
    let unneeded = candidates
        .iter()
        .copied()
        .filter(|i| !needed.contains(i))
        .collect();
    Ok(Some(AssumptionCore {
        needed,
        unneeded,
        checks: solver.checks,
    }))
}

/// The checks that need no fixpoint ([`sanity::Context::cheap_checks`]: initial conditions,
/// deadlocks) on `game`, an encoding of all of `spec`'s clauses. A check that outgrows its
/// node budget (at most 4M nodes) is skipped and named in the second list.
pub fn cheap_checks(
    spec: &Spec,
    game: &Game,
    cancel: Option<&AtomicBool>,
) -> Result<(Vec<sanity::Finding>, Vec<String>), EngineError> {
    let eo = EncodeOptions {
        node_limit: game.node_limit,
        ..Default::default()
    };
    let bank = ClauseBdds::with_order(spec, &game.order, &eo)?;
    let mut ctx = sanity::Context::new(spec, &bank, game)
        .with_limit(game.node_limit.min(1 << 22))
        .with_cancel(cancel);
    match ctx.cheap_checks() {
        Ok(f) => Ok((f, Vec::new())),
        Err(crate::solve::SolveError::Cancelled) => Err(crate::solve::SolveError::Cancelled.into()),
        Err(e) => Ok((
            Vec::new(),
            vec![format!("initial-condition and deadlock checks: {e}")],
        )),
    }
}

/// For an unrealizable spec: an initial input from which the environment wins (no initial
/// output of the system lies in the winning region), as `(variable, value)` pairs of the env
/// variables in [`Spec::vars`] order. `None` when every initial input has a winning answer
/// (or the check outgrows the node budget).
pub fn losing_initial_input(
    spec: &Spec,
    game: &Game,
    solution: &Solution,
) -> Option<Vec<(VarId, i64)>> {
    let winning_init = crate::bdd::and_exists(
        &game.sys_init,
        &solution.winning,
        &game.sys_unprimed,
        game.node_limit,
    )
    .ok()?;
    let lost = game.env_init.and_not(&winning_init);
    let w = lost.sat_witness()?;
    Some(
        spec.vars_of(Owner::Env)
            .map(|(v, _)| (v, game.decode(v, false, &w)))
            .collect(),
    )
}

/// The warnings about a realizable spec's controller that `check` and `gr1!` give: every
/// controller wins vacuously because no run satisfies the assumptions
/// ([`sanity::Context::vacuous_assumptions`]), else the degenerate-controller warnings
/// ([`degenerate::degenerate_controller`]). `game` and `sol` are the spec's game and solution
/// (with the strategy memory). A check that outgrows its node budget (at most 4M nodes) is
/// skipped and named in the second list; an unrealizable spec has no warnings.
pub fn degenerate_checks(
    spec: &Spec,
    game: &Game,
    sol: &Solution,
    cancel: Option<&AtomicBool>,
) -> Result<(Vec<sanity::Finding>, Vec<String>), EngineError> {
    if !sol.realizable {
        return Ok((Vec::new(), Vec::new()));
    }
    let mut skipped = Vec::new();
    let mut note = |what: &str, e: crate::solve::SolveError| match e {
        crate::solve::SolveError::Cancelled => Err(EngineError::from(e)),
        e => {
            skipped.push(format!("{what}: {e}"));
            Ok(())
        }
    };
    let eo = EncodeOptions {
        node_limit: game.node_limit,
        ..Default::default()
    };
    let bank = ClauseBdds::with_order(spec, &game.order, &eo)?;
    let mut ctx = sanity::Context::new(spec, &bank, game)
        .with_limit(game.node_limit.min(1 << 22))
        .with_cancel(cancel);
    match ctx.vacuous_assumptions() {
        // Every controller wins: what it does says nothing more.
        Ok(f) if !f.is_empty() => {
            let shown = if degenerate::allows_vacuous(spec) {
                Vec::new()
            } else {
                f
            };
            return Ok((shown, skipped));
        }
        Ok(_) => {}
        Err(e) => note("vacuous-assumption checks", e)?,
    }
    match degenerate::degenerate_controller(spec, game, sol, cancel) {
        Ok(f) => Ok((f, skipped)),
        Err(e) => {
            note("degenerate-controller checks", e)?;
            Ok((Vec::new(), skipped))
        }
    }
}

/// Everything `uas-spec explain` says about one machine.
#[derive(Clone, Debug)]
pub struct Report {
    /// The verdict.
    pub realizable: bool,
    /// For an unrealizable spec, its core and play.
    pub core: Option<UnrealizableCore>,
    /// For a realizable spec, the assumptions it needs.
    pub assumptions: Option<AssumptionCore>,
    /// The sanity checks' findings.
    pub findings: Vec<sanity::Finding>,
    /// Checks that did not run, and why (node budget).
    pub skipped: Vec<String>,
}

/// Runs every explanation and sanity check on `spec`.
pub fn explain(spec: &Spec, opts: &ExplainOptions) -> Result<Report, EngineError> {
    let t0 = Instant::now();
    let mut solver = SubsetSolver::new(spec, opts)?;
    let all = vec![true; spec.clauses.len()];
    let game = solver.game(&all)?;
    let mut findings = Vec::new();
    let mut skipped = Vec::new();
    let mut note = |what: &str, e: crate::solve::SolveError| -> Result<(), EngineError> {
        match e {
            crate::solve::SolveError::Cancelled => Err(e.into()),
            e => {
                skipped.push(format!("{what}: {e}"));
                Ok(())
            }
        }
    };
    let sol = Solver::new(
        &game,
        SolveOptions {
            init: spec.init,
            early_stop: false,
            cancel: opts.cancel.as_deref(),
            ..Default::default()
        },
    )
    .solve()?;
    let mut ctx =
        sanity::Context::new(spec, solver.bank(), &game).with_cancel(opts.cancel.as_deref());
    match ctx.cheap_checks() {
        Ok(f) => findings.extend(f),
        Err(e) => note("initial-condition and deadlock checks", e)?,
    }
    match ctx.vacuity(sol.realizable.then_some(&sol.winning)) {
        Ok(f) => findings.extend(f),
        Err(e) => note("vacuity checks", e)?,
    }
    match ctx.well_separation() {
        Ok(f) => findings.extend(f),
        Err(e) => note("well-separation check", e)?,
    }
    drop(ctx);
    let vacuous = findings.iter().any(|f| {
        matches!(
            f.kind,
            "init_assumptions_unsatisfiable"
                | "assumption_never_holds"
                | "assumptions_unsatisfiable"
        )
    });
    if sol.realizable && !vacuous {
        match degenerate::degenerate_controller(spec, &game, &sol, opts.cancel.as_deref()) {
            Ok(f) => findings.extend(f),
            Err(e) => note("degenerate-controller checks", e)?,
        }
    }
    let (core, assumptions) = if sol.realizable {
        (None, assumptions_with(&mut solver)?)
    } else {
        (core_with(&mut solver, opts, t0)?, None)
    };
    Ok(Report {
        realizable: sol.realizable,
        core,
        assumptions,
        findings,
        skipped,
    })
}

impl Report {
    /// The long form, with diagnostics rendered against the source.
    pub fn render(&self, spec: &Spec, file: &str, source: &str) -> String {
        let mut out = format!(
            "{}: {}\n",
            spec.name,
            if self.realizable {
                "realizable"
            } else {
                "unrealizable"
            }
        );
        if let Some(core) = &self.core {
            for d in core.diagnostics(spec) {
                out.push_str(&d.render(file, source));
            }
            if let Some(why) = &core.play_missing {
                out.push_str(&format!("  (no play: {why})\n"));
            }
            out.push_str(&format!(
                "  core found with {} realizability checks in {:.3} s\n",
                core.checks,
                core.core_time.as_secs_f64()
            ));
        }
        if let Some(a) = &self.assumptions {
            let names = |is: &[usize]| clause_names_or(spec, is, "");
            if a.needed.is_empty() {
                out.push_str("  the controller needs none of the assumptions\n");
            } else {
                out.push_str(&format!(
                    "  the controller needs these assumptions: {}\n",
                    names(&a.needed)
                ));
            }
            if !a.unneeded.is_empty() {
                out.push_str(&format!("  realizable without: {}\n", names(&a.unneeded)));
            }
        }
        if self.findings.is_empty() {
            out.push_str("  sanity checks: nothing found (initial conditions, deadlocks, vacuity, well-separation, degenerate controller)\n");
        }
        for f in &self.findings {
            out.push_str(&f.diagnostic(spec).render(file, source));
        }
        for s in &self.skipped {
            out.push_str(&format!("  skipped: {s}\n"));
        }
        out
    }

    /// The report as JSON.
    pub fn to_json(&self, spec: &Spec) -> serde_json::Value {
        let names = |is: &[usize]| {
            is.iter()
                .map(|&i| spec.clauses[i].display_name())
                .collect::<Vec<_>>()
        };
        serde_json::json!({
            "machine": spec.name,
            "realizable": self.realizable,
            "unrealizable_core": self.core.as_ref().map(|c| c.to_json(spec)),
            "assumptions_needed": self.assumptions.as_ref().map(|a| names(&a.needed)),
            "assumptions_unneeded": self.assumptions.as_ref().map(|a| names(&a.unneeded)),
            "findings": self.findings.iter().map(|f| f.to_json(spec)).collect::<Vec<_>>(),
            "skipped": self.skipped,
        })
    }
}

impl UnrealizableCore {
    /// The names of the core's guarantees (labels, or kind and line).
    pub fn core_labels(&self, spec: &Spec) -> Vec<String> {
        self.guarantees
            .iter()
            .map(|&i| spec.clauses[i].display_name())
            .collect()
    }

    /// The core as compiler diagnostics: first the verdict at the machine, then one error
    /// per core clause at its span; the play is a note on the first.
    pub fn diagnostics(&self, spec: &Spec) -> Vec<Diagnostic> {
        let n = self.guarantees.len();
        let what = if spec.is_monitor {
            "monitor"
        } else {
            "specification"
        };
        let head = match n {
            0 => format!(
                "{what} `{}` is unrealizable even without its guarantees: the assumptions and the generated definitions conflict",
                spec.name
            ),
            1 => format!(
                "{what} `{}` is unrealizable: this guarantee cannot hold against the assumptions",
                spec.name
            ),
            _ => format!(
                "{what} `{}` is unrealizable: these {n} guarantees conflict",
                spec.name
            ),
        };
        let mut first = Diagnostic::error(spec.span, head);
        if n > 1 {
            first = first.with_note(
                format!(
                    "the core: {}; dropping any one of them makes the spec realizable",
                    clause_names_or(spec, &self.guarantees, "")
                ),
                None,
            );
        }
        if let Some(text) = self.render_play(spec) {
            first = first.with_note(text, None);
        }
        let mut out = vec![first];
        for &i in &self.guarantees {
            let c = &spec.clauses[i];
            let mut msg = format!(
                "`{}` ({}) is part of the conflict",
                c.display_name(),
                c.kind.describe()
            );
            if self.starved == Some(i) {
                msg.push_str(": the environment keeps it from ever holding again");
            } else if self.dead_end.contains(&i) {
                let step = self.play.as_ref().map_or(0, |p| p.steps.len());
                let others: Vec<usize> =
                    self.dead_end.iter().copied().filter(|&k| k != i).collect();
                msg.push_str(&format!(
                    ": at the play's dead end (step {step}) no output satisfies it{}",
                    if others.is_empty() {
                        String::new()
                    } else {
                        format!(" together with {}", clause_names_or(spec, &others, ""))
                    }
                ));
            }
            out.push(Diagnostic::error(c.span, msg));
        }
        out
    }

    /// The play as a table with a closing sentence, or `None` if there is no play.
    pub fn render_play(&self, spec: &Spec) -> Option<String> {
        let play = self.play.as_ref()?;
        let mut out = String::from("how the environment wins:\n");
        out.push_str(&play_table(spec, play));
        let name = |i: usize| format!("`{}`", spec.clauses[i].display_name());
        let last = play.steps.len().saturating_sub(1);
        let env_values = |vals: &[i64]| sanity::format_values(spec, vals, Some(Owner::Env));
        let blocked = |otherwise: &str| {
            let names = clause_names_or(spec, &self.dead_end, otherwise);
            if self.dead_end.len() > 1 {
                format!("{names} together")
            } else {
                names
            }
        };
        match &play.end {
            PlayEnd::Loop { start, .. } => {
                out.push_str(&format!(
                    "after step {last} the play returns to step {start} and repeats forever"
                ));
                if let Some(s) = self.starved {
                    out.push_str(&format!(
                        ": every assumption holds infinitely often, but {} never holds again",
                        name(s)
                    ));
                }
            }
            PlayEnd::DeadEnd { env } => out.push_str(&format!(
                "at step {} the environment moves to {}: a dead end, no output satisfies {}",
                play.steps.len(),
                env_values(env),
                blocked("the safety guarantees")
            )),
            PlayEnd::NoInitialOutput { env, committed } => {
                let what = "the initial guarantees and the state invariants";
                out.push_str(&match (committed, spec.init) {
                    (None, _) => format!(
                        "at step 0 the environment picks the initial input {}: a dead end, no initial output satisfies {}",
                        env_values(env),
                        blocked(what)
                    ),
                    (Some(y), InitSemantics::All) => format!(
                        "the initial conditions allow the initial state {}: a dead end, it violates {}",
                        sanity::format_values(spec, y, None),
                        blocked(what)
                    ),
                    (Some(y), _) => format!(
                        "the system commits to the initial output {}, the environment picks the initial input {}: a dead end, that output violates {}",
                        sanity::format_values(spec, y, Some(Owner::Sys)),
                        env_values(env),
                        blocked(what)
                    ),
                });
            }
            PlayEnd::Truncated => out.push_str("(the play was cut at its step budget)"),
        }
        Some(out)
    }

    /// The core and the play as JSON.
    pub fn to_json(&self, spec: &Spec) -> serde_json::Value {
        let clause = |i: usize| {
            let c = &spec.clauses[i];
            serde_json::json!({
                "name": c.display_name(),
                "label": c.label,
                "kind": c.kind,
                "line": c.span.line,
                "column": c.span.col + 1,
            })
        };
        let owner_json = |vals: &[i64], owner: Owner| {
            let mut m = serde_json::Map::new();
            for (v, var) in spec.vars_of(owner) {
                if !var.name.starts_with("__") {
                    m.insert(var.name.clone(), json_value(spec, v, vals[v]));
                }
            }
            serde_json::Value::Object(m)
        };
        let env_json = |vals: &[i64]| owner_json(vals, Owner::Env);
        let play = self.play.as_ref().map(|p| {
            let steps: Vec<serde_json::Value> = p
                .steps
                .iter()
                .map(|vals| {
                    let mut env = serde_json::Map::new();
                    let mut sys = serde_json::Map::new();
                    for (v, var) in spec.vars.iter().enumerate() {
                        if var.name.starts_with("__") {
                            continue;
                        }
                        let val = json_value(spec, v, vals[v]);
                        match var.owner {
                            Owner::Env => env.insert(var.name.clone(), val),
                            Owner::Sys => sys.insert(var.name.clone(), val),
                        };
                    }
                    serde_json::json!({ "env": env, "sys": sys })
                })
                .collect();
            let end = match &p.end {
                PlayEnd::Loop { start, .. } => serde_json::json!({
                    "kind": "loop",
                    "loop_start": start,
                    "never_holds": self.starved.map(clause),
                }),
                PlayEnd::DeadEnd { env } => serde_json::json!({
                    "kind": "dead_end",
                    "step": p.steps.len(),
                    "env_move": env_json(env),
                    "unsatisfiable": self.dead_end.iter().map(|&i| clause(i)).collect::<Vec<_>>(),
                }),
                PlayEnd::NoInitialOutput { env, committed } => serde_json::json!({
                    "kind": "no_initial_output",
                    "step": 0,
                    "env_move": env_json(env),
                    "committed": committed.as_ref().map(|y| owner_json(y, Owner::Sys)),
                    "unsatisfiable": self.dead_end.iter().map(|&i| clause(i)).collect::<Vec<_>>(),
                }),
                PlayEnd::Truncated => serde_json::json!({ "kind": "truncated" }),
            };
            serde_json::json!({ "steps": steps, "end": end })
        });
        serde_json::json!({
            "core": self.guarantees.iter().map(|&i| clause(i)).collect::<Vec<_>>(),
            "play": play,
            "play_missing": self.play_missing,
            "checks": self.checks,
            "core_seconds": self.core_time.as_secs_f64(),
            "play_seconds": self.play_time.as_secs_f64(),
        })
    }
}

fn json_value(spec: &Spec, v: usize, value: i64) -> serde_json::Value {
    match spec.vars[v].domain {
        crate::core::Domain::Bool => serde_json::Value::Bool(value != 0),
        crate::core::Domain::Int { .. } => serde_json::Value::from(value),
        crate::core::Domain::Enum(_) => serde_json::Value::from(plain_value(spec, v, value)),
    }
}
