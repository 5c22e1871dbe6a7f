//! A geofence and low-battery guard for an ArduCopter, written as a vendor would, from
//! `docs/runtime.md` ("Your own machines on a vehicle", which shows this file): its own `gr1!`
//! machine, its inputs from telemetry and its outputs as mode commands and an alarm.
//! [`fly`] runs it on the built-in simulated vehicle or, by the same code, on an autopilot
//! (`--connect`), with the library's scripted ground station flying a mission.

use uas_guard::runner::{
    Actions, MachineBindings, ModeRequest, Observation, Runner, SafeAction, Single,
};
use uas_guard::serde_json::{json, Value};
use uas_guard::signals;
use uas_mavlink::telemetry::copter_mode;
use uas_runtime::Bounded;

pub mod fly;

uas_runtime::gr1! {
    /// A geofence and low-battery guard: raises `alarm` when the battery runs low in flight
    /// (for the rest of the flight, docs/patterns.md P14) and asks for RTL on the alarm or
    /// outside the fence, for LAND when the battery is empty.
    pub machine Fence {
        /// `Mission`: nothing (the ground station's mission goes on); `Rtl`, `Land`: that mode.
        enum Mode { Mission, Rtl, Land }
        env { in_fence: bool, battery: 0..=3, armed: bool }
        sys { alarm: bool, mode: Mode }
        assume {
            // A battery does not recover in flight (the bindings keep the lowest level).
            drains: always armed & next(armed) -> next(battery) <= battery;
            flights_end: infinitely_often !armed;
        }
        define empty = armed & battery == 0;
        define go_home = armed & !empty & (alarm | !in_fence);
        guarantee {
            uas::low_battery(scope = armed, battery_low = battery <= 1, alarm);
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
    /// A runner of a fresh machine on these bindings; a failsafe commands `safe`.
    pub fn runner(safe: SafeAction) -> Runner<Single<FenceBindings>> {
        Runner::single(Fence::new(), FenceBindings::default(), safe)
    }
}

impl MachineBindings for FenceBindings {
    type Machine = Fence;

    fn inputs(&mut self, obs: &Observation<'_>) -> fence::Inputs {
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
        let in_fence = match (obs.telemetry.position, obs.zones.get(FENCE)) {
            (Some(p), Some(fence)) => fence.contains(&obs.zones.home, p.lat, p.lon),
            _ => false,
        };
        fence::Inputs {
            in_fence,
            battery: Bounded::saturating(self.battery),
            armed,
        }
    }

    fn actions(&mut self, _: &Observation<'_>, out: &fence::Outputs) -> Actions {
        let (mode, reason) = match out.mode {
            fence::Mode::Mission => (None, ""),
            fence::Mode::Rtl if out.alarm => (Some(copter_mode::RTL), LOW_BATTERY),
            fence::Mode::Rtl => (Some(copter_mode::RTL), "outside the fence"),
            fence::Mode::Land => (Some(copter_mode::LAND), "battery empty"),
        };
        Actions {
            mode: mode.map(|mode| ModeRequest {
                mode,
                reason: reason.into(),
            }),
            alarms: if out.alarm {
                vec![LOW_BATTERY.into()]
            } else {
                Vec::new()
            },
            // While a mode is requested, the runner drops the commands that would undo it.
            lock: mode.is_some(),
        }
    }

    // `verdict` is the default: every command the lock lets through is forwarded.

    fn record(&self, i: &fence::Inputs, o: &fence::Outputs) -> Value {
        json!({
            "in_fence": i.in_fence,
            "battery": i.battery.get(),
            "armed": i.armed,
            "alarm": o.alarm,
            "mode": format!("{:?}", o.mode),
        })
    }
}
