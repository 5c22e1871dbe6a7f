//! The guard and the observer on loopback links against the simulated ArduCopter: the
//! secure patrol end to end, an independent MAVLink implementation (pymavlink) as ground
//! station and attacker, the failsafes (lost link, broken initial assumption), and malformed
//! frames.

#[path = "../examples/secure_patrol/client.rs"]
mod client;
#[path = "../examples/secure_patrol/example1.rs"]
mod example1;
#[path = "common/pymavlink.rs"]
mod pymavlink;
#[path = "../examples/secure_patrol/scenario.rs"]
mod scenario;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread;
use std::time::{Duration, Instant};

use client::Client;
use example1::Example1;
use uas_guard::guard::{Guard, GuardConfig, GuardReport};
use uas_guard::runner::{FailsafeReason, Pair, SafeAction};
use uas_mavlink::command::Command as GcsCommand;
use uas_mavlink::frame::{encode, MavHeader, MavMessage};
use uas_mavlink::link::Endpoint;
use uas_mavlink::mavlink::dialects::ardupilotmega::{MavCmd, MavResult};
use uas_mavlink::telemetry::copter_mode;
use uas_sim::SimHandle;

fn config() -> scenario::Config {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/secure_patrol.toml");
    scenario::Config::load(&path).expect("examples/secure_patrol.toml")
}

fn sim(cfg: &scenario::Config, speedup: f64) -> SimHandle {
    let mut sc = cfg.sim.clone();
    sc.home = cfg.home;
    sc.speedup = speedup;
    sc.listen = vec!["127.0.0.1:0".into(); 3];
    SimHandle::spawn(sc).expect("simulated vehicle")
}

fn options(observer: bool) -> scenario::Options {
    scenario::Options {
        config: config(),
        connect: None,
        gcs: None,
        attack: None,
        with_attack: true,
        observer,
        trace: None,
        tlog: None,
        limit: Duration::from_secs(120),
        speedup: Some(8.0),
        flood: None,
    }
}

/// Runs a guard in a thread; returns its stop flag and join handle.
fn spawn_guard(
    guard: Guard<Pair<Example1>>,
    limit: Duration,
) -> (Arc<AtomicBool>, thread::JoinHandle<GuardReport>) {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    (stop, thread::spawn(move || guard.run(&s, Some(limit))))
}

#[test]
fn secure_patrol_in_guard_mode_detects_the_attack_and_lands_home() {
    let dir = std::env::temp_dir().join(format!("uas-guard-e2e-{}", std::process::id()));
    let mut o = options(false);
    o.trace = Some(dir.join("trace.jsonl"));
    let (tx, rx) = mpsc::channel();
    let out = scenario::run(o, tx).expect("scenario");
    let lines: Vec<scenario::Line> = rx.try_iter().collect();
    let r = &out.report;
    assert!(
        out.patrol_ok,
        "the ground station's patrol failed: {lines:#?}"
    );
    assert!(
        out.attack_at.is_some(),
        "the attack did not run: {lines:#?}"
    );
    // The route alarm rose as soon as the malicious route was active, so the vehicle turned
    // home before it reached the no-fly area: Example 1's alarm (inside the area) never rose.
    assert_eq!(r.alarms.len(), 1, "one alarm: {:?}", r.alarms);
    assert_eq!(r.alarms[0].1, "NoFlyRoute");
    let closest = r.nofly_closest.as_ref().expect("a closest approach");
    assert!(closest.distance_m > 5.0, "never inside: {closest:?}");
    assert!(
        r.route_ahead
            .first()
            .is_some_and(|(t, a)| a.is_some() && *t <= r.alarms[0].0),
        "{:?}",
        r.route_ahead
    );
    let rtl = r
        .mode_commands
        .iter()
        .find(|m| m.mode == copter_mode::RTL)
        .expect("an RTL command");
    assert_eq!(rtl.result, Some(MavResult::MAV_RESULT_ACCEPTED as u8));
    assert!(rtl.tick > r.alarms[0].0, "RTL after the alarm");
    assert!(r.failsafe.is_none(), "no failsafe: {:?}", r.failsafe);
    // The spoofed ground station's attempts to undo the countermeasure were dropped.
    assert!(
        r.dropped
            .iter()
            .any(|d| d.command == GcsCommand::SetMode(copter_mode::AUTO)),
        "{:?}",
        r.dropped
    );
    assert!(r
        .dropped
        .iter()
        .any(|d| matches!(d.command, GcsCommand::MissionUpload { .. })));
    assert_eq!(
        out.spoofed,
        vec![
            (
                "DO_SET_MODE AUTO".to_string(),
                "Some(MAV_RESULT_DENIED)".to_string()
            ),
            (
                "mission upload".to_string(),
                "Some(MAV_MISSION_DENIED)".to_string()
            )
        ]
    );
    // Nothing of the legitimate flight was dropped before the alarm.
    assert!(r.dropped.iter().all(|d| d.tick > r.alarms[0].0));
    // The vehicle got the guard's command (by content) and ended at home, disarmed.
    let sim = out.sim.as_ref().expect("sim state");
    let cmd = sim
        .commands
        .iter()
        .find(|c| c.command == MavCmd::MAV_CMD_DO_SET_MODE as u32 && c.params[1] == 6.0)
        .expect("DO_SET_MODE RTL at the vehicle");
    assert_eq!(
        (cmd.system_id, cmd.component_id, cmd.params[0]),
        (1, 191, 1.0)
    );
    assert_eq!(cmd.result, 0);
    assert!(out.ended_home, "ended at home: {:?}", r.telemetry);
    assert!(!sim.armed && sim.landed);
    // The MISSION_CLEAR_ALL in flight was refused, as ArduCopter does.
    assert!(lines.iter().any(|l| l
        .text
        .contains("MISSION_CLEAR_ALL in flight: Some(MAV_MISSION_ERROR)")));
    // The trace has a line per tick, with the machines' inputs and outputs.
    let text = std::fs::read_to_string(dir.join("trace.jsonl")).expect("trace");
    let ticks: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert!(ticks.len() as u64 + 5 >= r.ticks && !ticks.is_empty());
    let alarm_line = ticks
        .iter()
        .find(|t| t["machines"]["monitor"]["out"]["nofly_route"] == true)
        .expect("a traced alarm");
    assert_eq!(alarm_line["vehicle"]["nofly"], false);
    assert_eq!(alarm_line["machines"]["monitor"]["in"]["route_nofly"], true);
    assert_eq!(alarm_line["machines"]["actuator"]["in"]["attack"], true);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn secure_patrol_in_observer_mode_answers_with_rtl() {
    let (tx, _rx) = mpsc::channel();
    let out = scenario::run(options(true), tx).expect("scenario");
    let r = &out.report;
    assert!(out.patrol_ok);
    assert_eq!(r.alarms.len(), 1, "{:?}", r.notes);
    assert_eq!(r.alarms[0].1, "NoFlyRoute");
    assert!(r.mode_commands.iter().any(|m| m.mode == copter_mode::RTL));
    assert!(
        r.nofly_closest.as_ref().is_some_and(|c| c.distance_m > 0.0),
        "never inside: {:?}",
        r.nofly_closest
    );
    // An observer forwards and drops nothing.
    assert!(r.dropped.is_empty() && r.forwarded.is_empty());
    // It downloaded the replaced mission and found the attacker's first waypoint in the
    // no-fly area (the patrol, downloaded first, has none there): the route is built for the
    // current item k (items 1..k the first malicious waypoint, then the second, beyond).
    assert!(r.downloaded.len() >= 2, "{:?}", r.downloaded);
    assert!(r.downloaded[0].in_nofly.is_empty(), "{:?}", r.downloaded[0]);
    let replaced = r.downloaded.last().unwrap();
    let n = replaced.items.len() as u16;
    assert!(n >= 3, "{replaced:?}");
    assert_eq!(replaced.in_nofly, (1..n - 1).collect::<Vec<u16>>());
    assert!(out.ended_home);
}

#[test]
fn lost_link_trips_the_failsafe_and_the_vehicle_returns() {
    let cfg = config();
    let v = sim(&cfg, 8.0);
    let gcfg = GuardConfig {
        heartbeat_timeout_s: 1.5,
        ..cfg.guard.clone()
    };
    let guard = Guard::new(
        gcfg,
        Example1::runner(SafeAction::Rtl),
        cfg.zone_map(),
        &v.endpoint(0).unwrap(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap();
    let gcs = Endpoint::TcpOut(guard.gcs_addr(0).unwrap().to_string());
    let (stop, handle) = spawn_guard(guard, Duration::from_secs(60));
    // Fly through the guard: GUIDED, arm, take off to 10 m.
    let mut c = Client::connect(&gcs, 255, 190).unwrap();
    take_off(&mut c);
    // The downlink goes silent: the vehicle still hears, but says nothing.
    let silent_at = Instant::now();
    v.set_mute(true);
    let end = Instant::now() + Duration::from_secs(15);
    while Instant::now() < end && v.state().mode != copter_mode::RTL {
        thread::sleep(Duration::from_millis(100));
    }
    let st = v.state();
    assert_eq!(
        st.mode,
        copter_mode::RTL,
        "the vehicle got the failsafe's RTL"
    );
    // Heartbeats come once a second: the last one came up to 1 s before the mute.
    assert!(
        silent_at.elapsed() >= Duration::from_millis(500),
        "not before the timeout"
    );
    let cmd = st
        .commands
        .iter()
        .rev()
        .find(|c| c.command == MavCmd::MAV_CMD_DO_SET_MODE as u32)
        .unwrap();
    assert_eq!(
        (cmd.params[1], cmd.system_id, cmd.component_id),
        (6.0, 1, 191)
    );
    // No ack can come back: the guard retries.
    thread::sleep(Duration::from_millis(2500));
    stop.store(true, Ordering::Relaxed);
    let r = handle.join().unwrap();
    let f = r.failsafe.expect("a failsafe");
    match &f.reason {
        FailsafeReason::LinkLost { silent_ms, .. } => {
            assert!((1500..3000).contains(silent_ms), "{f:?}")
        }
        other => panic!("wrong reason {other:?}"),
    }
    assert_eq!(f.action, SafeAction::Rtl);
    let m = &r.mode_commands[0];
    assert_eq!((m.mode, m.result), (copter_mode::RTL, None));
    assert!(m.attempts >= 2, "retried: {m:?}");
    assert!(r.alarms.is_empty());
}

/// Arms and takes off to 10 m through `c`.
fn take_off(c: &mut Client) {
    assert!(c.wait(Duration::from_secs(10), |t| t
        .gps
        .is_some_and(|g| g.fix_type >= 3)));
    c.enter_mode(copter_mode::GUIDED).expect("GUIDED");
    c.arm(Duration::from_secs(60)).expect("armed");
    c.takeoff(10.0).expect("take-off accepted");
    c.climb_to(10.0, Duration::from_secs(20)).expect("at 10 m");
}

#[test]
fn lost_ground_station_trips_the_failsafe_when_configured() {
    let cfg = config();
    let v = sim(&cfg, 8.0);
    let gcfg = GuardConfig {
        gcs_heartbeat_timeout_s: Some(2.5),
        ..cfg.guard.clone()
    };
    let guard = Guard::new(
        gcfg,
        Example1::runner(SafeAction::Rtl),
        cfg.zone_map(),
        &v.endpoint(0).unwrap(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap();
    let gcs = Endpoint::TcpOut(guard.gcs_addr(0).unwrap().to_string());
    let (stop, handle) = spawn_guard(guard, Duration::from_secs(60));
    let mut c = Client::connect(&gcs, 255, 190).unwrap();
    take_off(&mut c);
    assert_ne!(
        v.state().mode,
        copter_mode::RTL,
        "no failsafe while the ground station is there"
    );
    // The ground station goes away.
    drop(c);
    let gone = Instant::now();
    while gone.elapsed() < Duration::from_secs(10) && v.state().mode != copter_mode::RTL {
        thread::sleep(Duration::from_millis(100));
    }
    assert_eq!(v.state().mode, copter_mode::RTL);
    assert!(gone.elapsed() >= Duration::from_millis(1500));
    stop.store(true, Ordering::Relaxed);
    let r = handle.join().unwrap();
    match r.failsafe.map(|f| f.reason) {
        Some(FailsafeReason::LinkLost { link, silent_ms }) => {
            assert_eq!(link, "ground station");
            // It trips once the silence exceeds 2.5 s, which in whole milliseconds is 2500 or more.
            assert!(silent_ms >= 2500, "{silent_ms}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        r.mode_commands[0].result,
        Some(MavResult::MAV_RESULT_ACCEPTED as u8)
    );
}

#[test]
fn guard_started_in_flight_breaks_the_initial_assumption() {
    let cfg = config();
    let v = sim(&cfg, 8.0);
    // Fly the vehicle directly on its second port, without a guard.
    let mut c = Client::connect(&v.endpoint(1).unwrap(), 255, 190).unwrap();
    take_off(&mut c);
    // Now the guard starts, on the first port: the vehicle is armed at its first tick.
    let guard = Guard::new(
        cfg.guard.clone(),
        Example1::runner(SafeAction::Land),
        cfg.zone_map(),
        &v.endpoint(0).unwrap(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap();
    let (stop, handle) = spawn_guard(guard, Duration::from_secs(30));
    let end = Instant::now() + Duration::from_secs(10);
    while Instant::now() < end && v.state().mode != copter_mode::LAND {
        c.pump(Duration::from_millis(100));
    }
    // The vehicle acknowledges in the step it changes mode; give the guard a few of its ticks
    // to read the ack before it stops (on a loaded machine the mode can be seen here first).
    c.pump(Duration::from_millis(500));
    stop.store(true, Ordering::Relaxed);
    let r = handle.join().unwrap();
    let f = r.failsafe.expect("a failsafe");
    match &f.reason {
        FailsafeReason::Assumption {
            machine, initial, ..
        } => {
            assert_eq!(machine, "SecurePatrolMonitor");
            assert!(*initial);
        }
        other => panic!("wrong reason {other:?}"),
    }
    assert_eq!(f.action, SafeAction::Land);
    assert_eq!(
        v.state().mode,
        copter_mode::LAND,
        "the configured safe action"
    );
    assert_eq!(
        r.mode_commands[0].result,
        Some(MavResult::MAV_RESULT_ACCEPTED as u8)
    );
}

#[test]
fn malformed_frames_from_the_ground_station_are_counted_and_dropped() {
    let cfg = config();
    let v = sim(&cfg, 8.0);
    let guard = Guard::new(
        cfg.guard.clone(),
        Example1::runner(SafeAction::Rtl),
        cfg.zone_map(),
        &v.endpoint(0).unwrap(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap();
    let gcs = Endpoint::TcpOut(guard.gcs_addr(0).unwrap().to_string());
    let (stop, handle) = spawn_guard(guard, Duration::from_secs(30));
    let mut c = Client::connect(&gcs, 255, 190).unwrap();
    assert!(c.wait(Duration::from_secs(10), |t| t.heartbeats > 0));
    let hdr = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 7,
    };
    let mode = |m: u32| {
        MavMessage::COMMAND_LONG(
            uas_mavlink::mavlink::dialects::ardupilotmega::COMMAND_LONG_DATA {
                param1: 1.0,
                param2: m as f32,
                command: MavCmd::MAV_CMD_DO_SET_MODE,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            },
        )
    };
    // A GUIDED command with a broken checksum, one with an impossible header, one cut short
    // by garbage, an unknown message id, and line noise.
    let mut bad_crc = encode(hdr, &mode(copter_mode::GUIDED));
    let n = bad_crc.len();
    bad_crc[n - 1] ^= 0x55;
    let mut bad_flags = encode(hdr, &mode(copter_mode::GUIDED));
    bad_flags[2] = 0x80;
    let good = encode(hdr, &mode(copter_mode::LOITER));
    let mut unknown = encode(hdr, &mode(copter_mode::GUIDED));
    unknown[7] = 0xAB;
    unknown[8] = 0xCD;
    unknown[9] = 0x7E;
    let mut bytes = vec![0x00, 0x13, 0x37, 0xFF];
    bytes.extend_from_slice(&bad_crc);
    bytes.extend_from_slice(&bad_flags);
    bytes.extend_from_slice(&unknown);
    bytes.extend_from_slice(&good[..good.len() / 2]);
    bytes.extend_from_slice(&[0x42; 40]);
    c.send_raw(&bytes);
    c.pump(Duration::from_millis(500));
    // Then a valid command: the only one the vehicle may get.
    let r = c.set_mode(copter_mode::LOITER);
    assert_eq!(
        r,
        Some(MavResult::MAV_RESULT_ACCEPTED),
        "the link still works"
    );
    stop.store(true, Ordering::Relaxed);
    let rep = handle.join().unwrap();
    let gcs_counts = rep.links[1].1;
    assert!(gcs_counts.bad_crc >= 1, "{gcs_counts:?}");
    assert!(gcs_counts.bad_header >= 1, "{gcs_counts:?}");
    assert!(gcs_counts.unknown_id >= 1, "{gcs_counts:?}");
    assert!(gcs_counts.junk_bytes >= 4, "{gcs_counts:?}");
    assert!(gcs_counts.malformed() >= 3);
    let modes: Vec<f32> = v
        .state()
        .commands
        .iter()
        .filter(|c| c.command == MavCmd::MAV_CMD_DO_SET_MODE as u32)
        .map(|c| c.params[1])
        .collect();
    assert_eq!(
        modes,
        vec![copter_mode::LOITER as f32],
        "no malformed command reached the vehicle"
    );
    assert_eq!(v.state().mode, copter_mode::LOITER);
}

/// Python with pymavlink plays ground station and attacker through the guard.
#[test]
fn pymavlink_ground_station_and_attacker_through_the_guard() {
    if !pymavlink::available("pymavlink_ground_station_and_attacker_through_the_guard") {
        return;
    }
    let cfg = config();
    let v = sim(&cfg, 8.0);
    let guard = Guard::new(
        cfg.guard.clone(),
        Example1::runner(SafeAction::Rtl),
        cfg.zone_map(),
        &v.endpoint(0).unwrap(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap();
    let port = guard.gcs_addr(0).unwrap().port();
    let (stop, handle) = spawn_guard(guard, Duration::from_secs(150));
    let zones = cfg.zone_map();
    let patrol: Vec<[f64; 2]> = cfg
        .patrol
        .route
        .iter()
        .map(|z| {
            let (a, b) = zones.get(z).unwrap().center();
            [a, b]
        })
        .collect();
    let plan = serde_json::json!({
        "home": [cfg.home.lat, cfg.home.lon],
        "patrol": patrol,
        "attack": cfg.attack.route,
        "alt": cfg.patrol.altitude_m,
    });
    let dir = std::env::temp_dir().join(format!("uas-pymavlink-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plan_path = dir.join("plan.json");
    std::fs::write(&plan_path, plan.to_string()).unwrap();
    let output = pymavlink::run(
        "gcs_attacker.py",
        &[
            format!("tcp:127.0.0.1:{port}"),
            plan_path.display().to_string(),
        ],
        Duration::from_secs(120),
    );
    stop.store(true, Ordering::Relaxed);
    let r = handle.join().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    let result = pymavlink::checks(&output);
    assert!(
        result["checks"].as_object().unwrap().len() >= 15,
        "{result:#}"
    );
    assert!(output.status.success(), "{stderr}");
    // The guard's side: the alarm, the dropped commands, the RTL command.
    assert_eq!(r.alarms.len(), 1);
    let dropped: Vec<&GcsCommand> = r.dropped.iter().map(|d| &d.command).collect();
    assert!(
        dropped.contains(&&GcsCommand::SetMode(copter_mode::AUTO)),
        "{dropped:?}"
    );
    assert!(dropped
        .iter()
        .any(|c| matches!(c, GcsCommand::ParamSet { name, .. } if name == "RTL_ALT")));
    assert!(dropped
        .iter()
        .any(|c| matches!(c, GcsCommand::MissionUpload { count: 3 })));
    // Nothing dropped before the alarm but the mission clear in flight (admission).
    assert!(
        r.dropped
            .iter()
            .all(|d| d.tick > r.alarms[0].0 || d.command == GcsCommand::MissionClear),
        "nothing dropped before the alarm: {:?}",
        r.dropped
    );
    assert_eq!(r.admission_denied, 1, "{:?}", r.dropped);
    let sim = v.state();
    let rtl = sim
        .commands
        .iter()
        .find(|c| {
            c.command == MavCmd::MAV_CMD_DO_SET_MODE as u32
                && c.system_id == 1
                && c.component_id == 191
        })
        .expect("the guard's mode command at the vehicle");
    assert_eq!((rtl.params[0], rtl.params[1], rtl.result), (1.0, 6.0, 0));
    // pymavlink's own DO_SET_MODE AUTO after the alarm never reached the vehicle.
    let autos_from_gcs = sim
        .commands
        .iter()
        .filter(|c| {
            c.command == MavCmd::MAV_CMD_DO_SET_MODE as u32
                && c.system_id == 255
                && c.params[1] == 3.0
        })
        .count();
    assert_eq!(
        autos_from_gcs, 1,
        "only the first AUTO (before the attack) went through"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// The secure patrol against a real ArduCopter SITL, when one is named:
/// `ARDUPILOT_SITL_CONNECT=tcpout:127.0.0.1:5760` (a freshly started SITL, disarmed at its
/// default home) and optionally `ARDUPILOT_SITL_ATTACK` (default: the SITL's SERIAL1, the
/// connect port + 2). About three minutes at `--speedup 1`. Skipped, saying so, otherwise.
#[test]
fn secure_patrol_against_a_live_sitl_when_named() {
    let Ok(connect) = std::env::var("ARDUPILOT_SITL_CONNECT") else {
        eprintln!(
            "secure_patrol_against_a_live_sitl_when_named: skipped (set ARDUPILOT_SITL_CONNECT, e.g. tcpout:127.0.0.1:5760, to fly against a running ArduCopter SITL)"
        );
        return;
    };
    let connect: Endpoint = connect.parse().expect("ARDUPILOT_SITL_CONNECT");
    let attack: Endpoint = match std::env::var("ARDUPILOT_SITL_ATTACK") {
        Ok(a) => a.parse().expect("ARDUPILOT_SITL_ATTACK"),
        Err(_) => match &connect {
            Endpoint::TcpOut(addr) => {
                let a: std::net::SocketAddr = addr.parse().expect("a socket address");
                Endpoint::TcpOut(std::net::SocketAddr::new(a.ip(), a.port() + 2).to_string())
            }
            other => panic!("set ARDUPILOT_SITL_ATTACK for {other}"),
        },
    };
    let mut o = options(false);
    o.connect = Some(connect);
    o.attack = Some(attack);
    o.speedup = None;
    o.limit = Duration::from_secs(400);
    let (tx, rx) = mpsc::channel();
    let out = scenario::run(o, tx).expect("scenario");
    let lines: Vec<scenario::Line> = rx.try_iter().collect();
    let r = &out.report;
    assert!(out.patrol_ok && out.attack_at.is_some(), "{lines:#?}");
    assert_eq!(
        r.alarms.first().map(|a| a.1.as_str()),
        Some("NoFlyRoute"),
        "{lines:#?}"
    );
    assert!(r
        .mode_commands
        .iter()
        .any(|m| m.mode == copter_mode::RTL
            && m.result == Some(MavResult::MAV_RESULT_ACCEPTED as u8)));
    let closest = r.nofly_closest.as_ref().expect("a closest approach");
    assert!(closest.distance_m > 0.0, "never inside: {closest:?}");
    assert!(out.ended_home, "{lines:#?}");
    let undecodable: u64 = r.links.iter().map(|(_, c)| c.undecodable).sum();
    assert_eq!(undecodable, 0, "{:?}", r.links);
}

/// Secure by default, with no admission settings: a second client on the guard's
/// ground-station port (system 66, unsigned) sends junk bytes, forced disarms, DO_SET_MODE
/// AUTO and MISSION_CLEAR_ALL for the whole patrol. None of its commands reaches the
/// vehicle, and the genuine ground station's patrol goes on.
#[test]
fn a_hostile_second_client_reaches_nothing_by_default() {
    use uas_mavlink::mavlink::dialects::ardupilotmega::{
        MavMissionType, COMMAND_LONG_DATA, MISSION_CLEAR_ALL_DATA,
    };
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut o = options(false);
    assert_eq!(
        o.config.guard.admission,
        Default::default(),
        "the example's config opens nothing"
    );
    o.with_attack = false;
    o.gcs = Some(Endpoint::TcpIn(format!("127.0.0.1:{port}")));
    o.limit = Duration::from_secs(30);
    let stop = Arc::new(AtomicBool::new(false));
    let st = stop.clone();
    let hostile = thread::spawn(move || -> u64 {
        // A second client, after the ground station (the first to identify itself).
        thread::sleep(Duration::from_secs(3));
        let ep = Endpoint::TcpOut(format!("127.0.0.1:{port}"));
        let Ok(mut c) = Client::connect(&ep, 66, 190) else {
            return 0;
        };
        let long = |command: MavCmd, p1: f32, p2: f32| {
            MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                target_system: 1,
                target_component: 1,
                command,
                param1: p1,
                param2: p2,
                ..Default::default()
            })
        };
        let mut sent = 0;
        let end = Instant::now() + Duration::from_secs(25);
        while Instant::now() < end && !st.load(Ordering::Relaxed) {
            c.send_raw(&[0x00, 0x13, 0x37, 0xFD, 0x09, 0x42]);
            c.send(&long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 21196.0));
            c.send(&long(
                MavCmd::MAV_CMD_DO_SET_MODE,
                1.0,
                copter_mode::AUTO as f32,
            ));
            c.send(&MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            }));
            sent += 3;
            c.pump(Duration::from_millis(200));
        }
        sent
    });
    let (tx, rx) = mpsc::channel();
    let out = scenario::run(o, tx).expect("scenario");
    stop.store(true, Ordering::Relaxed);
    let sent = hostile.join().unwrap();
    let lines: Vec<scenario::Line> = rx.try_iter().collect();
    let r = &out.report;
    assert!(sent > 100, "the hostile client sent {sent} commands");
    assert!(out.patrol_ok, "the patrol: {lines:#?}");
    assert_eq!(r.admitted_ground_station, Some(255));
    // Every one of its commands was denied by the guard ...
    assert!(
        r.admission_denied >= sent - 3,
        "{} of {sent}",
        r.admission_denied
    );
    assert!(r.dropped.iter().any(|d| d
        .reason
        .contains("system 66 is not the admitted ground station")));
    // ... and none reached the vehicle: no command from system 66, the patrol mission intact,
    // still armed and flying it in AUTO, every patrol zone visited.
    let sim = out.sim.as_ref().expect("sim state");
    assert!(
        sim.commands.iter().all(|c| c.system_id != 66),
        "{:?}",
        sim.commands
    );
    assert_eq!(sim.mission.len(), 8, "the patrol mission");
    assert!(sim.armed && sim.mode == copter_mode::AUTO && !sim.landed);
    let zones = o_zones();
    for z in ["P1", "P2", "P3", "P4", "P5"] {
        assert!(
            r.track
                .iter()
                .any(|p| zones.zone_at(p.lat, p.lon).is_some_and(|q| q.name == z)),
            "{z} visited"
        );
    }
}

fn o_zones() -> uas_guard::zones::ZoneMap {
    config().zone_map()
}

uas_runtime::gr1! {
    /// One machine: hold position once the vehicle is 8 m up.
    machine Hover {
        env { alt: 0..=500 }
        sys { up: bool }
        guarantee { init !up; always next(up) <-> next(alt) >= 8; }
    }
}

/// The single machine's bindings: `alt` from the signal `rel_alt_m`; `up` is an alarm and
/// LOITER.
struct HoverBindings;

impl uas_guard::runner::MachineBindings for HoverBindings {
    type Machine = Hover;
    fn inputs(&mut self, obs: &uas_guard::runner::Observation<'_>) -> hover::Inputs {
        hover::Inputs {
            alt: uas_runtime::Bounded::saturating(uas_guard::signals::rel_alt_m(obs)),
        }
    }
    fn actions(
        &mut self,
        _: &uas_guard::runner::Observation<'_>,
        o: &hover::Outputs,
    ) -> uas_guard::runner::Actions {
        uas_guard::runner::Actions {
            mode: o.up.then(|| uas_guard::runner::ModeRequest {
                mode: copter_mode::LOITER,
                reason: "8 m up".into(),
            }),
            alarms: if o.up { vec!["8 m up".into()] } else { vec![] },
            lock: o.up,
        }
    }
}

#[test]
fn a_single_machine_runs_on_the_guard() {
    let cfg = config();
    let v = sim(&cfg, 8.0);
    let runner = uas_guard::runner::Runner::single(Hover::new(), HoverBindings, SafeAction::Rtl);
    let guard = Guard::new(
        cfg.guard.clone(),
        runner,
        cfg.zone_map(),
        &v.endpoint(0).unwrap(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap();
    let gcs = Endpoint::TcpOut(guard.gcs_addr(0).unwrap().to_string());
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let handle = thread::spawn(move || guard.run(&s, Some(Duration::from_secs(60))));
    let mut c = Client::connect(&gcs, 255, 190).unwrap();
    take_off(&mut c);
    // In the air: the machine's LOITER reaches the vehicle, and GUIDED is locked out.
    assert!(
        c.wait(Duration::from_secs(10), |t| t.mode
            == Some(copter_mode::LOITER)),
        "{}",
        c.telemetry.mode_name()
    );
    assert_eq!(
        c.set_mode(copter_mode::GUIDED),
        Some(MavResult::MAV_RESULT_DENIED)
    );
    c.pump(Duration::from_secs(1));
    stop.store(true, Ordering::Relaxed);
    let r = handle.join().unwrap();
    assert_eq!(v.state().mode, copter_mode::LOITER);
    // The alarm was up for many ticks: one edge.
    assert_eq!(r.alarms.len(), 1, "{:?}", r.alarms);
    assert_eq!(r.alarms[0].1, "8 m up");
    assert!(r
        .mode_commands
        .iter()
        .any(|m| m.mode == copter_mode::LOITER));
    assert!(r.failsafe.is_none());
    assert!(r
        .dropped
        .iter()
        .any(|d| matches!(d.command, GcsCommand::SetMode(m) if m == copter_mode::GUIDED)));
}
