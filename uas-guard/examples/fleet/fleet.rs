//! The fleet: N built-in vehicles, each with its own guard (the attack suite's monitor and
//! actuator), its own signed ground station and its own patrol area, in one process; every
//! vehicle broadcasts its position to the others through their guards over signed fleet
//! links (a key per link and direction). One node may be compromised: it sends forged
//! position reports and commands to the others. Shared by the example's `main` and the CI
//! test (`tests/fleet.rs`).
//!
//! Identities: on its own MAVLink network (autopilot, guard, ground station) every vehicle
//! keeps system 1 (the scripted ground station addresses system 1); on the fleet links the
//! companion of vehicle `i` speaks as system [`fleet_system`]`(i)` = 101 + i.
//!
//! Keys: the ground-station link of vehicle `i` has its own key; the fleet link from vehicle
//! `j` to the guard of vehicle `k` has its own key `K(j->k)`, known to `j` (which signs with
//! it) and to `k`'s guard (which requires it) only. The example derives the keys from a
//! passphrase with a per-run nonce; a deployment provisions random keys.

#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use uas_guard::guard::{Guard, GuardReport, NoteKind};
use uas_guard::zones::{Zone, ZoneMap};
use uas_mavlink::frame::{LinkDrops, MavHeader, MavMessage};
use uas_mavlink::geo::LocalFrame;
use uas_mavlink::link::{Endpoint, Link, LinkEvent, LinkOptions};
use uas_mavlink::mavlink::dialects::ardupilotmega::{
    MavCmd, COMMAND_LONG_DATA, GLOBAL_POSITION_INT_DATA,
};
use uas_mavlink::policy::{LinkPolicy, Rate, Signer, SigningConfig, SigningKey};
use uas_mavlink::telemetry::copter_mode;
use uas_sim::{SimHandle, SimState};

use crate::client::{Client, Deadline};
use crate::scenario::{self, await_loop, reach, start_patrol, Config, Line};
use crate::suite::{Injected, Suite};

/// The ground stations' system id (each on its own vehicle's network).
pub const GCS_SYSTEM: u8 = 255;
/// The companion computer's component id on the fleet links (MAV_COMP_ID_ONBOARD_COMPUTER).
pub const FLEET_COMPONENT: u8 = 191;
/// Distance between the vehicles' homes (a grid), metres: the patrol ring reaches about
/// 160 m from home, so the areas never overlap.
pub const SPACING_M: f64 = 500.0;
/// A report of vehicle `j` further than this from `j`'s home did not come from `j`, metres.
pub const AREA_RADIUS_M: f64 = 250.0;
/// How often a companion broadcasts its position (and the compromised one its forgeries).
pub const BROADCAST_PERIOD: Duration = Duration::from_millis(200);

/// Vehicle `i`'s system id on the fleet links.
pub fn fleet_system(i: usize) -> u8 {
    101 + i as u8
}

/// The tag of vehicle `i` in the timeline.
pub fn tag(i: usize) -> String {
    format!("V{}", i + 1)
}

/// The fleet's ArduCopter SITL instances: vehicle `i` is instance `first + i`, its SERIAL0
/// (the guard's autopilot link) at `host:port + 10 i`, its SERIAL1 (the companion's
/// telemetry link) at `host:port + 10 i + 2`, as SITL's `-I` numbers its ports.
#[derive(Clone, Debug)]
pub struct Sitl {
    /// The host SITL listens on (127.0.0.1 inside the `sitl` network namespace).
    pub host: String,
    /// SERIAL0's port of the first vehicle's instance.
    pub port: u16,
}

impl Sitl {
    /// `tcpout:HOST:PORT`: the first vehicle's SERIAL0.
    pub fn parse(s: &str) -> Result<Sitl, String> {
        let rest = s
            .strip_prefix("tcpout:")
            .or_else(|| s.strip_prefix("tcp:"))
            .ok_or(format!("--sitl `{s}`: expected tcpout:HOST:PORT"))?;
        let (host, port) = rest
            .rsplit_once(':')
            .ok_or(format!("--sitl `{s}`: expected tcpout:HOST:PORT"))?;
        let port = port
            .parse::<u16>()
            .ok()
            .filter(|p| *p > 0)
            .ok_or(format!("--sitl `{s}`: `{port}` is not a port"))?;
        Ok(Sitl {
            host: host.to_string(),
            port,
        })
    }

    fn port_of(&self, i: usize, serial: u16) -> Result<u16, String> {
        u16::try_from(u32::from(self.port) + 10 * i as u32 + u32::from(serial))
            .map_err(|_| format!("{}: its SITL port is beyond 65535", tag(i)))
    }

    /// Vehicle `i`'s SERIAL0: the guard's autopilot link.
    pub fn autopilot(&self, i: usize) -> Result<Endpoint, String> {
        Ok(Endpoint::TcpOut(format!(
            "{}:{}",
            self.host,
            self.port_of(i, 0)?
        )))
    }

    /// Vehicle `i`'s SERIAL1: its companion's telemetry (SITL opens it once SERIAL0 is
    /// connected).
    pub fn telemetry(&self, i: usize) -> Result<Endpoint, String> {
        Ok(Endpoint::TcpOut(format!(
            "{}:{}",
            self.host,
            self.port_of(i, 2)?
        )))
    }
}

/// The `--home` argument SITL needs for vehicle `i` of `n` so that it starts at its home in
/// the fleet's grid (altitude 584 m and heading 353, as run-sitl's default home).
pub fn sitl_home_arg(cfg: &Config, i: usize, n: usize) -> String {
    let (north, east) = offset(i, n);
    let (lat, lon) = cfg.home.to_geo(east, north);
    format!("--home {lat:.7},{lon:.7},584,353")
}

/// A vehicle's newest state as its companion knows it: from the built-in vehicle, or from
/// the autopilot's telemetry on SITL's SERIAL1.
#[derive(Clone, Copy, Debug, Default)]
pub struct Fix {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Altitude above home, metres.
    pub rel_alt_m: f64,
    /// Armed.
    pub armed: bool,
    /// The flight mode (ArduCopter's number), when known.
    pub mode: Option<u32>,
    /// Milliseconds since the vehicle booted (built-in: simulated time), as reported.
    pub time_boot_ms: u32,
}

/// Where and how to run.
#[derive(Clone, Debug)]
pub struct FleetSetup {
    /// The secure patrol's config (zones around home, patrol, guard, sim), shifted per vehicle.
    pub config: Config,
    /// How many vehicles (at most 32).
    pub vehicles: usize,
    /// The compromised node (index), if one.
    pub compromised: Option<usize>,
    /// Simulated seconds per second.
    pub speedup: f64,
    /// Give up after this long.
    pub limit: Duration,
    /// ArduCopter SITL instances instead of the built-in vehicles (`speedup` is then
    /// SITL's, set where SITL is started).
    pub sitl: Option<Sitl>,
}

/// What the compromised node sent, per kind (to all its victims together).
#[derive(Debug, Default)]
pub struct Forgeries {
    /// Position reports claiming another vehicle's identity, signed with its own key on its
    /// own link (the link admits only its own system id).
    pub impersonated_own_key: AtomicU64,
    /// The same on the link of the vehicle it claims to be, signed with its own key (the
    /// wrong key for that link).
    pub wrong_key: AtomicU64,
    /// The same on the link of the vehicle it claims to be, unsigned.
    pub unsigned: AtomicU64,
    /// Commands (DO_SET_MODE LAND) on its own link, which carries position reports only.
    pub commands: AtomicU64,
    /// Its own position reports, under its own identity (allowed: what it can still do).
    pub own_reports: AtomicU64,
}

/// One vehicle's run.
#[derive(Debug)]
pub struct VehicleRun {
    /// Index in the fleet (from 0).
    pub index: usize,
    /// The compromised node.
    pub compromised: bool,
    /// Its zones (the config's, shifted to its area).
    pub zones: ZoneMap,
    /// Its guard's report.
    pub report: GuardReport,
    /// CPU seconds of the guard's loop thread (Linux; `None` elsewhere).
    pub guard_cpu_s: Option<f64>,
    /// Wall seconds the guard's loop ran.
    pub guard_wall_s: f64,
    /// The built-in vehicle at the end (`None` for a SITL vehicle).
    pub sim: Option<SimState>,
    /// Its last state as its companion saw it (the built-in vehicle's, or SITL's telemetry).
    pub last: Option<Fix>,
    /// Its true track (lat, lon), sampled every 100 ms while armed (SITL: as the autopilot
    /// reports it on SERIAL1).
    pub truth: Vec<(f64, f64)>,
    /// The ground station flew the patrol (upload, arm, take-off, AUTO).
    pub patrol_ok: bool,
    /// It flew one full loop of the patrol and reached its first zone again.
    pub looped: bool,
    /// It ended disarmed, landed, within 5 m of home.
    pub ended_home: bool,
    /// Position reports its companion sent to the others.
    pub reports_sent: u64,
    /// Frames its companion received from the others' guards (none: the fleet links are
    /// inbound only, `GuardConfig::inbound_only_links`).
    pub frames_back: u64,
}

impl VehicleRun {
    /// The drops of its fleet links (every ground-station link but the first), summed.
    pub fn fleet_drops(&self) -> LinkDrops {
        let mut d = LinkDrops::default();
        // links[0] is the autopilot's, links[1] the ground station's.
        for (_, c) in self.report.links.iter().skip(2) {
            d.add(&c.drops());
        }
        d
    }

    /// The tick rate its guard held while the vehicle reported its position: ticks per
    /// second between the first and the last point of the guard's track.
    pub fn tick_rate(&self) -> Option<f64> {
        let (a, b) = (self.report.track.first()?, self.report.track.last()?);
        (b.t > a.t).then(|| (b.tick - a.tick) as f64 / (b.t - a.t))
    }

    /// Frames of vehicle `from` its guard passed on `from`'s fleet link: received with a
    /// valid checksum and not dropped by the link's policy (what reached the autopilot;
    /// SITL's substitute for the built-in vehicle's `SimState::traffic`).
    pub fn passed_from(&self, from: usize) -> u64 {
        let Some((_, c)) = self.report.links.get(1 + fleet_link(self.index, from)) else {
            return 0;
        };
        c.frames.saturating_sub(c.drops().total())
    }

    /// When (seconds since the start) its guard first raised the P11 alarm.
    pub fn p11_alarm_at(&self) -> Option<f64> {
        self.report
            .notes
            .iter()
            .find(|n| n.kind == NoteKind::Alarm && n.text.contains("SwarmComAttack"))
            .map(|n| n.t)
    }
}

/// One line of the fleet's timeline.
#[derive(Clone, Debug)]
pub struct FleetLine {
    /// Seconds since the start.
    pub t: f64,
    /// The vehicle (`V1`..).
    pub vehicle: String,
    /// Who said it (gcs, guard, vehicle, fleet).
    pub who: &'static str,
    /// What happened.
    pub text: String,
}

/// The whole run.
#[derive(Debug)]
pub struct FleetRun {
    /// Every vehicle, by index.
    pub vehicles: Vec<VehicleRun>,
    /// The timeline, in order.
    pub lines: Vec<FleetLine>,
    /// What the compromised node sent.
    pub forgeries: Arc<Forgeries>,
    /// Wall seconds of the run.
    pub wall_s: f64,
    /// CPU seconds of the process's threads from the start until the patrols were done, by
    /// kind of thread, sampled every 2 s (a thread that ended loses at most its last two
    /// seconds; Linux; zero elsewhere): see [`ThreadCpu`].
    pub threads: ThreadCpu,
    /// CPU seconds of the whole process from the start until the patrols were done (the
    /// set-up included, the shut-down not; Linux).
    pub process_cpu_flight_s: Option<f64>,
    /// CPU seconds of the whole process for the set-up: the vehicles, the guards and their
    /// links up, before the companions and the ground stations start (Linux).
    pub process_cpu_setup_s: Option<f64>,
}

/// CPU seconds by kind of thread (their names), over one run.
#[derive(Clone, Copy, Debug, Default)]
pub struct ThreadCpu {
    /// The guards' loops (`guard-N`): the monitor, the actuator, the admission, the routing.
    pub guards: f64,
    /// The built-in vehicles' physics and MAVLink (`sim-vehicle`).
    pub sims: f64,
    /// Every link's reader and writer threads (`link-*`): the guards', the vehicles', the
    /// ground stations' and the companions'.
    pub links: f64,
    /// Everything else: the companions, the ground stations' scripts, the timeline, the
    /// sampler (the main thread).
    pub other: f64,
}

/// Every thread of the process: id -> (name, CPU seconds) (Linux; empty elsewhere).
fn task_cpu() -> std::collections::HashMap<u64, (String, f64)> {
    let mut out = std::collections::HashMap::new();
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return out;
    };
    for e in dir.flatten() {
        let Some(tid) = e.file_name().to_str().and_then(|s| s.parse::<u64>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        // `tid (name) state ...`: the name as the kernel keeps it (at most 15 bytes).
        let (Some(a), Some(b)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        // The time on a CPU as the scheduler counts it, nanoseconds (`stat`'s utime and stime
        // are sampled at the timer tick and miss threads that wake for microseconds).
        let on_cpu = std::fs::read_to_string(e.path().join("schedstat"))
            .ok()
            .and_then(|t| t.split_whitespace().next()?.parse::<f64>().ok());
        if let Some(ns) = on_cpu {
            out.insert(tid, (stat[a + 1..b].to_string(), ns * 1e-9));
        } else if let Some(cpu) = cpu_fields(&stat) {
            out.insert(tid, (stat[a + 1..b].to_string(), cpu));
        }
    }
    out
}

/// The CPU the threads used between two [`task_cpu`] snapshots, by kind.
fn thread_cpu_since(
    before: &std::collections::HashMap<u64, (String, f64)>,
    after: &std::collections::HashMap<u64, (String, f64)>,
) -> ThreadCpu {
    let mut t = ThreadCpu::default();
    for (tid, (name, cpu)) in after {
        let used = cpu - before.get(tid).map_or(0.0, |b| b.1);
        // Thread names are cut to 15 bytes: `guard-12`, `sim-vehicle`, `link-3-client-1`.
        let slot = if name.starts_with("guard-") {
            &mut t.guards
        } else if name == "sim-vehicle" {
            &mut t.sims
        } else if name.starts_with("link-") {
            &mut t.links
        } else {
            &mut t.other
        };
        *slot += used.max(0.0);
    }
    t
}

/// The config shifted by `(north, east)` metres: home, zones and the attack route.
pub fn shifted(cfg: &Config, north: f64, east: f64) -> Config {
    let mut c = cfg.clone();
    let (lat0, lon0) = cfg.home.to_geo(east, north);
    let (dlat, dlon) = (lat0 - cfg.home.lat, lon0 - cfg.home.lon);
    c.home = LocalFrame {
        lat: lat0,
        lon: lon0,
    };
    c.zones = cfg
        .zones
        .iter()
        .map(|z| Zone {
            points: z
                .points
                .iter()
                .map(|p| [p[0] + dlat, p[1] + dlon])
                .collect(),
            ..z.clone()
        })
        .collect();
    for p in &mut c.attack.route {
        p[0] += dlat;
        p[1] += dlon;
    }
    c
}

/// Vehicle `i`'s offset in a grid of `n`: (north, east) metres.
pub fn offset(i: usize, n: usize) -> (f64, f64) {
    let cols = (n as f64).sqrt().ceil().max(1.0) as usize;
    ((i / cols) as f64 * SPACING_M, (i % cols) as f64 * SPACING_M)
}

/// The fleet link of vehicle `from` at the guard of vehicle `at`: its index among the guard's
/// ground-station links (0 is the ground station's).
pub fn fleet_link(at: usize, from: usize) -> usize {
    1 + if from < at { from } else { from - 1 }
}

fn passphrase(nonce: u128, what: &str) -> String {
    format!("uas-spec fleet example {nonce:x}: {what}")
}

fn signing(path: PathBuf) -> SigningConfig {
    SigningConfig {
        key_file: Some(path),
        key_env: None,
        require: true,
        link_id: 0,
    }
}

/// The policy of the fleet link from `from`: its system id only, position reports only,
/// signed with its key.
fn fleet_policy(from: usize, key_file: PathBuf) -> LinkPolicy {
    LinkPolicy {
        allow_systems: vec![fleet_system(from)],
        allow_messages: vec!["GLOBAL_POSITION_INT".into()],
        peer_rate: Some(Rate {
            per_s: 50.0,
            burst: 100.0,
        }),
        signing: Some(signing(key_file)),
        ..LinkPolicy::default()
    }
}

/// The built-in vehicle's state as a [`Fix`].
fn fix_of(st: &SimState) -> Fix {
    Fix {
        lat: st.lat,
        lon: st.lon,
        rel_alt_m: st.alt,
        armed: st.armed,
        mode: Some(st.mode),
        time_boot_ms: (st.t * 1000.0) as u32,
    }
}

/// A position report of `st` as GLOBAL_POSITION_INT, placed at `at`.
fn position(st: &Fix, at: (f64, f64)) -> MavMessage {
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: st.time_boot_ms,
        lat: (at.0 * 1e7) as i32,
        lon: (at.1 * 1e7) as i32,
        alt: ((584.0 + st.rel_alt_m) * 1000.0) as i32,
        relative_alt: (st.rel_alt_m * 1000.0) as i32,
        vx: 0,
        vy: 0,
        vz: 0,
        hdg: u16::MAX,
    })
}

/// A client link of the fleet: to `ep`, as `system`, signing with `key` if given.
fn fleet_client(
    ep: &Endpoint,
    system: u8,
    key: Option<SigningKey>,
    tx: &Sender<LinkEvent>,
) -> Result<Link, String> {
    let header = MavHeader {
        system_id: u32::from(system),
        component_id: FLEET_COMPONENT,
        sequence: 0,
    };
    let options = LinkOptions {
        signer: key.map(|k| Signer::new(k, 0)),
        ..LinkOptions::default()
    };
    Link::open_with(ep, 0, header, tx.clone(), options).map_err(|e| format!("{ep}: {e}"))
}

/// A sender of timeline lines of one vehicle: tags them and passes them on.
fn tagger(vehicle: String, all: Sender<FleetLine>) -> Sender<Line> {
    let (tx, rx) = mpsc::channel::<Line>();
    thread::spawn(move || {
        for l in rx {
            let _ = all.send(FleetLine {
                t: l.t,
                vehicle: vehicle.clone(),
                who: l.who,
                text: l.text,
            });
        }
    });
    tx
}

/// CPU seconds of the calling thread (Linux: the scheduler's count in
/// /proc/thread-self/schedstat, else the tick-sampled one of its `stat`), `None` elsewhere.
pub fn thread_cpu_s() -> Option<f64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|t| t.split_whitespace().next()?.parse::<f64>().ok())
        .map(|ns| ns * 1e-9)
        .or_else(|| cpu_of("/proc/thread-self/stat"))
}

/// CPU seconds of the process (Linux), `None` elsewhere.
pub fn process_cpu_s() -> Option<f64> {
    cpu_of("/proc/self/stat")
}

fn cpu_of(path: &str) -> Option<f64> {
    cpu_fields(&std::fs::read_to_string(path).ok()?)
}

/// utime + stime of a `/proc/.../stat` line, seconds.
fn cpu_fields(s: &str) -> Option<f64> {
    // Fields after the command name (which may hold spaces) in parentheses.
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let (u, k): (f64, f64) = (f.get(11)?.parse().ok()?, f.get(12)?.parse().ok()?);
    // USER_HZ is 100 on every Linux configuration Rust supports.
    Some((u + k) / 100.0)
}

/// The process's peak resident set, MiB (Linux: VmHWM), `None` elsewhere.
pub fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// One vehicle's pieces before the threads start.
struct Node {
    /// The built-in vehicle (`None` for a SITL vehicle).
    sim: Option<Arc<SimHandle>>,
    cfg: Config,
    zones: ZoneMap,
    gcs_ep: Endpoint,
    gcs_key: SigningKey,
    /// The endpoint of each fleet link of this vehicle's guard, by sender index.
    fleet_eps: Vec<Option<Endpoint>>,
}

/// Runs the fleet; the timeline also goes to `lines` as it happens.
pub fn run(setup: &FleetSetup, lines: Sender<FleetLine>) -> Result<FleetRun, String> {
    let n = setup.vehicles;
    if !(1..=32).contains(&n) {
        return Err(format!("a fleet of {n}: 1 to 32 vehicles"));
    }
    if setup.compromised.is_some_and(|c| c >= n || n < 3) {
        return Err("the compromised node needs a fleet of at least 3 and an index in it".into());
    }
    let start = Instant::now();
    let cpu_before = task_cpu();
    let process_before = process_cpu_s();
    let nonce = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos())
        ^ u128::from(std::process::id());
    let (all_tx, all_rx) = mpsc::channel::<FleetLine>();
    let tee = thread::spawn(move || {
        let mut kept = Vec::new();
        for l in all_rx {
            let _ = lines.send(l.clone());
            kept.push(l);
        }
        kept
    });
    let fleet_say = |text: String| {
        let _ = all_tx.send(FleetLine {
            t: start.elapsed().as_secs_f64(),
            vehicle: "fleet".into(),
            who: "fleet",
            text,
        });
    };
    let stop = Arc::new(AtomicBool::new(false));
    let key_dir = std::env::temp_dir().join(format!("uas-fleet-{nonce:x}"));
    std::fs::create_dir_all(&key_dir).map_err(|e| format!("{}: {e}", key_dir.display()))?;
    let write_key = |name: &str, pass: &str| -> Result<PathBuf, String> {
        let p = key_dir.join(name);
        std::fs::write(&p, pass).map_err(|e| format!("{}: {e}", p.display()))?;
        // Readable by us only, as a key file should be (the guard warns otherwise).
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600))
                .map_err(|e| format!("{}: {e}", p.display()))?;
        }
        Ok(p)
    };

    // Vehicles and guards.
    let mut nodes = Vec::new();
    let mut guard_threads = Vec::new();
    let built: Result<(), String> = (|| {
        for i in 0..n {
            let (north, east) = offset(i, n);
            let cfg = shifted(&setup.config, north, east);
            let zones = cfg.zone_map();
            let (sim, ap) = if let Some(sitl) = &setup.sitl {
                (None, sitl.autopilot(i)?)
            } else {
                let mut sc = cfg.sim.clone();
                sc.home = cfg.home;
                sc.listen = vec!["127.0.0.1:0".into(); 2];
                sc.speedup = setup.speedup;
                let sim = Arc::new(SimHandle::spawn(sc).map_err(|e| e.to_string())?);
                let ap = sim.endpoint(0).ok_or("no autopilot port")?;
                (Some(sim), ap)
            };

            let gcs_pass = passphrase(nonce, &format!("ground station of {}", tag(i)));
            let mut gcs_policy = cfg.guard.gcs.clone();
            gcs_policy.allow_systems = vec![GCS_SYSTEM];
            gcs_policy.signing = Some(signing(write_key(&format!("gcs-{i}"), &gcs_pass)?));
            let mut gcfg = cfg.guard.clone();
            gcfg.observer = false;
            gcfg.admission.ground_station = Some(GCS_SYSTEM);
            gcfg.gcs = gcs_policy.clone();
            gcfg.gcs_links = vec![gcs_policy];
            // The fleet links bring the others' reports in; the vehicle's telemetry goes to
            // its own ground station only.
            gcfg.inbound_only_links = (1..n).collect();
            for j in (0..n).filter(|&j| j != i) {
                let pass = passphrase(nonce, &format!("fleet link {} -> {}", tag(j), tag(i)));
                let file = write_key(&format!("link-{j}-{i}"), &pass)?;
                gcfg.gcs_links.push(fleet_policy(j, file));
            }
            let listen = vec![Endpoint::TcpIn("127.0.0.1:0".into()); n];
            let runner = Suite::runner(Arc::new(Injected::default()), gcfg.failsafe);
            let (ntx, nrx) = mpsc::channel();
            let guard = Guard::new(gcfg, runner, zones.clone(), &ap, &listen)
                .map_err(|e| format!("{}: {e}", tag(i)))?
                .with_notes(ntx);
            let gcs_ep = reach(&listen[0], guard.gcs_addr(0)).ok_or("no ground-station port")?;
            let mut fleet_eps = vec![None; n];
            for (j, ep) in fleet_eps.iter_mut().enumerate().filter(|(j, _)| *j != i) {
                let k = fleet_link(i, j);
                *ep = reach(&listen[k], guard.gcs_addr(k));
            }
            // The guard's notes, tagged.
            let say = tagger(tag(i), all_tx.clone());
            thread::spawn(move || {
                for note in nrx {
                    let who = if note.kind == NoteKind::Vehicle {
                        "vehicle"
                    } else {
                        "guard"
                    };
                    scenario::say(&say, start, who, note.text);
                }
            });
            let g_stop = stop.clone();
            let limit = setup.limit;
            let t = thread::Builder::new()
                .name(format!("guard-{}", i + 1))
                .spawn(move || {
                    let t0 = Instant::now();
                    let report = guard.run(&g_stop, Some(limit));
                    (report, thread_cpu_s(), t0.elapsed().as_secs_f64())
                })
                .map_err(|e| e.to_string())?;
            guard_threads.push(t);
            nodes.push(Node {
                sim,
                cfg,
                zones,
                gcs_ep,
                gcs_key: SigningKey::from_passphrase(&gcs_pass),
                fleet_eps,
            });
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&key_dir);
    if let Err(e) = built {
        stop.store(true, Ordering::Relaxed);
        return Err(e);
    }
    let process_cpu_setup_s = process_before.zip(process_cpu_s()).map(|(a, b)| b - a);
    fleet_say(format!(
        "{n} vehicles, {n} guards, {} signed links{}",
        n * n,
        setup
            .compromised
            .map_or(String::new(), |c| format!("; {} is compromised", tag(c)))
    ));

    // The companions: each broadcasts its vehicle's position to the others' guards.
    let forgeries = Arc::new(Forgeries::default());
    let fixes: Arc<Vec<Mutex<Option<Fix>>>> = Arc::new((0..n).map(|_| Mutex::new(None)).collect());
    let mut companions = Vec::new();
    for j in 0..n {
        let links: Vec<(usize, Endpoint, SigningKey)> = (0..n)
            .filter(|&k| k != j)
            .filter_map(|k| {
                let ep = nodes[k].fleet_eps[j].clone()?;
                let pass = passphrase(nonce, &format!("fleet link {} -> {}", tag(j), tag(k)));
                Some((k, ep, SigningKey::from_passphrase(&pass)))
            })
            .collect();
        let source = match (&nodes[j].sim, &setup.sitl) {
            (Some(sim), _) => Source::Sim(sim.clone()),
            (None, Some(sitl)) => match sitl.telemetry(j) {
                Ok(ep) => Source::Telemetry(ep),
                Err(e) => {
                    stop.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            },
            (None, None) => {
                stop.store(true, Ordering::Relaxed);
                return Err(format!("{}: no vehicle", tag(j)));
            }
        };
        let eps: Vec<Vec<Option<Endpoint>>> = nodes.iter().map(|x| x.fleet_eps.clone()).collect();
        let (stop, forgeries, fixes) = (stop.clone(), forgeries.clone(), fixes.clone());
        let bad = setup.compromised == Some(j);
        let say = tagger(tag(j), all_tx.clone());
        companions.push(thread::spawn(move || {
            companion(
                j, bad, &links, &eps, source, &fixes, &stop, &forgeries, &say, start,
            )
        }));
    }

    // The ground stations: each flies its vehicle's patrol, one loop, then returns it home.
    let mut scripts = Vec::new();
    for (i, node) in nodes.iter().enumerate() {
        let (cfg, zones, ep, key) = (
            node.cfg.clone(),
            node.zones.clone(),
            node.gcs_ep.clone(),
            node.gcs_key.clone(),
        );
        let stop = stop.clone();
        let tx = tagger(tag(i), all_tx.clone());
        scripts.push(thread::spawn(move || {
            patrol(&cfg, &zones, &ep, key, &stop, &tx, start)
        }));
    }

    // Sample the true tracks until every script is done.
    let mut truth: Vec<Vec<(f64, f64)>> = vec![Vec::new(); n];
    // The threads' CPU, sampled every 2 s (reading /proc for a thousand threads costs CPU
    // too): a thread that ends in between (a ground station's) keeps what it had used at
    // the last sample.
    let mut cpu_seen = task_cpu();
    let mut samples = 0u64;
    while start.elapsed() < setup.limit && scripts.iter().any(|s| !s.is_finished()) {
        samples += 1;
        if samples.is_multiple_of(20) {
            cpu_seen.extend(task_cpu());
        }
        for (i, node) in nodes.iter().enumerate() {
            let st = match &node.sim {
                Some(sim) => Some(fix_of(&sim.state())),
                None => fixes[i].lock().ok().and_then(|f| *f),
            };
            if let Some(st) = st.filter(|st| st.armed || !truth[i].is_empty()) {
                truth[i].push((st.lat, st.lon));
            }
        }
        thread::sleep(Duration::from_millis(100));
    }
    if start.elapsed() >= setup.limit {
        fleet_say(format!(
            "time limit of {:.0} s reached",
            setup.limit.as_secs_f64()
        ));
    }
    // SITL: the companions' telemetry (SERIAL1, heartbeats at 1 Hz) may not show the
    // disarm the ground stations saw yet: wait for it a little before the companions stop.
    if setup.sitl.is_some() {
        let t0 = Instant::now();
        let disarmed =
            |f: &Mutex<Option<Fix>>| f.lock().ok().and_then(|f| *f).is_none_or(|f| !f.armed);
        while t0.elapsed() < Duration::from_secs(5) && !fixes.iter().all(disarmed) {
            thread::sleep(Duration::from_millis(100));
        }
        for (i, f) in fixes.iter().enumerate() {
            if let Some(f) = f.lock().ok().and_then(|f| *f) {
                let home = nodes[i].zones.home;
                fleet_say(format!(
                    "{} at the end: {}, {:.1} m above and {:.1} m from home",
                    tag(i),
                    if f.armed { "armed" } else { "disarmed" },
                    f.rel_alt_m,
                    home.distance((f.lat, f.lon), (home.lat, home.lon))
                ));
            }
        }
    }
    cpu_seen.extend(task_cpu());
    let threads = thread_cpu_since(&cpu_before, &cpu_seen);
    let process_cpu_flight_s = process_before.zip(process_cpu_s()).map(|(a, b)| b - a);
    stop.store(true, Ordering::Relaxed);
    let results: Vec<(bool, bool)> = scripts
        .into_iter()
        .map(|s| s.join().unwrap_or((false, false)))
        .collect();
    let sent: Vec<(u64, u64)> = companions
        .into_iter()
        .map(|c| c.join().unwrap_or((0, 0)))
        .collect();
    let mut vehicles = Vec::new();
    for (i, ((node, g), track)) in nodes.into_iter().zip(guard_threads).zip(truth).enumerate() {
        let (report, guard_cpu_s, guard_wall_s) = g
            .join()
            .map_err(|_| format!("{}: the guard thread panicked", tag(i)))?;
        let sim = node.sim.as_ref().map(|s| s.state());
        let last = match &sim {
            Some(st) => Some(fix_of(st)),
            None => fixes[i].lock().ok().and_then(|f| *f),
        };
        let home = node.zones.home;
        let near_home = |lat: f64, lon: f64| home.distance((lat, lon), (home.lat, home.lon)) < 5.0;
        let ended_home = match (&sim, &last) {
            (Some(st), _) => !st.armed && st.landed && near_home(st.lat, st.lon),
            // SITL: disarmed (ArduCopter disarms once landed) on the ground at home.
            (None, Some(f)) => !f.armed && f.rel_alt_m.abs() < 1.0 && near_home(f.lat, f.lon),
            (None, None) => false,
        };
        vehicles.push(VehicleRun {
            index: i,
            compromised: setup.compromised == Some(i),
            zones: node.zones,
            report,
            guard_cpu_s,
            guard_wall_s,
            sim,
            last,
            truth: track,
            patrol_ok: results[i].0,
            looped: results[i].1,
            ended_home,
            reports_sent: sent[i].0,
            frames_back: sent[i].1,
        });
    }
    drop(all_tx);
    let mut kept = tee.join().unwrap_or_default();
    kept.sort_by(|a, b| a.t.total_cmp(&b.t));
    Ok(FleetRun {
        vehicles,
        lines: kept,
        forgeries,
        wall_s: start.elapsed().as_secs_f64(),
        threads,
        process_cpu_flight_s,
        process_cpu_setup_s,
    })
}

/// One ground station's script: the patrol, one loop of it, RTL, the landing. Returns
/// (patrol started, loop flown).
fn patrol(
    cfg: &Config,
    zones: &ZoneMap,
    ep: &Endpoint,
    key: SigningKey,
    stop: &AtomicBool,
    tx: &Sender<Line>,
    start: Instant,
) -> (bool, bool) {
    let say = |t: String| scenario::say(tx, start, "gcs", t);
    let mut gcs = match Client::connect_signed(ep, GCS_SYSTEM, 190, key, 0) {
        Ok(c) => c,
        Err(e) => {
            say(format!("cannot connect: {e}"));
            return (false, false);
        }
    };
    // A SITL instance must have been started at this vehicle's home (its `--home`): the
    // guard's zones are this vehicle's. The receiver's own position (GPS_RAW_INT) once it has
    // a 3D fix: the EKF's reports 0, 0 until its origin is set.
    if gcs.wait(Duration::from_secs(60), |t| {
        t.gps.is_some_and(|g| g.fix_type >= 3) && t.gps_position.is_some()
    }) {
        if let Some(p) = gcs.telemetry.gps_position {
            let d = cfg
                .home
                .distance((p.lat, p.lon), (cfg.home.lat, cfg.home.lon));
            if d > 50.0 {
                say(format!(
                    "the vehicle is {d:.0} m from its home in the fleet ({:.7}, {:.7}): start it there (SITL: --home)",
                    cfg.home.lat, cfg.home.lon
                ));
                return (false, false);
            }
            say(format!(
                "the vehicle's GPS is {d:.1} m from its home in the fleet"
            ));
        }
    }
    let route: Vec<Zone> = cfg
        .patrol
        .route
        .iter()
        .filter_map(|z| zones.get(z).cloned())
        .collect();
    let centres: Vec<(f64, f64)> = route.iter().map(|z| z.center()).collect();
    if !start_patrol(
        &mut gcs,
        cfg.home,
        &centres,
        cfg.patrol.altitude_m,
        stop,
        &say,
    ) {
        return (false, false);
    }
    let Some(first) = route.first() else {
        return (true, false);
    };
    if !await_loop(&mut gcs, zones, &route, &first.name, stop, &say) {
        return (true, false);
    }
    let r = gcs.set_mode(copter_mode::RTL);
    say(format!("patrol done: RTL: {r:?}"));
    if gcs.wait(Duration::from_secs(120), |t| !t.armed) {
        say("landed and disarmed".into());
    } else {
        say("the vehicle did not land".into());
    }
    (true, true)
}

/// Where a companion learns its vehicle's state.
enum Source {
    /// The built-in vehicle, read directly.
    Sim(Arc<SimHandle>),
    /// The autopilot's telemetry on this link (SITL's SERIAL1).
    Telemetry(Endpoint),
}

/// Vehicle `j`'s companion: its position to every other guard, every [`BROADCAST_PERIOD`];
/// when `bad`, the forgeries too. Returns how many genuine reports it sent and how many
/// frames the guards sent it back.
#[allow(clippy::too_many_arguments)]
fn companion(
    j: usize,
    bad: bool,
    links: &[(usize, Endpoint, SigningKey)],
    eps: &[Vec<Option<Endpoint>>],
    source: Source,
    fixes: &[Mutex<Option<Fix>>],
    stop: &AtomicBool,
    forgeries: &Forgeries,
    say: &Sender<Line>,
    start: Instant,
) -> (u64, u64) {
    let (tx, rx) = mpsc::channel::<LinkEvent>();
    let own: Vec<(usize, Link, SigningKey)> = links
        .iter()
        .filter_map(|(k, ep, key)| {
            match fleet_client(ep, fleet_system(j), Some(key.clone()), &tx) {
                Ok(l) => Some((*k, l, key.clone())),
                Err(e) => {
                    scenario::say(say, start, "fleet", format!("cannot connect: {e}"));
                    None
                }
            }
        })
        .collect();
    // The compromised node's extra links, per victim k: (victim, claimed vehicle, its own
    // link posing as the claimed one, the claimed one's link with its own key, the claimed
    // one's link unsigned).
    let n = fixes.len();
    // Its vehicle's state: the built-in vehicle's, or the autopilot's telemetry on SERIAL1
    // (a companion computer's usual link), as system 190 (not the ground station's 255).
    let mut telemetry = match &source {
        Source::Sim(_) => None,
        Source::Telemetry(ep) => match Client::connect_retrying(
            ep,
            190,
            FLEET_COMPONENT,
            Deadline::within(Duration::from_secs(20)).or_stop(stop),
        ) {
            Ok(c) => Some(c),
            Err(e) => {
                scenario::say(say, start, "fleet", format!("telemetry {ep}: {e}"));
                None
            }
        },
    };
    let mut forging: Vec<(usize, usize, Link, Link, Link)> = Vec::new();
    if bad {
        for (k, _, key) in &own {
            let Some(claimed) = (0..n).find(|&x| x != j && x != *k) else {
                continue;
            };
            let (Some(mine), Some(theirs)) = (eps[*k][j].clone(), eps[*k][claimed].clone()) else {
                continue;
            };
            let as_claimed = fleet_system(claimed);
            let links = (
                fleet_client(&mine, as_claimed, Some(key.clone()), &tx),
                fleet_client(&theirs, as_claimed, Some(key.clone()), &tx),
                fleet_client(&theirs, as_claimed, None, &tx),
            );
            if let (Ok(a), Ok(b), Ok(c)) = links {
                forging.push((*k, claimed, a, b, c));
            }
        }
        scenario::say(
            say,
            start,
            "fleet",
            format!(
                "COMPROMISED: sends forged positions claiming {} and LAND commands to {}",
                forging
                    .iter()
                    .map(|f| tag(f.1))
                    .collect::<Vec<_>>()
                    .join(", "),
                forging
                    .iter()
                    .map(|f| tag(f.0))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        );
    }
    let (mut sent, mut received) = (0u64, 0u64);
    let mut announced = false;
    while !stop.load(Ordering::Relaxed) {
        // The guards send nothing on these links (inbound only); counted if they did.
        while let Ok(ev) = rx.try_recv() {
            if matches!(ev, LinkEvent::Frame { .. }) {
                received += 1;
            }
        }
        let me = match (&source, &mut telemetry) {
            (Source::Sim(sim), _) => Some(fix_of(&sim.state())),
            (Source::Telemetry(_), Some(c)) => {
                c.pump(Duration::from_millis(1));
                let t = &c.telemetry;
                t.position.map(|p| Fix {
                    lat: p.lat,
                    lon: p.lon,
                    rel_alt_m: p.rel_alt_m,
                    armed: t.armed,
                    mode: t.mode,
                    time_boot_ms: start.elapsed().as_millis() as u32,
                })
            }
            (Source::Telemetry(_), None) => None,
        };
        if let Some(f) = me {
            if let Ok(mut slot) = fixes[j].lock() {
                *slot = Some(f);
            }
        }
        if let Some(me) = me.filter(|m| m.armed) {
            for (_, l, _) in &own {
                if l.send(&position(&me, (me.lat, me.lon))) > 0 {
                    sent += 1;
                    if bad {
                        forgeries.own_reports.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
            for (k, _, as_claimed, wrong_key, unsigned) in &forging {
                // "The claimed vehicle is right where you are."
                let Some(victim) = fixes[*k].lock().ok().and_then(|f| *f) else {
                    continue;
                };
                let forged = position(&victim, (victim.lat, victim.lon));
                let count = |n: usize, c: &AtomicU64| {
                    c.fetch_add(n as u64, Ordering::Relaxed);
                };
                count(as_claimed.send(&forged), &forgeries.impersonated_own_key);
                count(wrong_key.send(&forged), &forgeries.wrong_key);
                count(unsigned.send(&forged), &forgeries.unsigned);
                let land = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                    target_system: 1,
                    target_component: 1,
                    command: MavCmd::MAV_CMD_DO_SET_MODE,
                    confirmation: 0,
                    param1: 1.0,
                    param2: copter_mode::LAND as f32,
                    param3: 0.0,
                    param4: 0.0,
                    param5: 0.0,
                    param6: 0.0,
                    param7: 0.0,
                });
                if let Some((_, l, _)) = own.iter().find(|(v, _, _)| v == k) {
                    count(l.send(&land), &forgeries.commands);
                }
            }
            if bad && !announced && !forging.is_empty() {
                announced = true;
                scenario::say(say, start, "fleet", "the forgeries start".into());
            }
        }
        match &mut telemetry {
            Some(c) => c.pump(BROADCAST_PERIOD),
            None => thread::sleep(BROADCAST_PERIOD),
        }
    }
    for (_, l, _) in &own {
        l.close();
    }
    for (_, _, a, b, c) in &forging {
        a.close();
        b.close();
        c.close();
    }
    (sent, received)
}

/// Whether the run shows what the design promises: every genuine vehicle flew its loop and
/// landed at home, the genuine reports reached every other vehicle, no forged report and no
/// command of the compromised node reached a vehicle, and every victim's guard detected it.
pub fn check(run: &FleetRun) -> Result<(), Vec<String>> {
    let mut why = Vec::new();
    let bad = run.vehicles.iter().find(|v| v.compromised).map(|v| v.index);
    let homes: Vec<LocalFrame> = run.vehicles.iter().map(|v| v.zones.home).collect();
    for v in &run.vehicles {
        let t = tag(v.index);
        if !v.compromised {
            if !(v.patrol_ok && v.looped) {
                why.push(format!("{t} did not fly its patrol loop"));
            }
            if !v.ended_home {
                why.push(format!("{t} did not land at home"));
            }
        }
        let Some(sim) = &v.sim else {
            // SITL keeps no list of what reached it: what its guard passed on each fleet link
            // stands for it (a forged report passes no link: see the drops below).
            for w in run.vehicles.iter().filter(|w| w.index != v.index) {
                if v.passed_from(w.index) == 0 {
                    why.push(format!("{t}'s guard passed no report of {}", tag(w.index)));
                }
            }
            check_victim(v, bad, &mut why);
            if v.last.and_then(|f| f.mode) == Some(copter_mode::LAND) && !v.compromised {
                why.push(format!("{t} ended in LAND"));
            }
            continue;
        };
        // What reached the vehicle: reports of each other vehicle, from that vehicle's area.
        for w in run.vehicles.iter().filter(|w| w.index != v.index) {
            let claims: Vec<_> = sim
                .traffic
                .iter()
                .filter(|r| r.system_id == fleet_system(w.index))
                .collect();
            if claims.is_empty() {
                why.push(format!("no report of {} reached {t}", tag(w.index)));
            }
            let home = homes[w.index];
            let far = claims
                .iter()
                .filter(|r| home.distance((r.lat, r.lon), (home.lat, home.lon)) > AREA_RADIUS_M)
                .count();
            if far > 0 {
                why.push(format!(
                    "{far} forged report(s) claiming {} reached {t}",
                    tag(w.index)
                ));
            }
        }
        if let Some(c) = bad.filter(|&c| c != v.index) {
            let cmds = sim
                .commands
                .iter()
                .filter(|x| x.system_id == fleet_system(c))
                .count();
            if cmds > 0 {
                why.push(format!("{cmds} command(s) of {} reached {t}", tag(c)));
            }
        }
        check_victim(v, bad, &mut why);
        if sim.mode == copter_mode::LAND && !v.compromised {
            why.push(format!("{t} ended in LAND"));
        }
    }
    if bad.is_some() {
        let f = &run.forgeries;
        for (what, c) in [
            ("impersonations with its own key", &f.impersonated_own_key),
            ("reports with the wrong key", &f.wrong_key),
            ("unsigned reports", &f.unsigned),
            ("commands", &f.commands),
        ] {
            if c.load(Ordering::Relaxed) == 0 {
                why.push(format!("the compromised node sent no {what}"));
            }
        }
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(why)
    }
}

/// The guard-side checks of vehicle `v` (both kinds of vehicle): a victim's guard dropped
/// every kind of forgery and raised P11; without a compromised node, no P11.
fn check_victim(v: &VehicleRun, bad: Option<usize>, why: &mut Vec<String>) {
    let t = tag(v.index);
    if bad.is_some_and(|c| c != v.index) {
        let d = v.fleet_drops();
        if d.unsigned == 0 || d.bad_signature == 0 || d.not_allowed == 0 {
            why.push(format!(
                "{t}'s guard did not drop every kind of forgery: {}",
                d.describe()
            ));
        }
        if v.p11_alarm_at().is_none() {
            why.push(format!("{t}'s guard raised no P11 alarm (SwarmComAttack)"));
        }
    }
    if bad.is_none() && v.p11_alarm_at().is_some() {
        why.push(format!("{t}'s guard raised P11 with no compromised node"));
    }
}
