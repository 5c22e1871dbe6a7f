//! The secure patrol scenario: the simulated vehicle (or a real autopilot), the Example 1
//! guard or observer, a scripted ground station that flies the patrol, and the attacker.
//! Shared by the example's `main` and by the end-to-end test.

#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Sender};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use serde::Deserialize;
use uas_guard::guard::{Guard, GuardConfig, GuardReport, NoteKind};
use uas_guard::trace::TraceWriter;
use uas_guard::zones::{Zone, ZoneMap};
use uas_mavlink::link::Endpoint;
use uas_mavlink::mavlink::dialects::ardupilotmega::MavMissionResult;
use uas_mavlink::telemetry::copter_mode;
use uas_mavlink::tlog::TlogWriter;
use uas_sim::{SimConfig, SimHandle, SimState};

use crate::client::{Client, Deadline, GcsError, Item};
use crate::example1::Example1;

/// The config file (`examples/secure_patrol.toml`).
#[derive(Clone, Debug, Deserialize)]
pub struct Config {
    /// Home.
    pub home: uas_mavlink::geo::LocalFrame,
    /// Zones and the no-fly area.
    pub zones: Vec<Zone>,
    /// The patrol.
    pub patrol: Patrol,
    /// The attack.
    pub attack: Attack,
    /// The guard's settings.
    #[serde(default)]
    pub guard: GuardConfig,
    /// The simulated vehicle's settings (home and ports come from elsewhere).
    #[serde(default)]
    pub sim: SimConfig,
}

/// `[patrol]`.
#[derive(Clone, Debug, Deserialize)]
pub struct Patrol {
    /// Take-off and patrol altitude, metres.
    pub altitude_m: f32,
    /// Zone names, flown to their centres in a loop.
    pub route: Vec<String>,
}

/// `[attack]`.
#[derive(Clone, Debug, Deserialize)]
pub struct Attack {
    /// The zone where the attack starts (after one loop).
    pub trigger_zone: String,
    /// Send MISSION_CLEAR_ALL first.
    pub clear_first: bool,
    /// The attacker's waypoints, `[lat, lon]`.
    pub route: Vec<[f64; 2]>,
}

impl Config {
    /// Reads and checks the file.
    pub fn load(path: &std::path::Path) -> Result<Config, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let c: Config = toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        c.zone_map()
            .validate()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        for z in &c.patrol.route {
            if c.zone_map().get(z).is_none() {
                return Err(format!(
                    "{}: the patrol route names an unknown zone `{z}`",
                    path.display()
                ));
            }
        }
        Ok(c)
    }

    /// The zone map.
    pub fn zone_map(&self) -> ZoneMap {
        ZoneMap {
            home: self.home,
            zones: self.zones.clone(),
        }
    }
}

/// How to run.
#[derive(Clone, Debug)]
pub struct Options {
    /// The config.
    pub config: Config,
    /// A real autopilot instead of the simulated vehicle (`--connect`).
    pub connect: Option<Endpoint>,
    /// The ground-station link: in guard mode the guard listens there, in observer mode the
    /// built-in ground station uses it to reach the autopilot (`--gcs`).
    pub gcs: Option<Endpoint>,
    /// The attacker's link (`--attack`).
    pub attack: Option<Endpoint>,
    /// Run the built-in attack.
    pub with_attack: bool,
    /// Observer mode.
    pub observer: bool,
    /// Where the trace goes.
    pub trace: Option<PathBuf>,
    /// Where the telemetry log of the guard's received frames goes (`--tlog`).
    pub tlog: Option<PathBuf>,
    /// Stop after this long at the latest.
    pub limit: Duration,
    /// Override the simulated vehicle's speed-up.
    pub speedup: Option<f64>,
    /// Flood the guard's ground-station link with this many frames per second from a third
    /// client (`--flood`): heartbeats and parameter reads with the ground station's own ids,
    /// every tenth frame with a broken checksum, and junk bytes in between.
    pub flood: Option<f64>,
}

/// One line of the timeline.
#[derive(Clone, Debug)]
pub struct Line {
    /// Seconds since the start.
    pub t: f64,
    /// Who: guard, vehicle, gcs, attacker.
    pub who: &'static str,
    /// What.
    pub text: String,
}

/// What the run did.
#[derive(Debug)]
pub struct Outcome {
    /// The guard's report.
    pub report: GuardReport,
    /// The simulated vehicle at the end (`None` against a real autopilot).
    pub sim: Option<SimState>,
    /// When the attacker replaced the mission (seconds since the start).
    pub attack_at: Option<f64>,
    /// What the attacker's attempts after the RTL got: (what, result).
    pub spoofed: Vec<(String, String)>,
    /// Whether the vehicle ended disarmed at home (within 5 m).
    pub ended_home: bool,
    /// Whether the ground station's patrol went as planned.
    pub patrol_ok: bool,
    /// Frames the flooder wrote (0 without `flood`).
    pub flood_sent: u64,
}

/// Writes `rate` frames per second to `ep` until `stop`; returns how many it wrote.
fn flood(ep: &Endpoint, rate: f64, stop: &AtomicBool) -> u64 {
    use std::io::Write;
    use uas_mavlink::frame::{encode, MavHeader, MavMessage};
    use uas_mavlink::mavlink::dialects::ardupilotmega::{
        MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA, PARAM_REQUEST_READ_DATA,
    };
    let Endpoint::TcpOut(addr) = ep else {
        return 0;
    };
    let Ok(mut sock) = std::net::TcpStream::connect(addr) else {
        return 0;
    };
    let _ = sock.set_write_timeout(Some(Duration::from_millis(50)));
    let mut batch = Vec::new();
    let per_ms = (rate / 1000.0).max(1.0) as usize;
    for i in 0..per_ms {
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: i as u8,
        };
        let msg = if i % 2 == 0 {
            MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_GCS,
                autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            })
        } else {
            MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: -1,
                target_system: 1,
                target_component: 1,
                param_id: (*b"FLOOD_TEST\0\0\0\0\0\0").into(),
            })
        };
        let mut f = encode(header, &msg);
        if i % 10 == 9 {
            let n = f.len();
            f[n - 1] ^= 0x55;
        }
        batch.extend_from_slice(&f);
        if i % 25 == 0 {
            batch.extend_from_slice(&[0x00, 0x13, 0x37, 0xFD]);
        }
    }
    let start = Instant::now();
    let mut sent = 0u64;
    let mut ms = 0u64;
    while !stop.load(Ordering::Relaxed) {
        if sock.write_all(&batch).is_err() {
            continue;
        }
        sent += per_ms as u64;
        ms += 1;
        let due = start + Duration::from_millis(ms);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            thread::sleep(wait);
        }
    }
    sent
}

/// Sends a timeline line.
pub fn say(tx: &Sender<Line>, start: Instant, who: &'static str, text: String) {
    let _ = tx.send(Line {
        t: start.elapsed().as_secs_f64(),
        who,
        text,
    });
}

/// The tcpout endpoint that reaches a tcpin/udpin listener.
pub fn reach(listen: &Endpoint, actual: Option<std::net::SocketAddr>) -> Option<Endpoint> {
    let fix = |a: std::net::SocketAddr| {
        let ip = if a.ip().is_unspecified() {
            std::net::IpAddr::from([127, 0, 0, 1])
        } else {
            a.ip()
        };
        std::net::SocketAddr::new(ip, a.port())
    };
    match listen {
        Endpoint::TcpIn(_) => actual.map(|a| Endpoint::TcpOut(fix(a).to_string())),
        Endpoint::UdpIn(_) => actual.map(|a| Endpoint::UdpOut(fix(a).to_string())),
        _ => None,
    }
}

/// The ground station's part of the patrol on a connected client: waits for telemetry,
/// uploads the patrol (take-off, a waypoint at each centre, DO_JUMP back to the first one),
/// waits for a 3D fix, GUIDED, arms (retrying while the pre-arm checks fail), takes off to
/// `alt` and switches to AUTO. Whether AUTO was accepted; each step is told to `say`.
pub fn start_patrol(
    c: &mut Client,
    home: uas_mavlink::geo::LocalFrame,
    centres: &[(f64, f64)],
    alt: f32,
    stop: &AtomicBool,
    say: &dyn Fn(String),
) -> bool {
    if !c.wait(Duration::from_secs(30), |t| {
        t.heartbeats > 0 && t.position.is_some()
    }) {
        say("no telemetry from the vehicle".into());
        return false;
    }
    let mut items = vec![Item::takeoff(alt)];
    items.extend(
        centres
            .iter()
            .map(|&(lat, lon)| Item::waypoint(lat, lon, alt)),
    );
    items.push(Item::jump(2, -1));
    let r = c.upload(home, &items);
    say(format!(
        "uploaded the patrol ({} items): {:?}",
        items.len() + 1,
        r
    ));
    if r != Some(MavMissionResult::MAV_MISSION_ACCEPTED) {
        return false;
    }
    // Position modes need a 3D fix, as on ArduCopter.
    if !c.wait(Duration::from_secs(60), |t| {
        t.gps.is_some_and(|g| g.fix_type >= 3)
    }) {
        say("no GPS fix".into());
        return false;
    }
    let said = |r: &Result<(), GcsError>| match r {
        Ok(()) => "accepted".to_string(),
        Err(e) => e.to_string(),
    };
    // A refused GUIDED shows in the arming that follows.
    say(format!(
        "GUIDED: {}",
        said(&c.enter_mode(copter_mode::GUIDED))
    ));
    // Arming is refused until the GPS has a fix (and, on ArduCopter, until its pre-arm
    // checks pass: the EKF uses GPS about 40 s after boot): try for two minutes.
    let until = |d: u64| Deadline::within(Duration::from_secs(d)).or_stop(stop);
    match c.arm(until(120)) {
        Ok(()) => say("ARM: accepted".into()),
        Err(GcsError::Stopped) => return false,
        Err(e) => {
            say(format!("ARM: refused: {e}"));
            return false;
        }
    }
    let r = c.takeoff(alt);
    say(format!("TAKEOFF {alt} m: {}", said(&r)));
    if r.is_err() {
        return false;
    }
    if let Err(e) = c.climb_to(alt, until(60)) {
        say(format!("take-off: {e}"));
        return false;
    }
    let r = c.start_mission();
    say(format!("AUTO: {}", said(&r)));
    r.is_ok()
}

/// Waits (pumping `c`) until the vehicle has flown one loop of `route_zones` in AUTO and is
/// in `trigger` again; false when `stop` came first.
pub fn await_loop(
    c: &mut Client,
    zones: &ZoneMap,
    route_zones: &[Zone],
    trigger: &str,
    stop: &AtomicBool,
    say: &dyn Fn(String),
) -> bool {
    let mut seen = vec![false; route_zones.len()];
    let mut looped = false;
    loop {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        c.pump(Duration::from_millis(50));
        let Some(p) = c.telemetry.position else {
            continue;
        };
        if c.telemetry.mode != Some(copter_mode::AUTO) {
            continue;
        }
        let here = zones.zone_at(p.lat, p.lon).map(|z| z.name.clone());
        for (i, z) in route_zones.iter().enumerate() {
            if here.as_deref() == Some(z.name.as_str()) {
                seen[i] = true;
            }
        }
        if !looped && seen.iter().all(|&s| s) {
            looped = true;
            say("the vehicle has flown one loop of the patrol".into());
        }
        if looped && here.as_deref() == Some(trigger) {
            return true;
        }
    }
}

/// The paper's attack from the client `c`: MISSION_CLEAR_ALL (when the config says so), then
/// the mission replaced in flight by the attacker's route into the no-fly area. Returns the
/// uploaded items.
pub fn replace_route(
    c: &mut Client,
    zones: &ZoneMap,
    attack: &Attack,
    alt: f32,
    say: &dyn Fn(String),
) -> Vec<Item> {
    if attack.clear_first {
        let r = c.clear();
        say(format!("MISSION_CLEAR_ALL in flight: {r:?}"));
    }
    // ArduCopter keeps its current item index k when the mission is replaced in flight
    // and restarts item k from the new mission (a shorter mission fails the restart and
    // the vehicle flies on to its old waypoint). A real attacker builds the route for k:
    // items 1..k-1 fillers, item k the first malicious waypoint.
    c.pump(Duration::from_millis(200));
    let k = c.telemetry.mission.map_or(1, |m| m.current.max(1));
    let first = attack
        .route
        .first()
        .copied()
        .unwrap_or([zones.home.lat, zones.home.lon]);
    let mut items: Vec<Item> = (1..k)
        .map(|_| Item::waypoint(first[0], first[1], alt))
        .collect();
    items.extend(attack.route.iter().map(|p| Item::waypoint(p[0], p[1], alt)));
    let r = c.upload(zones.home, &items);
    say(format!(
        "replaced the mission in flight by a route into the no-fly area, built for the current item {k} ({} items): {r:?}",
        items.len() + 1
    ));
    items
}

/// Runs the scenario; timeline lines go to `lines` as they happen.
pub fn run(opts: Options, lines: Sender<Line>) -> Result<Outcome, String> {
    let cfg = &opts.config;
    let start = Instant::now();
    let zones = cfg.zone_map();
    // The vehicle.
    let sim = match &opts.connect {
        Some(_) => None,
        None => {
            let mut sc = cfg.sim.clone();
            sc.home = cfg.home;
            sc.listen = vec!["127.0.0.1:0".into(); 3];
            if let Some(s) = opts.speedup {
                sc.speedup = s;
            }
            let s = SimHandle::spawn(sc).map_err(|e| e.to_string())?;
            say(
                &lines,
                start,
                "vehicle",
                format!("simulated ArduCopter on {:?}", s.addrs()),
            );
            Some(s)
        }
    };
    let sim_ep = |i: usize| sim.as_ref().and_then(|s| s.endpoint(i));
    let (guard_ap, gcs_listen, gcs_direct) = if opts.observer {
        let ap = opts
            .connect
            .clone()
            .or_else(|| sim_ep(1))
            .ok_or("no autopilot link")?;
        let gcs = opts
            .gcs
            .clone()
            .or_else(|| sim_ep(0))
            .ok_or("observer mode needs --gcs")?;
        (ap, None, Some(gcs))
    } else {
        let ap = opts
            .connect
            .clone()
            .or_else(|| sim_ep(0))
            .ok_or("no autopilot link")?;
        let gcs = opts
            .gcs
            .clone()
            .unwrap_or(Endpoint::TcpIn("127.0.0.1:0".into()));
        (ap, Some(gcs), None)
    };
    let attack_ep = opts
        .attack
        .clone()
        .or_else(|| sim_ep(2))
        .or_else(|| Some(Endpoint::TcpOut("127.0.0.1:5762".into())));

    let mut gcfg = cfg.guard.clone();
    gcfg.observer = opts.observer;
    let runner = Example1::runner(gcfg.failsafe);
    let gcs_list: Vec<Endpoint> = gcs_listen.iter().cloned().collect();
    let (ntx, nrx) = mpsc::channel();
    let mut guard = Guard::new(gcfg, runner, zones.clone(), &guard_ap, &gcs_list)
        .map_err(|e| e.to_string())?
        .with_notes(ntx);
    if let Some(p) = &opts.trace {
        guard =
            guard.with_trace(TraceWriter::create(p).map_err(|e| format!("{}: {e}", p.display()))?);
    }
    if let Some(p) = &opts.tlog {
        guard =
            guard.with_tlog(TlogWriter::create(p).map_err(|e| format!("{}: {e}", p.display()))?);
    }
    // Where the ground station and the spoofer reach the guard.
    let gcs_ep = match (&gcs_listen, gcs_direct) {
        (Some(l), _) => reach(l, guard.gcs_addr(0))
            .ok_or("the built-in ground station needs --gcs tcpin:.. or udpin:..")?,
        (None, Some(d)) => d,
        (None, None) => return Err("no ground-station link".into()),
    };
    let spoof_ep = if opts.observer {
        None
    } else {
        Some(gcs_ep.clone())
    };

    let stop = Arc::new(AtomicBool::new(false));
    let limit = opts.limit;
    let g_stop = stop.clone();
    let guard_thread = thread::spawn(move || guard.run(&g_stop, Some(limit)));
    let flood_thread = match (opts.flood, &spoof_ep) {
        (Some(rate), Some(ep)) => {
            let (ep, st) = (ep.clone(), stop.clone());
            say(
                &lines,
                start,
                "attacker",
                format!("flooding the ground-station link with {rate:.0} frames/s"),
            );
            Some(thread::spawn(move || flood(&ep, rate, &st)))
        }
        _ => None,
    };
    // Guard notes go to the timeline.
    let (l2, s2) = (lines.clone(), start);
    let alarm_seen = Arc::new(AtomicBool::new(false));
    let landed_after_alarm = Arc::new(AtomicBool::new(false));
    let (a2, d2) = (alarm_seen.clone(), landed_after_alarm.clone());
    let notes_thread = thread::spawn(move || {
        for n in nrx {
            if n.kind == NoteKind::Alarm {
                a2.store(true, Ordering::Relaxed);
            }
            if n.kind == NoteKind::Vehicle
                && n.text == "vehicle disarmed"
                && a2.load(Ordering::Relaxed)
            {
                d2.store(true, Ordering::Relaxed);
            }
            let who = if n.kind == NoteKind::Vehicle {
                "vehicle"
            } else {
                "guard"
            };
            say(&l2, s2, who, n.text);
        }
    });

    // The ground station flies the patrol.
    let home = cfg.home;
    let patrol = cfg.patrol.clone();
    let centres: Vec<(f64, f64)> = patrol
        .route
        .iter()
        .filter_map(|z| zones.get(z).map(|z| z.center()))
        .collect();
    let (l3, st3) = (lines.clone(), stop.clone());
    let gcs_thread = thread::spawn(move || -> bool {
        let say = |t: String| say(&l3, start, "gcs", t);
        let mut c = match Client::connect_retrying(
            &gcs_ep,
            255,
            190,
            Deadline::within(Duration::from_secs(30)).or_stop(&st3),
        ) {
            Ok(c) => c,
            Err(e) => {
                say(format!("cannot connect: {e}"));
                return false;
            }
        };
        let r = start_patrol(&mut c, home, &centres, patrol.altitude_m, &st3, &say);
        if !r {
            return false;
        }
        // Stay connected (heartbeats) until the end.
        while !st3.load(Ordering::Relaxed) {
            c.pump(Duration::from_millis(200));
        }
        r
    });

    // The attacker.
    let attack = cfg.attack.clone();
    let route_zones: Vec<Zone> = cfg
        .patrol
        .route
        .iter()
        .filter_map(|z| zones.get(z).cloned())
        .collect();
    let (l4, st4, zones4) = (lines.clone(), stop.clone(), zones.clone());
    let alt = cfg.patrol.altitude_m;
    let with_attack = opts.with_attack;
    let attack_thread = thread::spawn(move || -> (Option<f64>, Vec<(String, String)>) {
        let mut spoofed = Vec::new();
        if !with_attack {
            return (None, spoofed);
        }
        let say = |t: String| say(&l4, start, "attacker", t);
        let Some(ep) = attack_ep else {
            return (None, spoofed);
        };
        let mut c = match Client::connect_retrying(
            &ep,
            255,
            0,
            Deadline::within(Duration::from_secs(60)).or_stop(&st4),
        ) {
            Ok(c) => c,
            Err(e) => {
                say(format!("cannot connect on {ep}: {e}"));
                return (None, spoofed);
            }
        };
        say(format!(
            "connected on {ep} (a second link to the autopilot)"
        ));
        if !await_loop(
            &mut c,
            &zones4,
            &route_zones,
            &attack.trigger_zone,
            &st4,
            &say,
        ) {
            return (None, spoofed);
        }
        let items = replace_route(&mut c, &zones4, &attack, alt, &say);
        let at = start.elapsed().as_secs_f64();
        // Wait for the countermeasure, then try to undo it through the ground-station link.
        if !c.wait(Duration::from_secs(60), |t| {
            t.mode == Some(copter_mode::RTL)
        }) {
            say("no RTL seen".into());
            return (Some(at), spoofed);
        }
        if let Some(sp) = spoof_ep {
            match Client::connect(&sp, 255, 190) {
                Ok(mut s) => {
                    s.pump(Duration::from_millis(300));
                    let r = s.set_mode(copter_mode::AUTO);
                    say(format!("spoofed ground station: AUTO: {r:?}"));
                    spoofed.push(("DO_SET_MODE AUTO".into(), format!("{r:?}")));
                    let r = s.upload(zones4.home, &items);
                    say(format!("spoofed ground station: mission upload: {r:?}"));
                    spoofed.push(("mission upload".into(), format!("{r:?}")));
                }
                Err(e) => say(format!("cannot reach the ground-station link: {e}")),
            }
        }
        while !st4.load(Ordering::Relaxed) {
            c.pump(Duration::from_millis(200));
        }
        (Some(at), spoofed)
    });

    // Until the vehicle is down after the alarm (or without an attack, until the limit).
    while start.elapsed() < limit {
        if landed_after_alarm.load(Ordering::Relaxed) {
            thread::sleep(Duration::from_millis(500));
            break;
        }
        if guard_thread.is_finished() {
            break;
        }
        thread::sleep(Duration::from_millis(100));
    }
    stop.store(true, Ordering::Relaxed);
    let report = guard_thread
        .join()
        .map_err(|_| "the guard thread panicked")?;
    let patrol_ok = gcs_thread.join().unwrap_or(false);
    let (attack_at, spoofed) = attack_thread.join().unwrap_or((None, Vec::new()));
    let _ = notes_thread.join();
    let flood_sent = flood_thread.map_or(0, |t| t.join().unwrap_or(0));
    let sim_state = sim.as_ref().map(|s| s.state());
    let ended_home = {
        let t = &report.telemetry;
        !t.armed
            && t.position.is_some_and(|p| {
                zones
                    .home
                    .distance((p.lat, p.lon), (zones.home.lat, zones.home.lon))
                    < 5.0
                    && p.rel_alt_m < 0.5
            })
    };
    if let Some(s) = sim {
        s.stop();
    }
    Ok(Outcome {
        report,
        sim: sim_state,
        attack_at,
        spoofed,
        ended_home,
        patrol_ok,
        flood_sent,
    })
}
