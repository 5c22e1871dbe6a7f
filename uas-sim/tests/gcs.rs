//! The library's ground station (`uas_mavlink::gcs`) flying the built-in vehicle: arming
//! refused while the vehicle's pre-arm checks fail and accepted once its EKF uses GPS, the
//! deadline that expires first with the vehicle's own refusal texts, the stop flag, take-off to
//! an altitude, the refusals of a disarm in the air and of AUTO without a mission, and
//! connecting before the port listens. Loopback only.

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use uas_mavlink::gcs::{Deadline, GcsError, GroundStation, MissionItem};
use uas_mavlink::link::Endpoint;
use uas_mavlink::mavlink::dialects::ardupilotmega::{MavCmd, MavMissionResult, MavResult};
use uas_mavlink::telemetry::copter_mode;
use uas_sim::{SimConfig, SimHandle};

fn sim(speedup: f64, gps_delay_s: f64) -> SimHandle {
    SimHandle::spawn(SimConfig {
        speedup,
        gps_delay_s,
        listen: vec!["127.0.0.1:0".into()],
        ..SimConfig::default()
    })
    .expect("simulated vehicle")
}

fn connect(sim: &SimHandle) -> GroundStation {
    let mut gs = GroundStation::connect(&sim.endpoint(0).unwrap(), 255, 190).unwrap();
    assert!(gs.wait(Duration::from_secs(10), |t| t.heartbeats > 0));
    gs
}

const ARM: u32 = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM as u32;

#[test]
fn arming_is_retried_through_the_refusals_until_the_ekf_uses_gps() {
    // 4 simulated seconds to the EKF's GPS at 2x: about two seconds of refusals.
    let v = sim(2.0, 4.0);
    let mut gs = connect(&v);
    gs.enter_mode(copter_mode::GUIDED).expect("GUIDED");
    gs.arm(Duration::from_secs(30)).expect("armed in the end");
    assert!(gs.wait(Duration::from_secs(2), |t| t.armed));
    let arms: Vec<u8> = v
        .state()
        .commands
        .iter()
        .filter(|c| c.command == ARM)
        .map(|c| c.result)
        .collect();
    let failed = MavResult::MAV_RESULT_FAILED as u8;
    let accepted = MavResult::MAV_RESULT_ACCEPTED as u8;
    assert!(arms.len() >= 2, "refused first: {arms:?}");
    assert!(
        arms[..arms.len() - 1].iter().all(|&r| r == failed),
        "{arms:?}"
    );
    assert_eq!(arms.last(), Some(&accepted));
    // The refusals' reasons reached the ground station before "Arming motors".
    let motors = gs.texts.iter().position(|t| t == "Arming motors");
    let motors = motors.expect("Arming motors");
    assert!(gs.texts[..motors].iter().any(|t| t.starts_with("Arm: ")));
    v.stop();
}

#[test]
fn an_arming_deadline_that_expires_gives_the_vehicles_refusal() {
    // SITL's timeline at real time: the EKF uses GPS after 41.6 s, long after the deadline.
    let v = sim(1.0, 41.58);
    let mut gs = connect(&v);
    let t = Instant::now();
    let e = gs.arm(Duration::from_secs(3)).unwrap_err();
    assert!(t.elapsed() < Duration::from_secs(6), "{:?}", t.elapsed());
    let GcsError::Refused {
        command,
        result,
        reasons,
        attempts,
    } = &e
    else {
        panic!("not a refusal: {e:?}");
    };
    assert_eq!(*command, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
    assert_eq!(*result, MavResult::MAV_RESULT_FAILED);
    assert!(*attempts >= 2, "retried: {e:?}");
    assert!(
        !reasons.is_empty() && reasons.iter().all(|r| r.starts_with("Arm: ")),
        "{reasons:?}"
    );
    let text = e.to_string();
    assert!(
        text.starts_with("COMPONENT_ARM_DISARM refused (MAV_RESULT_FAILED")
            && text.contains(&reasons[0]),
        "{text}"
    );
    assert!(!v.state().armed);
    // A raised stop flag ends the step before it sends anything.
    let stop = AtomicBool::new(true);
    let sent = v.state().commands.len();
    let until = Deadline::within(Duration::from_secs(30)).or_stop(&stop);
    assert_eq!(gs.arm(until), Err(GcsError::Stopped));
    assert_eq!(v.state().commands.len(), sent);
    v.stop();
}

#[test]
fn take_off_climb_refusals_and_the_mission() {
    let v = sim(10.0, 1.0);
    let mut gs = connect(&v);
    // AUTO without a mission: refused, with the vehicle's warning as the reason.
    match gs.start_mission() {
        Err(GcsError::Refused {
            result, reasons, ..
        }) => {
            assert_eq!(result, MavResult::MAV_RESULT_FAILED);
            assert!(
                reasons
                    .iter()
                    .any(|r| r == "Mode change to AUTO failed: init failed"),
                "{reasons:?}"
            );
        }
        other => panic!("AUTO without a mission: {other:?}"),
    }
    // Not armed: the take-off is refused after its attempts.
    match gs.takeoff(10.0) {
        Err(GcsError::Refused {
            command, attempts, ..
        }) => {
            assert_eq!(command, MavCmd::MAV_CMD_NAV_TAKEOFF);
            assert_eq!(attempts, uas_mavlink::gcs::COMMAND_ATTEMPTS);
        }
        other => panic!("take-off disarmed: {other:?}"),
    }
    assert_eq!(
        gs.telemetry.mode,
        Some(copter_mode::GUIDED),
        "takeoff set GUIDED"
    );
    gs.arm(Duration::from_secs(30)).expect("armed");
    gs.takeoff(10.0).expect("take-off accepted");
    gs.climb_to(10.0, Duration::from_secs(30)).expect("at 10 m");
    let alt = gs.telemetry.position.unwrap().rel_alt_m;
    assert!((9.0..11.0).contains(&alt), "{alt}");
    assert!((v.state().alt - 10.0).abs() < 1.0, "{:?}", v.state().alt);
    // Higher than it was told: the wait ends with how high it got.
    match gs.climb_to(50.0, Duration::from_millis(500)) {
        Err(GcsError::AltitudeNotReached { alt_m, reached_m }) => {
            assert_eq!(alt_m, 50.0);
            assert!(reached_m.is_some_and(|r| r < 12.0), "{reached_m:?}");
        }
        other => panic!("50 m: {other:?}"),
    }
    // ArduCopter refuses a disarm in the air unless forced.
    assert!(matches!(
        gs.disarm(false),
        Err(GcsError::Refused {
            result: MavResult::MAV_RESULT_FAILED,
            ..
        })
    ));
    assert!(v.state().armed);
    // A mission, then AUTO.
    let home = uas_mavlink::geo::LocalFrame {
        lat: v.state().lat,
        lon: v.state().lon,
    };
    let (lat, lon) = home.to_geo(50.0, 0.0);
    let items = [
        MissionItem::takeoff(10.0),
        MissionItem::waypoint(lat, lon, 10.0),
    ];
    assert_eq!(
        gs.upload(home, &items),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    gs.start_mission().expect("AUTO");
    assert!(gs.wait(Duration::from_secs(3), |t| t.mode
        == Some(copter_mode::AUTO)));
    assert_eq!(v.state().mode, copter_mode::AUTO);
    v.stop();
}

#[test]
fn connecting_retries_until_the_port_listens() {
    // A free port with nothing on it yet: the connection is refused until the vehicle is there.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let ep = Endpoint::TcpOut(format!("127.0.0.1:{port}"));
    let t = Instant::now();
    assert!(GroundStation::connect_retrying(&ep, 255, 190, Duration::from_millis(600)).is_err());
    assert!(t.elapsed() >= Duration::from_millis(600));
    let started = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(500));
        SimHandle::spawn(SimConfig {
            listen: vec![format!("127.0.0.1:{port}")],
            ..SimConfig::default()
        })
    });
    let mut gs = GroundStation::connect_retrying(&ep, 255, 190, Duration::from_secs(10))
        .expect("connected once the vehicle listens");
    assert!(gs.wait(Duration::from_secs(5), |t| t.heartbeats > 0));
    started.join().unwrap().expect("simulated vehicle").stop();
}
