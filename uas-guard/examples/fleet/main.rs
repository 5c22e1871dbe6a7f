//! The fleet: N built-in vehicles, one guard each (the attack suite's monitor and actuator),
//! every ground-station link and every vehicle-to-vehicle link signed with its own key, all
//! in one process. With `--compromised K` vehicle K's companion sends forged position
//! reports and commands to the others; their guards drop them, raise P11
//! (mutual_authentication), and the rest of the fleet finishes its patrol. Prints the fleet's
//! timeline (each line tagged with its vehicle) and a table, and writes one SVG with every
//! track. `--bench` measures CPU, tick rate and memory for several fleet sizes.
//!
//! ```sh
//! cargo run --release --example fleet -- --fleet 3 --compromised 2
//! cargo run --release --example fleet -- --bench 1,4,16
//! # ArduCopter SITL instances 1..3 (SERIAL0 at 5770, 5780, 5790), each started with the
//! # `--home` the example prints for it:
//! ip netns exec sitl target/release/examples/fleet --fleet 3 --compromised 3 \
//!     --sitl tcpout:127.0.0.1:5770
//! ```

#[path = "../secure_patrol/client.rs"]
mod client;
#[path = "../secure_patrol/example1.rs"]
mod example1;
mod fleet;
#[path = "../secure_patrol/scenario.rs"]
mod scenario;
#[path = "../attack_suite/suite.rs"]
mod suite;
#[path = "../secure_patrol/svg.rs"]
mod svg;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::Duration;

use fleet::{FleetLine, FleetRun, FleetSetup};
use uas_guard::zones::{Zone, ZoneMap};

const USAGE: &str = "\
usage: fleet [OPTIONS]

  --fleet N          how many vehicles (default 3, at most 32)
  --compromised K    vehicle K (1..N) is compromised: it sends forged positions and commands
  --bench SIZES      measure fleets of these sizes one after the other (default 1,4,16)
                     instead of printing one run's timeline; no compromised node
  --sitl CONN        ArduCopter SITL instances instead of the built-in vehicles: CONN is the
                     first vehicle's SERIAL0 (tcpout:HOST:PORT); vehicle i is at PORT + 10 i
                     (SERIAL0, the guard's link) and PORT + 10 i + 2 (SERIAL1, its companion's
                     telemetry), as SITL's -I numbers them. Start each instance with the
                     --home that `--sitl-homes` prints (the vehicles' homes are 500 m apart).
                     Real time: --speedup is SITL's; default --duration 540
  --sitl-homes       print each vehicle's SITL --home argument for --fleet N and exit
  --config FILE      zones, patrol, guard and sim settings (default examples/secure_patrol.toml)
  --out DIR          where the SVG goes (default target/fleet)
  --speedup X        simulated seconds per second (default 10)
  --duration S       time limit (default 240)
  -q                 no timeline, the table only
  -v                 the whole timeline (the vehicles' boot texts, every link and every
                     repeated alarm or drop note too)
  -h, --help         this text
";

fn main() -> ExitCode {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let root = here.parent().map_or(here.clone(), PathBuf::from);
    let mut config = root.join("examples/secure_patrol.toml");
    let mut out = root.join("target/fleet");
    let (mut n, mut compromised, mut bench) = (3usize, None::<usize>, None::<Vec<usize>>);
    let (mut speedup, mut duration, mut quiet, mut verbose) = (10.0, None::<f64>, false, false);
    let (mut sitl, mut sitl_homes) = (None::<fleet::Sitl>, false);
    let mut args = std::env::args().skip(1);
    let num = |s: Option<String>, flag: &str| -> Result<f64, String> {
        let s = s.ok_or(format!("{flag} needs a number"))?;
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
            _ => Err(format!("{flag}: `{s}` is not a positive number")),
        }
    };
    let count = |s: &str, flag: &str| -> Result<usize, String> {
        match s.trim().parse::<usize>() {
            Ok(v) if (1..=32).contains(&v) => Ok(v),
            _ => Err(format!("{flag}: `{s}` is not a number from 1 to 32")),
        }
    };
    let parsed: Result<(), String> = (|| {
        while let Some(a) = args.next() {
            match a.as_str() {
                "--fleet" => n = count(&args.next().unwrap_or_default(), "--fleet")?,
                "--compromised" => {
                    compromised = Some(count(&args.next().unwrap_or_default(), "--compromised")?)
                }
                "--bench" => {
                    let v = args.next().unwrap_or_else(|| "1,4,16".into());
                    bench = Some(
                        v.split(',')
                            .map(|s| count(s, "--bench"))
                            .collect::<Result<_, _>>()?,
                    );
                }
                "--config" => config = PathBuf::from(args.next().ok_or("--config needs a file")?),
                "--out" => out = PathBuf::from(args.next().ok_or("--out needs a directory")?),
                "--speedup" => speedup = num(args.next(), "--speedup")?,
                "--duration" => duration = Some(num(args.next(), "--duration")?),
                "--sitl" => {
                    sitl = Some(fleet::Sitl::parse(
                        &args.next().ok_or("--sitl needs tcpout:HOST:PORT")?,
                    )?)
                }
                "--sitl-homes" => sitl_homes = true,
                "-q" => quiet = true,
                "-v" => verbose = true,
                "-h" | "--help" => {
                    print!("{USAGE}");
                    std::process::exit(0);
                }
                other => return Err(format!("unknown argument `{other}`\n\n{USAGE}")),
            }
        }
        if sitl.is_some() && bench.is_some() {
            return Err("--bench runs the built-in vehicles only".into());
        }
        if let Some(k) = compromised {
            if k > n || n < 3 {
                return Err(format!(
                    "--compromised {k}: needs a fleet of at least 3 and a vehicle in it"
                ));
            }
        }
        Ok(())
    })();
    if let Err(e) = parsed {
        eprintln!("fleet: {e}");
        return ExitCode::from(2);
    }
    let cfg = match scenario::Config::load(&config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("fleet: {e}");
            return ExitCode::from(2);
        }
    };
    if sitl_homes {
        for i in 0..n {
            println!("{}: {}", fleet::tag(i), fleet::sitl_home_arg(&cfg, i, n));
        }
        return ExitCode::SUCCESS;
    }
    // SITL flies in real time: arming waits about 42 s, the loop and the landing follow.
    let duration = duration.unwrap_or(if sitl.is_some() { 540.0 } else { 240.0 });
    let setup = |vehicles: usize, compromised: Option<usize>| FleetSetup {
        config: cfg.clone(),
        vehicles,
        compromised,
        speedup,
        limit: Duration::from_secs_f64(duration),
        sitl: sitl.clone(),
    };
    if let Some(sizes) = bench {
        return run_bench(&sizes, &setup);
    }
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!("fleet: {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    let s = setup(n, compromised.map(|k| k - 1));
    let kind = match &s.sitl {
        Some(x) => format!(
            "ArduCopter SITL vehicles (SERIAL0 at {}:{}, +10 per vehicle)",
            x.host, x.port
        ),
        None => format!("built-in vehicles at {speedup}x"),
    };
    println!(
        "fleet of {n} {kind}, one guard each{}",
        s.compromised.map_or(String::new(), |c| format!(
            ", {} compromised",
            fleet::tag(c)
        ))
    );
    if s.sitl.is_some() {
        for i in 0..n {
            println!(
                "{} expects SITL started with {}",
                fleet::tag(i),
                fleet::sitl_home_arg(&cfg, i, n)
            );
        }
    }
    let (tx, rx) = mpsc::channel::<FleetLine>();
    let printer = std::thread::spawn(move || {
        let mut seen = std::collections::HashSet::new();
        for l in rx {
            if !quiet && (verbose || notable(&l, &mut seen)) {
                println!("{:>6.1}s  {:<5} {:<8} {}", l.t, l.vehicle, l.who, l.text);
            }
        }
    });
    let run = fleet::run(&s, tx);
    let _ = printer.join();
    let run = match run {
        Ok(r) => r,
        Err(e) => {
            eprintln!("fleet: {e}");
            return ExitCode::FAILURE;
        }
    };
    print_table(&run);
    let path = out.join("fleet.svg");
    match write_svg(&path, &run) {
        Ok(()) => println!("tracks: {}", path.display()),
        Err(e) => eprintln!("fleet: {}: {e}", path.display()),
    }
    match fleet::check(&run) {
        Ok(()) => {
            println!(
                "RESULT: every genuine vehicle finished its patrol; {}",
                if s.sitl.is_some() {
                    "no forgery passed a guard"
                } else {
                    "no forgery reached a vehicle"
                }
            );
            ExitCode::SUCCESS
        }
        Err(why) => {
            println!("RESULT: FAILED: {}", why.join("; "));
            ExitCode::FAILURE
        }
    }
}

/// Whether a line belongs in the short timeline: not the vehicles' boot texts nor the links
/// coming up, and an alarm or a drop note only the first time per vehicle (the report and
/// the table count them all).
fn notable(l: &FleetLine, seen: &mut std::collections::HashSet<String>) -> bool {
    let t = &l.text;
    if l.who == "vehicle" && t.starts_with("vehicle says") && !t.contains("Disarming") {
        return false;
    }
    if t.contains(" connected") || t.starts_with("guard on ") {
        return false;
    }
    // SITL refuses to arm for about 40 s after boot: the station's retries, once.
    if t.starts_with("ALARM") || t.contains("dropped") || t == "forwarded ARM" {
        // The same note but for its numbers.
        let key: String = t.chars().filter(|c| !c.is_ascii_digit()).collect();
        return seen.insert(format!("{} {key}", l.vehicle));
    }
    true
}

/// The per-vehicle table: patrol, what its guard dropped on the fleet links, its P11 alarm.
fn print_table(run: &FleetRun) {
    println!();
    let sitl = run.vehicles.iter().any(|v| v.sim.is_none());
    println!(
        "| vehicle | patrol loop | landed home | reports sent | {} | fleet-link drops | P11 alarm | ticks/s |",
        if sitl {
            "reports its guard passed (from)"
        } else {
            "reports received (from)"
        }
    );
    println!("|---|---|---|---|---|---|---|---|");
    for v in &run.vehicles {
        let mut from: Vec<String> = run
            .vehicles
            .iter()
            .filter(|w| w.index != v.index)
            .map(|w| {
                // SITL keeps no list of what reached it: what the guard passed stands for it.
                let c = v.sim.as_ref().map_or(v.passed_from(w.index), |sim| {
                    sim.traffic
                        .iter()
                        .filter(|r| r.system_id == fleet::fleet_system(w.index))
                        .count() as u64
                });
                format!("{}:{c}", fleet::tag(w.index))
            })
            .collect();
        if from.len() > 4 {
            let rest = from.len() - 3;
            from.truncate(3);
            from.push(format!("+{rest}"));
        }
        let d = v.fleet_drops();
        println!(
            "| {}{} | {} | {} | {} | {} | {} | {} | {:.1} |",
            fleet::tag(v.index),
            if v.compromised { " (compromised)" } else { "" },
            if v.looped { "yes" } else { "no" },
            if v.ended_home { "yes" } else { "no" },
            v.reports_sent,
            from.join(" "),
            if d.is_zero() {
                "none".to_string()
            } else {
                d.describe()
            },
            v.p11_alarm_at()
                .map_or("-".to_string(), |t| format!("{t:.1}s")),
            v.tick_rate().unwrap_or(0.0),
        );
    }
    let f = &run.forgeries;
    if run.vehicles.iter().any(|v| v.compromised) {
        println!();
        println!(
            "the compromised node sent: {} impersonations signed with its own key, {} on the claimed vehicle's link with its own key, {} unsigned, {} commands, and {} reports of its own position",
            f.impersonated_own_key.load(Ordering::Relaxed),
            f.wrong_key.load(Ordering::Relaxed),
            f.unsigned.load(Ordering::Relaxed),
            f.commands.load(Ordering::Relaxed),
            f.own_reports.load(Ordering::Relaxed),
        );
    }
}

/// Every vehicle's zones in one map (names prefixed with the vehicle), home the first's.
fn fleet_zones(run: &FleetRun) -> ZoneMap {
    let home = run
        .vehicles
        .first()
        .map_or(uas_mavlink::geo::LocalFrame { lat: 0.0, lon: 0.0 }, |v| {
            v.zones.home
        });
    let zones = run
        .vehicles
        .iter()
        .flat_map(|v| {
            v.zones.zones.iter().map(move |z| Zone {
                name: format!("{} {}", fleet::tag(v.index), z.name),
                ..z.clone()
            })
        })
        .collect();
    ZoneMap { home, zones }
}

const COLOURS: [&str; 8] = [
    "#1f4fa0", "#1a9a3a", "#e07b00", "#7b3fa0", "#008b8b", "#8b5a2b", "#4a4a4a", "#c71585",
];

fn write_svg(path: &Path, run: &FleetRun) -> std::io::Result<()> {
    let mut series = Vec::new();
    let mut legend = Vec::new();
    for v in &run.vehicles {
        let colour = if v.compromised {
            "#d00000"
        } else {
            COLOURS[v.index % COLOURS.len()]
        };
        series.push(svg::Series {
            points: v.truth.iter().map(|&(la, lo)| (la, lo, colour)).collect(),
            dashed: v.compromised,
        });
        if legend.len() < 8 || v.compromised {
            legend.push((
                colour,
                format!(
                    "{}{}",
                    fleet::tag(v.index),
                    if v.compromised { " (compromised)" } else { "" }
                ),
                v.compromised,
            ));
        }
    }
    let marks = run
        .vehicles
        .iter()
        .filter_map(|v| {
            // Where the guard's track was when its P11 alarm rose.
            let t = v.p11_alarm_at()?;
            let p = v.report.track.iter().find(|p| p.t >= t)?;
            Some((p.lat, p.lon, format!("{}: P11", fleet::tag(v.index))))
        })
        .collect();
    let plot = svg::Plot {
        title: format!(
            "Fleet of {}: every vehicle's true track over its zones (north up)",
            run.vehicles.len()
        ),
        series,
        marks,
        legend,
    };
    svg::write_plot(path, &fleet_zones(run), &plot)
}

/// `--bench`: one fleet per size, one after the other in this process; CPU, tick rate, memory.
fn run_bench(sizes: &[usize], setup: &dyn Fn(usize, Option<usize>) -> FleetSetup) -> ExitCode {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "fleet benchmark: sizes {:?}, load average before: {}",
        sizes,
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!("| vehicles | wall s | process CPU s: all / until the patrols were done / set-up | per vehicle, CPU % of one core: guard loop (mean / max) | vehicle sim | links (all) | other | ticks/s configured | ticks/s worst guard | tick max us, worst | peak RSS MiB | patrols done |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let opt = |x: Option<f64>| x.map_or("n/a".to_string(), |v| format!("{v:.2}"));
    let mut ok = true;
    for &n in sizes {
        let s = setup(n, None);
        let hz = s.config.guard.tick_hz;
        let cpu0 = fleet::process_cpu_s();
        let (tx, rx) = mpsc::channel::<FleetLine>();
        let drain = std::thread::spawn(move || rx.into_iter().count());
        let run = fleet::run(&s, tx);
        let _ = drain.join();
        let cpu1 = fleet::process_cpu_s();
        let run = match run {
            Ok(r) => r,
            Err(e) => {
                eprintln!("fleet: {n}: {e}");
                ok = false;
                continue;
            }
        };
        let cpu = cpu0.zip(cpu1).map(|(a, b)| b - a);
        // Percent of one core per vehicle, over the run's wall time.
        let pct = |cpu_s: f64| cpu_s / run.wall_s.max(1e-9) / n as f64 * 100.0;
        let g: Vec<f64> = run
            .vehicles
            .iter()
            .filter_map(|v| Some(v.guard_cpu_s? / v.guard_wall_s.max(1e-9) * 100.0))
            .collect();
        let g_mean = g.iter().sum::<f64>() / g.len().max(1) as f64;
        let g_max = g.iter().copied().fold(0.0, f64::max);
        let worst = run
            .vehicles
            .iter()
            .map(|v| v.tick_rate().unwrap_or(0.0))
            .fold(f64::INFINITY, f64::min);
        let tick_max = run
            .vehicles
            .iter()
            .map(|v| v.report.timing.tick_max_us)
            .fold(0.0, f64::max);
        let done = run
            .vehicles
            .iter()
            .filter(|v| v.looped && v.ended_home)
            .count();
        ok &= done == n;
        let th = run.threads;
        println!(
            "| {n} | {:.1} | {} / {} / {} | {g_mean:.2} / {g_max:.2} | {:.2} | {:.2} | {:.2} | {hz:.0} | {worst:.2} | {tick_max:.0} | {} | {done}/{n} |",
            run.wall_s,
            opt(cpu),
            opt(run.process_cpu_flight_s),
            opt(run.process_cpu_setup_s),
            pct(th.sims),
            pct(th.links),
            pct(th.other),
            fleet::peak_rss_mib().map_or("n/a".to_string(), |m| format!("{m:.1}")),
        );
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "load average after: {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
