//! The runner: ticks the application's machines (one [`Controller`], or a monitor and an
//! actuator with the monitor's alarms wired into the actuator's inputs) and turns their
//! outputs into actions, with failsafes.
//!
//! What the machines' variables mean on a real vehicle is the application's part, its
//! bindings: they build the inputs from an [`Observation`] (telemetry, zones, the ground
//! station's commands of this tick), read the outputs as [`Actions`] (a flight mode to
//! command, alarms to report, whether the countermeasure lock is on), and say which held
//! commands go through ([`Verdict`]). Two shapes:
//!
//! * **one machine**: [`MachineBindings`] for one `gr1!` machine, run by
//!   [`Runner::single`];
//! * **a monitor and an actuator**: [`Bindings`], run by [`Runner::new`]: each tick the
//!   monitor first, then the actuator with the monitor's outputs.
//!
//! Both are [`Machines`], the one thing a [`Runner`] (and so a
//! [`Guard`](crate::guard::Guard)) steps; an application with another arrangement of machines
//! (or machines built at run time, as `uas-spec run` does) implements [`Machines`] itself.
//! The runner does the rest, the same for every shape:
//!
//! * **failsafes**: an assumption violation of a machine, a runtime error (a panic in
//!   the bindings or a machine), or a lost link reported with [`Runner::trip`] latches a
//!   [`Failsafe`]: the configured [`SafeAction`] (default RTL) is requested once, the
//!   machines are no longer stepped, and the countermeasure lock stays on for the rest of
//!   the run. Each is logged with `tracing` at `error` level. Nothing here panics.
//! * **alarms** are levels in [`Actions::alarms`] (listed in every tick they are up) and
//!   edges in [`Tick::raised`] (the tick they rise in): the guard reports each rise once.
//! * the **lock**: while the countermeasure ([`Actions::lock`]) or a failsafe is active,
//!   commands that change the mission, parameters, arming, or the mode (other than to RTL or
//!   LAND) are dropped before the bindings are asked ([`lock_verdict`]).
//!
//! The contracts of the bindings' methods:
//!
//! * `inputs` / `monitor_inputs` / `actuator_inputs` are called once per tick, in that order,
//!   and must return the machines' inputs of this tick; they should be functions of the
//!   observation (and the monitor's outputs); a panic trips the runtime-error failsafe;
//! * `actions` is called once per tick after the machines stepped; the mode it returns is
//!   held (commanded again while the vehicle is elsewhere) for as long as it is returned;
//! * `verdict` is called once per command read in the *previous* tick (the system answers an
//!   input in its next state), with this tick's outputs, and only for commands the lock lets
//!   through; the default forwards every command;
//! * `record` is the machines' columns of the trace file; the default records nothing.

use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use serde::Serialize;
use serde_json::Value;

use uas_mavlink::command::{Command, CommandClass};
use uas_mavlink::frame::LinkDrops;
use uas_mavlink::telemetry::{copter_mode, Telemetry, TelemetryEvent};
use uas_runtime::{AssumptionViolation, Controller};

use crate::route::MissionRoute;
use crate::zones::ZoneMap;

/// Everything a tick knows about the world.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// The tick number, from 0.
    pub tick: u64,
    /// Time since the run started.
    pub elapsed: Duration,
    /// The vehicle's last reported state.
    pub telemetry: &'a Telemetry,
    /// Zones and no-fly areas.
    pub zones: &'a ZoneMap,
    /// Ground-station commands held for this tick (guard mode; empty for an observer).
    pub commands: &'a [Command],
    /// Changes in the telemetry since the last tick.
    pub events: &'a [TelemetryEvent],
    /// `true` in guard mode (in the path, commands visible and deniable), `false` for an
    /// observer.
    pub in_path: bool,
    /// Frames the link policy dropped on the ground-station links since the last tick
    /// (unsigned, replayed, not allowed, over a rate, ...): what a monitor of the
    /// de-authentication and denial-of-service patterns counts. Zero for an observer.
    pub drops: LinkDrops,
    /// The mission as last downloaded from the autopilot (`None` before the first download,
    /// and from a change of the mission until it is downloaded again).
    pub route: Option<&'a MissionRoute>,
    /// When this tick's observation was taken (`None` in a replay, where the telemetry's
    /// receive times are those of the recording).
    pub now: Option<Instant>,
}

impl Observation<'_> {
    /// Whether the vehicle is inside a no-fly area now (false without a position).
    pub fn in_nofly(&self) -> bool {
        self.telemetry
            .position
            .is_some_and(|p| self.zones.in_nofly(p.lat, p.lon))
    }

    /// The name of the patrol zone the vehicle is in now.
    pub fn zone(&self) -> Option<&str> {
        let p = self.telemetry.position?;
        self.zones.zone_at(p.lat, p.lon).map(|z| z.name.as_str())
    }

    /// Whether the mission changed under the vehicle this tick (MISSION_CURRENT).
    pub fn mission_changed(&self) -> bool {
        self.events
            .iter()
            .any(|e| matches!(e, TelemetryEvent::MissionChanged { .. }))
    }
}

/// A mode to command the autopilot into.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ModeRequest {
    /// ArduCopter's custom mode ([`copter_mode`]).
    pub mode: u32,
    /// Why, for the log.
    pub reason: String,
}

/// What the bindings make of the actuator's outputs in one tick.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Actions {
    /// The mode the vehicle must be in now (the guard commands it when the vehicle is in
    /// another one, and keeps commanding it while the request stands).
    pub mode: Option<ModeRequest>,
    /// The alarms that are up in this tick (names): a level, listed in every tick the alarm
    /// is up. The runner reports each rising edge once ([`Tick::raised`]: the guard's timeline
    /// note, STATUSTEXT and report entry); the trace has the level in every tick.
    pub alarms: Vec<String>,
    /// The countermeasure lock: commands that would undo the countermeasure are dropped.
    pub lock: bool,
}

/// What happens to a held ground-station command.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "verdict", content = "reason", rename_all = "snake_case")]
pub enum Verdict {
    /// Forward it to the autopilot.
    Forward,
    /// Drop it (and tell the sender it was denied), with the reason.
    Drop(String),
}

/// The meaning of a monitor and an actuator on a vehicle: the application's part of a run.
pub trait Bindings {
    /// The monitor machine.
    type Monitor: Controller;
    /// The actuator machine.
    type Actuator: Controller;

    /// The monitor's inputs in this tick.
    fn monitor_inputs(&mut self, obs: &Observation<'_>) -> <Self::Monitor as Controller>::Inputs;

    /// The actuator's inputs in this tick, given the monitor's outputs of this tick.
    fn actuator_inputs(
        &mut self,
        obs: &Observation<'_>,
        monitor: &<Self::Monitor as Controller>::Outputs,
    ) -> <Self::Actuator as Controller>::Inputs;

    /// The actions the outputs of this tick ask for: the mode to hold, the alarms that are up
    /// (levels: every tick they are up; the runner reports the rising edges), the lock.
    fn actions(
        &mut self,
        obs: &Observation<'_>,
        monitor: &<Self::Monitor as Controller>::Outputs,
        actuator: &<Self::Actuator as Controller>::Outputs,
    ) -> Actions;

    /// Whether a held command goes through, given the actuator's outputs of the tick *after*
    /// the one that read it (a GR(1) system answers an input in its next state: `takeoff ->
    /// next(armed)`), only asked for commands the lock lets through.
    /// The default forwards every command (the lock still applies).
    fn verdict(
        &mut self,
        command: &Command,
        actuator: &<Self::Actuator as Controller>::Outputs,
    ) -> Verdict {
        let _ = (command, actuator);
        Verdict::Forward
    }

    /// The machines' inputs and outputs of a tick as JSON, for the trace file (build it with
    /// the re-exported `uas_guard::serde_json::json!`; `Value::Null`, the default, leaves them
    /// out).
    fn record(
        &self,
        monitor: (
            &<Self::Monitor as Controller>::Inputs,
            &<Self::Monitor as Controller>::Outputs,
        ),
        actuator: (
            &<Self::Actuator as Controller>::Inputs,
            &<Self::Actuator as Controller>::Outputs,
        ),
    ) -> Value {
        let _ = (monitor, actuator);
        Value::Null
    }
}

/// The meaning of one machine on a vehicle: the application's part of a run of a single
/// [`Controller`] ([`Runner::single`]). The machine reads its inputs from the observation and
/// its outputs are the actions: an alarm output, a mode to hold, the lock.
pub trait MachineBindings {
    /// The machine.
    type Machine: Controller;

    /// The machine's inputs in this tick.
    fn inputs(&mut self, obs: &Observation<'_>) -> <Self::Machine as Controller>::Inputs;

    /// The actions the outputs of this tick ask for: the mode to hold, the alarms that are up
    /// (levels: every tick they are up; the runner reports the rising edges), the lock.
    fn actions(
        &mut self,
        obs: &Observation<'_>,
        outputs: &<Self::Machine as Controller>::Outputs,
    ) -> Actions;

    /// Whether a held command goes through, given the outputs of the tick *after* the one
    /// that read it, only asked for commands the lock lets through. The default forwards
    /// every command.
    fn verdict(
        &mut self,
        command: &Command,
        outputs: &<Self::Machine as Controller>::Outputs,
    ) -> Verdict {
        let _ = (command, outputs);
        Verdict::Forward
    }

    /// The machine's inputs and outputs of a tick as JSON, for the trace file (build it with
    /// the re-exported `uas_guard::serde_json::json!`; `Value::Null`, the default, leaves them
    /// out).
    fn record(
        &self,
        inputs: &<Self::Machine as Controller>::Inputs,
        outputs: &<Self::Machine as Controller>::Outputs,
    ) -> Value {
        let _ = (inputs, outputs);
        Value::Null
    }
}

/// What one step of the machines produced.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stepped {
    /// What the outputs ask for.
    pub actions: Actions,
    /// The machines' inputs and outputs for the trace file (`Value::Null`: nothing).
    pub record: Value,
}

/// What a [`Runner`] steps each tick: a [`Single`] machine, a monitor and actuator [`Pair`],
/// or an application's own arrangement. The runner calls [`Machines::step`] once per tick
/// until a failsafe, then [`Machines::verdict`] for each command of the previous tick that
/// the lock lets through; it catches panics of both (the runtime-error failsafe).
pub trait Machines {
    /// The machines' names, for logs (`Runner`'s `Debug`).
    fn names(&self) -> Vec<String>;

    /// Builds the inputs from the observation, steps every machine and reads the actions.
    /// An input that breaks a machine's assumption is an `Err` (the runner trips the
    /// failsafe with it); the outputs are kept for [`Machines::verdict`].
    fn step(&mut self, obs: &Observation<'_>) -> Result<Stepped, FailsafeReason>;

    /// Whether a held command goes through, by the outputs of the last step.
    fn verdict(&mut self, command: &Command) -> Verdict;
}

/// One machine under its [`MachineBindings`]: the [`Machines`] of [`Runner::single`].
pub struct Single<B: MachineBindings> {
    machine: B::Machine,
    bindings: B,
    outputs: Option<<B::Machine as Controller>::Outputs>,
}

impl<B: MachineBindings> Single<B> {
    /// A fresh machine and its bindings.
    pub fn new(machine: B::Machine, bindings: B) -> Self {
        Single {
            machine,
            bindings,
            outputs: None,
        }
    }

    /// The machine.
    pub fn machine(&self) -> &B::Machine {
        &self.machine
    }

    /// The bindings.
    pub fn bindings(&self) -> &B {
        &self.bindings
    }
}

impl<B: MachineBindings> Machines for Single<B> {
    fn names(&self) -> Vec<String> {
        vec![<B::Machine as Controller>::NAME.to_string()]
    }

    fn step(&mut self, obs: &Observation<'_>) -> Result<Stepped, FailsafeReason> {
        let i = self.bindings.inputs(obs);
        let o = self.machine.step(&i)?;
        let record = self.bindings.record(&i, &o);
        let actions = self.bindings.actions(obs, &o);
        self.outputs = Some(o);
        Ok(Stepped { actions, record })
    }

    fn verdict(&mut self, command: &Command) -> Verdict {
        match &self.outputs {
            Some(o) => self.bindings.verdict(command, o),
            None => Verdict::Drop("the machine has not stepped".into()),
        }
    }
}

/// A monitor and an actuator under their [`Bindings`]: the [`Machines`] of [`Runner::new`].
/// Each step runs the monitor first, then the actuator with the monitor's outputs.
pub struct Pair<B: Bindings> {
    monitor: B::Monitor,
    actuator: B::Actuator,
    bindings: B,
    actuator_outputs: Option<<B::Actuator as Controller>::Outputs>,
}

impl<B: Bindings> Pair<B> {
    /// Two fresh machines and their bindings.
    pub fn new(monitor: B::Monitor, actuator: B::Actuator, bindings: B) -> Self {
        Pair {
            monitor,
            actuator,
            bindings,
            actuator_outputs: None,
        }
    }

    /// The monitor.
    pub fn monitor(&self) -> &B::Monitor {
        &self.monitor
    }

    /// The actuator.
    pub fn actuator(&self) -> &B::Actuator {
        &self.actuator
    }

    /// The bindings.
    pub fn bindings(&self) -> &B {
        &self.bindings
    }
}

impl<B: Bindings> Machines for Pair<B> {
    fn names(&self) -> Vec<String> {
        vec![
            <B::Monitor as Controller>::NAME.to_string(),
            <B::Actuator as Controller>::NAME.to_string(),
        ]
    }

    fn step(&mut self, obs: &Observation<'_>) -> Result<Stepped, FailsafeReason> {
        let mi = self.bindings.monitor_inputs(obs);
        let mo = self.monitor.step(&mi)?;
        let ai = self.bindings.actuator_inputs(obs, &mo);
        let ao = self.actuator.step(&ai)?;
        let record = self.bindings.record((&mi, &mo), (&ai, &ao));
        let actions = self.bindings.actions(obs, &mo, &ao);
        self.actuator_outputs = Some(ao);
        Ok(Stepped { actions, record })
    }

    fn verdict(&mut self, command: &Command) -> Verdict {
        match &self.actuator_outputs {
            Some(o) => self.bindings.verdict(command, o),
            None => Verdict::Drop("the machines have not stepped".into()),
        }
    }
}

/// The safe action of a failsafe: a flight mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum SafeAction {
    /// Return to launch (the default).
    #[default]
    Rtl,
    /// Land where it is.
    Land,
    /// Hold position (LOITER).
    Loiter,
    /// Stop now (BRAKE).
    Brake,
}

impl SafeAction {
    /// ArduCopter's custom mode for this action.
    pub fn mode(self) -> u32 {
        match self {
            SafeAction::Rtl => copter_mode::RTL,
            SafeAction::Land => copter_mode::LAND,
            SafeAction::Loiter => copter_mode::LOITER,
            SafeAction::Brake => copter_mode::BRAKE,
        }
    }
}

/// Why a failsafe tripped.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FailsafeReason {
    /// A machine's inputs broke one of its assumptions: the environment is not what the
    /// controller was synthesized for, so its guarantees no longer hold.
    Assumption {
        /// The machine.
        machine: String,
        /// The assumption's label.
        assumption: String,
        /// Whether it was an initial assumption.
        initial: bool,
    },
    /// No heartbeat from the autopilot within the timeout.
    LinkLost {
        /// Which link (`autopilot` or a ground-station connection string).
        link: String,
        /// How long the link has been silent, milliseconds.
        silent_ms: u64,
    },
    /// Something failed at run time (a panic caught in the bindings or a machine, a link
    /// that cannot be written).
    RuntimeError {
        /// What.
        message: String,
    },
}

impl fmt::Display for FailsafeReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FailsafeReason::Assumption {
                machine,
                assumption,
                initial,
            } => write!(
                f,
                "{machine}: the {} break the assumption `{assumption}`",
                if *initial { "initial inputs" } else { "inputs" }
            ),
            FailsafeReason::LinkLost { link, silent_ms } => write!(
                f,
                "link lost: no heartbeat on {link} for {:.1} s",
                *silent_ms as f64 / 1000.0
            ),
            FailsafeReason::RuntimeError { message } => write!(f, "runtime error: {message}"),
        }
    }
}

impl From<AssumptionViolation> for FailsafeReason {
    fn from(v: AssumptionViolation) -> Self {
        FailsafeReason::Assumption {
            machine: v.machine.to_string(),
            assumption: v.assumption.to_string(),
            initial: v.initial,
        }
    }
}

/// A tripped failsafe.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Failsafe {
    /// Why.
    pub reason: FailsafeReason,
    /// What was done.
    pub action: SafeAction,
    /// In which tick.
    pub tick: u64,
}

/// The result of one tick.
#[derive(Clone, Debug, Serialize)]
pub struct Tick {
    /// The machines' inputs and outputs (from the bindings' `record`), `null` when they were
    /// not stepped.
    pub machines: Value,
    /// What the outputs ask for (after a failsafe: its safe mode and the lock).
    pub actions: Actions,
    /// One verdict per command of the *previous* tick's observation, in order: a command
    /// read in tick `t` is judged by the outputs of tick `t + 1`.
    pub verdicts: Vec<Verdict>,
    /// The failsafe that tripped in this tick, if one did.
    pub tripped: Option<Failsafe>,
    /// The alarms that rose in this tick: in [`Actions::alarms`] now, not in the tick before.
    pub raised: Vec<String>,
}

/// The application's [`Machines`], stepped at each tick, with failsafes, alarm edges and the
/// countermeasure lock. Built by [`Runner::single`] (one machine), [`Runner::new`] (a monitor
/// and an actuator) or [`Runner::with_machines`].
pub struct Runner<M: Machines> {
    machines: M,
    safe_action: SafeAction,
    failsafe: Option<Failsafe>,
    ticks: u64,
    judging: Vec<Command>,
    // The alarms up in the last tick.
    alarms_up: Vec<String>,
}

impl<M: Machines> fmt::Debug for Runner<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Runner")
            .field("machines", &self.machines.names())
            .field("failsafe", &self.failsafe)
            .field("ticks", &self.ticks)
            .finish()
    }
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic".to_string()
    }
}

impl<B: Bindings> Runner<Pair<B>> {
    /// A runner of a fresh monitor and actuator under `bindings`; failsafes take
    /// `safe_action`.
    pub fn new(
        monitor: B::Monitor,
        actuator: B::Actuator,
        bindings: B,
        safe_action: SafeAction,
    ) -> Self {
        Runner::with_machines(Pair::new(monitor, actuator, bindings), safe_action)
    }

    /// The bindings.
    pub fn bindings(&self) -> &B {
        self.machines.bindings()
    }

    /// The monitor.
    pub fn monitor(&self) -> &B::Monitor {
        self.machines.monitor()
    }

    /// The actuator.
    pub fn actuator(&self) -> &B::Actuator {
        self.machines.actuator()
    }
}

impl<B: MachineBindings> Runner<Single<B>> {
    /// A runner of one fresh machine under `bindings`; failsafes take `safe_action`.
    pub fn single(machine: B::Machine, bindings: B, safe_action: SafeAction) -> Self {
        Runner::with_machines(Single::new(machine, bindings), safe_action)
    }

    /// The bindings.
    pub fn bindings(&self) -> &B {
        self.machines.bindings()
    }

    /// The machine.
    pub fn machine(&self) -> &B::Machine {
        self.machines.machine()
    }
}

impl<M: Machines> Runner<M> {
    /// A runner of any [`Machines`]; failsafes take `safe_action`.
    pub fn with_machines(machines: M, safe_action: SafeAction) -> Self {
        Runner {
            machines,
            safe_action,
            failsafe: None,
            ticks: 0,
            judging: Vec::new(),
            alarms_up: Vec::new(),
        }
    }

    /// The machines.
    pub fn machines(&self) -> &M {
        &self.machines
    }

    /// The latched failsafe, if one tripped.
    pub fn failsafe(&self) -> Option<&Failsafe> {
        self.failsafe.as_ref()
    }

    /// Trips the failsafe from outside (the guard does for a lost link). Only the first
    /// failsafe of a run counts; later ones are logged and return `None`.
    pub fn trip(&mut self, reason: FailsafeReason, tick: u64) -> Option<Failsafe> {
        if let Some(f) = &self.failsafe {
            tracing::warn!(latched = %f.reason, also = %reason, "failsafe already latched");
            return None;
        }
        let f = Failsafe {
            reason,
            action: self.safe_action,
            tick,
        };
        tracing::error!(reason = %f.reason, action = ?f.action, tick, "FAILSAFE");
        self.failsafe = Some(f.clone());
        Some(f)
    }

    fn locked_tick(&mut self, obs: &Observation<'_>, tripped: Option<Failsafe>) -> Tick {
        let actions = Actions {
            mode: Some(ModeRequest {
                mode: self.safe_action.mode(),
                reason: match &self.failsafe {
                    Some(f) => format!("failsafe: {}", f.reason),
                    None => "failsafe".to_string(),
                },
            }),
            alarms: Vec::new(),
            lock: true,
        };
        let verdicts = self
            .judging
            .iter()
            .map(|c| lock_verdict(c).unwrap_or(Verdict::Forward))
            .collect();
        self.judging = obs.commands.to_vec();
        self.alarms_up.clear();
        Tick {
            machines: Value::Null,
            actions,
            verdicts,
            tripped,
            raised: Vec::new(),
        }
    }

    /// The commands read in the last tick, judged in the next one.
    pub fn judging(&self) -> &[Command] {
        &self.judging
    }

    /// One tick: step the machines (a pair: the monitor, then the actuator), read the actions
    /// and the verdicts on the previous tick's commands, and find the alarms that rose. After
    /// a failsafe, the machines stay where they were and the tick asks for the safe mode.
    pub fn tick(&mut self, obs: &Observation<'_>) -> Tick {
        self.ticks += 1;
        if self.failsafe.is_some() {
            return self.locked_tick(obs, None);
        }
        let result = catch_unwind(AssertUnwindSafe(|| -> Result<_, FailsafeReason> {
            let Stepped {
                actions,
                record: machines,
            } = self.machines.step(obs)?;
            let verdicts = self
                .judging
                .iter()
                .map(|c| match lock_verdict(c) {
                    Some(v) if actions.lock => v,
                    _ => self.machines.verdict(c),
                })
                .collect();
            Ok(Tick {
                machines,
                actions,
                verdicts,
                tripped: None,
                raised: Vec::new(),
            })
        }));
        let reason = match result {
            Ok(Ok(mut t)) => {
                self.judging = obs.commands.to_vec();
                let mut up: Vec<String> = Vec::new();
                for a in &t.actions.alarms {
                    if up.contains(a) {
                        continue;
                    }
                    if !self.alarms_up.contains(a) {
                        tracing::warn!(alarm = %a, tick = obs.tick, "ALARM");
                        t.raised.push(a.clone());
                    }
                    up.push(a.clone());
                }
                self.alarms_up = up;
                return t;
            }
            Ok(Err(r)) => r,
            Err(p) => FailsafeReason::RuntimeError {
                message: format!(
                    "panic in a controller or its bindings: {}",
                    panic_message(p)
                ),
            },
        };
        let tripped = self.trip(reason, obs.tick);
        self.locked_tick(obs, tripped)
    }
}

/// The lock's verdict on a command: `Some(Drop)` for commands that would undo a
/// countermeasure, `None` for those it lets through.
pub fn lock_verdict(c: &Command) -> Option<Verdict> {
    let why = match c.class() {
        CommandClass::Mode => match c {
            Command::SetMode(m) if *m == copter_mode::RTL || *m == copter_mode::LAND => {
                return None
            }
            Command::Rtl | Command::Land => return None,
            _ => "mode changes other than RTL and LAND are locked",
        },
        CommandClass::Mission => "the mission is locked",
        CommandClass::Param => "parameters are locked",
        CommandClass::Arming => "arming and take-off are locked",
        CommandClass::Navigation => "guided targets are locked",
        CommandClass::Other => return None,
    };
    Some(Verdict::Drop(format!("countermeasure active: {why}")))
}
