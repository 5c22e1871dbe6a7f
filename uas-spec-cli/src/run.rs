//! `uas-spec run`: a spec on a vehicle without writing Rust. Synthesizes the spec's machine
//! (or monitor and actuator) at start-up, binds its inputs to signals and its outputs to
//! countermeasures (`uas_guard::synthesized`), and runs it on the guard
//! (`uas_guard::guard::Guard`), in the path between a ground station and the autopilot or as
//! an observer beside them; prints the timeline as it happens and a report at the end.
//!
//! Exit codes: 0 the run ended and the machines did nothing (no alarm, no mode commanded, no
//! command denied, no failsafe), 1 they did, 2 bad input or failure.

use std::ffi::OsString;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use uas_guard::guard::{Guard, GuardConfig, GuardReport, NoteKind};
use uas_guard::runner::{Runner, SafeAction};
use uas_guard::synthesized::{self, Selection, SetupError, SpecRun};
use uas_guard::trace::TraceWriter;
use uas_guard::zones::ZoneMap;
use uas_mavlink::geo::LocalFrame;
use uas_mavlink::link::Endpoint;
use uas_mavlink::telemetry::copter_mode;
use uas_mavlink::tlog::TlogWriter;
use uas_spec::load::Format;

use crate::output::emit;
use crate::replay::Failure;

const USAGE: &str = "\
usage: uas-spec run SPEC --connect CONN [--gcs CONN | --observer] [OPTIONS]

Synthesizes SPEC at start-up and runs it on a vehicle: each input reads a signal, each
chosen output drives a countermeasure; the guard sits between the ground station and the
autopilot (guard mode) or beside them (--observer).

  --connect CONN       the autopilot link: tcpout:HOST:PORT, tcpin:, udpin:, udpout:,
                       serial:PATH:BAUD (e.g. tcpout:127.0.0.1:5760 for SITL)
  --gcs CONN           guard mode: the link the ground station connects to
                       (default tcpin:127.0.0.1:0, a free port, printed at start-up)
  --observer           observer mode: beside the ground station, nothing forwarded or denied
  --bind VAR=SOURCE    feed input VAR from SOURCE (repeatable, or comma-separated): a signal
                       (`uas-spec replay --signals` lists them), `mode` (the flight mode, for
                       an enum input whose variants name modes, with a variant `Other`), or
                       `monitor.OUT` (an actuator's input from a monitor output). Unbound
                       inputs read the signal of their own name; an actuator's input also a
                       monitor output connected to it (`connect`) or of the same name.
                       `monitor.VAR=`, `actuator.VAR=` or `Machine.VAR=` binds the input of
                       one machine only
  --act OUT=CM         what output OUT does (repeatable, or comma-separated); CM is one of:
                       alarm, rtl, land, loiter, brake, smart_rtl (or any ArduCopter mode
                       name: hold that mode and lock while true), lock, deny:mode,
                       deny:mission, deny:param, deny:arming, deny:navigation, deny:all
                       (bool outputs); mode (an enum output whose variants name modes, or
                       Keep / None for no request). Outputs without one are traced only
  --machine NAME       run this machine of the file alone
  --monitor NAME       run a pair: this monitor ...
  --actuator NAME      ... and this actuator, stepped with the monitor's outputs
  --zones FILE         the zone map (TOML with [home] and [[zones]]) for in_nofly, in_zone,
                       route_nofly
  --config FILE        guard settings: the [guard] table (tick_hz, failsafe, link policy,
                       admission, ...; docs/runtime.md); other tables are ignored
  --failsafe MODE      RTL (default), LAND, LOITER or BRAKE
  --duration S         stop after S seconds
  --until disarmed     stop once the vehicle disarms after it was armed (landed)
  --trace FILE         one JSON line per tick (machines, actions, verdicts)
  --tlog FILE          record every frame received (replay it with uas-spec replay)
  --json               the report as JSON on stdout (no timeline)
  --format F           gr1, slugs or spectra (default: from the extension)
  -q, --quiet          no timeline, no checker warnings
  -h, --help           this text

Ctrl-C stops the run (and prints the report).
exit codes: 0 the machines did nothing, 1 an alarm, a mode commanded, a command denied or a
failsafe, 2 bad input
";

#[derive(Default)]
struct Args {
    spec: Option<PathBuf>,
    connect: Option<String>,
    gcs: Option<String>,
    observer: bool,
    binds: Vec<(String, String)>,
    acts: Vec<(String, String)>,
    sel: Selection,
    zones: Option<PathBuf>,
    config: Option<PathBuf>,
    failsafe: Option<SafeAction>,
    duration: Option<f64>,
    until_disarmed: bool,
    trace: Option<PathBuf>,
    tlog: Option<PathBuf>,
    json: bool,
    format: Option<Format>,
    quiet: bool,
}

impl From<SetupError> for Failure {
    fn from(e: SetupError) -> Self {
        Failure(e.to_string())
    }
}

fn usage_error(msg: String) -> Failure {
    Failure(format!(
        "uas-spec run: error: {msg}\n(`uas-spec run --help` for the options)"
    ))
}

fn pairs(flag: &str, v: &str, what: &str, out: &mut Vec<(String, String)>) -> Result<(), Failure> {
    for part in v.split(',').filter(|p| !p.trim().is_empty()) {
        match part.split_once('=') {
            Some((a, b)) if !a.trim().is_empty() && !b.trim().is_empty() => {
                out.push((a.trim().to_string(), b.trim().to_string()))
            }
            _ => return Err(usage_error(format!("{flag} `{part}`: expected {what}"))),
        }
    }
    Ok(())
}

fn parse_args(args: Vec<OsString>) -> Result<Args, Failure> {
    let mut strings = Vec::with_capacity(args.len());
    for a in args {
        strings.push(
            a.into_string()
                .map_err(|a| usage_error(format!("the argument {a:?} is not valid UTF-8")))?,
        );
    }
    let mut it = strings.into_iter();
    let mut a = Args::default();
    while let Some(arg) = it.next() {
        let (flag, inline) = match arg.split_once('=') {
            Some((f, v)) if f.starts_with("--") => (f.to_string(), Some(v.to_string())),
            _ => (arg.clone(), None),
        };
        let mut val = |what: &str| match &inline {
            Some(v) => Ok(v.clone()),
            None => it
                .next()
                .ok_or_else(|| usage_error(format!("{flag} needs {what}"))),
        };
        match flag.as_str() {
            "--connect" => a.connect = Some(val("a connection string")?),
            "--gcs" => a.gcs = Some(val("a connection string")?),
            "--observer" => a.observer = true,
            "--bind" => {
                let v = val("VAR=SOURCE")?;
                pairs("--bind", &v, "VAR=SOURCE", &mut a.binds)?;
            }
            "--act" => {
                let v = val("OUT=COUNTERMEASURE")?;
                pairs("--act", &v, "OUT=COUNTERMEASURE", &mut a.acts)?;
            }
            "--machine" => a.sel.machine = Some(val("a machine name")?),
            "--monitor" => a.sel.monitor = Some(val("a machine name")?),
            "--actuator" => a.sel.actuator = Some(val("a machine name")?),
            "--zones" => a.zones = Some(PathBuf::from(val("a file")?)),
            "--config" => a.config = Some(PathBuf::from(val("a file")?)),
            "--failsafe" => {
                let v = val("a mode")?;
                a.failsafe = Some(match v.to_ascii_uppercase().as_str() {
                    "RTL" => SafeAction::Rtl,
                    "LAND" => SafeAction::Land,
                    "LOITER" => SafeAction::Loiter,
                    "BRAKE" => SafeAction::Brake,
                    _ => {
                        return Err(usage_error(format!(
                            "--failsafe: `{v}` is not RTL, LAND, LOITER or BRAKE"
                        )))
                    }
                });
            }
            "--duration" => {
                let v = val("seconds")?;
                a.duration = Some(
                    v.parse::<f64>()
                        .ok()
                        .filter(|d| d.is_finite() && *d > 0.0 && *d < 1e9)
                        .ok_or_else(|| {
                            usage_error(format!(
                                "--duration: `{v}` is not a positive number of seconds"
                            ))
                        })?,
                );
            }
            "--until" => {
                let v = val("a condition")?;
                if v != "disarmed" {
                    return Err(usage_error(format!(
                        "--until: `{v}` is not a condition (the one there is: disarmed)"
                    )));
                }
                a.until_disarmed = true;
            }
            "--trace" => a.trace = Some(PathBuf::from(val("a file")?)),
            "--tlog" => a.tlog = Some(PathBuf::from(val("a file")?)),
            "--json" => a.json = true,
            "--format" => {
                let v = val("a format")?;
                a.format = Some(Format::from_name(&v).ok_or_else(|| {
                    usage_error(format!("--format: `{v}` is not gr1, slugs or spectra"))
                })?);
            }
            "-q" | "--quiet" => a.quiet = true,
            "-h" | "--help" => {
                emit(USAGE);
                std::process::exit(0);
            }
            s if s.starts_with('-') && s.len() > 1 => {
                return Err(usage_error(format!("unknown option `{s}`")))
            }
            _ => {
                if a.spec.is_some() {
                    return Err(usage_error(format!(
                        "one spec at a time (`{arg}` is a second one)"
                    )));
                }
                a.spec = Some(PathBuf::from(arg));
            }
        }
    }
    Ok(a)
}

fn read(p: &PathBuf) -> Result<String, Failure> {
    std::fs::read_to_string(p)
        .map_err(|e| Failure(format!("{}: error: cannot read the file: {e}", p.display())))
}

/// The guard settings of `--config`: its `[guard]` table.
fn guard_config(p: &PathBuf) -> Result<GuardConfig, Failure> {
    let shown = p.display().to_string();
    let text = read(p)?;
    let table: toml::Table =
        toml::from_str(&text).map_err(|e| Failure(format!("{shown}: error: {e}")))?;
    match table.get("guard") {
        None => Ok(GuardConfig::default()),
        Some(g) => g
            .clone()
            .try_into()
            .map_err(|e| Failure(format!("{shown}: error: [guard]: {e}"))),
    }
}

fn endpoint(flag: &str, s: &str) -> Result<Endpoint, Failure> {
    s.parse::<Endpoint>()
        .map_err(|e| usage_error(format!("{flag}: {e}")))
}

/// Runs `uas-spec run ARGS` (`cancel`: set by Ctrl-C): the exit code, or a failure (exit
/// code 2).
pub(crate) fn run(args: Vec<OsString>, cancel: &'static AtomicBool) -> Result<u8, Failure> {
    let a = parse_args(args)?;
    let spec = a
        .spec
        .clone()
        .ok_or_else(|| usage_error("no spec given".to_string()))?;
    let connect = a.connect.as_deref().ok_or_else(|| {
        usage_error("no autopilot link given (`--connect CONN`, e.g. tcpout:127.0.0.1:5760)".into())
    })?;
    let autopilot = endpoint("--connect", connect)?;
    if a.observer && a.gcs.is_some() {
        return Err(usage_error(
            "an observer has no ground-station link: it runs beside the ground station (leave out --gcs)"
                .into(),
        ));
    }
    let gcs = if a.observer {
        Vec::new()
    } else {
        vec![endpoint(
            "--gcs",
            a.gcs.as_deref().unwrap_or("tcpin:127.0.0.1:0"),
        )?]
    };
    let zones = match &a.zones {
        Some(p) => Some(
            ZoneMap::from_toml(&read(p)?)
                .map_err(|e| Failure(format!("{}: error: {e}", p.display())))?,
        ),
        None => None,
    };
    let mut config = match &a.config {
        Some(p) => guard_config(p)?,
        None => GuardConfig::default(),
    };
    config.observer = a.observer;
    if let Some(f) = a.failsafe {
        config.failsafe = f;
    }
    let file = synthesized::load(&spec, a.format)?;
    if !a.quiet && !a.json {
        for w in &file.warnings {
            eprint!("{w}");
        }
    }
    let machines = SpecRun::setup(&file, &a.sel, &a.binds, &a.acts, zones.is_some())?;
    let described = machines.describe();
    let bindings = machines.bindings_json();
    let runner = Runner::with_machines(machines, config.failsafe);
    let zones = zones.unwrap_or(ZoneMap {
        home: LocalFrame { lat: 0.0, lon: 0.0 },
        zones: Vec::new(),
    });
    let observer = config.observer;
    let mut guard = Guard::new(config, runner, zones, &autopilot, &gcs)
        .map_err(|e| Failure(format!("uas-spec run: error: {e}")))?;
    if let Some(p) = &a.trace {
        let t = TraceWriter::create(p)
            .map_err(|e| Failure(format!("{}: error: cannot write: {e}", p.display())))?;
        guard = guard.with_trace(t);
    }
    if let Some(p) = &a.tlog {
        let t = TlogWriter::create(p)
            .map_err(|e| Failure(format!("{}: error: cannot write: {e}", p.display())))?;
        guard = guard.with_tlog(t);
    }
    let timeline = !a.quiet && !a.json;
    if timeline {
        let mut head = format!(
            "{} `{}` on {connect}\n",
            if observer { "observer" } else { "guard" },
            file.file
        );
        head += &described;
        emit(&head);
    }
    if !observer {
        // The address the ground station connects to (a free port for `tcpin:...:0`).
        let at = guard
            .gcs_addr(0)
            .map_or_else(|| gcs[0].to_string(), |s| format!("{s}"));
        if !a.json {
            emit(&format!("ground station link: {at}\n"));
        }
    }
    let (tx, rx) = mpsc::channel();
    guard = guard.with_notes(tx);
    let stop = Arc::new(AtomicBool::new(false));
    let until_disarmed = a.until_disarmed;
    let watcher = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut armed = false;
            loop {
                if cancel.load(Ordering::SeqCst) {
                    stop.store(true, Ordering::SeqCst);
                }
                match rx.recv_timeout(Duration::from_millis(50)) {
                    Ok(n) => {
                        let n: uas_guard::guard::Note = n;
                        if timeline {
                            emit(&format!(
                                "{:>8.1}s  {:<14} {}\n",
                                n.t,
                                format!("{:?}", n.kind).to_lowercase(),
                                n.text
                            ));
                        }
                        if n.kind == NoteKind::Vehicle {
                            if n.text == "vehicle armed" {
                                armed = true;
                            } else if n.text == "vehicle disarmed" && armed && until_disarmed {
                                stop.store(true, Ordering::SeqCst);
                            }
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => break,
                }
            }
        })
    };
    let report = guard.run(&stop, a.duration.map(Duration::from_secs_f64));
    let _ = watcher.join();
    if a.json {
        let v = serde_json::json!({
            "spec": file.file,
            "bindings": bindings,
            "report": report,
        });
        emit(&(serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"));
    } else {
        emit(&render(&report));
    }
    // Commands denied by the machines: all but the admission policy's.
    let denied = report.dropped.len() as u64 > report.admission_denied;
    let acted = !report.alarms.is_empty()
        || !report.mode_commands.is_empty()
        || report.failsafe.is_some()
        || denied;
    Ok(u8::from(acted))
}

/// The report as text: alarms with their times, modes commanded, commands denied, the
/// failsafe, the links.
fn render(r: &GuardReport) -> String {
    let mut o = String::from("\nreport\n");
    let time_of = |tick: u64| {
        r.notes
            .iter()
            .find(|n| n.tick == tick)
            .map_or(String::new(), |n| format!("{:.1} s, ", n.t))
    };
    o += &format!(
        "  ticks: {}; commands forwarded: {}, denied: {}; mode commands: {}\n",
        r.ticks,
        r.forwarded.len(),
        r.dropped.len(),
        r.mode_commands.len()
    );
    if r.alarms.is_empty() {
        o += "  no alarm\n";
    }
    for n in r.notes.iter().filter(|n| n.kind == NoteKind::Alarm) {
        let name = n.text.strip_prefix("ALARM ").unwrap_or(&n.text);
        o += &format!("  alarm {name} raised at {:.1} s (tick {})\n", n.t, n.tick);
    }
    for m in &r.mode_commands {
        o += &format!(
            "  mode {} commanded at {}tick {}: {} attempt(s), ack {} ({})\n",
            copter_mode::name(m.mode),
            time_of(m.tick),
            m.tick,
            m.attempts,
            match m.result {
                None => "none".to_string(),
                Some(0) => "ACCEPTED".to_string(),
                Some(x) => format!("result {x}"),
            },
            m.reason
        );
    }
    for d in &r.dropped {
        o += &format!(
            "  denied at {}tick {}: {} ({})\n",
            time_of(d.tick),
            d.tick,
            d.command,
            d.reason
        );
    }
    if let Some(f) = &r.failsafe {
        o += &format!(
            "  failsafe at tick {}: {} -> {:?}\n",
            f.tick, f.reason, f.action
        );
    }
    let t = &r.telemetry;
    o += &format!(
        "  vehicle at the end: {}, {}\n",
        t.mode_name(),
        if t.armed { "armed" } else { "disarmed" }
    );
    for (name, c) in &r.links {
        o += &format!(
            "  link {name}: {} frames in, {} sent, {} malformed, {} undecodable\n",
            c.frames,
            c.sent,
            c.malformed(),
            c.undecodable
        );
    }
    o
}
