//! The fence bindings tick by tick, without a vehicle: telemetry in, actions out.

use std::time::Duration;

use uas_guard::runner::{SafeAction, Tick};
use uas_mavlink::command::Command;
use uas_mavlink::telemetry::{copter_mode, Battery, Position, Telemetry};
use vendor_fence::fly::zones;
use vendor_fence::{battery_level, FenceBindings, LOW_BATTERY};

/// Telemetry of an armed (or not) vehicle `east` metres east of home with `pct` % left.
fn telemetry(armed: bool, east: f64, pct: u8) -> Telemetry {
    let home = uas_sim::SimConfig::default().home;
    let (lat, lon) = home.to_geo(east, 0.0);
    let mut t = Telemetry::new(1);
    t.heartbeats = 1;
    t.armed = armed;
    t.mode = Some(copter_mode::AUTO);
    t.position = Some(Position {
        lat,
        lon,
        rel_alt_m: if armed { 20.0 } else { 0.0 },
        ..Position::default()
    });
    t.battery = Some(Battery {
        voltage_v: 12.0,
        current_a: None,
        remaining_pct: Some(pct),
    });
    t
}

struct Ticker {
    runner: uas_guard::runner::Runner<uas_guard::runner::Single<FenceBindings>>,
    zones: uas_guard::zones::ZoneMap,
    n: u64,
}

impl Ticker {
    fn new() -> Ticker {
        Ticker {
            runner: FenceBindings::runner(SafeAction::Land),
            zones: zones(uas_sim::SimConfig::default().home, 150.0),
            n: 0,
        }
    }

    fn tick(&mut self, t: &Telemetry, commands: &[Command]) -> Tick {
        let obs = uas_guard::runner::Observation {
            tick: self.n,
            elapsed: Duration::from_millis(100 * self.n),
            telemetry: t,
            zones: &self.zones,
            commands,
            events: &[],
            in_path: true,
            drops: Default::default(),
            route: None,
            now: None,
        };
        self.n += 1;
        self.runner.tick(&obs)
    }
}

fn mode(t: &Tick) -> Option<u32> {
    t.actions.mode.as_ref().map(|m| m.mode)
}

#[test]
fn battery_levels_are_quarters() {
    let levels: Vec<i64> = [0, 24, 25, 49, 50, 74, 75, 100]
        .into_iter()
        .map(battery_level)
        .collect();
    assert_eq!(levels, [0, 0, 1, 1, 2, 2, 3, 3]);
}

#[test]
fn a_healthy_flight_asks_for_nothing() {
    let mut k = Ticker::new();
    for t in [
        telemetry(false, 0.0, 100),
        telemetry(true, 0.0, 99),
        telemetry(true, 100.0, 80),
        telemetry(true, 100.0, 60),
        telemetry(false, 0.0, 55),
    ] {
        let tick = k.tick(&t, &[]);
        assert_eq!(tick.actions.mode, None);
        assert!(tick.actions.alarms.is_empty() && !tick.actions.lock);
        assert_eq!(tick.tripped, None);
    }
}

#[test]
fn low_battery_latches_the_alarm_and_rtl_then_land_when_empty() {
    let mut k = Ticker::new();
    k.tick(&telemetry(false, 0.0, 100), &[]);
    k.tick(&telemetry(true, 50.0, 60), &[]);
    let low = k.tick(&telemetry(true, 50.0, 45), &[]);
    assert_eq!(low.raised, [LOW_BATTERY]);
    assert_eq!(low.actions.alarms, [LOW_BATTERY]);
    assert_eq!(mode(&low), Some(copter_mode::RTL));
    assert_eq!(low.actions.mode.as_ref().unwrap().reason, LOW_BATTERY);
    assert!(low.actions.lock);
    // A reading that bounces back over 50 % in flight keeps the level (and the alarm): no
    // assumption breaks, no new edge.
    let bounce = k.tick(&telemetry(true, 50.0, 52), &[]);
    assert_eq!(bounce.tripped, None);
    assert_eq!(bounce.raised, Vec::<String>::new());
    assert_eq!(bounce.actions.alarms, [LOW_BATTERY]);
    assert_eq!(bounce.machines["battery"], 1);
    // While RTL is requested the lock drops a switch back to AUTO, read in this tick and
    // judged in the next.
    k.tick(
        &telemetry(true, 40.0, 40),
        &[Command::SetMode(copter_mode::AUTO)],
    );
    let judged = k.tick(&telemetry(true, 30.0, 30), &[]);
    assert!(matches!(
        judged.verdicts[..],
        [uas_guard::runner::Verdict::Drop(_)]
    ));
    // Under 25 %: LAND.
    let empty = k.tick(&telemetry(true, 20.0, 20), &[]);
    assert_eq!(mode(&empty), Some(copter_mode::LAND));
    // Disarmed: the alarm falls and the request is withdrawn.
    let down = k.tick(&telemetry(false, 20.0, 20), &[]);
    assert_eq!(down.actions.mode, None);
    assert!(down.actions.alarms.is_empty());
    assert_eq!(down.tripped, None);
}

#[test]
fn outside_the_fence_asks_for_rtl_without_an_alarm() {
    let mut k = Ticker::new();
    k.tick(&telemetry(false, 0.0, 100), &[]);
    assert_eq!(mode(&k.tick(&telemetry(true, 140.0, 90), &[])), None);
    let out = k.tick(&telemetry(true, 160.0, 90), &[]);
    assert_eq!(mode(&out), Some(copter_mode::RTL));
    assert_eq!(
        out.actions.mode.as_ref().unwrap().reason,
        "outside the fence"
    );
    assert!(out.actions.alarms.is_empty());
    // Back inside: the request is withdrawn (the vehicle stays in RTL; nothing switches it
    // back).
    assert_eq!(mode(&k.tick(&telemetry(true, 100.0, 90), &[])), None);
}
