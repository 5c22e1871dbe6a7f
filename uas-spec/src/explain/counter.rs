//! The environment's side of an unrealizable game: its winning region, a counter-strategy
//! with memory, and one concrete play in which it defeats the system.
//!
//! The environment wins from
//!
//! ```text
//! W̄ = μZ. ∨_j νY. ∧_i μX. Cex( Z  ∨  ¬J_j ∧ E_i ∧ Y  ∨  ¬J_j ∧ X )
//! Cex S = ∃x'. ρe ∧ ∀y'. (ρs → S')
//! ```
//!
//! (`J_j` the system's liveness guarantees, `E_i` the environment's liveness assumptions, the
//! conditions applied to the successor state). Read it as a strategy: at level `r` of the
//! outer fixpoint the environment picks a guarantee `j` to starve; each move either drops to
//! a lower level, or keeps the play out of `J_j` while getting one step closer to (the ring
//! index `k` of `X`) or reaching `E_i`, after which it works towards `E_{i+1}`. Levels only
//! go down and rings only shrink between visits to the `E_i`, so the play either ends where
//! the system has no legal move or loops forever outside `J_j` through every `E_i`. A state
//! where the system has no legal move is in `Cex ∅`. The tests check that `W̄` is exactly the
//! complement of the system's winning region.

use super::pick::{assignment, pick_close, restrict_relation, Prefer};
use crate::core::{InitSemantics, Owner, Spec};
use crate::encode::Game;
use crate::solve::SolveError;
use biodivine_lib_bdd::Bdd;
use std::sync::atomic::{AtomicBool, Ordering};

/// The sets of one starved guarantee at one level.
#[derive(Clone, Debug)]
struct Starve {
    /// `νY`: from here the environment keeps the play out of `J_j` forever (or drops lower).
    y: Bdd,
    /// For each liveness assumption `i`, the rings of `μX` (ring `k` reaches `E_i` in `k+1`
    /// moves).
    rings: Vec<Vec<Bdd>>,
}

/// One level of the outer fixpoint.
#[derive(Clone, Debug)]
struct Level {
    /// The union of the lower levels.
    below: Bdd,
    /// Per sys liveness guarantee.
    starve: Vec<Starve>,
}

/// The environment's winning region with the memory of its strategy.
#[derive(Clone, Debug)]
pub struct CounterStrategy<'g> {
    game: &'g Game,
    levels: Vec<Level>,
    winning: Bdd,
}

fn same(a: &Bdd, b: &Bdd) -> bool {
    a.size() == b.size() && (a == b || a.xor(b).is_false())
}

impl<'g> CounterStrategy<'g> {
    /// Computes the whole fixpoint.
    pub fn new(game: &'g Game, cancel: Option<&AtomicBool>) -> Result<Self, SolveError> {
        Self::until(game, cancel, |_| false)
    }

    /// Computes the fixpoint, stopping after the first level at which `enough(W̄ so far)`.
    #[doc(hidden)]
    pub fn until(
        game: &'g Game,
        cancel: Option<&AtomicBool>,
        enough: impl Fn(&Bdd) -> bool,
    ) -> Result<Self, SolveError> {
        let g = game;
        let lim = g.node_limit;
        let cex = |s: &Bdd| -> Result<Bdd, SolveError> {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(SolveError::Cancelled);
            }
            let escape = g.sys_trans.and_exists(&g.prime(s).not(), lim)?;
            Ok(g.env_trans.and_exists(&escape.not(), lim)?)
        };
        let mut z = g.vars.mk_false();
        let mut levels = Vec::new();
        loop {
            let mut znew = z.clone();
            let mut starve = Vec::with_capacity(g.sys_justice.len());
            for jj in &g.sys_justice {
                let nj = jj.not();
                let mut y = g.vars.mk_true();
                loop {
                    let mut ynew = g.vars.mk_true();
                    let mut rings_all = Vec::with_capacity(g.env_justice.len());
                    for e in &g.env_justice {
                        let base = z.or(&nj.and(e).and(&y));
                        let mut x = g.vars.mk_false();
                        let mut rings = Vec::new();
                        loop {
                            let xn = cex(&base.or(&nj.and(&x)))?;
                            if same(&xn, &x) {
                                break;
                            }
                            rings.push(xn.clone());
                            x = xn;
                        }
                        ynew = ynew.and(&x);
                        rings_all.push(rings);
                    }
                    if same(&ynew, &y) {
                        starve.push(Starve {
                            y,
                            rings: rings_all,
                        });
                        break;
                    }
                    y = ynew;
                }
                znew = znew.or(&starve.last().expect("pushed above").y);
            }
            if same(&znew, &z) {
                break;
            }
            levels.push(Level {
                below: z.clone(),
                starve,
            });
            z = znew;
            if enough(&z) {
                break;
            }
        }
        Ok(CounterStrategy {
            game,
            levels,
            winning: z,
        })
    }

    /// The states from which the environment wins (as far as computed).
    #[doc(hidden)]
    pub fn winning(&self) -> &Bdd {
        &self.winning
    }

    /// Whether the environment wins the initial condition under `init`, given its winning
    /// region `w`.
    #[doc(hidden)]
    pub fn wins_initially(game: &Game, init: InitSemantics, w: &Bdd) -> bool {
        let g = game;
        let lim = g.node_limit;
        match init {
            InitSemantics::ForallExists => {
                // ∃x. θe ∧ ∀y. θs → W̄
                let escape = crate::bdd::exists(&g.sys_init.and_not(w), &g.sys_unprimed, lim);
                match escape {
                    Ok(e) => !g.env_init.and_not(&e).is_false(),
                    Err(_) => false,
                }
            }
            InitSemantics::ExistsForall => {
                // ∀y ∃x. θe ∧ (¬θs ∨ W̄), with θe satisfiable.
                if g.env_init.is_false() {
                    return false;
                }
                let good = g.env_init.and(&g.sys_init.not().or(w));
                match crate::bdd::exists(&good, &g.env_unprimed, lim) {
                    Ok(e) => e.is_true(),
                    Err(_) => false,
                }
            }
            InitSemantics::All => !g.env_init.and(&g.sys_init).and(w).is_false(),
        }
    }

    fn level_of(&self, state: &[(biodivine_lib_bdd::BddVariable, bool)]) -> Option<(usize, usize)> {
        for (r, lvl) in self.levels.iter().enumerate() {
            for (j, s) in lvl.starve.iter().enumerate() {
                if s.y.restrict(state).is_true() {
                    return Some((r, j));
                }
            }
        }
        None
    }

    /// One play of this strategy against a system that picks, among its legal moves, the one
    /// that delays the environment most and, among those, changes the fewest outputs. At most
    /// `max_steps` steps.
    ///
    /// A system move is *legal* when it satisfies the safety guarantees from the step before
    /// (the initial guarantees at step 0) and `invariant` at its own step: the conjunction of
    /// the safety guarantees that read only the current state (`always battery == 0 -> mode
    /// == Mode::Land`), which the transition relation checks one step late (see
    /// [`state_invariant`](super::conflict::state_invariant)). Delaying the environment most means: stay
    /// at the highest level of its fixpoint, then out of the liveness assumption it works
    /// towards, then at the highest ring, and last, out of the states after which the
    /// environment has a move that leaves no legal output. Where no output is legal the play
    /// ends in a dead end ([`PlayEnd::DeadEnd`], or [`PlayEnd::NoInitialOutput`] at step 0),
    /// and the environment prefers such a move when it has one.
    #[doc(hidden)]
    pub fn play(
        &self,
        spec: &Spec,
        init: InitSemantics,
        invariant: &Bdd,
        max_steps: usize,
    ) -> Result<Play, String> {
        let g = self.game;
        let n_vars = spec.vars.len();
        let lo: Vec<i64> = spec
            .vars
            .iter()
            .map(|v| *spec.domain_values(&v.domain).start())
            .collect();
        let w = &self.winning;
        let lim = g.node_limit;
        let err = |e: crate::bdd::NodeLimitExceeded| e.to_string();
        let inv_next = g.prime(invariant);
        // `∃y'. ρs ∧ inv'`: the current states and inputs that leave a legal output.
        let has_move = g.sys_trans.and_exists(&inv_next, lim).map_err(err)?;
        // The states after which the environment can leave no legal output.
        let doomed = g.env_trans.and_exists(&has_move.not(), lim).map_err(err)?;
        // Outside the lower levels first, the highest level first.
        let by_level =
            |r: usize| -> Vec<Bdd> { (1..r).rev().map(|q| self.levels[q].below.clone()).collect() };
        let avoid = |sets: Vec<Bdd>, primed: bool| -> Vec<Prefer> {
            sets.into_iter()
                .map(|b| Prefer::Avoid(if primed { g.prime(&b) } else { b }))
                .collect()
        };
        let legal_init = g.sys_init.and(invariant);
        // The initial state.
        let first: Vec<i64> = match init {
            InitSemantics::ForallExists => {
                // Every initial output allowed by the initial guarantees is winning for the
                // environment after these inputs; one that leaves no legal output at all is
                // the shortest story.
                let escape = crate::bdd::exists(&g.sys_init.and_not(w), &g.sys_unprimed, lim)
                    .map_err(err)?;
                let xs = g.env_init.and_not(&escape);
                let has_output =
                    crate::bdd::exists(&legal_init, &g.sys_unprimed, lim).map_err(err)?;
                let x0 = pick_close(
                    g,
                    spec,
                    &xs,
                    Owner::Env,
                    false,
                    &lo,
                    &[Prefer::Avoid(has_output)],
                )
                .ok_or("the environment has no winning initial input")?;
                let ys = legal_init.restrict(&assignment(g, spec, &x0, false, Some(Owner::Env)));
                let mut prefs = avoid(by_level(self.levels.len()), false);
                prefs.push(Prefer::Avoid(doomed.clone()));
                match pick_close(g, spec, &ys, Owner::Sys, false, &x0, &prefs) {
                    Some(s) => s,
                    None => {
                        return Ok(Play {
                            steps: Vec::new(),
                            end: PlayEnd::NoInitialOutput {
                                env: x0,
                                committed: None,
                            },
                        })
                    }
                }
            }
            InitSemantics::ExistsForall => {
                // The system commits first to an output that some allowed input allows, one
                // that every allowed input allows if there is one.
                let ys = crate::bdd::exists(&g.env_init.and(&legal_init), &g.env_unprimed, lim)
                    .map_err(err)?;
                let fails_some =
                    crate::bdd::exists(&g.env_init.and_not(&legal_init), &g.env_unprimed, lim)
                        .map_err(err)?;
                let Some(y0) = pick_close(
                    g,
                    spec,
                    &ys,
                    Owner::Sys,
                    false,
                    &lo,
                    &[Prefer::Avoid(fails_some)],
                ) else {
                    // No output is allowed for any input.
                    let x0 = pick_close(g, spec, &g.env_init, Owner::Env, false, &lo, &[])
                        .ok_or("the initial assumptions cannot hold")?;
                    return Ok(Play {
                        steps: Vec::new(),
                        end: PlayEnd::NoInitialOutput {
                            env: x0,
                            committed: None,
                        },
                    });
                };
                let ya = assignment(g, spec, &y0, false, Some(Owner::Sys));
                let bad_for_sys = g.sys_init.not().or(w);
                let xs = g.env_init.and(&bad_for_sys).restrict(&ya);
                let s = pick_close(
                    g,
                    spec,
                    &xs,
                    Owner::Env,
                    false,
                    &y0,
                    &[Prefer::Avoid(legal_init.restrict(&ya))],
                )
                .ok_or("the environment has no winning initial input")?;
                let sa = assignment(g, spec, &s, false, None);
                if legal_init.restrict(&sa).is_false() {
                    return Ok(Play {
                        steps: Vec::new(),
                        end: PlayEnd::NoInitialOutput {
                            env: s.clone(),
                            committed: Some(s),
                        },
                    });
                }
                s
            }
            InitSemantics::All => {
                // The initial conditions give the whole state; one that breaks a state
                // invariant is the shortest story.
                let s0 = g.env_init.and(&g.sys_init).and(w);
                let x0 = pick_close(
                    g,
                    spec,
                    &s0,
                    Owner::Env,
                    false,
                    &lo,
                    &[Prefer::Avoid(invariant.clone())],
                )
                .ok_or("no initial state is winning for the environment")?;
                let ys = s0.restrict(&assignment(g, spec, &x0, false, Some(Owner::Env)));
                let s = pick_close(
                    g,
                    spec,
                    &ys,
                    Owner::Sys,
                    false,
                    &x0,
                    &[Prefer::Avoid(invariant.clone())],
                )
                .ok_or("no initial state is winning for the environment")?;
                if invariant
                    .restrict(&assignment(g, spec, &s, false, None))
                    .is_false()
                {
                    return Ok(Play {
                        steps: Vec::new(),
                        end: PlayEnd::NoInitialOutput {
                            env: s.clone(),
                            committed: Some(s),
                        },
                    });
                }
                s
            }
        };
        let sa = assignment(g, spec, &first, false, None);
        let (mut r, mut j) = self
            .level_of(&sa)
            .ok_or("the initial state is outside the environment's winning region")?;
        let mut i = 0usize;
        let mut steps = vec![first];
        let mut seen: std::collections::HashMap<(Vec<i64>, usize, usize, usize), usize> =
            Default::default();
        loop {
            let cur = steps.last().expect("one step at least").clone();
            if let Some(&start) = seen.get(&(cur.clone(), r, j, i)) {
                steps.pop();
                return Ok(Play {
                    steps,
                    end: PlayEnd::Loop { start, starved: j },
                });
            }
            seen.insert((cur.clone(), r, j, i), steps.len() - 1);
            if steps.len() > max_steps {
                return Ok(Play {
                    steps,
                    end: PlayEnd::Truncated,
                });
            }
            let ca = assignment(g, spec, &cur, false, None);
            let lvl = &self.levels[r];
            let st = &lvl.starve[j];
            let rings = &st.rings[i];
            let k = rings
                .iter()
                .position(|x| x.restrict(&ca).is_true())
                .ok_or("the counter-strategy lost track of its ring")?;
            let nj = g.sys_justice[j].not();
            let reach_e = nj.and(&g.env_justice[i]).and(&st.y);
            let mut target = lvl.below.or(&reach_e);
            if k > 0 {
                target = target.or(&nj.and(&rings[k - 1]));
            }
            // The environment's moves after which every legal system move lands in `target`.
            let sys_here = restrict_relation(g, &g.sys_trans, &ca);
            let escape =
                crate::bdd::exists(&sys_here.and_not(&g.prime(&target)), &g.sys_primed, lim)
                    .map_err(err)?;
            let env_here = restrict_relation(g, &g.env_trans, &ca);
            let good_x = env_here.and_not(&escape);
            let nxt_x = pick_close(
                g,
                spec,
                &good_x,
                Owner::Env,
                true,
                &cur,
                &[Prefer::Avoid(has_move.restrict(&ca))],
            )
            .ok_or("the counter-strategy has no move")?;
            let xa = assignment(g, spec, &nxt_x, true, Some(Owner::Env));
            let legal = sys_here.and(&inv_next).restrict(&xa);
            if legal.is_false() {
                return Ok(Play {
                    steps,
                    end: PlayEnd::DeadEnd { env: nxt_x },
                });
            }
            // The system delays the environment as long as it can.
            let mut delay = by_level(r + 1);
            delay.push(reach_e.clone());
            delay.extend((0..k.saturating_sub(1)).rev().map(|q| rings[q].clone()));
            delay.push(doomed.clone());
            let nxt = pick_close(
                g,
                spec,
                &legal,
                Owner::Sys,
                true,
                &nxt_x,
                &avoid(delay, true),
            )
            .ok_or("no legal system move")?;
            let na = assignment(g, spec, &nxt, false, None);
            if lvl.below.restrict(&na).is_true() {
                let (r2, j2) = self
                    .level_of(&na)
                    .ok_or("the counter-strategy lost track of its level")?;
                r = r2;
                j = j2;
                i = 0;
            } else if reach_e.restrict(&na).is_true() {
                i = (i + 1) % g.env_justice.len();
            }
            debug_assert_eq!(nxt.len(), n_vars);
            steps.push(nxt);
        }
    }
}

/// How a play ends.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PlayEnd {
    /// The play returns to step `start` and repeats forever; the liveness guarantee
    /// `starved` (an index into the game's sys justice list) never holds in the loop, while
    /// every liveness assumption does.
    Loop {
        /// The first step of the loop.
        start: usize,
        /// The guarantee that never holds.
        starved: usize,
    },
    /// A dead end at step `steps.len()`: the environment moves to `env` (values of env
    /// variables; the other entries are the last step's) and no output is legal there: each
    /// one violates a safety guarantee from the last step or a state invariant at the new one.
    DeadEnd {
        /// The environment's last move.
        env: Vec<i64>,
    },
    /// A dead end at step 0 (the play has no steps): for the initial input `env` (values of
    /// env variables; the other entries are the lowest values, or `committed`'s) no initial
    /// output satisfies the initial guarantees and the state invariants.
    NoInitialOutput {
        /// The environment's initial input.
        env: Vec<i64>,
        /// The initial output that was fixed before the input: committed to by the system
        /// under `exists_forall`, or given with the input by the initial conditions under
        /// `all` (the whole initial state, which breaks a state invariant). `None` under
        /// `forall_exists`, where the system answers the input and has no legal answer.
        committed: Option<Vec<i64>>,
    },
    /// The play grew past its step budget before it looped (only with tiny budgets).
    Truncated,
}

/// A play in which the environment defeats the system.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Play {
    /// The states, each the value of every variable (in [`Spec::vars`] order), every one a
    /// legal move of both players; a dead end is in [`Play::end`].
    pub steps: Vec<Vec<i64>>,
    /// How it ends.
    pub end: PlayEnd,
}
