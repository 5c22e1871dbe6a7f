//! `uas-sim`: a small simulated ArduCopter that speaks MAVLink over TCP on 127.0.0.1, for the
//! parts the guard uses, so that the main example and the tests of `uas-guard` run on a
//! machine with nothing else installed.
//!
//! Like ArduCopter (measured on 4.7.0-dev SITL with [`conformance`]; docs/runtime.md, "How the
//! built-in vehicle matches ArduCopter"):
//! * HEARTBEAT once a second with ArduCopter's mode numbers, base_mode and STANDBY / ACTIVE;
//!   the other streams (GLOBAL_POSITION_INT, SYS_STATUS, BATTERY_STATUS, GPS_RAW_INT,
//!   MISSION_CURRENT, at 10 Hz) only after REQUEST_DATA_STREAM or MAV_CMD_SET_MESSAGE_INTERVAL,
//!   per client;
//! * several clients at once, on several ports (SITL serves 5760, 5762, 5763);
//! * SITL's boot STATUSTEXTs, and arming refused with its "Arm: ..." texts until the EKF uses
//!   GPS (the timeline scaled by [`SimConfig::gps_delay_s`]) and in AUTO, RTL and LAND; an armed
//!   vehicle that does not take off within 10 s disarms itself;
//! * GUIDED take-off, AUTO mission following (TAKEOFF, WAYPOINT, DO_JUMP, RTL, LAND items) with
//!   "Mission: k WP" / "Reached command #k", loitering in AUTO at the end; RTL (climb to RTL_ALT,
//!   fly home, hover, land, disarm), LAND;
//! * the mission protocol (upload with MISSION_COUNT / MISSION_REQUEST / MISSION_ITEM_INT,
//!   download, clear). MISSION_CLEAR_ALL while the mission runs in AUTO is refused with
//!   `MAV_MISSION_ERROR`; a mission uploaded in flight keeps the current index and restarts the
//!   command there, or fails to when the index is past the new end ([`MissionChange`]);
//! * every COMMAND_LONG / COMMAND_INT is answered with a COMMAND_ACK to the client that sent
//!   it, with `target_system` / `target_component` set to the sender.
//!
//! Simulated time can run faster than the clock (`speedup`); message rates follow the clock.
//! What it does not model: attitude, wind, RC input, EKF status, fences, parameters (PARAM_SET
//! is acknowledged with PARAM_VALUE but changes nothing), signing.
//!
//! ```
//! use std::sync::mpsc;
//! use std::time::Duration;
//! use uas_mavlink::frame::{MavHeader, MavMessage};
//! use uas_mavlink::link::{Link, LinkEvent};
//! use uas_sim::{SimConfig, SimHandle};
//!
//! let sim = SimHandle::spawn(SimConfig::default()).unwrap(); // two ports on 127.0.0.1
//! let (tx, rx) = mpsc::channel();
//! let gcs = MavHeader { system_id: 255, component_id: 190, sequence: 0 };
//! let _link = Link::open(&sim.endpoint(0).unwrap(), 0, gcs, tx).unwrap();
//! // The vehicle's HEARTBEAT comes once a second, disarmed in STABILIZE (mode 0).
//! let heartbeat = loop {
//!     if let LinkEvent::Frame { frame, .. } = rx.recv_timeout(Duration::from_secs(5)).unwrap() {
//!         if let Some(MavMessage::HEARTBEAT(h)) = frame.message {
//!             break h;
//!         }
//!     }
//! };
//! assert_eq!(heartbeat.custom_mode, 0);
//! assert!(!sim.state().armed);
//! sim.stop();
//! ```

// ArduPilot still sends and expects messages that MAVLink has deprecated (SET_MODE,
// REQUEST_DATA_STREAM, MISSION_ITEM, MISSION_REQUEST, MISSION_SET_CURRENT).
#![allow(deprecated)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod conformance;

use std::collections::{HashMap, HashSet};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::*;
use serde::{Deserialize, Serialize};

use uas_mavlink::frame::{system_of, Frame, MavHeader, MavMessage};
use uas_mavlink::geo::LocalFrame;
use uas_mavlink::link::{Endpoint, Link, LinkError, LinkEvent, PeerId};
use uas_mavlink::telemetry::copter_mode as mode;

/// The simulated vehicle's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Home: where it boots and lands.
    pub home: LocalFrame,
    /// Home altitude above mean sea level, metres.
    pub home_alt_msl: f64,
    /// Addresses to listen on (`HOST:PORT`; port 0 picks a free one). Must be loopback.
    pub listen: Vec<String>,
    /// Simulated seconds per second of the clock.
    pub speedup: f64,
    /// Simulated seconds from boot until the EKF uses GPS and arming is allowed (ArduCopter
    /// 4.7 SITL: 41.6 s). The whole boot sequence measured on SITL (its STATUSTEXTs, the GPS
    /// fix at 9.8 s, the EKF origin and home at 20.0 s, the arming checks that fail until
    /// then) is compressed or stretched by the factor `gps_delay_s / 41.58`, so the texts and
    /// refusals come in the same order at proportionally earlier times.
    pub gps_delay_s: f64,
    /// Horizontal speed in AUTO and RTL, m/s (WPNAV_SPEED).
    pub cruise_speed: f64,
    /// Climb rate, m/s.
    pub climb_rate: f64,
    /// Descent rate when landing above `land_alt_low_m`, m/s (WPNAV_SPEED_DN, 1.5).
    pub land_rate: f64,
    /// Descent rate below `land_alt_low_m`, m/s (LAND_SPEED, 0.5).
    pub land_final_rate: f64,
    /// Height above home below which the landing slows to `land_final_rate`, metres
    /// (LAND_ALT_LOW, 10).
    pub land_alt_low_m: f64,
    /// Simulated seconds RTL hovers over home before it lands (RTL_LOIT_TIME, 5).
    pub rtl_loiter_s: f64,
    /// Simulated seconds from touch-down to the disarm (ArduCopter's land detector; 2.1 on SITL).
    pub land_disarm_s: f64,
    /// What a mission replaced in flight does (see [`MissionChange`]).
    pub mission_change: MissionChange,
    /// Boot only when the first client connects to the first port, as SITL waits for a
    /// connection on SERIAL0 (its boot texts then reach that client). Off by default: the
    /// clock starts at `spawn`.
    pub wait_for_connection: bool,
    /// RTL altitude, metres above home (RTL_ALT).
    pub rtl_alt_m: f64,
    /// Simulated seconds an armed vehicle waits on the ground before it disarms itself.
    pub auto_disarm_s: f64,
    /// Simulated seconds of flight on a full battery.
    pub battery_s: f64,
    /// The vehicle's system id.
    pub system_id: u8,
}

/// How the vehicle treats a mission replaced while AUTO flies it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionChange {
    /// ArduCopter 4.7: the storage is rewritten item by item (a shorter MISSION_COUNT truncates
    /// at once) and the current index is kept. When the next three nav commands from that index
    /// change, the command at the index restarts ("Auto mission changed, restarted command"),
    /// or, if the index is past the new end, the vehicle says "Auto mission changed but failed
    /// to restart command", finishes the leg it flies, and loiters in AUTO (mission complete).
    #[default]
    KeepIndex,
    /// Not ArduCopter: the new mission is flown from its first item once the upload completes.
    /// The behaviour of this simulator before it was measured against SITL, kept for
    /// scenarios written for it.
    RestartFromFirst,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            home: LocalFrame {
                lat: -35.363261,
                lon: 149.165230,
            },
            home_alt_msl: 584.0,
            listen: vec!["127.0.0.1:0".to_string(), "127.0.0.1:0".to_string()],
            speedup: 1.0,
            gps_delay_s: BOOT_EKF_GPS_S,
            cruise_speed: 10.0,
            climb_rate: 2.5,
            land_rate: 1.5,
            land_final_rate: 0.5,
            land_alt_low_m: 10.0,
            rtl_loiter_s: 5.0,
            land_disarm_s: 2.1,
            mission_change: MissionChange::KeepIndex,
            wait_for_connection: false,
            rtl_alt_m: 15.0,
            auto_disarm_s: 10.0,
            battery_s: 900.0,
            system_id: 1,
        }
    }
}

/// A mission item as the simulated vehicle stores it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SimItem {
    /// MAV_CMD.
    pub command: u32,
    /// param1..param4.
    pub params: [f32; 4],
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Altitude above home, metres.
    pub alt: f32,
    #[serde(skip)]
    cmd: MavCmd,
}

/// A command the vehicle received and how it answered.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimCommand {
    /// Simulated time, seconds.
    pub t: f64,
    /// Which listening port (index into [`SimConfig::listen`]).
    pub port: usize,
    /// The sender's system id.
    pub system_id: u8,
    /// The sender's component id.
    pub component_id: u8,
    /// MAV_CMD.
    pub command: u32,
    /// param1..param7.
    pub params: [f32; 7],
    /// The MAV_RESULT it answered.
    pub result: u8,
}

/// The vehicle's state, as a snapshot.
#[derive(Clone, Debug, Serialize)]
pub struct SimState {
    /// Simulated seconds since boot.
    pub t: f64,
    /// Armed.
    pub armed: bool,
    /// Custom mode.
    pub mode: u32,
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Metres above home.
    pub alt: f64,
    /// On the ground.
    pub landed: bool,
    /// Battery, percent.
    pub battery_pct: f64,
    /// The mission; item 0 is home.
    pub mission: Vec<SimItem>,
    /// The current mission item.
    pub current: u16,
    /// Changes with every new mission.
    pub mission_id: u32,
    /// The GPS has a 3D fix.
    pub gps_fix: bool,
    /// Where the vehicle believes it is (its EKF; GLOBAL_POSITION_INT): latitude, degrees.
    /// Equal to `lat` unless a GPS glitch was accepted by the EKF.
    pub est_lat: f64,
    /// The EKF's longitude, degrees.
    pub est_lon: f64,
    /// What the GPS receiver reports (GPS_RAW_INT): latitude, degrees (`lat` plus the glitch).
    pub gps_lat: f64,
    /// The GPS receiver's longitude, degrees.
    pub gps_lon: f64,
    /// The battery voltage it reports, volts.
    pub battery_v: f64,
    /// ArduCopter's battery failsafe has triggered (latched until reboot).
    pub battery_failsafe: bool,
    /// Every command received, in order.
    pub commands: Vec<SimCommand>,
    /// What the vehicle said (STATUSTEXT), with simulated times.
    pub log: Vec<(f64, String)>,
    /// Frames received per port.
    pub frames_in: Vec<u64>,
    /// Other vehicles' positions as received (GLOBAL_POSITION_INT of another system id, as
    /// ArduPilot's avoidance takes other vehicles' reports), oldest first; the newest
    /// [`TRAFFIC_KEPT`] are kept.
    pub traffic: Vec<TrafficReport>,
}

/// How many received traffic reports [`SimState::traffic`] keeps.
pub const TRAFFIC_KEPT: usize = 4096;

/// Another vehicle's position, as the simulated vehicle received it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrafficReport {
    /// Simulated time of arrival, seconds.
    pub t: f64,
    /// Which listening port it came in on.
    pub port: usize,
    /// The system id it claims.
    pub system_id: u8,
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Metres above its home.
    pub rel_alt_m: f64,
}

struct Upload {
    count: u16,
    items: Vec<SimItem>,
    last: f64,
}

#[derive(Default)]
struct Phys {
    e: f64,
    n: f64,
    u: f64,
    ve: f64,
    vn: f64,
    vu: f64,
}

/// Boot seconds on ArduCopter 4.7 SITL until "EKF3 IMU0 is using GPS" (measured).
pub const BOOT_EKF_GPS_S: f64 = 41.58;
/// Boot seconds on SITL until the GPS is detected (and has a 3D fix).
const BOOT_GPS_FIX_S: f64 = 9.78;
/// Boot seconds until the EKF's tilt alignment ("EKF3 IMU0 tilt alignment complete"); before,
/// the altitude and attitude checks fail too (measured: still failing at 5.0 s, passing at 6.9 s).
const BOOT_EKF_ATTITUDE_S: f64 = 5.75;
/// Simulated seconds an AUTO take-off item lasts at least, even when the vehicle is already at
/// its altitude (SITL: 1.4 s from "Mission: 1 Takeoff" to "Mission: 2 WP" at 10 m).
const AUTO_TAKEOFF_MIN_S: f64 = 1.4;
/// Boot seconds until the EKF origin and home are set.
const BOOT_HOME_S: f64 = 19.98;
/// Boot seconds until the accelerometers agree (SITL's "Accels inconsistent" before).
const BOOT_ACCELS_S: f64 = 13.4;
/// Boot seconds until the gyros agree (SITL's "Gyros inconsistent" before).
const BOOT_GYROS_S: f64 = 23.7;
/// Boot seconds of the first periodic pre-arm report (then every 30 s).
const BOOT_PREARM_S: f64 = 30.42;

/// The STATUSTEXTs (all INFO) of a SITL boot, with their times in boot seconds, as measured
/// on ArduCopter V4.7.0-dev SITL (`--model +`, copter.parm, CMAC).
const BOOT_TEXTS: &[(f64, &str)] = &[
    (0.11, "RCInput: decoding UDP (Pulses)"),
    (0.23, "Calibrating barometer"),
    (1.88, "Barometer 1 calibration complete"),
    (1.88, "Barometer 2 calibration complete"),
    (2.41, "ArduPilot Ready"),
    (2.41, "AHRS: DCM active"),
    (2.70, "RC7: SaveWaypoint LOW"),
    (4.41, "EKF3 IMU0 initialised"),
    (4.41, "EKF3 IMU1 initialised"),
    (4.41, "AHRS: EKF3 active"),
    (5.75, "EKF3 IMU0 tilt alignment complete"),
    (5.76, "EKF3 IMU1 tilt alignment complete"),
    (5.85, "EKF3 IMU0 MAG0 initial yaw alignment complete"),
    (5.85, "EKF3 IMU1 MAG0 initial yaw alignment complete"),
    (9.77, "GPS 1: probing for u-blox at 230400 baud"),
    (9.78, "GPS 1: detected u-blox"),
    (19.98, "EKF3 IMU0 origin set"),
    (20.01, "Field Elevation Set: 584m"),
    (20.17, "EKF3 IMU1 origin set"),
    (41.58, "EKF3 IMU0 is using GPS"),
    (41.58, "EKF3 IMU1 is using GPS"),
];

/// Where AUTO's mission is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MissionRun {
    Stopped,
    Running,
    Complete,
}

/// Battery voltage below which ArduCopter's battery monitor reports "low" (BATT_LOW_VOLT,
/// copter default 10.5 V).
pub const BATT_LOW_VOLT: f64 = 10.5;
/// Seconds the voltage must stay below [`BATT_LOW_VOLT`] before the failsafe (BATT_LOW_TIMER).
const BATT_LOW_TIMER_S: f64 = 10.0;
/// A GPS position this far (metres) from the EKF's estimate fails EKF3's innovation check and
/// is rejected (EK3_POS_I_GATE 5 standard deviations of a GPS position noise of about 0.7 m;
/// an approximation of the gate, which depends on the filter's variances).
pub const EKF_GPS_GATE_M: f64 = 5.0;
/// Seconds of rejected GPS positions, with GPS velocity still fused, after which EKF3 resets
/// its position to the GPS (`posRetryTimeUseVel_ms`, 10000, AP_NavEKF3.h).
pub const EKF_POS_RETRY_S: f64 = 10.0;

/// What was injected into the vehicle's sensors, as SITL's SIM_* parameters do.
#[derive(Clone, Copy, Debug, Default)]
struct Faults {
    /// SIM_GPS1_GLTCH_X / _Y: degrees added to the GPS latitude and longitude.
    glitch_deg: (f64, f64),
    /// SIM_BATT_VOLTAGE set by PARAM_SET: the voltage the battery reports.
    battery_v: Option<f64>,
    /// The processor load the autopilot reports, per mille (SYS_STATUS `load`).
    load_permille: u16,
}

struct Vehicle {
    cfg: SimConfig,
    faults: Faults,
    /// The EKF's position error (metres east, north): zero until it accepts a glitched GPS.
    ekf_offset: (f64, f64),
    /// Since when the EKF rejects the GPS position (simulated seconds).
    gps_rejected_since: Option<f64>,
    /// Since when the voltage is below BATT_LOW_VOLT while armed.
    batt_low_since: Option<f64>,
    batt_failsafe: bool,
    /// Milliamp-hours drawn.
    mah: f64,
    /// Frames to pass on as they came (ArduPilot's routing forwards HEARTBEATs to its other
    /// links): (the port it came in on, the bytes).
    forward: Vec<(usize, Vec<u8>)>,
    /// The nav command being flown, as ArduCopter holds it in RAM (a replaced mission does not
    /// change it until it restarts or completes).
    nav: Option<SimItem>,
    run_state: MissionRun,
    /// The next three nav commands from the current index when last looked at (ArduCopter's
    /// mission change detector).
    window: Vec<SimItem>,
    boot_next: usize,
    prearm_next: f64,
    yaw_aligned: bool,
    touchdown_at: Option<f64>,
    rtl_loiter_until: Option<f64>,
    /// When the current nav command started.
    nav_started: f64,
    /// (mode, armed) and MISSION_CURRENT last sent, for the extra HEARTBEAT / MISSION_CURRENT
    /// on a change.
    last_sent: (u32, bool, Option<MavMessage>),
    t: f64,
    armed: bool,
    mode: u32,
    p: Phys,
    landed: bool,
    landed_since: f64,
    takeoff_alt: Option<f64>,
    battery: f64,
    mission: Vec<SimItem>,
    current: u16,
    jumps: HashMap<u16, i32>,
    mission_id: u32,
    rtl_phase: u8,
    uploads: HashMap<(usize, PeerId), Upload>,
    streams: HashSet<(usize, PeerId)>,
    commands: Vec<SimCommand>,
    log: Vec<(f64, String)>,
    frames_in: Vec<u64>,
    traffic: std::collections::VecDeque<TrafficReport>,
    outbox: Vec<(Option<(usize, PeerId)>, MavMessage)>,
}

/// A running simulated vehicle.
pub struct SimHandle {
    state: Arc<Mutex<Vehicle>>,
    stop: Arc<AtomicBool>,
    mute: Arc<AtomicBool>,
    addrs: Vec<SocketAddr>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for SimHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimHandle")
            .field("addrs", &self.addrs)
            .finish()
    }
}

fn lock(m: &Mutex<Vehicle>) -> MutexGuard<'_, Vehicle> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl SimHandle {
    /// Starts the vehicle: binds the ports and runs it in a thread.
    pub fn spawn(cfg: SimConfig) -> Result<SimHandle, LinkError> {
        if !(cfg.speedup.is_finite() && cfg.speedup > 0.0 && cfg.speedup <= 100.0) {
            return Err(LinkError::Address("sim speedup must be in (0, 100]".into()));
        }
        let (tx, rx) = mpsc::channel();
        let header = MavHeader {
            system_id: u32::from(cfg.system_id),
            component_id: 1,
            sequence: 0,
        };
        let mut links = Vec::new();
        for (i, addr) in cfg.listen.iter().enumerate() {
            let ip: Option<SocketAddr> = addr.parse().ok();
            if !ip.is_some_and(|a| a.ip().is_loopback()) {
                return Err(LinkError::Address(format!(
                    "the simulated vehicle listens on loopback addresses only, not `{addr}`"
                )));
            }
            links.push(Link::open(
                &Endpoint::TcpIn(addr.clone()),
                i,
                header,
                tx.clone(),
            )?);
        }
        let addrs = links.iter().filter_map(|l| l.local_addr()).collect();
        let home = LocalFrame { ..cfg.home };
        let v = Vehicle {
            faults: Faults::default(),
            ekf_offset: (0.0, 0.0),
            gps_rejected_since: None,
            batt_low_since: None,
            batt_failsafe: false,
            mah: 0.0,
            forward: Vec::new(),
            t: 0.0,
            armed: false,
            mode: mode::STABILIZE,
            p: Phys::default(),
            landed: true,
            landed_since: 0.0,
            takeoff_alt: None,
            battery: 1.0,
            mission: vec![home_item(home)],
            current: 0,
            jumps: HashMap::new(),
            mission_id: 1,
            rtl_phase: 0,
            nav: None,
            run_state: MissionRun::Stopped,
            window: Vec::new(),
            boot_next: 0,
            prearm_next: BOOT_PREARM_S,
            yaw_aligned: false,
            touchdown_at: None,
            rtl_loiter_until: None,
            nav_started: 0.0,
            last_sent: (mode::STABILIZE, false, None),
            uploads: HashMap::new(),
            streams: HashSet::new(),
            commands: Vec::new(),
            log: Vec::new(),
            frames_in: vec![0; links.len()],
            traffic: std::collections::VecDeque::new(),
            outbox: Vec::new(),
            cfg,
        };
        let state = Arc::new(Mutex::new(v));
        let stop = Arc::new(AtomicBool::new(false));
        let mute = Arc::new(AtomicBool::new(false));
        let (s2, st2, m2) = (state.clone(), stop.clone(), mute.clone());
        let thread = thread::Builder::new()
            .name("sim-vehicle".into())
            .spawn(move || run(s2, links, rx, st2, m2))
            .map_err(|e| LinkError::Io("spawn the simulated vehicle".into(), e))?;
        Ok(SimHandle {
            state,
            stop,
            mute,
            addrs,
            thread: Some(thread),
        })
    }

    /// The listening addresses, in the order of [`SimConfig::listen`].
    pub fn addrs(&self) -> &[SocketAddr] {
        &self.addrs
    }

    /// A `tcpout:` endpoint for port `i`.
    pub fn endpoint(&self, i: usize) -> Option<Endpoint> {
        self.addrs.get(i).map(|a| Endpoint::TcpOut(a.to_string()))
    }

    /// A snapshot of the state.
    pub fn state(&self) -> SimState {
        let v = lock(&self.state);
        let (lat, lon) = v.cfg.home.to_geo(v.p.e, v.p.n);
        let (est_lat, est_lon) = v.estimate();
        let (gps_lat, gps_lon) = v.gps_reading();
        SimState {
            est_lat,
            est_lon,
            gps_lat,
            gps_lon,
            battery_v: v.voltage(),
            battery_failsafe: v.batt_failsafe,
            t: v.t,
            armed: v.armed,
            mode: v.mode,
            lat,
            lon,
            alt: v.p.u,
            landed: v.landed,
            battery_pct: v.battery * 100.0,
            mission: v.mission.clone(),
            current: v.current,
            mission_id: v.mission_id,
            gps_fix: v.t >= v.cfg.gps_delay_s,
            commands: v.commands.clone(),
            log: v.log.clone(),
            frames_in: v.frames_in.clone(),
            traffic: v.traffic.iter().copied().collect(),
        }
    }

    /// Sets the processor load the autopilot reports in SYS_STATUS `load`, per mille (ArduPilot
    /// sends its scheduler's load average there; SITL has no parameter to raise it, so this is
    /// how a scenario injects a high load).
    pub fn set_load(&self, permille: u16) {
        lock(&self.state).faults.load_permille = permille.min(1000);
    }

    /// Mutes the vehicle: it goes on receiving and flying but sends nothing (a downlink
    /// dropout), until unmuted.
    pub fn set_mute(&self, mute: bool) {
        self.mute.store(mute, Ordering::Relaxed);
    }

    /// Stops the vehicle and closes its ports.
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for SimHandle {
    fn drop(&mut self) {
        self.halt();
    }
}

fn run(
    state: Arc<Mutex<Vehicle>>,
    links: Vec<Link>,
    rx: mpsc::Receiver<LinkEvent>,
    stop: Arc<AtomicBool>,
    mute: Arc<AtomicBool>,
) {
    let step = Duration::from_millis(20);
    let mut last = Instant::now();
    let mut next_hb = last;
    let mut next_stream = last;
    let speedup = lock(&state).cfg.speedup;
    let mut booted = !lock(&state).cfg.wait_for_connection;
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if !booted {
            // "Waiting for connection" on the first port.
            last = now;
            next_hb = now;
            next_stream = now;
        }
        if booted {
            let mut v = lock(&state);
            let dt = (now - last).as_secs_f64() * speedup;
            last = now;
            v.physics(dt);
            // With simulated time faster than the clock, a mode or arming state, or a mission
            // index, can last less than one HEARTBEAT (or stream) period of the clock; the
            // vehicle then also sends them at once when they change, so that no state is lost.
            if now >= next_hb
                || (speedup > 1.0 && (v.mode, v.armed) != (v.last_sent.0, v.last_sent.1))
            {
                if now >= next_hb {
                    next_hb += Duration::from_secs(1);
                }
                let hb = v.heartbeat();
                v.outbox.push((None, hb));
                v.last_sent.0 = v.mode;
                v.last_sent.1 = v.armed;
            }
            let mc = v.mission_current();
            // Not while an upload runs: its item-by-item counts are no state worth a message.
            if speedup > 1.0 && v.uploads.is_empty() && v.last_sent.2.as_ref() != Some(&mc) {
                let peers: Vec<_> = v.streams.iter().copied().collect();
                for p in peers {
                    v.outbox.push((Some(p), mc.clone()));
                }
                v.last_sent.2 = Some(mc);
            }
            if now >= next_stream {
                next_stream += Duration::from_millis(100);
                let msgs = v.stream();
                let peers: Vec<_> = v.streams.iter().copied().collect();
                for p in peers {
                    for m in &msgs {
                        v.outbox.push((Some(p), m.clone()));
                    }
                }
            }
            let out = std::mem::take(&mut v.outbox);
            let fwd = std::mem::take(&mut v.forward);
            drop(v);
            if !mute.load(Ordering::Relaxed) {
                for (from, bytes) in fwd {
                    for (i, l) in links.iter().enumerate() {
                        if i != from {
                            l.send_raw(&bytes);
                        }
                    }
                }
                for (to, m) in out {
                    match to {
                        None => {
                            for l in &links {
                                l.send(&m);
                            }
                        }
                        Some((port, peer)) => {
                            if let Some(l) = links.get(port) {
                                l.send_to(peer, &m);
                            }
                        }
                    }
                }
            }
        }
        let deadline = now + step;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            match rx.recv_timeout(left) {
                Ok(LinkEvent::Frame { link, peer, frame }) => {
                    lock(&state).on_frame(link, peer, &frame)
                }
                Ok(LinkEvent::Down { link, peer, .. }) => {
                    let mut v = lock(&state);
                    v.streams.remove(&(link, peer));
                    v.uploads.remove(&(link, peer));
                }
                Ok(LinkEvent::Up { link, .. }) => {
                    if link == 0 && !booted {
                        booted = true;
                        break;
                    }
                }
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => return,
            }
        }
    }
}

fn text50(s: &str) -> CharArray<50> {
    let mut t = [0u8; 50];
    let b = s.as_bytes();
    let n = b.len().min(50);
    t[..n].copy_from_slice(&b[..n]);
    t.into()
}

use mavlink::types::CharArray;

impl Vehicle {
    fn say(&mut self, severity: MavSeverity, text: &str) {
        self.log.push((self.t, text.to_string()));
        self.outbox.push((
            None,
            MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity,
                text: text50(text),
                ..Default::default()
            }),
        ));
    }

    fn for_us(&self, target: u8) -> bool {
        target == self.cfg.system_id || target == 0
    }

    /// Boot seconds on the measured SITL timeline that correspond to now.
    fn boot_s(&self) -> f64 {
        let scale = self.cfg.gps_delay_s / BOOT_EKF_GPS_S;
        if scale > 1e-9 {
            self.t / scale
        } else {
            f64::INFINITY
        }
    }

    fn gps_fix(&self) -> bool {
        self.boot_s() >= BOOT_GPS_FIX_S
    }

    fn home_set(&self) -> bool {
        self.boot_s() >= BOOT_HOME_S
    }

    fn ekf_uses_gps(&self) -> bool {
        self.boot_s() >= BOOT_EKF_GPS_S
    }

    /// The arming checks that fail now, as ArduCopter words them (after "Arm: " or
    /// "PreArm: "). The GPS and position checks run only in modes that need a position.
    fn arm_failures(&self) -> Vec<&'static str> {
        let tb = self.boot_s();
        let mut f = Vec::new();
        let ekf_running = tb >= BOOT_EKF_ATTITUDE_S;
        if !ekf_running {
            f.push("Need Alt Estimate");
        }
        if tb < BOOT_ACCELS_S {
            f.push("Accels inconsistent");
        } else if tb < BOOT_GYROS_S {
            f.push("Gyros inconsistent");
        }
        if !ekf_running {
            f.push("EKF attitude is bad");
        }
        if needs_position(self.mode) {
            if !self.home_set() {
                f.push("AHRS: waiting for home");
            } else if !self.ekf_uses_gps() {
                f.push("Need Position Estimate");
            }
        }
        f
    }

    fn set_mode(&mut self, m: u32) -> MavResult {
        let known = matches!(
            m,
            mode::STABILIZE
                | mode::ALT_HOLD
                | mode::AUTO
                | mode::GUIDED
                | mode::LOITER
                | mode::RTL
                | mode::LAND
                | mode::BRAKE
        );
        if !known {
            return MavResult::MAV_RESULT_UNSUPPORTED;
        }
        // SITL accepts GUIDED from the first second of its boot (measured at 2.9 s, before the
        // EKF runs): a position mode is refused only without a position, which this vehicle
        // always has.
        if m == mode::AUTO && m != self.mode {
            let first_nav = self.mission.iter().skip(1).find(|i| is_nav(i.command));
            if self.mission.len() < 2 || first_nav.is_none() {
                self.say(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    "Mode change to AUTO failed: init failed",
                );
                return MavResult::MAV_RESULT_FAILED;
            }
            if self.armed
                && self.landed
                && first_nav.is_some_and(|i| i.command != MavCmd::MAV_CMD_NAV_TAKEOFF as u32)
            {
                self.say(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    "Auto: Missing Takeoff Cmd",
                );
                self.say(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    "Mode change to AUTO failed: init failed",
                );
                return MavResult::MAV_RESULT_FAILED;
            }
        }
        if m != self.mode {
            if self.mode == mode::AUTO && self.run_state == MissionRun::Running {
                self.run_state = MissionRun::Stopped;
            }
            self.mode = m;
            self.rtl_phase = 0;
            self.rtl_loiter_until = None;
            if m == mode::AUTO {
                // Resume a stopped mission where it was, else start from item 1.
                let resume = self.run_state == MissionRun::Stopped
                    && self.current >= 1
                    && (self.current as usize) < self.mission.len();
                let at = if resume { self.current } else { 1 };
                if !resume {
                    self.jumps.clear();
                }
                self.run_state = MissionRun::Running;
                self.start_at(at);
            }
            if m != mode::GUIDED {
                self.takeoff_alt = None;
            }
        }
        MavResult::MAV_RESULT_ACCEPTED
    }

    fn heartbeat(&self) -> MavMessage {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED;
        if self.armed {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        // ArduCopter sets GUIDED_ENABLED while the position controller runs: in GUIDED, and
        // armed in the other position modes (SITL: 89 disarmed in GUIDED, 217 armed, 81 after
        // an RTL landing).
        if self.mode == mode::GUIDED || (self.armed && needs_position(self.mode)) {
            base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED;
        }
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.mode,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: base,
            // STANDBY on the ground, armed or not; ACTIVE in the air.
            // CRITICAL once a failsafe has triggered (ArduCopter's battery failsafe keeps it so
            // until reboot).
            system_status: if self.batt_failsafe {
                MavState::MAV_STATE_CRITICAL
            } else if self.landed {
                MavState::MAV_STATE_STANDBY
            } else {
                MavState::MAV_STATE_ACTIVE
            },
            mavlink_version: 3,
        })
    }

    /// MISSION_CURRENT as ArduCopter fills it: the nav index (kept after a replacement and
    /// after completion), the item count without home, the mission state, 1 in AUTO; no
    /// mission id (ArduPilot sends only these four fields).
    fn mission_current(&self) -> MavMessage {
        let total = (self.mission.len() as u16).saturating_sub(1);
        MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: self.current,
            total,
            mission_state: if self.mission.len() <= 1 {
                MissionState::MISSION_STATE_NO_MISSION
            } else {
                match self.run_state {
                    MissionRun::Stopped => MissionState::MISSION_STATE_NOT_STARTED,
                    MissionRun::Running => MissionState::MISSION_STATE_ACTIVE,
                    MissionRun::Complete => MissionState::MISSION_STATE_COMPLETE,
                }
            },
            mission_mode: (self.mode == mode::AUTO) as u8,
            ..Default::default()
        })
    }

    /// Where the EKF believes the vehicle is (GLOBAL_POSITION_INT): the true position plus
    /// the error of an accepted GPS glitch.
    fn estimate(&self) -> (f64, f64) {
        self.cfg
            .home
            .to_geo(self.p.e + self.ekf_offset.0, self.p.n + self.ekf_offset.1)
    }

    /// What the GPS receiver reports: the true position plus SIM_GPS1_GLTCH_X/_Y, in degrees
    /// as SITL adds them (`SIM_GPS.cpp`).
    fn gps_reading(&self) -> (f64, f64) {
        let (lat, lon) = self.cfg.home.to_geo(self.p.e, self.p.n);
        (
            lat + self.faults.glitch_deg.0,
            lon + self.faults.glitch_deg.1,
        )
    }

    /// The glitch as metres (east, north) at home.
    fn glitch_m(&self) -> (f64, f64) {
        let (lat0, lon0) = (self.cfg.home.lat, self.cfg.home.lon);
        self.cfg.home.to_local(
            lat0 + self.faults.glitch_deg.0,
            lon0 + self.faults.glitch_deg.1,
        )
    }

    /// The battery voltage: SIM_BATT_VOLTAGE when set (SITL's multicopter keeps the voltage
    /// at that value, no sag), else a linear discharge from 12.6 V to 10.5 V over `battery_s`.
    fn voltage(&self) -> f64 {
        self.faults.battery_v.unwrap_or(10.5 + 2.1 * self.battery)
    }

    /// EKF3's use of the GPS position, every physics step: a GPS position within the
    /// innovation gate of the estimate is fused (the estimate follows it); one outside is
    /// rejected ("GPS Glitch or Compass error"; GPS velocity, unaffected by SITL's glitch,
    /// is still fused, so the estimate keeps the true motion) until EKF_POS_RETRY_S have
    /// passed, when the EKF resets its position to the GPS ("Glitch cleared") and the vehicle
    /// navigates in the glitched frame from then on.
    fn ekf_gps(&mut self) {
        if !self.ekf_uses_gps() {
            return;
        }
        let g = self.glitch_m();
        let innov = (g.0 - self.ekf_offset.0).hypot(g.1 - self.ekf_offset.1);
        if innov <= EKF_GPS_GATE_M {
            self.ekf_offset = g;
            if self.gps_rejected_since.take().is_some() {
                self.say(MavSeverity::MAV_SEVERITY_CRITICAL, "Glitch cleared");
            }
            return;
        }
        match self.gps_rejected_since {
            None => {
                self.gps_rejected_since = Some(self.t);
                self.say(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    "GPS Glitch or Compass error",
                );
            }
            Some(since) if self.t - since >= EKF_POS_RETRY_S => {
                self.ekf_offset = g;
                self.gps_rejected_since = None;
                self.say(MavSeverity::MAV_SEVERITY_CRITICAL, "Glitch cleared");
            }
            Some(_) => {}
        }
    }

    /// ArduCopter's battery monitor, while armed: a voltage below BATT_LOW_VOLT for
    /// BATT_LOW_TIMER seconds gives "Battery 1 is low <V>V used <mAh> mAh" and "Battery
    /// Failsafe" (WARNING), once; the failsafe latches (HEARTBEAT CRITICAL). With copter.parm's
    /// BATT_FS_LOW_ACT 0 it takes no action (`AP_BattMonitor::check_failsafes`,
    /// `Copter::handle_battery_failsafe`).
    fn battery_monitor(&mut self) {
        if !self.armed || self.batt_failsafe {
            return;
        }
        let v = self.voltage();
        if v >= BATT_LOW_VOLT {
            self.batt_low_since = None;
            return;
        }
        let since = *self.batt_low_since.get_or_insert(self.t);
        if self.t - since >= BATT_LOW_TIMER_S {
            self.batt_failsafe = true;
            let text = format!("Battery 1 is low {v:.2}V used {:.0} mAh", self.mah);
            self.say(MavSeverity::MAV_SEVERITY_WARNING, &text);
            self.say(MavSeverity::MAV_SEVERITY_WARNING, "Battery Failsafe");
        }
    }

    fn stream(&self) -> Vec<MavMessage> {
        let (lat, lon) = self.estimate();
        let (gps_lat, gps_lon) = self.gps_reading();
        let hdg = if self.p.ve.hypot(self.p.vn) > 0.2 {
            (self.p.ve.atan2(self.p.vn).to_degrees().rem_euclid(360.0) * 100.0) as u16
        } else {
            0
        };
        let pct = (self.battery * 100.0).round().clamp(0.0, 100.0);
        let mv = (self.voltage() * 1000.0).round().clamp(0.0, 65_534.0) as u16;
        let ca: i16 = if self.armed { 1_500 } else { 50 };
        let fix = self.gps_fix();
        vec![
            MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: (self.t * 1000.0) as u32,
                lat: (lat * 1e7).round() as i32,
                lon: (lon * 1e7).round() as i32,
                alt: ((self.cfg.home_alt_msl + self.p.u) * 1000.0) as i32,
                relative_alt: (self.p.u * 1000.0) as i32,
                vx: (self.p.vn * 100.0) as i16,
                vy: (self.p.ve * 100.0) as i16,
                vz: (-self.p.vu * 100.0) as i16,
                hdg,
            }),
            MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                voltage_battery: mv,
                current_battery: ca,
                battery_remaining: pct as i8,
                load: self.faults.load_permille,
                ..Default::default()
            }),
            MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
                voltages: [
                    mv,
                    u16::MAX,
                    u16::MAX,
                    u16::MAX,
                    u16::MAX,
                    u16::MAX,
                    u16::MAX,
                    u16::MAX,
                    u16::MAX,
                    u16::MAX,
                ],
                current_battery: ca,
                battery_remaining: pct as i8,
                battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
                mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
                ..Default::default()
            }),
            MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                time_usec: (self.t * 1e6) as u64,
                lat: (gps_lat * 1e7).round() as i32,
                lon: (gps_lon * 1e7).round() as i32,
                vel: (self.p.ve.hypot(self.p.vn) * 100.0).round() as u16,
                cog: if self.p.ve.hypot(self.p.vn) > 0.2 {
                    hdg
                } else {
                    u16::MAX
                },
                alt: ((self.cfg.home_alt_msl + self.p.u) * 1000.0) as i32,
                fix_type: if fix {
                    GpsFixType::GPS_FIX_TYPE_3D_FIX
                } else {
                    GpsFixType::GPS_FIX_TYPE_NO_FIX
                },
                satellites_visible: if fix { 10 } else { 3 },
                eph: 121,
                epv: 200,
                ..Default::default()
            }),
            self.mission_current(),
        ]
    }

    /// Where the vehicle believes it is, metres east and north of home (its EKF).
    fn believed(&self) -> (f64, f64) {
        (self.p.e + self.ekf_offset.0, self.p.n + self.ekf_offset.1)
    }

    /// Moves towards a point at the configured speeds; returns whether it is there. The point
    /// is in the vehicle's belief: after an accepted GPS glitch it flies the glitched frame,
    /// so its true position ends off by the EKF's error.
    fn fly_to(&mut self, e: f64, n: f64, u: f64, dt: f64) -> bool {
        let (be, bn) = self.believed();
        let (de, dn, du) = (e - be, n - bn, u - self.p.u);
        let dh = de.hypot(dn);
        let hs = self.cfg.cruise_speed.min(dh / dt.max(1e-6));
        let vr = if du > 0.0 {
            self.cfg.climb_rate
        } else {
            self.cfg.land_rate.max(self.cfg.climb_rate)
        };
        let vs = vr.min(du.abs() / dt.max(1e-6));
        let (ve, vn) = if dh > 1e-9 {
            (de / dh * hs, dn / dh * hs)
        } else {
            (0.0, 0.0)
        };
        let vu = vs * du.signum();
        self.p.ve = ve;
        self.p.vn = vn;
        self.p.vu = vu;
        self.p.e += ve * dt;
        self.p.n += vn * dt;
        self.p.u += vu * dt;
        dh < 1.5 && du.abs() < 1.0
    }

    fn hold(&mut self) {
        self.p.ve = 0.0;
        self.p.vn = 0.0;
        self.p.vu = 0.0;
    }

    /// Descends at LAND_SPEED_HIGH, then LAND_SPEED below LAND_ALT_LOW.
    fn descend(&mut self, dt: f64) {
        self.hold();
        let rate = if self.p.u > self.cfg.land_alt_low_m {
            self.cfg.land_rate
        } else {
            self.cfg.land_final_rate
        };
        self.p.vu = -rate;
        self.p.u = (self.p.u - rate * dt).max(0.0);
        if self.p.u <= 0.0 {
            self.touch_down(rate);
        }
    }

    fn touch_down(&mut self, rate: f64) {
        self.p.u = 0.0;
        self.hold();
        if !self.landed {
            self.landed = true;
            self.landed_since = self.t;
            // SITL's physics says so; the land detector disarms a little later.
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                &format!("SIM Hit ground at {rate:.6} m/s"),
            );
            if matches!(self.mode, mode::LAND | mode::RTL)
                || (self.mode == mode::AUTO
                    && self
                        .nav
                        .is_some_and(|n| n.command == MavCmd::MAV_CMD_NAV_LAND as u32))
            {
                self.touchdown_at = Some(self.t);
            }
        }
    }

    fn disarm(&mut self) {
        if self.armed {
            self.armed = false;
            self.say(MavSeverity::MAV_SEVERITY_INFO, "Disarming motors");
            // ArduCopter resets the mission on disarm: MISSION_CURRENT shows seq 0 after
            // the landing (its state stays).
            self.current = 0;
            self.nav = None;
        }
        self.touchdown_at = None;
    }

    fn local(&self, item: &SimItem) -> (f64, f64) {
        if item.lat == 0.0 && item.lon == 0.0 {
            self.believed()
        } else {
            self.cfg.home.to_local(item.lat, item.lon)
        }
    }

    /// The boot sequence: texts, home, periodic pre-arm reports.
    fn boot(&mut self) {
        let tb = self.boot_s();
        while let Some(&(at, text)) = BOOT_TEXTS.get(self.boot_next) {
            if tb < at {
                break;
            }
            self.boot_next += 1;
            self.say(MavSeverity::MAV_SEVERITY_INFO, text);
            if text == "EKF3 IMU0 origin set" {
                let home = self.home_position();
                self.outbox.push((None, home));
            }
        }
        if tb >= self.prearm_next {
            self.prearm_next += 30.0;
            if !self.armed {
                for f in self.arm_failures() {
                    self.say(MavSeverity::MAV_SEVERITY_CRITICAL, &format!("PreArm: {f}"));
                }
            }
        }
    }

    fn home_position(&self) -> MavMessage {
        MavMessage::HOME_POSITION(HOME_POSITION_DATA {
            latitude: (self.cfg.home.lat * 1e7).round() as i32,
            longitude: (self.cfg.home.lon * 1e7).round() as i32,
            altitude: (self.cfg.home_alt_msl * 1000.0) as i32,
            ..Default::default()
        })
    }

    fn physics(&mut self, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        self.t += dt;
        self.boot();
        self.ekf_gps();
        if self.armed {
            self.battery = (self.battery - dt / self.cfg.battery_s).max(0.0);
        }
        // SYS_STATUS's current: 15 A armed, 0.5 A disarmed.
        self.mah += if self.armed { 15.0 } else { 0.5 } * dt / 3.6;
        self.battery_monitor();
        if !self.armed {
            self.hold();
            return;
        }
        if !self.yaw_aligned && self.p.u >= 5.0 {
            self.yaw_aligned = true;
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                "EKF3 IMU0 MAG0 in-flight yaw alignment complete",
            );
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                "EKF3 IMU1 MAG0 in-flight yaw alignment complete",
            );
        }
        match self.mode {
            mode::GUIDED => match self.takeoff_alt {
                Some(alt) => {
                    let (e, n) = self.believed();
                    self.landed = false;
                    if self.fly_to(e, n, alt, dt) {
                        self.takeoff_alt = None;
                        self.hold();
                    }
                }
                None => self.hold(),
            },
            mode::AUTO => self.auto(dt),
            mode::RTL => self.rtl(dt),
            mode::LAND => {
                if !self.landed {
                    self.descend(dt)
                }
            }
            _ => self.hold(),
        }
        if let Some(at) = self.touchdown_at {
            if self.t - at >= self.cfg.land_disarm_s {
                self.disarm();
            }
        } else if self.landed
            && self.armed
            && self.takeoff_alt.is_none()
            && self.t - self.landed_since > self.cfg.auto_disarm_s
        {
            self.disarm();
        }
    }

    /// Starts the mission at item `idx` (DO_JUMPs followed, other DO commands skipped): the
    /// nav command is copied to RAM, "Mission: <idx> <type>" said. Past the end: complete.
    fn start_at(&mut self, mut idx: u16) {
        for _ in 0..=self.mission.len() * 2 {
            let Some(item) = self.mission.get(idx as usize).copied() else {
                break;
            };
            if item.command == MavCmd::MAV_CMD_DO_JUMP as u32 {
                let target = item.params[0].max(0.0) as u16;
                let repeat = item.params[1] as i32;
                let left = self.jumps.entry(idx).or_insert(repeat);
                if *left != 0 && (target as usize) < self.mission.len() && target != idx {
                    if *left > 0 {
                        *left -= 1;
                    }
                    idx = target;
                } else {
                    idx += 1;
                }
                continue;
            }
            if !is_nav(item.command) {
                idx += 1;
                continue;
            }
            self.current = idx;
            self.nav = Some(item);
            self.nav_started = self.t;
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                &format!("Mission: {idx} {}", command_type(item.command)),
            );
            self.window = self.nav_window();
            if item.command == MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH as u32 {
                // Flown by the RTL logic, inside AUTO.
                self.rtl_phase = 0;
                self.rtl_loiter_until = None;
            }
            return;
        }
        self.complete();
    }

    /// The mission is done: ArduCopter keeps the index, loiters in AUTO in the air and
    /// disarms on the ground.
    fn complete(&mut self) {
        self.run_state = MissionRun::Complete;
        self.nav = None;
        self.hold();
        if self.landed && self.armed {
            self.disarm();
        }
    }

    /// The next three nav commands from the current index, as ArduCopter's mission change
    /// detector reads them from storage.
    fn nav_window(&self) -> Vec<SimItem> {
        self.mission
            .iter()
            .skip(self.current as usize)
            .filter(|i| is_nav(i.command))
            .take(3)
            .copied()
            .collect()
    }

    /// After every storage change: ArduCopter's `ModeAuto::run` mission change check.
    fn check_mission_change(&mut self) {
        if self.cfg.mission_change != MissionChange::KeepIndex || self.mode != mode::AUTO {
            return;
        }
        let w = self.nav_window();
        if w == self.window {
            return;
        }
        self.window = w;
        let wp_submode = self.nav.is_some_and(|n| {
            [
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                MavCmd::MAV_CMD_NAV_LOITER_UNLIM,
                MavCmd::MAV_CMD_NAV_LOITER_TIME,
                MavCmd::MAV_CMD_NAV_SPLINE_WAYPOINT,
            ]
            .iter()
            .any(|c| *c as u32 == n.command)
        });
        if !(self.run_state == MissionRun::Running && wp_submode) {
            return;
        }
        if self.current != 0 && (self.current as usize) < self.mission.len() {
            let k = self.current;
            self.start_at(k);
            self.say(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                "Auto mission changed, restarted command",
            );
        } else {
            self.say(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                "Auto mission changed but failed to restart command",
            );
        }
    }

    fn auto(&mut self, dt: f64) {
        if self.run_state != MissionRun::Running {
            // Complete or stopped: loiter where it is.
            self.hold();
            return;
        }
        let Some(item) = self.nav else {
            self.hold();
            return;
        };
        let cmd = item.command;
        let done = if cmd == MavCmd::MAV_CMD_NAV_TAKEOFF as u32 {
            self.landed = false;
            let (e, n) = self.believed();
            let there = self.p.u >= item.alt as f64 - 0.5 || self.fly_to(e, n, item.alt as f64, dt);
            there && self.t - self.nav_started >= AUTO_TAKEOFF_MIN_S
        } else if cmd == MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH as u32 {
            self.rtl(dt);
            self.landed
        } else if cmd == MavCmd::MAV_CMD_NAV_LAND as u32 {
            if !self.landed {
                let (e, n) = self.local(&item);
                let u = self.p.u;
                if self.fly_to(e, n, u, dt) {
                    self.descend(dt);
                }
            }
            self.landed
        } else {
            if self.landed {
                // Copter missions start with a take-off; on the ground it waits.
                self.hold();
                return;
            }
            let (e, n) = self.local(&item);
            self.fly_to(e, n, item.alt as f64, dt)
        };
        if !done {
            return;
        }
        let k = self.current;
        self.outbox.push((
            None,
            MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq: k }),
        ));
        if cmd == MavCmd::MAV_CMD_NAV_WAYPOINT as u32 {
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                &format!("Reached command #{k}"),
            );
        }
        self.start_at(k + 1);
    }

    /// RTL: climb to RTL_ALT (never down), return at the cruise speed, hover RTL_LOIT_TIME
    /// over home, land (the land detector disarms).
    fn rtl(&mut self, dt: f64) {
        if self.landed {
            return;
        }
        match self.rtl_phase {
            0 => {
                let target_alt = self.cfg.rtl_alt_m.max(self.p.u);
                let (e, n) = self.believed();
                if self.p.u >= self.cfg.rtl_alt_m - 0.05 || self.fly_to(e, n, target_alt, dt) {
                    self.rtl_phase = 1;
                }
            }
            1 => {
                let u = self.p.u;
                if self.fly_to(0.0, 0.0, u, dt) {
                    self.rtl_phase = 2;
                    self.rtl_loiter_until = Some(self.t + self.cfg.rtl_loiter_s);
                }
            }
            2 => {
                self.hold();
                if self.rtl_loiter_until.is_none_or(|t| self.t >= t) {
                    self.rtl_phase = 3;
                }
            }
            _ => self.descend(dt),
        }
    }

    fn ack(&mut self, to: (usize, PeerId), h: &MavHeader, command: MavCmd, result: MavResult) {
        self.outbox.push((
            Some(to),
            MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                command,
                result,
                target_system: system_of(h),
                target_component: h.component_id,
                ..Default::default()
            }),
        ));
    }

    fn mission_ack(&mut self, to: (usize, PeerId), h: &MavHeader, r: MavMissionResult) {
        self.outbox.push((
            Some(to),
            MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: system_of(h),
                target_component: h.component_id,
                mavtype: r,
                ..Default::default()
            }),
        ));
    }

    fn command(&mut self, to: (usize, PeerId), h: &MavHeader, cmd: MavCmd, p: [f32; 7]) {
        use MavCmd::*;
        let r = match cmd {
            MAV_CMD_COMPONENT_ARM_DISARM => {
                if p[0] >= 0.5 {
                    let failures = self.arm_failures();
                    if self.armed {
                        MavResult::MAV_RESULT_ACCEPTED
                    } else if !failures.is_empty() {
                        for f in failures {
                            self.say(MavSeverity::MAV_SEVERITY_CRITICAL, &format!("Arm: {f}"));
                        }
                        MavResult::MAV_RESULT_FAILED
                    } else if matches!(self.mode, mode::AUTO | mode::RTL | mode::LAND) {
                        let text = format!("Arm: {} mode not armable", mode::name(self.mode));
                        self.say(MavSeverity::MAV_SEVERITY_CRITICAL, &text);
                        MavResult::MAV_RESULT_FAILED
                    } else {
                        self.armed = true;
                        self.landed = self.p.u <= 0.01;
                        self.landed_since = self.t;
                        let home = self.home_position();
                        self.outbox.push((None, home));
                        self.say(MavSeverity::MAV_SEVERITY_INFO, "Arming motors");
                        MavResult::MAV_RESULT_ACCEPTED
                    }
                } else if !self.armed || self.landed || (p[1] - 21196.0).abs() < 0.5 {
                    self.disarm();
                    MavResult::MAV_RESULT_ACCEPTED
                } else {
                    MavResult::MAV_RESULT_FAILED
                }
            }
            MAV_CMD_NAV_TAKEOFF => {
                if self.armed && self.mode == mode::GUIDED && self.landed && p[6].is_finite() {
                    self.takeoff_alt = Some(p[6].clamp(1.0, 120.0) as f64);
                    MavResult::MAV_RESULT_ACCEPTED
                } else {
                    MavResult::MAV_RESULT_FAILED
                }
            }
            MAV_CMD_DO_SET_MODE => {
                if (p[0] as u32) & 1 == 1 && p[1].is_finite() && p[1] >= 0.0 {
                    self.set_mode(p[1] as u32)
                } else {
                    MavResult::MAV_RESULT_UNSUPPORTED
                }
            }
            MAV_CMD_NAV_RETURN_TO_LAUNCH => self.set_mode(mode::RTL),
            MAV_CMD_NAV_LAND => self.set_mode(mode::LAND),
            MAV_CMD_MISSION_START => {
                if self.armed {
                    self.set_mode(mode::AUTO)
                } else {
                    MavResult::MAV_RESULT_FAILED
                }
            }
            MAV_CMD_SET_MESSAGE_INTERVAL | MAV_CMD_REQUEST_MESSAGE => {
                self.streams.insert(to);
                MavResult::MAV_RESULT_ACCEPTED
            }
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        };
        self.commands.push(SimCommand {
            t: self.t,
            port: to.0,
            system_id: system_of(h),
            component_id: h.component_id,
            command: cmd as u32,
            params: p,
            result: r as u8,
        });
        self.ack(to, h, cmd, r);
    }

    fn item_from(
        &self,
        seq: u16,
        cmd: MavCmd,
        params: [f32; 4],
        lat: f64,
        lon: f64,
        alt: f32,
    ) -> (u16, SimItem) {
        (
            seq,
            SimItem {
                command: cmd as u32,
                params,
                lat,
                lon,
                alt,
                cmd,
            },
        )
    }

    fn request_item(&mut self, to: (usize, PeerId), h: &MavHeader, seq: u16) {
        self.outbox.push((
            Some(to),
            // ArduCopter asks with MISSION_REQUEST (40), not MISSION_REQUEST_INT.
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: system_of(h),
                target_component: h.component_id,
                ..Default::default()
            }),
        ));
    }

    fn on_item(&mut self, to: (usize, PeerId), h: &MavHeader, seq: u16, item: SimItem) {
        let keep_index = self.cfg.mission_change == MissionChange::KeepIndex;
        let Some(up) = self.uploads.get_mut(&to) else {
            return;
        };
        up.last = self.t;
        if seq as usize != up.items.len() {
            let want = up.items.len() as u16;
            self.request_item(to, h, want);
            return;
        }
        up.items.push(item);
        let received = up.items.len();
        let count = up.count as usize;
        if keep_index && seq != 0 {
            // Written to storage at once; item 0 is home and never written.
            let i = seq as usize;
            if i < self.mission.len() {
                self.mission[i] = item;
            } else {
                self.mission.push(item);
            }
            self.check_mission_change();
        }
        if received < count {
            self.request_item(to, h, received as u16);
            return;
        }
        let Some(up) = self.uploads.remove(&to) else {
            return;
        };
        self.mission_id = self.mission_id.wrapping_add(1);
        if !keep_index {
            let mut items = up.items;
            // Item 0 is home on ArduPilot, whatever was uploaded there.
            if let Some(first) = items.first_mut() {
                *first = home_item(self.cfg.home);
            }
            self.mission = items;
            self.jumps.clear();
        }
        self.mission_ack(to, h, MavMissionResult::MAV_MISSION_ACCEPTED);
        self.say(MavSeverity::MAV_SEVERITY_INFO, "Flight plan received");
        if !keep_index && self.armed && self.mode == mode::AUTO {
            self.run_state = MissionRun::Running;
            self.start_at(1);
            self.say(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                "Auto mission changed, restarted command",
            );
        }
    }

    /// ArduPilot's `AP_Mission::truncate`: only shrinks (home stays).
    fn truncate(&mut self, count: usize) {
        if count < self.mission.len() {
            self.mission.truncate(count.max(1));
            self.mission_id = self.mission_id.wrapping_add(1);
            self.check_mission_change();
        }
    }

    fn on_frame(&mut self, port: usize, peer: PeerId, f: &Frame) {
        if let Some(c) = self.frames_in.get_mut(port) {
            *c += 1;
        }
        let Some(msg) = &f.message else { return };
        let h = &f.header;
        let to = (port, peer);
        // ArduPilot's routing passes every HEARTBEAT it receives on to its other links
        // (`MAVLink_routing::handle_heartbeat`), so a component plugged into one port (a
        // gimbal, a companion computer) is seen on all of them.
        if matches!(msg, MavMessage::HEARTBEAT(_)) && self.cfg.listen.len() > 1 {
            self.forward.push((port, f.raw.clone()));
        }
        // Stale uploads are cancelled, as ArduPilot does after its timeout.
        let t = self.t;
        self.uploads.retain(|_, u| t - u.last < 10.0);
        match msg {
            MavMessage::GLOBAL_POSITION_INT(p) if system_of(h) != self.cfg.system_id => {
                if self.traffic.len() >= TRAFFIC_KEPT {
                    self.traffic.pop_front();
                }
                self.traffic.push_back(TrafficReport {
                    t: self.t,
                    port,
                    system_id: system_of(h),
                    lat: p.lat as f64 * 1e-7,
                    lon: p.lon as f64 * 1e-7,
                    rel_alt_m: p.relative_alt as f64 * 1e-3,
                });
            }
            MavMessage::COMMAND_LONG(c) if self.for_us(c.target_system) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
                ];
                self.command(to, h, c.command, p);
            }
            MavMessage::COMMAND_INT(c) if self.for_us(c.target_system) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z,
                ];
                self.command(to, h, c.command, p);
            }
            MavMessage::SET_MODE(m) if m.target_system == self.cfg.system_id => {
                let r = self.set_mode(m.custom_mode);
                self.ack(to, h, MavCmd::MAV_CMD_DO_SET_MODE, r);
            }
            MavMessage::REQUEST_DATA_STREAM(r) => {
                if r.start_stop != 0 {
                    self.streams.insert(to);
                } else {
                    self.streams.remove(&to);
                }
            }
            MavMessage::MISSION_CLEAR_ALL(_) => {
                // AP_Mission::clear refuses while armed with the mission running (AUTO);
                // a completed mission, or any other mode, is cleared.
                if self.armed && self.mode == mode::AUTO && self.run_state == MissionRun::Running {
                    self.mission_ack(to, h, MavMissionResult::MAV_MISSION_ERROR);
                } else {
                    if self.run_state == MissionRun::Complete {
                        self.run_state = MissionRun::Stopped;
                    }
                    self.truncate(1);
                    self.mission_ack(to, h, MavMissionResult::MAV_MISSION_ACCEPTED);
                }
            }
            MavMessage::MISSION_COUNT(c) => {
                if c.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
                    self.mission_ack(to, h, MavMissionResult::MAV_MISSION_UNSUPPORTED);
                } else if c.count > 700 {
                    self.mission_ack(to, h, MavMissionResult::MAV_MISSION_NO_SPACE);
                } else if c.count == 0 {
                    self.truncate(1);
                    self.mission_ack(to, h, MavMissionResult::MAV_MISSION_ACCEPTED);
                    self.say(MavSeverity::MAV_SEVERITY_INFO, "Flight plan received");
                } else {
                    if self.cfg.mission_change == MissionChange::KeepIndex {
                        self.truncate(c.count as usize);
                    }
                    self.uploads.insert(
                        to,
                        Upload {
                            count: c.count,
                            items: Vec::new(),
                            last: self.t,
                        },
                    );
                    self.request_item(to, h, 0);
                }
            }
            MavMessage::MISSION_ITEM_INT(i) => {
                let (seq, item) = self.item_from(
                    i.seq,
                    i.command,
                    [i.param1, i.param2, i.param3, i.param4],
                    i.x as f64 * 1e-7,
                    i.y as f64 * 1e-7,
                    i.z,
                );
                self.on_item(to, h, seq, item);
            }
            MavMessage::MISSION_ITEM(i) => {
                let (seq, item) = self.item_from(
                    i.seq,
                    i.command,
                    [i.param1, i.param2, i.param3, i.param4],
                    i.x as f64,
                    i.y as f64,
                    i.z,
                );
                self.on_item(to, h, seq, item);
            }
            MavMessage::MISSION_REQUEST_LIST(_) => {
                self.outbox.push((
                    Some(to),
                    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                        count: self.mission.len() as u16,
                        target_system: system_of(h),
                        target_component: h.component_id,
                        ..Default::default()
                    }),
                ));
            }
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA { seq, .. })
            | MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA { seq, .. }) => {
                if let Some(it) = self.mission.get(*seq as usize).copied() {
                    let command = it.cmd;
                    self.outbox.push((
                        Some(to),
                        MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                            param1: it.params[0],
                            param2: it.params[1],
                            param3: it.params[2],
                            param4: it.params[3],
                            x: (it.lat * 1e7).round() as i32,
                            y: (it.lon * 1e7).round() as i32,
                            z: it.alt,
                            seq: *seq,
                            command,
                            target_system: system_of(h),
                            target_component: h.component_id,
                            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                            current: (*seq == self.current) as u8,
                            autocontinue: 1,
                            ..Default::default()
                        }),
                    ));
                } else {
                    self.mission_ack(to, h, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE);
                }
            }
            MavMessage::MISSION_SET_CURRENT(m)
                if (m.seq as usize) < self.mission.len() && self.mission.len() > 1 =>
            {
                // AP_Mission::set_current_cmd: a running mission jumps at once; otherwise
                // the index is loaded and the mission stopped. The reply is MISSION_CURRENT.
                let seq = m.seq.max(1);
                if m.seq == 0 {
                    self.jumps.clear();
                }
                if self.run_state == MissionRun::Running && self.mode == mode::AUTO {
                    self.start_at(seq);
                } else {
                    self.current = seq;
                    self.run_state = MissionRun::Stopped;
                }
                let mc = self.mission_current();
                self.outbox.push((Some(to), mc));
            }
            MavMessage::PARAM_SET(p) => {
                self.sim_param(p);
                self.outbox.push((
                    Some(to),
                    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                        param_value: p.param_value,
                        param_count: 1,
                        param_index: 0,
                        param_id: p.param_id,
                        param_type: p.param_type,
                    }),
                ));
            }
            _ => {}
        }
    }
}

impl Vehicle {
    /// The SITL failure parameters the vehicle models when they are set with PARAM_SET:
    /// `SIM_GPS1_GLTCH_X` / `_Y` (degrees added to the GPS latitude / longitude) and
    /// `SIM_BATT_VOLTAGE` (the battery's voltage). Other parameters change nothing.
    fn sim_param(&mut self, p: &PARAM_SET_DATA) {
        let id = p.param_id.to_str().unwrap_or("").trim_end_matches('\0');
        let v = f64::from(p.param_value);
        if !v.is_finite() {
            return;
        }
        match id {
            "SIM_GPS1_GLTCH_X" => self.faults.glitch_deg.0 = v.clamp(-1.0, 1.0),
            "SIM_GPS1_GLTCH_Y" => self.faults.glitch_deg.1 = v.clamp(-1.0, 1.0),
            "SIM_BATT_VOLTAGE" => self.faults.battery_v = Some(v.clamp(0.0, 60.0)),
            _ => {}
        }
    }
}

/// Modes that need a position estimate (ArduCopter's `requires_GPS`).
fn needs_position(m: u32) -> bool {
    matches!(
        m,
        mode::AUTO | mode::GUIDED | mode::LOITER | mode::RTL | mode::BRAKE | mode::SMART_RTL
    )
}

/// A NAV command (MAV_CMD below MAV_CMD_NAV_LAST, 95), as opposed to a DO / CONDITION command.
fn is_nav(command: u32) -> bool {
    command < 95
}

/// How ArduPilot names a command in "Mission: <n> <type>" (`Mission_Command::type`).
fn command_type(command: u32) -> String {
    use MavCmd::*;
    let names = [
        (MAV_CMD_NAV_WAYPOINT, "WP"),
        (MAV_CMD_NAV_TAKEOFF, "Takeoff"),
        (MAV_CMD_NAV_LAND, "Land"),
        (MAV_CMD_NAV_RETURN_TO_LAUNCH, "RTL"),
        (MAV_CMD_NAV_LOITER_UNLIM, "LoitUnlim"),
        (MAV_CMD_NAV_LOITER_TIME, "LoitTime"),
        (MAV_CMD_NAV_LOITER_TURNS, "LoitTurns"),
        (MAV_CMD_NAV_SPLINE_WAYPOINT, "SplineWP"),
    ];
    names
        .iter()
        .find(|(c, _)| *c as u32 == command)
        .map_or_else(|| format!("Cmd{command}"), |(_, n)| n.to_string())
}

fn home_item(home: LocalFrame) -> SimItem {
    SimItem {
        command: MavCmd::MAV_CMD_NAV_WAYPOINT as u32,
        params: [0.0; 4],
        lat: home.lat,
        lon: home.lon,
        alt: 0.0,
        cmd: MavCmd::MAV_CMD_NAV_WAYPOINT,
    }
}
