//! The failures the attack suite injects into the built-in vehicle, as SITL's parameters do:
//! a GPS glitch (SIM_GPS1_GLTCH_X/_Y) rejected and then accepted by the EKF, a low battery
//! voltage (SIM_BATT_VOLTAGE) with ArduCopter's battery monitor, a component's HEARTBEAT
//! forwarded between ports, and the processor load in SYS_STATUS. Loopback only.

use std::time::Duration;

use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavModeFlag, MavParamType, MavState, MavType, HEARTBEAT_DATA, PARAM_SET_DATA,
};
use uas_mavlink::frame::MavMessage;
use uas_mavlink::gcs::GroundStation;
use uas_mavlink::telemetry::copter_mode;
use uas_sim::{SimConfig, SimHandle};

fn sim() -> SimHandle {
    SimHandle::spawn(SimConfig {
        speedup: 10.0,
        gps_delay_s: 1.0,
        listen: vec!["127.0.0.1:0".into(); 2],
        ..SimConfig::default()
    })
    .expect("simulated vehicle")
}

fn param_set(c: &GroundStation, name: &str, value: f32) {
    let mut id = [0u8; 16];
    id[..name.len()].copy_from_slice(name.as_bytes());
    c.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: value,
        target_system: 1,
        target_component: 1,
        param_id: id.into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    }));
}

/// Connects, arms in GUIDED and takes off to 10 m.
fn airborne(sim: &SimHandle) -> GroundStation {
    let mut c = GroundStation::connect(&sim.endpoint(0).unwrap(), 255, 190).unwrap();
    assert!(c.wait(Duration::from_secs(10), |t| t.position.is_some()));
    c.enter_mode(copter_mode::GUIDED).expect("GUIDED");
    c.arm(Duration::from_secs(20)).expect("armed");
    c.takeoff(10.0).expect("take-off accepted");
    c.climb_to(10.0, Duration::from_secs(20)).expect("at 10 m");
    c
}

#[test]
fn a_gps_glitch_is_rejected_by_the_ekf_then_accepted_after_its_retry_time() {
    let sim = sim();
    let mut c = airborne(&sim);
    let before = sim.state();
    param_set(&c, "SIM_GPS1_GLTCH_X", 0.0005);
    assert!(c.wait(Duration::from_secs(5), |t| t
        .gps_position
        .is_some_and(|g| (g.lat - before.lat - 0.0005).abs() < 2e-6)));
    // The receiver jumped; the estimate did not.
    let p = c.telemetry.position.unwrap();
    assert!(
        (p.lat - before.lat).abs() < 2e-6,
        "{} vs {}",
        p.lat,
        before.lat
    );
    c.pump(Duration::from_millis(300));
    assert!(
        c.texts.iter().any(|t| t == "GPS Glitch or Compass error"),
        "{:?}",
        c.texts
    );
    // EKF3's position retry time (10 s with GPS velocity) later it resets to the GPS.
    assert!(
        c.wait(Duration::from_secs(5), |t| t.position.is_some_and(|p| (p
            .lat
            - before.lat
            - 0.0005)
            .abs()
            < 2e-6))
    );
    c.pump(Duration::from_millis(300));
    assert!(
        c.texts.iter().any(|t| t == "Glitch cleared"),
        "{:?}",
        c.texts
    );
    let s = sim.state();
    assert!(
        s.t - before.t >= 10.0,
        "accepted after {} s",
        s.t - before.t
    );
    assert!((s.lat - before.lat).abs() < 2e-6, "the true position stays");
    assert!((s.est_lat - s.lat - 0.0005).abs() < 2e-6);
    assert!((s.gps_lat - s.lat - 0.0005).abs() < 2e-6);
}

#[test]
fn a_low_voltage_triggers_the_battery_failsafe_once_and_it_latches() {
    let sim = sim();
    let mut c = airborne(&sim);
    param_set(&c, "SIM_BATT_VOLTAGE", 10.1);
    assert!(
        c.wait(Duration::from_secs(5), |t| t.battery.is_some_and(|b| (b
            .voltage_v
            - 10.1)
            .abs()
            < 0.01))
    );
    // BATT_LOW_TIMER: 10 s low before the failsafe.
    assert!(c.wait(Duration::from_secs(5), |t| t.system_status
        == MavState::MAV_STATE_CRITICAL as u8));
    c.pump(Duration::from_millis(300));
    let low: Vec<&String> = c
        .texts
        .iter()
        .filter(|t| t.starts_with("Battery 1 is low 10.10V used "))
        .collect();
    assert_eq!(low.len(), 1, "{:?}", c.texts);
    assert!(c.texts.iter().any(|t| t == "Battery Failsafe"));
    // No action with copter.parm's BATT_FS_LOW_ACT 0: still GUIDED; the voltage recovers,
    // the failsafe stays.
    assert_eq!(c.telemetry.mode, Some(copter_mode::GUIDED));
    param_set(&c, "SIM_BATT_VOLTAGE", 12.6);
    assert!(c.wait(Duration::from_secs(5), |t| t
        .battery
        .is_some_and(|b| b.voltage_v > 12.5)));
    c.pump(Duration::from_millis(1500));
    assert_eq!(
        c.telemetry.system_status,
        MavState::MAV_STATE_CRITICAL as u8
    );
    assert!(sim.state().battery_failsafe);
}

#[test]
fn a_components_heartbeat_is_forwarded_to_the_other_ports() {
    let sim = sim();
    let mut gcs = GroundStation::connect(&sim.endpoint(0).unwrap(), 255, 190).unwrap();
    let mut gimbal = GroundStation::connect(&sim.endpoint(1).unwrap(), 1, 154).unwrap();
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GIMBAL,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    let mut seen = false;
    for _ in 0..30 {
        gimbal.send(&hb);
        gcs.pump(Duration::from_millis(100));
        if let Some(c) = gcs.telemetry.components.get(&154) {
            assert_eq!(c.mav_type, MavType::MAV_TYPE_GIMBAL as u8);
            assert!(!c.first_heard_armed);
            seen = true;
            break;
        }
    }
    assert!(seen, "the gimbal's HEARTBEAT reached port 0");
    // Not sent back on the port it came in on; the autopilot's heartbeat still counts as
    // the vehicle's.
    gimbal.pump(Duration::from_millis(300));
    assert!(!gimbal.telemetry.components.contains_key(&154));
    assert!(gcs.wait(Duration::from_secs(5), |t| t.heartbeats > 0));
}

#[test]
fn the_processor_load_is_reported_in_sys_status() {
    let sim = sim();
    let mut c = GroundStation::connect(&sim.endpoint(0).unwrap(), 255, 190).unwrap();
    assert!(c.wait(Duration::from_secs(10), |t| t.load_pct.is_some()));
    sim.set_load(950);
    assert!(c.wait(Duration::from_secs(5), |t| t.load_pct == Some(95.0)));
}
