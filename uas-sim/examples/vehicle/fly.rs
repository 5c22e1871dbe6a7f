//! A short scripted flight with the library's ground station (`uas_mavlink::gcs`): upload a
//! square patrol around home flown for ever, GUIDED, arm (retried until the vehicle's GPS and
//! EKF allow it), take off, AUTO. Shared by the `vehicle` example and the tests of
//! `uas-spec run`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant};

use uas_mavlink::gcs::{GroundStation, MissionItem};
use uas_mavlink::geo::LocalFrame;
use uas_mavlink::link::Endpoint;
use uas_mavlink::mavlink::dialects::ardupilotmega::{MavCmd, MavMissionResult, MavResult};
use uas_mavlink::telemetry::copter_mode;

/// Connects (retrying for `within`: the link may not listen yet) as system 255, component 190.
pub fn connect(
    ep: &Endpoint,
    within: Duration,
    stop: &AtomicBool,
) -> Result<GroundStation, String> {
    let deadline = Instant::now() + within;
    loop {
        match GroundStation::connect(ep, 255, 190) {
            Ok(g) => return Ok(g),
            Err(e) if Instant::now() >= deadline || stop.load(Ordering::Relaxed) => {
                return Err(format!("cannot connect to {ep}: {e}"))
            }
            Err(_) => thread::sleep(Duration::from_millis(200)),
        }
    }
}

/// Flies the patrol at `alt` metres, `side_m` metres square around `home`; says each step.
/// Returns when the vehicle is in AUTO (or with what failed).
pub fn patrol(
    gs: &mut GroundStation,
    home: LocalFrame,
    alt: f32,
    side_m: f64,
    stop: &AtomicBool,
    say: &mut dyn FnMut(String),
) -> Result<(), String> {
    let ok = Some(MavResult::MAV_RESULT_ACCEPTED);
    if !gs.wait(Duration::from_secs(30), |t| {
        t.heartbeats > 0 && t.position.is_some()
    }) {
        return Err("no heartbeat and position from the vehicle".into());
    }
    let corner = |e: f64, n: f64| {
        let (lat, lon) = home.to_geo(e, n);
        MissionItem::waypoint(lat, lon, alt)
    };
    let h = side_m / 2.0;
    let items = [
        MissionItem::takeoff(alt),
        corner(h, h),
        corner(h, -h),
        corner(-h, -h),
        corner(-h, h),
        MissionItem::jump(2, -1),
    ];
    let r = gs.upload(home, &items);
    say(format!(
        "uploaded the patrol ({} items): {r:?}",
        items.len() + 1
    ));
    if r != Some(MavMissionResult::MAV_MISSION_ACCEPTED) {
        return Err("the mission upload failed".into());
    }
    let mut r = None;
    for _ in 0..5 {
        r = gs.set_mode(copter_mode::GUIDED);
        if r == ok {
            break;
        }
    }
    say(format!("GUIDED: {r:?}"));
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if stop.load(Ordering::Relaxed) || Instant::now() >= deadline {
            return Err("arming refused".into());
        }
        let r = gs.command(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            Duration::from_secs(2),
        );
        if r == ok {
            break;
        }
        gs.pump(Duration::from_millis(300));
    }
    say("ARM: accepted".into());
    let mut r = None;
    for _ in 0..5 {
        r = gs.command(
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, alt],
            Duration::from_secs(2),
        );
        if r == ok {
            break;
        }
    }
    say(format!("TAKEOFF {alt} m: {r:?}"));
    if !gs.wait(Duration::from_secs(60), |t| {
        t.position
            .is_some_and(|p| p.rel_alt_m > f64::from(alt) - 1.0)
    }) {
        return Err("did not reach the take-off altitude".into());
    }
    let mut r = None;
    for _ in 0..5 {
        r = gs.set_mode(copter_mode::AUTO);
        if r == ok {
            break;
        }
    }
    say(format!("AUTO: {r:?}"));
    if r != ok {
        return Err("AUTO refused".into());
    }
    Ok(())
}
