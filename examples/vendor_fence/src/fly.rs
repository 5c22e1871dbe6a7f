//! One flight: the vehicle (the built-in simulated ArduCopter, or an autopilot at
//! `--connect`), the guard with the fence machines between it and a scripted ground station,
//! and the ground station flying a mission loop inside the fence until the vehicle is down.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::time::{Duration, Instant};

use uas_guard::guard::{Guard, GuardConfig, GuardReport, Note};
use uas_guard::trace::TraceWriter;
use uas_guard::zones::{Zone, ZoneKind, ZoneMap};
use uas_mavlink::gcs::{GcsError, GroundStation, MissionItem};
use uas_mavlink::geo::LocalFrame;
use uas_mavlink::link::Endpoint;
use uas_mavlink::mavlink::dialects::ardupilotmega::MavMissionResult;
use uas_mavlink::telemetry::copter_mode;
use uas_sim::{SimConfig, SimHandle, SimState};

use crate::{FenceBindings, FENCE};

/// How to fly.
#[derive(Clone, Debug)]
pub struct Flight {
    /// The autopilot; `None`: the built-in simulated vehicle, configured by `sim`.
    pub connect: Option<Endpoint>,
    /// The simulated vehicle (home, `speedup`, `battery_s`, ...; its ports are chosen here).
    pub sim: SimConfig,
    /// The guard (tick rate, failsafe, link policies).
    pub guard: GuardConfig,
    /// Home: the fence and the mission are around it (SITL's default home, CMAC, is
    /// [`SimConfig::default`]'s).
    pub home: LocalFrame,
    /// Half the side of the square fence around home, metres.
    pub fence_half_m: f64,
    /// The mission: take-off to `altitude_m`, then these (east, north) offsets from home in
    /// metres, in a loop.
    pub route: Vec<(f64, f64)>,
    /// Take-off and mission altitude above home, metres.
    pub altitude_m: f32,
    /// Give up after this long.
    pub limit: Duration,
    /// Where the trace goes (one JSON line per tick).
    pub trace: Option<std::path::PathBuf>,
}

impl Default for Flight {
    fn default() -> Self {
        let sim = SimConfig::default();
        Flight {
            connect: None,
            home: sim.home,
            sim,
            guard: GuardConfig::default(),
            fence_half_m: 150.0,
            route: vec![(60.0, 60.0), (-60.0, 60.0), (-60.0, -60.0), (60.0, -60.0)],
            altitude_m: 20.0,
            limit: Duration::from_secs(600),
            trace: None,
        }
    }
}

/// What happened.
#[derive(Debug)]
pub struct Outcome {
    /// The guard's report: alarms, mode commands and their acks, failsafe, link counters, the
    /// vehicle's last telemetry.
    pub report: GuardReport,
    /// The simulated vehicle at the end (`None` with `connect`).
    pub sim: Option<SimState>,
    /// Whether the ground station got the vehicle armed, in the air and into AUTO.
    pub flown: bool,
    /// Whether the vehicle ended disarmed on the ground within 5 m of home.
    pub ended_home: bool,
    /// What the ground station did, in order.
    pub script: Vec<String>,
}

/// The zone map: the fence, a square of `half` metres around `home`.
pub fn zones(home: LocalFrame, half: f64) -> ZoneMap {
    let corner = |e: f64, n: f64| {
        let (lat, lon) = home.to_geo(e, n);
        [lat, lon]
    };
    ZoneMap {
        home,
        zones: vec![Zone {
            name: FENCE.into(),
            kind: ZoneKind::Patrol,
            points: vec![
                corner(-half, -half),
                corner(half, -half),
                corner(half, half),
                corner(-half, half),
            ],
        }],
    }
}

/// Flies once; the guard's timeline notes go to `notes` as they happen.
pub fn fly(f: &Flight, notes: Option<Sender<Note>>) -> Result<Outcome, String> {
    // The vehicle: an autopilot, or the simulated one on a free port of 127.0.0.1.
    let sim = match f.connect {
        Some(_) => None,
        None => {
            let cfg = SimConfig {
                home: f.home,
                listen: vec!["127.0.0.1:0".into()],
                ..f.sim.clone()
            };
            Some(SimHandle::spawn(cfg).map_err(|e| format!("simulated vehicle: {e}"))?)
        }
    };
    let autopilot = match (&f.connect, &sim) {
        (Some(e), _) => e.clone(),
        (None, Some(s)) => s.endpoint(0).ok_or("the simulated vehicle has no port")?,
        (None, None) => unreachable!("a vehicle was started above"),
    };
    // The guard, with one ground-station link on a free port.
    let zones = zones(f.home, f.fence_half_m);
    let runner = FenceBindings::runner(f.guard.failsafe);
    let gcs_listen = Endpoint::TcpIn("127.0.0.1:0".into());
    let mut guard = Guard::new(f.guard.clone(), runner, zones, &autopilot, &[gcs_listen])
        .map_err(|e| format!("guard: {e}"))?;
    if let Some(tx) = notes {
        guard = guard.with_notes(tx);
    }
    if let Some(p) = &f.trace {
        let w = TraceWriter::create(p).map_err(|e| format!("{}: {e}", p.display()))?;
        guard = guard.with_trace(w);
    }
    let gcs_port = guard
        .gcs_addr(0)
        .ok_or("the guard has no ground-station port")?;
    let stop = Arc::new(AtomicBool::new(false));
    let guard_stop = stop.clone();
    let limit = f.limit;
    let guard_thread = std::thread::spawn(move || guard.run(&guard_stop, Some(limit)));

    // The ground station, through the guard.
    let gcs = Endpoint::TcpOut(format!("127.0.0.1:{}", gcs_port.port()));
    let mut script = Vec::new();
    let flown = match GroundStation::connect(&gcs, 255, 190) {
        Ok(mut gs) => {
            let flown = fly_mission(&mut gs, f, &mut script);
            // Until the vehicle is down (disarmed after the flight) or the time is up.
            let left = f.limit.saturating_sub(Duration::from_secs(1));
            let down = flown && gs.wait(left, |t| !t.armed);
            script.push(format!("vehicle down: {down}"));
            flown
        }
        Err(e) => {
            script.push(format!("cannot reach the guard: {e}"));
            false
        }
    };
    stop.store(true, Ordering::Relaxed);
    let report = guard_thread.join().map_err(|_| "the guard panicked")?;
    let t = &report.telemetry;
    let ended_home = !t.armed
        && t.position.is_some_and(|p| {
            f.home.distance((p.lat, p.lon), (f.home.lat, f.home.lon)) < 5.0 && p.rel_alt_m < 0.5
        });
    let sim = sim.map(|s| {
        let state = s.state();
        s.stop();
        state
    });
    Ok(Outcome {
        report,
        sim,
        flown,
        ended_home,
        script,
    })
}

/// Upload, GUIDED, arm (refused until the autopilot's pre-arm checks pass), take off, AUTO,
/// each a step of the library's ground station.
fn fly_mission(gs: &mut GroundStation, f: &Flight, script: &mut Vec<String>) -> bool {
    let start = Instant::now();
    let mut say = |s: String| script.push(format!("{:6.1} s {s}", start.elapsed().as_secs_f64()));
    if !gs.wait(Duration::from_secs(30), |t| {
        t.heartbeats > 0 && t.position.is_some()
    }) {
        say("no telemetry".into());
        return false;
    }
    let mut items = vec![MissionItem::takeoff(f.altitude_m)];
    for &(e, n) in &f.route {
        let (lat, lon) = f.home.to_geo(e, n);
        items.push(MissionItem::waypoint(lat, lon, f.altitude_m));
    }
    items.push(MissionItem::jump(2, -1));
    let r = gs.upload(f.home, &items);
    say(format!("mission upload: {r:?}"));
    if r != Some(MavMissionResult::MAV_MISSION_ACCEPTED) {
        return false;
    }
    let said = |r: Result<(), GcsError>| match r {
        Ok(()) => "accepted".to_string(),
        Err(e) => e.to_string(),
    };
    say(format!(
        "GUIDED: {}",
        said(gs.enter_mode(copter_mode::GUIDED))
    ));
    if let Err(e) = gs.arm(Duration::from_secs(120)) {
        say(format!("not armed within two minutes: {e}"));
        return false;
    }
    say("armed".into());
    let alt = f.altitude_m;
    let r = gs.takeoff(alt);
    say(format!("take-off to {alt} m: {}", said(r.clone())));
    if r.is_err() {
        return false;
    }
    if let Err(e) = gs.climb_to(alt, Duration::from_secs(60)) {
        say(e.to_string());
        return false;
    }
    let r = gs.start_mission();
    say(format!("AUTO: {}", said(r.clone())));
    r.is_ok()
}
