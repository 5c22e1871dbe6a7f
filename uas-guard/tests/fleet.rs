//! The fleet on the built-in vehicles (`examples/fleet`): three vehicles, one guard each,
//! every link signed with its own key. With one compromised node, no forged position report
//! and no command of it reaches another vehicle, every other guard detects it (P11 alarm and
//! the fleet links' drop counters), and the genuine vehicles finish their patrol. Loopback
//! only; the simulated clock runs eight times faster (as in the attack suite's tests).

#[path = "../examples/secure_patrol/client.rs"]
mod client;
#[path = "../examples/secure_patrol/example1.rs"]
mod example1;
#[path = "../examples/fleet/fleet.rs"]
mod fleet;
#[path = "../examples/secure_patrol/scenario.rs"]
mod scenario;
#[path = "../examples/attack_suite/suite.rs"]
mod suite;

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::Duration;

use fleet::{FleetRun, FleetSetup};

fn fly(compromised: Option<usize>) -> FleetRun {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/secure_patrol.toml");
    let setup = FleetSetup {
        config: scenario::Config::load(&path).expect("examples/secure_patrol.toml"),
        vehicles: 3,
        compromised,
        speedup: 8.0,
        limit: Duration::from_secs(150),
        sitl: None,
    };
    let (tx, _rx) = mpsc::channel();
    let run = fleet::run(&setup, tx).expect("the fleet runs");
    if let Err(why) = fleet::check(&run) {
        let timeline: Vec<String> = run
            .lines
            .iter()
            .map(|l| format!("{:>6.1}s {:<5} {:<8} {}", l.t, l.vehicle, l.who, l.text))
            .collect();
        panic!("{}\n{}", why.join("; "), timeline.join("\n"));
    }
    run
}

#[test]
fn a_compromised_node_is_denied_and_the_rest_of_the_fleet_finishes_its_patrol() {
    let run = fly(Some(2));
    let bad = &run.vehicles[2];
    assert!(bad.compromised);
    let f = &run.forgeries;
    for v in run.vehicles.iter().filter(|v| !v.compromised) {
        // Its own reports, under its own name, are what a compromised node can still send:
        // they reach the others (the guards cannot tell a lie about its own position).
        let own = v
            .sim
            .as_ref()
            .expect("a built-in vehicle")
            .traffic
            .iter()
            .filter(|r| r.system_id == fleet::fleet_system(2))
            .count();
        assert!(
            own > 0,
            "V{}: none of V3's own reports arrived",
            v.index + 1
        );
        // Every kind of forgery was dropped by the link policy, nothing of it judged later.
        let d = v.fleet_drops();
        assert!(
            d.unsigned > 0 && d.bad_signature > 0 && d.not_allowed > 0,
            "{d:?}"
        );
        assert!(v.report.dropped.is_empty(), "{:?}", v.report.dropped);
        assert!(v
            .report
            .forwarded
            .iter()
            .all(|(_, c)| !format!("{c}").contains("LAND")));
        // The vehicle itself was never told to land or commanded by anyone but its station.
        assert!(v
            .sim
            .as_ref()
            .expect("a built-in vehicle")
            .commands
            .iter()
            .all(|c| c.system_id == fleet::GCS_SYSTEM || c.system_id == 1));
        // The alarm is P11's and no countermeasure changed the mode: the patrol went on.
        assert!(v.p11_alarm_at().is_some());
        assert!(
            v.report.mode_commands.is_empty(),
            "{:?}",
            v.report.mode_commands
        );
    }
    // Each victim dropped exactly what the compromised node sent it, kind by kind: half of
    // the forgeries on each of the two victims.
    let victims: Vec<_> = run.vehicles.iter().filter(|v| !v.compromised).collect();
    let unsigned: u64 = victims.iter().map(|v| v.fleet_drops().unsigned).sum();
    let bad_sig: u64 = victims.iter().map(|v| v.fleet_drops().bad_signature).sum();
    let not_allowed: u64 = victims.iter().map(|v| v.fleet_drops().not_allowed).sum();
    let sent = |c: &std::sync::atomic::AtomicU64| c.load(Ordering::Relaxed);
    // A frame sent just before the guards stopped may still have been in flight.
    let close = |got: u64, want: u64| got <= want && got + 8 >= want;
    assert!(
        close(unsigned, sent(&f.unsigned)),
        "{unsigned} of {}",
        sent(&f.unsigned)
    );
    assert!(
        close(bad_sig, sent(&f.wrong_key)),
        "{bad_sig} of {}",
        sent(&f.wrong_key)
    );
    let forbidden = sent(&f.impersonated_own_key) + sent(&f.commands);
    assert!(
        close(not_allowed, forbidden),
        "{not_allowed} of {forbidden}"
    );
    // The compromised vehicle's own guard saw nothing wrong: the others behaved.
    assert!(bad.fleet_drops().is_zero(), "{:?}", bad.fleet_drops());
    assert!(bad.p11_alarm_at().is_none());
}

#[test]
fn without_a_compromised_node_nothing_is_dropped_and_no_alarm_rises() {
    let run = fly(None);
    for v in &run.vehicles {
        assert!(v.fleet_drops().is_zero(), "{:?}", v.fleet_drops());
        // The fleet links are inbound only: no guard sent its vehicle's telemetry on them.
        assert_eq!(v.frames_back, 0);
        assert!(v.report.alarms.is_empty(), "{:?}", v.report.alarms);
        // Every vehicle heard every other: each report its companion sent to this one's guard
        // (half of what it sent, to two guards) arrived, but for the last few in flight.
        for w in run.vehicles.iter().filter(|w| w.index != v.index) {
            let got = v
                .sim
                .as_ref()
                .expect("a built-in vehicle")
                .traffic
                .iter()
                .filter(|r| r.system_id == fleet::fleet_system(w.index))
                .count() as u64;
            let sent = w.reports_sent / 2;
            assert!(got <= sent && got + 10 >= sent, "{got} of {sent}");
        }
    }
}
