//! The GR(1) fixpoint of Piterman, Pnueli and Sa'ar:
//!
//! ```text
//! Z = νZ. ∧_j μY. ∨_i νX. (J^s_j ∧ ◯Z) ∨ ◯Y ∨ (¬J^e_i ∧ ◯X)
//! ```
//!
//! where `◯S = ∀x'. ρe → ∃y'. ρs ∧ S'` is the controllable predecessor (the solver's `cox`).
//! The outer iteration updates `Z` after each goal (Gauss-Seidel), which reaches the same
//! greatest fixpoint in fewer passes, and stops as soon as every goal has been computed
//! with the final `Z` (goals computed after the last change of `Z` are not redone). Each innermost `νX` starts from the value it had at the
//! same goal, ring and assumption in the previous pass instead of from `true` (fixpoint
//! recycling: valid because `Z` only shrinks, so every `X` only shrinks). A goal's rings stop
//! growing as soon as they cover `Z` (`Z ∧ Y = Z` then, whatever rings would follow; the rings
//! still reach every state of `Z`, which is all the strategy needs). Controllable predecessors
//! are cached by their argument (`CoxCache`): a recycled `X` that did not change, or an
//! unchanged ring, asks for a predecessor computed in the previous pass. After every goal the
//! initial condition is checked against the current `Z`, an over-approximation of the winning
//! region: once it fails, the spec is unrealizable and the solver stops.
//!
//! The last computation of each goal, made with the final `Z`, records the rings `Y^j_r` and the sets
//! `X^j_{r,i}`: the memory from which the strategy (`strategy`) is built.

use crate::bdd::manager::{self, Manager, Ref};
use crate::bdd::NodeLimitExceeded;
use crate::core::InitSemantics;
use crate::encode::Game;
use biodivine_lib_bdd::Bdd;
use std::cell::RefCell;
use std::collections::{HashMap, VecDeque};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Why solving stopped without a verdict.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SolveError {
    /// A BDD exceeded the node budget.
    NodeLimit(NodeLimitExceeded),
    /// The caller asked to stop.
    Cancelled,
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolveError::NodeLimit(e) => e.fmt(f),
            SolveError::Cancelled => write!(f, "synthesis was interrupted"),
        }
    }
}

impl std::error::Error for SolveError {}

impl From<NodeLimitExceeded> for SolveError {
    fn from(e: NodeLimitExceeded) -> Self {
        SolveError::NodeLimit(e)
    }
}

/// Where the solver is, for progress displays.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Outer pass (1-based).
    pub pass: usize,
    /// Current liveness guarantee.
    pub goal: usize,
    /// Current ring.
    pub ring: usize,
    /// Nodes of the current `Z`.
    pub z_nodes: usize,
    /// Time since the start.
    pub elapsed: Duration,
}

/// Options of the solver; build them with [`SolveOptions::default`] and the `with_` methods.
#[non_exhaustive]
pub struct SolveOptions<'a> {
    /// Initial-state semantics.
    pub init: InitSemantics,
    /// Reuse innermost fixpoints across passes.
    pub recycle: bool,
    /// Stop as soon as the initial states are lost.
    pub early_stop: bool,
    /// Record the memory needed for strategy extraction.
    pub keep_memory: bool,
    /// Set from another thread (e.g. on Ctrl-C) to stop.
    pub cancel: Option<&'a AtomicBool>,
    /// Called now and then with the current position.
    pub progress: Option<&'a dyn Fn(Progress)>,
}

impl Default for SolveOptions<'_> {
    fn default() -> Self {
        SolveOptions {
            init: InitSemantics::ForallExists,
            recycle: true,
            early_stop: true,
            keep_memory: true,
            cancel: None,
            progress: None,
        }
    }
}

/// Builders: `SolveOptions::default().with_init(spec.init)`.
impl<'a> SolveOptions<'a> {
    /// These options with the initial-state semantics `init`.
    pub fn with_init(mut self, init: InitSemantics) -> Self {
        self.init = init;
        self
    }

    /// These options reusing innermost fixpoints across passes, or not.
    pub fn with_recycle(mut self, recycle: bool) -> Self {
        self.recycle = recycle;
        self
    }

    /// These options stopping as soon as the initial states are lost, or not.
    pub fn with_early_stop(mut self, early_stop: bool) -> Self {
        self.early_stop = early_stop;
        self
    }

    /// These options recording the memory needed for strategy extraction, or not.
    pub fn with_keep_memory(mut self, keep_memory: bool) -> Self {
        self.keep_memory = keep_memory;
        self
    }

    /// These options with the flag that stops the solver when set (`None`: never).
    pub fn with_cancel(mut self, cancel: Option<&'a AtomicBool>) -> Self {
        self.cancel = cancel;
        self
    }

    /// These options calling `progress` now and then with the current position (`None`:
    /// no progress reports).
    pub fn with_progress(mut self, progress: Option<&'a dyn Fn(Progress)>) -> Self {
        self.progress = progress;
        self
    }
}

/// Counters of one solver run.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SolveStats {
    /// Outer passes.
    pub passes: usize,
    /// Innermost fixpoint iterations.
    pub x_iterations: usize,
    /// Controllable-predecessor computations.
    pub cox_calls: usize,
    /// Of those, the ones answered from the cache (the same set was asked for before).
    pub cox_cached: usize,
    /// Most BDD nodes in use at once (all the game's BDDs share one node table).
    pub peak_nodes: usize,
    /// Nodes of the final `Z`.
    pub z_nodes: usize,
    /// Dynamic reorderings of the variables (sifting).
    pub reorderings: usize,
    /// Whether the run stopped early because the initial states were lost.
    pub stopped_early: bool,
    /// Wall time.
    #[serde(serialize_with = "ser_secs")]
    pub time: Duration,
}

fn ser_secs<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64())
}

/// The rings and inner fixpoints of one liveness guarantee, from the final pass.
#[doc(hidden)]
#[derive(Clone, Debug)]
pub struct GoalMemory {
    /// `Y_1 ⊆ Y_2 ⊆ ...`: states from which the goal can be forced within `r` rings.
    pub rings: Vec<Bdd>,
    /// `xs[r][i]`: the `νX` of ring `r` for liveness assumption `i`.
    pub xs: Vec<Vec<Bdd>>,
}

/// The outcome of solving a game.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Whether the system wins from the initial states.
    pub realizable: bool,
    /// The system's winning region (an over-approximation when `stats.stopped_early`).
    #[doc(hidden)]
    pub winning: Bdd,
    /// Strategy memory (realizable, and `keep_memory`).
    #[doc(hidden)]
    pub memory: Option<Vec<GoalMemory>>,
    /// Counters.
    pub stats: SolveStats,
}

/// A BDD held in the solver's [`Manager`]: retained while the handle lives.
struct B {
    m: Rc<RefCell<Manager>>,
    r: Ref,
}

impl Clone for B {
    fn clone(&self) -> B {
        self.m.borrow_mut().retain(self.r);
        B {
            m: self.m.clone(),
            r: self.r,
        }
    }
}

impl Drop for B {
    fn drop(&mut self) {
        // Not while the manager is borrowed (a panic inside an operation).
        if let Ok(mut m) = self.m.try_borrow_mut() {
            m.release(self.r);
        }
    }
}

impl PartialEq for B {
    fn eq(&self, o: &B) -> bool {
        self.r == o.r
    }
}

impl B {
    fn wrap(&self, r: Ref) -> B {
        self.m.borrow_mut().retain(r);
        B {
            m: self.m.clone(),
            r,
        }
    }
    /// `op` on the manager, after its maintenance (collection, reordering) between
    /// operations.
    fn op(
        &self,
        op: impl FnOnce(&mut Manager) -> Result<Ref, NodeLimitExceeded>,
    ) -> Result<B, NodeLimitExceeded> {
        let r = {
            let mut m = self.m.borrow_mut();
            m.maintain();
            op(&mut m)?
        };
        Ok(self.wrap(r))
    }
    fn and(&self, o: &B) -> Result<B, NodeLimitExceeded> {
        let (a, b) = (self.r, o.r);
        self.op(|m| m.and(a, b))
    }
    fn or(&self, o: &B) -> Result<B, NodeLimitExceeded> {
        let (a, b) = (self.r, o.r);
        self.op(|m| m.or(a, b))
    }
    fn not(&self) -> B {
        self.wrap(manager::negate_ref(self.r))
    }
    fn is_false(&self) -> bool {
        self.r == manager::ZERO
    }
    fn size(&self) -> usize {
        self.m.borrow_mut().size(self.r)
    }
}

/// One goal's rings and inner fixpoints, in the manager.
type Rounds = (Vec<B>, Vec<Vec<B>>);

/// The game's transition relation in the manager: the clusters with their quantification
/// schedule (cube ids), as [`crate::encode::Relation`].
struct MRelation {
    pre: Option<usize>,
    clusters: Vec<(B, usize)>,
}

impl MRelation {
    fn import(
        m: &Rc<RefCell<Manager>>,
        rel: &crate::encode::Relation,
    ) -> Result<MRelation, NodeLimitExceeded> {
        let mut mg = m.borrow_mut();
        let pre = rel
            .pre_quantify
            .iter()
            .any(|b| *b)
            .then(|| mg.cube(&rel.pre_quantify));
        let mut clusters = Vec::new();
        for c in &rel.clusters {
            let r = mg.import(&c.bdd)?;
            mg.retain(r);
            let cube = mg.cube(&c.quantify);
            clusters.push((r, cube));
        }
        drop(mg);
        Ok(MRelation {
            pre,
            clusters: clusters
                .into_iter()
                .map(|(r, cube)| (B { m: m.clone(), r }, cube))
                .collect(),
        })
    }

    /// `∃ primed. (∧ clusters) ∧ target`.
    fn and_exists(&self, target: &B) -> Result<B, NodeLimitExceeded> {
        let mut r = match self.pre {
            Some(q) => {
                let t = target.r;
                target.op(|m| m.exists(t, q))?
            }
            None => target.clone(),
        };
        for (c, q) in &self.clusters {
            if r.is_false() {
                return Ok(r);
            }
            let (a, b, q) = (c.r, r.r, *q);
            r = r.op(|m| m.and_exists(a, b, q))?;
        }
        Ok(r)
    }

    /// `∃ primed. (∧ clusters) ∧ ¬target`.
    fn and_not_exists(&self, target: &B) -> Result<B, NodeLimitExceeded> {
        self.and_exists(&target.not())
    }
}

/// A GR(1) solver over one [`Game`].
pub struct Solver<'g, 'o> {
    game: &'g Game,
    opts: SolveOptions<'o>,
    stats: SolveStats,
    start: Instant,
    last_progress: Instant,
    m: Rc<RefCell<Manager>>,
    env_trans: MRelation,
    sys_trans: MRelation,
    env_init: B,
    sys_init: B,
    sys_justice: Vec<B>,
    env_justice: Vec<B>,
    sys_unprimed: usize,
    env_unprimed: usize,
    cache: CoxCache,
    /// An import failed (over the node budget): reported by [`Solver::solve`].
    import_error: Option<NodeLimitExceeded>,
}

/// Entries of the cache of controllable predecessors.
const COX_CACHE_ENTRIES: usize = 1 << 12;

/// Controllable predecessors computed so far, by their argument (a node of the shared table,
/// so equal sets are equal refs).
///
/// The same set recurs: a recycled `νX` that did not change is the set whose predecessor
/// ended its fixpoint in the previous pass, and an unchanged ring recurs in the next pass. The
/// cache holds at most [`COX_CACHE_ENTRIES`] and forgets the oldest entries first.
struct CoxCache {
    entries: HashMap<Ref, (B, B)>,
    fifo: VecDeque<Ref>,
}

impl CoxCache {
    fn get(&self, arg: &B) -> Option<B> {
        self.entries.get(&arg.r).map(|(_, r)| r.clone())
    }

    fn put(&mut self, arg: &B, result: &B) {
        while self.entries.len() >= COX_CACHE_ENTRIES {
            let Some(old) = self.fifo.pop_front() else {
                break;
            };
            self.entries.remove(&old);
        }
        if self
            .entries
            .insert(arg.r, (arg.clone(), result.clone()))
            .is_none()
        {
            self.fifo.push_back(arg.r);
        }
    }
}

/// Nodes in use past which the first dynamic reordering runs (then at each doubling).
const FIRST_REORDER_NODES: usize = 100_000;

impl<'g, 'o> Solver<'g, 'o> {
    /// A solver for `game`.
    pub fn new(game: &'g Game, opts: SolveOptions<'o>) -> Self {
        let now = Instant::now();
        let m = Rc::new(RefCell::new(Manager::new(
            game.vars.num_vars() as usize,
            game.node_limit,
        )));
        let mut import_error = None;
        let mut import = |b: &Bdd| -> B {
            let r = match m.borrow_mut().import(b) {
                Ok(r) => r,
                Err(e) => {
                    import_error = Some(e);
                    manager::ZERO
                }
            };
            m.borrow_mut().retain(r);
            B { m: m.clone(), r }
        };
        let env_init = import(&game.env_init);
        let sys_init = import(&game.sys_init);
        let sys_justice = game.sys_justice.iter().map(&mut import).collect();
        let env_justice = game.env_justice.iter().map(&mut import).collect();
        let empty = || MRelation {
            pre: None,
            clusters: Vec::new(),
        };
        let mut relation = |r: &crate::encode::Relation| match MRelation::import(&m, r) {
            Ok(r) => r,
            Err(e) => {
                import_error = Some(e);
                empty()
            }
        };
        let env_trans = relation(&game.env_trans);
        let sys_trans = relation(&game.sys_trans);
        let (sys_unprimed, env_unprimed) = {
            let mut mg = m.borrow_mut();
            (mg.cube(&game.sys_unprimed), mg.cube(&game.env_unprimed))
        };
        {
            let mut mg = m.borrow_mut();
            let start = mg.nodes_in_use().saturating_mul(8).max(FIRST_REORDER_NODES);
            mg.enable_reordering(start);
        }
        Solver {
            game,
            opts,
            stats: SolveStats::default(),
            start: now,
            last_progress: now,
            m,
            env_trans,
            sys_trans,
            env_init,
            sys_init,
            sys_justice,
            env_justice,
            sys_unprimed,
            env_unprimed,
            cache: CoxCache {
                entries: HashMap::new(),
                fifo: VecDeque::new(),
            },
            import_error,
        }
    }

    fn constant(&self, value: bool) -> B {
        let r = if value { manager::ONE } else { manager::ZERO };
        self.m.borrow_mut().retain(r);
        B {
            m: self.m.clone(),
            r,
        }
    }

    fn tick(&mut self, pass: usize, goal: usize, ring: usize, z: &B) -> Result<(), SolveError> {
        if let Some(c) = self.opts.cancel {
            if c.load(Ordering::Relaxed) {
                return Err(SolveError::Cancelled);
            }
        }
        if let Some(p) = self.opts.progress {
            let now = Instant::now();
            if now.duration_since(self.last_progress) >= Duration::from_millis(100) {
                self.last_progress = now;
                p(Progress {
                    pass,
                    goal,
                    ring,
                    z_nodes: z.size(),
                    elapsed: now.duration_since(self.start),
                });
            }
        }
        Ok(())
    }

    /// The controllable predecessor `∀x'. ρe → ∃y'. ρs ∧ S'`.
    fn cox(&mut self, s: &B) -> Result<B, SolveError> {
        self.stats.cox_calls += 1;
        if s.is_false() {
            // Still winning where the environment has no legal move.
            let no_move = self.env_trans.and_exists(&self.constant(true))?;
            return Ok(no_move.not());
        }
        if let Some(r) = self.cache.get(s) {
            self.stats.cox_cached += 1;
            return Ok(r);
        }
        let t = s.r;
        let sp = s.op(|m| m.shift(t, true))?;
        let sys = self.sys_trans.and_exists(&sp)?;
        let bad = self.env_trans.and_not_exists(&sys)?;
        let r = bad.not();
        self.cache.put(s, &r);
        Ok(r)
    }

    /// Whether the initial condition holds against the state set `z`.
    fn init_ok(&self, z: &B) -> Result<bool, SolveError> {
        let (ei, si, zr) = (self.env_init.r, self.sys_init.r, z.r);
        let ok = match self.opts.init {
            InitSemantics::ForallExists => {
                let q = self.sys_unprimed;
                let t = z.op(|m| m.and_exists(si, zr, q))?;
                let tr = t.r;
                z.op(|m| m.and_not(ei, tr))?.is_false()
            }
            InitSemantics::ExistsForall => {
                // ∃y ∀x. θe → θs ∧ z
                let q = self.env_unprimed;
                let good = z.op(|m| {
                    let sz = m.and(si, zr)?;
                    m.or(manager::negate_ref(ei), sz)
                })?;
                let g = good.r;
                let bad_for_y = z.op(|m| m.exists(manager::negate_ref(g), q))?;
                // Some y has no bad x (and θe is satisfiable, otherwise anything goes).
                !bad_for_y.not().is_false()
            }
            InitSemantics::All => z
                .op(|m| {
                    let a = m.and(ei, si)?;
                    m.and_not(a, zr)
                })?
                .is_false(),
        };
        Ok(ok)
    }

    /// Runs the fixpoint.
    pub fn solve(mut self) -> Result<Solution, SolveError> {
        if let Some(e) = self.import_error.take() {
            return Err(SolveError::NodeLimit(e));
        }
        let m = self.sys_justice.len();
        let n = self.env_justice.len();
        debug_assert!(m > 0 && n > 0);
        let not_env_j: Vec<B> = self.env_justice.iter().map(|j| j.not()).collect();
        let env_stuck = self.cox(&self.constant(false))?;
        let mut z = self.constant(true);
        let mut recycled: Vec<Vec<Vec<B>>> = vec![Vec::new(); m];
        let mut memory: Vec<Option<Rounds>> = vec![None; m];
        let mut cox_z: Option<B> = None;
        // Goals are taken round-robin; the fixpoint is reached once `m` goals in a row leave
        // `Z` unchanged, since then every goal's rings were computed with the final `Z`. A
        // goal computed after the last change of `Z` is not recomputed.
        let mut unchanged = 0;
        let mut j = 0;
        let mut pass = 1;
        while unchanged < m {
            self.stats.passes = pass;
            let justice = self.sys_justice[j].clone();
            if cox_z.is_none() {
                cox_z = Some(self.cox(&z)?);
            }
            let goal = justice.and(cox_z.as_ref().expect("computed"))?;
            let mut y = self.constant(false);
            let mut rings = Vec::new();
            let mut xs: Vec<Vec<B>> = Vec::new();
            let mut r = 0;
            // Whether the last X round only confirmed the final ring (and is dropped).
            let mut repeated = false;
            loop {
                self.tick(pass, j, r, &z)?;
                // `◯∅` (the states where the environment has no legal move) is not empty in
                // general; it never changes, so it is computed once.
                let start = if r == 0 {
                    goal.or(&env_stuck)?
                } else {
                    goal.or(&self.cox(&y)?)?
                };
                let mut ynew = self.constant(false);
                let mut xr = Vec::with_capacity(n);
                for (i, nj) in not_env_j.iter().enumerate() {
                    let mut x = if self.opts.recycle {
                        recycled[j]
                            .get(r)
                            .and_then(|v| v.get(i))
                            .cloned()
                            .unwrap_or_else(|| self.constant(true))
                    } else {
                        self.constant(true)
                    };
                    loop {
                        self.tick(pass, j, r, &z)?;
                        self.stats.x_iterations += 1;
                        let xn = if nj.is_false() {
                            start.clone()
                        } else {
                            start.or(&nj.and(&self.cox(&x)?)?)?
                        };
                        if xn == x {
                            break;
                        }
                        x = xn;
                        if nj.is_false() {
                            break;
                        }
                    }
                    ynew = ynew.or(&x)?;
                    xr.push(x);
                }
                let done = ynew == y;
                xs.push(xr);
                if done {
                    repeated = true;
                    break;
                }
                y = ynew;
                rings.push(y.clone());
                r += 1;
                let (zr, yr) = (z.r, y.r);
                if z.op(|mg| mg.and_not(zr, yr))?.is_false() {
                    // The rings cover `Z`: `Z ∧ Y = Z` whatever rings would follow.
                    break;
                }
            }
            if self.opts.recycle {
                recycled[j] = xs.clone();
            }
            if repeated {
                xs.pop();
            }
            let znew = z.and(&y)?;
            if znew == z {
                unchanged += 1;
            } else {
                unchanged = 0;
                z = znew;
                cox_z = None;
                if self.opts.early_stop && !self.init_ok(&z)? {
                    self.stats.stopped_early = true;
                    return Ok(self.finish(false, z, None));
                }
            }
            if self.opts.keep_memory {
                memory[j] = Some((rings, xs));
            }
            j += 1;
            if j == m {
                j = 0;
                pass += 1;
            }
        }
        let ok = self.init_ok(&z)?;
        let mem = if ok && self.opts.keep_memory {
            Some(
                memory
                    .into_iter()
                    .map(|g| g.expect("every goal was computed"))
                    .collect(),
            )
        } else {
            None
        };
        Ok(self.finish(ok, z, mem))
    }

    /// The solution, its sets exported to the game's variable order.
    fn finish(mut self, realizable: bool, z: B, memory: Option<Vec<Rounds>>) -> Solution {
        drop(std::mem::take(&mut self.cache.entries));
        self.stats.z_nodes = z.size();
        let vars = &self.game.vars;
        let mut mg = self.m.borrow_mut();
        mg.restore_order();
        let st = mg.stats();
        self.stats.peak_nodes = st.peak_nodes;
        self.stats.reorderings = st.reorderings;
        let winning = mg.export(z.r, vars);
        let memory = memory.map(|goals| {
            goals
                .into_iter()
                .map(|(rings, xs)| GoalMemory {
                    rings: rings.iter().map(|b| mg.export(b.r, vars)).collect(),
                    xs: xs
                        .iter()
                        .map(|row| row.iter().map(|b| mg.export(b.r, vars)).collect())
                        .collect(),
                })
                .collect()
        });
        drop(mg);
        self.stats.time = self.start.elapsed();
        Solution {
            realizable,
            winning,
            memory,
            stats: self.stats.clone(),
        }
    }
}

/// Solves a game with default options except the initial semantics.
pub fn solve(game: &Game, init: InitSemantics) -> Result<Solution, SolveError> {
    Solver::new(
        game,
        SolveOptions {
            init,
            ..Default::default()
        },
    )
    .solve()
}
