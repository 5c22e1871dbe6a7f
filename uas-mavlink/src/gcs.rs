//! A scripted ground station on [`crate::link`]: what a test, a demo or a mission script needs
//! to fly an ArduCopter (or the built-in simulated one) without a GCS program. It keeps a
//! [`Telemetry`] snapshot, sends a GCS HEARTBEAT every second, asks for the data streams, and
//! does commands with their acks (`COMMAND_LONG` / `COMMAND_ACK`), mode changes, and the
//! mission protocol (upload with MISSION_COUNT and the vehicle's MISSION_REQUEST(_INT),
//! clear). Nothing here panics on what the vehicle sends; every wait has a timeout.
//!
//! Two levels:
//! * one message and its answer: [`GroundStation::command`], [`GroundStation::set_mode`],
//!   [`GroundStation::upload`], [`GroundStation::clear`] give the vehicle's result as it came
//!   (`None`: no answer in time), for scripts that want to see what a command got;
//! * the steps of a flight, retried as a ground-station operator would and with a
//!   [`GcsError`] that says why they failed: [`GroundStation::connect_retrying`] (the port may
//!   not listen yet), [`GroundStation::enter_mode`], [`GroundStation::arm`] (refused until the
//!   autopilot's pre-arm checks pass: on ArduCopter about 40 s after boot, "Arm: Need Position
//!   Estimate"), [`GroundStation::takeoff`], [`GroundStation::climb_to`],
//!   [`GroundStation::start_mission`], [`GroundStation::disarm`]. How long they keep trying is
//!   a [`Deadline`]: a [`Duration`], or one that also ends when a stop flag is raised.
//!
//! ```no_run
//! use std::sync::atomic::AtomicBool;
//! use std::time::Duration;
//! use uas_mavlink::gcs::{Deadline, GroundStation, MissionItem};
//! use uas_mavlink::geo::LocalFrame;
//! use uas_mavlink::mavlink::dialects::ardupilotmega::MavMissionResult;
//! use uas_mavlink::telemetry::copter_mode;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let ep = "tcpout:127.0.0.1:5760".parse()?;
//! let stop = AtomicBool::new(false); // raised by another thread to give up
//! let mut gs = GroundStation::connect_retrying(&ep, 255, 190, Duration::from_secs(30))?;
//! assert!(gs.wait(Duration::from_secs(30), |t| t.heartbeats > 0 && t.position.is_some()));
//! let home = LocalFrame { lat: -35.363261, lon: 149.165230 };
//! let items = [MissionItem::takeoff(20.0), MissionItem::waypoint(-35.3629, 149.1652, 20.0)];
//! assert_eq!(gs.upload(home, &items), Some(MavMissionResult::MAV_MISSION_ACCEPTED));
//! gs.enter_mode(copter_mode::GUIDED)?;
//! // Retried until the vehicle accepts, for at most two minutes or until `stop`; the error
//! // carries the vehicle's last refusal ("Arm: Need Position Estimate").
//! gs.arm(Deadline::within(Duration::from_secs(120)).or_stop(&stop))?;
//! gs.takeoff(20.0)?;
//! gs.climb_to(20.0, Duration::from_secs(60))?;
//! gs.start_mission()?;
//! # Ok(())
//! # }
//! ```

use std::collections::VecDeque;
use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::thread;
use std::time::{Duration, Instant};

use crate::frame::{MavHeader, MavMessage};
use crate::geo::LocalFrame;
use crate::link::{Endpoint, Link, LinkError, LinkEvent};
use crate::mavlink::dialects::ardupilotmega::*;
use crate::telemetry::Telemetry;

/// A mission item to upload: a MAV_CMD at a position (altitude above home).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionItem {
    /// The command.
    pub cmd: MavCmd,
    /// param1..param4.
    pub params: [f32; 4],
    /// Latitude, longitude (degrees), altitude above home (m).
    pub at: (f64, f64, f32),
}

impl MissionItem {
    /// A waypoint.
    pub fn waypoint(lat: f64, lon: f64, alt: f32) -> MissionItem {
        MissionItem {
            cmd: MavCmd::MAV_CMD_NAV_WAYPOINT,
            params: [0.0; 4],
            at: (lat, lon, alt),
        }
    }
    /// A take-off item.
    pub fn takeoff(alt: f32) -> MissionItem {
        MissionItem {
            cmd: MavCmd::MAV_CMD_NAV_TAKEOFF,
            params: [0.0; 4],
            at: (0.0, 0.0, alt),
        }
    }
    /// A jump back to item `seq`, `repeat` times (-1: forever).
    pub fn jump(seq: u16, repeat: i32) -> MissionItem {
        MissionItem {
            cmd: MavCmd::MAV_CMD_DO_JUMP,
            params: [seq as f32, repeat as f32, 0.0, 0.0],
            at: (0.0, 0.0, 0.0),
        }
    }
}

/// A scripted ground station on one link.
#[derive(Debug)]
pub struct GroundStation {
    link: Link,
    rx: Receiver<LinkEvent>,
    /// What the vehicle reported.
    pub telemetry: Telemetry,
    acks: VecDeque<COMMAND_ACK_DATA>,
    mission_acks: VecDeque<MavMissionResult>,
    requests: VecDeque<u16>,
    /// STATUSTEXTs received.
    pub texts: Vec<String>,
    /// The STATUSTEXTs of severity WARNING or worse (how autopilots word a refusal), for the
    /// reasons of a [`GcsError::Refused`].
    warnings: Vec<String>,
    last_hb: Option<Instant>,
    last_streams: Option<Instant>,
}

impl GroundStation {
    /// Connects to the vehicle (system 1, component 1) as `system_id` / `component_id`
    /// (a ground station is usually 255 / 190).
    pub fn connect(
        ep: &Endpoint,
        system_id: u8,
        component_id: u8,
    ) -> Result<GroundStation, LinkError> {
        Self::connect_with(
            ep,
            system_id,
            component_id,
            crate::link::LinkOptions::default(),
        )
    }

    /// Connects like [`GroundStation::connect`] and signs every frame it sends with `key`
    /// (MAVLink 2 signing, link id `link_id`), as a ground station with signing set up does.
    pub fn connect_signed(
        ep: &Endpoint,
        system_id: u8,
        component_id: u8,
        key: crate::policy::SigningKey,
        link_id: u8,
    ) -> Result<GroundStation, LinkError> {
        let options = crate::link::LinkOptions {
            signer: Some(crate::policy::Signer::new(key, link_id)),
            ..Default::default()
        };
        Self::connect_with(ep, system_id, component_id, options)
    }

    fn connect_with(
        ep: &Endpoint,
        system_id: u8,
        component_id: u8,
        options: crate::link::LinkOptions,
    ) -> Result<GroundStation, LinkError> {
        let (tx, rx) = mpsc::channel();
        let header = MavHeader {
            system_id: u32::from(system_id),
            component_id,
            sequence: 0,
        };
        let link = Link::open_with(ep, 0, header, tx, options)?;
        Ok(GroundStation {
            link,
            rx,
            telemetry: Telemetry::new(1),
            acks: VecDeque::new(),
            mission_acks: VecDeque::new(),
            requests: VecDeque::new(),
            texts: Vec::new(),
            warnings: Vec::new(),
            last_hb: None,
            last_streams: None,
        })
    }

    /// Sends one message.
    pub fn send(&self, m: &MavMessage) {
        self.link.send(m);
    }

    /// Sends raw bytes (for malformed-frame tests).
    pub fn send_raw(&self, b: &[u8]) {
        self.link.send_raw(b);
    }

    /// Handles traffic for `d`: heartbeats out (1 Hz), the stream request (REQUEST_DATA_STREAM,
    /// which ArduPilot answers with its `SRx_` rates; deprecated in the dialect, still what
    /// ArduPilot serves), telemetry, acks, mission requests and STATUSTEXTs in.
    #[allow(deprecated)]
    pub fn pump(&mut self, d: Duration) {
        let end = Instant::now() + d;
        loop {
            let now = Instant::now();
            if self
                .last_hb
                .is_none_or(|t| now - t >= Duration::from_secs(1))
            {
                self.last_hb = Some(now);
                self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                    custom_mode: 0,
                    mavtype: MavType::MAV_TYPE_GCS,
                    autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                    base_mode: MavModeFlag::empty(),
                    system_status: MavState::MAV_STATE_ACTIVE,
                    mavlink_version: 3,
                }));
            }
            let every = if self.telemetry.position.is_none() {
                1
            } else {
                10
            };
            if self.telemetry.heartbeats > 0
                && self
                    .last_streams
                    .is_none_or(|t| now - t >= Duration::from_secs(every))
            {
                self.last_streams = Some(now);
                self.send(&MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
                    req_message_rate: 10,
                    target_system: 1,
                    target_component: 1,
                    req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
                    start_stop: 1,
                }));
            }
            if now >= end {
                return;
            }
            let left = (end - now).min(Duration::from_millis(100));
            match self.rx.recv_timeout(left) {
                Ok(LinkEvent::Frame { frame, .. }) => {
                    let Some(m) = frame.message else { continue };
                    self.telemetry.update(&frame.header, &m, Instant::now());
                    match m {
                        MavMessage::COMMAND_ACK(a) => self.acks.push_back(a),
                        MavMessage::MISSION_ACK(a) => self.mission_acks.push_back(a.mavtype),
                        MavMessage::MISSION_REQUEST_INT(r) => self.requests.push_back(r.seq),
                        MavMessage::MISSION_REQUEST(r) => self.requests.push_back(r.seq),
                        MavMessage::STATUSTEXT(s) => {
                            let text = String::from_utf8_lossy(&s.text[..])
                                .trim_end_matches('\0')
                                .to_string();
                            if s.severity as u8 <= MavSeverity::MAV_SEVERITY_WARNING as u8 {
                                self.warnings.push(text.clone());
                            }
                            self.texts.push(text);
                        }
                        _ => {}
                    }
                }
                Ok(_) => {}
                Err(_) => {}
            }
        }
    }

    /// Waits until `cond` holds for the telemetry; `false` at the timeout.
    pub fn wait(&mut self, timeout: Duration, cond: impl Fn(&Telemetry) -> bool) -> bool {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if cond(&self.telemetry) {
                return true;
            }
            self.pump(Duration::from_millis(50));
        }
        cond(&self.telemetry)
    }

    /// Sends a COMMAND_LONG and waits for its ack (`None` at the timeout).
    pub fn command(&mut self, cmd: MavCmd, p: [f32; 7], timeout: Duration) -> Option<MavResult> {
        self.acks.retain(|a| a.command != cmd);
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command: cmd,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }));
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(i) = self.acks.iter().position(|a| a.command == cmd) {
                return self.acks.remove(i).map(|a| a.result);
            }
            self.pump(Duration::from_millis(20));
        }
        None
    }

    /// Sets ArduCopter's custom mode with DO_SET_MODE.
    pub fn set_mode(&mut self, mode: u32) -> Option<MavResult> {
        self.command(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, mode as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
            Duration::from_secs(2),
        )
    }

    /// Clears the mission; the MISSION_ACK's result.
    pub fn clear(&mut self) -> Option<MavMissionResult> {
        self.mission_acks.clear();
        self.send(&MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
        self.wait_mission_ack(Duration::from_secs(3))
    }

    fn wait_mission_ack(&mut self, timeout: Duration) -> Option<MavMissionResult> {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(a) = self.mission_acks.pop_front() {
                return Some(a);
            }
            self.pump(Duration::from_millis(20));
        }
        None
    }

    /// Uploads a mission (item 0 is home, sent as given); the final MISSION_ACK's result.
    pub fn upload(&mut self, home: LocalFrame, items: &[MissionItem]) -> Option<MavMissionResult> {
        self.mission_acks.clear();
        self.requests.clear();
        let mut all = vec![MissionItem::waypoint(home.lat, home.lon, 0.0)];
        all.extend_from_slice(items);
        self.send(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: all.len() as u16,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }));
        let end = Instant::now() + Duration::from_secs(10);
        while Instant::now() < end {
            if let Some(a) = self.mission_acks.pop_front() {
                return Some(a);
            }
            if let Some(seq) = self.requests.pop_front() {
                let Some(it) = all.get(seq as usize) else {
                    continue;
                };
                self.send(&MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                    param1: it.params[0],
                    param2: it.params[1],
                    param3: it.params[2],
                    param4: it.params[3],
                    x: (it.at.0 * 1e7).round() as i32,
                    y: (it.at.1 * 1e7).round() as i32,
                    z: it.at.2,
                    seq,
                    command: it.cmd,
                    target_system: 1,
                    target_component: 1,
                    frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                    current: 0,
                    autocontinue: 1,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                }));
            }
            self.pump(Duration::from_millis(20));
        }
        None
    }
}

/// How many times [`GroundStation::enter_mode`], [`GroundStation::takeoff`] and
/// [`GroundStation::disarm`] send their command before they give up.
pub const COMMAND_ATTEMPTS: u32 = 5;

/// How long a step waits for the COMMAND_ACK of one attempt.
pub const ACK_TIMEOUT: Duration = Duration::from_secs(2);

/// The pause between two attempts after a refusal (telemetry and STATUSTEXTs are read
/// meanwhile).
pub const RETRY_PAUSE: Duration = Duration::from_millis(500);

/// When a retrying step of the [`GroundStation`] gives up: at a time, and earlier when a stop
/// flag (if any) is raised, which is checked before every attempt and every 50 ms of a wait.
/// A [`Duration`] converts into one without a flag.
#[derive(Clone, Copy, Debug)]
pub struct Deadline<'a> {
    /// `None`: no time limit (for steps bounded by their number of attempts).
    at: Option<Instant>,
    stop: Option<&'a AtomicBool>,
}

impl Deadline<'static> {
    /// `within` from now, without a stop flag.
    pub fn within(within: Duration) -> Deadline<'static> {
        Deadline {
            at: Instant::now().checked_add(within),
            stop: None,
        }
    }

    /// No time limit: for the steps bounded by [`COMMAND_ATTEMPTS`].
    fn unbounded() -> Deadline<'static> {
        Deadline {
            at: None,
            stop: None,
        }
    }
}

impl<'a> Deadline<'a> {
    /// This deadline, also ended as soon as `stop` is true (e.g. set by another thread on
    /// Ctrl-C or at the end of a scenario).
    pub fn or_stop<'b>(self, stop: &'b AtomicBool) -> Deadline<'b> {
        Deadline {
            at: self.at,
            stop: Some(stop),
        }
    }

    /// Whether the stop flag is raised.
    pub fn stopped(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Whether the time is up.
    pub fn passed(&self) -> bool {
        self.at.is_some_and(|at| Instant::now() >= at)
    }

    /// The time left (zero once passed; [`Duration::MAX`] without a time limit).
    pub fn left(&self) -> Duration {
        self.at.map_or(Duration::MAX, |at| {
            at.saturating_duration_since(Instant::now())
        })
    }
}

impl From<Duration> for Deadline<'static> {
    fn from(within: Duration) -> Deadline<'static> {
        Deadline::within(within)
    }
}

/// Why a step of the [`GroundStation`] failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum GcsError {
    /// The vehicle answered `command` with `result` (not ACCEPTED) at the last attempt it
    /// answered. `reasons`: the STATUSTEXTs of severity WARNING or worse that came with that
    /// refusal (ArduCopter: "Arm: Need Position Estimate", "Arm: AUTO mode not armable"; a guard:
    /// why it denied), oldest first; empty when the vehicle said nothing.
    Refused {
        /// The command.
        command: MavCmd,
        /// The vehicle's COMMAND_ACK result.
        result: MavResult,
        /// What the vehicle said about it.
        reasons: Vec<String>,
        /// How many times the command was sent.
        attempts: u32,
    },
    /// No COMMAND_ACK for `command` came at any attempt.
    NoAnswer {
        /// The command.
        command: MavCmd,
        /// How many times the command was sent.
        attempts: u32,
    },
    /// The vehicle did not climb to `alt_m` (less 1 m) in time.
    AltitudeNotReached {
        /// The altitude asked for, metres above home.
        alt_m: f32,
        /// The last altitude above home reported, if any.
        reached_m: Option<f64>,
    },
    /// The stop flag of the [`Deadline`] was raised.
    Stopped,
}

impl fmt::Display for GcsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = |c: &MavCmd| {
            let n = format!("{c:?}");
            n.strip_prefix("MAV_CMD_").map(str::to_string).unwrap_or(n)
        };
        match self {
            GcsError::Refused {
                command,
                result,
                reasons,
                attempts,
            } => {
                write!(f, "{} refused ({result:?}", name(command))?;
                if *attempts > 1 {
                    write!(f, ", {attempts} attempts")?;
                }
                write!(f, ")")?;
                if !reasons.is_empty() {
                    write!(f, ": {}", reasons.join("; "))?;
                }
                Ok(())
            }
            GcsError::NoAnswer { command, attempts } => {
                write!(f, "no answer to {} ({attempts} attempts)", name(command))
            }
            GcsError::AltitudeNotReached { alt_m, reached_m } => match reached_m {
                Some(r) => write!(f, "did not reach {alt_m} m (at {r:.1} m)"),
                None => write!(f, "did not reach {alt_m} m (no position)"),
            },
            GcsError::Stopped => write!(f, "stopped"),
        }
    }
}

impl std::error::Error for GcsError {}

/// The steps of a flight, each retried and with a [`GcsError`] when it fails.
impl GroundStation {
    /// Connects like [`GroundStation::connect`], trying again every 200 ms until `until`: the
    /// vehicle's port may not listen yet (a simulator starting, ArduPilot SITL opening SERIAL1
    /// and SERIAL2 only once SERIAL0 has a client). The last error when it gives up.
    pub fn connect_retrying<'a>(
        ep: &Endpoint,
        system_id: u8,
        component_id: u8,
        until: impl Into<Deadline<'a>>,
    ) -> Result<GroundStation, LinkError> {
        let until = until.into();
        loop {
            match GroundStation::connect(ep, system_id, component_id) {
                Ok(g) => return Ok(g),
                Err(e) if until.passed() || until.stopped() => return Err(e),
                Err(_) => thread::sleep(Duration::from_millis(200).min(until.left())),
            }
        }
    }

    /// Sends `cmd` until the vehicle accepts it: at most `max_attempts` times (`None`: until
    /// `until`), each waiting [`ACK_TIMEOUT`] for the ack, [`RETRY_PAUSE`] after a refusal.
    fn command_until(
        &mut self,
        cmd: MavCmd,
        p: [f32; 7],
        max_attempts: Option<u32>,
        until: Deadline<'_>,
    ) -> Result<(), GcsError> {
        let mut attempts = 0;
        let mut refused: Option<(MavResult, Vec<String>)> = None;
        loop {
            if until.stopped() {
                return Err(GcsError::Stopped);
            }
            let out = max_attempts.is_some_and(|m| attempts >= m);
            if attempts > 0 && (out || until.passed()) {
                return Err(match refused {
                    Some((result, reasons)) => GcsError::Refused {
                        command: cmd,
                        result,
                        reasons,
                        attempts,
                    },
                    None => GcsError::NoAnswer {
                        command: cmd,
                        attempts,
                    },
                });
            }
            attempts += 1;
            let from = self.warnings.len();
            let wait = ACK_TIMEOUT.min(until.left().max(Duration::from_millis(200)));
            let r = self.command(cmd, p, wait);
            if r == Some(MavResult::MAV_RESULT_ACCEPTED) {
                return Ok(());
            }
            // The reasons come with the ack (ArduCopter sends them just before it): read a
            // little more, then keep what came since this attempt was sent.
            let last = max_attempts.is_some_and(|m| attempts >= m);
            let pause = if last {
                Duration::from_millis(200)
            } else {
                RETRY_PAUSE
            };
            self.pump_until(pause, until);
            if let Some(r) = r {
                refused = Some((r, self.warnings[from..].to_vec()));
            }
        }
    }

    /// Pumps for `d`, returning early when `until` is stopped.
    fn pump_until(&mut self, d: Duration, until: Deadline<'_>) {
        let end = Instant::now() + d;
        while !until.stopped() {
            let now = Instant::now();
            if now >= end {
                return;
            }
            self.pump((end - now).min(Duration::from_millis(50)));
        }
    }

    /// Switches to ArduCopter's custom mode `mode` (see [`crate::telemetry::copter_mode`])
    /// with DO_SET_MODE, up to [`COMMAND_ATTEMPTS`] times. Errors: [`GcsError::Refused`]
    /// (e.g. GUIDED without a position), [`GcsError::NoAnswer`].
    pub fn enter_mode(&mut self, mode: u32) -> Result<(), GcsError> {
        self.command_until(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, mode as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
            Some(COMMAND_ATTEMPTS),
            Deadline::unbounded(),
        )
    }

    /// Arms: sends COMPONENT_ARM_DISARM (param1 = 1) until the vehicle accepts, pausing
    /// [`RETRY_PAUSE`] after each refusal, until `until`. An autopilot refuses while its
    /// pre-arm checks fail (ArduCopter for about 40 s after boot, until the EKF uses GPS, and
    /// always in AUTO, RTL and LAND). Errors: [`GcsError::Refused`] with the last refusal's
    /// result and STATUSTEXTs, [`GcsError::NoAnswer`], [`GcsError::Stopped`].
    pub fn arm<'a>(&mut self, until: impl Into<Deadline<'a>>) -> Result<(), GcsError> {
        self.command_until(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            None,
            until.into(),
        )
    }

    /// Disarms with COMPONENT_ARM_DISARM (param1 = 0), up to [`COMMAND_ATTEMPTS`] times;
    /// `force` adds ArduPilot's magic 21196, which disarms in flight (the motors stop: the
    /// vehicle falls). Without it ArduCopter refuses while airborne ([`GcsError::Refused`]).
    pub fn disarm(&mut self, force: bool) -> Result<(), GcsError> {
        let magic = if force { 21196.0 } else { 0.0 };
        self.command_until(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [0.0, magic, 0.0, 0.0, 0.0, 0.0, 0.0],
            Some(COMMAND_ATTEMPTS),
            Deadline::unbounded(),
        )
    }

    /// Takes off to `alt_m` metres above home: GUIDED first unless the vehicle already
    /// reports it ([`GroundStation::enter_mode`]), then NAV_TAKEOFF, up to
    /// [`COMMAND_ATTEMPTS`] times. Returns once the vehicle accepted; [`GroundStation::climb_to`]
    /// waits for the altitude. ArduCopter refuses unless armed, in GUIDED and on the ground.
    pub fn takeoff(&mut self, alt_m: f32) -> Result<(), GcsError> {
        if self.telemetry.mode != Some(crate::telemetry::copter_mode::GUIDED) {
            self.enter_mode(crate::telemetry::copter_mode::GUIDED)?;
        }
        self.command_until(
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, alt_m],
            Some(COMMAND_ATTEMPTS),
            Deadline::unbounded(),
        )
    }

    /// Waits until the vehicle reports an altitude above home of at least `alt_m` less 1 m
    /// (a copter's take-off ends a little under its target). Errors:
    /// [`GcsError::AltitudeNotReached`] at the deadline, [`GcsError::Stopped`].
    pub fn climb_to<'a>(
        &mut self,
        alt_m: f32,
        until: impl Into<Deadline<'a>>,
    ) -> Result<(), GcsError> {
        let until = until.into();
        let up = |t: &Telemetry| {
            t.position
                .is_some_and(|p| p.rel_alt_m > f64::from(alt_m) - 1.0)
        };
        loop {
            if up(&self.telemetry) {
                return Ok(());
            }
            if until.stopped() {
                return Err(GcsError::Stopped);
            }
            if until.passed() {
                return Err(GcsError::AltitudeNotReached {
                    alt_m,
                    reached_m: self.telemetry.position.map(|p| p.rel_alt_m),
                });
            }
            self.pump(Duration::from_millis(50).min(until.left()));
        }
    }

    /// Flies the uploaded mission: AUTO with [`GroundStation::enter_mode`] (ArduCopter
    /// refuses AUTO without a mission, and flies it from its current item).
    pub fn start_mission(&mut self) -> Result<(), GcsError> {
        self.enter_mode(crate::telemetry::copter_mode::AUTO)
    }
}
