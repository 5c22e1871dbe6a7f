//! The attack suite: the paper's attacks that a real autopilot can be put through, each a
//! scenario on the secure patrol's flight with one guard (the suite's monitor and actuator,
//! `examples/specs/attack_suite_*.gr1`) in the path, and the patterns no autopilot can
//! produce with their inputs injected (built-in vehicle only, marked `*`). Prints one table
//! and writes a track SVG (and a trace) per scenario.
//!
//! ```sh
//! cargo run --release --example attack_suite
//! cargo run --release --example attack_suite -- --only gps
//! cargo run --release --example attack_suite -- --connect tcpout:127.0.0.1:5760 \
//!     --operator tcpout:127.0.0.1:5762 --only battery
//! ```

#[path = "../secure_patrol/client.rs"]
mod client;
#[path = "../secure_patrol/example1.rs"]
mod example1;
#[path = "../secure_patrol/scenario.rs"]
mod scenario;
mod scenarios;
mod suite;
#[path = "../secure_patrol/svg.rs"]
mod svg;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::mpsc;
use std::time::Duration;

use uas_mavlink::link::Endpoint;
use uas_mavlink::telemetry::copter_mode;

use scenarios::{Run, Scenario, Setup};

const USAGE: &str = "\
usage: attack_suite [OPTIONS]

  --connect CONN    a real autopilot instead of the simulated vehicle (SITL: tcpout:127.0.0.1:5760);
                    the scenarios marked * (injected inputs) are skipped
  --operator CONN   the second link to the vehicle: the attacker's, the plugged-in component's,
                    and where SIM_GPS1_GLTCH_X/_Y and SIM_BATT_VOLTAGE are set (default: the
                    simulated vehicle's third port; against SITL tcpout:127.0.0.1:5762)
  --only NAMES      run these scenarios only (comma-separated): route, gps, battery, injection,
                    injection-signed, component, deauth, video, cpu
  --config FILE     zones, patrol, attack, guard and sim settings (default examples/secure_patrol.toml)
  --out DIR         where the SVGs and traces go (default target/attack_suite)
  --speedup X       simulated seconds per second (default 8)
  --duration S      time limit per scenario (default 180)
  -v                the timelines on stdout
  -h, --help        this text
";

fn main() -> ExitCode {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let root = here.parent().map_or(here.clone(), PathBuf::from);
    let mut config = root.join("examples/secure_patrol.toml");
    let mut out = root.join("target/attack_suite");
    let (mut connect, mut operator) = (None, None);
    let mut only: Option<Vec<Scenario>> = None;
    let (mut speedup, mut duration, mut verbose) = (8.0, 180.0, false);
    let mut args = std::env::args().skip(1);
    let parse_ep = |s: Option<String>, flag: &str| -> Result<Endpoint, String> {
        let s = s.ok_or(format!("{flag} needs a connection string"))?;
        s.parse::<Endpoint>().map_err(|e| e.to_string())
    };
    let num = |s: Option<String>, flag: &str| -> Result<f64, String> {
        let s = s.ok_or(format!("{flag} needs a number"))?;
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
            _ => Err(format!("{flag}: `{s}` is not a positive number")),
        }
    };
    let parsed: Result<(), String> = (|| {
        while let Some(a) = args.next() {
            match a.as_str() {
                "--connect" => connect = Some(parse_ep(args.next(), "--connect")?),
                "--operator" => operator = Some(parse_ep(args.next(), "--operator")?),
                "--only" => {
                    let v = args.next().ok_or("--only needs scenario names")?;
                    let list = v
                        .split(',')
                        .map(|n| {
                            Scenario::from_name(n.trim())
                                .ok_or(format!("--only: no scenario `{n}`\n\n{USAGE}"))
                        })
                        .collect::<Result<Vec<_>, _>>()?;
                    only = Some(list);
                }
                "--config" => config = PathBuf::from(args.next().ok_or("--config needs a file")?),
                "--out" => out = PathBuf::from(args.next().ok_or("--out needs a directory")?),
                "--speedup" => speedup = num(args.next(), "--speedup")?,
                "--duration" => duration = num(args.next(), "--duration")?,
                "-v" => verbose = true,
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
        eprintln!("attack_suite: {e}");
        return ExitCode::from(2);
    }
    let cfg = match scenario::Config::load(&config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("attack_suite: {e}");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!("attack_suite: {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    let real = connect.is_some();
    let setup = Setup {
        config: cfg.clone(),
        connect,
        operator,
        speedup,
        limit: Duration::from_secs_f64(duration),
        out: Some(out.clone()),
    };
    let list = only.unwrap_or_else(|| Scenario::ALL.to_vec());
    println!(
        "attack suite on {} ({} scenario(s)); * = input injected by the scenario, built-in vehicle only",
        if real {
            "a real autopilot".to_string()
        } else {
            format!("the built-in vehicle at {speedup}x")
        },
        list.len()
    );
    let mut runs: Vec<Result<Run, (Scenario, String)>> = Vec::new();
    for sc in list {
        if real && sc.builtin_only() {
            println!("  {}: skipped (built-in vehicle only)", sc.name());
            continue;
        }
        println!("  {} ...", sc.name());
        let (tx, rx) = mpsc::channel::<scenario::Line>();
        let printer = std::thread::spawn(move || {
            for l in rx {
                if verbose {
                    println!("    {:>6.1}s  {:<8}  {}", l.t, l.who, l.text);
                }
            }
        });
        let r = scenarios::run(sc, &setup, tx);
        let _ = printer.join();
        match r {
            Ok(run) => {
                let path = out.join(format!("{}.svg", sc.name()));
                if let Err(e) = svg::write_plot(&path, &cfg.zone_map(), &plot(&run)) {
                    eprintln!("attack_suite: {}: {e}", path.display());
                }
                runs.push(Ok(run));
            }
            Err(e) => runs.push(Err((sc, e))),
        }
    }
    println!();
    let header = [
        "scenario",
        "pattern",
        "injected",
        "alarm",
        "countermeasure",
        "ack",
        "closest to no-fly",
        "outcome",
        "result",
    ];
    let mut rows = vec![header.map(String::from).to_vec()];
    let mut all_ok = true;
    for r in &runs {
        match r {
            Ok(run) => {
                let sc = run.scenario;
                let verdict = scenarios::check(run);
                all_ok &= verdict.is_ok();
                let alarm = match (&run.alarm, run.report.alarms.first()) {
                    (Some((t, _)), Some((_, name))) => format!("{t:.1}s {name}"),
                    (Some((t, _)), None) => format!("{t:.1}s admission"),
                    _ => "none".into(),
                };
                rows.push(vec![
                    sc.title().to_string(),
                    sc.pattern().to_string(),
                    run.injected_at.map_or("-".into(), |t| format!("{t:.1}s")),
                    alarm,
                    run.countermeasure_text(),
                    run.ack_text(),
                    run.closest_m.map_or("-".into(), |d| format!("{d:.1} m")),
                    run.outcome(),
                    match &verdict {
                        Ok(()) => "ok".into(),
                        Err(w) => format!("FAILED: {}", w.join("; ")),
                    },
                ]);
            }
            Err((sc, e)) => {
                all_ok = false;
                rows.push(vec![
                    sc.title().to_string(),
                    sc.pattern().to_string(),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                    format!("FAILED: {e}"),
                ]);
            }
        }
    }
    let widths: Vec<usize> = (0..header.len())
        .map(|i| rows.iter().map(|r| r[i].chars().count()).max().unwrap_or(0))
        .collect();
    for (k, r) in rows.iter().enumerate() {
        let cells: Vec<String> = r
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:<w$}"))
            .collect();
        println!("| {} |", cells.join(" | "));
        if k == 0 {
            let rule: Vec<String> = widths.iter().map(|w| "-".repeat(*w)).collect();
            println!("|-{}-|", rule.join("-|-"));
        }
    }
    println!();
    println!(
        "times are seconds since the scenario started (wall clock); SVGs and traces in {}",
        out.display()
    );
    if all_ok {
        println!("RESULT: every scenario was detected and answered");
        ExitCode::SUCCESS
    } else {
        println!("RESULT: some scenarios failed");
        ExitCode::FAILURE
    }
}

/// The scenario's plot: the track the guard saw (coloured by phase), the built-in vehicle's
/// true track and what its GPS said (dashed) when they differ, the alarm marked.
fn plot(run: &Run) -> svg::Plot {
    let at = run.injected_at.unwrap_or(f64::MAX);
    let colour = |t: f64, mode: u32, locked: bool| {
        if locked || mode == copter_mode::RTL || mode == copter_mode::LAND {
            "#1a9a3a"
        } else if t >= at {
            "#e07b00"
        } else {
            "#1f4fa0"
        }
    };
    let reported = svg::Series {
        points: run
            .report
            .track
            .iter()
            .map(|p| (p.lat, p.lon, colour(p.t, p.mode, p.locked)))
            .collect(),
        dashed: false,
    };
    let mut series = vec![reported];
    let mut legend = vec![
        ("#1f4fa0", "patrol (AUTO)".to_string(), false),
        ("#e07b00", "after the attack".to_string(), false),
        ("#1a9a3a", "countermeasure / return".to_string(), false),
    ];
    let spoofed = run
        .truth
        .iter()
        .zip(&run.gps)
        .any(|(a, b)| (a.0 - b.0).abs() + (a.1 - b.1).abs() > 1e-5);
    if spoofed {
        series.push(svg::Series {
            points: run
                .gps
                .iter()
                .map(|&(la, lo)| (la, lo, "#b0006a"))
                .collect(),
            dashed: true,
        });
        series.push(svg::Series {
            points: run
                .truth
                .iter()
                .map(|&(la, lo)| (la, lo, "#000000"))
                .collect(),
            dashed: false,
        });
        legend.push(("#b0006a", "what the GPS said".into(), true));
        legend.push(("#000000", "true track".into(), false));
    }
    let marks = run
        .report
        .alarms
        .first()
        .and_then(|(tick, name)| {
            let p = run.report.track.iter().find(|p| p.tick >= *tick)?;
            Some((p.lat, p.lon, format!("alarm: {name}")))
        })
        .into_iter()
        .collect();
    svg::Plot {
        title: format!(
            "Attack suite: {} ({}), the track over the zones (north up)",
            run.scenario.title().trim_end_matches(" *"),
            run.scenario.pattern()
        ),
        series,
        marks,
        legend,
    }
}
