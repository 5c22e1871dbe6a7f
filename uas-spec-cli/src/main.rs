//! `uas-spec`, the command-line tool of the uas-spec toolkit (crate `uas-spec-cli`): check,
//! explain, synthesize, export and benchmark GR(1) specifications (`.gr1`, `structuredslugs`,
//! Spectra) with the `uas-spec` engine, replay a telemetry log through a monitor (offline
//! forensics, `uas_guard::replay`), and run a spec on a vehicle (`uas_guard::synthesized` on
//! the guard).
//!
//! ```sh
//! cargo build --release -p uas-spec-cli        # target/release/uas-spec
//! uas-spec check examples/specs/example1_actuator.gr1          # realizable, exit 0
//! uas-spec check examples/specs/example1_actuator_paper.gr1    # unrealizable: the core and a play
//! uas-spec explain examples/specs/example1_actuator.gr1        # needed assumptions, sanity checks
//! uas-spec synth examples/specs/example1_actuator.gr1 --strategy-json s.json --dot s.dot
//! uas-spec export spec.spectra --to gr1
//! uas-spec generate genbuf 8 --to slugs
//! uas-spec bench --family genbuf --sizes 8,16,32 --strategy
//! uas-spec replay flight.tlog --monitor examples/specs/example1_monitor.gr1 --zones examples/secure_patrol.toml
//! uas-spec run low_battery.gr1 --connect tcpout:127.0.0.1:5760 --bind low=battery_low --act rtl=rtl
//! ```
//!
//! Exit codes: 0 realizable (or success), 1 unrealizable (for `replay`: alarms), 2 bad input
//! or failure, 3 gave up (a resource budget ran out: the BDD node budget, or the explicit
//! strategy's state budget), 130 interrupted. Bad input is reported as
//! `file:line:col: error: ...` with the source line. The README of the repository describes
//! every command; `tests/` runs them end to end.

use clap::{Args, Parser, Subcommand};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use uas_spec::core::{InitSemantics, Owner, Spec};
use uas_spec::encode::{self, EncodeOptions, Game, OrderChoice};
use uas_spec::explain::{self, ExplainOptions};
use uas_spec::load::{self, Format};
use uas_spec::solve::{Progress, Solution, SolveOptions, Solver};
use uas_spec::strategy::{Explicit, Symbolic};

mod output;
mod replay;
mod run;

use output::emit;

static CANCEL: AtomicBool = AtomicBool::new(false);

/// The same flag for the encoder's order trial (set together with `CANCEL`).
static ENCODE_CANCEL: std::sync::OnceLock<std::sync::Arc<AtomicBool>> = std::sync::OnceLock::new();

fn encode_cancel() -> std::sync::Arc<AtomicBool> {
    ENCODE_CANCEL
        .get_or_init(|| std::sync::Arc::new(AtomicBool::new(false)))
        .clone()
}

macro_rules! say {
    () => { emit("\n") };
    ($($t:tt)*) => { emit(&(format!($($t)*) + "\n")) };
}

macro_rules! say_raw {
    ($($t:tt)*) => { emit(&format!($($t)*)) };
}

#[derive(Parser)]
#[command(
    name = "uas-spec",
    version,
    about = "GR(1) synthesis for secure UAS controllers"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Args, Clone)]
struct Common {
    /// The spec file (`.gr1`, `.structuredslugs` or `.spectra`).
    file: PathBuf,
    /// Input format (default: from the file extension).
    #[arg(long, value_parser = ["gr1", "slugs", "spectra"])]
    format: Option<String>,
    /// Only this machine of the file.
    #[arg(long)]
    machine: Option<String>,
    /// Initial-state semantics (default: the spec's own, else forall_exists).
    #[arg(long, value_parser = ["forall_exists", "exists_forall", "all"])]
    init: Option<String>,
    /// Node budget of every BDD operation.
    #[arg(long)]
    node_limit: Option<usize>,
    /// Variable order.
    #[arg(long, default_value = "auto", value_parser = ["auto", "declaration", "first-use", "force"])]
    order: String,
    /// Machine-readable output on stdout.
    #[arg(long)]
    json: bool,
    /// No progress display.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Cmd {
    /// Decide realizability and print statistics; for an unrealizable spec, the minimal set
    /// of conflicting guarantees and a play in which the environment wins.
    Check {
        #[command(flatten)]
        common: Common,
        /// Do not search for the unrealizable core.
        #[arg(long)]
        no_core: bool,
    },
    /// The long form: the core and the play, or the assumptions a realizable spec needs,
    /// plus the sanity checks (initial conditions, deadlocks, vacuity, well-separation).
    Explain {
        #[command(flatten)]
        common: Common,
    },
    /// Synthesize the strategy; write the explicit one as JSON (slugs layout) or DOT.
    Synth {
        #[command(flatten)]
        common: Common,
        /// Write the explicit strategy as JSON here (`-` for stdout).
        #[arg(long = "strategy-json", alias = "json-out", value_name = "OUT")]
        strategy_json: Option<PathBuf>,
        /// Write the explicit strategy as Graphviz DOT here (`-` for stdout).
        #[arg(long, value_name = "OUT")]
        dot: Option<PathBuf>,
        /// Budget of the explicit strategy (states and transitions).
        #[arg(long, default_value_t = 200_000)]
        max_states: usize,
        /// Keep the explicit strategy as extracted (no minimization).
        #[arg(long)]
        no_minimize: bool,
    },
    /// Translate a spec to another format.
    Export {
        #[command(flatten)]
        common: Common,
        /// Target format.
        #[arg(long, value_parser = ["slugs", "gr1"])]
        to: String,
        /// Output file (default: stdout).
        #[arg(long, short)]
        output: Option<PathBuf>,
    },
    /// Time realizability and strategy extraction on the AMBA and GenBuf ladders or on files.
    Bench(BenchArgs),
    /// Replay a telemetry log (.tlog) through a monitor: its alarms and their times.
    ///
    /// `uas-spec replay --help` shows the options (docs/forensics.md).
    #[command(disable_help_flag = true)]
    Replay {
        /// The arguments: `FLIGHT.tlog --monitor SPEC [--bind VAR=SIGNAL]..
        /// [--zones FILE] [--hz N] [--svg OUT] [--json] [--signals]`.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 0..)]
        args: Vec<std::ffi::OsString>,
    },
    /// Run a spec on a vehicle: synthesized at start-up, inputs bound to signals, outputs to
    /// countermeasures, as a guard or an observer on MAVLink.
    ///
    /// `uas-spec run --help` shows the options (docs/runtime.md).
    #[command(disable_help_flag = true)]
    Run {
        /// The arguments: `SPEC --connect CONN [--gcs CONN | --observer] [--bind VAR=SIGNAL]..
        /// [--act OUT=COUNTERMEASURE].. [--duration S] [--until disarmed] [--trace FILE]`.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 0..)]
        args: Vec<std::ffi::OsString>,
    },
    /// Print a generated benchmark spec.
    Generate {
        /// `amba` or `genbuf`.
        #[arg(value_parser = ["amba", "genbuf"])]
        family: String,
        /// Number of masters / senders (at least 1).
        #[arg(value_parser = family_size)]
        n: usize,
        /// Output language.
        #[arg(long, default_value = "gr1", value_parser = ["gr1", "slugs"])]
        to: String,
    },
    /// (internal) One benchmark measurement, run in a child process by `bench`.
    #[command(hide = true)]
    BenchRun {
        family: String,
        n: usize,
        #[arg(long)]
        file: Option<PathBuf>,
        #[arg(long)]
        strategy: bool,
        #[arg(long, default_value = "auto")]
        order: String,
        #[arg(long)]
        core: Option<String>,
    },
}

#[derive(Args)]
struct BenchArgs {
    /// Family to run: `amba`, `genbuf`, or `all`.
    #[arg(long, default_value = "all", value_parser = ["amba", "genbuf", "all"])]
    family: String,
    /// Sizes (masters / senders, at least 1); default: a ladder per family.
    #[arg(long, value_delimiter = ',', value_parser = family_size)]
    sizes: Vec<usize>,
    /// Spec files to time instead of the generated families.
    #[arg(long, num_args = 1..)]
    files: Vec<PathBuf>,
    /// Per-run time limit in seconds.
    #[arg(long, default_value_t = 60)]
    timeout: u64,
    /// Also build the symbolic strategy (and time it separately).
    #[arg(long)]
    strategy: bool,
    /// Variable order.
    #[arg(long, default_value = "auto", value_parser = ["auto", "declaration", "first-use", "force"])]
    order: String,
    /// Machine-readable output (one JSON object per line).
    #[arg(long)]
    json: bool,
    /// Time the unrealizable core instead: drop the assumption with this label (the
    /// families' `a2_0`: GF hready for AMBA, a receiver's answer for GenBuf) and find the
    /// core of the now unrealizable spec.
    #[arg(long, value_name = "LABEL", num_args = 0..=1, default_missing_value = "a2_0")]
    core: Option<String>,
    /// The slugs binary (default: `slugs` on PATH).
    #[arg(long, value_name = "PATH")]
    slugs: Option<PathBuf>,
    /// slugs' structuredslugs compiler, `tools/StructuredSlugsParser/compiler.py` of its
    /// source tree (default: `slugs-compiler` on PATH, else that file in the tree the slugs
    /// binary was built in).
    #[arg(long, value_name = "PATH")]
    slugs_compiler: Option<PathBuf>,
    /// The gr1c binary (default: `gr1c` on PATH).
    #[arg(long, value_name = "PATH")]
    gr1c: Option<PathBuf>,
    /// A Python that can import `omega` (default: `python3` on PATH, if it can).
    #[arg(long, value_name = "PATH")]
    omega_python: Option<PathBuf>,
    /// Run uas-spec only, not the other solvers.
    #[arg(long)]
    only_uas_spec: bool,
}

/// A size of a benchmark family: the number of AMBA masters or GenBuf senders, at least 1.
fn family_size(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("`{s}` is not a size (a whole number, at least 1)")),
    }
}

/// A failure: the message and the exit code.
struct Failure {
    message: String,
    exit: u8,
}

/// Exit code of a failure for bad input (or a file or internal error).
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code when the engine gave up: a resource budget ran out before a verdict.
const EXIT_GAVE_UP: u8 = 3;

/// A failure with exit code 2 (bad input, or a file or internal error).
#[allow(non_snake_case)]
fn Failure(message: String) -> Failure {
    Failure {
        message,
        exit: EXIT_BAD_INPUT,
    }
}

/// The resource budget an engine error ran out of, if that is why it failed: a sentence
/// naming the budget and how to raise it.
trait OutOfBudget: std::fmt::Display {
    fn budget(&self) -> Option<String>;
}

fn node_budget(e: &uas_spec::NodeLimitExceeded) -> String {
    format!(
        "a BDD grew beyond the node budget of {} nodes (`--node-limit`); raise it with \
         `--node-limit N` or with `#[gr1(node_limit = N)]` on the machine",
        e.limit
    )
}

impl OutOfBudget for encode::EncodeError {
    fn budget(&self) -> Option<String> {
        match self {
            encode::EncodeError::NodeLimit(e) => Some(node_budget(e)),
            _ => None,
        }
    }
}

impl OutOfBudget for uas_spec::solve::SolveError {
    fn budget(&self) -> Option<String> {
        match self {
            uas_spec::solve::SolveError::NodeLimit(e) => Some(node_budget(e)),
            _ => None,
        }
    }
}

impl OutOfBudget for uas_spec::EngineError {
    fn budget(&self) -> Option<String> {
        match self {
            uas_spec::EngineError::Encode(e) => e.budget(),
            uas_spec::EngineError::Solve(e) => e.budget(),
            _ => None,
        }
    }
}

impl OutOfBudget for uas_spec::strategy::ExtractError {
    fn budget(&self) -> Option<String> {
        match self {
            uas_spec::strategy::ExtractError::TooLarge { limit } => Some(format!(
                "the explicit strategy has more than {limit} states or transitions \
                 (`--max-states`); raise it with `--max-states N`"
            )),
            _ => None,
        }
    }
}

/// The failure of machine `name` for an engine error: exit 3 with the budget and how to
/// raise it when a budget ran out, else exit 2.
fn engine_error(name: &str, e: &impl OutOfBudget) -> Failure {
    match e.budget() {
        Some(budget) => Failure {
            message: format!(
                "{name}: gave up: {budget}. This is a resource limit, not an error in the specification."
            ),
            exit: EXIT_GAVE_UP,
        },
        None => Failure(format!("{name}: error: {e}")),
    }
}

fn main() -> ExitCode {
    // A bug must not dump a backtrace on the user: one line, then exit code 2 below.
    std::panic::set_hook(Box::new(|info| {
        eprintln!("error: internal failure: {info}");
    }));
    let _ = ctrlc::set_handler(|| {
        encode_cancel().store(true, Ordering::SeqCst);
        if CANCEL.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    // Deep BDD recursions want a big stack; everything runs on this thread.
    let child = std::thread::Builder::new()
        .name("uas-spec".into())
        .stack_size(1 << 29)
        .spawn(real_main);
    match child.map(|h| h.join()) {
        Ok(Ok(code)) => ExitCode::from(code),
        _ => {
            eprintln!("please report this as a bug of uas-spec");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

fn real_main() -> u8 {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Check { common, no_core } => cmd_check(&common, !no_core),
        Cmd::Explain { common } => cmd_explain(&common),
        Cmd::Synth {
            common,
            strategy_json,
            dot,
            max_states,
            no_minimize,
        } => cmd_synth(&common, strategy_json, dot, max_states, !no_minimize),
        Cmd::Export { common, to, output } => cmd_export(&common, &to, output),
        Cmd::Bench(b) => cmd_bench(&b),
        Cmd::Replay { args } => cmd_replay(args),
        Cmd::Run { args } => run::run(args, &CANCEL).map_err(|replay::Failure(msg)| Failure(msg)),
        Cmd::Generate { family, n, to } => {
            say_raw!("{}", generate(&family, n, &to));
            Ok(0)
        }
        Cmd::BenchRun {
            family,
            n,
            file,
            strategy,
            order,
            core,
        } => cmd_bench_run(&family, n, file, strategy, &order, core.as_deref()),
    };
    match r {
        Ok(code) => code,
        Err(Failure { message, exit }) => {
            if CANCEL.load(Ordering::SeqCst) {
                eprintln!("interrupted");
                return 130;
            }
            eprint!("{message}");
            if !message.ends_with('\n') {
                eprintln!();
            }
            exit
        }
    }
}

fn generate(family: &str, n: usize, to: &str) -> String {
    use uas_families::*;
    match (family, to) {
        ("amba", "slugs") => amba_slugs(n),
        ("amba", _) => amba_gr1(n),
        (_, "slugs") => genbuf_slugs(n),
        _ => genbuf_gr1(n),
    }
}

/// The loaded specs of a file, with their source for error rendering.
struct Loaded {
    specs: Vec<Spec>,
    /// The file name as shown in messages.
    shown: String,
    /// The source text (for diagnostics with snippets).
    text: String,
}

fn order_of(s: &str) -> OrderChoice {
    match s {
        "declaration" => OrderChoice::Declaration,
        "first-use" => OrderChoice::FirstUse,
        "force" => OrderChoice::Force,
        _ => OrderChoice::Auto,
    }
}

fn load_common(c: &Common) -> Result<Loaded, Failure> {
    let shown = c.file.display().to_string();
    let format = match &c.format {
        Some(f) => Format::from_name(f).expect("clap checked the value"),
        None => Format::from_path(&c.file).ok_or_else(|| {
            Failure(format!(
                "{shown}: error: cannot tell the format from the extension; use `--format gr1` or `--format slugs`"
            ))
        })?,
    };
    let text = std::fs::read_to_string(&c.file)
        .map_err(|e| Failure(format!("{shown}: error: cannot read the file: {e}")))?;
    let name = load::name_from_path(&c.file);
    let checked = load::check_source_at(&text, format, &name, Some(&c.file))
        .map_err(|d| Failure(d.render(&shown, &text)))?;
    if !c.quiet || c.json {
        for w in &checked.warnings {
            eprint!("{}", w.render(&shown, &text));
        }
    }
    let mut specs = checked.specs;
    if let Some(m) = &c.machine {
        specs.retain(|s| &s.name == m);
        if specs.is_empty() {
            return Err(Failure(format!("{shown}: error: no machine named `{m}`")));
        }
    }
    if specs.is_empty() {
        return Err(Failure(format!(
            "{shown}: error: the file declares no machine"
        )));
    }
    for s in &mut specs {
        if let Some(i) = &c.init {
            s.init = InitSemantics::from_name(i).expect("clap checked the value");
        }
        if let Some(l) = c.node_limit {
            s.node_limit = Some(l);
        }
    }
    Ok(Loaded { specs, shown, text })
}

struct Run {
    game: Game,
    sol: Solution,
    encode_time: Duration,
}

fn progress_printer(quiet: bool) -> Option<Box<dyn Fn(Progress)>> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    Some(Box::new(|p: Progress| {
        eprint!(
            "\r  pass {:>3}  goal {:>3}  ring {:>4}  |  Z {:>9} nodes  |  {:>7.1} s ",
            p.pass,
            p.goal,
            p.ring,
            p.z_nodes,
            p.elapsed.as_secs_f64()
        );
        let _ = std::io::stderr().flush();
    }))
}

fn run_spec(spec: &Spec, order: &str, quiet: bool) -> Result<Run, Failure> {
    let mut opts = EncodeOptions::default()
        .with_order(order_of(order))
        .with_cancel(Some(encode_cancel()));
    if let Some(l) = spec.node_limit {
        opts.node_limit = l;
    }
    let t0 = Instant::now();
    let game = encode::encode(spec, &opts).map_err(|e| engine_error(&spec.name, &e))?;
    let encode_time = t0.elapsed();
    let printer = progress_printer(quiet);
    let sol = Solver::new(
        &game,
        SolveOptions::default()
            .with_init(spec.init)
            .with_cancel(Some(&CANCEL))
            .with_progress(printer.as_deref()),
    )
    .solve();
    if printer.is_some() {
        eprint!("\r{}\r", " ".repeat(78));
    }
    let sol = sol.map_err(|e| engine_error(&spec.name, &e))?;
    Ok(Run {
        game,
        sol,
        encode_time,
    })
}

fn stats_json(spec: &Spec, run: &Run) -> serde_json::Value {
    let env = spec.vars_of(Owner::Env).count();
    let sys = spec.vars_of(Owner::Sys).count();
    let g = run.game.stats();
    serde_json::json!({
        "machine": spec.name,
        "realizable": run.sol.realizable,
        "init": spec.init.name(),
        "variables": { "env": env, "sys": sys, "bits": g.bits },
        "transitions": {
            "sys_clusters": g.sys_clusters,
            "sys_nodes": g.sys_nodes,
            "env_clusters": g.env_clusters,
            "env_nodes": g.env_nodes,
        },
        "liveness": { "assumptions": g.env_liveness, "guarantees": g.sys_liveness },
        "solver": run.sol.stats,
        "encode_seconds": run.encode_time.as_secs_f64(),
    })
}

fn print_stats(spec: &Spec, run: &Run) {
    let s = &run.sol.stats;
    let g = run.game.stats();
    say!(
        "  variables: {} env, {} sys ({} bits)",
        spec.vars_of(Owner::Env).count(),
        spec.vars_of(Owner::Sys).count(),
        g.bits
    );
    say!(
        "  transitions: {} sys clusters ({} nodes), {} env clusters ({} nodes)",
        g.sys_clusters,
        g.sys_nodes,
        g.env_clusters,
        g.env_nodes
    );
    say!(
        "  fixpoint: {} passes, {} inner iterations, {} predecessor steps ({} from the cache){}",
        s.passes,
        s.x_iterations,
        s.cox_calls,
        s.cox_cached,
        if s.stopped_early {
            " (stopped early: initial states lost)"
        } else {
            ""
        }
    );
    say!(
        "  BDD nodes: peak {}, winning region {}",
        s.peak_nodes,
        s.z_nodes
    );
    say!(
        "  time: encode {:.3} s, solve {:.3} s",
        run.encode_time.as_secs_f64(),
        s.time.as_secs_f64()
    );
}

/// For an unrealizable spec: an initial input from which the environment wins.
fn losing_initial_input(spec: &Spec, run: &Run) -> Option<String> {
    let input = explain::losing_initial_input(spec, &run.game, &run.sol)?;
    let parts: Vec<String> = input
        .iter()
        .map(|&(v, value)| format!("{} = {}", spec.vars[v].name, spec.format_value(v, value)))
        .collect();
    Some(parts.join(", "))
}

fn explain_options(c: &Common, spec: &Spec) -> ExplainOptions {
    ExplainOptions::default()
        .with_order(order_of(&c.order))
        .with_node_limit(spec.node_limit)
        .with_cancel(Some(encode_cancel()))
}

fn engine_failure(spec: &Spec, e: impl OutOfBudget) -> Failure {
    engine_error(&spec.name, &e)
}

fn render_diags(loaded: &Loaded, diags: &[uas_spec::diag::Diagnostic]) -> String {
    diags
        .iter()
        .map(|d| d.render(&loaded.shown, &loaded.text))
        .collect()
}

fn cmd_check(c: &Common, with_core: bool) -> Result<u8, Failure> {
    let loaded = load_common(c)?;
    let mut code = 0;
    let mut out = Vec::new();
    for spec in &loaded.specs {
        let run = run_spec(spec, &c.order, c.quiet)?;
        let (mut findings, mut skipped) = explain::cheap_checks(spec, &run.game, Some(&CANCEL))
            .map_err(|e| engine_failure(spec, e))?;
        let (degenerate, not_run) =
            explain::degenerate_checks(spec, &run.game, &run.sol, Some(&CANCEL))
                .map_err(|e| engine_failure(spec, e))?;
        findings.extend(degenerate);
        skipped.extend(not_run);
        if !c.quiet && !c.json {
            eprint!(
                "{}",
                render_diags(
                    &loaded,
                    &findings
                        .iter()
                        .map(|f| f.diagnostic(spec))
                        .collect::<Vec<_>>()
                )
            );
            for s in &skipped {
                eprintln!("{}: note: skipped {s}", loaded.shown);
            }
        }
        let core = if !run.sol.realizable && with_core {
            explain::unrealizable_core(spec, &explain_options(c, spec))
                .map_err(|e| engine_failure(spec, e))?
        } else {
            None
        };
        if !run.sol.realizable {
            code = 1;
        }
        if c.json {
            let mut j = stats_json(spec, &run);
            if !run.sol.realizable && spec.init == InitSemantics::ForallExists {
                j["losing_initial_input"] = losing_initial_input(spec, &run).into();
            }
            if let Some(core) = &core {
                j["unrealizable_core"] = core.to_json(spec);
            }
            j["findings"] = findings.iter().map(|f| f.to_json(spec)).collect();
            out.push(j);
        } else {
            say!(
                "{}: {}",
                spec.name,
                if run.sol.realizable {
                    "realizable"
                } else {
                    "unrealizable"
                }
            );
            if let Some(core) = &core {
                say_raw!("{}", render_diags(&loaded, &core.diagnostics(spec)));
            } else if !run.sol.realizable && spec.init == InitSemantics::ForallExists {
                if let Some(x) = losing_initial_input(spec, &run) {
                    say!("  the environment wins from the initial input {x}");
                }
            }
            print_stats(spec, &run);
        }
    }
    if c.json {
        say!("{}", serde_json::to_string_pretty(&out).unwrap());
    }
    Ok(code)
}

fn cmd_explain(c: &Common) -> Result<u8, Failure> {
    let loaded = load_common(c)?;
    let mut code = 0;
    let mut out = Vec::new();
    for spec in &loaded.specs {
        let opts = explain_options(c, spec);
        let report = explain::explain(spec, &opts).map_err(|e| engine_failure(spec, e))?;
        if !report.realizable {
            code = 1;
        }
        if c.json {
            out.push(report.to_json(spec));
        } else {
            say_raw!("{}", report.render(spec, &loaded.shown, &loaded.text));
        }
    }
    if c.json {
        say!("{}", serde_json::to_string_pretty(&out).unwrap());
    }
    Ok(code)
}

fn write_out(path: &Path, text: &str) -> Result<(), Failure> {
    if path == Path::new("-") {
        say_raw!("{text}");
        Ok(())
    } else {
        std::fs::write(path, text)
            .map_err(|e| Failure(format!("{}: error: cannot write: {e}", path.display())))
    }
}

fn cmd_synth(
    c: &Common,
    json_out: Option<PathBuf>,
    dot: Option<PathBuf>,
    max_states: usize,
    minimize: bool,
) -> Result<u8, Failure> {
    let loaded = load_common(c)?;
    if (json_out.is_some() || dot.is_some()) && loaded.specs.len() > 1 {
        return Err(Failure(
            "error: the file has several machines; pick one with `--machine`".into(),
        ));
    }
    let mut code = 0;
    let mut report = Vec::new();
    for spec in &loaded.specs {
        let run = run_spec(spec, &c.order, c.quiet)?;
        let mut j = stats_json(spec, &run);
        if !run.sol.realizable {
            code = 1;
            if !c.json {
                say!("{}: unrealizable: no strategy", spec.name);
                print_stats(spec, &run);
            }
            report.push(j);
            continue;
        }
        let t0 = Instant::now();
        let sym = Symbolic::new(&run.game, &run.sol, spec.init)
            .map_err(|e| engine_error(&spec.name, &e))?;
        let sym_stats = sym.stats();
        let sym_time = t0.elapsed();
        j["symbolic_strategy"] = serde_json::json!({
            "goals": sym_stats.goals, "rings": sym_stats.rings, "nodes": sym_stats.nodes,
            "seconds": sym_time.as_secs_f64(),
        });
        if !c.json {
            say!("{}: realizable", spec.name);
            print_stats(spec, &run);
            say!(
                "  symbolic strategy: {} goals, rings {:?}, {} nodes",
                sym_stats.goals,
                sym_stats.rings,
                sym_stats.nodes
            );
        }
        if json_out.is_some() || dot.is_some() {
            let t1 = Instant::now();
            let ex = Explicit::extract(spec, &sym, max_states)
                .map_err(|e| engine_error(&spec.name, &e))?;
            let extracted = ex.states.len();
            let ex = if minimize { ex.minimize() } else { ex };
            let t = t1.elapsed();
            j["explicit_strategy"] = serde_json::json!({
                "states": ex.states.len(), "states_before_minimization": extracted,
                "transitions": ex.transitions(), "seconds": t.as_secs_f64(),
            });
            if !c.json {
                say!(
                    "  explicit strategy: {} states ({} before minimization), {} transitions, {:.3} s",
                    ex.states.len(),
                    extracted,
                    ex.transitions(),
                    t.as_secs_f64()
                );
            }
            if let Some(p) = &json_out {
                let text = serde_json::to_string_pretty(&ex.to_slugs_json(spec)).unwrap() + "\n";
                write_out(p, &text)?;
            }
            if let Some(p) = &dot {
                write_out(p, &ex.to_dot(spec))?;
            }
        }
        report.push(j);
    }
    if c.json {
        say!("{}", serde_json::to_string_pretty(&report).unwrap());
    }
    Ok(code)
}

fn cmd_export(c: &Common, to: &str, output: Option<PathBuf>) -> Result<u8, Failure> {
    let loaded = load_common(c)?;
    if to == "slugs" && loaded.specs.len() > 1 {
        return Err(Failure(
            "error: structuredslugs holds one machine; pick one with `--machine`".into(),
        ));
    }
    let text: String = loaded
        .specs
        .iter()
        .map(|s| match to {
            "slugs" => uas_spec::slugs::export(s),
            _ => uas_spec::print::to_gr1(s),
        })
        .collect::<Vec<_>>()
        .join("\n");
    match output {
        Some(p) => write_out(&p, &text)?,
        None => say_raw!("{text}"),
    }
    Ok(0)
}

// ---------------------------------------------------------------------------------------------
// Replay (offline forensics)

/// `uas-spec replay ARGS`: a telemetry log through a monitor synthesized here (the
/// `replay` module; the library is `uas_guard::replay`).
fn cmd_replay(args: Vec<std::ffi::OsString>) -> Result<u8, Failure> {
    replay::run(args).map_err(|replay::Failure(msg)| Failure(msg))
}

// ---------------------------------------------------------------------------------------------
// Benchmarks

fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|n| n.parse().ok())
}

fn cmd_bench_run(
    family: &str,
    n: usize,
    file: Option<PathBuf>,
    strategy: bool,
    order: &str,
    core: Option<&str>,
) -> Result<u8, Failure> {
    let t_start = Instant::now();
    let (text, format, label) = match &file {
        Some(p) => {
            let t =
                std::fs::read_to_string(p).map_err(|e| Failure(format!("{}: {e}", p.display())))?;
            let f = Format::from_path(p).unwrap_or(Format::Gr1);
            (t, f, p.display().to_string())
        }
        None => (
            generate(family, n, "gr1"),
            Format::Gr1,
            format!("{family} {n}"),
        ),
    };
    let name = match &file {
        Some(p) => load::name_from_path(p),
        None => "Bench".into(),
    };
    let checked =
        load::check_source(&text, format, &name).map_err(|d| Failure(d.render(&label, &text)))?;
    let Some(spec) = checked.specs.first() else {
        return Err(Failure(format!(
            "{label}: error: the file declares no machine"
        )));
    };
    if let Some(drop) = core {
        return bench_core(spec, family, n, order, drop);
    }
    let run = run_spec(spec, order, true)?;
    let mut j = stats_json(spec, &run);
    j["family"] = family.into();
    j["n"] = n.into();
    // From reading the file to the verdict: read, parse, check, encode, solve.
    j["realizability_seconds"] = t_start.elapsed().as_secs_f64().into();
    j["encode_solve_seconds"] = (run.encode_time + run.sol.stats.time).as_secs_f64().into();
    if strategy && run.sol.realizable {
        let t0 = Instant::now();
        let sym =
            Symbolic::new(&run.game, &run.sol, spec.init).map_err(|e| Failure(e.to_string()))?;
        j["strategy_seconds"] = t0.elapsed().as_secs_f64().into();
        j["strategy_nodes"] = sym.stats().nodes.into();
    }
    j["peak_rss_mib"] = peak_rss_kib().map(|k| k as f64 / 1024.0).into();
    say!("{}", serde_json::to_string(&j).unwrap());
    Ok(0)
}

/// One core measurement: `spec` without the assumption labelled `drop`.
fn bench_core(spec: &Spec, family: &str, n: usize, order: &str, drop: &str) -> Result<u8, Failure> {
    let mut spec = spec.clone();
    let before = spec.clauses.len();
    spec.clauses
        .retain(|c| !(c.kind.is_env() && c.label.as_deref() == Some(drop)));
    if spec.clauses.len() == before {
        return Err(Failure(format!(
            "{}: error: no assumption labelled `{drop}`",
            spec.name
        )));
    }
    let opts = ExplainOptions::default()
        .with_order(order_of(order))
        .with_cancel(Some(encode_cancel()));
    let t0 = Instant::now();
    let core = explain::unrealizable_core(&spec, &opts).map_err(|e| engine_failure(&spec, e))?;
    let total = t0.elapsed();
    let guarantees = spec
        .clauses
        .iter()
        .filter(|c| !c.kind.is_env() && !c.generated)
        .count();
    let mut j = serde_json::json!({
        "family": family,
        "n": n,
        "dropped": drop,
        "guarantees": guarantees,
        "realizable": core.is_none(),
        "total_seconds": total.as_secs_f64(),
        "peak_rss_mib": peak_rss_kib().map(|k| k as f64 / 1024.0),
    });
    if let Some(c) = &core {
        j["core_size"] = c.guarantees.len().into();
        j["checks"] = c.checks.into();
        j["core_seconds"] = c.core_time.as_secs_f64().into();
        j["play_seconds"] = c.play_time.as_secs_f64().into();
        j["play_steps"] = c.play.as_ref().map(|p| p.steps.len()).into();
    }
    say!("{}", serde_json::to_string(&j).unwrap());
    Ok(0)
}

/// Reads a child's pipe to the end on its own thread.
fn drain<R: std::io::Read + Send + 'static>(pipe: Option<R>) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut text = String::new();
        if let Some(mut p) = pipe {
            let _ = p.read_to_string(&mut text);
        }
        text
    })
}

/// A process run to its end or to the time limit.
struct Timed {
    /// `None`: killed at the time limit (or interrupted).
    status: Option<std::process::ExitStatus>,
    wall: Duration,
    stdout: String,
    stderr: String,
}

/// Runs `cmd` with its output captured, killing it after `timeout`.
fn run_timed(mut cmd: std::process::Command, timeout: Duration) -> Result<Timed, Failure> {
    cmd.stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    let start = Instant::now();
    let mut child = cmd
        .spawn()
        .map_err(|e| Failure(format!("error: cannot start {:?}: {e}", cmd.get_program())))?;
    // Drain both pipes while the child runs, so that a chatty child cannot block.
    let out_reader = drain(child.stdout.take());
    let err_reader = drain(child.stderr.take());
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| Failure(e.to_string()))? {
            break Some(s);
        }
        if start.elapsed() > timeout || CANCEL.load(Ordering::SeqCst) {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let wall = start.elapsed();
    Ok(Timed {
        status,
        wall,
        stdout: out_reader.join().unwrap_or_default(),
        stderr: err_reader.join().unwrap_or_default(),
    })
}

/// Where `name` is on PATH.
fn on_path(name: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// The other GR(1) solvers `bench` runs on the same files.
struct Others {
    /// slugs and its structuredslugs compiler.
    slugs: Option<(PathBuf, PathBuf)>,
    gr1c: Option<PathBuf>,
    /// A Python that imports omega, and the driver script (written to the work directory).
    omega: Option<(PathBuf, PathBuf)>,
}

/// The omega driver, kept in the repository as `scripts/omega_gr1.py`.
const OMEGA_DRIVER: &str = include_str!("../../scripts/omega_gr1.py");

impl Others {
    fn find(b: &BenchArgs, work: &Path) -> Result<Others, Failure> {
        if b.only_uas_spec || b.core.is_some() {
            return Ok(Others {
                slugs: None,
                gr1c: None,
                omega: None,
            });
        }
        let slugs_bin = b.slugs.clone().or_else(|| on_path("slugs"));
        let slugs = slugs_bin.and_then(|bin| {
            let tree = std::fs::canonicalize(&bin).ok().and_then(|real| {
                let p = real
                    .parent()?
                    .parent()?
                    .join("tools/StructuredSlugsParser/compiler.py");
                p.is_file().then_some(p)
            });
            let compiler = b
                .slugs_compiler
                .clone()
                .or_else(|| on_path("slugs-compiler"))
                .or(tree)?;
            Some((bin, compiler))
        });
        if b.slugs.is_some() && slugs.is_none() {
            return Err(Failure(
                "error: slugs' structuredslugs compiler not found; give `--slugs-compiler PATH` (tools/StructuredSlugsParser/compiler.py)".into(),
            ));
        }
        let gr1c = b.gr1c.clone().or_else(|| on_path("gr1c"));
        let python = b.omega_python.clone().or_else(|| on_path("python3"));
        let omega = match python {
            Some(py) => {
                let has_omega = std::process::Command::new(&py)
                    .args(["-c", "import omega.games.gr1"])
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::null())
                    .status()
                    .is_ok_and(|s| s.success());
                if !has_omega && b.omega_python.is_some() {
                    return Err(Failure(format!(
                        "error: {} cannot import omega (`pip install omega`)",
                        py.display()
                    )));
                }
                let script = work.join("omega_gr1.py");
                if has_omega {
                    std::fs::write(&script, OMEGA_DRIVER)
                        .map_err(|e| Failure(format!("error: {}: {e}", script.display())))?;
                }
                has_omega.then_some((py, script))
            }
            None => None,
        };
        Ok(Others { slugs, gr1c, omega })
    }

    /// One line per solver: found where, or not found.
    fn describe(&self) -> Vec<String> {
        let show = |name: &str, p: Option<&PathBuf>| match p {
            Some(p) => format!("{name}: {}", p.display()),
            None => format!("{name}: not found (not run)"),
        };
        vec![
            match &self.slugs {
                Some((bin, c)) => format!("slugs: {} (compiler {})", bin.display(), c.display()),
                None => "slugs: not found (not run)".into(),
            },
            show("gr1c", self.gr1c.as_ref()),
            show("omega", self.omega.as_ref().map(|o| &o.0)),
        ]
    }
}

/// What one other solver said about one spec.
enum OtherResult {
    /// Its verdict and wall time.
    Verdict(bool, Duration),
    Timeout,
    /// Not run: it timed out on a smaller member of the same family.
    Skipped,
    /// Failed, or cannot read this spec (the reason).
    Failed(String),
    /// Not installed, or the spec's semantics are not the tool's.
    NotRun,
}

impl OtherResult {
    fn cell(&self) -> String {
        match self {
            OtherResult::Verdict(_, t) => format!("{:.2}", t.as_secs_f64()),
            OtherResult::Timeout => "timeout".into(),
            OtherResult::Skipped => "skip".into(),
            OtherResult::Failed(_) => "failed".into(),
            OtherResult::NotRun => "-".into(),
        }
    }

    fn json(&self) -> serde_json::Value {
        match self {
            OtherResult::Verdict(r, t) => {
                serde_json::json!({"realizable": r, "seconds": t.as_secs_f64()})
            }
            OtherResult::Timeout => serde_json::json!({"timeout": true}),
            OtherResult::Skipped => serde_json::json!({"skipped_after_timeout": true}),
            OtherResult::Failed(e) => serde_json::json!({"error": e}),
            OtherResult::NotRun => serde_json::Value::Null,
        }
    }

    fn time(&self) -> Option<f64> {
        match self {
            OtherResult::Verdict(_, t) => Some(t.as_secs_f64()),
            _ => None,
        }
    }
}

/// The verdict of a finished tool run, from its exit code or output.
fn verdict_of(t: &Timed, realizable: impl Fn(&Timed) -> Option<bool>) -> OtherResult {
    match t.status {
        None => OtherResult::Timeout,
        Some(_) => match realizable(t) {
            Some(r) => OtherResult::Verdict(r, t.wall),
            None => {
                // The end of the output says most (a traceback's last line, for example).
                let text = format!("{} {}", t.stdout.trim(), t.stderr.trim());
                let text = text.trim();
                let start = text.char_indices().rev().nth(299).map_or(0, |(i, _)| i);
                OtherResult::Failed(text[start..].replace('\n', " | "))
            }
        },
    }
}

/// Runs the other solvers on `spec`, each with its own file written to `dir` as `stem.*`.
/// `skip[i]`: solver `i` (slugs, gr1c, omega) is not run.
fn run_others(
    others: &Others,
    spec: &Spec,
    dir: &Path,
    stem: &str,
    timeout: Duration,
    skip: [bool; 3],
) -> Result<[OtherResult; 3], Failure> {
    let write = |ext: &str, text: &str| -> Result<PathBuf, Failure> {
        let p = dir.join(format!("{stem}.{ext}"));
        std::fs::write(&p, text).map_err(|e| Failure(format!("error: {}: {e}", p.display())))?;
        Ok(p)
    };
    let forall_exists = spec.init == InitSemantics::ForallExists;
    let slugs = match &others.slugs {
        None => OtherResult::NotRun,
        Some(_) if skip[0] => OtherResult::Skipped,
        // slugs' default is forall_exists; its robotics semantics is not `all`.
        Some(_) if !forall_exists => OtherResult::NotRun,
        Some((bin, compiler)) => {
            let structured = write("structuredslugs", &uas_spec::slugs::export(spec))?;
            let start = Instant::now();
            let mut c = std::process::Command::new("python3");
            c.arg(compiler).arg(&structured);
            let compiled = run_timed(c, timeout)?;
            match compiled.status {
                None => OtherResult::Timeout,
                Some(st) if !st.success() => OtherResult::Failed(format!(
                    "compiler.py: {}",
                    compiled.stderr.trim().chars().take(300).collect::<String>()
                )),
                Some(_) => {
                    let slugsin = write("slugsin", &compiled.stdout)?;
                    let mut c = std::process::Command::new(bin);
                    c.arg(&slugsin);
                    let left = timeout.saturating_sub(start.elapsed());
                    let mut t = run_timed(c, left)?;
                    t.wall = start.elapsed();
                    verdict_of(&t, |t| {
                        if t.stderr.contains("RESULT: Specification is realizable.") {
                            Some(true)
                        } else if t.stderr.contains("RESULT: Specification is unrealizable.") {
                            Some(false)
                        } else {
                            None
                        }
                    })
                }
            }
        }
    };
    let gr1c = match (&others.gr1c, uas_spec::foreign::to_gr1c(spec)) {
        (None, _) => OtherResult::NotRun,
        (Some(_), _) if skip[1] => OtherResult::Skipped,
        (Some(_), Err(e)) => OtherResult::Failed(e),
        (Some(bin), Ok(text)) => {
            let file = write("spc", &text)?;
            let mut c = std::process::Command::new(bin);
            c.arg("-r")
                .arg("-n")
                .arg(uas_spec::foreign::gr1c_init_flag(spec))
                .arg(&file);
            let t = run_timed(c, timeout)?;
            verdict_of(&t, |t| match t.status.and_then(|s| s.code()) {
                Some(0) => Some(true),
                Some(3) => Some(false),
                _ => None,
            })
        }
    };
    let omega = match (&others.omega, uas_spec::foreign::to_omega_json(spec)) {
        (None, _) => OtherResult::NotRun,
        (Some(_), _) if skip[2] => OtherResult::Skipped,
        (Some(_), Err(e)) => OtherResult::Failed(e),
        (Some((py, script)), Ok(j)) => {
            let file = write("omega.json", &j.to_string())?;
            let mut c = std::process::Command::new(py);
            c.arg(script).arg(&file);
            let t = run_timed(c, timeout)?;
            verdict_of(&t, |t| match t.stdout.lines().next() {
                Some("realizable") => Some(true),
                Some("unrealizable") => Some(false),
                _ => None,
            })
        }
    };
    Ok([slugs, gr1c, omega])
}

/// The machine and its load, for the table's header.
fn machine_line() -> Vec<String> {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let load = std::fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into());
    let date = std::process::Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    vec![
        format!("date: {date}"),
        format!("machine: {cores} cores, {cpu}; load average {load} (1, 5, 15 min) at the start"),
        format!("uas-spec {}", env!("CARGO_PKG_VERSION")),
    ]
}

fn cmd_bench(b: &BenchArgs) -> Result<u8, Failure> {
    let exe = std::env::current_exe().map_err(|e| Failure(format!("error: {e}")))?;
    let work = std::env::temp_dir().join(format!("uas-spec-bench-{}", std::process::id()));
    std::fs::create_dir_all(&work)
        .map_err(|e| Failure(format!("error: {}: {e}", work.display())))?;
    let others = Others::find(b, &work)?;
    let timeout = Duration::from_secs(b.timeout);
    let mut jobs: Vec<(String, usize, Option<PathBuf>)> = Vec::new();
    if !b.files.is_empty() {
        for f in &b.files {
            jobs.push(("file".into(), 0, Some(f.clone())));
        }
    } else {
        let fams: Vec<&str> = match b.family.as_str() {
            "all" => vec!["genbuf", "amba"],
            f => vec![f],
        };
        for f in fams {
            let sizes = if b.sizes.is_empty() {
                match f {
                    "amba" => vec![2, 3, 4, 5, 6, 7, 8, 10, 12],
                    _ => vec![4, 8, 16, 24, 32, 40, 48, 64, 80, 96, 128],
                }
            } else {
                b.sizes.clone()
            };
            for n in sizes {
                jobs.push((f.to_string(), n, None));
            }
        }
    }
    let comparing = b.core.is_none();
    if b.json {
        if comparing {
            say!(
                "{}",
                serde_json::json!({ "host": machine_line(), "solvers": others.describe() })
            );
        }
    } else {
        for l in machine_line() {
            say!("# {l}");
        }
        if comparing {
            for l in others.describe() {
                say!("# {l}");
            }
            say!(
                "# times: wall seconds from reading the file to the verdict (uas-spec: read, parse, check, encode, solve, in its own process; others: their processes, slugs including its structuredslugs compiler), limit {} s; skip: timed out on a smaller member of the family",
                b.timeout
            );
        }
    }
    if !b.json && b.core.is_some() {
        say!(
            "{:<10} {:>5} {:>8} {:>12} {:>12} {:>10} {:>12}",
            "family",
            "n",
            "guarant.",
            "core [s]",
            "play [s]",
            "peak MiB",
            "core size"
        );
    } else if !b.json {
        say!(
            "{:<12} {:>5} {:>5} {:>9} {:>9} {:>8} {:>8} {:>8} {:>7} {:>8} {:>12}",
            "family",
            "n",
            "bits",
            "uas-spec",
            "strategy",
            "slugs",
            "gr1c",
            "omega",
            "ratio",
            "peak MiB",
            "verdict"
        );
    }
    let mut timed_out: std::collections::HashSet<(String, usize)> = Default::default();
    for (fam, n, file) in jobs {
        if CANCEL.load(Ordering::SeqCst) {
            return Err(Failure("interrupted".into()));
        }
        let label = file
            .as_ref()
            .map(|f| f.display().to_string())
            .unwrap_or(fam.clone());
        // The spec every solver reads: the file given, or the family member written out.
        let stem = match &file {
            Some(f) => load::name_from_path(f),
            None => format!("{fam}{n}"),
        };
        let (path, spec) = match &file {
            Some(f) => {
                let text = std::fs::read_to_string(f)
                    .map_err(|e| Failure(format!("{}: {e}", f.display())))?;
                let format = Format::from_path(f).unwrap_or(Format::Gr1);
                let spec = load::check_source_at(&text, format, &stem, Some(f))
                    .ok()
                    .and_then(|c| c.specs.into_iter().next());
                (f.clone(), spec)
            }
            None => {
                let text = generate(&fam, n, "gr1");
                let p = work.join(format!("{stem}.gr1"));
                std::fs::write(&p, &text)
                    .map_err(|e| Failure(format!("error: {}: {e}", p.display())))?;
                let spec = load::check_source(&text, Format::Gr1, &stem)
                    .ok()
                    .and_then(|c| c.specs.into_iter().next());
                (p, spec)
            }
        };
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg("bench-run")
            .arg(&fam)
            .arg(n.to_string())
            .arg("--order")
            .arg(&b.order)
            .arg("--file")
            .arg(&path);
        if b.strategy {
            cmd.arg("--strategy");
        }
        if let Some(d) = &b.core {
            cmd.arg("--core").arg(d);
        }
        let t = run_timed(cmd, timeout)?;
        let mine: Option<serde_json::Value> = match t.status {
            Some(s) if s.success() => serde_json::from_str(t.stdout.trim()).ok(),
            _ => None,
        };
        if let Some(j) = &mine {
            if b.core.is_some() {
                if b.json {
                    say!("{}", t.stdout.trim());
                } else {
                    say!(
                        "{:<10} {:>5} {:>8} {:>12.3} {:>12} {:>10.1} {:>12}",
                        label,
                        n,
                        j["guarantees"],
                        j["core_seconds"].as_f64().unwrap_or(f64::NAN),
                        j["play_seconds"]
                            .as_f64()
                            .map(|s| format!("{s:.3}"))
                            .unwrap_or("-".into()),
                        j["peak_rss_mib"].as_f64().unwrap_or(f64::NAN),
                        match (j["core_size"].as_u64(), j["checks"].as_u64()) {
                            (Some(c), Some(k)) => format!("{c} ({k} checks)"),
                            _ => "realizable".into(),
                        }
                    );
                }
                continue;
            }
        }
        // On a family's ladder, a solver that timed out is not run on the larger members.
        let skip = [0, 1, 2].map(|i| file.is_none() && timed_out.contains(&(fam.clone(), i)));
        let theirs = match &spec {
            Some(spec) if comparing => run_others(&others, spec, &work, &stem, timeout, skip)?,
            _ => [
                OtherResult::NotRun,
                OtherResult::NotRun,
                OtherResult::NotRun,
            ],
        };
        for (i, o) in theirs.iter().enumerate() {
            if matches!(o, OtherResult::Timeout) {
                timed_out.insert((fam.clone(), i));
            }
        }
        let mine_verdict = mine.as_ref().and_then(|j| j["realizable"].as_bool());
        let mine_time = mine
            .as_ref()
            .and_then(|j| j["realizability_seconds"].as_f64());
        let best_other = theirs
            .iter()
            .filter_map(OtherResult::time)
            .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.min(t))));
        let any_other_ran = theirs.iter().any(|o| !matches!(o, OtherResult::NotRun));
        let all_others_out = any_other_ran
            && theirs.iter().all(|o| {
                matches!(
                    o,
                    OtherResult::Timeout | OtherResult::Skipped | OtherResult::NotRun
                )
            });
        let ratio = match (mine_time, best_other) {
            (Some(m), Some(o)) => format!("{:.2}", m / o.max(1e-3)),
            (Some(m), None) if all_others_out => format!("<{:.2}", m / b.timeout as f64),
            _ => "-".into(),
        };
        let disagree = theirs
            .iter()
            .any(|o| matches!((o, mine_verdict), (OtherResult::Verdict(r, _), Some(m)) if *r != m));
        let verdict = match (mine_verdict, &t.status) {
            (Some(true), _) => "realizable",
            (Some(false), _) => "unrealizable",
            (None, None) => "timeout",
            (None, Some(_)) => "failed",
        };
        if b.json {
            let mut j = mine.clone().unwrap_or_else(|| match t.status {
                None => serde_json::json!({"family": fam, "n": n, "timeout_seconds": b.timeout}),
                Some(_) => serde_json::json!({"family": fam, "n": n, "error": t.stderr.trim()}),
            });
            j["slugs"] = theirs[0].json();
            j["gr1c"] = theirs[1].json();
            j["omega"] = theirs[2].json();
            j["ratio_to_best_other"] = best_other
                .zip(mine_time)
                .map(|(o, m)| m / o.max(1e-3))
                .into();
            j["verdicts_agree"] = (!disagree).into();
            say!("{j}");
        } else {
            say!(
                "{:<12} {:>5} {:>5} {:>9} {:>9} {:>8} {:>8} {:>8} {:>7} {:>8} {:>12}",
                label,
                n,
                mine.as_ref()
                    .map_or("-".into(), |j| j["variables"]["bits"].to_string()),
                match (mine_time, &t.status) {
                    (Some(m), _) => format!("{m:.2}"),
                    (None, None) => "timeout".into(),
                    (None, Some(_)) => "failed".into(),
                },
                mine.as_ref()
                    .and_then(|j| j["strategy_seconds"].as_f64())
                    .map_or("-".into(), |s| format!("{s:.3}")),
                theirs[0].cell(),
                theirs[1].cell(),
                theirs[2].cell(),
                ratio,
                mine.as_ref()
                    .and_then(|j| j["peak_rss_mib"].as_f64())
                    .map_or("-".into(), |m| format!("{m:.1}")),
                if disagree {
                    format!("{verdict} (DISAGREE)")
                } else {
                    verdict.to_string()
                }
            );
            if mine.is_none() && t.status.is_some() {
                say!("  uas-spec failed: {}", t.stderr.trim());
            }
            for (name, o) in ["slugs", "gr1c", "omega"].iter().zip(&theirs) {
                if let OtherResult::Failed(e) = o {
                    say!("  {name} failed: {e}");
                }
            }
        }
        let _ = std::io::stdout().flush();
    }
    if std::env::var_os("UAS_SPEC_BENCH_KEEP").is_none() {
        let _ = std::fs::remove_dir_all(&work);
    } else {
        eprintln!("bench files kept in {}", work.display());
    }
    Ok(0)
}
