//! The built-in simulated ArduCopter as a stand-alone vehicle on 127.0.0.1, for trying a
//! guard (`uas-spec run`, the `secure_patrol` example with `--connect`) without ArduPilot
//! SITL; with `--fly CONN` it also flies a square patrol in AUTO through CONN (the vehicle's
//! second port, or a guard's ground-station port) with the library's scripted ground station.
//!
//! ```sh
//! cargo run --release -p uas-sim --example vehicle -- --port 5760 --port 5762
//! cargo run --release -p uas-sim --example vehicle -- --port 5760 --fly tcpout:127.0.0.1:5790 --battery-s 120
//! ```

mod fly;

use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use uas_mavlink::link::Endpoint;
use uas_sim::{SimConfig, SimHandle};

const USAGE: &str = "\
usage: vehicle [OPTIONS]

Serves the simulated ArduCopter on 127.0.0.1 until Ctrl-C (or --duration).

  --port P         listen on 127.0.0.1:P (repeatable; default 5760 and 5762)
  --speedup X      simulated seconds per second (default 1)
  --gps-delay S    simulated seconds until arming is allowed (default 41.58, as SITL)
  --battery-s S    simulated seconds of flight on a full battery (default 900)
  --fly CONN       also fly a square patrol in AUTO through CONN (e.g. tcpout:127.0.0.1:5762,
                   or a guard's ground-station port)
  --duration S     stop after S seconds
  -h, --help       this text
";

fn number(flag: &str, v: Option<String>) -> Result<f64, String> {
    let v = v.ok_or(format!("{flag} needs a number"))?;
    v.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite() && *x > 0.0)
        .ok_or(format!("{flag}: `{v}` is not a positive number"))
}

fn main() -> ExitCode {
    let mut cfg = SimConfig::default();
    let mut ports: Vec<u16> = Vec::new();
    let mut fly: Option<Endpoint> = None;
    let mut duration: Option<f64> = None;
    let mut args = std::env::args().skip(1);
    let parsed: Result<(), String> = (|| {
        while let Some(a) = args.next() {
            match a.as_str() {
                "--port" => {
                    let v = args.next().ok_or("--port needs a number")?;
                    ports.push(
                        v.parse()
                            .map_err(|_| format!("--port: `{v}` is not a port"))?,
                    );
                }
                "--speedup" => cfg.speedup = number("--speedup", args.next())?,
                "--gps-delay" => cfg.gps_delay_s = number("--gps-delay", args.next())?,
                "--battery-s" => cfg.battery_s = number("--battery-s", args.next())?,
                "--duration" => duration = Some(number("--duration", args.next())?),
                "--fly" => {
                    let v = args.next().ok_or("--fly needs a connection string")?;
                    fly = Some(v.parse::<Endpoint>().map_err(|e| e.to_string())?);
                }
                "-h" | "--help" => {
                    print!("{USAGE}");
                    std::process::exit(0);
                }
                other => return Err(format!("unknown argument `{other}`\n\n{USAGE}")),
            }
        }
        Ok(())
    })();
    if let Err(e) = parsed {
        eprintln!("vehicle: {e}");
        return ExitCode::from(2);
    }
    if ports.is_empty() {
        ports = vec![5760, 5762];
    }
    cfg.listen = ports.iter().map(|p| format!("127.0.0.1:{p}")).collect();
    let home = cfg.home;
    let sim = match SimHandle::spawn(cfg) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("vehicle: {e}");
            return ExitCode::FAILURE;
        }
    };
    for a in sim.addrs() {
        println!("simulated ArduCopter on tcp {a} (connect with tcpout:{a})");
    }
    let start = Instant::now();
    let limit = duration.map(Duration::from_secs_f64);
    let stop = AtomicBool::new(false);
    let mut gs = None;
    if let Some(ep) = fly {
        let mut say = |s: String| {
            println!(
                "{:>7.1}s  ground station: {s}",
                start.elapsed().as_secs_f64()
            )
        };
        match fly::connect(&ep, Duration::from_secs(30), &stop)
            .and_then(|mut g| fly::patrol(&mut g, home, 20.0, 200.0, &stop, &mut say).map(|()| g))
        {
            Ok(g) => gs = Some(g),
            Err(e) => say(format!("the flight failed: {e}")),
        }
    }
    let mut last = (false, u32::MAX);
    while limit.is_none_or(|l| start.elapsed() < l) {
        match &mut gs {
            Some(g) => g.pump(Duration::from_millis(200)),
            None => std::thread::sleep(Duration::from_millis(200)),
        }
        let s = sim.state();
        if (s.armed, s.mode) != last {
            last = (s.armed, s.mode);
            println!(
                "{:>7.1}s  vehicle: {} {}, {:.0} m above home, battery {:.0} %",
                start.elapsed().as_secs_f64(),
                uas_mavlink::telemetry::copter_mode::name(s.mode),
                if s.armed { "armed" } else { "disarmed" },
                s.alt,
                s.battery_pct
            );
        }
    }
    sim.stop();
    ExitCode::SUCCESS
}
