//! Winning strategies: the symbolic one (the fixpoint memory of the final pass, walked on
//! demand) and the explicit Mealy machine built from it, with JSON and DOT output.
//!
//! The strategy is memoryless plus a goal counter `j`. In a state `s` of the Mealy machine
//! (all variables' values and `j`), after the environment's move `x'` the system picks `y'`
//! by the first rule that has a legal move:
//! 1. `s` satisfies guarantee `j`: move into the winning region and advance `j`;
//! 2. `s` lies in ring `r > 1` of goal `j`: move into ring `r - 1`;
//! 3. `s` lies in `X^j_{r,i}` for the smallest such `i` (then `s` violates assumption `i`):
//!    stay in `X^j_{r,i}`.
//!
//! The measure (ring, assumption index) never grows, and falls on every rule-2 move, so a play
//! that never reaches guarantee `j` must stay in one `X^j_{r,i}` forever, violating assumption
//! `i` there. This is the standard construction of Piterman, Pnueli and Sa'ar.
//!
//! Among the moves a rule allows, the controller takes the *least* one: the system's bits in
//! BDD order, each 0 when some allowed move has it 0 (`least_choice`). The explicit machine
//! ([`Symbolic::step`]) and the emitted symbolic table (`uas_runtime::table`) choose this
//! way, so both encodings of a strategy are the same controller; [`Controller`] is that
//! controller as BDDs, with its reachable states by image computation.

use crate::bdd::NodeLimitExceeded;
use crate::core::{InitSemantics, Owner, Spec, VarId};
use crate::encode::Game;
use crate::solve::{GoalMemory, Solution};
use biodivine_lib_bdd::{Bdd, BddValuation, BddVariable};
use std::collections::{HashMap, VecDeque};
use std::fmt::Write as _;

/// The symbolic strategy: the winning region and, for each guarantee, its rings and inner
/// fixpoints, over the game's BDD variables.
#[derive(Clone, Debug)]
pub struct Symbolic<'g> {
    /// The game.
    #[doc(hidden)]
    pub game: &'g Game,
    /// The winning region.
    #[doc(hidden)]
    pub winning: Bdd,
    /// Per guarantee, the memory of the final fixpoint pass.
    #[doc(hidden)]
    pub goals: Vec<GoalMemory>,
    /// Initial-state semantics.
    pub init: InitSemantics,
}

/// Statistics of a symbolic strategy.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SymbolicStats {
    /// Liveness guarantees (goal counter values).
    pub goals: usize,
    /// Rings per goal.
    pub rings: Vec<usize>,
    /// Total BDD nodes of the stored sets (each stored separately).
    pub nodes: usize,
}

/// Why an explicit strategy could not be built.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ExtractError {
    /// The machine exceeded the state budget.
    TooLarge {
        /// The budget.
        limit: usize,
    },
    /// The spec is unrealizable; there is no strategy.
    Unrealizable,
    /// A state had no move; this indicates a bug in the solver.
    Internal(String),
}

impl std::fmt::Display for ExtractError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExtractError::TooLarge { limit } => write!(
                f,
                "the explicit strategy has more than {limit} states or transitions; raise the budget with `--max-states`"
            ),
            ExtractError::Unrealizable => write!(f, "the spec is unrealizable: there is no strategy"),
            ExtractError::Internal(m) => write!(f, "internal error in strategy extraction: {m}"),
        }
    }
}

impl std::error::Error for ExtractError {}

impl<'g> Symbolic<'g> {
    /// The symbolic strategy of a realizable solution.
    pub fn new(game: &'g Game, sol: &Solution, init: InitSemantics) -> Result<Self, ExtractError> {
        match (&sol.memory, sol.realizable) {
            (Some(m), true) => Ok(Symbolic {
                game,
                winning: sol.winning.clone(),
                goals: m.clone(),
                init,
            }),
            _ => Err(ExtractError::Unrealizable),
        }
    }

    /// Sizes of the stored sets.
    pub fn stats(&self) -> SymbolicStats {
        let nodes = self.winning.size()
            + self
                .goals
                .iter()
                .map(|g| {
                    g.rings.iter().map(|b| b.size()).sum::<usize>()
                        + g.xs.iter().flatten().map(|b| b.size()).sum::<usize>()
                })
                .sum::<usize>();
        SymbolicStats {
            goals: self.goals.len(),
            rings: self.goals.iter().map(|g| g.rings.len()).collect(),
            nodes,
        }
    }

    fn assignment(
        &self,
        spec_vals: &[i64],
        primed: bool,
        who: Option<Owner>,
        spec: &Spec,
    ) -> Vec<(BddVariable, bool)> {
        let mut a = Vec::new();
        for (v, var) in spec.vars.iter().enumerate() {
            if who.is_some_and(|o| o != var.owner) {
                continue;
            }
            a.extend(self.game.encode_value(v, primed, spec_vals[v]));
        }
        a
    }

    fn holds(&self, set: &Bdd, assignment: &[(BddVariable, bool)]) -> bool {
        set.restrict(assignment).is_true()
    }

    /// A system move from `cur` (all variables) after env move `env_next` (env variables'
    /// next values; sys entries ignored) into the state set `target`, if there is one.
    fn pick(&self, spec: &Spec, cur: &[i64], env_next: &[i64], target: &Bdd) -> Option<Vec<i64>> {
        let g = self.game;
        let mut fixed = self.assignment(cur, false, None, spec);
        fixed.extend(self.assignment(env_next, true, Some(Owner::Env), spec));
        let mut acc = g.prime(target).restrict(&fixed);
        if acc.is_false() {
            return None;
        }
        for c in &g.sys_trans.clusters {
            acc = acc.and(&c.bdd.restrict(&fixed));
            if acc.is_false() {
                return None;
            }
        }
        let w = least_witness(&acc, &g.sys_primed)?;
        let mut next = env_next.to_vec();
        for (v, var) in spec.vars.iter().enumerate() {
            if var.owner == Owner::Sys {
                next[v] = g.decode(v, true, &w);
            }
        }
        Some(next)
    }

    /// An initial state for the initial env values `env` (other entries ignored): the first
    /// winning initial output, or `None` if `env` violates the initial assumption or no
    /// winning output exists (under [`InitSemantics::ExistsForall`] the output is the same
    /// for every input; under [`InitSemantics::All`] any allowed output is winning).
    pub fn initial(&self, spec: &Spec, env: &[i64]) -> Option<Vec<i64>> {
        let g = self.game;
        let xa = self.assignment(env, false, Some(Owner::Env), spec);
        if g.env_init.restrict(&xa).is_false() {
            return None;
        }
        let good = g.sys_init.and(&self.winning);
        let set = match self.init {
            InitSemantics::ExistsForall => {
                let all = g.env_init.imp(&good);
                let bad = crate::bdd::exists(&all.not(), &g.env_unprimed, g.node_limit).ok()?;
                bad.not()
            }
            _ => good.restrict(&xa),
        };
        let w = least_witness(&set.restrict(&xa), &g.sys_unprimed)?;
        let mut vals = env.to_vec();
        for (v, var) in spec.vars.iter().enumerate() {
            if var.owner == Owner::Sys {
                vals[v] = g.decode(v, false, &w);
            }
        }
        Some(vals)
    }

    /// The system's next values and the next goal, by the rules in the module documentation.
    pub fn step(
        &self,
        spec: &Spec,
        cur: &[i64],
        goal: usize,
        env_next: &[i64],
    ) -> Option<(Vec<i64>, usize)> {
        let state = self.assignment(cur, false, None, spec);
        let mem = &self.goals[goal];
        let m = self.goals.len();
        if self.holds(&self.game.sys_justice[goal], &state) {
            if let Some(n) = self.pick(spec, cur, env_next, &self.winning) {
                return Some((n, (goal + 1) % m));
            }
        }
        let r = mem.rings.iter().position(|y| self.holds(y, &state))?;
        if r > 0 {
            if let Some(n) = self.pick(spec, cur, env_next, &mem.rings[r - 1]) {
                return Some((n, goal));
            }
        }
        let i = mem.xs[r].iter().position(|x| self.holds(x, &state))?;
        self.pick(spec, cur, env_next, &mem.xs[r][i])
            .map(|n| (n, goal))
    }

    /// Whether the environment may move from `cur` to `env_next` (all safety assumptions).
    pub fn env_allows(&self, spec: &Spec, cur: &[i64], env_next: &[i64]) -> bool {
        let mut fixed = self.assignment(cur, false, None, spec);
        fixed.extend(self.assignment(env_next, true, Some(Owner::Env), spec));
        // Assumptions mention no primed sys variable, so each cluster restricts to a constant.
        self.game
            .env_trans
            .clusters
            .iter()
            .all(|c| c.bdd.restrict(&fixed).is_true())
    }
}

/// The moves of the strategy for one liveness guarantee, as relations over the current state,
/// the inputs' next values and the outputs' next values.
#[derive(Clone, Debug)]
pub(crate) struct GoalMoves {
    /// The moves rules 1 to 3 allow, each rule where the earlier ones allow none.
    pub rel: Bdd,
    /// Over the current state and the inputs' next values: rule 1 has a move (the guarantee
    /// holds), so the goal counter advances.
    pub advance: Bdd,
}

impl Symbolic<'_> {
    /// The initial states the controller may start in, over the current variables: the winning
    /// initial states allowed by both initial conditions (under `exists_forall`, with an output
    /// that is winning for every allowed input).
    pub(crate) fn initial_relation(&self) -> Result<Bdd, NodeLimitExceeded> {
        let g = self.game;
        let good = g.sys_init.and(&self.winning);
        Ok(match self.init {
            InitSemantics::ExistsForall => {
                let all = g.env_init.imp(&good);
                let bad = crate::bdd::exists(&all.not(), &g.env_unprimed, g.node_limit)?;
                g.env_init.and(&bad.not())
            }
            _ => g.env_init.and(&good),
        })
    }

    /// The moves of the strategy for guarantee `j` (rules 1 to 3 of the module documentation).
    pub(crate) fn goal_moves(&self, j: usize) -> Result<GoalMoves, NodeLimitExceeded> {
        self.goal_moves_within(j, &self.game.vars.mk_true())
    }

    /// [`Symbolic::goal_moves`] where `within` holds (over the current variables and the
    /// inputs' next values), and nothing elsewhere: the rules decide state by state, so the
    /// moves are the same there, and the BDDs no larger than `within` needs.
    pub(crate) fn goal_moves_within(
        &self,
        j: usize,
        within: &Bdd,
    ) -> Result<GoalMoves, NodeLimitExceeded> {
        let g = self.game;
        let limit = g.node_limit;
        let exists = |b: &Bdd| crate::bdd::exists(b, &g.sys_primed, limit);
        let mut t = within.clone();
        for c in &g.sys_trans.clusters {
            t = t.and(&c.bdd);
            if t.size() > limit {
                return Err(NodeLimitExceeded { limit });
            }
        }
        let mem = &self.goals[j];
        let justice = g
            .sys_justice
            .get(j)
            .cloned()
            .unwrap_or_else(|| g.vars.mk_true());
        // Rule 1: the goal holds; move into the winning region and advance.
        let m1 = justice.and(&t).and(&g.prime(&self.winning));
        let can1 = exists(&m1)?;
        let mut rel = m1;
        let mut covered = can1.clone();
        // Rule 2: from ring r > 0 into ring r - 1.
        let mut exact = Vec::new();
        let mut prev = g.vars.mk_false();
        for ring in &mem.rings {
            exact.push(ring.and(&prev.not()));
            prev = prev.or(ring);
        }
        // Only the rings that meet `within` contribute (all of them when it is `true`).
        let meets: Vec<bool> = exact.iter().map(|ex| !ex.and(&t).is_false()).collect();
        for (r, ex) in exact.iter().enumerate().skip(1) {
            if !meets[r] {
                continue;
            }
            let m2 = ex
                .and(&covered.not())
                .and(&t)
                .and(&g.prime(&mem.rings[r - 1]));
            covered = covered.or(&exists(&m2)?);
            rel = rel.or(&m2);
        }
        // Rule 3: stay in the first X of the state's ring.
        for (r, xs) in mem.xs.iter().enumerate() {
            let Some(ex_r) = exact.get(r) else { break };
            if !meets[r] {
                continue;
            }
            let mut prev_x = g.vars.mk_false();
            for x in xs {
                let m3 = ex_r
                    .and(x)
                    .and(&prev_x.not())
                    .and(&covered.not())
                    .and(&t)
                    .and(&g.prime(x));
                rel = rel.or(&m3);
                prev_x = prev_x.or(x);
            }
        }
        Ok(GoalMoves { rel, advance: can1 })
    }
}

/// The least satisfying valuation of `set` over the BDD variables of `mask`: in BDD order,
/// each variable 0 when the set allows it given the earlier ones (other variables as
/// `set` has them after those choices; `set` should not depend on them).
fn least_witness(set: &Bdd, mask: &[bool]) -> Option<BddValuation> {
    let mut acc = set.clone();
    if acc.is_false() {
        return None;
    }
    let mut chosen = Vec::new();
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let v = BddVariable::from_index(i);
        let zero = acc.restrict(&[(v, false)]);
        let one = zero.is_false();
        acc = if one {
            acc.restrict(&[(v, true)])
        } else {
            zero
        };
        chosen.push((v, one));
    }
    // `acc` no longer mentions the chosen variables: write them into a witness of the rest.
    let mut w = acc.sat_witness()?;
    for (v, value) in chosen {
        w.set_value(v, value);
    }
    Some(w)
}

/// The controller's choice among the moves of `rel`, as a relation that leaves exactly one
/// value of the `mask` variables for every value of the others that has a move: in BDD order,
/// each variable 0 when some move has it 0 given the earlier choices (the lexicographically
/// least move). This is how the explicit machine and the emitted table pick.
pub(crate) fn least_choice(
    vars: &biodivine_lib_bdd::BddVariableSet,
    rel: &Bdd,
    mask: &[bool],
    limit: usize,
) -> Result<Bdd, NodeLimitExceeded> {
    let bits: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
    let mut f = rel.clone();
    for (k, &b) in bits.iter().enumerate() {
        let v = BddVariable::from_index(b);
        let later: Vec<bool> = (0..mask.len())
            .map(|i| mask[i] && bits[k + 1..].contains(&i))
            .collect();
        let can0 = crate::bdd::exists(&f.restrict(&[(v, false)]), &later, limit)?;
        // The variable is 1 only where no move has it 0.
        f = f.and_not(&vars.mk_var(v).and(&can0));
        if f.size() > limit {
            return Err(NodeLimitExceeded { limit });
        }
    }
    Ok(f)
}

/// The synthesized controller as BDDs: where it starts and, per goal, the one move it makes
/// from each state after each input (the least allowed move, see [`least_choice`]). It is the
/// controller that `gr1!` emits, in either encoding, and what `uas-spec synth` writes. Its
/// moves are computed on demand for a set of states, so the cost follows the states asked
/// about (the reachable ones), not the whole game.
#[derive(Clone, Debug)]
#[doc(hidden)]
pub struct Controller<'s, 'g> {
    /// The strategy.
    pub strategy: &'s Symbolic<'g>,
    /// The initial states (over the current variables): the least winning output for every
    /// allowed initial input; under `init = "all"`, every allowed initial state.
    pub init: Bdd,
    /// The safety assumptions as one relation.
    pub env_moves: Bdd,
}

/// The moves of a [`Controller`] from a set of states under one goal.
#[derive(Clone, Debug)]
#[doc(hidden)]
pub struct Moves {
    /// The transitions: the allowed inputs and the controller's answer (over the current
    /// variables and the next ones).
    pub moves: Bdd,
    /// Where the goal counter advances (over the current variables and the inputs' next
    /// values).
    pub advance: Bdd,
}

/// The reachable states of a [`Controller`].
#[derive(Clone, Debug)]
#[doc(hidden)]
pub struct Reachable {
    /// Per goal counter value, the reachable states with that counter.
    pub per_goal: Vec<Bdd>,
    /// The states first reached at step `k` (with any counter): `layers[0]` is the initial
    /// states.
    pub layers: Vec<Bdd>,
    /// Per goal counter value, the controller's moves from the reachable states with it.
    pub moves: Vec<Moves>,
}

impl Reachable {
    /// Every reachable state, whatever its goal counter.
    pub fn all(&self) -> Bdd {
        let none = self.per_goal[0].and_not(&self.per_goal[0]);
        self.per_goal.iter().fold(none, |a, b| a.or(b))
    }

    /// The first step at which some state of `set` is reached.
    pub fn first_step(&self, set: &Bdd) -> Option<usize> {
        self.layers.iter().position(|l| !l.and(set).is_false())
    }
}

impl<'s, 'g> Controller<'s, 'g> {
    /// The controller of a symbolic strategy.
    pub fn new(sym: &'s Symbolic<'g>) -> Result<Controller<'s, 'g>, NodeLimitExceeded> {
        let g = sym.game;
        let limit = g.node_limit;
        let init = match sym.init {
            InitSemantics::All => g.env_init.and(&g.sys_init),
            _ => least_choice(&g.vars, &sym.initial_relation()?, &g.sys_unprimed, limit)?,
        };
        let mut env_moves = g.vars.mk_true();
        for c in &g.env_trans.clusters {
            env_moves = env_moves.and(&c.bdd);
        }
        Ok(Controller {
            strategy: sym,
            init,
            env_moves,
        })
    }

    /// The number of goals (values of the goal counter).
    pub fn goals(&self) -> usize {
        self.strategy.goals.len()
    }

    /// The moves under goal `j` from the states `from` (over the current variables), after
    /// every allowed input.
    pub fn moves(&self, j: usize, from: &Bdd) -> Result<Moves, NodeLimitExceeded> {
        let g = self.strategy.game;
        let within = from.and(&self.env_moves);
        let m = self.strategy.goal_moves_within(j, &within)?;
        Ok(Moves {
            moves: least_choice(&g.vars, &m.rel, &g.sys_primed, g.node_limit)?,
            advance: m.advance,
        })
    }

    /// The reachable states, layer by layer from the initial ones, and the moves from them;
    /// `poll` is called once per layer and stops the search with its error.
    pub fn reachable<E: From<NodeLimitExceeded>>(
        &self,
        mut poll: impl FnMut() -> Result<(), E>,
    ) -> Result<Reachable, E> {
        let g = self.strategy.game;
        let limit = g.node_limit;
        let unprimed: Vec<bool> = g
            .env_unprimed
            .iter()
            .zip(&g.sys_unprimed)
            .map(|(a, b)| *a || *b)
            .collect();
        let n = self.goals();
        let none = g.vars.mk_false();
        let mut per_goal = vec![none.clone(); n];
        per_goal[0] = self.init.clone();
        let mut moves = vec![
            Moves {
                moves: none.clone(),
                advance: none.clone(),
            };
            n
        ];
        let mut frontier = per_goal.clone();
        let mut layers = vec![self.init.clone()];
        let mut seen = self.init.clone();
        loop {
            poll()?;
            let mut next = vec![none.clone(); n];
            for j in 0..n {
                if frontier[j].is_false() {
                    continue;
                }
                let m = self.moves(j, &frontier[j])?;
                let stay = crate::bdd::exists(&m.moves.and_not(&m.advance), &unprimed, limit)?;
                let on = crate::bdd::exists(&m.moves.and(&m.advance), &unprimed, limit)?;
                next[j] = next[j].or(&g.unprime(&stay));
                let k = (j + 1) % n;
                next[k] = next[k].or(&g.unprime(&on));
                // The frontiers of one counter are disjoint: the moves add up.
                moves[j].moves = moves[j].moves.or(&m.moves);
                moves[j].advance = moves[j].advance.or(&m.advance);
            }
            let mut layer = none.clone();
            for j in 0..n {
                next[j] = next[j].and_not(&per_goal[j]);
                per_goal[j] = per_goal[j].or(&next[j]);
                layer = layer.or(&next[j]);
            }
            if next.iter().all(|b| b.is_false()) {
                break;
            }
            layers.push(layer.and_not(&seen));
            seen = seen.or(&layer);
            frontier = next;
        }
        Ok(Reachable {
            per_goal,
            layers,
            moves,
        })
    }
}

/// One state of an explicit strategy.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StrategyState {
    /// The value of every variable of the spec (in [`Spec::vars`] order).
    pub values: Vec<i64>,
    /// The goal counter: which liveness guarantee the strategy is working towards.
    pub goal: usize,
    /// Successor states, one per allowed env move.
    pub succ: Vec<usize>,
}

/// An explicit Mealy machine: reachable states only.
#[derive(Clone, Debug)]
pub struct Explicit {
    /// Variable names in [`Spec::vars`] order.
    pub var_names: Vec<String>,
    /// The states.
    pub states: Vec<StrategyState>,
    /// Initial states (one per allowed initial input under the default semantics).
    pub initial: Vec<usize>,
}

impl Explicit {
    /// Builds the reachable part of the strategy, failing past `limit` states or transitions.
    pub fn extract(
        spec: &Spec,
        strat: &Symbolic<'_>,
        limit: usize,
    ) -> Result<Explicit, ExtractError> {
        let g = strat.game;
        let inputs = valuations(spec, Owner::Env, limit)?;
        let mut states: Vec<StrategyState> = Vec::new();
        let mut index: HashMap<(Vec<i64>, usize), usize> = HashMap::new();
        let mut queue = VecDeque::new();
        let mut add = |values: Vec<i64>,
                       goal: usize,
                       states: &mut Vec<StrategyState>,
                       queue: &mut VecDeque<usize>|
         -> Result<usize, ExtractError> {
            if let Some(&i) = index.get(&(values.clone(), goal)) {
                return Ok(i);
            }
            if states.len() >= limit {
                return Err(ExtractError::TooLarge { limit });
            }
            let i = states.len();
            index.insert((values.clone(), goal), i);
            states.push(StrategyState {
                values,
                goal,
                succ: Vec::new(),
            });
            queue.push_back(i);
            Ok(i)
        };
        // Initial states.
        let mut initial = Vec::new();
        let sys_vars: Vec<VarId> = spec.vars_of(Owner::Sys).map(|(v, _)| v).collect();
        let mut outputs: Option<Vec<Vec<i64>>> = None;
        for x in &inputs {
            let xa = strat.assignment(x, false, Some(Owner::Env), spec);
            if g.env_init.restrict(&xa).is_false() {
                continue;
            }
            match strat.init {
                InitSemantics::ForallExists | InitSemantics::ExistsForall => {
                    let vals = strat.initial(spec, x).ok_or_else(|| {
                        ExtractError::Internal(
                            "an allowed initial input has no winning initial output".into(),
                        )
                    })?;
                    let i = add(vals, 0, &mut states, &mut queue)?;
                    initial.push(i);
                }
                InitSemantics::All => {
                    // Every initial output allowed by the guarantees.
                    let ys = g.sys_init.restrict(&xa);
                    if outputs.is_none() {
                        outputs = Some(valuations(spec, Owner::Sys, limit)?);
                    }
                    for y in outputs.as_ref().unwrap() {
                        let mut vals = x.clone();
                        for &v in &sys_vars {
                            vals[v] = y[v];
                        }
                        let ya = strat.assignment(&vals, false, Some(Owner::Sys), spec);
                        if ys.restrict(&ya).is_true() {
                            let i = add(vals, 0, &mut states, &mut queue)?;
                            initial.push(i);
                        }
                    }
                }
            }
        }
        let mut transitions = 0usize;
        while let Some(s) = queue.pop_front() {
            let (cur, goal) = (states[s].values.clone(), states[s].goal);
            let mut succ = Vec::new();
            for x in &inputs {
                if !strat.env_allows(spec, &cur, x) {
                    continue;
                }
                transitions += 1;
                if transitions > limit {
                    return Err(ExtractError::TooLarge { limit });
                }
                let (next, ng) = strat.step(spec, &cur, goal, x).ok_or_else(|| {
                    ExtractError::Internal(format!("no winning move from state {s}"))
                })?;
                succ.push(add(next, ng, &mut states, &mut queue)?);
            }
            states[s].succ = succ;
        }
        Ok(Explicit {
            var_names: spec.vars.iter().map(|v| v.name.clone()).collect(),
            states,
            initial,
        })
    }

    /// Merges states that no observer can tell apart: same values and, input by input,
    /// equivalent successors (partition refinement). The goal counter of a merged state is
    /// that of its first member.
    pub fn minimize(&self) -> Explicit {
        let n = self.states.len();
        let mut block: Vec<usize> = {
            let mut ids: HashMap<&Vec<i64>, usize> = HashMap::new();
            self.states
                .iter()
                .map(|s| {
                    let k = ids.len();
                    *ids.entry(&s.values).or_insert(k)
                })
                .collect()
        };
        loop {
            let mut ids: HashMap<(usize, Vec<usize>), usize> = HashMap::new();
            let next: Vec<usize> = (0..n)
                .map(|i| {
                    let sig = (
                        block[i],
                        self.states[i].succ.iter().map(|s| block[*s]).collect(),
                    );
                    let k = ids.len();
                    *ids.entry(sig).or_insert(k)
                })
                .collect();
            let count_old = block.iter().max().map_or(0, |m| m + 1);
            let count_new = next.iter().max().map_or(0, |m| m + 1);
            block = next;
            if count_new == count_old {
                break;
            }
        }
        // Renumber blocks in order of first appearance, from the initial states (BFS order).
        let mut new_id: HashMap<usize, usize> = HashMap::new();
        let mut rep: Vec<usize> = Vec::new();
        let mut order: VecDeque<usize> = self.initial.iter().copied().collect();
        let mut seen = vec![false; n];
        while let Some(s) = order.pop_front() {
            if seen[s] {
                continue;
            }
            seen[s] = true;
            if let std::collections::hash_map::Entry::Vacant(e) = new_id.entry(block[s]) {
                e.insert(rep.len());
                rep.push(s);
            }
            order.extend(self.states[s].succ.iter().copied());
        }
        let states = rep
            .iter()
            .map(|&s| StrategyState {
                values: self.states[s].values.clone(),
                goal: self.states[s].goal,
                succ: {
                    let v: Vec<usize> = self.states[s]
                        .succ
                        .iter()
                        .map(|t| new_id[&block[*t]])
                        .collect();
                    v
                },
            })
            .collect();
        let initial: Vec<usize> = self.initial.iter().map(|s| new_id[&block[*s]]).collect();
        Explicit {
            var_names: self.var_names.clone(),
            states,
            initial,
        }
    }

    /// Number of transitions.
    pub fn transitions(&self) -> usize {
        self.states.iter().map(|s| s.succ.len()).sum()
    }

    /// JSON in the layout of slugs' `--explicitStrategy --jsonOutput`: a `variables` list of
    /// bit names (integers as `x@0.lo.hi`, `x@1`, ... least significant first, enums as
    /// integers `0..n-1`), and `nodes` keyed by number with `rank` (the goal counter),
    /// `state` (the bit vector) and `trans` (successors). An extra `initial` list names the
    /// initial nodes.
    pub fn to_slugs_json(&self, spec: &Spec) -> serde_json::Value {
        let mut names = Vec::new();
        let mut layout: Vec<(VarId, i64, usize)> = Vec::new(); // var, lo, bits
        for (v, var) in spec.vars.iter().enumerate() {
            let vals = spec.domain_values(&var.domain);
            let (lo, hi) = (*vals.start(), *vals.end());
            match var.domain {
                crate::core::Domain::Bool => {
                    names.push(var.name.clone());
                    layout.push((v, 0, 1));
                }
                _ => {
                    let bits = crate::encode::bits_for(hi - lo + 1);
                    for b in 0..bits {
                        if b == 0 {
                            names.push(format!("{}@0.{}.{}", var.name, lo, hi));
                        } else {
                            names.push(format!("{}@{}", var.name, b));
                        }
                    }
                    layout.push((v, lo, bits));
                }
            }
        }
        let mut nodes = serde_json::Map::new();
        for (i, s) in self.states.iter().enumerate() {
            let mut bits = Vec::new();
            for &(v, lo, nb) in &layout {
                let code = s.values[v] - lo;
                for b in 0..nb {
                    bits.push(((code >> b) & 1) as u8);
                }
            }
            nodes.insert(
                i.to_string(),
                serde_json::json!({ "rank": s.goal, "state": bits, "trans": s.succ }),
            );
        }
        serde_json::json!({
            "version": 0,
            "slugs": "0.0.1",
            "variables": names,
            "nodes": nodes,
            "initial": self.initial,
        })
    }

    /// Graphviz DOT: one node per state labelled with its values as the user writes them.
    pub fn to_dot(&self, spec: &Spec) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "digraph {} {{", dot_id(&spec.name));
        let _ = writeln!(out, "  node [shape=box, fontname=\"monospace\"];");
        let _ = writeln!(out, "  init [shape=point];");
        for (i, s) in self.states.iter().enumerate() {
            let mut label = format!("#{i} goal {}", s.goal);
            for (v, var) in spec.vars.iter().enumerate() {
                if var.hidden && var.name.starts_with("__") {
                    continue;
                }
                let _ = write!(
                    label,
                    "\\n{} = {}",
                    var.name,
                    spec.format_value(v, s.values[v])
                );
            }
            let _ = writeln!(out, "  s{i} [label=\"{}\"];", label.replace('"', "\\\""));
        }
        for &i in &self.initial {
            let _ = writeln!(out, "  init -> s{i};");
        }
        for (i, s) in self.states.iter().enumerate() {
            for t in &s.succ {
                let _ = writeln!(out, "  s{i} -> s{t};");
            }
        }
        out.push_str("}\n");
        out
    }
}

/// All valuations of `owner`'s variables (other entries 0), in order.
fn valuations(spec: &Spec, owner: Owner, limit: usize) -> Result<Vec<Vec<i64>>, ExtractError> {
    let mut out = vec![vec![0i64; spec.vars.len()]];
    for (v, var) in spec.vars.iter().enumerate() {
        if var.owner != owner {
            continue;
        }
        let vals: Vec<i64> = spec.domain_values(&var.domain).collect();
        if out.len().saturating_mul(vals.len()) > limit {
            return Err(ExtractError::TooLarge { limit });
        }
        out = out
            .into_iter()
            .flat_map(|base| {
                vals.iter().map(move |x| {
                    let mut b = base.clone();
                    b[v] = *x;
                    b
                })
            })
            .collect();
    }
    Ok(out)
}

fn dot_id(s: &str) -> String {
    let id: String = s
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { '_' })
        .collect();
    if id.is_empty() {
        "strategy".into()
    } else {
        id
    }
}
