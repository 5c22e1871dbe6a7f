//! The attack suite on the built-in vehicle (`examples/attack_suite`): each scenario flies
//! the secure patrol with the suite's guard in the path, injects its attack, and must show
//! the alarm, the countermeasure and the outcome ([`scenarios::check`]); each test also pins
//! what is particular to its scenario. Loopback only.

#[path = "../examples/secure_patrol/client.rs"]
mod client;
#[path = "../examples/secure_patrol/example1.rs"]
mod example1;
#[path = "../examples/secure_patrol/scenario.rs"]
mod scenario;
#[path = "../examples/attack_suite/scenarios.rs"]
mod scenarios;
#[path = "../examples/attack_suite/suite.rs"]
mod suite;

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use scenarios::{Run, Scenario, Setup};
use uas_mavlink::telemetry::copter_mode;

fn run(sc: Scenario) -> Run {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/secure_patrol.toml");
    let setup = Setup {
        config: scenario::Config::load(&path).expect("examples/secure_patrol.toml"),
        connect: None,
        operator: None,
        speedup: 8.0,
        limit: Duration::from_secs(150),
        out: None,
    };
    let (tx, _rx) = mpsc::channel();
    let r = scenarios::run(sc, &setup, tx).expect("the scenario runs");
    if let Err(why) = scenarios::check(&r) {
        let timeline: Vec<String> = r
            .lines
            .iter()
            .map(|l| format!("{:>6.1}s {:<8} {}", l.t, l.who, l.text))
            .collect();
        panic!("{}: {}\n{}", sc.name(), why.join("; "), timeline.join("\n"));
    }
    r
}

/// The alarm came after the injection, and the countermeasure after the alarm.
fn ordered(r: &Run) {
    let inj = r.injected_at.expect("injected");
    let (alarm, _) = r.alarm.as_ref().expect("an alarm");
    assert!(*alarm >= inj - 0.2, "alarm {alarm} before the attack {inj}");
    if let Some((cm, _)) = &r.countermeasure {
        assert!(cm >= alarm, "countermeasure {cm} before the alarm {alarm}");
    }
}

#[test]
fn route_into_the_nofly_area_is_turned_home_before_it_gets_there() {
    let r = run(Scenario::Route);
    ordered(&r);
    assert!(r.closest_m.is_some_and(|d| d > 5.0), "{:?}", r.closest_m);
}

#[test]
fn gps_spoofing_lands_in_place_before_the_ekf_takes_the_spoofed_position() {
    let r = run(Scenario::GpsSpoofing);
    ordered(&r);
    // Both tracks: the GPS said something else than where the vehicle was.
    let apart = r
        .truth
        .iter()
        .zip(&r.gps)
        .map(|(a, b)| uas_mavlink::geo::LocalFrame { lat: a.0, lon: a.1 }.distance(*a, *b))
        .fold(0.0, f64::max);
    assert!(apart > 40.0, "the GPS was {apart:.0} m off at most");
    assert!(r
        .report
        .mode_commands
        .iter()
        .all(|m| m.mode == copter_mode::LAND));
}

#[test]
fn low_battery_returns_and_the_return_stays_latched() {
    let r = run(Scenario::LowBattery);
    ordered(&r);
    let auto = r
        .report
        .dropped
        .iter()
        .find(|d| d.command.target_mode() == Some(copter_mode::AUTO))
        .expect("the AUTO after the recovery was dropped");
    assert!(auto.reason.contains("countermeasure"), "{}", auto.reason);
    // The alarm stayed up (P14 latches): one rising edge only.
    assert_eq!(r.report.alarms.len(), 1, "{:?}", r.report.alarms);
}

#[test]
fn an_unauthorized_ground_station_is_denied_every_command() {
    let r = run(Scenario::Injection);
    assert!(r
        .report
        .dropped
        .iter()
        .all(|d| d.reason.contains("system 66") || d.reason.contains("countermeasure")));
    assert!(r.report.alarms.is_empty(), "{:?}", r.report.alarms);
}

#[test]
fn on_a_signed_link_every_forged_frame_is_dropped_and_counted() {
    let r = run(Scenario::InjectionSigned);
    ordered(&r);
    let gcs_link = &r.report.links[1].1;
    assert!(gcs_link.drops().unsigned >= 10, "{:?}", gcs_link.drops());
    // Nothing of the forger's was judged as a command: the link dropped it first.
    assert!(r.report.dropped.is_empty(), "{:?}", r.report.dropped);
}

#[test]
fn a_component_plugged_in_during_the_flight_returns_the_vehicle() {
    let r = run(Scenario::Component);
    ordered(&r);
    let c = r
        .report
        .telemetry
        .components
        .get(&scenarios::ROGUE_COMPONENT)
        .expect("seen");
    assert!(c.first_heard_armed);
}

#[test]
fn deauthentication_frames_deny_commands_while_they_last() {
    let r = run(Scenario::Deauth);
    ordered(&r);
    assert!(r
        .report
        .dropped
        .iter()
        .any(|d| d.reason.contains("CmdDeny")));
}

#[test]
fn video_with_forged_metadata_is_denied() {
    let r = run(Scenario::Video);
    ordered(&r);
}

#[test]
fn a_cpu_load_over_the_limit_holds_commands_off() {
    let r = run(Scenario::CpuLoad);
    ordered(&r);
    assert!(r
        .report
        .dropped
        .iter()
        .any(|d| d.reason.contains("ProcessInterrupt")));
}
