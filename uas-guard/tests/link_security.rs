//! The guard's link security on loopback: MAVLink 2 signing on both sides (with our signer and
//! with pymavlink's), allow-lists, rate limits under a flood of 10^5 frames per second during
//! the secure patrol, and clients that connect and vanish. Each case is asserted by the
//! links' counters, the report and the trace.

#[path = "../examples/secure_patrol/client.rs"]
mod client;
#[path = "../examples/secure_patrol/example1.rs"]
mod example1;
#[path = "common/pymavlink.rs"]
mod pymavlink;
#[path = "../examples/secure_patrol/scenario.rs"]
mod scenario;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread;
use std::time::{Duration, Instant};

use example1::Example1;
use uas_guard::guard::{Admission, Guard, GuardConfig, GuardReport};
use uas_guard::runner::{Pair, SafeAction};
use uas_mavlink::frame::{encode, Framer, LinkStats, MavHeader, MavMessage};
use uas_mavlink::link::{Endpoint, Link, LinkEvent, LinkOptions};
use uas_mavlink::mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavCmd, MavModeFlag, MavState, MavType, COMMAND_LONG_DATA, HEARTBEAT_DATA,
    PARAM_REQUEST_READ_DATA, PARAM_SET_DATA,
};
use uas_mavlink::policy::{is_signed, LinkPolicy, Screen, Signer, SigningConfig, SigningKey};
use uas_mavlink::telemetry::copter_mode;

/// The tests of this file run one at a time: they measure tick rates and one of them floods
/// a link, so running them beside each other on a 2-core machine would test the machine.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

const GCS_KEY: &str = "ground station passphrase";
const AP_KEY: &str = "autopilot passphrase";

fn config() -> scenario::Config {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/secure_patrol.toml");
    scenario::Config::load(&path).expect("examples/secure_patrol.toml")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uas-linksec-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn key_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
    }
    p
}

fn signing(path: PathBuf) -> SigningConfig {
    SigningConfig {
        key_file: Some(path),
        key_env: None,
        require: true,
        link_id: 0,
    }
}

fn gcs_header() -> MavHeader {
    MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    }
}

fn set_mode(mode: u32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 1.0,
        param2: mode as f32,
        command: MavCmd::MAV_CMD_DO_SET_MODE,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

fn param_read(id: i16) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: id,
        target_system: 1,
        target_component: 1,
        param_id: [0u8; 16].into(),
    })
}

/// A stand-in autopilot on `tcpin`: it signs its heartbeats with the autopilot key and
/// screens what it gets with that key required, so its counters say whether the guard signed.
struct FakeAutopilot {
    link: Arc<Link>,
    rx: mpsc::Receiver<LinkEvent>,
    stop: Arc<AtomicBool>,
    beat: Option<thread::JoinHandle<()>>,
}

impl FakeAutopilot {
    fn start(key: Option<SigningKey>) -> FakeAutopilot {
        let (tx, rx) = mpsc::channel();
        let policy = LinkPolicy::default();
        let options = LinkOptions {
            screen: key
                .clone()
                .map(|k| Screen::with_key(&policy, Some((k, true))).unwrap()),
            signer: key.map(|k| Signer::new(k, 1)),
            ..LinkOptions::default()
        };
        let header = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        let link = Arc::new(
            Link::open_with(
                &Endpoint::TcpIn("127.0.0.1:0".into()),
                0,
                header,
                tx,
                options,
            )
            .unwrap(),
        );
        let stop = Arc::new(AtomicBool::new(false));
        FakeAutopilot {
            link,
            rx,
            stop,
            beat: None,
        }
    }

    fn endpoint(&self) -> Endpoint {
        Endpoint::TcpOut(self.link.local_addr().unwrap().to_string())
    }

    /// Sends a heartbeat (disarmed, STABILIZE) every 100 ms from now on.
    fn beat(&mut self) {
        let stop = self.stop.clone();
        let link = self.link.clone();
        self.beat = Some(thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                link.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                    custom_mode: copter_mode::STABILIZE,
                    mavtype: MavType::MAV_TYPE_QUADROTOR,
                    autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                    base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                    system_status: MavState::MAV_STATE_STANDBY,
                    mavlink_version: 3,
                }));
                thread::sleep(Duration::from_millis(100));
            }
        }));
    }
}

fn spawn_guard(
    guard: Guard<Pair<Example1>>,
    limit: Duration,
) -> (Arc<AtomicBool>, thread::JoinHandle<GuardReport>) {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    (stop, thread::spawn(move || guard.run(&s, Some(limit))))
}

fn connect(guard: &Guard<Pair<Example1>>) -> TcpStream {
    let s = TcpStream::connect(guard.gcs_addr(0).unwrap()).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
    s
}

/// Reads frames from `s` for `d`.
fn read_frames(s: &mut TcpStream, d: Duration) -> Vec<uas_mavlink::frame::Frame> {
    let mut framer = Framer::new(Arc::new(LinkStats::default()));
    let mut out = Vec::new();
    let end = Instant::now() + d;
    let mut buf = [0u8; 4096];
    while Instant::now() < end {
        if let Ok(n) = s.read(&mut buf) {
            if n == 0 {
                break;
            }
            framer.push(&buf[..n]);
            while let Some(f) = framer.next_frame() {
                out.push(f);
            }
        }
    }
    out
}

/// Frames of `kind` the fake autopilot received so far.
fn received(ap: &FakeAutopilot, pred: impl Fn(&MavMessage) -> bool) -> Vec<MavMessage> {
    ap.rx
        .try_iter()
        .filter_map(|e| match e {
            LinkEvent::Frame { frame, .. } => frame.message,
            _ => None,
        })
        .filter(|m| pred(m))
        .collect()
}

#[test]
fn signing_on_both_sides_allow_lists_and_replays() {
    let _serial = serial();
    let dir = temp_dir("sign");
    let gcs_key = key_file(&dir, "gcs.key", GCS_KEY);
    let ap_key = key_file(&dir, "ap.key", AP_KEY);
    let mut ap = FakeAutopilot::start(Some(SigningKey::from_passphrase(AP_KEY)));
    let mut cfg = GuardConfig {
        gcs: LinkPolicy {
            signing: Some(signing(gcs_key)),
            allow_systems: vec![255],
            deny_messages: vec!["PARAM_SET".into()],
            ..LinkPolicy::ground_station()
        },
        // The ground station is configured: its first command comes before any heartbeat.
        admission: configured_gcs(),
        ..GuardConfig::default()
    };
    cfg.autopilot.signing = Some(signing(ap_key));
    let guard = Guard::new(
        cfg,
        Example1::runner(SafeAction::Rtl),
        config().zone_map(),
        &ap.endpoint(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap();
    let mut gcs = connect(&guard);
    let mut spoofer = connect(&guard);
    let (stop, handle) = spawn_guard(guard, Duration::from_secs(30));
    ap.beat();

    let mut signer = Signer::new(SigningKey::from_passphrase(GCS_KEY), 0);
    let mut sign = |m: &MavMessage| signer.sign(&encode(gcs_header(), m)).unwrap();
    // Heard from the guard: signed with the ground station's key, including the vehicle's
    // forwarded heartbeats (signed by the autopilot with another key).
    thread::sleep(Duration::from_millis(600));
    let got = read_frames(&mut gcs, Duration::from_millis(700));
    let mut gcs_screen = Screen::with_key(
        &LinkPolicy::default(),
        Some((SigningKey::from_passphrase(GCS_KEY), true)),
    )
    .unwrap();
    let vehicle_beats = got
        .iter()
        .filter(|f| f.header.system_id == 1 && f.header.component_id == 1)
        .count();
    assert!(vehicle_beats >= 3, "forwarded vehicle heartbeats: {got:?}");
    for f in &got {
        assert!(is_signed(f), "unsigned frame from the guard: {f:?}");
        assert_eq!(gcs_screen.admit(f, 0, Instant::now()), Ok(()), "{f:?}");
    }

    // The ground station: a signed mode change and parameter reads pass; a denied kind does not.
    let loiter = sign(&set_mode(copter_mode::LOITER));
    gcs.write_all(&loiter).unwrap();
    gcs.write_all(&sign(&param_read(7))).unwrap();
    gcs.write_all(&sign(&MavMessage::PARAM_SET(PARAM_SET_DATA::default())))
        .unwrap();
    // The spoofer: the same ids unsigned, another key, a foreign system id, and a replay of the
    // ground station's signed LOITER.
    spoofer
        .write_all(&encode(gcs_header(), &set_mode(copter_mode::GUIDED)))
        .unwrap();
    let mut other = Signer::new(SigningKey::from_passphrase("guess"), 0);
    spoofer
        .write_all(
            &other
                .sign(&encode(gcs_header(), &set_mode(copter_mode::GUIDED)))
                .unwrap(),
        )
        .unwrap();
    let foreign = MavHeader {
        system_id: 42,
        ..gcs_header()
    };
    let mut signer2 = Signer::new(SigningKey::from_passphrase(GCS_KEY), 0);
    spoofer
        .write_all(&signer2.sign(&encode(foreign, &param_read(9))).unwrap())
        .unwrap();
    thread::sleep(Duration::from_millis(300));
    spoofer.write_all(&loiter).unwrap();
    thread::sleep(Duration::from_millis(800));
    stop.store(true, Ordering::Relaxed);
    let r = handle.join().unwrap();
    ap.stop.store(true, Ordering::Relaxed);

    // At the autopilot: everything from the guard was signed with the autopilot's key.
    let ap_stats = ap.link.stats();
    assert!(ap_stats.frames >= 3, "{ap_stats:?}");
    assert_eq!(
        (ap_stats.unsigned, ap_stats.bad_signature, ap_stats.replayed),
        (0, 0, 0),
        "the guard signs what it sends to the autopilot: {ap_stats:?}"
    );
    let modes: Vec<f32> = received(
        &ap,
        |m| matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE),
    )
    .iter()
    .map(|m| match m {
        MavMessage::COMMAND_LONG(c) => c.param2,
        _ => unreachable!(),
    })
    .collect();
    assert_eq!(
        modes,
        vec![copter_mode::LOITER as f32],
        "only the signed LOITER, once"
    );
    let _ = received(&ap, |_| true);
    // The ground-station side's counters and the report.
    let (_, gcs_stats) = &r.links[1];
    assert_eq!(gcs_stats.unsigned, 1, "{gcs_stats:?}");
    assert_eq!(gcs_stats.bad_signature, 1, "{gcs_stats:?}");
    assert_eq!(gcs_stats.replayed, 1, "{gcs_stats:?}");
    assert_eq!(
        gcs_stats.not_allowed, 2,
        "foreign system and PARAM_SET: {gcs_stats:?}"
    );
    assert_eq!(
        r.drops.unsigned + r.drops.bad_signature + r.drops.replayed,
        3
    );
    assert!(
        r.notes
            .iter()
            .any(|n| n.text.contains("dropped") && n.text.contains("replayed")),
        "a note names the drops: {:?}",
        r.notes
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_keys_and_policies_are_config_errors() {
    let _serial = serial();
    let ap = FakeAutopilot::start(None);
    let mk = |gcs: LinkPolicy| {
        Guard::new(
            GuardConfig {
                gcs,
                ..GuardConfig::default()
            },
            Example1::runner(SafeAction::Rtl),
            config().zone_map(),
            &ap.endpoint(),
            &[Endpoint::TcpIn("127.0.0.1:0".into())],
        )
        .map(|_| ())
        .map_err(|e| e.to_string())
    };
    let missing = LinkPolicy {
        signing: Some(signing("/nonexistent/key".into())),
        ..LinkPolicy::default()
    };
    let e = mk(missing).unwrap_err();
    assert!(e.contains("signing key file /nonexistent/key"), "{e}");
    let env = LinkPolicy {
        signing: Some(SigningConfig {
            key_file: None,
            key_env: Some("UAS_TEST_KEY_THAT_IS_NOT_SET".into()),
            require: true,
            link_id: 0,
        }),
        ..LinkPolicy::default()
    };
    let e = mk(env).unwrap_err();
    assert!(e.contains("UAS_TEST_KEY_THAT_IS_NOT_SET"), "{e}");
    let unknown = LinkPolicy {
        allow_messages: vec!["HEARTBEET".into()],
        ..LinkPolicy::default()
    };
    let e = mk(unknown).unwrap_err();
    assert!(e.contains("`HEARTBEET` is not a message"), "{e}");
    // From the config file: the key itself is not a field.
    let bad: Result<GuardConfig, _> = toml::from_str("[gcs.signing]\nkey = \"secret\"\n");
    assert!(bad.unwrap_err().to_string().contains("unknown field `key`"));
}

#[test]
fn clients_that_vanish_or_crowd_do_not_stop_the_guard() {
    let _serial = serial();
    let mut ap = FakeAutopilot::start(None);
    let guard = Guard::new(
        GuardConfig {
            admission: configured_gcs(),
            ..GuardConfig::default()
        },
        Example1::runner(SafeAction::Rtl),
        config().zone_map(),
        &ap.endpoint(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap();
    let addr = guard.gcs_addr(0).unwrap();
    let (stop, handle) = spawn_guard(guard, Duration::from_secs(30));
    ap.beat();
    let t0 = Instant::now();
    // Half a frame, then gone; garbage, then gone; a connection reset mid-frame.
    for i in 0..20 {
        let mut s = TcpStream::connect(addr).unwrap();
        let f = encode(gcs_header(), &param_read(i));
        let _ = s.write_all(&f[..f.len() / 2]);
        if i % 2 == 0 {
            let _ = s.write_all(&[0xFD; 300]);
        }
    }
    // More clients at once than a link takes: the extra ones are turned away.
    let crowd: Vec<TcpStream> = (0..40)
        .filter_map(|_| TcpStream::connect(addr).ok())
        .collect();
    thread::sleep(Duration::from_millis(1500));
    drop(crowd);
    // A ground station that comes afterwards is served.
    let mut gcs = TcpStream::connect(addr).unwrap();
    gcs.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    gcs.write_all(&encode(gcs_header(), &set_mode(copter_mode::LOITER)))
        .unwrap();
    let got = read_frames(&mut gcs, Duration::from_millis(800));
    assert!(
        got.iter()
            .any(|f| f.header.system_id == 1 && f.header.component_id == 1),
        "vehicle heartbeats reach the new ground station"
    );
    thread::sleep(Duration::from_millis(400));
    stop.store(true, Ordering::Relaxed);
    let elapsed = t0.elapsed().as_secs_f64();
    let r = handle.join().unwrap();
    ap.stop.store(true, Ordering::Relaxed);
    let (_, gcs_stats) = &r.links[1];
    assert!(gcs_stats.refused_peers >= 1, "{gcs_stats:?}");
    assert!(
        gcs_stats.junk_bytes > 0 || gcs_stats.bad_crc > 0,
        "{gcs_stats:?}"
    );
    // Ticks went on at 10 Hz all along.
    assert!(
        r.ticks as f64 >= 0.8 * 10.0 * elapsed,
        "{} ticks in {elapsed:.1} s",
        r.ticks
    );
    let modes: Vec<MavMessage> = received(
        &ap,
        |m| matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE),
    );
    assert_eq!(
        modes.len(),
        1,
        "the last ground station's command went through"
    );
}

#[test]
fn a_flood_of_100k_frames_per_second_during_the_patrol_loses_no_alarm() {
    let _serial = serial();
    let dir = temp_dir("flood");
    let trace = dir.join("trace.jsonl");
    let opts = scenario::Options {
        config: config(),
        connect: None,
        gcs: None,
        attack: None,
        with_attack: true,
        observer: false,
        trace: Some(trace.clone()),
        tlog: None,
        limit: Duration::from_secs(150),
        speedup: Some(8.0),
        flood: Some(100_000.0),
    };
    let (tx, rx) = mpsc::channel();
    let t0 = Instant::now();
    let out = scenario::run(opts, tx).expect("scenario");
    let elapsed = t0.elapsed().as_secs_f64();
    let lines: Vec<scenario::Line> = rx.try_iter().collect();
    let r = &out.report;
    assert!(
        out.patrol_ok,
        "the patrol failed under the flood: {lines:#?}"
    );
    assert_eq!(r.alarms.len(), 1, "{:?}", r.alarms);
    let rtl = r
        .mode_commands
        .iter()
        .find(|m| m.mode == copter_mode::RTL)
        .expect("the RTL countermeasure");
    assert!(rtl.result.is_some(), "acknowledged: {rtl:?}");
    assert!(out.ended_home, "{:?}", r.telemetry);
    // The flood was real and was shed at the link.
    assert!(
        out.flood_sent >= 200_000,
        "flood frames written: {}",
        out.flood_sent
    );
    let (_, gcs) = &r.links[1];
    assert!(
        gcs.rate_limited > out.flood_sent / 2,
        "{gcs:?} of {}",
        out.flood_sent
    );
    assert!(gcs.bad_crc > 0 && gcs.junk_bytes > 0, "{gcs:?}");
    // The ticks kept their rate (10 Hz) while the flood ran.
    let hz = config().guard.tick_hz;
    assert!(
        r.ticks as f64 >= 0.85 * hz * (elapsed - 1.0),
        "{} ticks in {elapsed:.1} s at {hz} Hz",
        r.ticks
    );
    // Visible in the trace: ticks carry the drops, notes summarise them.
    let text = std::fs::read_to_string(&trace).unwrap();
    let with_drops = text
        .lines()
        .filter(|l| l.contains("\"drops\":{") && l.contains("\"rate_limited\""))
        .count();
    assert!(with_drops > 10, "{with_drops} trace lines with drops");
    assert!(r.notes.iter().any(|n| n.text.contains("over rate")));
    let _ = std::fs::remove_dir_all(dir);
}

/// pymavlink's own MAVLink 2 signing as the ground station, through the guard to the
/// simulated vehicle.
#[test]
fn pymavlink_signing_ground_station_through_the_guard() {
    let _serial = serial();
    if !pymavlink::available("pymavlink_signing_ground_station_through_the_guard") {
        return;
    }
    let dir = temp_dir("pysign");
    let hex: String = SigningKey::from_passphrase(GCS_KEY)
        .bytes()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let key = key_file(&dir, "gcs.key", &hex);
    let cfg = config();
    let mut sc = cfg.sim.clone();
    sc.home = cfg.home;
    sc.speedup = 4.0;
    sc.listen = vec!["127.0.0.1:0".into()];
    let v = uas_sim::SimHandle::spawn(sc).unwrap();
    let gcfg = GuardConfig {
        gcs: LinkPolicy {
            signing: Some(signing(key)),
            ..LinkPolicy::ground_station()
        },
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
    let port = guard.gcs_addr(0).unwrap().port();
    let (stop, handle) = spawn_guard(guard, Duration::from_secs(90));
    let output = pymavlink::run(
        "signed_gcs.py",
        &[format!("tcp:127.0.0.1:{port}"), hex.clone()],
        Duration::from_secs(60),
    );
    stop.store(true, Ordering::Relaxed);
    let r = handle.join().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    pymavlink::checks(&output);
    assert!(output.status.success(), "{stderr}");
    let (_, gcs) = &r.links[1];
    assert!(
        gcs.unsigned >= 3,
        "the spoofer's heartbeats and commands: {gcs:?}"
    );
    assert!(gcs.replayed >= 1, "the replayed frame: {gcs:?}");
    let guided = v
        .state()
        .commands
        .iter()
        .filter(|c| c.command == MavCmd::MAV_CMD_DO_SET_MODE as u32 && c.params[1] == 4.0)
        .count();
    assert_eq!(guided, 0, "no unsigned GUIDED at the vehicle");
    v.stop();
    let _ = std::fs::remove_dir_all(dir);
}

uas_runtime::gr1! {
    /// P11 mutual authentication: a frame from a node without the key (unsigned, badly
    /// signed or replayed) during flight raises `swarm_com_attack`.
    monitor Auth {
        env { mal_message: bool }
        sys { swarm_com_attack: bool }
        guarantee { p11: uas::mutual_authentication(mal_message, alarm = swarm_com_attack); }
    }
    /// Only acknowledges the alarm: the countermeasure (MessageDeny) is the link's drop.
    machine Idle {
        env { attack: bool }
        sys { seen: bool }
        guarantee { init seen <-> attack; always next(seen) <-> next(attack); }
    }
}

/// The monitor reads the link's drop counters of each tick.
#[derive(Default)]
struct AuthBindings {
    was: bool,
}

impl uas_guard::runner::Bindings for AuthBindings {
    type Monitor = Auth;
    type Actuator = Idle;
    fn monitor_inputs(&mut self, obs: &uas_guard::runner::Observation<'_>) -> auth::Inputs {
        let d = obs.drops;
        auth::Inputs {
            mal_message: d.unsigned + d.bad_signature + d.replayed > 0,
        }
    }
    fn actuator_inputs(
        &mut self,
        _: &uas_guard::runner::Observation<'_>,
        m: &auth::Outputs,
    ) -> idle::Inputs {
        idle::Inputs {
            attack: m.swarm_com_attack,
        }
    }
    fn actions(
        &mut self,
        _: &uas_guard::runner::Observation<'_>,
        m: &auth::Outputs,
        _: &idle::Outputs,
    ) -> uas_guard::runner::Actions {
        let rises = m.swarm_com_attack && !self.was;
        self.was = m.swarm_com_attack;
        uas_guard::runner::Actions {
            alarms: if rises {
                vec!["SwarmComAttack".into()]
            } else {
                vec![]
            },
            ..Default::default()
        }
    }
    fn verdict(
        &mut self,
        _: &uas_mavlink::command::Command,
        _: &idle::Outputs,
    ) -> uas_guard::runner::Verdict {
        uas_guard::runner::Verdict::Forward
    }
    fn record(
        &self,
        (mi, mo): (&auth::Inputs, &auth::Outputs),
        _: (&idle::Inputs, &idle::Outputs),
    ) -> serde_json::Value {
        serde_json::json!({"mal_message": mi.mal_message, "swarm_com_attack": mo.swarm_com_attack})
    }
}

#[test]
fn the_monitor_reads_the_drop_counters_p11_mutual_authentication() {
    let _serial = serial();
    let dir = temp_dir("p11");
    let key = key_file(&dir, "gcs.key", GCS_KEY);
    let trace = dir.join("trace.jsonl");
    let mut ap = FakeAutopilot::start(None);
    let cfg = GuardConfig {
        gcs: LinkPolicy {
            signing: Some(signing(key)),
            ..LinkPolicy::ground_station()
        },
        ..GuardConfig::default()
    };
    let runner = uas_guard::runner::Runner::new(
        Auth::new(),
        Idle::new(),
        AuthBindings::default(),
        SafeAction::Rtl,
    );
    let guard = Guard::new(
        cfg,
        runner,
        config().zone_map(),
        &ap.endpoint(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap()
    .with_trace(uas_guard::trace::TraceWriter::create(&trace).unwrap());
    let addr = guard.gcs_addr(0).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let handle = thread::spawn(move || guard.run(&s, Some(Duration::from_secs(30))));
    ap.beat();
    let mut gcs = TcpStream::connect(addr).unwrap();
    let mut signer = Signer::new(SigningKey::from_passphrase(GCS_KEY), 0);
    // A second of signed traffic: no alarm.
    for i in 0..10 {
        gcs.write_all(&signer.sign(&encode(gcs_header(), &param_read(i))).unwrap())
            .unwrap();
        thread::sleep(Duration::from_millis(100));
    }
    let mut spoofer = TcpStream::connect(addr).unwrap();
    spoofer
        .write_all(&encode(gcs_header(), &set_mode(copter_mode::GUIDED)))
        .unwrap();
    thread::sleep(Duration::from_millis(600));
    stop.store(true, Ordering::Relaxed);
    let r = handle.join().unwrap();
    ap.stop.store(true, Ordering::Relaxed);
    assert_eq!(r.alarms.len(), 1, "{:?}", r.alarms);
    assert_eq!(r.alarms[0].1, "SwarmComAttack");
    assert!(r.alarms[0].0 >= 8, "not before the spoofer: {:?}", r.alarms);
    assert!(
        received(&ap, |m| matches!(m, MavMessage::COMMAND_LONG(_))).is_empty(),
        "the unsigned command was denied at the link"
    );
    let text = std::fs::read_to_string(&trace).unwrap();
    let line = text
        .lines()
        .find(|l| l.contains("\"swarm_com_attack\":true"))
        .expect("the alarm in the trace");
    assert!(line.contains("\"drops\":{\"unsigned\":1"), "{line}");
    let _ = std::fs::remove_dir_all(dir);
}

/// Admission of the ground station with system id 255 from the start (its commands may come
/// before its first heartbeat).
fn configured_gcs() -> Admission {
    Admission {
        ground_station: Some(255),
        ..Admission::default()
    }
}
