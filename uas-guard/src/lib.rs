//! `uas-guard`: synthesized controllers on a vehicle. One machine, or a monitor and an
//! actuator (machines of `uas-runtime`'s `gr1!`), ticked at a fixed rate, fed from MAVLink
//! telemetry and the ground station's commands, answering with forwarded or dropped commands
//! and mode changes.
//!
//! * [`runner`]: the [`Runner`](runner::Runner) steps one machine under the application's
//!   [`MachineBindings`](runner::MachineBindings) ([`Runner::single`](runner::Runner::single)),
//!   or a monitor and then an actuator with the monitor's outputs under
//!   [`Bindings`](runner::Bindings) ([`Runner::new`](runner::Runner::new)): what the
//!   machines' variables mean on a vehicle; with failsafes, alarm edges and the
//!   countermeasure lock;
//! * [`guard`]: the [`Guard`](guard::Guard) runs a runner on MAVLink links, in the path
//!   between ground station and autopilot (guard mode) or beside them (observer mode);
//! * [`zones`]: named polygons and no-fly areas from TOML;
//! * [`signals`]: the catalogue of named input signals (what a monitor's inputs can mean on an
//!   ArduCopter);
//! * [`trace`]: JSON-lines trace files, one line per tick;
//! * `replay` (feature `replay`): offline forensics, a telemetry log replayed through a monitor
//!   synthesized at run time by the `uas-spec` engine;
//! * `synthesized` (feature `run`): a spec file's machines synthesized at start-up and bound by
//!   name to signals and countermeasures, the runner's `Machines` without Rust (`uas-spec run`).
//!
//! MAVLink itself (framing, links, signing, telemetry, commands, tlog files) is the
//! `uas-mavlink` crate. The guide is `docs/runtime.md` of the uas-spec repository.
//!
//! One machine: return home when the battery runs low, and keep the ground station from
//! taking the vehicle back (the lock):
//!
//! ```
//! use std::time::Duration;
//! use uas_guard::runner::{Actions, MachineBindings, ModeRequest, Observation, Runner, SafeAction, Verdict};
//! use uas_guard::{signals, zones::ZoneMap};
//! use uas_mavlink::command::Command;
//! use uas_mavlink::geo::LocalFrame;
//! use uas_mavlink::telemetry::{copter_mode, Battery, Telemetry};
//!
//! uas_runtime::gr1! {
//!     /// Returns home for good once the battery is low.
//!     machine LowBattery {
//!         env { low: bool }
//!         sys { rtl: bool }
//!         guarantee { init !rtl; always next(rtl) <-> rtl | next(low); }
//!     }
//! }
//!
//! struct Battery20;
//!
//! impl MachineBindings for Battery20 {
//!     type Machine = LowBattery;
//!     fn inputs(&mut self, obs: &Observation<'_>) -> low_battery::Inputs {
//!         low_battery::Inputs { low: signals::battery_low(obs) } // below 20 %
//!     }
//!     fn actions(&mut self, _: &Observation<'_>, o: &low_battery::Outputs) -> Actions {
//!         Actions {
//!             mode: o.rtl.then(|| ModeRequest { mode: copter_mode::RTL, reason: "battery low".into() }),
//!             alarms: if o.rtl { vec!["battery low".into()] } else { vec![] },
//!             lock: o.rtl,
//!         }
//!     }
//!     // `verdict` (default: forward) and `record` (default: nothing in the trace) left out.
//! }
//!
//! let mut runner = Runner::single(LowBattery::new(), Battery20, SafeAction::Land);
//! let zones = ZoneMap { home: LocalFrame { lat: 0.0, lon: 0.0 }, zones: vec![] };
//! let mut tick = |n: u64, pct: u8, commands: &[Command]| {
//!     let mut telemetry = Telemetry::new(1);
//!     telemetry.battery = Some(Battery { voltage_v: 12.0, current_a: None, remaining_pct: Some(pct) });
//!     let obs = Observation {
//!         tick: n,
//!         elapsed: Duration::from_millis(100 * n),
//!         telemetry: &telemetry,
//!         zones: &zones,
//!         commands,
//!         events: &[],
//!         in_path: true,
//!         drops: Default::default(),
//!         route: None,
//!         now: None,
//!     };
//!     runner.tick(&obs)
//! };
//! assert_eq!(tick(0, 60, &[]).actions.mode, None);
//! let t = tick(1, 15, &[Command::SetMode(copter_mode::AUTO)]);
//! assert_eq!(t.actions.mode.map(|m| m.mode), Some(copter_mode::RTL));
//! assert_eq!(t.raised, ["battery low"]); // the rising edge, reported once
//! let t = tick(2, 15, &[]);
//! assert!(t.raised.is_empty()); // still up (in `t.actions.alarms`), no new edge
//! // The AUTO read in tick 1 is judged in tick 2, under the lock: dropped.
//! assert!(matches!(t.verdicts[..], [Verdict::Drop(_)]));
//! ```
//!
//! A monitor and an actuator, the monitor's alarm wired into the actuator:
//!
//! ```
//! use std::time::Duration;
//! use uas_guard::runner::{Actions, Bindings, ModeRequest, Observation, Runner, SafeAction, Verdict};
//! use uas_guard::zones::ZoneMap;
//! use uas_mavlink::command::Command;
//! use uas_mavlink::geo::LocalFrame;
//! use uas_mavlink::telemetry::{copter_mode, Telemetry};
//!
//! uas_runtime::gr1! {
//!     /// Raises `alarm` for good once the mission is cleared.
//!     machine Watch {
//!         env { cleared: bool }
//!         sys { alarm: bool }
//!         guarantee { init !alarm; always next(alarm) <-> alarm | next(cleared); }
//!     }
//!     /// Returns home on an alarm.
//!     machine Act {
//!         env { attack: bool }
//!         sys { rtl: bool }
//!         guarantee { init !rtl; always next(rtl) <-> next(attack); }
//!     }
//! }
//!
//! struct Patrol;
//!
//! impl Bindings for Patrol {
//!     type Monitor = Watch;
//!     type Actuator = Act;
//!     fn monitor_inputs(&mut self, obs: &Observation<'_>) -> watch::Inputs {
//!         watch::Inputs { cleared: obs.commands.contains(&Command::MissionClear) }
//!     }
//!     fn actuator_inputs(&mut self, _: &Observation<'_>, m: &watch::Outputs) -> act::Inputs {
//!         act::Inputs { attack: m.alarm }
//!     }
//!     fn actions(&mut self, _: &Observation<'_>, m: &watch::Outputs, a: &act::Outputs) -> Actions {
//!         Actions {
//!             mode: a.rtl.then(|| ModeRequest { mode: copter_mode::RTL, reason: "alarm".into() }),
//!             alarms: if m.alarm { vec!["mission cleared".into()] } else { vec![] },
//!             lock: a.rtl,
//!         }
//!     }
//!     fn verdict(&mut self, _: &Command, _: &act::Outputs) -> Verdict {
//!         Verdict::Forward
//!     }
//!     fn record(
//!         &self,
//!         _: (&watch::Inputs, &watch::Outputs),
//!         _: (&act::Inputs, &act::Outputs),
//!     ) -> serde_json::Value {
//!         serde_json::Value::Null
//!     }
//! }
//!
//! let mut runner = Runner::new(Watch::new(), Act::new(), Patrol, SafeAction::Rtl);
//! let telemetry = Telemetry::new(1);
//! let zones = ZoneMap { home: LocalFrame { lat: 0.0, lon: 0.0 }, zones: vec![] };
//! let mut tick = |n: u64, commands: &[Command]| {
//!     let obs = Observation {
//!         tick: n,
//!         elapsed: Duration::from_millis(100 * n),
//!         telemetry: &telemetry,
//!         zones: &zones,
//!         commands,
//!         events: &[],
//!         in_path: true,
//!         drops: Default::default(),
//!         route: None,
//!         now: None,
//!     };
//!     runner.tick(&obs)
//! };
//! assert_eq!(tick(0, &[]).actions.mode, None);
//! let t = tick(1, &[Command::MissionClear]);
//! assert_eq!(t.actions.alarms, ["mission cleared"]);
//! assert_eq!(t.raised, ["mission cleared"]); // the rising edge, reported once
//! assert_eq!(t.actions.mode.map(|m| m.mode), Some(copter_mode::RTL));
//! // The countermeasure lock is on: a mode change back to AUTO, read in this tick, is dropped
//! // in the next.
//! tick(2, &[Command::SetMode(copter_mode::AUTO)]);
//! assert!(matches!(tick(3, &[]).verdicts[..], [Verdict::Drop(_)]));
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod guard;
#[cfg(feature = "replay")]
pub mod replay;
pub mod route;
pub mod runner;
pub mod signals;
#[cfg(feature = "run")]
pub mod synthesized;
pub mod trace;
pub mod zones;

/// The JSON of [`runner::Bindings::record`] (the trace file's machine columns), re-exported so
/// that bindings need no `serde_json` dependency of their own: `uas_guard::serde_json::json!`.
pub use serde_json;
