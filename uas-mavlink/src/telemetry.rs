//! What the vehicle says about itself, as one typed snapshot: [`Telemetry`], updated message
//! by message from HEARTBEAT (armed, ArduCopter's custom mode), GLOBAL_POSITION_INT,
//! SYS_STATUS and BATTERY_STATUS, GPS_RAW_INT, MISSION_CURRENT, POSITION_TARGET_GLOBAL_INT and
//! the mission protocol.
//!
//! [`Telemetry::update`] also reports the changes a controller reacts to as
//! [`TelemetryEvent`]s: arming, mode changes, and a mission that changed under the vehicle
//! (the item count or mission id in MISSION_CURRENT), which is how a passive observer sees a
//! mission replaced in flight.

use std::time::Instant;

use mavlink::dialects::ardupilotmega::{MavModeFlag, MavState, PositionTargetTypemask};
use serde::Serialize;

use crate::frame::{MavHeader, MavMessage};

/// ArduCopter's flight modes (HEARTBEAT `custom_mode`), by number.
pub mod copter_mode {
    /// STABILIZE.
    pub const STABILIZE: u32 = 0;
    /// ALT_HOLD.
    pub const ALT_HOLD: u32 = 2;
    /// AUTO: fly the mission.
    pub const AUTO: u32 = 3;
    /// GUIDED: fly to commanded positions (and take off on command).
    pub const GUIDED: u32 = 4;
    /// LOITER: hold position.
    pub const LOITER: u32 = 5;
    /// RTL: climb to RTL_ALT, fly home, land, disarm.
    pub const RTL: u32 = 6;
    /// LAND: descend where it is, disarm.
    pub const LAND: u32 = 9;
    /// BRAKE: stop now.
    pub const BRAKE: u32 = 17;
    /// SMART_RTL: fly home along the way it came.
    pub const SMART_RTL: u32 = 21;

    /// The mode's name as ArduCopter prints it (`"MODE(n)"` for numbers it does not know).
    pub fn name(mode: u32) -> std::borrow::Cow<'static, str> {
        let n = match mode {
            0 => "STABILIZE",
            1 => "ACRO",
            2 => "ALT_HOLD",
            3 => "AUTO",
            4 => "GUIDED",
            5 => "LOITER",
            6 => "RTL",
            7 => "CIRCLE",
            9 => "LAND",
            11 => "DRIFT",
            13 => "SPORT",
            15 => "AUTOTUNE",
            16 => "POSHOLD",
            17 => "BRAKE",
            18 => "THROW",
            20 => "GUIDED_NOGPS",
            21 => "SMART_RTL",
            _ => return std::borrow::Cow::Owned(std::format!("MODE({mode})")),
        };
        std::borrow::Cow::Borrowed(n)
    }

    /// The number of a mode named as ArduCopter names it (case-insensitive).
    pub fn from_name(name: &str) -> Option<u32> {
        let all = [0, 1, 2, 3, 4, 5, 6, 7, 9, 11, 13, 15, 16, 17, 18, 20, 21];
        all.into_iter()
            .find(|&m| self::name(m).eq_ignore_ascii_case(name))
    }
}

/// A position: WGS84 latitude and longitude in degrees, altitudes in metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Position {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Altitude above mean sea level, metres.
    pub alt_m: f64,
    /// Altitude above home, metres.
    pub rel_alt_m: f64,
    /// Heading, degrees (0..360), when known.
    pub heading_deg: Option<f64>,
    /// Ground speed, m/s.
    pub ground_speed: f64,
}

/// The battery.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Battery {
    /// Voltage, volts.
    pub voltage_v: f64,
    /// Current, amperes (`None` when the autopilot does not measure it).
    pub current_a: Option<f64>,
    /// Remaining capacity, percent (`None` when unknown).
    pub remaining_pct: Option<u8>,
}

/// The GPS receiver.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Gps {
    /// GPS_FIX_TYPE: 0 no GPS, 1 no fix, 2 2D, 3 3D, more is better.
    pub fix_type: u8,
    /// Satellites in view.
    pub satellites: u8,
}

/// What the GPS receiver itself says (GPS_RAW_INT), beside the EKF's estimate in
/// GLOBAL_POSITION_INT: the two disagree when the GPS glitches or is spoofed and the EKF
/// rejects it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct GpsPosition {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Ground speed, m/s (`None` when the receiver does not report it: `vel` 65535).
    pub ground_speed: Option<f64>,
    /// Course over ground, degrees (`None` when unknown: `cog` 65535).
    pub course_deg: Option<f64>,
}

/// A component of the vehicle's own system other than the autopilot, as its HEARTBEATs show
/// it (a gimbal, a camera, a companion computer: ArduPilot forwards their heartbeats between
/// its links).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Component {
    /// Its MAV_TYPE (HEARTBEAT `type`) as last heard.
    pub mav_type: u8,
    /// Heartbeats heard.
    pub heartbeats: u64,
    /// Whether it was first heard while the vehicle was armed (it was not there at arming).
    pub first_heard_armed: bool,
    /// Whether its MAV_TYPE changed while the vehicle was armed (another device under the
    /// same id).
    pub replaced_armed: bool,
    /// When its last HEARTBEAT came.
    #[serde(skip)]
    pub last_heard: Option<Instant>,
}

/// The mission as the vehicle reports it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Mission {
    /// The current item (MISSION_CURRENT `seq`).
    pub current: u16,
    /// The number of items (MISSION_CURRENT `total`; 0 when the autopilot does not send it).
    pub total: u16,
    /// The mission id (MISSION_CURRENT `mission_id`; 0 when not sent).
    pub id: u32,
}

/// Where the vehicle is flying to: the position target it reports
/// (POSITION_TARGET_GLOBAL_INT, which ArduCopter streams in AUTO, GUIDED and RTL with the
/// destination of the current leg).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Target {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// When it was reported.
    #[serde(skip)]
    pub received: Instant,
}

/// A change worth a controller's attention.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TelemetryEvent {
    /// The vehicle armed.
    Armed,
    /// The vehicle disarmed.
    Disarmed,
    /// The flight mode changed.
    ModeChanged {
        /// The previous mode, if one was known.
        from: Option<u32>,
        /// The new mode.
        to: u32,
    },
    /// The mission changed under the vehicle: a different item count or mission id.
    MissionChanged {
        /// The mission before.
        from: Mission,
        /// The mission now.
        to: Mission,
    },
    /// A STATUSTEXT from the vehicle.
    Text {
        /// MAV_SEVERITY (0 emergency .. 7 debug).
        severity: u8,
        /// The text.
        text: String,
    },
}

/// The vehicle's state as last reported.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Telemetry {
    /// The vehicle's system id (messages from other systems are ignored).
    pub system_id: u8,
    /// When the last HEARTBEAT of the autopilot came.
    #[serde(skip)]
    pub last_heartbeat: Option<Instant>,
    /// Heartbeats received.
    pub heartbeats: u64,
    /// The HEARTBEAT's armed flag.
    pub armed: bool,
    /// The HEARTBEAT's custom mode (ArduCopter's flight mode, [`copter_mode`]).
    pub mode: Option<u32>,
    /// The HEARTBEAT's MAV_STATE (3 standby, 4 active, ...).
    pub system_status: u8,
    /// The last GLOBAL_POSITION_INT.
    pub position: Option<Position>,
    /// The last SYS_STATUS / BATTERY_STATUS.
    pub battery: Option<Battery>,
    /// The last GPS_RAW_INT.
    pub gps: Option<Gps>,
    /// The last MISSION_CURRENT.
    pub mission: Option<Mission>,
    /// The item count of the last MISSION_COUNT the vehicle sent (a mission download).
    pub mission_count_reported: Option<u16>,
    /// The last position target (POSITION_TARGET_GLOBAL_INT with a position).
    pub target: Option<Target>,
    /// The GPS receiver's own position and velocity (the last GPS_RAW_INT with a fix).
    pub gps_position: Option<GpsPosition>,
    /// The autopilot's processor load, percent (SYS_STATUS `load` / 10; ArduPilot sends its
    /// scheduler's load average).
    pub load_pct: Option<f64>,
    /// The other components of the vehicle's system, by component id (HEARTBEATs).
    pub components: std::collections::BTreeMap<u8, Component>,
}

impl Telemetry {
    /// An empty snapshot for the vehicle with this system id.
    pub fn new(system_id: u8) -> Telemetry {
        Telemetry {
            system_id,
            ..Telemetry::default()
        }
    }

    /// The flight mode's name, `"?"` before the first heartbeat.
    pub fn mode_name(&self) -> String {
        match self.mode {
            Some(m) => copter_mode::name(m).into_owned(),
            None => "?".to_string(),
        }
    }

    /// Whether the vehicle is flying (armed and more than half a metre above home).
    pub fn airborne(&self) -> bool {
        self.armed && self.position.is_some_and(|p| p.rel_alt_m > 0.5)
    }

    /// Folds one message from the vehicle into the snapshot; returns the changes it makes.
    /// Messages from other systems, and from components other than the autopilot for
    /// HEARTBEAT, are ignored.
    pub fn update(
        &mut self,
        header: &MavHeader,
        msg: &MavMessage,
        now: Instant,
    ) -> Vec<TelemetryEvent> {
        let mut ev = Vec::new();
        if header.system_id != u32::from(self.system_id) {
            return ev;
        }
        match msg {
            MavMessage::HEARTBEAT(h) => {
                // Gimbals, cameras and companion computers of the same system send heartbeats
                // too; only the autopilot's count.
                if header.component_id != 1 {
                    let armed = self.armed;
                    let c = self
                        .components
                        .entry(header.component_id)
                        .or_insert(Component {
                            mav_type: h.mavtype as u8,
                            heartbeats: 0,
                            first_heard_armed: armed,
                            replaced_armed: false,
                            last_heard: None,
                        });
                    if c.mav_type != h.mavtype as u8 {
                        c.replaced_armed |= armed;
                        c.mav_type = h.mavtype as u8;
                    }
                    c.heartbeats += 1;
                    c.last_heard = Some(now);
                    return ev;
                }
                self.last_heartbeat = Some(now);
                self.heartbeats += 1;
                let armed = h
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                if armed != self.armed && self.heartbeats > 1 {
                    ev.push(if armed {
                        TelemetryEvent::Armed
                    } else {
                        TelemetryEvent::Disarmed
                    });
                } else if self.heartbeats == 1 && armed {
                    ev.push(TelemetryEvent::Armed);
                }
                self.armed = armed;
                if self.mode != Some(h.custom_mode) {
                    ev.push(TelemetryEvent::ModeChanged {
                        from: self.mode,
                        to: h.custom_mode,
                    });
                    self.mode = Some(h.custom_mode);
                }
                self.system_status = state_code(h.system_status);
            }
            MavMessage::GLOBAL_POSITION_INT(p) => {
                let vx = p.vx as f64 / 100.0;
                let vy = p.vy as f64 / 100.0;
                self.position = Some(Position {
                    lat: p.lat as f64 * 1e-7,
                    lon: p.lon as f64 * 1e-7,
                    alt_m: p.alt as f64 / 1000.0,
                    rel_alt_m: p.relative_alt as f64 / 1000.0,
                    heading_deg: (p.hdg != u16::MAX).then(|| p.hdg as f64 / 100.0),
                    ground_speed: (vx * vx + vy * vy).sqrt(),
                });
            }
            MavMessage::SYS_STATUS(s) => {
                let b = self.battery.get_or_insert_with(Battery::default);
                b.voltage_v = s.voltage_battery as f64 / 1000.0;
                b.current_a = (s.current_battery >= 0).then(|| s.current_battery as f64 / 100.0);
                b.remaining_pct = (s.battery_remaining >= 0).then_some(s.battery_remaining as u8);
                self.load_pct = Some(f64::from(s.load) / 10.0);
            }
            MavMessage::BATTERY_STATUS(s) => {
                let b = self.battery.get_or_insert_with(Battery::default);
                let cells: u32 = s
                    .voltages
                    .iter()
                    .filter(|&&v| v != u16::MAX)
                    .map(|&v| v as u32)
                    .sum();
                if cells > 0 {
                    b.voltage_v = cells as f64 / 1000.0;
                }
                b.current_a = (s.current_battery >= 0).then(|| s.current_battery as f64 / 100.0);
                b.remaining_pct = (s.battery_remaining >= 0).then_some(s.battery_remaining as u8);
            }
            MavMessage::GPS_RAW_INT(g) => {
                self.gps = Some(Gps {
                    fix_type: g.fix_type as u8,
                    satellites: g.satellites_visible,
                });
                if g.fix_type as u8 >= 2 {
                    self.gps_position = Some(GpsPosition {
                        lat: g.lat as f64 * 1e-7,
                        lon: g.lon as f64 * 1e-7,
                        ground_speed: (g.vel != u16::MAX).then(|| f64::from(g.vel) / 100.0),
                        course_deg: (g.cog != u16::MAX).then(|| f64::from(g.cog) / 100.0),
                    });
                }
            }
            MavMessage::MISSION_CURRENT(m) => {
                let now_m = Mission {
                    current: m.seq,
                    total: m.total,
                    id: m.mission_id,
                };
                if let Some(before) = self.mission {
                    if before.total != now_m.total || before.id != now_m.id {
                        ev.push(TelemetryEvent::MissionChanged {
                            from: before,
                            to: now_m,
                        });
                    }
                }
                self.mission = Some(now_m);
            }
            MavMessage::MISSION_COUNT(c) => {
                self.mission_count_reported = Some(c.count);
            }
            MavMessage::POSITION_TARGET_GLOBAL_INT(t) => {
                let (lat, lon) = (t.lat_int as f64 * 1e-7, t.lon_int as f64 * 1e-7);
                let ignored = t
                    .type_mask
                    .contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE);
                // (0, 0) is ArduPilot's "no target"; a target off the Earth is not one either.
                if !ignored && (lat, lon) != (0.0, 0.0) && lat.abs() <= 90.0 && lon.abs() <= 180.0 {
                    self.target = Some(Target {
                        lat,
                        lon,
                        received: now,
                    });
                }
            }
            MavMessage::STATUSTEXT(s) => {
                let text = match s.text.to_str() {
                    Ok(t) => t.trim_end_matches('\0').to_string(),
                    Err(_) => String::from_utf8_lossy(&s.text[..])
                        .trim_end_matches('\0')
                        .to_string(),
                };
                ev.push(TelemetryEvent::Text {
                    severity: s.severity as u8,
                    text,
                });
            }
            _ => {}
        }
        ev
    }
}

fn state_code(s: MavState) -> u8 {
    s as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::*;

    fn hb(armed: bool, mode: u32) -> MavMessage {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if armed {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: mode,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: base,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    const AP: MavHeader = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };

    #[test]
    fn heartbeats_give_arming_and_mode_changes() {
        let mut t = Telemetry::new(1);
        let now = Instant::now();
        assert_eq!(
            t.update(&AP, &hb(false, copter_mode::GUIDED), now),
            vec![TelemetryEvent::ModeChanged {
                from: None,
                to: copter_mode::GUIDED
            }]
        );
        assert_eq!(
            t.update(&AP, &hb(true, copter_mode::GUIDED), now),
            vec![TelemetryEvent::Armed]
        );
        assert!(t.armed);
        let ev = t.update(&AP, &hb(true, copter_mode::RTL), now);
        assert_eq!(
            ev,
            vec![TelemetryEvent::ModeChanged {
                from: Some(copter_mode::GUIDED),
                to: copter_mode::RTL
            }]
        );
        assert_eq!(t.mode_name(), "RTL");
        // Another system's heartbeat and a gimbal's heartbeat change nothing.
        let other = MavHeader { system_id: 2, ..AP };
        let gimbal = MavHeader {
            component_id: 154,
            ..AP
        };
        assert!(t.update(&other, &hb(false, 0), now).is_empty());
        assert!(t.update(&gimbal, &hb(false, 0), now).is_empty());
        assert!(t.armed);
        assert_eq!(t.heartbeats, 3);
        // ... but the gimbal is a component of the vehicle, first heard while armed.
        let g = t.components[&154];
        assert!(g.first_heard_armed && !g.replaced_armed && g.heartbeats == 1);
        assert!(!t.components.contains_key(&1) && t.components.len() == 1);
    }

    #[test]
    fn position_battery_gps_and_mission() {
        let mut t = Telemetry::new(1);
        let now = Instant::now();
        t.update(
            &AP,
            &MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                lat: -353632610,
                lon: 1491652300,
                alt: 604_000,
                relative_alt: 20_000,
                vx: 300,
                vy: 400,
                hdg: 9000,
                ..Default::default()
            }),
            now,
        );
        let p = t.position.unwrap();
        assert!((p.lat + 35.363261).abs() < 1e-9 && (p.rel_alt_m - 20.0).abs() < 1e-9);
        assert!((p.ground_speed - 5.0).abs() < 1e-9);
        assert_eq!(p.heading_deg, Some(90.0));
        t.update(
            &AP,
            &MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                voltage_battery: 12_600,
                current_battery: -1,
                battery_remaining: 87,
                ..Default::default()
            }),
            now,
        );
        let b = t.battery.unwrap();
        assert_eq!(
            (b.voltage_v, b.current_a, b.remaining_pct),
            (12.6, None, Some(87))
        );
        t.update(
            &AP,
            &MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                satellites_visible: 10,
                ..Default::default()
            }),
            now,
        );
        assert_eq!(t.gps.unwrap().fix_type, 3);
        // No position in that GPS_RAW_INT's fields but a 3D fix: lat/lon 0, speed 0.
        assert_eq!(t.gps_position.unwrap().ground_speed, Some(0.0));
        t.update(
            &AP,
            &MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                lat: -353632610,
                lon: 1491652300,
                vel: 512,
                cog: u16::MAX,
                ..Default::default()
            }),
            now,
        );
        let g = t.gps_position.unwrap();
        assert!((g.lat + 35.363261).abs() < 1e-9 && g.ground_speed == Some(5.12));
        assert_eq!(g.course_deg, None);
        let mc = |seq, total| {
            MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq,
                total,
                ..Default::default()
            })
        };
        assert!(t.update(&AP, &mc(1, 7), now).is_empty());
        assert!(t.update(&AP, &mc(2, 7), now).is_empty());
        let ev = t.update(&AP, &mc(1, 4), now);
        assert!(matches!(
            ev.as_slice(),
            [TelemetryEvent::MissionChanged { from, to }] if from.total == 7 && to.total == 4
        ));
    }

    #[test]
    fn position_targets_as_arducopter_sends_them() {
        let mut t = Telemetry::new(1);
        let now = Instant::now();
        // ArduCopter's type mask in AUTO: velocities, accelerations and yaw ignored, and the
        // bits 12-15 that the dialect does not define set (0xFDF8).
        let target = |lat_int, lon_int, type_mask| {
            MavMessage::POSITION_TARGET_GLOBAL_INT(POSITION_TARGET_GLOBAL_INT_DATA {
                lat_int,
                lon_int,
                type_mask: PositionTargetTypemask::from_bits_retain(type_mask),
                ..Default::default()
            })
        };
        t.update(&AP, &target(-353616873, 1491671046, 0xFDF8), now);
        let g = t.target.unwrap();
        assert!((g.lat + 35.3616873).abs() < 1e-9 && (g.lon - 149.1671046).abs() < 1e-9);
        // A target without a position, or at (0, 0), leaves the last one in place.
        t.update(&AP, &target(0, 0, 0xFDF8), now);
        t.update(&AP, &target(-353632610, 1491652300, 0x0001), now);
        assert_eq!(t.target, Some(g));
    }

    #[test]
    fn mode_names_round_trip() {
        for m in [0, 2, 3, 4, 5, 6, 9, 17, 21] {
            assert_eq!(copter_mode::from_name(&copter_mode::name(m)), Some(m));
        }
        assert_eq!(copter_mode::name(99), "MODE(99)");
        assert_eq!(copter_mode::from_name("rtl"), Some(copter_mode::RTL));
    }
}
