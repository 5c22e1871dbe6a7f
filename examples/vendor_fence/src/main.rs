//! `vendor-fence`: flies the fence guard once and prints the timeline and the outcome.
//!
//! ```sh
//! cargo run --release -p vendor-fence                                   # the built-in vehicle
//! cargo run --release -p vendor-fence -- --connect tcpout:127.0.0.1:5760   # ArduPilot SITL
//! ```
//!
//! Exits 0 when the vehicle flew, the low-battery alarm rose once, RTL was commanded and
//! acknowledged, no failsafe tripped and the vehicle ended disarmed at home.

use std::process::ExitCode;
use std::time::Duration;

use uas_mavlink::link::Endpoint;
use uas_mavlink::telemetry::copter_mode;
use vendor_fence::fly::{fly, Flight};

const USAGE: &str = "usage: vendor-fence [--connect CONN] [--speedup X] [--battery-s S] \
[--limit S] [--trace FILE]
  --connect CONN  the autopilot (e.g. tcpout:127.0.0.1:5760) instead of the built-in vehicle
  --speedup X     simulated seconds per second of the built-in vehicle (default 10)
  --battery-s S   simulated seconds of flight on a full battery (default 200)
  --limit S       give up after S seconds (default 600)
  --trace FILE    one JSON line per tick";

/// The flight the arguments ask for; `None` for `--help`.
fn parse(args: &[String]) -> Result<Option<Flight>, String> {
    let mut f = Flight::default();
    f.sim.speedup = 10.0;
    f.sim.gps_delay_s = 4.0;
    f.sim.battery_s = 200.0;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or(format!("{a} needs a value"));
        let number = |v: &str| v.parse::<f64>().map_err(|e| format!("{a} {v}: {e}"));
        match a.as_str() {
            "--connect" => f.connect = Some(value()?.parse().map_err(|e| format!("{e}"))?),
            "--speedup" => f.sim.speedup = number(value()?)?,
            "--battery-s" => f.sim.battery_s = number(value()?)?,
            "--limit" => f.limit = Duration::from_secs_f64(number(value()?)?),
            "--trace" => f.trace = Some(value()?.into()),
            "-h" | "--help" => return Ok(None),
            _ => return Err(format!("unknown argument `{a}`\n{USAGE}")),
        }
    }
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !positive(f.sim.speedup) || !positive(f.sim.battery_s) || f.limit.is_zero() {
        return Err("--speedup, --battery-s and --limit must be positive".into());
    }
    Ok(Some(f))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flight = match parse(&args) {
        Ok(Some(f)) => f,
        Ok(None) => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let vehicle = match &flight.connect {
        Some(Endpoint::TcpOut(a)) => format!("the autopilot at tcpout:{a}"),
        Some(e) => format!("the autopilot at {e}"),
        None => "the built-in simulated vehicle".into(),
    };
    println!("flying the fence guard on {vehicle}");
    let (tx, rx) = std::sync::mpsc::channel();
    let printer = std::thread::spawn(move || {
        for n in rx {
            let n: uas_guard::guard::Note = n;
            println!("{:7.1} s  guard: {}", n.t, n.text);
        }
    });
    let outcome = match fly(&flight, Some(tx)) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let _ = printer.join();
    for line in &outcome.script {
        println!("ground station: {line}");
    }
    let r = &outcome.report;
    let rtl = r.mode_commands.iter().find(|c| c.mode == copter_mode::RTL);
    println!("alarms: {:?}", r.alarms);
    println!("mode commands: {:?}", r.mode_commands);
    println!("failsafe: {:?}", r.failsafe);
    println!("ended disarmed at home: {}", outcome.ended_home);
    let acked = rtl.is_some_and(|c| c.result == Some(0));
    let ok =
        outcome.flown && r.alarms.len() == 1 && acked && r.failsafe.is_none() && outcome.ended_home;
    if ok {
        ExitCode::SUCCESS
    } else {
        println!("not as expected");
        ExitCode::FAILURE
    }
}
