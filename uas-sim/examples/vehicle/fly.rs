//! A short scripted flight with the library's ground station (`uas_mavlink::gcs`): upload a
//! square patrol around home flown for ever, GUIDED, arm (retried until the vehicle's GPS and
//! EKF allow it), take off, AUTO. Shared by the `vehicle` example and the tests of
//! `uas-spec run`.

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use uas_mavlink::gcs::{Deadline, GroundStation, MissionItem};
use uas_mavlink::geo::LocalFrame;
use uas_mavlink::link::Endpoint;
use uas_mavlink::mavlink::dialects::ardupilotmega::MavMissionResult;
use uas_mavlink::telemetry::copter_mode;

/// Connects (retrying for `within`: the link may not listen yet) as system 255, component 190.
pub fn connect(
    ep: &Endpoint,
    within: Duration,
    stop: &AtomicBool,
) -> Result<GroundStation, String> {
    GroundStation::connect_retrying(ep, 255, 190, Deadline::within(within).or_stop(stop))
        .map_err(|e| format!("cannot connect to {ep}: {e}"))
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
    // A refused GUIDED shows in the arming that follows.
    say(format!(
        "GUIDED: {}",
        outcome(gs.enter_mode(copter_mode::GUIDED))
    ));
    let until = |d: u64| Deadline::within(Duration::from_secs(d)).or_stop(stop);
    gs.arm(until(120))
        .map_err(|e| format!("arming refused: {e}"))?;
    say("ARM: accepted".into());
    let r = gs.takeoff(alt);
    say(format!("TAKEOFF {alt} m: {}", outcome(r.clone())));
    r.map_err(|e| format!("take-off: {e}"))?;
    gs.climb_to(alt, until(60))
        .map_err(|e| format!("take-off: {e}"))?;
    let r = gs.start_mission();
    say(format!("AUTO: {}", outcome(r.clone())));
    r.map_err(|e| format!("AUTO refused: {e}"))
}

/// A step's result as the timeline says it.
fn outcome(r: Result<(), uas_mavlink::gcs::GcsError>) -> String {
    match r {
        Ok(()) => "accepted".into(),
        Err(e) => e.to_string(),
    }
}
