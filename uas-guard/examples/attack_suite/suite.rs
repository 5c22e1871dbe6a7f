//! The attack suite's guard: the monitor and actuator of `examples/specs/attack_suite_*.gr1`
//! (synthesized by `gr1!`) and what their variables mean on an ArduCopter.
//!
//! Monitor inputs are signals of the catalogue (`uas_guard::signals`), except the three that
//! no autopilot reports and SITL cannot produce, which the scenario injects ([`Injected`]):
//! de-authentication frames (P8; a Wi-Fi management frame, below MAVLink) and a video frame
//! with its metadata and cross-check (P13; video does not travel on MAVLink).
//!
//! Outputs: `mode` LAND or RTL is commanded and locks the mission, mode (except RTL and
//! LAND), arming and parameters while it stands (latched for the flight). The gates:
//! `cmd_deny` (P8) and `process_interrupt` (P5) deny every held ground-station command while
//! they are up; `message_deny` (P11) is what the ground-station link's signing policy already
//! did (the forged frames never reach the guard), recorded; `video_deny` (P13) counts the
//! injected video frames it refused ([`Injected::video_denied`]).

#![allow(dead_code)]

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use serde_json::json;
use uas_guard::runner::{
    Actions, Bindings, ModeRequest, Observation, Pair, Runner, SafeAction, Verdict,
};
use uas_guard::signals;
use uas_mavlink::command::Command;
use uas_mavlink::telemetry::copter_mode;

uas_runtime::gr1!(file = "../examples/specs/attack_suite_monitor.gr1");
uas_runtime::gr1!(file = "../examples/specs/attack_suite_actuator.gr1");

/// Inputs no MAVLink message carries: set by the scenario (built-in vehicle only).
#[derive(Debug)]
pub struct Injected {
    /// De-authentication frames arrive (P8's `deauth`).
    pub deauth: AtomicBool,
    /// A video frame arrives (P13's `video_get`).
    pub video_get: AtomicBool,
    /// Its metadata is valid (P13's `meta_ok`).
    pub video_meta_ok: AtomicBool,
    /// It cross-checks with the telemetry (P13's `cross_ok`).
    pub video_cross_ok: AtomicBool,
    /// Video frames the actuator's `video_deny` refused (one per tick it was up).
    pub video_denied: AtomicU64,
}

impl Default for Injected {
    fn default() -> Self {
        Injected {
            deauth: AtomicBool::new(false),
            video_get: AtomicBool::new(false),
            video_meta_ok: AtomicBool::new(true),
            video_cross_ok: AtomicBool::new(true),
            video_denied: AtomicU64::new(0),
        }
    }
}

/// The alarms' names, as reported, with their pattern.
pub const ALARMS: [(&str, &str); 9] = [
    ("WPclearAttack", "Ex. 1 wp_clear_attack"),
    ("NoFlyRoute", "nofly_route"),
    ("UnauthorizedComponent", "P1 fingerprint_authorization"),
    ("GpsSpoofing", "P12 gps_spoofing"),
    ("LowBattery", "P14 low_battery"),
    ("SwarmComAttack", "P11 mutual_authentication"),
    ("APAttack", "P8 command_checking"),
    ("ReplayAttack", "P13 information_validation"),
    ("MalInject", "P5 performance_monitoring"),
];

/// The suite's bindings.
#[derive(Debug, Default)]
pub struct Suite {
    /// The injected inputs.
    pub injected: Arc<Injected>,
}

impl Suite {
    /// A runner for the suite's machines.
    pub fn runner(injected: Arc<Injected>, safe: SafeAction) -> Runner<Pair<Suite>> {
        Runner::new(
            SuiteMonitor::new(),
            SuiteActuator::new(),
            Suite { injected },
            safe,
        )
    }
}

fn levels(m: &suite_monitor::Outputs) -> [bool; 9] {
    [
        m.wp_clear_attack,
        m.nofly_route,
        m.unauthorized_component,
        m.gps_spoofing,
        m.low_battery,
        m.swarm_com_attack,
        m.ap_attack,
        m.replay_attack,
        m.mal_inject,
    ]
}

impl Bindings for Suite {
    type Monitor = SuiteMonitor;
    type Actuator = SuiteActuator;

    fn monitor_inputs(&mut self, obs: &Observation<'_>) -> suite_monitor::Inputs {
        let i = &self.injected;
        suite_monitor::Inputs {
            act_armed: signals::armed(obs),
            act_mode_auto: signals::mode_is(obs, copter_mode::AUTO),
            act_navigating: signals::navigating(obs),
            wp_clear_cmd: signals::wp_clear_cmd(obs),
            new_wp: signals::new_wp(obs),
            nofly_zone: signals::in_nofly(obs),
            route_nofly: signals::route_nofly(obs),
            unknown_component: signals::unknown_component(obs),
            gps_recv: signals::gps_fix(obs),
            gps_position_ok: signals::gps_position_ok(obs),
            gps_velocity_ok: signals::gps_velocity_ok(obs),
            battery_low: signals::battery_voltage_low(obs),
            forged: signals::forged_frames(obs),
            cpu_high: signals::cpu_high(obs),
            deauth: i.deauth.load(Ordering::Relaxed),
            video_get: i.video_get.load(Ordering::Relaxed),
            video_meta_ok: i.video_meta_ok.load(Ordering::Relaxed),
            video_cross_ok: i.video_cross_ok.load(Ordering::Relaxed),
        }
    }

    fn actuator_inputs(
        &mut self,
        _obs: &Observation<'_>,
        m: &suite_monitor::Outputs,
    ) -> suite_actuator::Inputs {
        suite_actuator::Inputs {
            wp_clear_attack: m.wp_clear_attack,
            nofly_route: m.nofly_route,
            unauthorized_component: m.unauthorized_component,
            gps_spoofing: m.gps_spoofing,
            low_battery: m.low_battery,
            swarm_com_attack: m.swarm_com_attack,
            ap_attack: m.ap_attack,
            replay_attack: m.replay_attack,
            mal_inject: m.mal_inject,
        }
    }

    fn actions(
        &mut self,
        _obs: &Observation<'_>,
        m: &suite_monitor::Outputs,
        a: &suite_actuator::Outputs,
    ) -> Actions {
        let up = levels(m);
        let alarms: Vec<String> = ALARMS
            .iter()
            .zip(up)
            .filter(|(_, on)| *on)
            .map(|((name, _), _)| name.to_string())
            .collect();
        if a.video_deny {
            self.injected.video_denied.fetch_add(1, Ordering::Relaxed);
        }
        let why = if alarms.is_empty() {
            "latched".to_string()
        } else {
            alarms.join(", ")
        };
        let mode = match a.mode {
            suite_actuator::Mode::Mission => None,
            suite_actuator::Mode::Rtl => Some(ModeRequest {
                mode: copter_mode::RTL,
                reason: format!("actuator mode Rtl ({why})"),
            }),
            suite_actuator::Mode::Land => Some(ModeRequest {
                mode: copter_mode::LAND,
                reason: format!("actuator mode Land ({why})"),
            }),
        };
        Actions {
            lock: mode.is_some(),
            mode,
            alarms,
        }
    }

    fn verdict(&mut self, _c: &Command, a: &suite_actuator::Outputs) -> Verdict {
        if a.cmd_deny {
            Verdict::Drop("CmdDeny (P8 APAttack: de-authentication frames)".into())
        } else if a.process_interrupt {
            Verdict::Drop("ProcessInterrupt (P5 MalInject: autopilot load over 80 %)".into())
        } else {
            Verdict::Forward
        }
    }

    fn record(
        &self,
        (mi, mo): (&suite_monitor::Inputs, &suite_monitor::Outputs),
        (_ai, ao): (&suite_actuator::Inputs, &suite_actuator::Outputs),
    ) -> serde_json::Value {
        json!({
            "monitor": {
                "in": {
                    "act_armed": mi.act_armed, "act_mode_auto": mi.act_mode_auto,
                    "act_navigating": mi.act_navigating, "wp_clear_cmd": mi.wp_clear_cmd,
                    "new_wp": mi.new_wp, "nofly_zone": mi.nofly_zone, "route_nofly": mi.route_nofly,
                    "unknown_component": mi.unknown_component, "gps_recv": mi.gps_recv,
                    "gps_position_ok": mi.gps_position_ok, "gps_velocity_ok": mi.gps_velocity_ok,
                    "battery_low": mi.battery_low, "forged": mi.forged, "cpu_high": mi.cpu_high,
                    "deauth": mi.deauth, "video_get": mi.video_get,
                    "video_meta_ok": mi.video_meta_ok, "video_cross_ok": mi.video_cross_ok,
                },
                "out": ALARMS.iter().zip(levels(mo)).map(|((n, _), v)| (n.to_string(), json!(v)))
                    .collect::<serde_json::Map<_, _>>(),
            },
            "actuator": {
                "out": {
                    "mode": format!("{:?}", ao.mode), "message_deny": ao.message_deny,
                    "cmd_deny": ao.cmd_deny, "video_deny": ao.video_deny,
                    "process_interrupt": ao.process_interrupt,
                },
            },
        })
    }
}
