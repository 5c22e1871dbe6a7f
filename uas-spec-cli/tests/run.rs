//! `uas-spec run`: a spec file synthesized at start-up and run on the built-in simulated
//! ArduCopter (`uas-sim`, in this process on 127.0.0.1), in the path of a scripted ground
//! station (guard mode) and beside it (observer mode); the countermeasure must reach the
//! vehicle and the report must say so. And the errors: each a clear message and exit code 2.

#[path = "../../uas-sim/examples/vehicle/fly.rs"]
mod fly;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::AtomicBool;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use uas_mavlink::link::Endpoint;
use uas_mavlink::mavlink::dialects::ardupilotmega::MavResult;
use uas_mavlink::telemetry::copter_mode;
use uas_sim::{SimConfig, SimHandle};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("run-cli");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A vehicle that arms after 2 simulated seconds and whose battery runs low (below 20 %)
/// after 48 simulated seconds of flight, at 10x.
fn sim() -> SimHandle {
    SimHandle::spawn(SimConfig {
        speedup: 10.0,
        gps_delay_s: 2.0,
        battery_s: 60.0,
        ..SimConfig::default()
    })
    .expect("simulated vehicle")
}

fn uas_spec(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_uas-spec"));
    c.arg("run").args(args);
    c
}

/// The child's stdout, line by line, through a channel (so that a test can wait for a line
/// with a timeout); the lines are also collected for the end.
fn lines_of(child: &mut Child) -> mpsc::Receiver<String> {
    let out = child.stdout.take().expect("stdout");
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    rx
}

/// Waits for the child to exit, at most `limit` (then kills it and fails).
fn wait_exit(child: &mut Child, limit: Duration) -> i32 {
    let end = Instant::now() + limit;
    loop {
        if let Some(s) = child.try_wait().expect("wait") {
            return s.code().unwrap_or(-1);
        }
        if Instant::now() > end {
            let _ = child.kill();
            panic!("uas-spec run did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn low_battery() -> PathBuf {
    root().join("examples/specs/low_battery.gr1")
}

#[test]
fn guard_mode_a_low_battery_returns_the_vehicle_home_and_the_report_says_so() {
    let sim = sim();
    let trace = tmp("guard.trace.jsonl");
    let _ = std::fs::remove_file(&trace);
    let connect = format!("tcpout:{}", sim.addrs()[0]);
    let spec = low_battery();
    let mut child = uas_spec(&[
        spec.to_str().unwrap(),
        "--connect",
        &connect,
        "--bind",
        "low=battery_low",
        "--act",
        "rtl=rtl,low_battery=alarm",
        "--until",
        "disarmed",
        "--duration",
        "90",
        "--trace",
        trace.to_str().unwrap(),
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .expect("uas-spec");
    let rx = lines_of(&mut child);
    let mut seen = Vec::new();
    // The guard prints the port the ground station connects to.
    let gcs = loop {
        let l = rx
            .recv_timeout(Duration::from_secs(30))
            .expect("the ground-station link line");
        seen.push(l.clone());
        if let Some(a) = l.strip_prefix("ground station link: ") {
            break a.to_string();
        }
    };
    let stop = AtomicBool::new(false);
    let ep: Endpoint = format!("tcpout:{gcs}").parse().unwrap();
    let mut gs = fly::connect(&ep, Duration::from_secs(10), &stop).expect("connect");
    let home = SimConfig::default().home;
    fly::patrol(&mut gs, home, 20.0, 200.0, &stop, &mut |_| {}).expect("the patrol starts");
    // The battery runs low in flight: the guard commands RTL.
    assert!(
        gs.wait(Duration::from_secs(30), |t| t.mode
            == Some(copter_mode::RTL)),
        "no RTL; the vehicle is in {:?}",
        gs.telemetry.mode_name()
    );
    // The lock: the ground station cannot take the vehicle back into AUTO.
    let r = gs.set_mode(copter_mode::AUTO);
    assert_eq!(r, Some(MavResult::MAV_RESULT_DENIED));
    let code = {
        let end = Instant::now() + Duration::from_secs(60);
        while child.try_wait().expect("wait").is_none() && Instant::now() < end {
            gs.pump(Duration::from_millis(100));
        }
        wait_exit(&mut child, Duration::from_secs(5))
    };
    seen.extend(rx.try_iter());
    let out = seen.join("\n");
    assert_eq!(code, 1, "the machines acted: exit 1\n{out}");
    for want in [
        "low                  <- battery_low",
        "rtl                  -> rtl + lock",
        "alarm low_battery raised at",
        "mode RTL commanded at",
        "ack ACCEPTED (`rtl`)",
        "MODE AUTO (countermeasure active: mode changes other than RTL and LAND are locked)",
        "vehicle at the end: RTL, disarmed",
    ] {
        assert!(out.contains(want), "missing `{want}` in\n{out}");
    }
    // The vehicle: RTL commanded by the guard (system 1, component 191), landed, disarmed; no
    // AUTO after it.
    let s = sim.state();
    assert_eq!((s.mode, s.armed), (copter_mode::RTL, false));
    let rtl_at = s
        .commands
        .iter()
        .position(|c| {
            c.command == 176 && c.params[1] == copter_mode::RTL as f32 && c.component_id == 191
        })
        .expect("DO_SET_MODE RTL from the guard");
    assert!(
        s.commands[rtl_at..]
            .iter()
            .all(|c| !(c.command == 176 && c.params[1] == copter_mode::AUTO as f32)),
        "AUTO reached the vehicle after the RTL"
    );
    // The trace has the machine's outputs, the level of the alarm in every tick it was up.
    let text = std::fs::read_to_string(&trace).expect("trace");
    let ticks: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    let up = ticks
        .iter()
        .filter(|t| t["actions"]["alarms"] == serde_json::json!(["low_battery"]))
        .count();
    assert!(up > 1, "the alarm is a level in the trace ({up} ticks)");
    assert!(ticks.iter().any(|t| t["machines"]["rtl"] == true));
    assert_eq!(
        out.matches("ALARM low_battery").count(),
        1,
        "one edge: {out}"
    );
    sim.stop();
}

#[test]
fn observer_mode_an_enum_mode_output_lands_the_vehicle() {
    let sim = sim();
    let spec = write(
        "keeper.gr1",
        "/// Lands once the battery runs low; `m` is the mode to hold.
        machine Keeper {
            env { low: bool }
            sys { m: Fm }
            enum Fm { Keep, Land }
            assume { init !low; }
            guarantee { init m == Keep; always (next(m) == Land) <-> (m == Land | next(low)); }
        }",
    );
    let connect = format!("tcpout:{}", sim.addrs()[0]);
    let mut child = uas_spec(&[
        spec.to_str().unwrap(),
        "--observer",
        "--connect",
        &connect,
        "--bind",
        "low=battery_low",
        "--act",
        "m=mode",
        "--until",
        "disarmed",
        "--duration",
        "90",
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .expect("uas-spec");
    let rx = lines_of(&mut child);
    // The ground station flies on the vehicle's second port, beside the observer.
    let stop = AtomicBool::new(false);
    let ep: Endpoint = format!("tcpout:{}", sim.addrs()[1]).parse().unwrap();
    let mut gs = fly::connect(&ep, Duration::from_secs(10), &stop).expect("connect");
    fly::patrol(
        &mut gs,
        SimConfig::default().home,
        20.0,
        200.0,
        &stop,
        &mut |_| {},
    )
    .expect("the patrol starts");
    assert!(
        gs.wait(Duration::from_secs(30), |t| t.mode
            == Some(copter_mode::LAND)),
        "no LAND; the vehicle is in {}",
        gs.telemetry.mode_name()
    );
    let end = Instant::now() + Duration::from_secs(60);
    while child.try_wait().expect("wait").is_none() && Instant::now() < end {
        gs.pump(Duration::from_millis(100));
    }
    let code = wait_exit(&mut child, Duration::from_secs(5));
    let out: Vec<String> = rx.try_iter().collect();
    let out = out.join("\n");
    assert_eq!(code, 1, "{out}");
    assert!(out.starts_with("observer `"), "{out}");
    assert!(out.contains("m                    -> mode"), "{out}");
    assert!(out.contains("mode LAND commanded at"), "{out}");
    assert!(out.contains("(`m` = LAND)"), "{out}");
    let s = sim.state();
    assert_eq!((s.mode, s.armed), (copter_mode::LAND, false));
    sim.stop();
}

fn fails(args: &[&str]) -> String {
    let Output {
        status,
        stdout,
        stderr,
    } = uas_spec(args).output().expect("uas-spec");
    let err = String::from_utf8_lossy(&stderr).to_string();
    assert_eq!(status.code(), Some(2), "exit 2 for {args:?}\n{err}");
    assert!(stdout.is_empty(), "{}", String::from_utf8_lossy(&stdout));
    assert!(
        !err.contains("panicked") && !err.contains("internal"),
        "{err}"
    );
    err
}

#[test]
fn bad_inputs_are_clear_errors_with_exit_code_2() {
    let spec = low_battery();
    let s = spec.to_str().unwrap();
    let shown = spec.display().to_string();
    // Nothing listens on this port; every error comes before the link is opened.
    let c = ["--connect", "tcpout:127.0.0.1:9"];
    let with = |more: &[&'static str]| {
        let mut v = vec![s, c[0], c[1]];
        v.extend_from_slice(more);
        v
    };
    let e = fails(&with(&["--bind", "low=nope"]));
    assert!(
        e.starts_with(&format!(
            "{shown}: error: --bind low=nope: no signal named `nope`"
        )),
        "{e}"
    );
    assert!(
        e.contains("battery_low") && e.contains("mode_auto"),
        "lists the catalogue: {e}"
    );
    // `low` is not a signal: an unbound input.
    let e = fails(&with(&[]));
    assert!(
        e.contains("the input `low` of `LowBattery`: no signal named `low`; bind it with `--bind low=SIGNAL`"),
        "{e}"
    );
    let e = fails(&with(&["--bind", "low=battery_pct"]));
    assert!(
        e.contains("type mismatch: `low` is bool, the signal `battery_pct` is 0..=100"),
        "{e}"
    );
    let e = fails(&with(&[
        "--bind",
        "low=battery_low",
        "--act",
        "rtl=explode",
    ]));
    assert!(e.contains("no countermeasure named `explode`"), "{e}");
    assert!(
        e.contains("deny:mission") && e.contains("smart_rtl"),
        "lists them: {e}"
    );
    let e = fails(&with(&[
        "--bind",
        "low=battery_low",
        "--act",
        "rtl=deny:everything",
    ]));
    assert!(e.contains("no such command class"), "{e}");
    let e = fails(&with(&["--bind", "low=battery_low", "--act", "fly=rtl"]));
    assert!(
        e.contains("no output `fly` (the outputs: `rtl`, `low_battery`)"),
        "{e}"
    );
    let e = fails(&with(&["--bind", "weird=armed"]));
    assert!(e.contains("no input `weird`"), "{e}");
    let e = fails(&with(&["--bind", "low=battery_low", "--act", "rtl=mode"]));
    assert!(e.contains("`mode` takes an enum output"), "{e}");
    // An enum output whose variant names no mode.
    let hover = write(
        "hover.gr1",
        "machine H { env { low: bool } sys { m: Fm } enum Fm { Keep, Hover }
         guarantee { always (next(m) == Hover) <-> next(low); } }",
    );
    let e = fails(&[
        hover.to_str().unwrap(),
        c[0],
        c[1],
        "--bind",
        "low=battery_low",
        "--act",
        "m=mode",
    ]);
    assert!(
        e.contains("variant `Hover` names no ArduCopter mode"),
        "{e}"
    );
    // A spec error is file:line:col.
    let bad = write(
        "bad.gr1",
        "machine B { env { a: bool } sys { b: bool }\n guarantee { always next(b) = a; } }",
    );
    let e = fails(&[bad.to_str().unwrap(), c[0], c[1]]);
    assert!(e.contains("bad.gr1:2:"), "{e}");
    // An unrealizable spec.
    let unreal = write(
        "unreal.gr1",
        "machine U { env { armed: bool } sys { b: bool } guarantee { always next(b) <-> !next(b); } }",
    );
    let e = fails(&[unreal.to_str().unwrap(), c[0], c[1]]);
    assert!(e.contains("unrealizable"), "{e}");
    // The command line.
    let e = fails(&[s]);
    assert!(
        e.contains("no autopilot link given (`--connect CONN`"),
        "{e}"
    );
    let e = fails(&[s, "--connect", "tcp-ish:1"]);
    assert!(e.contains("--connect:"), "{e}");
    let e = fails(&[s, c[0], c[1], "--observer", "--gcs", "tcpin:127.0.0.1:0"]);
    assert!(e.contains("an observer has no ground-station link"), "{e}");
    let e = fails(&[s, c[0], c[1], "--until", "tomorrow"]);
    assert!(e.contains("--until: `tomorrow` is not a condition"), "{e}");
    let e = fails(&[s, c[0], c[1], "--bind", "low"]);
    assert!(e.contains("expected VAR=SOURCE"), "{e}");
    // The vehicle is not there: the link cannot be opened.
    let e = fails(&with(&["--bind", "low=battery_low"]));
    assert!(e.starts_with("uas-spec run: error:"), "{e}");
    assert!(Path::new(s).exists());
}

#[test]
fn a_pair_reads_the_monitor_through_connect() {
    // The monitor's alarm reaches the actuator by the file's `connect`; the setup says so.
    let spec = write(
        "pair.gr1",
        "monitor Watch { env { low: bool } sys { alarm: bool }
             guarantee { init !alarm; always next(alarm) <-> next(low); } }
         machine Act { env { attack: bool } sys { home: bool }
             guarantee { init !home; always next(home) <-> home | next(attack); } }
         connect Watch.alarm -> Act.attack;",
    );
    let e = fails(&[
        spec.to_str().unwrap(),
        "--connect",
        "tcpout:127.0.0.1:9",
        "--bind",
        "low=battery_low",
        "--act",
        "home=explode",
    ]);
    assert!(e.contains("no countermeasure named `explode`"), "{e}");
    let e = fails(&[
        spec.to_str().unwrap(),
        "--connect",
        "tcpout:127.0.0.1:9",
        "--bind",
        "low=battery_low",
        "--bind",
        "attack=monitor.nothing",
    ]);
    assert!(
        e.contains("the monitor `Watch` has no output `nothing`"),
        "{e}"
    );
}

#[test]
fn json_report_of_a_quiet_observer_run_and_exit_0() {
    // A vehicle on the ground: the machine does nothing for 2 s; the report is JSON.
    let sim = sim();
    let connect = format!("tcpout:{}", sim.addrs()[0]);
    let spec = low_battery();
    let out = uas_spec(&[
        spec.to_str().unwrap(),
        "--observer",
        "--connect",
        &connect,
        "--bind",
        "low=battery_low",
        "--act",
        "rtl=rtl",
        "--duration",
        "2",
        "--json",
    ])
    .output()
    .expect("uas-spec");
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(v["bindings"][0]["machine"], "LowBattery");
    assert_eq!(v["bindings"][0]["inputs"]["low"], "battery_low");
    assert_eq!(v["bindings"][0]["outputs"]["rtl"], "rtl + lock");
    assert_eq!(
        v["bindings"][0]["outputs"]["low_battery"],
        serde_json::Value::Null
    );
    let r = &v["report"];
    assert!(r["ticks"].as_u64().unwrap() > 5, "{r}");
    assert_eq!(r["alarms"], serde_json::json!([]));
    assert_eq!(r["mode_commands"], serde_json::json!([]));
    assert!(r["failsafe"].is_null());
    sim.stop();
}
