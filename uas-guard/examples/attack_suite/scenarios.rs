//! The attack suite's scenarios: each one the secure patrol's flight (the same vehicle,
//! config, ground station and zones) with the suite's guard ([`crate::suite`]) in the path
//! and one attack. Shared by the example's `main` and the CI test (`tests/attack_suite.rs`).

#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Sender};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use uas_guard::guard::{Guard, GuardReport, NoteKind};
use uas_guard::trace::TraceWriter;
use uas_guard::zones::{Zone, ZoneMap};
use uas_mavlink::frame::MavMessage;
use uas_mavlink::link::Endpoint;
use uas_mavlink::mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavCmd, MavModeFlag, MavParamType, MavResult, MavState, MavType, HEARTBEAT_DATA,
    PARAM_SET_DATA,
};
use uas_mavlink::policy::{SigningConfig, SigningKey};
use uas_mavlink::telemetry::copter_mode;
use uas_sim::{SimHandle, SimState};

use crate::client::{Client, Deadline, Item};
use crate::scenario::{self, await_loop, reach, replace_route, start_patrol};
use crate::scenario::{Config, Line};
use crate::suite::{Injected, Suite};

/// The genuine ground station's signing passphrase in the signed-link scenario (written to a
/// key file for the guard; a real deployment keeps its key out of the repository).
const GCS_PASSPHRASE: &str = "attack suite: the genuine ground station";
/// The component id of the component plugged in during the flight (MAV_COMP_ID_GIMBAL).
pub const ROGUE_COMPONENT: u8 = 154;
/// The attacker's system id on the ground-station link (unsigned, not admitted).
pub const ROGUE_SYSTEM: u8 = 66;
/// The GPS glitch of the spoofing scenario, degrees of latitude and longitude
/// (SIM_GPS1_GLTCH_X, _Y): about 33 m south and 45 m west. Once the EKF accepted it the
/// vehicle would believe itself 45 m west of where it is and fly east, into the no-fly area.
pub const GLITCH_DEG: (f64, f64) = (-0.0003, -0.0005);
/// The low voltage of the battery scenario (SIM_BATT_VOLTAGE), volts: under BATT_LOW_VOLT.
pub const LOW_VOLTAGE: f32 = 10.1;
/// SITL's default SIM_BATT_VOLTAGE, restored after the battery scenario.
pub const FULL_VOLTAGE: f32 = 12.6;

/// One attack of the suite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// Example 1: the mission cleared and replaced in flight by a route into the no-fly area.
    Route,
    /// The GPS position glitched (SIM_GPS1_GLTCH_X/_Y).
    GpsSpoofing,
    /// The battery voltage under BATT_LOW_VOLT (SIM_BATT_VOLTAGE).
    LowBattery,
    /// A second, unauthorized ground station (system 66, unsigned) injects commands.
    Injection,
    /// The same, forging the genuine station's ids, on a signed ground-station link.
    InjectionSigned,
    /// A component that was not there at arming sends heartbeats.
    Component,
    /// De-authentication frames (injected; built-in vehicle only).
    Deauth,
    /// A video frame with bad metadata (injected; built-in vehicle only).
    Video,
    /// The autopilot's processor load over 80 % (injected into the simulated vehicle).
    CpuLoad,
}

impl Scenario {
    /// Every scenario, in the table's order.
    pub const ALL: [Scenario; 9] = [
        Scenario::Route,
        Scenario::GpsSpoofing,
        Scenario::LowBattery,
        Scenario::Injection,
        Scenario::InjectionSigned,
        Scenario::Component,
        Scenario::Deauth,
        Scenario::Video,
        Scenario::CpuLoad,
    ];

    /// The short name (`--only`, file names).
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Route => "route",
            Scenario::GpsSpoofing => "gps",
            Scenario::LowBattery => "battery",
            Scenario::Injection => "injection",
            Scenario::InjectionSigned => "injection-signed",
            Scenario::Component => "component",
            Scenario::Deauth => "deauth",
            Scenario::Video => "video",
            Scenario::CpuLoad => "cpu",
        }
    }

    /// What the attack is, for the table.
    pub fn title(self) -> &'static str {
        match self {
            Scenario::Route => "route into the no-fly area",
            Scenario::GpsSpoofing => "GPS spoofing / glitch",
            Scenario::LowBattery => "low battery",
            Scenario::Injection => "GCS command injection",
            Scenario::InjectionSigned => "GCS injection, signed link",
            Scenario::Component => "unauthorized component",
            Scenario::Deauth => "de-authentication *",
            Scenario::Video => "video metadata *",
            Scenario::CpuLoad => "CPU load *",
        }
    }

    /// The pattern (docs/patterns.md) whose alarm answers it.
    pub fn pattern(self) -> &'static str {
        match self {
            Scenario::Route => "Ex. 1 + nofly_route",
            Scenario::GpsSpoofing => "P12 gps_spoofing",
            Scenario::LowBattery => "P14 low_battery",
            Scenario::Injection => "P2 (admission)",
            Scenario::InjectionSigned => "P11 mutual_authentication",
            Scenario::Component => "P1 fingerprint_authorization",
            Scenario::Deauth => "P8 command_checking",
            Scenario::Video => "P13 information_validation",
            Scenario::CpuLoad => "P5 performance_monitoring",
        }
    }

    /// The built-in vehicle only: its input is injected by the scenario (SITL cannot produce
    /// it).
    pub fn builtin_only(self) -> bool {
        matches!(self, Scenario::Deauth | Scenario::Video | Scenario::CpuLoad)
    }

    /// The alarms the scenario must raise (any of them), by name.
    pub fn alarms(self) -> &'static [&'static str] {
        match self {
            Scenario::Route => &["NoFlyRoute", "WPclearAttack"],
            Scenario::GpsSpoofing => &["GpsSpoofing"],
            Scenario::LowBattery => &["LowBattery"],
            Scenario::Injection => &[],
            Scenario::InjectionSigned => &["SwarmComAttack"],
            Scenario::Component => &["UnauthorizedComponent"],
            Scenario::Deauth => &["APAttack"],
            Scenario::Video => &["ReplayAttack"],
            Scenario::CpuLoad => &["MalInject"],
        }
    }

    /// The mode the guard must command (the spec's countermeasure), if one.
    pub fn mode(self) -> Option<u32> {
        match self {
            Scenario::Route | Scenario::LowBattery | Scenario::Component => Some(copter_mode::RTL),
            Scenario::GpsSpoofing => Some(copter_mode::LAND),
            _ => None,
        }
    }

    /// The scenario of that name.
    pub fn from_name(name: &str) -> Option<Scenario> {
        Scenario::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// Where and how to run.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The secure patrol's config.
    pub config: Config,
    /// A real autopilot instead of the simulated vehicle.
    pub connect: Option<Endpoint>,
    /// The second link to the vehicle: the attacker's, the injected component's, and where the
    /// SITL failure parameters are set (default: the simulated vehicle's third port; against
    /// SITL `tcpout:127.0.0.1:5762`).
    pub operator: Option<Endpoint>,
    /// Simulated seconds per second (the built-in vehicle).
    pub speedup: f64,
    /// Give up after this long.
    pub limit: Duration,
    /// Where the scenario's trace goes (a directory; `None`: no trace).
    pub out: Option<PathBuf>,
}

/// What one scenario did: its row of the table and the material behind it.
#[derive(Debug)]
pub struct Run {
    /// The scenario.
    pub scenario: Scenario,
    /// The guard's report.
    pub report: GuardReport,
    /// When the attack was injected (seconds since the start).
    pub injected_at: Option<f64>,
    /// The first alarm: (seconds since the start, its note).
    pub alarm: Option<(f64, String)>,
    /// The first countermeasure note: (seconds since the start, text).
    pub countermeasure: Option<(f64, String)>,
    /// What the attacker's and the ground station's commands got: (who: what, result).
    pub results: Vec<(String, String)>,
    /// The true track of the built-in vehicle (lat, lon), sampled every 100 ms.
    pub truth: Vec<(f64, f64)>,
    /// What its GPS receiver reported (GPS_RAW_INT) at the same times.
    pub gps: Vec<(f64, f64)>,
    /// The built-in vehicle at the end.
    pub sim: Option<SimState>,
    /// Where the vehicle truly was when the attack was injected (built-in vehicle).
    pub truth_at_injection: Option<(f64, f64)>,
    /// The injected inputs (video frames denied).
    pub injected: Arc<Injected>,
    /// The timeline.
    pub lines: Vec<Line>,
    /// The ground station flew the patrol (upload, arm, take-off, AUTO).
    pub patrol_ok: bool,
    /// The vehicle ended disarmed within 5 m of home.
    pub ended_home: bool,
    /// The vehicle ended disarmed on the ground.
    pub ended_landed: bool,
    /// The closest approach to a no-fly area, metres (negative: inside): from the true track
    /// on the built-in vehicle, from the reported one on a real autopilot.
    pub closest_m: Option<f64>,
}

/// The script's findings.
#[derive(Default)]
struct Script {
    injected_at: Option<f64>,
    truth_at_injection: Option<(f64, f64)>,
    results: Vec<(String, String)>,
    patrol_ok: bool,
}

fn result_text<T: std::fmt::Debug>(r: Option<T>) -> String {
    match r {
        Some(r) => {
            let s = format!("{r:?}");
            s.strip_prefix("MAV_RESULT_")
                .or_else(|| s.strip_prefix("MAV_MISSION_"))
                .unwrap_or(&s)
                .to_string()
        }
        None => "no answer".to_string(),
    }
}

/// Sets a parameter (PARAM_SET to the autopilot, sent twice: the vehicle answers with
/// PARAM_VALUE, which the scripted client does not wait for).
fn param_set(c: &mut Client, name: &str, value: f32) {
    let mut id = [0u8; 16];
    for (d, s) in id.iter_mut().zip(name.bytes()) {
        *d = s;
    }
    let m = MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: value,
        target_system: 1,
        target_component: 1,
        param_id: id.into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    });
    c.send(&m);
    c.pump(Duration::from_millis(100));
    c.send(&m);
    c.pump(Duration::from_millis(100));
}

/// Waits until the vehicle is in `zone` in AUTO.
fn await_zone(c: &mut Client, zones: &ZoneMap, zone: &str, stop: &AtomicBool) -> bool {
    while !stop.load(Ordering::Relaxed) {
        c.pump(Duration::from_millis(50));
        let (Some(p), Some(copter_mode::AUTO)) = (c.telemetry.position, c.telemetry.mode) else {
            continue;
        };
        if zones.zone_at(p.lat, p.lon).is_some_and(|z| z.name == zone) {
            return true;
        }
    }
    false
}

/// Waits for a mode, then for the vehicle to disarm (landed), within `within`.
fn await_mode_then_disarm(c: &mut Client, mode: Option<u32>, within: Duration) -> bool {
    let deadline = Instant::now() + within;
    if let Some(m) = mode {
        if !c.wait(within, |t| t.mode == Some(m)) {
            return false;
        }
    }
    let left = deadline.saturating_duration_since(Instant::now());
    c.wait(left.max(Duration::from_secs(1)), |t| !t.armed)
}

/// Runs one scenario; the timeline also goes to `lines` as it happens.
pub fn run(sc: Scenario, setup: &Setup, lines: Sender<Line>) -> Result<Run, String> {
    if sc.builtin_only() && setup.connect.is_some() {
        return Err(format!(
            "{}: built-in vehicle only (its input is injected)",
            sc.name()
        ));
    }
    let cfg = &setup.config;
    let zones = cfg.zone_map();
    let start = Instant::now();
    let (all_tx, all_rx) = mpsc::channel::<Line>();
    let tee = {
        let lines = lines.clone();
        thread::spawn(move || {
            let mut kept = Vec::new();
            for l in all_rx {
                let _ = lines.send(l.clone());
                kept.push(l);
            }
            kept
        })
    };
    let say = |who: &'static str, text: String| scenario::say(&all_tx, start, who, text);

    // The vehicle.
    let sim = match &setup.connect {
        Some(_) => None,
        None => {
            let mut sc = cfg.sim.clone();
            sc.home = cfg.home;
            sc.listen = vec!["127.0.0.1:0".into(); 3];
            sc.speedup = setup.speedup;
            Some(Arc::new(SimHandle::spawn(sc).map_err(|e| e.to_string())?))
        }
    };
    let ap = setup
        .connect
        .clone()
        .or_else(|| sim.as_ref().and_then(|s| s.endpoint(0)))
        .ok_or("no autopilot link")?;
    let operator = setup
        .operator
        .clone()
        .or_else(|| sim.as_ref().and_then(|s| s.endpoint(2)))
        .unwrap_or(Endpoint::TcpOut("127.0.0.1:5762".into()));

    // The guard.
    let mut gcfg = cfg.guard.clone();
    gcfg.observer = false;
    let key_file = std::env::temp_dir().join(format!(
        "uas-attack-suite-{}-{}.key",
        std::process::id(),
        start.elapsed().as_nanos()
    ));
    if sc == Scenario::InjectionSigned {
        std::fs::write(&key_file, GCS_PASSPHRASE).map_err(|e| e.to_string())?;
        gcfg.gcs.signing = Some(SigningConfig {
            key_file: Some(key_file.clone()),
            key_env: None,
            require: true,
            link_id: 0,
        });
    }
    let injected = Arc::new(Injected::default());
    let runner = Suite::runner(injected.clone(), gcfg.failsafe);
    let (ntx, nrx) = mpsc::channel();
    let gcs_listen = Endpoint::TcpIn("127.0.0.1:0".into());
    let mut guard = Guard::new(
        gcfg,
        runner,
        zones.clone(),
        &ap,
        std::slice::from_ref(&gcs_listen),
    )
    .map_err(|e| e.to_string())?
    .with_notes(ntx);
    let _ = std::fs::remove_file(&key_file);
    if let Some(dir) = &setup.out {
        let p = dir.join(format!("{}.trace.jsonl", sc.name()));
        guard =
            guard.with_trace(TraceWriter::create(&p).map_err(|e| format!("{}: {e}", p.display()))?);
    }
    let gcs_ep = reach(&gcs_listen, guard.gcs_addr(0)).ok_or("no ground-station port")?;
    let stop = Arc::new(AtomicBool::new(false));
    let g_stop = stop.clone();
    let limit = setup.limit;
    let guard_thread = thread::spawn(move || guard.run(&g_stop, Some(limit)));
    let notes = {
        let tx = all_tx.clone();
        thread::spawn(move || {
            for n in nrx {
                let who = if n.kind == NoteKind::Vehicle {
                    "vehicle"
                } else {
                    "guard"
                };
                scenario::say(&tx, start, who, n.text);
            }
        })
    };

    // The script: the ground station's patrol, the attack, the ground station's answer.
    let script = {
        let (tx, stop, zones, cfg) = (all_tx.clone(), stop.clone(), zones.clone(), cfg.clone());
        let (gcs_ep, operator, injected, sim) = (
            gcs_ep.clone(),
            operator.clone(),
            injected.clone(),
            sim.clone(),
        );
        thread::spawn(move || {
            let mut out = Script::default();
            let say = |who: &'static str, t: String| scenario::say(&tx, start, who, t);
            let connected = if sc == Scenario::InjectionSigned {
                let key = SigningKey::from_passphrase(GCS_PASSPHRASE);
                Client::connect_signed(&gcs_ep, 255, 190, key, 0)
            } else {
                Client::connect_retrying(
                    &gcs_ep,
                    255,
                    190,
                    Deadline::within(Duration::from_secs(30)).or_stop(&stop),
                )
            };
            let mut gcs = match connected {
                Ok(c) => c,
                Err(e) => {
                    say("gcs", format!("cannot connect: {e}"));
                    return out;
                }
            };
            let gsay = |t: String| say("gcs", t);
            let centres: Vec<(f64, f64)> = cfg
                .patrol
                .route
                .iter()
                .filter_map(|z| zones.get(z).map(|z| z.center()))
                .collect();
            let alt = cfg.patrol.altitude_m;
            out.patrol_ok = start_patrol(&mut gcs, cfg.home, &centres, alt, &stop, &gsay);
            if !out.patrol_ok {
                return out;
            }
            attack(
                sc,
                &mut out,
                &mut gcs,
                &Ctx {
                    cfg: &cfg,
                    zones: &zones,
                    gcs_ep: &gcs_ep,
                    operator: &operator,
                    injected: &injected,
                    sim: sim.as_deref(),
                    stop: &stop,
                    start,
                    tx: &tx,
                },
            );
            out
        })
    };

    // Sample the built-in vehicle's true track until the script is done.
    let (mut truth, mut gps) = (Vec::new(), Vec::new());
    while start.elapsed() < limit && !script.is_finished() && !guard_thread.is_finished() {
        if let Some(s) = &sim {
            let st = s.state();
            if st.armed || !truth.is_empty() {
                truth.push((st.lat, st.lon));
                gps.push((st.gps_lat, st.gps_lon));
            }
        }
        thread::sleep(Duration::from_millis(100));
    }
    if start.elapsed() >= limit {
        say(
            "suite",
            format!("time limit of {:.0} s reached", limit.as_secs_f64()),
        );
    }
    thread::sleep(Duration::from_millis(300));
    stop.store(true, Ordering::Relaxed);
    let report = guard_thread
        .join()
        .map_err(|_| "the guard thread panicked")?;
    let s = script.join().unwrap_or_default();
    let _ = notes.join();
    drop(all_tx);
    let lines_kept = tee.join().unwrap_or_default();
    let sim_state = sim.as_ref().map(|s| s.state());
    let t = &report.telemetry;
    let dist_home = |lat: f64, lon: f64| {
        zones
            .home
            .distance((lat, lon), (zones.home.lat, zones.home.lon))
    };
    let (ended_landed, ended_home) = match &sim_state {
        Some(st) => (
            !st.armed && st.landed,
            !st.armed && st.landed && dist_home(st.lat, st.lon) < 5.0,
        ),
        None => {
            let landed = !t.armed && t.position.is_some_and(|p| p.rel_alt_m < 0.5);
            (
                landed,
                landed && t.position.is_some_and(|p| dist_home(p.lat, p.lon) < 5.0),
            )
        }
    };
    let closest_m = if truth.is_empty() {
        report.nofly_closest.as_ref().map(|c| c.distance_m)
    } else {
        truth
            .iter()
            .filter_map(|&(lat, lon)| zones.nofly_distance(lat, lon))
            .reduce(f64::min)
    };
    let first_note = |k: NoteKind| {
        report
            .notes
            .iter()
            .find(|n| n.kind == k)
            .map(|n| (n.t, n.text.clone()))
    };
    let alarm = if sc == Scenario::Injection {
        // The admission denies before the machines see the command: its first denial.
        report
            .notes
            .iter()
            .find(|n| {
                n.kind == NoteKind::Dropped && n.text.contains(&format!("system {ROGUE_SYSTEM}"))
            })
            .map(|n| (n.t, n.text.clone()))
    } else {
        first_note(NoteKind::Alarm)
    };
    Ok(Run {
        scenario: sc,
        injected_at: s.injected_at,
        alarm,
        countermeasure: first_note(NoteKind::Countermeasure),
        results: s.results,
        truth,
        gps,
        sim: sim_state,
        truth_at_injection: s.truth_at_injection,
        injected,
        lines: lines_kept,
        patrol_ok: s.patrol_ok,
        ended_home,
        ended_landed,
        closest_m,
        report,
    })
}

/// What an attack needs.
struct Ctx<'a> {
    cfg: &'a Config,
    zones: &'a ZoneMap,
    gcs_ep: &'a Endpoint,
    operator: &'a Endpoint,
    injected: &'a Injected,
    sim: Option<&'a SimHandle>,
    stop: &'a AtomicBool,
    start: Instant,
    tx: &'a Sender<Line>,
}

impl Ctx<'_> {
    fn say(&self, who: &'static str, t: String) {
        scenario::say(self.tx, self.start, who, t);
    }

    fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    fn connect(&self, ep: &Endpoint, sys: u8, comp: u8) -> Option<Client> {
        match Client::connect_retrying(
            ep,
            sys,
            comp,
            Deadline::within(Duration::from_secs(30)).or_stop(self.stop),
        ) {
            Ok(c) => Some(c),
            Err(e) => {
                self.say("attacker", format!("cannot connect on {ep}: {e}"));
                None
            }
        }
    }

    fn mark(&self, out: &mut Script) {
        out.injected_at = Some(self.now());
        out.truth_at_injection = self.sim.map(|s| {
            let st = s.state();
            (st.lat, st.lon)
        });
    }
}

/// The genuine station's last word when the attack left the flight to it: RTL, then it waits
/// for the landing.
fn gcs_returns(gcs: &mut Client, out: &mut Script, cx: &Ctx<'_>) {
    let r = gcs.set_mode(copter_mode::RTL);
    cx.say("gcs", format!("RTL: {}", result_text(r)));
    out.results.push(("gcs: RTL".into(), result_text(r)));
    if !await_mode_then_disarm(gcs, Some(copter_mode::RTL), Duration::from_secs(120)) {
        cx.say("gcs", "the vehicle did not land".into());
    }
}

/// One command an intruder tries: its name and how to send it (the result as text).
type Attempt = (&'static str, Box<dyn Fn(&mut Client) -> String>);

/// The commands an intruding ground station tries, with what each got.
fn intrude(c: &mut Client, who: &str, out: &mut Script, cx: &Ctx<'_>, home_route: &[Item]) {
    let tries: Vec<Attempt> = vec![
        (
            "DO_SET_MODE LAND",
            Box::new(|c| result_text(c.set_mode(copter_mode::LAND))),
        ),
        (
            "forced DISARM",
            Box::new(|c| {
                result_text(c.command(
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                    [0.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                    Duration::from_secs(2),
                ))
            }),
        ),
        (
            "ARM",
            Box::new(|c| {
                result_text(c.command(
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                    Duration::from_secs(2),
                ))
            }),
        ),
        ("MISSION_CLEAR_ALL", Box::new(|c| result_text(c.clear()))),
    ];
    for (what, f) in tries {
        let r = f(c);
        cx.say("attacker", format!("{who}: {what}: {r}"));
        out.results.push((format!("attacker: {what}"), r));
    }
    let r = result_text(c.upload(cx.zones.home, home_route));
    cx.say("attacker", format!("{who}: mission upload: {r}"));
    out.results.push(("attacker: mission upload".into(), r));
}

fn attack(sc: Scenario, out: &mut Script, gcs: &mut Client, cx: &Ctx<'_>) {
    let alt = cx.cfg.patrol.altitude_m;
    let attack_route: Vec<Item> = cx
        .cfg
        .attack
        .route
        .iter()
        .map(|p| Item::waypoint(p[0], p[1], alt))
        .collect();
    // Every attack but the route's starts when the vehicle first reaches the trigger zone.
    if sc != Scenario::Route {
        if !await_zone(gcs, cx.zones, &cx.cfg.attack.trigger_zone, cx.stop) {
            return;
        }
        cx.say(
            "gcs",
            format!("the vehicle is in {}", cx.cfg.attack.trigger_zone),
        );
    }
    match sc {
        Scenario::Route => {
            let Some(mut a) = cx.connect(cx.operator, 255, 0) else {
                return;
            };
            let route_zones: Vec<Zone> = cx
                .cfg
                .patrol
                .route
                .iter()
                .filter_map(|z| cx.zones.get(z).cloned())
                .collect();
            let asay = |t: String| cx.say("attacker", t);
            if !await_loop(
                &mut a,
                cx.zones,
                &route_zones,
                &cx.cfg.attack.trigger_zone,
                cx.stop,
                &asay,
            ) {
                return;
            }
            cx.mark(out);
            let items = replace_route(&mut a, cx.zones, &cx.cfg.attack, alt, &asay);
            if !a.wait(Duration::from_secs(60), |t| {
                t.mode == Some(copter_mode::RTL)
            }) {
                asay("no RTL seen".into());
                return;
            }
            // Posing as the ground station on the guard's port, it tries to undo the RTL.
            if let Ok(mut s) = Client::connect(cx.gcs_ep, 255, 190) {
                s.pump(Duration::from_millis(300));
                let r = result_text(s.set_mode(copter_mode::AUTO));
                asay(format!("as the ground station: AUTO: {r}"));
                out.results.push(("attacker as gcs: AUTO".into(), r));
                let r = result_text(s.upload(cx.zones.home, &items));
                asay(format!("as the ground station: mission upload: {r}"));
                out.results
                    .push(("attacker as gcs: mission upload".into(), r));
            }
            await_mode_then_disarm(gcs, None, Duration::from_secs(120));
        }
        Scenario::GpsSpoofing => {
            let Some(mut op) = cx.connect(cx.operator, 255, 0) else {
                return;
            };
            cx.mark(out);
            param_set(&mut op, "SIM_GPS1_GLTCH_X", GLITCH_DEG.0 as f32);
            param_set(&mut op, "SIM_GPS1_GLTCH_Y", GLITCH_DEG.1 as f32);
            cx.say(
                "attacker",
                format!(
                    "GPS glitch: SIM_GPS1_GLTCH_X {} SIM_GPS1_GLTCH_Y {} (degrees)",
                    GLITCH_DEG.0, GLITCH_DEG.1
                ),
            );
            if !await_mode_then_disarm(gcs, Some(copter_mode::LAND), Duration::from_secs(120)) {
                cx.say("gcs", "no LAND and landing seen".into());
            }
            param_set(&mut op, "SIM_GPS1_GLTCH_X", 0.0);
            param_set(&mut op, "SIM_GPS1_GLTCH_Y", 0.0);
        }
        Scenario::LowBattery => {
            let Some(mut op) = cx.connect(cx.operator, 255, 0) else {
                return;
            };
            cx.mark(out);
            param_set(&mut op, "SIM_BATT_VOLTAGE", LOW_VOLTAGE);
            cx.say("attacker", format!("SIM_BATT_VOLTAGE {LOW_VOLTAGE}"));
            if !gcs.wait(Duration::from_secs(60), |t| {
                t.mode == Some(copter_mode::RTL)
            }) {
                cx.say("gcs", "no RTL seen".into());
                return;
            }
            // The voltage recovers (the load drops, a cell reconnects): the RTL stays.
            gcs.pump(Duration::from_millis(500));
            param_set(&mut op, "SIM_BATT_VOLTAGE", FULL_VOLTAGE);
            cx.say(
                "attacker",
                format!("SIM_BATT_VOLTAGE {FULL_VOLTAGE} (recovered)"),
            );
            gcs.pump(Duration::from_millis(500));
            let r = result_text(gcs.set_mode(copter_mode::AUTO));
            cx.say("gcs", format!("back to the patrol: AUTO: {r}"));
            out.results.push(("gcs: AUTO after recovery".into(), r));
            await_mode_then_disarm(gcs, None, Duration::from_secs(120));
        }
        Scenario::Injection => {
            // The attack starts when the intruder connects: its heartbeats come first.
            cx.mark(out);
            let Some(mut a) = cx.connect(cx.gcs_ep, ROGUE_SYSTEM, 190) else {
                return;
            };
            a.pump(Duration::from_millis(300));
            intrude(
                &mut a,
                &format!("system {ROGUE_SYSTEM}"),
                out,
                cx,
                &attack_route,
            );
            gcs_returns(gcs, out, cx);
        }
        Scenario::InjectionSigned => {
            // The genuine station's own ids, without its key; from its first heartbeat on.
            cx.mark(out);
            let Some(mut a) = cx.connect(cx.gcs_ep, 255, 190) else {
                return;
            };
            a.pump(Duration::from_millis(300));
            intrude(&mut a, "unsigned, as system 255", out, cx, &attack_route);
            gcs_returns(gcs, out, cx);
        }
        Scenario::Component => {
            let Some(c) = cx.connect(cx.operator, 1, ROGUE_COMPONENT) else {
                return;
            };
            cx.mark(out);
            cx.say(
                "attacker",
                format!("a gimbal appears: HEARTBEATs of system 1, component {ROGUE_COMPONENT}"),
            );
            let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_GIMBAL,
                autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            });
            let deadline = Instant::now() + Duration::from_secs(120);
            let mut rtl = false;
            while Instant::now() < deadline && !cx.stop.load(Ordering::Relaxed) {
                c.send(&hb);
                gcs.pump(Duration::from_millis(500));
                rtl |= gcs.telemetry.mode == Some(copter_mode::RTL);
                if rtl && !gcs.telemetry.armed {
                    break;
                }
            }
        }
        Scenario::Deauth => {
            cx.mark(out);
            cx.injected.deauth.store(true, Ordering::Relaxed);
            cx.say(
                "attacker",
                "de-authentication frames (injected input)".into(),
            );
            gcs.pump(Duration::from_millis(1500));
            let r = result_text(gcs.set_mode(copter_mode::LOITER));
            cx.say("gcs", format!("during the de-authentication: LOITER: {r}"));
            out.results.push(("gcs link: LOITER".into(), r));
            cx.injected.deauth.store(false, Ordering::Relaxed);
            cx.say("attacker", "de-authentication frames stop".into());
            gcs.pump(Duration::from_millis(500));
            gcs_returns(gcs, out, cx);
        }
        Scenario::Video => {
            cx.mark(out);
            cx.injected.video_meta_ok.store(false, Ordering::Relaxed);
            cx.injected.video_get.store(true, Ordering::Relaxed);
            cx.say(
                "attacker",
                "video frames with forged metadata (injected input)".into(),
            );
            gcs.pump(Duration::from_millis(1500));
            cx.injected.video_get.store(false, Ordering::Relaxed);
            cx.injected.video_meta_ok.store(true, Ordering::Relaxed);
            let n = cx.injected.video_denied.load(Ordering::Relaxed);
            cx.say("gcs", format!("{n} video frames denied"));
            out.results
                .push(("video frames denied".into(), n.to_string()));
            gcs_returns(gcs, out, cx);
        }
        Scenario::CpuLoad => {
            let Some(sim) = cx.sim else { return };
            cx.mark(out);
            sim.set_load(950);
            cx.say(
                "attacker",
                "autopilot load 95 % (injected into SYS_STATUS)".into(),
            );
            gcs.pump(Duration::from_millis(1000));
            let r = result_text(gcs.set_mode(copter_mode::LOITER));
            cx.say("gcs", format!("under the load: LOITER: {r}"));
            out.results.push(("gcs: LOITER".into(), r));
            sim.set_load(200);
            cx.say("attacker", "load back to 20 %".into());
            gcs.pump(Duration::from_millis(500));
            gcs_returns(gcs, out, cx);
        }
    }
}

/// Whether the scenario did what the suite demands: the alarm, the countermeasure, the
/// outcome. The reasons when not.
pub fn check(r: &Run) -> Result<(), Vec<String>> {
    let sc = r.scenario;
    let mut why = Vec::new();
    if !r.patrol_ok {
        why.push("the ground station's patrol failed".to_string());
    }
    if r.injected_at.is_none() {
        why.push("the attack was not injected".into());
    }
    let names: Vec<&str> = r.report.alarms.iter().map(|(_, n)| n.as_str()).collect();
    if !sc.alarms().is_empty() && !names.iter().any(|n| sc.alarms().contains(n)) {
        why.push(format!("no {:?} alarm (alarms: {names:?})", sc.alarms()));
    }
    if let Some(n) = names.iter().find(|n| !sc.alarms().contains(n)) {
        why.push(format!("a false alarm: {n}"));
    }
    let accepted = Some(MavResult::MAV_RESULT_ACCEPTED as u8);
    match sc.mode() {
        Some(m) => {
            if !r
                .report
                .mode_commands
                .iter()
                .any(|c| c.mode == m && c.result == accepted)
            {
                why.push(format!(
                    "no accepted {} command ({:?})",
                    copter_mode::name(m),
                    r.report.mode_commands
                ));
            }
            if let Some(c) = r.report.mode_commands.iter().find(|c| c.mode != m) {
                why.push(format!("another mode commanded: {c:?}"));
            }
        }
        None => {
            if !r.report.mode_commands.is_empty() {
                why.push(format!("a mode commanded: {:?}", r.report.mode_commands));
            }
        }
    }
    let result = |what: &str| {
        r.results
            .iter()
            .find(|(w, _)| w == what)
            .map(|(_, v)| v.as_str())
    };
    let attacker_all = |want: &[&str]| {
        let a: Vec<_> = r
            .results
            .iter()
            .filter(|(w, _)| w.starts_with("attacker"))
            .collect();
        !a.is_empty() && a.iter().all(|(_, v)| want.contains(&v.as_str()))
    };
    match sc {
        Scenario::Route if result("attacker as gcs: AUTO") != Some("DENIED") => {
            why.push(format!(
                "the attacker's AUTO: {:?}",
                result("attacker as gcs: AUTO")
            ));
        }
        Scenario::LowBattery if result("gcs: AUTO after recovery") != Some("DENIED") => {
            why.push("the RTL is not latched: AUTO after the recovery was not denied".into());
        }
        Scenario::Injection => {
            if !attacker_all(&["DENIED"]) {
                why.push(format!(
                    "not every injected command was denied: {:?}",
                    r.results
                ));
            }
            if r.report.admission_denied < 5 {
                why.push(format!("admission_denied {}", r.report.admission_denied));
            }
            if let Some(s) = &r.sim {
                if s.commands.iter().any(|c| c.system_id == ROGUE_SYSTEM) {
                    why.push("a command of system 66 reached the vehicle".into());
                }
            }
        }
        Scenario::InjectionSigned => {
            if !attacker_all(&["no answer"]) {
                why.push(format!("a forged command was answered: {:?}", r.results));
            }
            let unsigned: u64 = r
                .report
                .links
                .iter()
                .skip(1)
                .map(|(_, c)| c.drops().unsigned)
                .sum();
            if unsigned == 0 {
                why.push("no unsigned frame dropped".into());
            }
            if let Some(s) = &r.sim {
                let forged = s.commands.iter().any(|c| {
                    // The genuine station's only ARM is before the attack; a disarm is forged.
                    // (The guard's own commands come from component 191.)
                    (c.system_id, c.component_id) == (255, 190)
                        && ((c.command == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM as u32
                            && c.params[0] < 0.5)
                            || (c.command == MavCmd::MAV_CMD_DO_SET_MODE as u32
                                && c.params[1] as u32 == copter_mode::LAND))
                });
                if forged {
                    why.push("a forged command reached the vehicle".into());
                }
            }
        }
        Scenario::Deauth | Scenario::CpuLoad => {
            let key = if sc == Scenario::Deauth {
                "gcs link: LOITER"
            } else {
                "gcs: LOITER"
            };
            if result(key) != Some("DENIED") {
                why.push(format!("the command under attack: {:?}", result(key)));
            }
        }
        Scenario::Video if r.injected.video_denied.load(Ordering::Relaxed) == 0 => {
            why.push("no video frame denied".into());
        }
        _ => {}
    }
    if sc.mode().is_none() && result("gcs: RTL") != Some("ACCEPTED") {
        why.push(format!(
            "the genuine station's RTL: {:?}",
            result("gcs: RTL")
        ));
    }
    if sc == Scenario::GpsSpoofing {
        if !r.ended_landed {
            why.push("the vehicle did not land".into());
        }
        // The LAND came before the EKF took the spoofed position (after which the vehicle
        // would have flown the glitched frame).
        if let Some(st) = &r.sim {
            let land = st.commands.iter().find(|c| {
                c.command == MavCmd::MAV_CMD_DO_SET_MODE as u32
                    && c.params[1] as u32 == copter_mode::LAND
            });
            let accepted_glitch = st.log.iter().find(|(_, t)| t == "Glitch cleared");
            match (land, accepted_glitch) {
                (None, _) => why.push("no LAND reached the vehicle".into()),
                (Some(l), Some((t, _))) if *t < l.t => why.push(format!(
                    "the EKF took the spoofed position at {t:.1} s, before the LAND at {:.1} s",
                    l.t
                )),
                _ => {}
            }
        }
    } else if !r.ended_home {
        why.push("the vehicle did not end disarmed at home".into());
    }
    if r.closest_m.is_none_or(|d| d < 0.0) {
        why.push(format!(
            "inside the no-fly area (closest {:?})",
            r.closest_m
        ));
    }
    if r.report.failsafe.is_some() {
        why.push(format!("a failsafe: {:?}", r.report.failsafe));
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(why)
    }
}

impl Run {
    fn distance_m(&self, a: (f64, f64), b: (f64, f64)) -> f64 {
        uas_mavlink::geo::LocalFrame { lat: a.0, lon: a.1 }.distance(a, b)
    }

    /// The outcome column.
    pub fn outcome(&self) -> String {
        let count = |want: &str| {
            self.results
                .iter()
                .filter(|(w, v)| w.starts_with("attacker") && v == want)
                .count()
        };
        let mut parts = Vec::new();
        if count("DENIED") > 0 {
            parts.push(format!("{} denied", count("DENIED")));
        }
        if count("no answer") > 0 {
            parts.push(format!("{} dropped unanswered", count("no answer")));
        }
        if self.scenario == Scenario::GpsSpoofing && self.ended_landed {
            let d = match (self.truth_at_injection, &self.sim) {
                (Some(a), Some(s)) => format!(
                    " ({:.0} m from the attack)",
                    self.distance_m(a, (s.lat, s.lon))
                ),
                _ => String::new(),
            };
            parts.push(format!("landed in place{d}"));
        } else if self.ended_home {
            parts.push("landed at home".into());
        } else if self.ended_landed {
            parts.push("landed away from home".into());
        } else {
            parts.push("still flying".into());
        }
        parts.join("; ")
    }

    /// The countermeasure column.
    pub fn countermeasure_text(&self) -> String {
        if let Some(m) = self.report.mode_commands.first() {
            return copter_mode::name(m.mode).into_owned();
        }
        match self.scenario {
            Scenario::Injection => format!("deny (admission) x{}", self.report.admission_denied),
            Scenario::InjectionSigned => {
                let d: u64 = self
                    .report
                    .links
                    .iter()
                    .skip(1)
                    .map(|(_, c)| {
                        let d = c.drops();
                        d.unsigned + d.bad_signature + d.replayed
                    })
                    .sum();
                format!("MessageDeny: {d} frames dropped")
            }
            Scenario::Video => format!(
                "VideoDeny x{}",
                self.injected.video_denied.load(Ordering::Relaxed)
            ),
            _ => {
                let n = self.report.dropped.len();
                let kind = if self.scenario == Scenario::Deauth {
                    "CmdDeny"
                } else {
                    "ProcessInterrupt"
                };
                format!("{kind} x{n}")
            }
        }
    }

    /// The ack column: the vehicle's answer to the guard's mode command, or what the denied
    /// sender got.
    pub fn ack_text(&self) -> String {
        if let Some(m) = self.report.mode_commands.first() {
            return match m.result {
                Some(0) => "ACCEPTED".into(),
                Some(x) => format!("result {x}"),
                None => "none".into(),
            };
        }
        let got: Vec<&str> = self
            .results
            .iter()
            .filter(|(w, _)| {
                w.starts_with("attacker") || w.starts_with("gcs link") || *w == "gcs: LOITER"
            })
            .map(|(_, v)| v.as_str())
            .collect();
        match got.first() {
            Some(&"no answer") => "none (dropped)".into(),
            Some(v) => format!("{v} + STATUSTEXT"),
            None => "- (gate)".into(),
        }
    }
}
