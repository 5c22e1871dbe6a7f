//! The interface of a synthesized controller and the errors it reports.

use core::fmt;

/// A synthesized controller: a Mealy machine that reads the environment's inputs and answers
/// with the system's outputs, one step at a time.
///
/// Every machine written by `gr1!` implements this trait; its inherent methods of the same
/// names do the same thing.
pub trait Controller {
    /// The environment's variables, one field per `env` variable.
    type Inputs;
    /// The system's variables, one field per `sys` variable.
    type Outputs;
    /// The strategy state (a state number for explicit strategies, the variables' codes and
    /// the goal counter for symbolic ones).
    type State: Copy + fmt::Debug + PartialEq;

    /// The machine's name as written in the specification.
    const NAME: &'static str;

    /// Starts a run: reads the initial inputs and returns the initial outputs. Starting a
    /// running machine starts it afresh.
    fn start(&mut self, inputs: &Self::Inputs) -> Result<Self::Outputs, InitViolation>;

    /// One step: reads the inputs and returns the outputs. On a machine that was not started
    /// (or was reset), this is [`Controller::start`]. If the inputs break an assumption, the
    /// state does not change and the error names the assumption.
    fn step(&mut self, inputs: &Self::Inputs) -> Result<Self::Outputs, AssumptionViolation>;

    /// Forgets the run: the next `step` or `start` begins a new one.
    fn reset(&mut self);

    /// The current strategy state, `None` before the start.
    fn state(&self) -> Option<Self::State>;

    /// The outputs of the current state, `None` before the start.
    fn outputs(&self) -> Option<Self::Outputs>;

    /// The liveness guarantee the strategy is working towards now (an index into the
    /// specification's `infinitely_often` guarantees), `None` before the start.
    fn goal(&self) -> Option<usize>;
}

/// The initial inputs break an initial assumption.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct InitViolation {
    /// The machine.
    pub machine: &'static str,
    /// The assumption's label, or its kind and line when it has none.
    pub assumption: &'static str,
}

impl fmt::Display for InitViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: the initial inputs break the assumption `{}`",
            self.machine, self.assumption
        )
    }
}

impl core::error::Error for InitViolation {}

/// The inputs of a step break a safety assumption (or, on the first step, an initial one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AssumptionViolation {
    /// The machine.
    pub machine: &'static str,
    /// The assumption's label, or its kind and line when it has none.
    pub assumption: &'static str,
    /// Whether it is an initial assumption (the step started the machine).
    pub initial: bool,
}

impl fmt::Display for AssumptionViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = if self.initial {
            "initial inputs"
        } else {
            "inputs"
        };
        write!(
            f,
            "{}: the {what} break the assumption `{}`",
            self.machine, self.assumption
        )
    }
}

impl core::error::Error for AssumptionViolation {}

impl From<InitViolation> for AssumptionViolation {
    fn from(e: InitViolation) -> Self {
        AssumptionViolation {
            machine: e.machine,
            assumption: e.assumption,
            initial: true,
        }
    }
}
