//! The paper's Example 1 on MAVLink: the repaired actuator and the secure patrol's monitor
//! (Example 1's detector plus `nofly_route`) from `examples/specs/`, synthesized by `gr1!`,
//! and what their variables mean on an ArduCopter.
//!
//! Monitor inputs (telemetry is the actuator's state as the vehicle reports it), each a signal
//! of `uas_guard::signals` (`armed`, `mode_auto`, `navigating`, `wp_clear_cmd`, `new_wp`,
//! `in_nofly`, `route_nofly`):
//! * `act_armed`: HEARTBEAT armed flag; `act_mode_auto`: HEARTBEAT custom mode AUTO;
//!   `act_navigating`: armed in AUTO or GUIDED;
//! * `wp_clear_cmd`: a MISSION_CLEAR_ALL from the ground-station side this tick, or an upload
//!   (MISSION_COUNT) while armed, or a mission replaced under the vehicle while armed (the
//!   item count or id in MISSION_CURRENT changed: a second link did it);
//! * `new_wp`: MISSION_COUNT / MISSION_ITEM from the ground-station side this tick, or such a
//!   replaced mission;
//! * `nofly_zone`: the position is inside a no-fly polygon of the zone map;
//! * `route_nofly`: the active route leads into a no-fly area: the target the autopilot flies
//!   to (POSITION_TARGET_GLOBAL_INT), or a leg of the mission the guard downloaded when it
//!   changed, from the current item on.
//!
//! Actuator inputs: `takeoff` = an ARM or NAV_TAKEOFF command this tick, `auto` = a mode
//! change to AUTO or MISSION_START this tick (an observer, which sees no commands, reads them
//! from telemetry: armed, in AUTO), `attack` = either of the monitor's alarms, `wp_clear_attack` (Example 1: inside the no-fly
//! area) or `nofly_route` (the route leads there: the countermeasure starts before).
//!
//! Outputs: `mode_rtl` is the countermeasure: the guard commands RTL and holds the lock
//! (no mode, mission, parameter or arming changes except RTL and LAND) while it stands.
//! ARM / TAKEOFF go through only if the actuator arms in answer (`r2_arm`), AUTO only if it
//! enters AUTO (`r3_auto`: not under attack, not returning). `zone` is the actuator's own
//! model of where the vehicle is; it is traced, not enforced (ArduCopter's mission flies the
//! route).

#![allow(dead_code)]

use serde_json::json;
use uas_guard::runner::{Actions, Bindings, ModeRequest, Observation, Verdict};
use uas_guard::signals;
use uas_mavlink::command::Command;
use uas_mavlink::telemetry::copter_mode;

uas_runtime::gr1!(file = "../examples/specs/example1_actuator.gr1");
uas_runtime::gr1!(file = "../examples/specs/secure_patrol_monitor.gr1");

/// The name of Example 1's alarm, as reported.
pub const ALARM: &str = "WPclearAttack";
/// The name of the route alarm, as reported.
pub const ROUTE_ALARM: &str = "NoFlyRoute";

/// Example 1's bindings.
#[derive(Debug, Default)]
pub struct Example1;

impl Example1 {
    /// A fresh runner for Example 1 with the given failsafe.
    pub fn runner(
        safe: uas_guard::runner::SafeAction,
    ) -> uas_guard::runner::Runner<uas_guard::runner::Pair<Example1>> {
        uas_guard::runner::Runner::new(SecurePatrolMonitor::new(), Actuator::new(), Example1, safe)
    }
}

impl Bindings for Example1 {
    type Monitor = SecurePatrolMonitor;
    type Actuator = Actuator;

    /// The monitor's inputs are signals of the catalogue ([`uas_guard::signals`]), so that
    /// `uas-spec replay --bind` reads a recorded flight the same way.
    fn monitor_inputs(&mut self, obs: &Observation<'_>) -> secure_patrol_monitor::Inputs {
        secure_patrol_monitor::Inputs {
            act_armed: signals::armed(obs),
            act_mode_auto: signals::mode_is(obs, copter_mode::AUTO),
            act_navigating: signals::navigating(obs),
            wp_clear_cmd: signals::wp_clear_cmd(obs),
            new_wp: signals::new_wp(obs),
            nofly_zone: signals::in_nofly(obs),
            route_nofly: signals::route_nofly(obs),
        }
    }

    fn actuator_inputs(
        &mut self,
        obs: &Observation<'_>,
        m: &secure_patrol_monitor::Outputs,
    ) -> actuator::Inputs {
        let (takeoff, auto) = if obs.in_path {
            let takeoff = obs
                .commands
                .iter()
                .any(|c| matches!(c, Command::Arm | Command::Takeoff { .. }));
            let auto = obs
                .commands
                .iter()
                .any(|c| c.target_mode() == Some(copter_mode::AUTO));
            (takeoff, auto)
        } else {
            let t = obs.telemetry;
            (t.armed, t.mode == Some(copter_mode::AUTO))
        };
        actuator::Inputs {
            takeoff,
            auto,
            attack: m.wp_clear_attack || m.nofly_route,
        }
    }

    fn actions(
        &mut self,
        _obs: &Observation<'_>,
        m: &secure_patrol_monitor::Outputs,
        a: &actuator::Outputs,
    ) -> Actions {
        // The alarms' levels; the runner reports each rising edge once.
        let mut alarms = Vec::new();
        if m.wp_clear_attack {
            alarms.push(ALARM.to_string());
        }
        if m.nofly_route {
            alarms.push(ROUTE_ALARM.to_string());
        }
        let why = match (m.wp_clear_attack, m.nofly_route) {
            (true, true) => format!("{ALARM}, {ROUTE_ALARM}"),
            (true, false) => ALARM.to_string(),
            (false, true) => ROUTE_ALARM.to_string(),
            (false, false) => "latched".to_string(),
        };
        Actions {
            mode: a.mode_rtl.then(|| ModeRequest {
                mode: copter_mode::RTL,
                reason: format!("actuator mode_rtl ({why})"),
            }),
            alarms,
            lock: a.mode_rtl,
        }
    }

    fn verdict(&mut self, c: &Command, a: &actuator::Outputs) -> Verdict {
        match c {
            Command::Arm | Command::Takeoff { .. } if !a.armed => {
                Verdict::Drop("the actuator does not arm (r2_arm)".into())
            }
            c if c.target_mode() == Some(copter_mode::AUTO) && !a.mode_auto => {
                Verdict::Drop("the actuator does not enter AUTO (r3_auto)".into())
            }
            _ => Verdict::Forward,
        }
    }

    fn record(
        &self,
        (mi, mo): (
            &secure_patrol_monitor::Inputs,
            &secure_patrol_monitor::Outputs,
        ),
        (ai, ao): (&actuator::Inputs, &actuator::Outputs),
    ) -> serde_json::Value {
        json!({
            "monitor": {
                "in": {
                    "act_armed": mi.act_armed, "act_mode_auto": mi.act_mode_auto,
                    "act_navigating": mi.act_navigating,
                    "wp_clear_cmd": mi.wp_clear_cmd, "new_wp": mi.new_wp, "nofly_zone": mi.nofly_zone,
                    "route_nofly": mi.route_nofly,
                },
                "out": { "wp_clear_attack": mo.wp_clear_attack, "nofly_route": mo.nofly_route },
            },
            "actuator": {
                "in": { "takeoff": ai.takeoff, "auto": ai.auto, "attack": ai.attack },
                "out": {
                    "zone": format!("{:?}", ao.zone), "armed": ao.armed,
                    "mode_auto": ao.mode_auto, "mode_rtl": ao.mode_rtl,
                },
            },
        })
    }
}
