//! Machines synthesized at start-up from a spec file and bound by name (feature `run`; the
//! command line is `uas-spec run`): no Rust to write for a spec to run on the
//! [`Guard`](crate::guard::Guard).
//!
//! 1. [`load()`] reads a spec file (`.gr1`, `.structuredslugs`, `.spectra`) and checks it;
//! 2. [`SpecRun::setup`] picks one machine, or a monitor and an actuator, synthesizes each
//!    ([`SpecMachine`]: the engine's strategy as a `uas-table` table, evaluated by the same
//!    code as a `gr1!` machine's), binds every input and the chosen outputs:
//!    * an **input** (`env` variable) reads a signal of the catalogue ([`crate::signals`]), by
//!      default the signal of its own name; a bool input a bool signal, an integer input an
//!      integer signal whose range lies inside its own; an enum input may read `mode`, the
//!      flight mode (each variant names an ArduCopter mode, case-insensitive, `_` optional,
//!      and a variant `Other` takes every mode not named, and the time before the first
//!      heartbeat); an actuator's input may read a monitor output (`monitor.OUT`), and does by
//!      default when the file `connect`s it or the monitor has an output of the same name;
//!    * an **output** (`sys` variable) may drive a [`Countermeasure`]; outputs without one are
//!      traced only;
//! 3. the [`SpecRun`] is the runner's [`Machines`]: each tick it reads the inputs, steps the
//!    machines (the monitor first, then the actuator with the monitor's outputs of the same
//!    tick) and turns the outputs into [`Actions`] and verdicts. An input that breaks a
//!    machine's assumptions trips the runner's failsafe, as for a `gr1!` machine.
//!
//! Nothing here panics on a bad spec or binding: each is a [`SetupError`].

use std::fmt;
use std::path::Path;

use serde_json::{Map, Value};
use uas_spec::core::{ClauseKind, Domain, Expr, Owner, Spec};
use uas_spec::load::{self, Format};

use crate::runner::{
    Actions, FailsafeReason, Machines, ModeRequest, Observation, Stepped, Verdict,
};
use crate::signals::{self, Signal, SignalType};
use uas_mavlink::command::{Command, CommandClass};
use uas_mavlink::telemetry::copter_mode;

/// Why a run could not be set up (exit code 2 of `uas-spec run`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SetupError {
    /// Something about one input file or argument.
    Input {
        /// The file (or argument) it is about.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The spec's diagnostics, rendered as `file:line:col: error: ...` with snippets.
    Diagnostics(String),
}

impl SetupError {
    fn input(file: impl Into<String>, message: impl Into<String>) -> SetupError {
        SetupError::Input {
            file: file.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for SetupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetupError::Input { file, message } => write!(f, "{file}: error: {message}"),
            SetupError::Diagnostics(text) => f.write_str(text.trim_end()),
        }
    }
}

impl std::error::Error for SetupError {}

/// A checked spec file: its machines and `connect` items.
#[derive(Clone, Debug)]
pub struct SpecFile {
    /// The file as shown in messages.
    pub file: String,
    /// The machines, in order.
    pub specs: Vec<Spec>,
    /// `connect A.out -> B.in;` items, as (machine, output, machine, input) names.
    pub connections: Vec<(String, String, String, String)>,
    /// The checker's warnings, rendered.
    pub warnings: Vec<String>,
}

/// Reads and checks a spec file; the format from `format` or the extension.
pub fn load(path: &Path, format: Option<Format>) -> Result<SpecFile, SetupError> {
    let shown = path.display().to_string();
    let format = format.or_else(|| Format::from_path(path)).ok_or_else(|| {
        SetupError::input(
            &shown,
            "cannot tell the format from the extension; use `--format gr1`, `slugs` or `spectra`",
        )
    })?;
    let text = std::fs::read_to_string(path)
        .map_err(|e| SetupError::input(&shown, format!("cannot read the file: {e}")))?;
    from_source(&text, format, &shown, Some(path))
}

/// [`load()`] for source text (`path`, if given, for Spectra's `import`).
pub fn from_source(
    text: &str,
    format: Format,
    shown: &str,
    path: Option<&Path>,
) -> Result<SpecFile, SetupError> {
    let name = path.map_or("Spec".to_string(), load::name_from_path);
    let checked = load::check_source_at(text, format, &name, path)
        .map_err(|d| SetupError::Diagnostics(d.render(shown, text)))?;
    let connections = checked
        .connections
        .iter()
        .filter_map(|c| {
            let from = checked.specs.get(c.from)?;
            let to = checked.specs.get(c.to)?;
            Some((
                from.name.clone(),
                from.vars.get(c.from_var)?.name.clone(),
                to.name.clone(),
                to.vars.get(c.to_var)?.name.clone(),
            ))
        })
        .collect();
    Ok(SpecFile {
        file: shown.to_string(),
        warnings: checked
            .warnings
            .iter()
            .map(|w| w.render(shown, text))
            .collect(),
        specs: checked.specs,
        connections,
    })
}

/// A variable of a [`SpecMachine`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MachineVar {
    /// The name.
    pub name: String,
    /// Input (`Env`) or output (`Sys`).
    pub owner: Owner,
    /// Its values.
    pub domain: Domain,
    /// The smallest value (an enum's first variant is 0).
    pub lo: i64,
    /// Generated by the checker (pattern state), not part of the interface.
    pub hidden: bool,
    /// For an enum, its variants.
    pub variants: Vec<String>,
}

/// One machine synthesized at run time: the engine's strategy as a `uas-table` table,
/// stepped like a `gr1!` machine (the same evaluator, the same least-choice strategy), with
/// the assumptions checked before each step.
#[derive(Clone, Debug)]
pub struct SpecMachine {
    name: String,
    vars: Vec<MachineVar>,
    table: uas_spec::emit::TableModel,
    init_checks: Vec<(String, Expr)>,
    safety_checks: Vec<(String, Expr)>,
    // Every variable's value now (valid once started).
    values: Vec<i64>,
    goal: usize,
    started: bool,
}

impl SpecMachine {
    /// Solves `spec` and builds its strategy table (an unrealizable spec is an error).
    pub fn synthesize(spec: &Spec) -> Result<SpecMachine, String> {
        let (game, sol) =
            uas_spec::solve_spec(spec).map_err(|e| format!("`{}`: {e}", spec.name))?;
        if !sol.realizable {
            return Err(format!(
                "`{}` is unrealizable: no controller meets its guarantees (`uas-spec check` names the clauses in conflict)",
                spec.name
            ));
        }
        let sym = uas_spec::strategy::Symbolic::new(&game, &sol, spec.init)
            .map_err(|e| format!("`{}`: {e}", spec.name))?;
        let table = uas_spec::emit::TableModel::build(spec, &sym)
            .map_err(|e| format!("`{}`: the strategy table: {e}", spec.name))?;
        let vars = spec
            .vars
            .iter()
            .map(|v| MachineVar {
                name: v.name.clone(),
                owner: v.owner,
                domain: v.domain.clone(),
                lo: *spec.domain_values(&v.domain).start(),
                hidden: v.hidden,
                variants: match &v.domain {
                    Domain::Enum(e) => spec
                        .enums
                        .get(*e)
                        .map(|t| t.variants.clone())
                        .unwrap_or_default(),
                    _ => Vec::new(),
                },
            })
            .collect::<Vec<_>>();
        let checks = |k: ClauseKind| {
            spec.clauses_of(k)
                .map(|(_, c)| (c.display_name(), c.expr.clone()))
                .collect()
        };
        Ok(SpecMachine {
            name: spec.name.clone(),
            values: vars.iter().map(|v| v.lo).collect(),
            vars,
            table,
            init_checks: checks(ClauseKind::EnvInit),
            safety_checks: checks(ClauseKind::EnvSafety),
            goal: 0,
            started: false,
        })
    }

    /// The machine's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its variables (the engine's order, hidden ones included).
    pub fn vars(&self) -> &[MachineVar] {
        &self.vars
    }

    /// The index of the variable `name` owned by `owner` (not hidden).
    pub fn var(&self, name: &str, owner: Owner) -> Option<usize> {
        self.vars
            .iter()
            .position(|v| v.name == name && v.owner == owner && !v.hidden)
    }

    /// Every variable's value in the current state (`None` before the first step).
    pub fn values(&self) -> Option<&[i64]> {
        self.started.then_some(self.values.as_slice())
    }

    /// One step: `inputs` as (variable index, value); inputs left out take their smallest
    /// value. The first step starts the machine. Inputs that break an assumption leave the
    /// state unchanged and name it.
    pub fn step(&mut self, inputs: &[(usize, i64)]) -> Result<&[i64], FailsafeReason> {
        let mut next = self.values.clone();
        for (v, var) in self.vars.iter().enumerate() {
            if var.owner == Owner::Env {
                next[v] = var.lo;
            }
        }
        for &(v, x) in inputs {
            if let Some(slot) = next.get_mut(v) {
                *slot = x;
            }
        }
        let broken = |assumption: &str, initial: bool| FailsafeReason::Assumption {
            machine: self.name.clone(),
            assumption: assumption.to_string(),
            initial,
        };
        let holds =
            |e: &Expr, cur: &[i64], nxt: &[i64]| e.try_eval(cur, nxt).is_some_and(|x| x != 0);
        if !self.started {
            if let Some((label, _)) = self
                .init_checks
                .iter()
                .find(|(_, e)| !holds(e, &next, &next))
            {
                return Err(broken(label, true));
            }
            let mut codes = self.codes(&next);
            if !self.table.with_table(|t| t.initial(&mut codes)) {
                return Err(broken("<no winning initial output for these inputs>", true));
            }
            self.values = self.decode(&codes);
            self.goal = 0;
            self.started = true;
            return Ok(&self.values);
        }
        if let Some((label, _)) = self
            .safety_checks
            .iter()
            .find(|(_, e)| !holds(e, &self.values, &next))
        {
            return Err(broken(label, false));
        }
        let cur = self.codes(&self.values);
        let mut codes = self.codes(&next);
        let goal = self.goal;
        match self.table.with_table(|t| t.step(&cur, goal, &mut codes)) {
            Some(g) => {
                self.values = self.decode(&codes);
                self.goal = g;
                Ok(&self.values)
            }
            None => Err(broken(
                "<no move: the strategy has none for these inputs>",
                false,
            )),
        }
    }

    fn codes(&self, values: &[i64]) -> Vec<u32> {
        self.vars
            .iter()
            .zip(values)
            .map(|(v, &x)| u32::try_from(x - v.lo).unwrap_or(0))
            .collect()
    }

    fn decode(&self, codes: &[u32]) -> Vec<i64> {
        self.vars
            .iter()
            .zip(codes)
            .map(|(v, &c)| v.lo + i64::from(c))
            .collect()
    }

    /// A value of variable `v` as JSON: a bool, a number, or an enum's variant name.
    pub fn value_json(&self, v: usize, x: i64) -> Value {
        match self.vars.get(v).map(|var| (&var.domain, var)) {
            Some((Domain::Bool, _)) => Value::Bool(x != 0),
            Some((Domain::Enum(_), var)) => usize::try_from(x)
                .ok()
                .and_then(|i| var.variants.get(i))
                .map_or(Value::from(x), |n| Value::String(n.clone())),
            _ => Value::from(x),
        }
    }
}

/// What an output does on the vehicle (`--act OUT=COUNTERMEASURE`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Countermeasure {
    /// `alarm` (bool output): while true, an alarm named after the output is up (reported
    /// once per rising edge: timeline, STATUSTEXT, report).
    Alarm,
    /// `rtl`, `land`, `loiter`, `brake`, `smart_rtl`, ... (bool output, any ArduCopter mode
    /// name): while true, the guard holds that mode and the countermeasure lock is on.
    HoldMode(u32),
    /// `lock` (bool output): while true, the countermeasure lock is on (no mode change but
    /// RTL / LAND, no mission, parameter or arming command reaches the vehicle).
    Lock,
    /// `deny:CLASS` (bool output; CLASS `mode`, `mission`, `param`, `arming`, `navigation` or
    /// `all`): while true, ground-station commands of that class are denied (judged by the
    /// output of the tick after the command, as every verdict). `None`: every class.
    Deny(Option<CommandClass>),
    /// `mode` (enum output): the variant names a mode to hold (case-insensitive, `_`
    /// optional: `Auto`, `Guided`, `Loiter`, `Rtl`, `Land`, `AltHold`, ...), or is `Keep` /
    /// `None` (no request). While a mode is requested, the lock is on. Per variant.
    SelectMode(Vec<Option<u32>>),
}

/// The countermeasures, for `--help` and error messages.
pub const COUNTERMEASURES: &str = "alarm, rtl, land, loiter, brake, smart_rtl (or any ArduCopter mode name), lock, deny:mode, deny:mission, deny:param, deny:arming, deny:navigation, deny:all (bool outputs); mode (an enum output whose variants name modes, or Keep/None)";

/// The ArduCopter mode named `name`: case-insensitive, `_` optional (`AltHold`, `alt_hold`).
pub fn mode_named(name: &str) -> Option<u32> {
    let norm = |s: &str| s.replace('_', "").to_ascii_uppercase();
    let want = norm(name);
    (0..=30u32).find(|&m| {
        let n = copter_mode::name(m);
        !n.starts_with("MODE(") && norm(&n) == want
    })
}

fn class_named(name: &str) -> Option<Option<CommandClass>> {
    Some(Some(match name {
        "mode" => CommandClass::Mode,
        "mission" => CommandClass::Mission,
        "param" | "params" => CommandClass::Param,
        "arming" => CommandClass::Arming,
        "navigation" => CommandClass::Navigation,
        "all" => return Some(None),
        _ => return None,
    }))
}

fn class_name(c: Option<CommandClass>) -> &'static str {
    match c {
        None => "all",
        Some(CommandClass::Mode) => "mode",
        Some(CommandClass::Mission) => "mission",
        Some(CommandClass::Param) => "param",
        Some(CommandClass::Arming) => "arming",
        Some(CommandClass::Navigation) => "navigation",
        Some(CommandClass::Other) => "other",
    }
}

impl fmt::Display for Countermeasure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Countermeasure::Alarm => write!(f, "alarm"),
            Countermeasure::HoldMode(m) => {
                write!(f, "{} + lock", copter_mode::name(*m).to_ascii_lowercase())
            }
            Countermeasure::Lock => write!(f, "lock"),
            Countermeasure::Deny(c) => write!(f, "deny:{}", class_name(*c)),
            Countermeasure::SelectMode(_) => write!(f, "mode"),
        }
    }
}

fn domain_text(d: &Domain) -> String {
    match d {
        Domain::Bool => "bool".into(),
        Domain::Int { lo, hi } => format!("{lo}..={hi}"),
        Domain::Enum(_) => "an enum".into(),
    }
}

impl Countermeasure {
    /// Parses `text` for an output of domain `var` (its variants for an enum).
    pub fn parse(text: &str, var: &MachineVar) -> Result<Countermeasure, String> {
        let t = text.trim();
        let need_bool = |c: Countermeasure| {
            if var.domain == Domain::Bool {
                Ok(c)
            } else {
                Err(format!(
                    "`{t}` takes a bool output; `{}` is {}",
                    var.name,
                    domain_text(&var.domain)
                ))
            }
        };
        if t == "mode" {
            if !matches!(var.domain, Domain::Enum(_)) {
                return Err(format!(
                    "`mode` takes an enum output whose variants name flight modes; `{}` is {}",
                    var.name,
                    domain_text(&var.domain)
                ));
            }
            let mut modes = Vec::new();
            for v in &var.variants {
                if v.eq_ignore_ascii_case("keep") || v.eq_ignore_ascii_case("none") {
                    modes.push(None);
                } else if let Some(m) = mode_named(v) {
                    modes.push(Some(m));
                } else {
                    return Err(format!(
                        "`{}`'s variant `{v}` names no ArduCopter mode (STABILIZE, ALT_HOLD, AUTO, GUIDED, LOITER, RTL, LAND, BRAKE, SMART_RTL, ...; `Keep` or `None` for no request)",
                        var.name
                    ));
                }
            }
            return Ok(Countermeasure::SelectMode(modes));
        }
        if t == "alarm" {
            return need_bool(Countermeasure::Alarm);
        }
        if t == "lock" {
            return need_bool(Countermeasure::Lock);
        }
        if let Some(class) = t.strip_prefix("deny:") {
            return match class_named(class) {
                Some(c) => need_bool(Countermeasure::Deny(c)),
                None => Err(format!(
                    "`deny:{class}`: no such command class (mode, mission, param, arming, navigation, all)"
                )),
            };
        }
        if let Some(m) = mode_named(t) {
            return need_bool(Countermeasure::HoldMode(m));
        }
        Err(format!(
            "no countermeasure named `{t}`; the countermeasures are: {COUNTERMEASURES}"
        ))
    }
}

/// Where an input's value comes from.
#[derive(Clone, Debug)]
pub enum InputSource {
    /// A signal of the catalogue.
    Signal(Signal),
    /// The flight mode, as the variant index of an enum input: per variant its mode (`None`
    /// for `Other`), and the index of `Other`.
    FlightMode {
        /// Per variant, the mode it names (`None`: `Other`).
        modes: Vec<Option<u32>>,
        /// The variant for modes not named.
        other: usize,
    },
    /// An output of the monitor (this tick's value), by variable index.
    Monitor(usize),
}

/// One input and its source.
#[derive(Clone, Debug)]
pub struct InputBinding {
    /// The input variable's index in its machine.
    pub var: usize,
    /// Its name.
    pub name: String,
    /// Where its value comes from.
    pub source: InputSource,
    /// The source as shown (`battery_low`, `mode`, `monitor.alarm`).
    pub shown: String,
}

/// One output and its countermeasure.
#[derive(Clone, Debug)]
pub struct OutputBinding {
    /// The machine (0: the single machine or the monitor, 1: the actuator).
    pub machine: usize,
    /// The output variable's index in its machine.
    pub var: usize,
    /// Its name.
    pub name: String,
    /// What it does.
    pub countermeasure: Countermeasure,
}

/// Which machines of the file to run.
#[derive(Clone, Debug, Default)]
pub struct Selection {
    /// `--machine NAME`: run this machine alone.
    pub machine: Option<String>,
    /// `--monitor NAME`: the monitor of a pair.
    pub monitor: Option<String>,
    /// `--actuator NAME`: the actuator of a pair.
    pub actuator: Option<String>,
}

/// A spec's machines, synthesized and bound: the runner's [`Machines`].
#[derive(Clone, Debug)]
pub struct SpecRun {
    machines: Vec<SpecMachine>,
    inputs: Vec<Vec<InputBinding>>,
    outputs: Vec<OutputBinding>,
    // The values of the last step, per machine.
    last: Vec<Vec<i64>>,
}

fn names_of(specs: &[Spec]) -> String {
    specs
        .iter()
        .map(|s| format!("`{}`", s.name))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Splits `monitor.x` / `actuator.x` / `Name.x` into the qualifier and the name.
fn qualified(s: &str) -> (Option<&str>, &str) {
    match s.split_once('.') {
        Some((q, n)) => (Some(q), n),
        None => (None, s),
    }
}

impl SpecRun {
    /// Picks the machines (`sel`; by default the file's only machine, or its only monitor
    /// and only other machine as a pair), synthesizes them, binds the inputs (`binds`:
    /// `(input, source)`, an input qualified as `monitor.x`, `actuator.x` or `Machine.x` when
    /// both machines have one of that name) and the outputs (`acts`: `(output,
    /// countermeasure)`). `have_zones`: whether a zone map is given (some signals need one).
    pub fn setup(
        file: &SpecFile,
        sel: &Selection,
        binds: &[(String, String)],
        acts: &[(String, String)],
        have_zones: bool,
    ) -> Result<SpecRun, SetupError> {
        let f = &file.file;
        let err = |m: String| SetupError::input(f, m);
        let find = |name: &str| {
            file.specs
                .iter()
                .position(|s| s.name == name)
                .ok_or_else(|| {
                    err(format!(
                        "no machine named `{name}` (the file has {})",
                        names_of(&file.specs)
                    ))
                })
        };
        let chosen: Vec<usize> = match (&sel.machine, &sel.monitor, &sel.actuator) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return Err(err(
                    "`--machine` runs one machine; `--monitor` and `--actuator` a pair: not both"
                        .into(),
                ))
            }
            (Some(m), None, None) => vec![find(m)?],
            (None, Some(m), Some(a)) => {
                let (m, a) = (find(m)?, find(a)?);
                if m == a {
                    return Err(err(
                        "the monitor and the actuator are the same machine".into()
                    ));
                }
                vec![m, a]
            }
            (None, Some(_), None) | (None, None, Some(_)) => {
                return Err(err(
                    "a pair needs both `--monitor NAME` and `--actuator NAME`".into(),
                ))
            }
            (None, None, None) => {
                let monitors: Vec<usize> = (0..file.specs.len())
                    .filter(|&i| file.specs[i].is_monitor)
                    .collect();
                match file.specs.len() {
                    0 => return Err(err("the file declares no machine".into())),
                    1 => vec![0],
                    2 if monitors.len() == 1 => vec![monitors[0], 1 - monitors[0]],
                    _ => {
                        return Err(err(format!(
                            "the file has several machines ({}); run one with `--machine NAME`, or a pair with `--monitor NAME --actuator NAME`",
                            names_of(&file.specs)
                        )))
                    }
                }
            }
        };
        let mut machines = Vec::new();
        for &i in &chosen {
            machines.push(SpecMachine::synthesize(&file.specs[i]).map_err(err)?);
        }
        let pair = machines.len() == 2;
        let role = |k: usize| if k == 0 { "monitor" } else { "actuator" };
        let matches_q = |q: Option<&str>, k: usize| {
            q.is_none_or(|q| (pair && q == role(k)) || q == machines[k].name)
        };
        // Every --bind names an input of some machine.
        for (var, src) in binds {
            let (q, n) = qualified(var);
            if let Some(q) = q {
                if !(0..machines.len()).any(|k| (pair && q == role(k)) || q == machines[k].name) {
                    return Err(err(format!(
                        "--bind {var}={src}: no machine `{q}` (the machines run: {})",
                        machines
                            .iter()
                            .enumerate()
                            .map(|(k, m)| if pair {
                                format!("`{}` (`{}`)", m.name, role(k))
                            } else {
                                format!("`{}`", m.name)
                            })
                            .collect::<Vec<_>>()
                            .join(", ")
                    )));
                }
            }
            let found = (0..machines.len())
                .any(|k| matches_q(q, k) && machines[k].var(n, Owner::Env).is_some());
            if !found {
                let inputs: Vec<String> = machines
                    .iter()
                    .flat_map(|m| {
                        m.vars
                            .iter()
                            .filter(|v| v.owner == Owner::Env && !v.hidden)
                            .map(|v| format!("`{}`", v.name))
                    })
                    .collect();
                return Err(err(format!(
                    "--bind {var}={src}: no input `{n}` (the inputs: {})",
                    if inputs.is_empty() {
                        "none".to_string()
                    } else {
                        inputs.join(", ")
                    }
                )));
            }
        }
        let mut inputs = Vec::new();
        for k in 0..machines.len() {
            let m = &machines[k];
            let mut list = Vec::new();
            for (v, var) in m.vars.iter().enumerate() {
                if var.owner != Owner::Env || var.hidden {
                    continue;
                }
                let given: Vec<&String> = binds
                    .iter()
                    .filter(|(b, _)| {
                        let (q, n) = qualified(b);
                        n == var.name && matches_q(q, k)
                    })
                    .map(|(_, s)| s)
                    .collect();
                if given.len() > 1 && given.iter().any(|s| *s != given[0]) {
                    return Err(err(format!(
                        "`{}` of `{}` is bound twice (to `{}` and `{}`)",
                        var.name, m.name, given[0], given[1]
                    )));
                }
                let connected = file.connections.iter().find(|(fm, _, tm, tv)| {
                    pair && k == 1 && fm == &machines[0].name && tm == &m.name && tv == &var.name
                });
                let (source_name, how) = match (given.first(), connected) {
                    (Some(s), _) => (s.to_string(), format!("--bind {}={s}", var.name)),
                    (None, Some((_, out, _, _))) => (
                        format!("monitor.{out}"),
                        format!(
                            "the input `{}` (connected to `{}.{out}`)",
                            var.name, machines[0].name
                        ),
                    ),
                    (None, None)
                        if pair && k == 1 && machines[0].var(&var.name, Owner::Sys).is_some() =>
                    {
                        (
                            format!("monitor.{}", var.name),
                            format!(
                                "the input `{}` (the monitor's output of that name)",
                                var.name
                            ),
                        )
                    }
                    (None, None) => (
                        var.name.clone(),
                        format!("the input `{}` of `{}`", var.name, m.name),
                    ),
                };
                let source = bind_input(
                    var,
                    &source_name,
                    given.is_empty(),
                    &how,
                    if pair && k == 1 {
                        Some(&machines[0])
                    } else {
                        None
                    },
                    have_zones,
                )
                .map_err(err)?;
                list.push(InputBinding {
                    var: v,
                    name: var.name.clone(),
                    source,
                    shown: source_name,
                });
            }
            inputs.push(list);
        }
        let mut outputs: Vec<OutputBinding> = Vec::new();
        for (out, cm) in acts {
            let (q, n) = qualified(out);
            let hits: Vec<(usize, usize)> = (0..machines.len())
                .filter(|&k| matches_q(q, k))
                .filter_map(|k| machines[k].var(n, Owner::Sys).map(|v| (k, v)))
                .collect();
            let (k, v) = match hits[..] {
                [hit] => hit,
                [] => {
                    let outs: Vec<String> = machines
                        .iter()
                        .flat_map(|m| {
                            m.vars
                                .iter()
                                .filter(|v| v.owner == Owner::Sys && !v.hidden)
                                .map(|v| format!("`{}`", v.name))
                        })
                        .collect();
                    return Err(err(format!(
                        "--act {out}={cm}: no output `{n}` (the outputs: {})",
                        outs.join(", ")
                    )));
                }
                _ => {
                    return Err(err(format!(
                        "--act {out}={cm}: both machines have an output `{n}`; write `monitor.{n}` or `actuator.{n}`"
                    )))
                }
            };
            if outputs.iter().any(|o| o.machine == k && o.var == v) {
                return Err(err(format!(
                    "--act {out}={cm}: `{n}` has a countermeasure already"
                )));
            }
            let var = &machines[k].vars[v];
            let countermeasure = Countermeasure::parse(cm, var)
                .map_err(|m| err(format!("--act {out}={cm}: {m}")))?;
            outputs.push(OutputBinding {
                machine: k,
                var: v,
                name: var.name.clone(),
                countermeasure,
            });
        }
        Ok(SpecRun {
            last: machines.iter().map(|m| m.values.clone()).collect(),
            machines,
            inputs,
            outputs,
        })
    }

    /// The machines (one, or the monitor and the actuator).
    pub fn machines(&self) -> &[SpecMachine] {
        &self.machines
    }

    /// The inputs' sources, per machine.
    pub fn inputs(&self) -> &[Vec<InputBinding>] {
        &self.inputs
    }

    /// The outputs with a countermeasure.
    pub fn outputs(&self) -> &[OutputBinding] {
        &self.outputs
    }

    /// The bindings as JSON: per machine (`role`: `machine`, `monitor` or `actuator`), each
    /// input with its source and each output with its countermeasure (`null`: traced only).
    pub fn bindings_json(&self) -> Value {
        let pair = self.machines.len() == 2;
        let list: Vec<Value> = self
            .machines
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let inputs: Map<String, Value> = self.inputs[k]
                    .iter()
                    .map(|b| (b.name.clone(), Value::String(b.shown.clone())))
                    .collect();
                let outputs: Map<String, Value> = m
                    .vars
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.owner == Owner::Sys && !v.hidden)
                    .map(|(v, var)| {
                        let cm = self
                            .outputs
                            .iter()
                            .find(|b| b.machine == k && b.var == v)
                            .map_or(Value::Null, |b| Value::String(b.countermeasure.to_string()));
                        (var.name.clone(), cm)
                    })
                    .collect();
                serde_json::json!({
                    "machine": m.name,
                    "role": if !pair { "machine" } else if k == 0 { "monitor" } else { "actuator" },
                    "inputs": inputs,
                    "outputs": outputs,
                })
            })
            .collect();
        Value::Array(list)
    }

    /// The bindings as text: one line per input and per output.
    pub fn describe(&self) -> String {
        let mut o = String::new();
        let pair = self.machines.len() == 2;
        for (k, m) in self.machines.iter().enumerate() {
            o += &format!(
                "{} `{}`\n",
                if !pair {
                    "machine"
                } else if k == 0 {
                    "monitor"
                } else {
                    "actuator"
                },
                m.name
            );
            for b in &self.inputs[k] {
                o += &format!("  {:<20} <- {}\n", b.name, b.shown);
            }
            for (v, var) in m.vars.iter().enumerate() {
                if var.owner != Owner::Sys || var.hidden {
                    continue;
                }
                match self.outputs.iter().find(|b| b.machine == k && b.var == v) {
                    Some(b) => o += &format!("  {:<20} -> {}\n", var.name, b.countermeasure),
                    None => o += &format!("  {:<20} -> (traced)\n", var.name),
                }
            }
        }
        o
    }
}

/// The source of one input: a signal, `mode`, or a monitor output.
fn bind_input(
    var: &MachineVar,
    source: &str,
    by_default: bool,
    how: &str,
    monitor: Option<&SpecMachine>,
    have_zones: bool,
) -> Result<InputSource, String> {
    if let Some(out) = source.strip_prefix("monitor.") {
        let Some(m) = monitor else {
            return Err(format!(
                "{how}: `monitor.{out}` names a monitor output; only an actuator's inputs read the monitor (`--monitor NAME --actuator NAME`)"
            ));
        };
        let Some(v) = m.var(out, Owner::Sys) else {
            return Err(format!(
                "{how}: the monitor `{}` has no output `{out}`",
                m.name
            ));
        };
        let o = &m.vars[v];
        let fits = match (&o.domain, &var.domain) {
            (Domain::Bool, Domain::Bool) => true,
            (Domain::Int { lo, hi }, Domain::Int { lo: l2, hi: h2 }) => l2 <= lo && hi <= h2,
            (Domain::Enum(_), Domain::Enum(_)) => o.variants == var.variants,
            _ => false,
        };
        if !fits {
            return Err(format!(
                "{how}: type mismatch: `{}` is {}, the monitor's `{out}` is {}",
                var.name,
                domain_text(&var.domain),
                domain_text(&o.domain)
            ));
        }
        return Ok(InputSource::Monitor(v));
    }
    if source == "mode" {
        if !matches!(var.domain, Domain::Enum(_)) {
            return Err(format!(
                "{how}: `mode` is the flight mode, for an enum input whose variants name modes; `{}` is {}",
                var.name,
                domain_text(&var.domain)
            ));
        }
        let mut modes = Vec::new();
        let mut other = None;
        for (i, v) in var.variants.iter().enumerate() {
            if v.eq_ignore_ascii_case("other") {
                other = Some(i);
                modes.push(None);
            } else if let Some(m) = mode_named(v) {
                modes.push(Some(m));
            } else {
                return Err(format!(
                    "{how}: `{}`'s variant `{v}` names no ArduCopter mode (STABILIZE, ALT_HOLD, AUTO, GUIDED, LOITER, RTL, LAND, BRAKE, SMART_RTL, ...; `Other` for the rest)",
                    var.name
                ));
            }
        }
        let Some(other) = other else {
            return Err(format!(
                "{how}: `{}` needs a variant `Other` for the modes it does not name (and for the time before the first heartbeat)",
                var.name
            ));
        };
        return Ok(InputSource::FlightMode { modes, other });
    }
    let Some(signal) = signals::find(source) else {
        let fix = if by_default {
            format!("; bind it with `--bind {}=SIGNAL`", var.name)
        } else {
            String::new()
        };
        return Err(format!(
            "{how}: no signal named `{source}`{fix}; the signals are: {}, and `mode` for an enum input (`uas-spec replay --signals` describes them)",
            signals::names().join(", ")
        ));
    };
    match (&var.domain, signal.ty) {
        (Domain::Bool, SignalType::Bool) => {}
        (Domain::Int { lo, hi }, SignalType::Int { lo: slo, hi: shi }) => {
            if !(*lo <= slo && shi <= *hi) {
                return Err(format!(
                    "{how}: the signal `{source}` ranges over {slo}..={shi}, wider than `{}: {lo}..={hi}`",
                    var.name
                ));
            }
        }
        (Domain::Enum(_), _) => {
            return Err(format!(
                "{how}: `{}` is an enum; an enum input reads `mode` (the flight mode) or a monitor output",
                var.name
            ))
        }
        (d, t) => {
            return Err(format!(
                "{how}: type mismatch: `{}` is {}, the signal `{source}` is {t}",
                var.name,
                domain_text(d)
            ))
        }
    }
    if signal.needs_zones && !have_zones {
        return Err(format!(
            "{how}: the signal `{source}` needs the zone map: give `--zones FILE` (a TOML file with [home] and [[zones]])"
        ));
    }
    Ok(InputSource::Signal(signal))
}

impl Machines for SpecRun {
    fn names(&self) -> Vec<String> {
        self.machines.iter().map(|m| m.name.clone()).collect()
    }

    fn step(&mut self, obs: &Observation<'_>) -> Result<Stepped, FailsafeReason> {
        let mut record = Map::new();
        let pair = self.machines.len() == 2;
        for k in 0..self.machines.len() {
            let values: Vec<(usize, i64)> = self.inputs[k]
                .iter()
                .map(|b| {
                    let x = match &b.source {
                        InputSource::Signal(s) => s.eval(obs),
                        InputSource::FlightMode { modes, other } => {
                            obs.telemetry
                                .mode
                                .and_then(|m| modes.iter().position(|x| *x == Some(m)))
                                .unwrap_or(*other) as i64
                        }
                        InputSource::Monitor(v) => self.last[0].get(*v).copied().unwrap_or(0),
                    };
                    (b.var, x)
                })
                .collect();
            let m = &mut self.machines[k];
            let now = m.step(&values)?.to_vec();
            let mut vars = Map::new();
            for (v, var) in m.vars.iter().enumerate() {
                if !var.hidden {
                    vars.insert(var.name.clone(), m.value_json(v, now[v]));
                }
            }
            if pair {
                record.insert(m.name.clone(), Value::Object(vars));
            } else {
                record = vars;
            }
            self.last[k] = now;
        }
        let mut actions = Actions::default();
        for o in &self.outputs {
            let x = self.last[o.machine].get(o.var).copied().unwrap_or(0);
            match &o.countermeasure {
                Countermeasure::Alarm if x != 0 => actions.alarms.push(o.name.clone()),
                Countermeasure::HoldMode(m) if x != 0 => {
                    actions.lock = true;
                    if actions.mode.is_none() {
                        actions.mode = Some(ModeRequest {
                            mode: *m,
                            reason: format!("`{}`", o.name),
                        });
                    }
                }
                Countermeasure::Lock if x != 0 => actions.lock = true,
                Countermeasure::SelectMode(modes) => {
                    if let Some(Some(m)) = usize::try_from(x).ok().and_then(|i| modes.get(i)) {
                        actions.lock = true;
                        if actions.mode.is_none() {
                            actions.mode = Some(ModeRequest {
                                mode: *m,
                                reason: format!("`{}` = {}", o.name, copter_mode::name(*m)),
                            });
                        }
                    }
                }
                _ => {}
            }
        }
        Ok(Stepped {
            actions,
            record: Value::Object(record),
        })
    }

    fn verdict(&mut self, command: &Command) -> Verdict {
        let class = command.class();
        for o in &self.outputs {
            if let Countermeasure::Deny(c) = o.countermeasure {
                let up = self.last[o.machine].get(o.var).is_some_and(|&x| x != 0);
                if up && c.is_none_or(|c| c == class) && class != CommandClass::Other {
                    return Verdict::Drop(format!(
                        "`{}` denies {} commands",
                        o.name,
                        class_name(c)
                    ));
                }
            }
        }
        Verdict::Forward
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(src: &str) -> SpecFile {
        from_source(src, Format::Gr1, "t.gr1", None).unwrap()
    }

    fn s(a: &str, b: &str) -> (String, String) {
        (a.to_string(), b.to_string())
    }

    #[test]
    fn the_synthesized_machine_steps_like_the_engine_replay() {
        let src = "machine M { env { a: bool, n: 0..=3 } sys { b: bool, c: 0..=3 }
            assume { calm: always n < 3 -> next(n) <= n + 1; }
            guarantee { init !b; always next(b) <-> next(a) | b; always next(c) == next(n); } }";
        let f = file(src);
        let spec = &f.specs[0];
        let mut m = SpecMachine::synthesize(spec).unwrap();
        let (a, n) = (
            m.var("a", Owner::Env).unwrap(),
            m.var("n", Owner::Env).unwrap(),
        );
        let steps = [(0, 0), (0, 1), (1, 2), (0, 2), (0, 3)];
        let mut ours = Vec::new();
        for &(x, k) in &steps {
            ours.push(m.step(&[(a, x), (n, k)]).unwrap().to_vec());
        }
        let input: Vec<Vec<(&str, i64)>> = steps
            .iter()
            .map(|&(x, k)| vec![("a", x), ("n", k)])
            .collect();
        let engine = uas_spec::replay::Replay::new(spec)
            .unwrap()
            .run(&input)
            .unwrap();
        assert_eq!(ours, engine.states);
        // From n = 3 anything goes; from 0, a jump to 2 breaks `calm` and leaves the state.
        let mut m = SpecMachine::synthesize(spec).unwrap();
        m.step(&[(n, 0)]).unwrap();
        let before = m.values().unwrap().to_vec();
        let e = m.step(&[(n, 2)]).unwrap_err();
        assert_eq!(
            e,
            FailsafeReason::Assumption {
                machine: "M".into(),
                assumption: "calm".into(),
                initial: false
            }
        );
        assert_eq!(m.values().unwrap(), &before[..]);
    }

    #[test]
    fn bindings_are_checked_against_the_catalogue() {
        let src = "machine M { env { low: bool, pct: 0..=100, mode: Mode } sys { go: bool, m: Fm, k: 0..=2 }
            enum Mode { Auto, Rtl, Other } enum Fm { Keep, Rtl, Land }
            guarantee { always next(go) <-> next(low); } }";
        let f = file(src);
        let sel = Selection::default();
        let ok = SpecRun::setup(
            &f,
            &sel,
            &[s("low", "battery_low"), s("pct", "battery_pct")],
            &[s("go", "rtl"), s("m", "mode"), s("go", "alarm")],
            false,
        );
        assert!(ok
            .unwrap_err()
            .to_string()
            .contains("has a countermeasure already"));
        let run = SpecRun::setup(
            &f,
            &sel,
            &[s("low", "battery_low"), s("pct", "battery_pct")],
            &[s("go", "rtl"), s("m", "mode")],
            false,
        )
        .unwrap();
        assert!(
            run.describe()
                .contains("go                   -> rtl + lock"),
            "{}",
            run.describe()
        );
        let e = |binds: &[(String, String)], acts: &[(String, String)]| {
            SpecRun::setup(&f, &sel, binds, acts, false)
                .unwrap_err()
                .to_string()
        };
        let good = [s("low", "battery_low"), s("pct", "battery_pct")];
        assert!(
            e(&[s("low", "nope"), s("pct", "battery_pct")], &[]).contains("no signal named `nope`")
        );
        assert!(
            e(&[s("low", "battery_pct"), s("pct", "battery_pct")], &[]).contains("type mismatch")
        );
        assert!(
            e(&[s("low", "battery_low")], &[]).contains("the input `pct`"),
            "unbound"
        );
        assert!(e(&[s("x", "armed")], &[]).contains("no input `x`"));
        assert!(e(&good, &[s("go", "explode")]).contains("no countermeasure named `explode`"));
        assert!(e(&good, &[s("k", "rtl")]).contains("takes a bool output"));
        assert!(e(&good, &[s("go", "deny:everything")]).contains("no such command class"));
        assert!(e(&good, &[s("zz", "rtl")]).contains("no output `zz`"));
        assert_eq!(mode_named("AltHold"), Some(copter_mode::ALT_HOLD));
        assert_eq!(mode_named("smart_rtl"), Some(copter_mode::SMART_RTL));
        assert_eq!(mode_named("Nowhere"), None);
    }
}

#[cfg(test)]
mod pair_tests {
    use super::*;
    use crate::zones::ZoneMap;
    use uas_mavlink::geo::LocalFrame;
    use uas_mavlink::telemetry::{Battery, Telemetry};

    fn step(run: &mut SpecRun, pct: u8, commands: &[Command]) -> Result<Stepped, FailsafeReason> {
        let mut t = Telemetry::new(1);
        t.battery = Some(Battery {
            voltage_v: 12.0,
            current_a: None,
            remaining_pct: Some(pct),
        });
        let z = ZoneMap {
            home: LocalFrame { lat: 0.0, lon: 0.0 },
            zones: vec![],
        };
        let obs = Observation {
            tick: 0,
            elapsed: Default::default(),
            telemetry: &t,
            zones: &z,
            commands,
            events: &[],
            in_path: true,
            drops: Default::default(),
            route: None,
            now: None,
        };
        run.step(&obs)
    }

    #[test]
    fn a_pair_wires_the_monitor_into_the_actuator_by_connect_and_denies_by_output() {
        let src = "monitor Watch { env { low: bool } sys { alarm: bool }
                 guarantee { init !alarm; always next(alarm) <-> next(low); } }
             machine Act { env { attack: bool } sys { home: bool, no_mission: bool }
                 guarantee { init !home & !no_mission; always next(home) <-> home | next(attack);
                             always next(no_mission) <-> next(attack); } }
             connect Watch.alarm -> Act.attack;";
        let f = from_source(src, Format::Gr1, "p.gr1", None).unwrap();
        let acts = [
            ("home".to_string(), "land".to_string()),
            ("alarm".to_string(), "alarm".to_string()),
            ("no_mission".to_string(), "deny:mission".to_string()),
        ];
        let binds = [("low".to_string(), "battery_low".to_string())];
        let mut run = SpecRun::setup(&f, &Selection::default(), &binds, &acts, false).unwrap();
        assert_eq!(run.names(), ["Watch", "Act"]);
        assert!(
            run.describe()
                .contains("attack               <- monitor.alarm"),
            "{}",
            run.describe()
        );
        let s = step(&mut run, 90, &[]).unwrap();
        assert_eq!(s.actions, Actions::default());
        assert_eq!(s.record["Act"]["home"], false);
        assert_eq!(run.verdict(&Command::MissionClear), Verdict::Forward);
        // The battery runs low: the alarm, the actuator's answer in the same tick.
        let s = step(&mut run, 10, &[]).unwrap();
        assert_eq!(s.actions.alarms, ["alarm"]);
        assert_eq!(
            s.actions.mode.as_ref().map(|m| m.mode),
            Some(copter_mode::LAND)
        );
        assert!(s.actions.lock);
        assert!(
            matches!(run.verdict(&Command::MissionClear), Verdict::Drop(w) if w.contains("no_mission"))
        );
        assert_eq!(
            run.verdict(&Command::SetMode(copter_mode::AUTO)),
            Verdict::Forward
        );
        // The battery recovers: the alarm and the denial end, the landing stays.
        let s = step(&mut run, 90, &[]).unwrap();
        assert!(s.actions.alarms.is_empty() && s.actions.lock);
        assert_eq!(run.verdict(&Command::MissionClear), Verdict::Forward);
        // --monitor / --actuator pick the same pair; the same name picks the same wire.
        let sel = Selection {
            machine: None,
            monitor: Some("Watch".into()),
            actuator: Some("Act".into()),
        };
        let run = SpecRun::setup(&f, &sel, &binds, &[], false).unwrap();
        assert_eq!(run.inputs()[1][0].shown, "monitor.alarm");
        let e = SpecRun::setup(
            &f,
            &Selection {
                monitor: Some("Watch".into()),
                ..Selection::default()
            },
            &binds,
            &[],
            false,
        )
        .unwrap_err();
        assert!(e.to_string().contains("needs both"), "{e}");
    }
}
