//! Named input signals: what a monitor's `env` variables can mean on an ArduCopter, each
//! computed from one tick's [`Observation`] (the telemetry snapshot, the zone map, the
//! ground station's commands of the tick and the telemetry events of the tick).
//!
//! Every signal is a plain function here (for bindings written in Rust, like Example 1's) and
//! an entry of the [`catalogue`] (for bindings made by name, like `uas-spec replay --bind`).
//! Signals are booleans or bounded integers ([`SignalType`]); integer signals saturate at the
//! ends of their range.
//!
//! ```
//! use uas_guard::signals;
//! let s = signals::find("mode_auto").unwrap();
//! assert_eq!(s.ty, signals::SignalType::Bool);
//! assert!(signals::find("battery_pct").unwrap().doc.contains("BATTERY_STATUS"));
//! assert!(signals::find("no_such_signal").is_none());
//! ```

use serde::Serialize;

use uas_mavlink::command::Command;
use uas_mavlink::telemetry::copter_mode;

use crate::runner::Observation;

/// Below this remaining battery capacity, percent, [`battery_low`] holds (ArduPilot's usual
/// low-battery warning level; the autopilot's own `BATT_LOW_*` failsafe is separate).
pub const BATTERY_LOW_PCT: u8 = 20;

/// The GPS fix type from which [`gps_fix`] holds: 3, a 3D fix (what ArduCopter needs to arm
/// in a position mode).
pub const GPS_3D_FIX: u8 = 3;

/// Below this battery voltage, volts, [`battery_voltage_low`] holds: ArduCopter's
/// `BATT_LOW_VOLT` default (10.5 V), the level at which its own monitor says "Battery 1 is low".
pub const BATTERY_LOW_V: f64 = 10.5;

/// How far, metres, the GPS receiver's position (GPS_RAW_INT) may be from the autopilot's
/// estimate (GLOBAL_POSITION_INT) before [`gps_position_ok`] fails: twice EKF3's own
/// innovation gate of about 5 m, so that the receiver's lag (SITL: 100 ms, 1 m at 10 m/s) and
/// the two messages' different send times never count.
pub const GPS_POSITION_TOLERANCE_M: f64 = 10.0;

/// How far, m/s, the GPS receiver's ground speed (GPS_RAW_INT `vel`) may be from the
/// estimate's (GLOBAL_POSITION_INT `vx`, `vy`) before [`gps_velocity_ok`] fails.
pub const GPS_SPEED_TOLERANCE_MS: f64 = 3.0;

/// Above this processor load, percent (SYS_STATUS `load`), [`cpu_high`] holds.
pub const CPU_HIGH_PCT: f64 = 80.0;

/// The values a signal takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum SignalType {
    /// `false` (0) or `true` (1).
    Bool,
    /// An integer in `lo..=hi`.
    Int {
        /// Smallest value.
        lo: i64,
        /// Largest value.
        hi: i64,
    },
}

impl std::fmt::Display for SignalType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SignalType::Bool => write!(f, "bool"),
            SignalType::Int { lo, hi } => write!(f, "{lo}..={hi}"),
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Source {
    Bool(fn(&Observation<'_>) -> bool),
    Int(fn(&Observation<'_>) -> i64),
    Mode(u32),
}

/// One named signal of the [`catalogue`].
#[derive(Clone, Debug)]
pub struct Signal {
    /// The name (`armed`, `mode_auto`, `wp_clear_cmd`, ...).
    pub name: String,
    /// Its values.
    pub ty: SignalType,
    /// What it means and which MAVLink data it comes from.
    pub doc: String,
    /// Whether it reads the zone map (meaningless without one).
    pub needs_zones: bool,
    source: Source,
}

impl Signal {
    /// The signal's value in this tick (booleans as 0/1).
    pub fn eval(&self, obs: &Observation<'_>) -> i64 {
        match self.source {
            Source::Bool(f) => f(obs) as i64,
            Source::Int(f) => f(obs),
            Source::Mode(m) => mode_is(obs, m) as i64,
        }
    }
}

/// Defines the signal functions and their catalogue entries from one text: each doc comment
/// is both the function's documentation and the catalogue's.
macro_rules! signals {
    (
        bool { $( $(#[doc = $bdoc:literal])+ $bname:ident($bobs:ident) $bbody:block )* }
        int { $( $(#[doc = $idoc:literal])+ $iname:ident($iobs:ident) in $lo:literal ..= $hi:literal $ibody:block )* }
    ) => {
        $(
            $(#[doc = $bdoc])+
            pub fn $bname($bobs: &Observation<'_>) -> bool $bbody
        )*
        $(
            $(#[doc = $idoc])+
            #[doc = concat!("\n\nRange `", stringify!($lo), "..=", stringify!($hi), "` (saturating).")]
            pub fn $iname($iobs: &Observation<'_>) -> i64 {
                let v: i64 = $ibody;
                v.clamp($lo, $hi)
            }
        )*
        const BOOL_SIGNALS: &[(&str, &str, fn(&Observation<'_>) -> bool)] = &[
            $( (stringify!($bname), concat!($($bdoc, "\n"),+), $bname) ),*
        ];
        const INT_SIGNALS: &[(&str, &str, i64, i64, fn(&Observation<'_>) -> i64)] = &[
            $( (stringify!($iname), concat!($($idoc, "\n"),+), $lo, $hi, $iname) ),*
        ];
    };
}

fn has(obs: &Observation<'_>, f: impl Fn(&Command) -> bool) -> bool {
    obs.commands.iter().any(f)
}

/// Whether the vehicle is in ArduCopter mode `mode` (HEARTBEAT `custom_mode` of the
/// autopilot, component 1); the `mode_<name>` signals.
pub fn mode_is(obs: &Observation<'_>, mode: u32) -> bool {
    obs.telemetry.mode == Some(mode)
}

signals! {
    bool {
        /// The vehicle is armed: the HEARTBEAT `base_mode` flag `MAV_MODE_FLAG_SAFETY_ARMED`
        /// of the autopilot (component 1).
        armed(obs) { obs.telemetry.armed }
        /// The vehicle is flying: armed (HEARTBEAT) and more than 0.5 m above home
        /// (GLOBAL_POSITION_INT `relative_alt`).
        airborne(obs) { obs.telemetry.airborne() }
        /// The position (GLOBAL_POSITION_INT `lat`, `lon`) is inside a no-fly polygon of the
        /// zone map; false before the first position. Needs the zone map.
        in_nofly(obs) { obs.in_nofly() }
        /// The position (GLOBAL_POSITION_INT) is inside a patrol zone of the zone map. Needs
        /// the zone map.
        in_zone(obs) { obs.zone().is_some() }
        /// The vehicle flies a route it was given: armed, in AUTO (the mission) or GUIDED (a
        /// guided target): HEARTBEAT `base_mode` and `custom_mode`.
        navigating(obs) {
            obs.telemetry.armed
                && matches!(obs.telemetry.mode, Some(copter_mode::AUTO | copter_mode::GUIDED))
        }
        /// The active route leads into a no-fly area while the vehicle navigates
        /// (`navigating`): the target it flies to (POSITION_TARGET_GLOBAL_INT, fresh) is in a
        /// no-fly area or the straight leg to it crosses one, or a leg of the mission as the
        /// guard last downloaded it, from the current item (MISSION_CURRENT `seq`) on, enters
        /// one (`uas_guard::route::nofly_ahead`). Rises before the vehicle gets there. Needs
        /// the zone map.
        route_nofly(obs) {
            navigating(obs)
                && crate::route::nofly_ahead(obs.telemetry, obs.zones, obs.route, obs.now).is_some()
        }
        /// The GPS has a 3D fix or better: GPS_RAW_INT `fix_type` >= 3.
        gps_fix(obs) { obs.telemetry.gps.is_some_and(|g| g.fix_type >= GPS_3D_FIX) }
        /// The battery is low: SYS_STATUS / BATTERY_STATUS `battery_remaining` below
        /// `BATTERY_LOW_PCT` (20 %); false while the autopilot reports no capacity (-1).
        battery_low(obs) {
            obs.telemetry
                .battery
                .and_then(|b| b.remaining_pct)
                .is_some_and(|p| p < BATTERY_LOW_PCT)
        }
        /// The battery voltage is low: SYS_STATUS / BATTERY_STATUS voltage above 0 and below
        /// `BATTERY_LOW_V` (10.5 V, ArduCopter's BATT_LOW_VOLT). On SITL the voltage is
        /// `SIM_BATT_VOLTAGE` (the remaining percentage follows the drawn mAh, not the voltage).
        battery_voltage_low(obs) {
            obs.telemetry
                .battery
                .is_some_and(|b| b.voltage_v > 0.0 && b.voltage_v < BATTERY_LOW_V)
        }
        /// The GPS receiver's position agrees with the autopilot's estimate: GPS_RAW_INT
        /// `lat`, `lon` within `GPS_POSITION_TOLERANCE_M` (10 m) of GLOBAL_POSITION_INT. A
        /// glitched or spoofed receiver jumps or drifts away from the estimate, which the
        /// EKF keeps on the IMU and the GPS velocity while it rejects the position. True
        /// while either is missing.
        gps_position_ok(obs) {
            match (obs.telemetry.gps_position, obs.telemetry.position) {
                (Some(g), Some(p)) => {
                    let f = uas_mavlink::geo::LocalFrame { lat: p.lat, lon: p.lon };
                    f.distance((g.lat, g.lon), (p.lat, p.lon)) <= GPS_POSITION_TOLERANCE_M
                }
                _ => true,
            }
        }
        /// The GPS receiver's speed agrees with the estimate's: GPS_RAW_INT `vel` within
        /// `GPS_SPEED_TOLERANCE_MS` (3 m/s) of the ground speed of GLOBAL_POSITION_INT. True
        /// while either is missing.
        gps_velocity_ok(obs) {
            match (
                obs.telemetry.gps_position.and_then(|g| g.ground_speed),
                obs.telemetry.position,
            ) {
                (Some(v), Some(p)) => (v - p.ground_speed).abs() <= GPS_SPEED_TOLERANCE_MS,
                _ => true,
            }
        }
        /// A component of the vehicle's own system that was not there at arming: a HEARTBEAT
        /// with the vehicle's system id from a component id other than the autopilot's (1)
        /// first heard while armed, or one whose MAV_TYPE changed while armed (another device
        /// under a known id). Holds from then on.
        unknown_component(obs) {
            obs.telemetry
                .components
                .values()
                .any(|c| c.first_heard_armed || c.replaced_armed)
        }
        /// Frames that failed authentication on a ground-station link since the last tick:
        /// the link policy dropped them unsigned, with a wrong signature, or replayed
        /// (MAVLink 2 signing, `[guard.gcs] signing`).
        forged_frames(obs) {
            let d = &obs.drops;
            d.unsigned + d.bad_signature + d.replayed > 0
        }
        /// The autopilot's processor load is high: SYS_STATUS `load` above `CPU_HIGH_PCT`
        /// (80 %).
        cpu_high(obs) { obs.telemetry.load_pct.is_some_and(|l| l > CPU_HIGH_PCT) }
        /// The mission changed under the vehicle in this tick: MISSION_CURRENT reports another
        /// item count (`total`) or `mission_id` than before (how a mission replaced over
        /// another link shows).
        mission_changed(obs) { obs.mission_changed() }
        /// The flight mode changed in this tick (HEARTBEAT `custom_mode`).
        mode_changed(obs) {
            obs.events
                .iter()
                .any(|e| matches!(e, uas_mavlink::telemetry::TelemetryEvent::ModeChanged { .. }))
        }
        /// A MISSION_CLEAR_ALL from the ground-station side in this tick.
        mission_clear_cmd(obs) { has(obs, |c| matches!(c, Command::MissionClear)) }
        /// A mission upload from the ground-station side in this tick: MISSION_COUNT or
        /// MISSION_WRITE_PARTIAL_LIST.
        mission_upload_cmd(obs) { has(obs, |c| matches!(c, Command::MissionUpload { .. })) }
        /// A mission item from the ground-station side in this tick: MISSION_ITEM_INT or
        /// MISSION_ITEM.
        mission_item_cmd(obs) { has(obs, |c| matches!(c, Command::MissionItem { .. })) }
        /// MISSION_SET_CURRENT or COMMAND_LONG/INT `MAV_CMD_DO_SET_MISSION_CURRENT` from the
        /// ground-station side in this tick.
        mission_set_current_cmd(obs) {
            has(obs, |c| matches!(c, Command::MissionSetCurrent { .. }))
        }
        /// A command into AUTO from the ground-station side in this tick: COMMAND_LONG/INT
        /// `MAV_CMD_DO_SET_MODE` or SET_MODE with custom mode 3, or `MAV_CMD_MISSION_START`.
        mode_auto_cmd(obs) { has(obs, |c| c.target_mode() == Some(copter_mode::AUTO)) }
        /// A command into RTL from the ground-station side in this tick: `MAV_CMD_DO_SET_MODE`
        /// / SET_MODE with custom mode 6, or `MAV_CMD_NAV_RETURN_TO_LAUNCH`.
        mode_rtl_cmd(obs) { has(obs, |c| c.target_mode() == Some(copter_mode::RTL)) }
        /// Any mode change from the ground-station side in this tick (`MAV_CMD_DO_SET_MODE`,
        /// SET_MODE, `NAV_RETURN_TO_LAUNCH`, `NAV_LAND`, `MISSION_START`).
        mode_cmd(obs) { has(obs, |c| c.target_mode().is_some()) }
        /// `MAV_CMD_COMPONENT_ARM_DISARM` with param1 = 1 from the ground-station side in this
        /// tick.
        arm_cmd(obs) { has(obs, |c| matches!(c, Command::Arm)) }
        /// `MAV_CMD_COMPONENT_ARM_DISARM` with param1 = 0 (forced or not) from the
        /// ground-station side in this tick.
        disarm_cmd(obs) { has(obs, |c| matches!(c, Command::Disarm { .. })) }
        /// `MAV_CMD_NAV_TAKEOFF` from the ground-station side in this tick.
        takeoff_cmd(obs) { has(obs, |c| matches!(c, Command::Takeoff { .. })) }
        /// A PARAM_SET from the ground-station side in this tick.
        param_set_cmd(obs) { has(obs, |c| matches!(c, Command::ParamSet { .. })) }
        /// Example 1's waypoint-clear command (its monitor's `wp_clear_cmd`): a
        /// MISSION_CLEAR_ALL from the ground-station side in this tick, or an upload
        /// (MISSION_COUNT / MISSION_WRITE_PARTIAL_LIST) while armed, or a mission replaced
        /// under the vehicle while armed (`mission_changed`: MISSION_CURRENT).
        wp_clear_cmd(obs) {
            let armed = obs.telemetry.armed;
            mission_clear_cmd(obs)
                || (mission_upload_cmd(obs) && armed)
                || (armed && mission_changed(obs))
        }
        /// Example 1's new waypoints (its monitor's `new_wp`): MISSION_COUNT /
        /// MISSION_WRITE_PARTIAL_LIST or MISSION_ITEM(_INT) from the ground-station side in
        /// this tick, or a mission replaced under the vehicle while armed (MISSION_CURRENT).
        new_wp(obs) {
            mission_upload_cmd(obs)
                || mission_item_cmd(obs)
                || (obs.telemetry.armed && mission_changed(obs))
        }
    }
    int {
        /// The remaining battery capacity, percent: SYS_STATUS / BATTERY_STATUS
        /// `battery_remaining`; 100 while the autopilot reports none (-1).
        battery_pct(obs) in 0..=100 {
            obs.telemetry
                .battery
                .and_then(|b| b.remaining_pct)
                .map_or(100, i64::from)
        }
        /// The GPS fix type: GPS_RAW_INT `fix_type` (0 no GPS, 1 no fix, 2 2D, 3 3D, 4 DGPS,
        /// 5 RTK float, 6 RTK fixed, ...); 0 before the first GPS_RAW_INT.
        gps_fix_type(obs) in 0..=8 { obs.telemetry.gps.map_or(0, |g| i64::from(g.fix_type)) }
        /// Satellites in view: GPS_RAW_INT `satellites_visible` (255, unknown, reads 0; more
        /// than 31 reads 31); 0 before the first GPS_RAW_INT.
        satellites(obs) in 0..=31 {
            obs.telemetry
                .gps
                .filter(|g| g.satellites != u8::MAX)
                .map_or(0, |g| i64::from(g.satellites))
        }
        /// The altitude above home in whole metres: GLOBAL_POSITION_INT `relative_alt`
        /// (below home reads 0); 0 before the first position.
        rel_alt_m(obs) in 0..=500 {
            obs.telemetry.position.map_or(0, |p| p.rel_alt_m.round() as i64)
        }
        /// The current mission item: MISSION_CURRENT `seq`; 0 before the first.
        mission_seq(obs) in 0..=255 { obs.telemetry.mission.map_or(0, |m| i64::from(m.current)) }
        /// The number of mission items: MISSION_CURRENT `total`; 0 before the first (or when
        /// the autopilot does not send it).
        mission_total(obs) in 0..=255 { obs.telemetry.mission.map_or(0, |m| i64::from(m.total)) }
    }
}

/// The copter modes of the `mode_<name>` signals (HEARTBEAT `custom_mode` numbers).
const MODES: [u32; 17] = [0, 1, 2, 3, 4, 5, 6, 7, 9, 11, 13, 15, 16, 17, 18, 20, 21];

fn clean(doc: &str) -> String {
    doc.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Every signal: the booleans, the `mode_<name>` signals of ArduCopter's modes (`mode_auto`,
/// `mode_rtl`, `mode_guided`, ...), then the integers.
pub fn catalogue() -> Vec<Signal> {
    let mut out = Vec::new();
    for &(name, doc, f) in BOOL_SIGNALS {
        out.push(Signal {
            name: name.to_string(),
            ty: SignalType::Bool,
            doc: clean(doc),
            needs_zones: matches!(name, "in_nofly" | "in_zone" | "route_nofly"),
            source: Source::Bool(f),
        });
    }
    for m in MODES {
        let mode = copter_mode::name(m);
        out.push(Signal {
            name: format!("mode_{}", mode.to_ascii_lowercase()),
            ty: SignalType::Bool,
            doc: format!("The flight mode is {mode}: HEARTBEAT `custom_mode` == {m} (autopilot, component 1)."),
            needs_zones: false,
            source: Source::Mode(m),
        });
    }
    for &(name, doc, lo, hi, f) in INT_SIGNALS {
        out.push(Signal {
            name: name.to_string(),
            ty: SignalType::Int { lo, hi },
            doc: format!("{} Range {lo}..={hi} (saturating).", clean(doc)),
            needs_zones: false,
            source: Source::Int(f),
        });
    }
    out
}

/// The signal of that name.
pub fn find(name: &str) -> Option<Signal> {
    catalogue().into_iter().find(|s| s.name == name)
}

/// The names of all signals, in catalogue order.
pub fn names() -> Vec<String> {
    catalogue().into_iter().map(|s| s.name).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::zones::ZoneMap;
    use uas_mavlink::telemetry::{
        Battery, Component, Gps, GpsPosition, Mission, Position, Target, Telemetry, TelemetryEvent,
    };

    fn obs<'a>(
        t: &'a Telemetry,
        z: &'a ZoneMap,
        c: &'a [Command],
        e: &'a [TelemetryEvent],
    ) -> Observation<'a> {
        Observation {
            tick: 0,
            elapsed: Default::default(),
            telemetry: t,
            zones: z,
            commands: c,
            events: e,
            in_path: true,
            drops: Default::default(),
            route: None,
            now: None,
        }
    }

    #[test]
    fn catalogue_is_complete_and_unique() {
        let all = catalogue();
        for want in [
            "armed",
            "airborne",
            "in_nofly",
            "navigating",
            "route_nofly",
            "mission_changed",
            "mission_clear_cmd",
            "mission_upload_cmd",
            "mission_item_cmd",
            "mode_auto_cmd",
            "arm_cmd",
            "takeoff_cmd",
            "param_set_cmd",
            "gps_fix",
            "battery_low",
            "wp_clear_cmd",
            "new_wp",
            "mode_auto",
            "mode_rtl",
            "mode_alt_hold",
            "mode_smart_rtl",
            "battery_pct",
            "battery_voltage_low",
            "gps_position_ok",
            "gps_velocity_ok",
            "unknown_component",
            "forged_frames",
            "cpu_high",
        ] {
            assert!(all.iter().any(|s| s.name == want), "{want}");
        }
        for (i, s) in all.iter().enumerate() {
            assert!(!s.doc.is_empty(), "{}", s.name);
            assert!(all[..i].iter().all(|o| o.name != s.name), "{}", s.name);
        }
    }

    #[test]
    fn signals_read_the_observation() {
        let z = ZoneMap::from_toml("[home]\nlat = 0.0\nlon = 0.0\n").unwrap();
        let mut t = Telemetry::new(1);
        t.armed = true;
        t.mode = Some(copter_mode::AUTO);
        t.gps = Some(Gps {
            fix_type: 3,
            satellites: 40,
        });
        t.battery = Some(Battery {
            voltage_v: 11.0,
            current_a: None,
            remaining_pct: Some(12),
        });
        let ev = [TelemetryEvent::MissionChanged {
            from: Mission::default(),
            to: Mission {
                current: 1,
                total: 3,
                id: 0,
            },
        }];
        let o = obs(&t, &z, &[], &ev);
        let v = |n: &str| find(n).unwrap().eval(&o);
        assert_eq!(
            (v("armed"), v("mode_auto"), v("mode_rtl"), v("gps_fix")),
            (1, 1, 0, 1)
        );
        assert_eq!((v("battery_low"), v("battery_pct")), (1, 12));
        assert_eq!(v("satellites"), 31, "saturates");
        assert_eq!(
            (v("wp_clear_cmd"), v("new_wp")),
            (1, 1),
            "replaced in flight"
        );
        t.armed = false;
        let o = obs(&t, &z, &[], &ev);
        assert!(!wp_clear_cmd(&o) && !new_wp(&o));
        let cmds = [Command::MissionUpload { count: 3 }];
        let o = obs(&t, &z, &cmds, &[]);
        assert!(!wp_clear_cmd(&o) && new_wp(&o), "an upload on the ground");
        let cmds = [Command::MissionClear, Command::MissionStart];
        let o = obs(&t, &z, &cmds, &[]);
        assert!(wp_clear_cmd(&o) && mode_auto_cmd(&o) && !new_wp(&o));
        // The route: a fresh guided target inside the no-fly area, while navigating.
        let nf = ZoneMap::from_toml(
            "[home]\nlat = 0.0\nlon = 0.0\n[[zones]]\nname = \"NF\"\nkind = \"nofly\"\n\
             points = [[0.001, 0.001], [0.001, 0.002], [0.002, 0.002], [0.002, 0.001]]\n",
        )
        .unwrap();
        let now = std::time::Instant::now();
        let mut t = Telemetry::new(1);
        t.armed = true;
        t.mode = Some(copter_mode::AUTO);
        t.position = Some(Position::default());
        t.target = Some(Target {
            lat: 0.0015,
            lon: 0.0015,
            received: now,
        });
        let mut o = obs(&t, &nf, &[], &[]);
        o.now = Some(now);
        assert!(navigating(&o) && route_nofly(&o) && !in_nofly(&o));
        t.mode = Some(copter_mode::RTL);
        let mut o = obs(&t, &nf, &[], &[]);
        o.now = Some(now);
        assert!(
            !navigating(&o) && !route_nofly(&o),
            "RTL is not a given route"
        );
        t.mode = Some(copter_mode::GUIDED);
        t.target = Some(Target {
            lat: -0.001,
            lon: 0.0,
            received: now,
        });
        let mut o = obs(&t, &nf, &[], &[]);
        o.now = Some(now);
        assert!(
            navigating(&o) && !route_nofly(&o),
            "a target clear of the area"
        );
        // The attack suite's signals.
        let mut t = Telemetry::new(1);
        t.armed = true;
        let p = Position {
            lat: -35.0,
            lon: 149.0,
            ground_speed: 10.0,
            ..Position::default()
        };
        t.position = Some(p);
        let gps = |dlat: f64, v: f64| GpsPosition {
            lat: -35.0 + dlat,
            lon: 149.0,
            ground_speed: Some(v),
            course_deg: None,
        };
        t.gps_position = Some(gps(0.00005, 9.0)); // 5.6 m, 1 m/s off: consistent
        let o = obs(&t, &z, &[], &[]);
        assert!(gps_position_ok(&o) && gps_velocity_ok(&o));
        t.gps_position = Some(gps(0.0003, 15.0)); // 33 m, 5 m/s off
        let o = obs(&t, &z, &[], &[]);
        assert!(!gps_position_ok(&o) && !gps_velocity_ok(&o));
        t.battery = Some(Battery {
            voltage_v: 10.4,
            current_a: None,
            remaining_pct: Some(90),
        });
        t.load_pct = Some(85.0);
        t.components.insert(
            154,
            Component {
                mav_type: 26,
                heartbeats: 1,
                first_heard_armed: true,
                replaced_armed: false,
                last_heard: None,
            },
        );
        let mut o = obs(&t, &z, &[], &[]);
        assert!(
            battery_voltage_low(&o) && !battery_low(&o),
            "by voltage, not by percent"
        );
        assert!(cpu_high(&o) && unknown_component(&o) && !forged_frames(&o));
        o.drops.unsigned = 2;
        assert!(forged_frames(&o));
        let none = Telemetry::new(1);
        let o = obs(&none, &z, &[], &[]);
        assert!(
            gps_position_ok(&o) && gps_velocity_ok(&o),
            "nothing to compare"
        );
        assert!(!battery_voltage_low(&o) && !cpu_high(&o) && !unknown_component(&o));
        assert_eq!(find("battery_pct").unwrap().eval(&o), 100);
        assert!(!battery_low(&o) && !gps_fix(&o) && !in_nofly(&o));
    }
}
