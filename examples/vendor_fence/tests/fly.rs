//! The fence guard flown on the built-in simulated vehicle (127.0.0.1 only): the low-battery
//! alarm and its RTL, and the fence breach and its RTL (that one with the vehicle at
//! `connect`, as `--connect` runs), each to a landing at home.

use std::path::PathBuf;
use std::time::Duration;

use uas_guard::serde_json::Value;
use uas_mavlink::telemetry::copter_mode;
use uas_sim::{SimConfig, SimHandle, SimState};
use vendor_fence::fly::{fly, Flight, Outcome};
use vendor_fence::LOW_BATTERY;

/// `MAV_CMD_DO_SET_MODE`.
const DO_SET_MODE: u32 = 176;

fn flight(name: &str) -> (Flight, PathBuf) {
    let trace =
        std::env::temp_dir().join(format!("vendor-fence-{name}-{}.jsonl", std::process::id()));
    let mut f = Flight::default();
    f.sim.speedup = 10.0;
    f.sim.gps_delay_s = 4.0;
    f.limit = Duration::from_secs(120);
    f.trace = Some(trace.clone());
    (f, trace)
}

fn ticks(trace: &PathBuf) -> Vec<Value> {
    let text = std::fs::read_to_string(trace).expect("the trace was written");
    let _ = std::fs::remove_file(trace);
    text.lines()
        .map(|l| uas_guard::serde_json::from_str(l).expect("a trace line is JSON"))
        .collect()
}

fn tick(lines: &[Value], n: u64) -> &Value {
    lines
        .iter()
        .find(|l| l["tick"] == n)
        .unwrap_or_else(|| panic!("no trace line for tick {n}"))
}

/// The vehicle flew, no failsafe tripped, and it ended disarmed and landed at home in RTL;
/// the simulated vehicle (`sim`, its state at the end) received the guard's DO_SET_MODE RTL
/// (system 1, component 191).
fn assert_home_by_rtl(o: &Outcome, sim: &SimState) {
    assert!(
        o.flown,
        "the ground station flew the mission: {:?}",
        o.script
    );
    assert_eq!(o.report.failsafe, None);
    assert!(o.ended_home, "disarmed at home: {:?}", o.report.telemetry);
    assert!(!sim.armed && sim.landed, "{sim:?}");
    assert_eq!(sim.mode, copter_mode::RTL);
    assert!(
        sim.commands.iter().any(|c| c.command == DO_SET_MODE
            && c.system_id == 1
            && c.component_id == 191
            && c.params[1] == copter_mode::RTL as f32),
        "the guard's RTL reached the vehicle: {:?}",
        sim.commands
    );
}

#[test]
fn low_battery_raises_the_alarm_once_and_returns_home() {
    let (mut f, trace) = flight("battery");
    // 50 % after 100 simulated seconds of flight: about 10 s at 10x.
    f.sim.battery_s = 200.0;
    let o = fly(&f, None).unwrap();
    let lines = ticks(&trace);
    assert_home_by_rtl(&o, o.sim.as_ref().expect("the built-in vehicle"));
    let r = &o.report;
    let [(alarm_tick, name)] = &r.alarms[..] else {
        panic!("one alarm: {:?}", r.alarms);
    };
    assert_eq!(name, LOW_BATTERY);
    // It rose when the battery fell below 50 % (level 1), in flight.
    let battery = |n: u64| tick(&lines, n)["vehicle"]["battery_pct"].as_u64().unwrap();
    assert!(battery(*alarm_tick) < 50, "{}", battery(*alarm_tick));
    assert!(battery(alarm_tick - 1) >= 50, "{}", battery(alarm_tick - 1));
    assert_eq!(tick(&lines, *alarm_tick)["vehicle"]["armed"], true);
    assert_eq!(tick(&lines, *alarm_tick)["machines"]["mode"], "Rtl");
    // The level is in every tick's actions until the vehicle disarmed, the edge reported once.
    let up = lines
        .iter()
        .filter(|l| l["actions"]["alarms"][0] == LOW_BATTERY)
        .count();
    assert!(up > 20, "the alarm is up for the return: {up} ticks");
    // The countermeasure: RTL in the alarm's tick, acknowledged; no LAND (the battery
    // stayed above 25 %).
    let first = r.mode_commands.first().expect("a mode command");
    assert_eq!(
        (first.mode, first.tick, first.result),
        (copter_mode::RTL, *alarm_tick, Some(0))
    );
    assert_eq!(first.reason, LOW_BATTERY);
    assert!(r.mode_commands.iter().all(|c| c.mode == copter_mode::RTL));
    let end = o.sim.as_ref().unwrap().battery_pct;
    assert!((25.0..50.0).contains(&end), "battery at the end: {end}");
}

#[test]
fn leaving_the_fence_commands_rtl_without_an_alarm() {
    let (mut f, trace) = flight("fence");
    // The second waypoint is 100 m outside the fence (150 m around home).
    f.route = vec![(60.0, 60.0), (250.0, 0.0)];
    // The vehicle at `connect`, as an autopilot is: the path of `--connect`.
    let vehicle = SimHandle::spawn(SimConfig {
        listen: vec!["127.0.0.1:0".into()],
        ..f.sim.clone()
    })
    .unwrap();
    f.connect = vehicle.endpoint(0);
    let o = fly(&f, None).unwrap();
    assert!(o.sim.is_none(), "no vehicle of its own with `connect`");
    let lines = ticks(&trace);
    let state = vehicle.state();
    vehicle.stop();
    assert_home_by_rtl(&o, &state);
    let r = &o.report;
    assert_eq!(r.alarms, []);
    let first = r.mode_commands.first().expect("a mode command");
    assert_eq!(
        (first.mode, first.result, first.reason.as_str()),
        (copter_mode::RTL, Some(0), "outside the fence")
    );
    // Commanded in the first tick outside the fence, not before.
    let at = tick(&lines, first.tick);
    assert_eq!(at["machines"]["in_fence"], false);
    assert_eq!(tick(&lines, first.tick - 1)["machines"]["in_fence"], true);
    let east = |l: &Value| {
        let (lat, lon) = (l["vehicle"]["lat"].as_f64(), l["vehicle"]["lon"].as_f64());
        f.home.to_local(lat.unwrap(), lon.unwrap()).0
    };
    assert!(east(at) > 150.0, "{}", east(at));
    // The battery never ran low.
    assert!(lines.iter().all(|l| l["machines"]["alarm"] != true));
}
