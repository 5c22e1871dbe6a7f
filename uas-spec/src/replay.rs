//! Running a synthesized controller on a recorded or scripted input sequence, inside the
//! engine: for tests, for documentation, and for offline forensics of a monitor (feed it the
//! inputs of a flight and read its alarms).
//!
//! ```
//! let spec = uas_spec::check::check_str(
//!     "monitor M { env { s: bool, d: bool } sys { alarm: bool }
//!        guarantee { uas::command_checking(scope = s, deauth = d, max_run = 1, alarm); } }",
//! ).unwrap().specs.remove(0);
//! let steps: Vec<Vec<(&str, i64)>> = [0, 1, 1, 1, 0]
//!     .iter()
//!     .map(|&d| vec![("s", 1), ("d", d)])
//!     .collect();
//! let run = uas_spec::replay::Replay::new(&spec).unwrap().run(&steps).unwrap();
//! // de-auth in two consecutive samples is one more than `max_run = 1` allows.
//! assert_eq!(run.values_of("alarm"), [0, 0, 1, 1, 0]);
//! ```

use crate::core::{Owner, Spec};
use crate::encode::Game;
use crate::solve::Solution;
use crate::strategy::Symbolic;

/// A solved spec, ready to run on input sequences.
pub struct Replay<'s> {
    spec: &'s Spec,
    game: Game,
    sol: Solution,
}

/// Why an input sequence could not be run.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ReplayError {
    /// The spec is unrealizable: there is no controller to run.
    Unrealizable,
    /// The engine failed (node budget, ...).
    Engine(String),
    /// An input names no `env` variable.
    UnknownInput(String),
    /// A value outside the variable's domain.
    OutOfDomain {
        /// The variable.
        name: String,
        /// The value given.
        value: i64,
    },
    /// The inputs at this step break the assumptions (the controller has no defined move).
    AssumptionViolated {
        /// The step.
        step: usize,
    },
}

impl std::fmt::Display for ReplayError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReplayError::Unrealizable => write!(f, "the spec is unrealizable"),
            ReplayError::Engine(e) => write!(f, "{e}"),
            ReplayError::UnknownInput(n) => write!(f, "`{n}` is not an input of the spec"),
            ReplayError::OutOfDomain { name, value } => {
                write!(f, "{value} is outside the domain of `{name}`")
            }
            ReplayError::AssumptionViolated { step } => {
                write!(f, "the inputs at step {step} violate the assumptions")
            }
        }
    }
}

impl std::error::Error for ReplayError {}

/// The states of one run.
#[derive(Clone, Debug)]
pub struct Run<'s> {
    spec: &'s Spec,
    /// The value of every variable at every step ([`Spec::vars`] order).
    pub states: Vec<Vec<i64>>,
}

impl Run<'_> {
    /// The values of one variable along the run (empty if there is no such variable).
    pub fn values_of(&self, name: &str) -> Vec<i64> {
        match self.spec.vars.iter().position(|v| v.name == name) {
            Some(v) => self.states.iter().map(|s| s[v]).collect(),
            None => Vec::new(),
        }
    }
}

impl<'s> Replay<'s> {
    /// Solves `spec` (its own initial semantics and node budget).
    pub fn new(spec: &'s Spec) -> Result<Replay<'s>, ReplayError> {
        let (game, sol) =
            crate::solve_spec(spec).map_err(|e| ReplayError::Engine(e.to_string()))?;
        if !sol.realizable {
            return Err(ReplayError::Unrealizable);
        }
        Ok(Replay { spec, game, sol })
    }

    /// Runs the controller on `steps`, each a list of `(input, value)` (booleans as 0/1,
    /// enums by variant index; inputs left out are 0, i.e. `false` or the first variant).
    pub fn run<'a, S: AsRef<[(&'a str, i64)]>>(&self, steps: &[S]) -> Result<Run<'s>, ReplayError> {
        let spec = self.spec;
        let sym = Symbolic::new(&self.game, &self.sol, spec.init)
            .map_err(|e| ReplayError::Engine(e.to_string()))?;
        let mut states: Vec<Vec<i64>> = Vec::new();
        let mut goal = 0;
        for (t, step) in steps.iter().enumerate() {
            let mut env = match states.last() {
                Some(s) => s.clone(),
                None => vec![0; spec.vars.len()],
            };
            for (v, var) in spec.vars_of(Owner::Env) {
                env[v] = *spec.domain_values(&var.domain).start();
            }
            for &(name, value) in step.as_ref() {
                let Some((v, var)) = spec.vars_of(Owner::Env).find(|(_, x)| x.name == name) else {
                    return Err(ReplayError::UnknownInput(name.to_string()));
                };
                if !spec.domain_values(&var.domain).contains(&value) {
                    return Err(ReplayError::OutOfDomain {
                        name: name.to_string(),
                        value,
                    });
                }
                env[v] = value;
            }
            let next = match states.last() {
                None => sym.initial(spec, &env),
                Some(cur) => {
                    if !sym.env_allows(spec, cur, &env) {
                        return Err(ReplayError::AssumptionViolated { step: t });
                    }
                    sym.step(spec, cur, goal, &env).map(|(n, g)| {
                        goal = g;
                        n
                    })
                }
            };
            states.push(next.ok_or(ReplayError::AssumptionViolated { step: t })?);
        }
        Ok(Run { spec, states })
    }
}
