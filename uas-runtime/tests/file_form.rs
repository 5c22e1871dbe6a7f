//! `gr1!(file = "..")`: the repaired Example 1 actuator and monitor from
//! `examples/specs/`, in closed loop on a mission with a waypoint-clearing attack.

uas_runtime::gr1!(file = "../examples/specs/example1_actuator.gr1");
uas_runtime::gr1!(file = "../examples/specs/example1_monitor.gr1");

#[test]
fn attack_is_detected_and_answered_with_rtl() {
    let mut act = Actuator::new();
    let mut mon = Monitor::new();
    let mut a = act.start(&actuator::Inputs::default()).unwrap();
    let mut alarm = mon
        .start(&monitor::Inputs::default())
        .unwrap()
        .wp_clear_attack;
    let mut landed_after_attack = false;
    let mut detected = false;
    for t in 1..200 {
        // The attacker clears the mission and uploads new waypoints at t = 40, 41 while the
        // vehicle is in the no-fly zone.
        let mi = monitor::Inputs {
            act_armed: a.armed,
            act_mode_auto: a.mode_auto,
            wp_clear_cmd: t == 40,
            new_wp: t == 41,
            nofly_zone: (38..60).contains(&t),
        };
        alarm = match mon.step(&mi) {
            Ok(o) => o.wp_clear_attack,
            Err(e) => panic!("monitor: {e}"),
        };
        let ai = actuator::Inputs {
            takeoff: t < 5,
            auto: t > 5,
            attack: alarm,
        };
        a = act.step(&ai).unwrap();
        detected |= alarm;
        if t < 40 {
            assert!(!alarm, "false alarm at {t}");
        }
        if a.mode_rtl && !a.armed && a.zone == actuator::Zone::Start {
            landed_after_attack = true;
        }
    }
    // The alarm is latched until the vehicle disarms after landing.
    assert!(detected, "the attack was not detected");
    assert!(!alarm, "the alarm outlived the flight");
    assert!(landed_after_attack, "the actuator did not return and land");
}
