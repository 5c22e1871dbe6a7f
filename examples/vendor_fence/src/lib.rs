//! A geofence and low-battery guard for an ArduCopter, written as a vendor would, from
//! `docs/runtime.md` ("Your own machines on a vehicle", which shows this file): its own `gr1!`
//! machines, their inputs from telemetry and their outputs as mode commands and an alarm.
//! [`fly`] runs them on the built-in simulated vehicle or, by the same code, on an autopilot
//! (`--connect`), with the library's scripted ground station flying a mission.

use uas_guard::runner::{Actions, Bindings, ModeRequest, Observation, Runner, SafeAction, Verdict};
use uas_guard::serde_json::{json, Value};
use uas_guard::signals;
use uas_mavlink::command::Command;
use uas_mavlink::telemetry::copter_mode;
use uas_runtime::Bounded;

pub mod fly;

uas_runtime::gr1! {
    /// Raises `alarm` when the battery runs low in flight, for the rest of the flight
    /// (docs/patterns.md, P14).
    pub monitor FenceMonitor {
        env { battery: 0..=3, armed: bool }
        sys { alarm: bool }
        assume {
            // A battery does not recover in flight (the bindings keep the lowest level).
            drains: always armed & next(armed) -> next(battery) <= battery;
        }
        guarantee { uas::low_battery(scope = armed, battery_low = battery <= 1, alarm); }
    }

    /// What the guard asks the autopilot for.
    pub machine FenceActuator {
        /// `Mission`: nothing (the ground station's mission goes on); `Rtl`, `Land`: that mode.
        enum Mode { Mission, Rtl, Land }
        env { in_fence: bool, battery: 0..=3, armed: bool, alarm: bool }
        sys { mode: Mode }
        assume { flights_end: infinitely_often !armed; }
        define empty = armed & battery == 0;
        define go_home = armed & !empty & (alarm | !in_fence);
        guarantee {
            land_when_empty: always empty -> mode == Mode::Land;
            home_on_alarm: always go_home -> mode == Mode::Rtl;
            // Without this clause, LAND with a full battery meets every other one.
            fly_when_fine: always !empty & !go_home -> mode == Mode::Mission;
            released: infinitely_often mode == Mode::Mission;
        }
    }
}

/// The zone of the zone map that is the fence.
pub const FENCE: &str = "fence";
/// The alarm's name in the guard's report, timeline and STATUSTEXT.
pub const LOW_BATTERY: &str = "low battery";

/// The battery level of the spec from the remaining capacity in percent: 0 below 25 %, 1
/// below 50 %, 2 below 75 %, else 3.
pub fn battery_level(pct: i64) -> i64 {
    (pct / 25).clamp(0, 3)
}

/// What the machines' variables mean on the vehicle.
#[derive(Debug, Default)]
pub struct FenceBindings {
    /// The battery level of this tick, the lowest since the vehicle armed.
    battery: i64,
    /// Whether the vehicle was armed in the last tick.
    was_armed: bool,
}

impl FenceBindings {
    /// A runner of fresh machines on these bindings; a failsafe commands `safe`.
    pub fn runner(safe: SafeAction) -> Runner<FenceBindings> {
        Runner::new(
            FenceMonitor::new(),
            FenceActuator::new(),
            FenceBindings::default(),
            safe,
        )
    }
}

impl Bindings for FenceBindings {
    type Monitor = FenceMonitor;
    type Actuator = FenceActuator;

    fn monitor_inputs(&mut self, obs: &Observation<'_>) -> fence_monitor::Inputs {
        let armed = signals::armed(obs);
        let now = battery_level(signals::battery_pct(obs));
        // A reading that bounces back over a band edge in flight would break `drains` (and
        // trip the failsafe): in flight, keep the lowest level.
        self.battery = if armed && self.was_armed {
            now.min(self.battery)
        } else {
            now
        };
        self.was_armed = armed;
        fence_monitor::Inputs {
            battery: Bounded::saturating(self.battery),
            armed,
        }
    }

    fn actuator_inputs(
        &mut self,
        obs: &Observation<'_>,
        monitor: &fence_monitor::Outputs,
    ) -> fence_actuator::Inputs {
        let in_fence = match (obs.telemetry.position, obs.zones.get(FENCE)) {
            (Some(p), Some(fence)) => fence.contains(&obs.zones.home, p.lat, p.lon),
            _ => false,
        };
        fence_actuator::Inputs {
            in_fence,
            battery: Bounded::saturating(self.battery),
            armed: signals::armed(obs),
            alarm: monitor.alarm,
        }
    }

    fn actions(
        &mut self,
        _: &Observation<'_>,
        monitor: &fence_monitor::Outputs,
        actuator: &fence_actuator::Outputs,
    ) -> Actions {
        let (mode, reason) = match actuator.mode {
            fence_actuator::Mode::Mission => (None, ""),
            fence_actuator::Mode::Rtl if monitor.alarm => (Some(copter_mode::RTL), LOW_BATTERY),
            fence_actuator::Mode::Rtl => (Some(copter_mode::RTL), "outside the fence"),
            fence_actuator::Mode::Land => (Some(copter_mode::LAND), "battery empty"),
        };
        Actions {
            mode: mode.map(|mode| ModeRequest {
                mode,
                reason: reason.into(),
            }),
            alarms: if monitor.alarm {
                vec![LOW_BATTERY.into()]
            } else {
                Vec::new()
            },
            lock: mode.is_some(),
        }
    }

    fn verdict(&mut self, _: &Command, _: &fence_actuator::Outputs) -> Verdict {
        // While a mode is requested the lock drops what would undo it; nothing else is judged.
        Verdict::Forward
    }

    fn record(
        &self,
        (mi, mo): (&fence_monitor::Inputs, &fence_monitor::Outputs),
        (ai, ao): (&fence_actuator::Inputs, &fence_actuator::Outputs),
    ) -> Value {
        json!({
            "battery": mi.battery.get(),
            "armed": mi.armed,
            "in_fence": ai.in_fence,
            "alarm": mo.alarm,
            "mode": format!("{:?}", ao.mode),
        })
    }
}
