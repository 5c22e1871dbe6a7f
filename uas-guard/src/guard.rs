//! The guard: a [`Runner`] of the application's machines (one machine, or a monitor and an
//! actuator) on MAVLink links, in the path between ground station(s) and autopilot (guard
//! mode) or beside them (observer mode).
//!
//! **Guard mode.** Every frame from the autopilot goes on to every ground-station link at
//! once. From the ground station, frames that are not commands go on at once; commands
//! ([`Command`]: mode changes, arming and take-off, mission clear / upload / items, parameter
//! writes) are held: they become the machines' inputs in the next tick and are forwarded or
//! dropped by the [`Verdict`] of the tick after (the system's answer to an input is its next
//! state), so a command waits one to two tick periods; a dropped command is answered with `COMMAND_ACK`
//! `MAV_RESULT_DENIED` or `MISSION_ACK` `MAV_MISSION_DENIED` and a `STATUSTEXT`, so the
//! ground station does not wait for it. Frames from the ground station that do not decode
//! are dropped (a guard cannot judge what it cannot read).
//!
//! **Observer mode.** One link, a second client of the autopilot beside the ground station:
//! nothing is forwarded; commands are not seen, so the machines read telemetry only (a
//! mission replaced in flight shows as a new item count in MISSION_CURRENT).
//!
//! **Both.** The guard asks the autopilot for its streams, sends its own heartbeat, ticks the
//! [`Runner`] at a fixed rate from the autopilot's first heartbeat on (a guard started while
//! the vehicle flies breaks the machines' initial assumptions: failsafe), and carries out the
//! requested mode with `COMMAND_LONG` `MAV_CMD_DO_SET_MODE`, waiting for the `COMMAND_ACK`
//! and retrying, for as long as the vehicle is armed and in another mode. No heartbeat from the autopilot within the timeout
//! trips the link-loss failsafe (the safe mode is still commanded: a link is often lost in one
//! direction only). Each tick can be written to a trace file ([`crate::trace`]).
//!
//! **Link security.** Each link screens its frames before the guard sees them by the policy of
//! [`GuardConfig::gcs`] / [`GuardConfig::autopilot`] ([`uas_mavlink::policy`]: MAVLink 2 signing,
//! allow-lists, rate limits) and signs what it sends when its side has a key. What the
//! ground-station links dropped since the last tick reaches the bindings as
//! [`Observation::drops`], the trace as `drops`, and the timeline as one note per link and
//! second. Received frames wait in a bounded queue ([`GuardConfig::queue`]): when it is full,
//! ground-station frames are dropped and counted, the autopilot's wait.

// ArduPilot still sends and expects messages that MAVLink has deprecated (SET_MODE,
// REQUEST_DATA_STREAM, MISSION_ITEM, MISSION_REQUEST, MISSION_SET_CURRENT).
#![allow(deprecated)]

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::*;
use serde::{Deserialize, Serialize};

use uas_mavlink::command::{classify, Command};
use uas_mavlink::frame::{Frame, LinkCounters, LinkDrops, MavHeader, MavMessage};
use uas_mavlink::link::{Endpoint, Link, LinkError, LinkEvent, LinkOptions, PeerId};
use uas_mavlink::policy::{LinkPolicy, Screen, Signer};
use uas_mavlink::telemetry::{copter_mode, Telemetry, TelemetryEvent};
use uas_mavlink::tlog::TlogWriter;

use crate::route::{invalidates_mission, nofly_ahead, Ahead, MissionRoute, RouteItem};
use crate::runner::{Failsafe, FailsafeReason, Machines, Observation, Runner, Verdict};
use crate::trace::TraceWriter;
use crate::zones::ZoneMap;

/// The guard's settings (the `[guard]` table of a config file; every field has a default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GuardConfig {
    /// Observer mode: beside the ground station, nothing forwarded or denied.
    pub observer: bool,
    /// Ticks per second.
    pub tick_hz: f64,
    /// Seconds without an autopilot heartbeat before the link-loss failsafe.
    pub heartbeat_timeout_s: f64,
    /// Seconds without a ground-station heartbeat (while armed, after one was seen) before the
    /// link-loss failsafe; `None` (the default) leaves that to the autopilot's own failsafe.
    pub gcs_heartbeat_timeout_s: Option<f64>,
    /// What every failsafe does.
    pub failsafe: crate::runner::SafeAction,
    /// Seconds to wait for the `COMMAND_ACK` of a mode command.
    pub command_timeout_s: f64,
    /// How often a mode command is sent again when its ack does not come.
    pub command_retries: u32,
    /// The vehicle's system id.
    pub vehicle_system_id: u8,
    /// Our system id (a companion computer uses the vehicle's).
    pub system_id: u8,
    /// Our component id (191: MAV_COMP_ID_ONBOARD_COMPUTER).
    pub component_id: u8,
    /// The rate asked for with REQUEST_DATA_STREAM, Hz.
    pub stream_rate_hz: u16,
    /// What may pass the ground-station links (`[guard.gcs]`): signing, allow-lists, rate
    /// limits. The default lets everything through at up to 500 frames per second from each
    /// client ([`LinkPolicy::ground_station`]).
    pub gcs: LinkPolicy,
    /// Per ground-station link, in the order of the links: a policy that replaces `gcs` for
    /// that link (`[[guard.gcs_links]]`).
    pub gcs_links: Vec<LinkPolicy>,
    /// Ground-station links (by index, from 0) that only bring frames in: the guard forwards
    /// neither the vehicle's telemetry nor its own heartbeats and texts to them. For links
    /// whose peers are not ground stations, such as the other vehicles' position reports in
    /// a fleet (`uas-guard/examples/fleet`). Default: none.
    pub inbound_only_links: Vec<usize>,
    /// What may pass the autopilot link (`[guard.autopilot]`); with a `signing` table the
    /// guard signs everything it sends to the autopilot and checks what the autopilot signs.
    pub autopilot: LinkPolicy,
    /// How many received frames may wait for the guard's loop; beyond that, frames from the
    /// ground stations are dropped and counted (`queue_full`) while the autopilot's wait.
    pub queue: usize,
    /// Whose commands the guard admits, and which it never forwards in flight
    /// (`[guard.admission]`). Secure by default: one ground station, no forced disarm and no
    /// mission clear while airborne.
    pub admission: Admission,
}

/// Whose commands reach the vehicle (`[guard.admission]`). The default admits one ground
/// station: `ground_station` if set, else the first system id that sends a HEARTBEAT or a
/// command on a ground-station link. Commands of any other system id are denied (the sender gets a denial,
/// the report counts it). A forced disarm (which drops a flying vehicle) and a mission clear
/// are never forwarded while the vehicle is airborne. Each opening is logged as a warning when
/// the guard starts.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Admission {
    /// The ground station's system id; `None`: the first that sends a HEARTBEAT or a command.
    pub ground_station: Option<u8>,
    /// Admit the commands of every system id (several ground stations without signing).
    pub any_system: bool,
    /// Forward a forced disarm (`COMPONENT_ARM_DISARM` param2 21196) while airborne.
    pub forced_disarm_airborne: bool,
    /// Forward MISSION_CLEAR_ALL while airborne.
    pub mission_clear_airborne: bool,
}

impl Admission {
    /// Admits every command (the behaviour before admission existed): for tests and for
    /// guards whose links are signed and allow-listed by the link policy instead.
    pub fn open() -> Admission {
        Admission {
            ground_station: None,
            any_system: true,
            forced_disarm_airborne: true,
            mission_clear_airborne: true,
        }
    }
}

impl Default for GuardConfig {
    fn default() -> Self {
        GuardConfig {
            observer: false,
            tick_hz: 10.0,
            heartbeat_timeout_s: 3.0,
            gcs_heartbeat_timeout_s: None,
            failsafe: crate::runner::SafeAction::Rtl,
            command_timeout_s: 1.0,
            command_retries: 3,
            vehicle_system_id: 1,
            system_id: 1,
            component_id: 191,
            stream_rate_hz: 4,
            gcs: LinkPolicy::ground_station(),
            gcs_links: Vec::new(),
            inbound_only_links: Vec::new(),
            autopilot: LinkPolicy::default(),
            queue: 4096,
            admission: Admission::default(),
        }
    }
}

impl GuardConfig {
    fn check(&self) -> Result<(), GuardError> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !(pos(self.tick_hz) && self.tick_hz <= 1000.0) {
            return Err(GuardError::Config("tick_hz must be in (0, 1000]".into()));
        }
        if !pos(self.heartbeat_timeout_s) || !pos(self.command_timeout_s) {
            return Err(GuardError::Config("timeouts must be positive".into()));
        }
        if self.gcs_heartbeat_timeout_s.is_some_and(|t| !pos(t)) {
            return Err(GuardError::Config(
                "gcs_heartbeat_timeout_s must be positive".into(),
            ));
        }
        if self.queue == 0 {
            return Err(GuardError::Config("queue must be at least 1".into()));
        }
        Ok(())
    }

    /// The policy of ground-station link `i` (from 0).
    pub fn gcs_policy(&self, i: usize) -> &LinkPolicy {
        self.gcs_links.get(i).unwrap_or(&self.gcs)
    }
}

/// A link's options from its policy: the screen (none for a policy that drops nothing) and
/// the signer.
fn link_options(policy: &LinkPolicy, what: &str, shed: bool) -> Result<LinkOptions, GuardError> {
    let err = |e: uas_mavlink::policy::PolicyError| GuardError::Config(format!("{what}: {e}"));
    Ok(LinkOptions {
        screen: if policy.is_open() {
            None
        } else {
            Some(Screen::new(policy).map_err(err)?)
        },
        signer: match &policy.signing {
            Some(c) => Some(Signer::from_config(c).map_err(err)?),
            None => None,
        },
        shed_when_full: shed,
        ..LinkOptions::default()
    })
}

/// An error starting the guard.
#[derive(Debug)]
pub enum GuardError {
    /// A link could not be opened.
    Link(LinkError),
    /// A setting is out of range.
    Config(String),
}

impl fmt::Display for GuardError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GuardError::Link(e) => write!(f, "{e}"),
            GuardError::Config(m) => write!(f, "guard config: {m}"),
        }
    }
}

impl std::error::Error for GuardError {}

impl From<LinkError> for GuardError {
    fn from(e: LinkError) -> Self {
        GuardError::Link(e)
    }
}

/// What kind of thing a [`Note`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NoteKind {
    /// A link or peer came or went.
    Link,
    /// A ground-station command went through.
    Forwarded,
    /// A ground-station command was dropped.
    Dropped,
    /// A monitor raised an alarm.
    Alarm,
    /// The guard commanded a mode (countermeasure or failsafe).
    Countermeasure,
    /// The autopilot answered a command of ours.
    Ack,
    /// A failsafe tripped.
    Failsafe,
    /// The vehicle changed: arming, mode, mission, a STATUSTEXT.
    Vehicle,
    /// Something went wrong.
    Error,
}

/// One line of the guard's timeline.
#[derive(Clone, Debug, Serialize)]
pub struct Note {
    /// Time since the start, seconds.
    pub t: f64,
    /// The tick.
    pub tick: u64,
    /// What it is.
    pub kind: NoteKind,
    /// What happened.
    pub text: String,
}

/// A dropped command.
#[derive(Clone, Debug, Serialize)]
pub struct Dropped {
    /// The tick.
    pub tick: u64,
    /// The command.
    pub command: Command,
    /// Why.
    pub reason: String,
}

/// A mode command the guard sent.
#[derive(Clone, Debug, Serialize)]
pub struct ModeCommand {
    /// The tick of the first attempt.
    pub tick: u64,
    /// The mode.
    pub mode: u32,
    /// Attempts so far.
    pub attempts: u32,
    /// The `MAV_RESULT` of the ack, if one came.
    pub result: Option<u8>,
    /// Why it was sent.
    pub reason: String,
}

/// A point of the flown track.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TrackPoint {
    /// The tick.
    pub tick: u64,
    /// Time since the start, seconds.
    pub t: f64,
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Altitude above home, metres.
    pub rel_alt_m: f64,
    /// The flight mode.
    pub mode: u32,
    /// Whether a countermeasure or failsafe was active.
    pub locked: bool,
}

/// What a run of the guard did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct GuardReport {
    /// Ticks run.
    pub ticks: u64,
    /// Alarms raised: tick and name.
    pub alarms: Vec<(u64, String)>,
    /// Dropped commands.
    pub dropped: Vec<Dropped>,
    /// Forwarded commands: tick and command.
    pub forwarded: Vec<(u64, Command)>,
    /// Mode commands sent to the autopilot.
    pub mode_commands: Vec<ModeCommand>,
    /// The failsafe, if one tripped.
    pub failsafe: Option<Failsafe>,
    /// Ground-station frames dropped because they did not decode.
    pub undecodable_dropped: u64,
    /// The ground station whose commands the guard admits (configured or the first that sent
    /// a HEARTBEAT or a command); `None` while none is known or with `any_system`.
    pub admitted_ground_station: Option<u8>,
    /// Commands denied by the admission policy (not the admitted ground station, or a forced
    /// disarm / mission clear while airborne); each is also in `dropped`.
    pub admission_denied: u64,
    /// Ground-station frames dropped by the link policy or as malformed, all links.
    pub drops: LinkDrops,
    /// How long the guard's own work took.
    pub timing: Timing,
    /// Each link's connection string and counters.
    pub links: Vec<(String, LinkCounters)>,
    /// The flown track, one point per tick with a position.
    pub track: Vec<TrackPoint>,
    /// The timeline.
    pub notes: Vec<Note>,
    /// The last telemetry.
    pub telemetry: Telemetry,
    /// Missions downloaded after the vehicle's mission changed.
    pub downloaded: Vec<DownloadedMission>,
    /// The vehicle's closest approach to a no-fly area over the run (`None` without a
    /// position or without no-fly areas).
    pub nofly_closest: Option<ClosestApproach>,
    /// Each time the active route started (or changed how it) leading into a no-fly area,
    /// and each time it stopped: tick and what (`None`: no longer).
    pub route_ahead: Vec<(u64, Option<Ahead>)>,
}

/// The vehicle's closest approach to the no-fly areas.
#[derive(Clone, Debug, Serialize)]
pub struct ClosestApproach {
    /// The tick.
    pub tick: u64,
    /// Seconds since the start.
    pub t: f64,
    /// The distance to the nearest no-fly boundary, metres; negative inside (the depth).
    pub distance_m: f64,
    /// Where, latitude.
    pub lat: f64,
    /// Where, longitude.
    pub lon: f64,
}

/// How long the guard's own processing took (not the waiting for ticks or the network).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timing {
    /// Ticks run (after the vehicle's first heartbeat).
    pub ticks: u64,
    /// Mean time of one tick's work (machines, verdicts, forwarding, commands, trace), µs.
    pub tick_mean_us: f64,
    /// The longest tick, µs.
    pub tick_max_us: f64,
    /// Frames handled by the guard's loop.
    pub frames: u64,
    /// Mean time from a frame's cut in the reader thread to the end of its handling in the
    /// guard's loop (queueing included), µs.
    pub frame_mean_us: f64,
    /// The longest such time, µs.
    pub frame_max_us: f64,
    /// For each countermeasure or failsafe mode command (first attempt): the guard's own
    /// processing between the vehicle frame that the deciding tick read last and the command
    /// written to the autopilot's socket.
    pub countermeasures: Vec<CountermeasureLatency>,
}

/// The latency of one countermeasure.
#[derive(Clone, Debug, Serialize)]
pub struct CountermeasureLatency {
    /// The tick that sent the command.
    pub tick: u64,
    /// The mode commanded.
    pub mode: u32,
    /// Our own processing: the last vehicle frame's cut-to-handled time plus the tick's
    /// start-to-command-written time, µs.
    pub own_us: f64,
    /// From that frame's cut to the command written, waiting for the tick included, ms.
    pub total_ms: f64,
}

/// A mission the guard downloaded from the vehicle after it changed (MISSION_CURRENT), with
/// its items tested against the no-fly areas.
#[derive(Clone, Debug, Serialize)]
pub struct DownloadedMission {
    /// The tick the download finished.
    pub tick: u64,
    /// The items; item 0 is home.
    pub items: Vec<RouteItem>,
    /// The items (seq) whose position is in a no-fly area.
    pub in_nofly: Vec<u16>,
}

struct Download {
    count: Option<u16>,
    items: Vec<RouteItem>,
    last_request: Instant,
    tries: u32,
}

struct Held {
    command: Command,
    link: usize,
    peer: PeerId,
    frame: Frame,
}

struct Pending {
    mode: u32,
    sent_at: Instant,
    record: usize,
    acked: bool,
}

/// A guard (or observer) ready to run.
pub struct Guard<M: Machines> {
    config: GuardConfig,
    runner: Runner<M>,
    zones: ZoneMap,
    autopilot: Link,
    gcs: Vec<Link>,
    rx: Receiver<LinkEvent>,
    // Kept so that `rx` never disconnects, even with no links left.
    _tx: mpsc::SyncSender<LinkEvent>,
    // Per ground-station link: its drop counters at the last tick and at the last note.
    drops_seen: Vec<LinkDrops>,
    drops_noted: Vec<LinkDrops>,
    last_drop_note: Option<Instant>,
    telemetry: Telemetry,
    trace: Option<TraceWriter>,
    tlog: Option<TlogWriter>,
    notes: Option<Sender<Note>>,
    report: GuardReport,
    start: Instant,
    tick: u64,
    held: Vec<Held>,
    judging: Vec<Held>,
    events: Vec<TelemetryEvent>,
    pending: Option<Pending>,
    retry_after: Option<Instant>,
    last_stream_request: Option<Instant>,
    last_heartbeat_sent: Option<Instant>,
    gcs_heartbeat: Option<Instant>,
    locked: bool,
    download: Option<Download>,
    // The admitted ground station's system id.
    admitted: Option<u8>,
    // The (sender, command class) pairs whose denial was noted.
    admission_noted: std::collections::BTreeSet<String>,
    // The mission as last downloaded (None from a change until downloaded again).
    route: Option<MissionRoute>,
    route_ahead: Option<Ahead>,
    last_download_start: Option<Instant>,
    // The last autopilot frame: cut, handled.
    last_ap_frame: Option<(Instant, Instant)>,
    tick_started: Instant,
    tick_total: Duration,
    frame_total: Duration,
}

impl<M: Machines> fmt::Debug for Guard<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Guard")
            .field("autopilot", &self.autopilot)
            .field("gcs", &self.gcs)
            .field("tick", &self.tick)
            .finish()
    }
}

const AUTOPILOT: usize = 0;

impl<M: Machines> Guard<M> {
    /// Opens the links: `autopilot` (index 0) and, in guard mode, the ground-station links
    /// (an observer must have none).
    pub fn new(
        config: GuardConfig,
        runner: Runner<M>,
        zones: ZoneMap,
        autopilot: &Endpoint,
        gcs: &[Endpoint],
    ) -> Result<Guard<M>, GuardError> {
        config.check()?;
        if config.observer && !gcs.is_empty() {
            return Err(GuardError::Config(
                "an observer has no ground-station links (it runs beside the ground station)"
                    .into(),
            ));
        }
        let (tx, rx) = mpsc::sync_channel(config.queue);
        let header = MavHeader {
            system_id: u32::from(config.system_id),
            component_id: config.component_id,
            sequence: 0,
        };
        let ap_options = link_options(&config.autopilot, "[guard.autopilot]", false)?;
        let gcs_options = (0..gcs.len())
            .map(|i| {
                link_options(
                    config.gcs_policy(i),
                    &format!("ground-station link {}", i + 1),
                    true,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let autopilot = Link::open_with(autopilot, AUTOPILOT, header, tx.clone(), ap_options)?;
        let gcs = gcs
            .iter()
            .zip(gcs_options)
            .enumerate()
            .map(|(i, (e, o))| Link::open_with(e, i + 1, header, tx.clone(), o))
            .collect::<Result<Vec<_>, _>>()?;
        let n_gcs = gcs.len();
        let admitted = config.admission.ground_station;
        if !config.observer {
            let a = &config.admission;
            if a.any_system {
                tracing::warn!(
                    "admission: the commands of every system id are admitted (any_system)"
                );
            }
            if a.forced_disarm_airborne {
                tracing::warn!(
                    "admission: a forced disarm is forwarded in flight (forced_disarm_airborne)"
                );
            }
            if a.mission_clear_airborne {
                tracing::warn!(
                    "admission: MISSION_CLEAR_ALL is forwarded in flight (mission_clear_airborne)"
                );
            }
        }
        Ok(Guard {
            telemetry: Telemetry::new(config.vehicle_system_id),
            config,
            runner,
            zones,
            autopilot,
            gcs,
            rx,
            _tx: tx,
            drops_seen: vec![LinkDrops::default(); n_gcs],
            drops_noted: vec![LinkDrops::default(); n_gcs],
            last_drop_note: None,
            trace: None,
            tlog: None,
            notes: None,
            report: GuardReport {
                admitted_ground_station: admitted,
                ..GuardReport::default()
            },
            start: Instant::now(),
            tick: 0,
            held: Vec::new(),
            judging: Vec::new(),
            events: Vec::new(),
            pending: None,
            retry_after: None,
            last_stream_request: None,
            last_heartbeat_sent: None,
            gcs_heartbeat: None,
            locked: false,
            download: None,
            admitted,
            admission_noted: Default::default(),
            route: None,
            route_ahead: None,
            last_download_start: None,
            last_ap_frame: None,
            tick_started: Instant::now(),
            tick_total: Duration::ZERO,
            frame_total: Duration::ZERO,
        })
    }

    /// Writes one JSON line per tick to this trace.
    pub fn with_trace(mut self, trace: TraceWriter) -> Self {
        self.trace = Some(trace);
        self
    }

    /// Records every received frame (autopilot and ground stations), stamped with the
    /// wall-clock time, to this telemetry log ([`uas_mavlink::tlog`]; replay it with
    /// `uas-spec replay`).
    pub fn with_tlog(mut self, tlog: TlogWriter) -> Self {
        self.tlog = Some(tlog);
        self
    }

    /// Sends every timeline note to this channel as it happens.
    pub fn with_notes(mut self, notes: Sender<Note>) -> Self {
        self.notes = Some(notes);
        self
    }

    /// The local address of ground-station link `i` (for `tcpin:127.0.0.1:0`).
    pub fn gcs_addr(&self, i: usize) -> Option<std::net::SocketAddr> {
        self.gcs.get(i).and_then(|l| l.local_addr())
    }

    /// The runner.
    pub fn runner(&self) -> &Runner<M> {
        &self.runner
    }

    fn note(&mut self, kind: NoteKind, text: String) {
        let n = Note {
            t: self.start.elapsed().as_secs_f64(),
            tick: self.tick,
            kind,
            text,
        };
        match kind {
            NoteKind::Alarm | NoteKind::Failsafe | NoteKind::Error => {
                tracing::error!(tick = n.tick, "{}", n.text)
            }
            NoteKind::Dropped | NoteKind::Countermeasure => {
                tracing::warn!(tick = n.tick, "{}", n.text)
            }
            _ => tracing::info!(tick = n.tick, "{}", n.text),
        }
        if let Some(tx) = &self.notes {
            let _ = tx.send(n.clone());
        }
        self.report.notes.push(n);
    }

    /// Runs until `stop` is set or `limit` has passed; returns what happened.
    pub fn run(mut self, stop: &AtomicBool, limit: Option<Duration>) -> GuardReport {
        self.start = Instant::now();
        let period = Duration::from_secs_f64(1.0 / self.config.tick_hz);
        let mut next_tick = self.start;
        self.note(
            NoteKind::Link,
            format!(
                "{} on {}{}",
                if self.config.observer {
                    "observer"
                } else {
                    "guard"
                },
                self.autopilot.endpoint(),
                self.gcs
                    .iter()
                    .map(|l| format!(", ground station on {}", l.endpoint()))
                    .collect::<String>()
            ),
        );
        while !stop.load(Ordering::Relaxed) && limit.is_none_or(|l| self.start.elapsed() < l) {
            let now = Instant::now();
            if now >= next_tick {
                self.do_tick(now);
                next_tick += period;
                if next_tick < now {
                    // We fell behind (a slow trace disk, a stopped process): skip, do not burst.
                    next_tick = now + period;
                }
                continue;
            }
            match self.rx.recv_timeout(next_tick - now) {
                Ok(ev) => self.on_event(ev),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
        // Drops since the last tick or the last note are counted and noted too.
        self.take_drops(Instant::now(), true);
        self.report.ticks = self.tick;
        let tm = &mut self.report.timing;
        if tm.ticks > 0 {
            tm.tick_mean_us = self.tick_total.as_secs_f64() * 1e6 / tm.ticks as f64;
        }
        if tm.frames > 0 {
            tm.frame_mean_us = self.frame_total.as_secs_f64() * 1e6 / tm.frames as f64;
        }
        self.report.failsafe = self.runner.failsafe().cloned();
        self.report.telemetry = self.telemetry.clone();
        let mut links = vec![(
            self.autopilot.endpoint().to_string(),
            self.autopilot.stats(),
        )];
        links.extend(
            self.gcs
                .iter()
                .map(|l| (l.endpoint().to_string(), l.stats())),
        );
        self.report.links = links;
        if let Some(t) = &mut self.trace {
            t.flush();
        }
        if let Some(t) = &mut self.tlog {
            t.flush();
        }
        self.report
    }

    fn on_event(&mut self, ev: LinkEvent) {
        if let (Some(t), LinkEvent::Frame { frame, .. }) = (&mut self.tlog, &ev) {
            t.write_now(&frame.raw);
        }
        match ev {
            LinkEvent::Up { link, peer } => {
                let name = self.link_name(link);
                self.note(NoteKind::Link, format!("{name}: peer {peer} connected"));
            }
            LinkEvent::Down { link, peer, reason } => {
                let name = self.link_name(link);
                self.note(
                    NoteKind::Link,
                    format!("{name}: peer {peer} gone ({reason})"),
                );
            }
            LinkEvent::Frame { link, peer, frame } => {
                let cut = frame.received;
                if link == AUTOPILOT {
                    self.on_autopilot_frame(frame, peer);
                } else {
                    self.on_gcs_frame(link, peer, frame);
                }
                let done = Instant::now();
                if link == AUTOPILOT {
                    self.last_ap_frame = Some((cut, done));
                }
                let dt = done.saturating_duration_since(cut);
                let tm = &mut self.report.timing;
                tm.frames += 1;
                self.frame_total += dt;
                tm.frame_max_us = tm.frame_max_us.max(dt.as_secs_f64() * 1e6);
            }
        }
    }

    fn link_name(&self, link: usize) -> String {
        if link == AUTOPILOT {
            format!("autopilot {}", self.autopilot.endpoint())
        } else {
            match self.gcs.get(link - 1) {
                Some(l) => format!("ground station {}", l.endpoint()),
                None => format!("link {link}"),
            }
        }
    }

    fn on_autopilot_frame(&mut self, frame: Frame, _peer: PeerId) {
        let now = Instant::now();
        let mut ours = false;
        if let Some(msg) = &frame.message {
            for e in self.telemetry.update(&frame.header, msg, now) {
                let text = match &e {
                    TelemetryEvent::Armed => Some("vehicle armed".to_string()),
                    TelemetryEvent::Disarmed => Some("vehicle disarmed".to_string()),
                    TelemetryEvent::ModeChanged { to, .. } => {
                        Some(format!("vehicle mode {}", copter_mode::name(*to)))
                    }
                    TelemetryEvent::MissionChanged { from, to } => Some(format!(
                        "vehicle mission changed: {} -> {} items",
                        from.total, to.total
                    )),
                    TelemetryEvent::Text { text, .. } => Some(format!("vehicle says \"{text}\"")),
                };
                if let Some(t) = text {
                    self.note(NoteKind::Vehicle, t);
                }
                if invalidates_mission(&e) {
                    self.route = None;
                    self.start_download(now);
                }
                self.events.push(e);
            }
            // The mission as it is when the guard starts (or when a download was abandoned).
            if let MavMessage::MISSION_CURRENT(m) = msg {
                if self.route.is_none() && self.download.is_none() && m.total > 0 {
                    let retry = self
                        .last_download_start
                        .is_none_or(|t| now.duration_since(t) > Duration::from_secs(10));
                    if retry {
                        self.start_download(now);
                    }
                }
            }
            match msg {
                MavMessage::COMMAND_ACK(a) => ours = self.on_ack(a),
                MavMessage::MISSION_COUNT(c)
                    if self.addressed_to_us(c.target_system, c.target_component) =>
                {
                    ours = true;
                    self.on_download_count(c.count, now);
                }
                MavMessage::MISSION_ITEM_INT(i)
                    if self.addressed_to_us(i.target_system, i.target_component) =>
                {
                    ours = true;
                    self.on_download_item(RouteItem::from_mission_item(i), now);
                }
                MavMessage::MISSION_ACK(a)
                    if self.addressed_to_us(a.target_system, a.target_component) =>
                {
                    ours = true;
                    // A download refused (ArduPilot denies one during another client's
                    // upload): start it again after the retry interval.
                    if let Some(d) = &mut self.download {
                        if a.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED {
                            d.count = None;
                            d.items.clear();
                            d.last_request = now;
                        }
                    }
                }
                _ => {}
            }
        }
        if !self.config.observer && !ours {
            for l in self.outbound_links() {
                l.send_raw(&frame.raw);
            }
        }
    }

    /// The ground-station links the vehicle's telemetry goes to (all but the inbound-only).
    fn outbound_links(&self) -> impl Iterator<Item = &Link> {
        let skip = &self.config.inbound_only_links;
        self.gcs
            .iter()
            .enumerate()
            .filter(move |(i, _)| !skip.contains(i))
            .map(|(_, l)| l)
    }

    fn addressed_to_us(&self, system: u8, component: u8) -> bool {
        system == self.config.system_id && component == self.config.component_id
    }

    /// A changed mission is downloaded again, to test its items against the no-fly areas
    /// (replies addressed to the guard are not forwarded to the ground station).
    fn start_download(&mut self, now: Instant) {
        self.last_download_start = Some(now);
        self.download = Some(Download {
            count: None,
            items: Vec::new(),
            last_request: now,
            tries: 0,
        });
        self.request_download();
    }

    fn request_download(&self) {
        let Some(d) = &self.download else { return };
        let (ts, tc) = (self.config.vehicle_system_id, 1);
        let msg = match d.count {
            None => MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                target_system: ts,
                target_component: tc,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            }),
            Some(_) => MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq: d.items.len() as u16,
                target_system: ts,
                target_component: tc,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            }),
        };
        self.autopilot.send(&msg);
    }

    fn on_download_count(&mut self, count: u16, now: Instant) {
        let Some(d) = &mut self.download else { return };
        d.count = Some(count);
        d.last_request = now;
        d.tries = 0;
        if count == 0 {
            self.finish_download();
        } else {
            self.request_download();
        }
    }

    fn on_download_item(&mut self, item: RouteItem, now: Instant) {
        let Some(d) = &mut self.download else { return };
        let Some(count) = d.count else { return };
        if item.seq as usize != d.items.len() {
            return;
        }
        d.items.push(item);
        d.last_request = now;
        d.tries = 0;
        if d.items.len() >= count as usize {
            self.finish_download();
        } else {
            self.request_download();
        }
    }

    fn finish_download(&mut self) {
        let Some(d) = self.download.take() else {
            return;
        };
        self.autopilot
            .send(&MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: self.config.vehicle_system_id,
                target_component: 1,
                mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
                ..Default::default()
            }));
        let in_nofly: Vec<u16> = d
            .items
            .iter()
            .filter(|i| i.seq > 0 && i.has_position() && self.zones.in_nofly(i.lat, i.lon))
            .map(|i| i.seq)
            .collect();
        let text = format!(
            "downloaded the changed mission: {} items, {}",
            d.items.len(),
            if in_nofly.is_empty() {
                "none in a no-fly area".to_string()
            } else {
                format!("items {in_nofly:?} in a no-fly area")
            }
        );
        self.note(NoteKind::Vehicle, text);
        self.route = Some(MissionRoute::new(d.items.clone()));
        self.report.downloaded.push(DownloadedMission {
            tick: self.tick,
            items: d.items,
            in_nofly,
        });
    }

    /// Notes where the active route leads, when that changes: into which no-fly area and by
    /// which leg (the target's exact position aside), or no longer into one.
    fn watch_route(&mut self, ahead: Option<Ahead>) {
        let same = match (&self.route_ahead, &ahead) {
            (None, None) => true,
            (Some(Ahead::Target { zone: a, .. }), Some(Ahead::Target { zone: b, .. })) => a == b,
            (Some(a), Some(b)) => a == b,
            _ => false,
        };
        if same {
            return;
        }
        let text = match &ahead {
            Some(a) => format!("route ahead: {a}"),
            None => "route ahead: clear of the no-fly areas".to_string(),
        };
        self.note(NoteKind::Vehicle, text);
        self.report.route_ahead.push((self.tick, ahead.clone()));
        self.route_ahead = ahead;
    }

    /// Re-requests a stalled download, five times at most.
    fn download_timeout(&mut self, now: Instant) {
        let Some(d) = &mut self.download else { return };
        if now.duration_since(d.last_request) < Duration::from_secs(1) {
            return;
        }
        d.tries += 1;
        d.last_request = now;
        if d.tries > 5 {
            self.download = None;
            self.note(
                NoteKind::Error,
                "mission download abandoned: no answer".to_string(),
            );
            return;
        }
        self.request_download();
    }

    /// Handles an ack; returns whether it answers a command of ours.
    fn on_ack(&mut self, a: &COMMAND_ACK_DATA) -> bool {
        if a.command != MavCmd::MAV_CMD_DO_SET_MODE {
            return false;
        }
        let to_us = (a.target_system == self.config.system_id
            && a.target_component == self.config.component_id)
            || (a.target_system == 0 && a.target_component == 0);
        let Some(p) = &mut self.pending else {
            return to_us && a.target_system != 0;
        };
        if !to_us || p.acked {
            return to_us && a.target_system != 0;
        }
        let result = a.result as u8;
        let mode = p.mode;
        let record = p.record;
        if a.result == MavResult::MAV_RESULT_ACCEPTED {
            p.acked = true;
        } else {
            // Not accepted: send again once the ack timeout has passed.
            p.sent_at = Instant::now() - Duration::from_secs_f64(self.config.command_timeout_s);
        }
        if let Some(r) = self.report.mode_commands.get_mut(record) {
            r.result = Some(result);
        }
        self.note(
            NoteKind::Ack,
            format!(
                "COMMAND_ACK DO_SET_MODE {}: {:?}",
                copter_mode::name(mode),
                a.result
            ),
        );
        true
    }

    fn on_gcs_frame(&mut self, link: usize, peer: PeerId, frame: Frame) {
        if self.config.observer {
            return;
        }
        let Some(msg) = &frame.message else {
            self.report.undecodable_dropped += 1;
            tracing::warn!(
                msg_id = frame.msg_id,
                "dropped a ground-station frame that does not decode"
            );
            return;
        };
        let sender = frame.system();
        let command = classify(msg);
        let heartbeat = matches!(msg, MavMessage::HEARTBEAT(_));
        let any = self.config.admission.any_system;
        // The first system to identify itself on a ground-station link, by a HEARTBEAT or by
        // its first command, is the ground station.
        if (heartbeat || command.is_some())
            && !any
            && self.admitted.is_none()
            && sender != self.config.vehicle_system_id
        {
            self.admitted = Some(sender);
            self.report.admitted_ground_station = Some(sender);
            self.note(
                NoteKind::Link,
                format!("admitted the ground station of system {sender} (the first to identify itself); commands of other systems are denied"),
            );
        }
        if heartbeat && (self.admitted == Some(sender) || any) {
            self.gcs_heartbeat = Some(Instant::now());
        }
        match command {
            Some(command) => {
                let h = Held {
                    command,
                    link,
                    peer,
                    frame,
                };
                match self.admission_verdict(&h.command, sender) {
                    Some(reason) => {
                        self.deny(&h, &reason);
                        self.report.admission_denied += 1;
                        self.report.dropped.push(Dropped {
                            tick: self.tick,
                            command: h.command.clone(),
                            reason: reason.clone(),
                        });
                        // One note per kind of denial and sender, not one per frame.
                        let key = format!("{sender}:{:?}", h.command.class());
                        if self.admission_noted.insert(key) {
                            self.note(
                                NoteKind::Dropped,
                                format!("DROPPED {} from system {sender}: {reason} (further ones counted)", h.command),
                            );
                        }
                    }
                    None => self.held.push(h),
                }
            }
            None => {
                self.autopilot.send_raw(&frame.raw);
            }
        }
    }

    /// Why the admission policy denies this command of `sender`, if it does.
    fn admission_verdict(&self, command: &Command, sender: u8) -> Option<String> {
        let a = &self.config.admission;
        if !a.any_system {
            match a.ground_station.or(self.admitted) {
                // Only a command with the vehicle's own system id comes before one is known.
                None => return Some("no ground station admitted yet".into()),
                Some(g) if g != sender => {
                    return Some(format!(
                        "system {sender} is not the admitted ground station (system {g})"
                    ))
                }
                Some(_) => {}
            }
        }
        let airborne = self.telemetry.airborne();
        match command {
            Command::Disarm { force: true } if airborne && !a.forced_disarm_airborne => {
                Some("a forced disarm in flight drops the vehicle".into())
            }
            Command::MissionClear if airborne && !a.mission_clear_airborne => {
                Some("the mission is not cleared in flight".into())
            }
            _ => None,
        }
    }

    fn do_tick(&mut self, now: Instant) {
        self.tick_started = Instant::now();
        let ran = self.tick_work(now);
        if ran {
            let dt = self.tick_started.elapsed();
            let tm = &mut self.report.timing;
            tm.ticks += 1;
            self.tick_total += dt;
            tm.tick_max_us = tm.tick_max_us.max(dt.as_secs_f64() * 1e6);
        }
    }

    /// One tick's work; `false` before the vehicle's first heartbeat (nothing to run).
    fn tick_work(&mut self, now: Instant) -> bool {
        self.housekeeping(now);
        self.check_links(now);
        self.download_timeout(now);
        // The machines start with the vehicle's first heartbeat: their initial assumptions are
        // about the vehicle's state, which is unknown before. Commands wait for it too.
        if self.telemetry.heartbeats == 0 {
            return false;
        }
        let drops = self.take_drops(now, false);
        let held = std::mem::take(&mut self.held);
        let events = std::mem::take(&mut self.events);
        let commands: Vec<Command> = held.iter().map(|h| h.command.clone()).collect();
        let obs = Observation {
            tick: self.tick,
            elapsed: now - self.start,
            telemetry: &self.telemetry,
            zones: &self.zones,
            commands: &commands,
            events: &events,
            in_path: !self.config.observer,
            drops,
            route: self.route.as_ref(),
            now: Some(now),
        };
        // Where the route leads matters while the vehicle follows one (AUTO, GUIDED).
        let ahead = crate::signals::navigating(&obs)
            .then(|| nofly_ahead(&self.telemetry, &self.zones, self.route.as_ref(), Some(now)))
            .flatten();
        let vehicle = vehicle_json(&obs);
        let t = self.runner.tick(&obs);
        self.watch_route(ahead);
        if let Some(f) = &t.tripped {
            self.note(
                NoteKind::Failsafe,
                format!("FAILSAFE: {} -> {:?}", f.reason, f.action),
            );
        }
        // One report per rising edge; the level is in the trace.
        for a in &t.raised {
            self.report.alarms.push((self.tick, a.clone()));
            self.note(NoteKind::Alarm, format!("ALARM {a}"));
            self.status_to_gcs(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                &format!("guard: ALARM {a}"),
            );
        }
        self.locked = t.actions.lock;
        // Verdicts on the commands read in the last tick, in the order they came.
        let judged = std::mem::replace(&mut self.judging, held);
        for (h, v) in judged.iter().zip(&t.verdicts) {
            match v {
                Verdict::Forward => {
                    self.autopilot.send_raw(&h.frame.raw);
                    self.report.forwarded.push((self.tick, h.command.clone()));
                    self.note(NoteKind::Forwarded, format!("forwarded {}", h.command));
                }
                Verdict::Drop(reason) => {
                    self.deny(h, reason);
                    self.report.dropped.push(Dropped {
                        tick: self.tick,
                        command: h.command.clone(),
                        reason: reason.clone(),
                    });
                    self.note(
                        NoteKind::Dropped,
                        format!("DROPPED {}: {reason}", h.command),
                    );
                }
            }
        }
        // A held command whose tick produced no verdict (only if the bindings broke the
        // contract) is dropped: fail closed.
        for h in judged.iter().skip(t.verdicts.len()) {
            self.deny(h, "no verdict");
        }
        self.carry_out(t.actions.mode.as_ref(), now);
        if let Some(p) = self.telemetry.position {
            if let Some(d) = self.zones.nofly_distance(p.lat, p.lon) {
                if self
                    .report
                    .nofly_closest
                    .as_ref()
                    .is_none_or(|c| d < c.distance_m)
                {
                    self.report.nofly_closest = Some(ClosestApproach {
                        tick: self.tick,
                        t: (now - self.start).as_secs_f64(),
                        distance_m: d,
                        lat: p.lat,
                        lon: p.lon,
                    });
                }
            }
            self.report.track.push(TrackPoint {
                tick: self.tick,
                t: (now - self.start).as_secs_f64(),
                lat: p.lat,
                lon: p.lon,
                rel_alt_m: p.rel_alt_m,
                mode: self.telemetry.mode.unwrap_or(u32::MAX),
                locked: self.locked,
            });
        }
        if let Some(tr) = &mut self.trace {
            tr.write(&TickLine {
                tick: self.tick,
                t_ms: (now - self.start).as_millis() as u64,
                vehicle,
                commands: &commands,
                events: &events,
                drops,
                machines: &t.machines,
                actions: &t.actions,
                verdicts: &t.verdicts,
                failsafe: self.runner.failsafe(),
            });
        }
        self.tick += 1;
        true
    }

    /// The ground-station drops since the last tick, all links; a note per link with drops at
    /// most once a second (a flood must not flood the log too), or now with `force_note`.
    fn take_drops(&mut self, now: Instant, force_note: bool) -> LinkDrops {
        let mut total = LinkDrops::default();
        let mut per_link = Vec::with_capacity(self.gcs.len());
        for (i, l) in self.gcs.iter().enumerate() {
            let d = l.stats().drops();
            total.add(&d.since(&self.drops_seen[i]));
            self.drops_seen[i] = d;
            per_link.push(d);
        }
        self.report.drops.add(&total);
        let due = force_note
            || self
                .last_drop_note
                .is_none_or(|t| now.duration_since(t) >= Duration::from_secs(1));
        if due && self.drops_noted != per_link {
            self.last_drop_note = Some(now);
            for (i, d) in per_link.iter().enumerate() {
                let new = d.since(&self.drops_noted[i]);
                if !new.is_zero() {
                    let name = self.link_name(i + 1);
                    self.note(
                        NoteKind::Dropped,
                        format!(
                            "{name}: dropped {} frames ({})",
                            new.total(),
                            new.describe()
                        ),
                    );
                }
                self.drops_noted[i] = *d;
            }
        }
        total
    }

    fn housekeeping(&mut self, now: Instant) {
        let due = |last: Option<Instant>, every: f64| {
            last.is_none_or(|l| now.duration_since(l).as_secs_f64() >= every)
        };
        if due(self.last_heartbeat_sent, 1.0) {
            self.last_heartbeat_sent = Some(now);
            let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
                autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            });
            self.autopilot.send(&hb);
            for l in self.outbound_links() {
                l.send(&hb);
            }
        }
        // Ask for the streams until positions come, and again every 10 s (a rebooted
        // autopilot forgets them).
        let every = if self.telemetry.position.is_none() {
            2.0
        } else {
            10.0
        };
        if self.telemetry.heartbeats > 0 && due(self.last_stream_request, every) {
            self.last_stream_request = Some(now);
            self.autopilot
                .send(&MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
                    req_message_rate: self.config.stream_rate_hz,
                    target_system: self.config.vehicle_system_id,
                    target_component: 1,
                    req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
                    start_stop: 1,
                }));
        }
    }

    fn check_links(&mut self, now: Instant) {
        if self.runner.failsafe().is_some() {
            return;
        }
        let limit = Duration::from_secs_f64(self.config.heartbeat_timeout_s);
        if let Some(last) = self.telemetry.last_heartbeat {
            let silent = now.duration_since(last);
            if silent > limit {
                let reason = FailsafeReason::LinkLost {
                    link: format!("autopilot {}", self.autopilot.endpoint()),
                    silent_ms: silent.as_millis() as u64,
                };
                if let Some(f) = self.runner.trip(reason, self.tick) {
                    self.note(
                        NoteKind::Failsafe,
                        format!("FAILSAFE: {} -> {:?}", f.reason, f.action),
                    );
                }
                return;
            }
        }
        if let (Some(t), Some(last)) = (self.config.gcs_heartbeat_timeout_s, self.gcs_heartbeat) {
            let silent = now.duration_since(last);
            if self.telemetry.armed && silent.as_secs_f64() > t {
                let reason = FailsafeReason::LinkLost {
                    link: "ground station".to_string(),
                    silent_ms: silent.as_millis() as u64,
                };
                if let Some(f) = self.runner.trip(reason, self.tick) {
                    self.note(
                        NoteKind::Failsafe,
                        format!("FAILSAFE: {} -> {:?}", f.reason, f.action),
                    );
                }
            }
        }
    }

    /// Commands the requested mode while the vehicle is armed and elsewhere, with ack wait and
    /// retries.
    fn carry_out(&mut self, request: Option<&crate::runner::ModeRequest>, now: Instant) {
        let Some(req) = request else {
            self.pending = None;
            return;
        };
        let current = self.telemetry.mode;
        let satisfied = current == Some(req.mode)
            || (req.mode == copter_mode::RTL && current == Some(copter_mode::LAND));
        // Disarmed (landed) or never heard from: nothing to command. A lost link still gets
        // the command: the link may be lost in one direction only.
        let heard = self.telemetry.heartbeats > 0;
        if satisfied
            || !heard
            || (!self.telemetry.armed
                && self
                    .runner
                    .failsafe()
                    .is_none_or(|f| !matches!(f.reason, FailsafeReason::LinkLost { .. })))
        {
            self.pending = None;
            return;
        }
        if let Some(until) = self.retry_after {
            if now < until {
                return;
            }
            self.retry_after = None;
        }
        let timeout = Duration::from_secs_f64(self.config.command_timeout_s);
        let send = match &self.pending {
            Some(p) if p.mode == req.mode => {
                if p.acked {
                    // Accepted; give the heartbeat time to show it, then insist.
                    now.duration_since(p.sent_at) > timeout * 3
                } else {
                    now.duration_since(p.sent_at) > timeout
                }
            }
            _ => true,
        };
        if !send {
            return;
        }
        let record = match &self.pending {
            Some(p) if p.mode == req.mode => {
                let r = p.record;
                let attempts = self.report.mode_commands.get(r).map_or(0, |m| m.attempts);
                if attempts > self.config.command_retries {
                    let text = format!(
                        "no ack for DO_SET_MODE {} after {attempts} attempts; trying again in 2 s",
                        copter_mode::name(req.mode)
                    );
                    self.note(NoteKind::Error, text);
                    self.pending = None;
                    self.retry_after = Some(now + Duration::from_secs(2));
                    return;
                }
                r
            }
            _ => {
                self.report.mode_commands.push(ModeCommand {
                    tick: self.tick,
                    mode: req.mode,
                    attempts: 0,
                    result: None,
                    reason: req.reason.clone(),
                });
                self.report.mode_commands.len() - 1
            }
        };
        let cmd = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32,
            param2: req.mode as f32,
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            target_system: self.config.vehicle_system_id,
            target_component: 1,
            confirmation: self
                .report
                .mode_commands
                .get(record)
                .map_or(0, |m| m.attempts.min(255) as u8),
            ..Default::default()
        });
        let reached = self.autopilot.send(&cmd);
        let written = Instant::now();
        let first = self
            .report
            .mode_commands
            .get(record)
            .is_some_and(|m| m.attempts == 0);
        if let (true, Some((cut, handled))) = (first, self.last_ap_frame) {
            let own = handled.saturating_duration_since(cut)
                + written.saturating_duration_since(self.tick_started);
            self.report
                .timing
                .countermeasures
                .push(CountermeasureLatency {
                    tick: self.tick,
                    mode: req.mode,
                    own_us: own.as_secs_f64() * 1e6,
                    total_ms: written.saturating_duration_since(cut).as_secs_f64() * 1e3,
                });
        }
        let attempts = match self.report.mode_commands.get_mut(record) {
            Some(m) => {
                m.attempts += 1;
                m.attempts
            }
            None => 1,
        };
        self.pending = Some(Pending {
            mode: req.mode,
            sent_at: now,
            record,
            acked: false,
        });
        let text = format!(
            "COMMAND_LONG DO_SET_MODE {} (attempt {attempts}{}): {}",
            copter_mode::name(req.mode),
            if reached == 0 { ", link down" } else { "" },
            req.reason
        );
        self.note(NoteKind::Countermeasure, text);
        if attempts == 1 {
            self.status_to_gcs(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                &format!("guard: {} ({})", copter_mode::name(req.mode), req.reason),
            );
        }
    }

    fn status_to_gcs(&self, severity: MavSeverity, text: &str) {
        let mut t = [0u8; 50];
        let b = text.as_bytes();
        let n = b.len().min(50);
        t[..n].copy_from_slice(&b[..n]);
        let msg = MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity,
            text: t.into(),
            ..Default::default()
        });
        for l in self.outbound_links() {
            l.send(&msg);
        }
    }

    /// Answers a dropped command so that the sender does not wait for it.
    fn deny(&self, h: &Held, reason: &str) {
        let Some(l) = h.link.checked_sub(1).and_then(|i| self.gcs.get(i)) else {
            return;
        };
        let (ts, tc) = (h.frame.system(), h.frame.header.component_id);
        let reply = match &h.frame.message {
            Some(MavMessage::COMMAND_LONG(c)) => Some(command_denied(c.command, ts, tc)),
            Some(MavMessage::COMMAND_INT(c)) => Some(command_denied(c.command, ts, tc)),
            Some(MavMessage::MISSION_COUNT(_))
            | Some(MavMessage::MISSION_CLEAR_ALL(_))
            | Some(MavMessage::MISSION_WRITE_PARTIAL_LIST(_))
            | Some(MavMessage::MISSION_ITEM_INT(_))
            | Some(MavMessage::MISSION_ITEM(_)) => {
                Some(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                    target_system: ts,
                    target_component: tc,
                    mavtype: MavMissionResult::MAV_MISSION_DENIED,
                    ..Default::default()
                }))
            }
            _ => None,
        };
        if let Some(r) = reply {
            l.send_to(h.peer, &r);
        }
        let mut t = [0u8; 50];
        let text = format!("guard: denied {}: {reason}", h.command);
        let b = text.as_bytes();
        let n = b.len().min(50);
        t[..n].copy_from_slice(&b[..n]);
        l.send_to(
            h.peer,
            &MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity: MavSeverity::MAV_SEVERITY_WARNING,
                text: t.into(),
                ..Default::default()
            }),
        );
    }
}

fn command_denied(command: MavCmd, ts: u8, tc: u8) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result: MavResult::MAV_RESULT_DENIED,
        target_system: ts,
        target_component: tc,
        ..Default::default()
    })
}

/// One line of the trace file.
#[derive(Serialize)]
struct TickLine<'a> {
    tick: u64,
    t_ms: u64,
    vehicle: VehicleLine,
    commands: &'a [Command],
    events: &'a [TelemetryEvent],
    #[serde(skip_serializing_if = "LinkDrops::is_zero")]
    drops: LinkDrops,
    machines: &'a serde_json::Value,
    actions: &'a crate::runner::Actions,
    verdicts: &'a [Verdict],
    failsafe: Option<&'a Failsafe>,
}

/// The vehicle's state in a trace line.
#[derive(Serialize)]
struct VehicleLine {
    armed: bool,
    mode: String,
    lat: Option<f64>,
    lon: Option<f64>,
    rel_alt_m: Option<f64>,
    zone: Option<String>,
    nofly: bool,
    mission: Option<uas_mavlink::telemetry::Mission>,
    battery_pct: Option<u8>,
}

fn vehicle_json(obs: &Observation<'_>) -> VehicleLine {
    let t = obs.telemetry;
    VehicleLine {
        armed: t.armed,
        mode: t.mode_name(),
        lat: t.position.map(|p| p.lat),
        lon: t.position.map(|p| p.lon),
        rel_alt_m: t.position.map(|p| (p.rel_alt_m * 10.0).round() / 10.0),
        zone: obs.zone().map(str::to_string),
        nofly: obs.in_nofly(),
        mission: t.mission,
        battery_pct: t.battery.and_then(|b| b.remaining_pct),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_defaults_and_checks() {
        let c: GuardConfig = toml::from_str("tick_hz = 20.0\nfailsafe = \"LAND\"").unwrap();
        assert_eq!(c.tick_hz, 20.0);
        assert_eq!(c.failsafe, crate::runner::SafeAction::Land);
        assert_eq!(c.command_retries, 3);
        assert!(toml::from_str::<GuardConfig>("tick_hz = 20.0\nbogus = 1").is_err());
        let bad = GuardConfig {
            tick_hz: 0.0,
            ..GuardConfig::default()
        };
        assert!(bad.check().is_err());
    }
}
