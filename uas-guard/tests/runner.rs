//! The runner without links: one machine and a monitor + actuator pair, wiring, alarm edges, a
//! safety-assumption violation, a panic in the bindings, the countermeasure lock and the
//! one-tick delay of verdicts; and the framer on hostile bytes.

use std::time::Duration;

use serde_json::{json, Value};
use uas_guard::runner::{
    Actions, Bindings, FailsafeReason, MachineBindings, ModeRequest, Observation, Pair, Runner,
    SafeAction, Verdict,
};
use uas_guard::zones::ZoneMap;
use uas_mavlink::command::Command;
use uas_mavlink::frame::{encode, Framer, LinkStats, MavHeader, MavMessage};
use uas_mavlink::geo::LocalFrame;
use uas_mavlink::mavlink::dialects::ardupilotmega::{MavCmd, COMMAND_LONG_DATA, HEARTBEAT_DATA};
use uas_mavlink::telemetry::{copter_mode, Battery, Telemetry};

uas_runtime::gr1! {
    /// Raises `alarm` when `fault` comes; the environment promises no two faults in a row.
    machine Watch {
        env { fault: bool }
        sys { alarm: bool }
        assume { init !fault; calm: always fault -> !next(fault); }
        guarantee { init !alarm; always next(alarm) <-> next(fault) | alarm; }
    }
    /// Goes home once told to, and stays.
    machine Act {
        env { go: bool, attack: bool }
        sys { home: bool, moving: bool }
        assume { init !go & !attack; }
        guarantee {
            init !home & !moving;
            always next(home) <-> home | attack;
            always next(moving) <-> go & !home & !attack;
        }
    }
}

/// Test bindings: `fault` when the observation has a MissionClear command; `go` with AUTO;
/// panics on a PARAM_SET named PANIC.
#[derive(Default)]
struct B {
    ticks: u32,
}

impl Bindings for B {
    type Monitor = Watch;
    type Actuator = Act;
    fn monitor_inputs(&mut self, obs: &Observation<'_>) -> watch::Inputs {
        self.ticks += 1;
        if obs
            .commands
            .iter()
            .any(|c| matches!(c, Command::ParamSet { name, .. } if name == "PANIC"))
        {
            panic!("bindings failed on purpose");
        }
        watch::Inputs {
            fault: obs.commands.contains(&Command::MissionClear),
        }
    }
    fn actuator_inputs(&mut self, obs: &Observation<'_>, m: &watch::Outputs) -> act::Inputs {
        act::Inputs {
            go: obs.commands.contains(&Command::SetMode(copter_mode::AUTO)),
            attack: m.alarm,
        }
    }
    fn actions(&mut self, _: &Observation<'_>, m: &watch::Outputs, a: &act::Outputs) -> Actions {
        Actions {
            mode: a.home.then(|| ModeRequest {
                mode: copter_mode::RTL,
                reason: "home".into(),
            }),
            alarms: if m.alarm {
                vec!["alarm".into()]
            } else {
                vec![]
            },
            lock: a.home,
        }
    }
    fn verdict(&mut self, c: &Command, a: &act::Outputs) -> Verdict {
        match c {
            Command::SetMode(m) if *m == copter_mode::AUTO && !a.moving => {
                Verdict::Drop("not moving".into())
            }
            _ => Verdict::Forward,
        }
    }
    fn record(
        &self,
        (mi, mo): (&watch::Inputs, &watch::Outputs),
        (ai, ao): (&act::Inputs, &act::Outputs),
    ) -> Value {
        json!({"fault": mi.fault, "alarm": mo.alarm, "go": ai.go, "attack": ai.attack, "home": ao.home, "moving": ao.moving})
    }
}

fn zones() -> ZoneMap {
    ZoneMap {
        home: LocalFrame { lat: 0.0, lon: 0.0 },
        zones: vec![],
    }
}

fn tick(r: &mut Runner<Pair<B>>, t: u64, commands: &[Command]) -> uas_guard::runner::Tick {
    let tel = Telemetry::new(1);
    let z = zones();
    let obs = Observation {
        tick: t,
        elapsed: Duration::from_millis(100 * t),
        telemetry: &tel,
        zones: &z,
        commands,
        events: &[],
        in_path: true,
        drops: Default::default(),
        route: None,
        now: None,
    };
    r.tick(&obs)
}

#[test]
fn monitor_alarm_reaches_the_actuator_and_verdicts_come_one_tick_later() {
    let mut r = Runner::new(Watch::new(), Act::new(), B::default(), SafeAction::Rtl);
    let t0 = tick(&mut r, 0, &[]);
    assert_eq!(t0.machines["home"], false);
    // AUTO read in tick 1, judged in tick 2 by `moving` (next(moving) <-> go & ...).
    let t1 = tick(&mut r, 1, &[Command::SetMode(copter_mode::AUTO)]);
    assert!(t1.verdicts.is_empty());
    let t2 = tick(&mut r, 2, &[]);
    assert_eq!(t2.machines["moving"], true);
    assert_eq!(t2.verdicts, vec![Verdict::Forward]);
    // A fault: the alarm in the same tick, the actuator goes home in the next one.
    let t3 = tick(&mut r, 3, &[Command::MissionClear]);
    assert_eq!(
        (t3.machines["alarm"].clone(), t3.machines["attack"].clone()),
        (json!(true), json!(true))
    );
    assert_eq!(t3.verdicts, vec![]);
    assert_eq!(t3.actions.alarms, vec!["alarm".to_string()]);
    assert_eq!(t3.raised, vec!["alarm".to_string()], "the rising edge");
    let t4 = tick(
        &mut r,
        4,
        &[
            Command::SetMode(copter_mode::AUTO),
            Command::SetMode(copter_mode::LAND),
        ],
    );
    assert_eq!(t4.machines["home"], true);
    // The alarm is latched: still up (a level), but no new edge.
    assert_eq!(t4.actions.alarms, vec!["alarm".to_string()]);
    assert!(t4.raised.is_empty(), "{:?}", t4.raised);
    assert!(t4.actions.lock && t4.actions.mode.as_ref().unwrap().mode == copter_mode::RTL);
    // Judged in tick 5 under the lock: AUTO dropped by the lock, LAND let through.
    let t5 = tick(&mut r, 5, &[]);
    assert!(matches!(&t5.verdicts[0], Verdict::Drop(why) if why.contains("countermeasure")));
    assert_eq!(t5.verdicts[1], Verdict::Forward);
    assert!(r.failsafe().is_none());
}

#[test]
fn a_broken_safety_assumption_trips_the_failsafe() {
    let mut r = Runner::new(Watch::new(), Act::new(), B::default(), SafeAction::Land);
    tick(&mut r, 0, &[]);
    tick(&mut r, 1, &[Command::MissionClear]);
    // Two faults in a row break `calm`.
    let t = tick(
        &mut r,
        2,
        &[
            Command::MissionClear,
            Command::ParamSet {
                name: "X".into(),
                value: 1.0,
            },
        ],
    );
    let f = t.tripped.expect("tripped");
    assert_eq!(
        f.reason,
        FailsafeReason::Assumption {
            machine: "Watch".into(),
            assumption: "calm".into(),
            initial: false
        }
    );
    assert_eq!((f.action, f.tick), (SafeAction::Land, 2));
    assert_eq!(t.actions.mode.unwrap().mode, copter_mode::LAND);
    assert!(t.machines.is_null());
    // Latched: later ticks do not step the machines, ask for LAND, and lock.
    let before = r.bindings().ticks;
    let t = tick(&mut r, 3, &[Command::SetMode(copter_mode::AUTO)]);
    assert!(t.tripped.is_none() && t.actions.lock);
    assert_eq!(r.bindings().ticks, before);
    // The commands read in tick 2 (a mission clear, a parameter write) are judged now, by the
    // lock.
    assert!(
        matches!(&t.verdicts[..], [Verdict::Drop(_), Verdict::Drop(_)]),
        "{:?}",
        t.verdicts
    );
    let t = tick(&mut r, 4, &[]);
    assert!(
        matches!(&t.verdicts[..], [Verdict::Drop(_)]),
        "AUTO is locked"
    );
    assert!(r.failsafe().is_some());
}

#[test]
fn a_panic_in_the_bindings_is_a_runtime_error_failsafe() {
    let mut r = Runner::new(Watch::new(), Act::new(), B::default(), SafeAction::Rtl);
    tick(&mut r, 0, &[]);
    // Silence the default panic message of the intended panic.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let t = tick(
        &mut r,
        1,
        &[Command::ParamSet {
            name: "PANIC".into(),
            value: 0.0,
        }],
    );
    std::panic::set_hook(hook);
    let f = t.tripped.expect("tripped");
    match f.reason {
        FailsafeReason::RuntimeError { message } => {
            assert!(message.contains("bindings failed on purpose"))
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(t.actions.mode.unwrap().mode, copter_mode::RTL);
}

uas_runtime::gr1! {
    /// One machine: returns home for good once the battery is low (the battery does not
    /// recover), raises `alarm` while the ground station clears the mission.
    machine Fence {
        env { low: bool, cleared: bool }
        sys { rtl: bool, alarm: bool }
        assume { charged: init !low; steady: always low -> next(low); }
        guarantee {
            init !rtl & !alarm;
            always next(rtl) <-> rtl | next(low);
            always next(alarm) <-> next(cleared);
        }
    }
}

/// The single machine's bindings: `low` from the battery signal, `cleared` from the commands;
/// take-off commands go through only while the mission is not being cleared.
#[derive(Default)]
struct FenceBindings {
    stepped: u32,
}

impl MachineBindings for FenceBindings {
    type Machine = Fence;
    fn inputs(&mut self, obs: &Observation<'_>) -> fence::Inputs {
        self.stepped += 1;
        fence::Inputs {
            low: uas_guard::signals::battery_low(obs),
            cleared: obs.commands.contains(&Command::MissionClear),
        }
    }
    fn actions(&mut self, _: &Observation<'_>, o: &fence::Outputs) -> Actions {
        Actions {
            mode: o.rtl.then(|| ModeRequest {
                mode: copter_mode::RTL,
                reason: "battery low".into(),
            }),
            alarms: if o.alarm {
                vec!["mission cleared".into()]
            } else {
                vec![]
            },
            lock: o.rtl,
        }
    }
    fn verdict(&mut self, c: &Command, o: &fence::Outputs) -> Verdict {
        match c {
            Command::Takeoff { .. } if o.alarm => Verdict::Drop("mission being cleared".into()),
            _ => Verdict::Forward,
        }
    }
    fn record(&self, i: &fence::Inputs, o: &fence::Outputs) -> Value {
        json!({"low": i.low, "cleared": i.cleared, "rtl": o.rtl, "alarm": o.alarm})
    }
}

/// Bindings that leave `verdict` and `record` to their defaults.
struct Minimal;

impl MachineBindings for Minimal {
    type Machine = Fence;
    fn inputs(&mut self, obs: &Observation<'_>) -> fence::Inputs {
        fence::Inputs {
            low: uas_guard::signals::battery_low(obs),
            cleared: false,
        }
    }
    fn actions(&mut self, _: &Observation<'_>, o: &fence::Outputs) -> Actions {
        Actions {
            lock: o.rtl,
            ..Actions::default()
        }
    }
}

/// A tick of any runner with the battery at `pct` percent.
fn tick_battery<M: uas_guard::runner::Machines>(
    r: &mut Runner<M>,
    t: u64,
    pct: u8,
    commands: &[Command],
) -> uas_guard::runner::Tick {
    let mut tel = Telemetry::new(1);
    tel.battery = Some(Battery {
        voltage_v: 12.0,
        current_a: None,
        remaining_pct: Some(pct),
    });
    let z = zones();
    let obs = Observation {
        tick: t,
        elapsed: Duration::from_millis(100 * t),
        telemetry: &tel,
        zones: &z,
        commands,
        events: &[],
        in_path: true,
        drops: Default::default(),
        route: None,
        now: None,
    };
    r.tick(&obs)
}

#[test]
fn one_machine_turns_inputs_into_actions_and_verdicts() {
    let mut r = Runner::single(Fence::new(), FenceBindings::default(), SafeAction::Land);
    assert!(format!("{r:?}").contains("Fence"));
    let t0 = tick_battery(&mut r, 0, 80, &[]);
    assert_eq!(
        t0.machines,
        json!({"low": false, "cleared": false, "rtl": false, "alarm": false})
    );
    assert_eq!(t0.actions, Actions::default());
    // A take-off read in tick 1 is judged in tick 2 by tick 2's outputs: the mission is being
    // cleared then (`alarm`), so it is dropped; the one read in tick 2 goes through in tick 3.
    let takeoff = Command::Takeoff { alt_m: 10.0 };
    tick_battery(&mut r, 1, 80, std::slice::from_ref(&takeoff));
    let t2 = tick_battery(&mut r, 2, 80, &[Command::MissionClear, takeoff.clone()]);
    assert_eq!(
        t2.verdicts,
        vec![Verdict::Drop("mission being cleared".into())]
    );
    assert_eq!(t2.raised, ["mission cleared"]);
    let t3 = tick_battery(&mut r, 3, 80, &[]);
    assert_eq!(t3.verdicts, vec![Verdict::Forward, Verdict::Forward]);
    assert!(t3.actions.alarms.is_empty() && !t3.actions.lock);
    // The battery falls below 20 %: RTL and the lock in the same tick (next(rtl) <->
    // next(low)), held from then on.
    let t4 = tick_battery(&mut r, 4, 15, &[Command::SetMode(copter_mode::AUTO)]);
    assert_eq!(t4.machines["rtl"], true);
    let mode = t4.actions.mode.as_ref().expect("a mode");
    assert_eq!(
        (mode.mode, mode.reason.as_str()),
        (copter_mode::RTL, "battery low")
    );
    assert!(t4.actions.lock);
    // AUTO, judged under the lock, is dropped by the lock; LAND goes through.
    let t5 = tick_battery(&mut r, 5, 15, &[Command::SetMode(copter_mode::LAND)]);
    assert!(matches!(&t5.verdicts[..], [Verdict::Drop(why)] if why.contains("countermeasure")));
    let t6 = tick_battery(&mut r, 6, 15, &[]);
    assert_eq!(t6.verdicts, vec![Verdict::Forward]);
    assert_eq!(
        t6.actions.mode.map(|m| m.mode),
        Some(copter_mode::RTL),
        "held"
    );
    assert!(r.failsafe().is_none());
    assert_eq!(r.bindings().stepped, 7);
    assert_eq!(r.machine().outputs().map(|o| o.rtl), Some(true));
}

#[test]
fn one_machine_alarms_are_levels_reported_as_edges() {
    let mut r = Runner::single(Fence::new(), FenceBindings::default(), SafeAction::Rtl);
    let clear = [Command::MissionClear];
    let mut raised = Vec::new();
    let mut up = Vec::new();
    for (t, cmds) in [&[][..], &clear, &clear, &clear, &[], &clear, &[]]
        .into_iter()
        .enumerate()
    {
        let k = tick_battery(&mut r, t as u64, 90, cmds);
        raised.push(k.raised.len());
        up.push(k.actions.alarms.len());
        if !k.raised.is_empty() {
            assert_eq!(k.raised, ["mission cleared"]);
        }
    }
    assert_eq!(up, [0, 1, 1, 1, 0, 1, 0], "the level, every tick it is up");
    assert_eq!(raised, [0, 1, 0, 0, 0, 1, 0], "one edge per rise");
}

#[test]
fn one_machine_trips_the_failsafe_on_a_broken_assumption() {
    let mut r = Runner::single(Fence::new(), FenceBindings::default(), SafeAction::Land);
    tick_battery(&mut r, 0, 80, &[]);
    tick_battery(&mut r, 1, 10, &[Command::Takeoff { alt_m: 5.0 }]);
    // The battery "recovers": `steady` says it does not; the environment is not the one the
    // machine was made for.
    let t = tick_battery(&mut r, 2, 90, &[]);
    let f = t.tripped.expect("tripped");
    assert_eq!(
        f.reason,
        FailsafeReason::Assumption {
            machine: "Fence".into(),
            assumption: "steady".into(),
            initial: false
        }
    );
    assert_eq!((f.action, f.tick), (SafeAction::Land, 2));
    assert_eq!(t.actions.mode.unwrap().mode, copter_mode::LAND);
    assert!(t.actions.lock && t.machines.is_null() && t.raised.is_empty());
    // The take-off of tick 1 is judged by the lock.
    assert!(matches!(&t.verdicts[..], [Verdict::Drop(_)]));
    // Latched: the machine is not stepped again.
    let before = r.bindings().stepped;
    let t = tick_battery(&mut r, 3, 90, &[Command::MissionClear]);
    assert!(t.tripped.is_none() && t.actions.lock);
    assert_eq!(r.bindings().stepped, before);
    assert!(r.failsafe().is_some());
}

#[test]
fn one_machine_with_default_verdict_and_record_and_an_initial_violation() {
    let mut r = Runner::single(Fence::new(), Minimal, SafeAction::Rtl);
    tick_battery(&mut r, 0, 80, &[]);
    tick_battery(&mut r, 1, 80, &[Command::MissionClear, Command::Arm]);
    let t = tick_battery(&mut r, 2, 80, &[]);
    assert!(t.machines.is_null(), "the default record");
    assert_eq!(t.verdicts, vec![Verdict::Forward, Verdict::Forward]);
    // A battery already low at the start breaks `init !low`.
    let mut r = Runner::single(Fence::new(), Minimal, SafeAction::Rtl);
    let t = tick_battery(&mut r, 0, 5, &[]);
    assert_eq!(
        t.tripped.map(|f| f.reason),
        Some(FailsafeReason::Assumption {
            machine: "Fence".into(),
            assumption: "charged".into(),
            initial: true
        })
    );
}

fn hb() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())
}

#[test]
fn framer_finds_frames_between_garbage_and_counts_what_it_drops() {
    let stats = std::sync::Arc::new(LinkStats::default());
    let mut f = Framer::new(stats.clone());
    let h = MavHeader {
        system_id: 9,
        component_id: 8,
        sequence: 3,
    };
    let good = encode(h, &hb());
    let cmd = encode(
        h,
        &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            param2: 6.0,
            ..Default::default()
        }),
    );
    let mut bad = good.clone();
    bad[10] ^= 1;
    // A frame whose length byte claims more than follows, then a real frame: the real one is
    // still found once the bogus one fails its checksum.
    let mut stream = vec![0xFD, 40, 0, 0, 0, 1, 1, 0, 0, 0];
    stream.extend_from_slice(&[0x11; 5]);
    stream.extend_from_slice(&bad);
    stream.extend_from_slice(&good);
    stream.extend_from_slice(&[1, 2, 3]);
    stream.extend_from_slice(&cmd);
    // Fed one byte at a time, as a slow serial line would.
    let mut frames = Vec::new();
    for b in &stream {
        f.push(std::slice::from_ref(b));
        while let Some(fr) = f.next_frame() {
            frames.push(fr);
        }
    }
    assert_eq!(frames.len(), 2, "{frames:?}");
    assert_eq!(frames[0].header, h);
    assert!(matches!(frames[0].message, Some(MavMessage::HEARTBEAT(_))));
    assert_eq!(frames[0].raw, good);
    match &frames[1].message {
        Some(MavMessage::COMMAND_LONG(c)) => {
            assert_eq!((c.command, c.param2), (MavCmd::MAV_CMD_DO_SET_MODE, 6.0))
        }
        other => panic!("{other:?}"),
    }
    let s = stats.snapshot();
    assert_eq!(s.frames, 2);
    assert!(s.bad_crc >= 2, "{s:?}");
    assert!(s.junk_bytes >= 3, "{s:?}");
}

#[test]
fn framer_survives_random_bytes() {
    // A fixed-seed xorshift: no panic and no false frame on noise.
    let stats = std::sync::Arc::new(LinkStats::default());
    let mut f = Framer::new(stats.clone());
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut n = 0;
    for _ in 0..200_000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        f.push(&[(x >> 24) as u8]);
        while f.next_frame().is_some() {
            n += 1;
        }
    }
    // A 16-bit checksum lets about one in 65536 candidates through; noise has few candidates
    // that also carry a known message id.
    assert!(n <= 2, "{n} frames out of noise");
    assert!(stats.snapshot().junk_bytes > 100_000);
}
