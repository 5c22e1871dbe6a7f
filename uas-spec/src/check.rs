//! Name resolution, type checking and desugaring: [`ast::File`] in, [`core::Spec`]s out.
//!
//! Every problem is collected with its span and reported together. Desugaring happens here
//! too because it needs the resolved names: `define`s are expanded at their use, `for`
//! clauses are instantiated, `match`, `in` and `topology` become plain expressions, a
//! `next` inside `infinitely_often` becomes a generated aux variable, and each past or
//! bounded operator (`prev`, `once`, .., `pending_for`) becomes a generated memory variable
//! with an initial and a step guarantee (see `PastOp`).
//!
//! The type rules: `next` in an assumption may only name env variables; an assumption's
//! `init` may only name env variables; no `init` may use `next`; `next` does not nest;
//! comparisons need operands of one type; `<`, `<=`, `>`, `>=`, `+`, `-` need integers; the
//! arguments of past and bounded operators are booleans without `next`, their sample count a
//! constant in `1..=65536`.

use crate::ast::{self, ClauseBody, Ident, MachineItem, TypeExpr, VarKind};
use crate::core::{self, ClauseKind, CmpOp, Domain, EnumType, Expr, InitSemantics, Owner, Spec};
use crate::diag::{Diagnostic, Diagnostics, Span};
use std::collections::{HashMap, HashSet};

mod arrays;
mod checker;
mod connect;
mod consts;
mod lower_past;
mod resolve;
mod types;

use checker::{
    is_constant, ty_of_domain, Arr, Binding, Checker, Ctx, Define, Param, Scope, Ty, CLAUSE_NODES,
};
use connect::check_connections;
pub use connect::Connection;
use consts::{eval_const_decl, ConstVal};
use lower_past::PastOp;

/// The result of checking a file: one spec per machine, plus warnings.
#[derive(Clone, Debug)]
pub struct Checked {
    /// The machines, in order.
    pub specs: Vec<Spec>,
    /// The checked `connect` items.
    pub connections: Vec<Connection>,
    /// Warnings (the input was accepted).
    pub warnings: Vec<Diagnostic>,
}

/// Checks a whole file (after expanding its pattern instances).
pub fn check_file(file: &ast::File) -> Result<Checked, Diagnostics> {
    let original = file;
    let expanded;
    let mut pattern_errors = Vec::new();
    let file = if file.machines.iter().any(|m| {
        m.items.iter().any(|it| {
            matches!(it, MachineItem::Assume(cs) | MachineItem::Guarantee(cs)
                if cs.iter().any(clause_uses_pattern))
        })
    }) {
        let mut f = file.clone();
        pattern_errors = crate::pattern::expand(&mut f);
        expanded = f;
        &expanded
    } else {
        file
    };
    let mut diags = pattern_errors;
    let mut globals: HashMap<String, (ConstVal, Span)> = HashMap::new();
    for c in &file.consts {
        let v = eval_const_decl(c, &globals, &mut diags);
        if let Some((_, prev)) = globals.get(&c.name.name) {
            diags.push(
                Diagnostic::error(
                    c.name.span,
                    format!("constant `{}` is defined twice", c.name.name),
                )
                .with_note("first defined here", Some(*prev)),
            );
        } else if let Some(v) = v {
            globals.insert(c.name.name.clone(), (v, c.name.span));
        }
    }
    let mut specs = Vec::new();
    let mut names: HashMap<String, Span> = HashMap::new();
    for (mi, m) in file.machines.iter().enumerate() {
        if let Some(prev) = names.insert(m.name.name.clone(), m.name.span) {
            diags.push(
                Diagnostic::error(
                    m.name.span,
                    format!("machine `{}` is defined twice", m.name.name),
                )
                .with_note("first defined here", Some(prev)),
            );
        }
        if let Some(mut s) = check_machine(m, &globals, &mut diags) {
            // The machine as written, for printing (`print::to_gr1`).
            let checked_size = (s.vars.len(), s.clauses.len());
            s.source = original.machines.get(mi).map(|m| {
                std::rc::Rc::new(core::Source {
                    consts: original.consts.clone(),
                    patterns: original.patterns.clone(),
                    machine: m.clone(),
                    checked_size,
                })
            });
            specs.push(s);
        }
    }
    let connections = check_connections(file, &specs, &mut diags);
    if diags.iter().any(|d| d.is_error()) {
        // Errors first, then warnings, each in source order.
        diags.sort_by_key(|d| (!d.is_error(), d.span.line, d.span.col));
        Err(Diagnostics(diags))
    } else {
        Ok(Checked {
            specs,
            connections,
            warnings: diags,
        })
    }
}

/// `500ms`, `2s`, `1min`, `1.5s` in milliseconds.
fn parse_duration_ms(s: &str) -> Option<u64> {
    let s = s.trim();
    let (num, scale) = if let Some(n) = s.strip_suffix("ms") {
        (n, 1.0)
    } else if let Some(n) = s.strip_suffix("min") {
        (n, 60_000.0)
    } else if let Some(n) = s.strip_suffix('s') {
        (n, 1000.0)
    } else {
        return None;
    };
    let v: f64 = num.trim().parse().ok()?;
    if !v.is_finite() || v < 0.0 || v * scale > 1e15 {
        return None;
    }
    Some((v * scale).round() as u64)
}

fn clause_uses_pattern(c: &ast::Clause) -> bool {
    match &c.body {
        ClauseBody::Use { .. } => true,
        ClauseBody::For { body, .. } => body.iter().any(clause_uses_pattern),
        _ => false,
    }
}

/// Parses and checks `.gr1` text.
pub fn check_str(text: &str) -> Result<Checked, Diagnostics> {
    check_file(&crate::parse::parse_str(text)?)
}

/// The context and kind of an `init` clause in `assume` (or `guarantee`).
fn init_kind(assume: bool) -> (Ctx, ClauseKind) {
    if assume {
        (Ctx::EnvInit, ClauseKind::EnvInit)
    } else {
        (Ctx::SysInit, ClauseKind::SysInit)
    }
}

/// The context and kind of an `always` clause in `assume` (or `guarantee`).
fn safety_kind(assume: bool) -> (Ctx, ClauseKind) {
    if assume {
        (Ctx::EnvSafety, ClauseKind::EnvSafety)
    } else {
        (Ctx::SysSafety, ClauseKind::SysSafety)
    }
}

fn check_machine(
    m: &ast::Machine,
    globals: &HashMap<String, (ConstVal, Span)>,
    diags: &mut Vec<Diagnostic>,
) -> Option<Spec> {
    let n_errors = diags.iter().filter(|d| d.is_error()).count();
    let mut init = InitSemantics::default();
    let mut node_limit = None;
    let mut attrs = core::MachineAttrs::default();
    let mut spectra_assumptions = false;
    for a in &m.attrs {
        let val = a.value.as_ref();
        match (a.key.name.as_str(), val) {
            ("init", Some(ast::AttrValue::Str(s, sp))) => match InitSemantics::from_name(s) {
                Some(i) => init = i,
                None => diags.push(Diagnostic::error(
                    *sp,
                    format!("unknown initial semantics `{s}`; expected `forall_exists`, `exists_forall` or `all`"),
                )),
            },
            ("node_limit", Some(ast::AttrValue::Int(n, sp))) => {
                if *n <= 0 {
                    diags.push(Diagnostic::error(*sp, "`node_limit` must be positive"));
                } else {
                    node_limit = Some(*n as usize);
                }
            }
            ("expect", Some(ast::AttrValue::Str(s, sp))) => {
                attrs.expect_realizable = Some(s == "realizable");
                if s != "realizable" && s != "unrealizable" {
                    diags.push(Diagnostic::error(
                        *sp,
                        "expected `\"realizable\"` or `\"unrealizable\"`",
                    ));
                }
            }
            ("export", Some(ast::AttrValue::Str(s, sp))) => {
                attrs.export.push(s.clone());
                if s != "slugs" && s != "gr1" {
                    diags.push(Diagnostic::error(*sp, "expected `\"slugs\"` or `\"gr1\"`"));
                }
            }
            ("strategy", Some(ast::AttrValue::Str(s, sp))) => {
                attrs.strategy = Some(s.clone());
                if s != "explicit" && s != "symbolic" {
                    diags.push(Diagnostic::error(
                        *sp,
                        "expected `\"explicit\"` or `\"symbolic\"`",
                    ));
                }
            }
            ("time_limit", Some(ast::AttrValue::Int(n, sp))) => {
                if *n <= 0 {
                    diags.push(Diagnostic::error(*sp, "`time_limit` must be positive"));
                } else {
                    attrs.time_limit_ms = Some((*n as u64).saturating_mul(1000));
                }
            }
            ("time_limit", Some(ast::AttrValue::Str(s, sp))) => match parse_duration_ms(s) {
                Some(ms) if ms > 0 => attrs.time_limit_ms = Some(ms),
                _ => diags.push(Diagnostic::error(
                    *sp,
                    format!("cannot read `{s}` as a time limit; write seconds (`30`) or `\"500ms\"`, `\"2s\"`, `\"1min\"`"),
                )),
            },
            ("assumptions", Some(ast::AttrValue::Str(s, sp))) => {
                if s == "spectra" {
                    spectra_assumptions = true;
                } else {
                    diags.push(Diagnostic::error(*sp, "expected `\"spectra\"`"));
                }
            }
            ("allow", Some(ast::AttrValue::Str(s, sp))) => {
                attrs.allow.push(s.clone());
                if !crate::explain::degenerate::ALLOWABLE.contains(&s.as_str()) {
                    diags.push(Diagnostic::error(
                        *sp,
                        format!(
                            "cannot allow `{s}`; expected one of {}",
                            crate::explain::degenerate::ALLOWABLE.map(|k| format!("`\"{k}\"`")).join(", ")
                        ),
                    ));
                }
            }
            (
                "init" | "node_limit" | "expect" | "export" | "strategy" | "time_limit"
                | "assumptions" | "allow",
                _,
            ) => {
                diags.push(Diagnostic::error(
                    a.key.span,
                    format!("`{}` needs a value of the right kind", a.key.name),
                ));
            }
            (other, _) => diags.push(Diagnostic::error(
                a.key.span,
                format!("unknown `gr1` attribute `{other}`; expected `init`, `node_limit`, `time_limit`, `expect`, `export`, `strategy`, `assumptions` or `allow`"),
            )),
        }
    }

    let mut ck = Checker {
        diags,
        consts: globals.clone(),
        enums: Vec::new(),
        enum_index: HashMap::new(),
        enum_spans: Vec::new(),
        vars: Vec::new(),
        var_index: HashMap::new(),
        defines: HashMap::new(),
        expanding: Vec::new(),
        used: HashSet::new(),
        used_defines: HashSet::new(),
        clauses: Vec::new(),
        ctx: Ctx::Free,
        next_aux: 0,
        memory: HashMap::new(),
        op_cache: HashMap::new(),
        next_op: 0,
        placeholders: false,
        depth: 0,
        nodes: 0,
        arrays: HashMap::new(),
        array_list: Vec::new(),
        unrolling: 0,
        enum_hint: None,
        spectra_assumptions,
        direct_next: false,
    };
    let mut taken: HashMap<String, Span> = HashMap::new();
    let mut claim = |ck: &mut Checker, id: &Ident, what: &str| -> bool {
        if let Some(prev) = taken.get(&id.name) {
            ck.diags.push(
                Diagnostic::error(id.span, format!("the name `{}` is defined twice", id.name))
                    .with_note(
                        format!("first defined here; this one is {what}"),
                        Some(*prev),
                    ),
            );
            false
        } else if ["next", "ite", "min", "max", "true", "false"].contains(&id.name.as_str())
            || PastOp::from_name(&id.name).is_some()
        {
            ck.diags.push(Diagnostic::error(
                id.span,
                format!("`{}` is a built-in name and cannot be redefined", id.name),
            ));
            false
        } else {
            taken.insert(id.name.clone(), id.span);
            true
        }
    };

    // Pass 1: enums and constants.
    for item in &m.items {
        match item {
            MachineItem::Enum(e) => {
                if !claim(&mut ck, &e.name, "an enum") {
                    continue;
                }
                if e.variants.is_empty() {
                    ck.diags.push(Diagnostic::error(
                        e.span,
                        format!("enum `{}` has no variants", e.name.name),
                    ));
                    continue;
                }
                let mut seen: HashMap<&str, Span> = HashMap::new();
                for v in &e.variants {
                    if let Some(prev) = seen.insert(&v.name, v.span) {
                        ck.diags.push(
                            Diagnostic::error(
                                v.span,
                                format!("variant `{}` is listed twice", v.name),
                            )
                            .with_note("first listed here", Some(prev)),
                        );
                    }
                }
                ck.enum_index.insert(e.name.name.clone(), ck.enums.len());
                ck.enum_spans.push(e.span);
                ck.enums.push(EnumType {
                    name: e.name.name.clone(),
                    variants: e.variants.iter().map(|v| v.name.clone()).collect(),
                });
            }
            MachineItem::Const(c) => {
                if let Some((_, prev)) = globals.get(&c.name.name) {
                    ck.diags.push(
                        Diagnostic::error(
                            c.name.span,
                            format!("constant `{}` shadows a file-level constant", c.name.name),
                        )
                        .with_note("the file-level constant", Some(*prev)),
                    );
                    continue;
                }
                let v = eval_const_decl(c, &ck.consts, ck.diags);
                if claim(&mut ck, &c.name, "a constant") {
                    if let Some(v) = v {
                        ck.consts.insert(c.name.name.clone(), (v, c.name.span));
                    }
                }
            }
            _ => {}
        }
    }

    // Pass 2: variables (env first, then sys, then aux, each in declaration order).
    let mut inits: Vec<(VarKind, &ast::VarDecl)> = Vec::new();
    for wanted in [VarKind::Env, VarKind::Sys, VarKind::Aux] {
        for item in &m.items {
            let MachineItem::Vars(b) = item else { continue };
            if b.kind != wanted {
                continue;
            }
            for v in &b.vars {
                if !claim(&mut ck, &v.name, "a variable") {
                    continue;
                }
                if let Some(e) = ck.enums.iter().find(|e| e.variants.contains(&v.name.name)) {
                    let en = e.name.clone();
                    ck.err(
                        v.name.span,
                        format!(
                            "variable `{}` has the name of a variant of enum `{en}`",
                            v.name.name
                        ),
                    );
                    continue;
                }
                let Some((domain, dims)) = ck.resolve_var_type(&v.ty) else {
                    continue;
                };
                if !dims.is_empty() {
                    ck.declare_array(v, b.kind, domain, dims);
                    if v.init.is_some() {
                        inits.push((b.kind, v));
                    }
                    continue;
                }
                if let (Some((_, sp)), false) = (&v.sense, b.kind == VarKind::Env) {
                    ck.diags.push(Diagnostic::error(
                        *sp,
                        format!(
                            "`#[sense(..)]` belongs on an `env` variable: `{}` is chosen by the controller, not read from telemetry",
                            v.name.name
                        ),
                    ));
                }
                ck.var_index.insert(v.name.name.clone(), ck.vars.len());
                ck.vars.push(core::Var {
                    name: v.name.name.clone(),
                    owner: if b.kind == VarKind::Env {
                        Owner::Env
                    } else {
                        Owner::Sys
                    },
                    domain,
                    hidden: b.kind == VarKind::Aux,
                    span: v.name.span,
                    sense: v.sense.as_ref().map(|(s, _)| s.clone()),
                });
                if v.init.is_some() {
                    inits.push((b.kind, v));
                }
            }
        }
    }

    // Pass 3: defines (checked at each use, so that parameters get their argument types).
    for item in &m.items {
        let MachineItem::Define(d) = item else {
            continue;
        };
        if arrays::AGGREGATES.contains(&d.name.name.as_str()) {
            ck.err(
                d.name.span,
                format!(
                    "`{}` is a built-in function and cannot be redefined",
                    d.name.name
                ),
            );
            continue;
        }
        if !claim(&mut ck, &d.name, "a define") {
            continue;
        }
        let mut params = Vec::new();
        let mut ok = true;
        let mut seen = HashSet::new();
        for (p, t) in &d.params {
            if !seen.insert(p.name.clone()) {
                ck.diags.push(Diagnostic::error(
                    p.span,
                    format!("parameter `{}` is listed twice", p.name),
                ));
                ok = false;
            }
            // An array parameter (`a: [bool; 2]`) takes an array argument.
            let resolved = if matches!(t, TypeExpr::Array(..)) {
                ck.resolve_var_type(t)
            } else {
                ck.resolve_type(t).map(|d| (d, Vec::new()))
            };
            match resolved {
                Some((domain, dims)) => params.push(Param {
                    name: p.name.clone(),
                    ty: ty_of_domain(&domain),
                    dims,
                }),
                None => ok = false,
            }
        }
        if ok {
            ck.defines
                .insert(d.name.name.clone(), Define { ast: d, params });
        }
    }

    // Pass 4: clauses.
    for (kind, v) in inits {
        let init = v.init.as_ref().unwrap();
        let (ctx, ck_kind) = if kind == VarKind::Env {
            (Ctx::EnvInit, ClauseKind::EnvInit)
        } else {
            (Ctx::SysInit, ClauseKind::SysInit)
        };
        ck.ctx = ctx;
        if ck.arrays.contains_key(&v.name.name) {
            ck.array_init(v, init, ck_kind);
            continue;
        }
        let var = ck.var_index[&v.name.name];
        ck.used.insert(var);
        let lhs = Expr::Var { var, next: false };
        let lty = ty_of_domain(&ck.vars[var].domain);
        if let Some((rhs, rty)) = ck.expr(init, false, &HashMap::new()) {
            if ck.same_type(lty, rty, init.span) {
                let e = ck.equality(lhs, rhs, lty, true);
                ck.range_check_eq((var, ck.vars[var].name.clone()), init, init.span);
                ck.clauses.push(core::Clause {
                    kind: ck_kind,
                    label: None,
                    span: v.name.span.join(init.span),
                    expr: e,
                    generated: false,
                });
            }
        }
    }
    for item in &m.items {
        match item {
            MachineItem::Assume(cs) => ck.clauses_block(cs, true, &HashMap::new(), "", None),
            MachineItem::Guarantee(cs) => ck.clauses_block(cs, false, &HashMap::new(), "", None),
            _ => {}
        }
    }

    // Unused defines are still checked (with their parameters as placeholders).
    let mut unused: Vec<&ast::Define> = ck
        .defines
        .iter()
        .filter(|(name, _)| !ck.used_defines.contains(*name))
        .map(|(_, d)| d.ast)
        .collect();
    unused.sort_by_key(|d| (d.span.line, d.span.col));
    for d in unused {
        let params = ck.defines[&d.name.name].params.clone();
        let mut scope: Scope = HashMap::new();
        for Param {
            name: p,
            ty: t,
            dims,
        } in params
        {
            let expr = match t {
                Ty::Bool => Expr::Bool(false),
                _ => Expr::Int(0),
            };
            let arr = (!dims.is_empty()).then(|| Arr::placeholder(dims, t, &expr, &p, d.span));
            scope.insert(
                p,
                Binding {
                    expr,
                    ty: t,
                    span: d.span,
                    arr,
                },
            );
        }
        ck.ctx = Ctx::Free;
        let saved = ck.used.clone();
        ck.expanding.push(d.name.name.clone());
        ck.placeholders = true;
        if ck.array_rank(&d.body, &scope, 0) > 0 {
            let _ = ck.array_of(&d.body, false, &scope);
        } else {
            let _ = ck.expr(&d.body, false, &scope);
        }
        ck.placeholders = false;
        ck.expanding.pop();
        ck.used = saved;
    }

    // Labels name clauses in diagnostics and cores: they must be unique.
    let mut labels: HashMap<String, Span> = HashMap::new();
    for c in &ck.clauses {
        if let (Some(l), false) = (&c.label, c.generated) {
            if let Some(prev) = labels.insert(l.clone(), c.span) {
                ck.diags.push(
                    Diagnostic::error(c.span, format!("label `{l}` is used twice"))
                        .with_note("first used here", Some(prev)),
                );
            }
        }
    }

    // Unused env variables (not reported next to errors, which hide uses).
    let had_errors = ck.diags.iter().filter(|d| d.is_error()).count() > n_errors;
    let in_array = |i: usize| ck.array_list.iter().any(|a| a.elements().contains(&i));
    let mut unused = Vec::new();
    for (i, v) in ck.vars.iter().enumerate() {
        if !had_errors && v.owner == Owner::Env && !ck.used.contains(&i) && !in_array(i) {
            unused.push((v.span, v.name.clone()));
        }
    }
    for a in &ck.array_list {
        let owner = ck.vars[a.first].owner;
        if !had_errors && owner == Owner::Env && !a.elements().any(|i| ck.used.contains(&i)) {
            unused.push((a.span, a.name.clone()));
        }
    }
    unused.sort_by_key(|(s, _)| (s.line, s.col));
    for (span, name) in unused {
        ck.diags.push(Diagnostic::warning(
            span,
            format!("env variable `{name}` is never read"),
        ));
    }

    let new_errors = ck.diags.iter().filter(|d| d.is_error()).count();
    if new_errors > n_errors {
        return None;
    }
    if ck.spectra_assumptions {
        spectra_previous_values(&mut ck.vars, &mut ck.clauses, &mut ck.array_list);
    }
    Some(Spec {
        name: m.name.name.clone(),
        is_monitor: m.kind == ast::MachineKind::Monitor,
        docs: m.docs.clone(),
        span: m.span,
        init,
        node_limit,
        attrs,
        enums: ck.enums,
        vars: ck.vars,
        clauses: ck.clauses,
        arrays: ck.array_list,
        source: None,
    })
}

/// Spectra's reading of `next(y)`, `y` a sys variable, in a safety assumption
/// (`#[gr1(assumptions = "spectra")]`): the value `y` had one step before the current state,
/// any value at step 0 (the environment's choice).
///
/// That is what Spectra's solver computes (its CUDD-based `GR1GameImplC`): the controllable
/// predecessor `∀x'. ρe → ∃y'. ρs ∧ Z'` leaves the `y'` of `ρe` free, so every fixpoint set
/// carries it as a third component, and priming a set swaps each unprimed variable with its
/// primed copy (`Env.allCouplesPairing`), so that in the next step's predecessor it is the
/// previous `y`; the initial check quantifies it universally. As a game: a hidden env
/// variable `__before_y` per such `y`, with the assumption `next(__before_y) == y`, standing
/// for `next(y)` in the assumptions. The new variables are placed after the other env
/// variables (env variables come first), so variable indices above them move up.
fn spectra_previous_values(
    vars: &mut Vec<core::Var>,
    clauses: &mut Vec<core::Clause>,
    arrays: &mut [core::ArrayVar],
) {
    let mut read: Vec<usize> = Vec::new();
    for c in clauses.iter().filter(|c| c.kind == ClauseKind::EnvSafety) {
        c.expr.visit_vars(&mut |v, next| {
            if next && vars[v].owner == Owner::Sys && !read.contains(&v) {
                read.push(v);
            }
        });
    }
    if read.is_empty() {
        return;
    }
    read.sort_unstable();
    let n_env = vars.iter().filter(|v| v.owner == Owner::Env).count();
    let k = read.len();
    let moved = |i: usize| if i >= n_env { i + k } else { i };
    let before = |v: usize| n_env + read.iter().position(|r| *r == v).expect("listed");
    for c in clauses.iter_mut() {
        let env_safety = c.kind == ClauseKind::EnvSafety;
        c.expr = c.expr.map_vars(&|v, next| {
            if env_safety && next && read.contains(&v) {
                Expr::Var {
                    var: before(v),
                    next: false,
                }
            } else {
                Expr::Var {
                    var: moved(v),
                    next,
                }
            }
        });
    }
    for a in arrays.iter_mut() {
        a.first = moved(a.first);
    }
    let fresh: Vec<core::Var> = read
        .iter()
        .map(|&v| core::Var {
            name: format!("__before_{}", vars[v].name),
            owner: Owner::Env,
            domain: vars[v].domain.clone(),
            hidden: true,
            span: vars[v].span,
            sense: None,
        })
        .collect();
    for (j, &v) in read.iter().enumerate() {
        clauses.push(core::Clause {
            kind: ClauseKind::EnvSafety,
            label: None,
            span: vars[v].span,
            expr: Expr::Cmp(
                CmpOp::Eq,
                Box::new(Expr::Var {
                    var: n_env + j,
                    next: true,
                }),
                Box::new(Expr::Var {
                    var: moved(v),
                    next: false,
                }),
            ),
            generated: true,
        });
    }
    vars.splice(n_env..n_env, fresh);
}

impl<'a> Checker<'a> {
    /// Checks a block of clauses. Inside `for` loops, `suffix` is `[v1][v2]..` and `outer` the
    /// label of the innermost labelled loop, used for clauses without a label of their own.
    fn clauses_block(
        &mut self,
        cs: &[ast::Clause],
        assume: bool,
        scope: &Scope,
        suffix: &str,
        outer: Option<&str>,
    ) {
        for c in cs {
            // Each clause instance counts as `CLAUSE_NODES` nodes, so that loops cannot
            // multiply clauses without bound either.
            if !self.within_limits(c.span, 0, CLAUSE_NODES) {
                return;
            }
            let base = c.label.as_ref().map(|l| l.name.as_str()).or(outer);
            let label = base.map(|l| format!("{l}{suffix}"));
            match &c.body {
                ClauseBody::Init(e) => {
                    let (ctx, kind) = init_kind(assume);
                    self.simple_clause(c, e, ctx, kind, label, scope);
                }
                ClauseBody::Always(e) => {
                    let (ctx, kind) = safety_kind(assume);
                    self.simple_clause(c, e, ctx, kind, label, scope);
                }
                ClauseBody::Invariant(e) => self.invariant(c, e, assume, label, scope),
                ClauseBody::InfinitelyOften(e) => {
                    let kind = if assume {
                        ClauseKind::EnvJustice
                    } else {
                        ClauseKind::SysJustice
                    };
                    self.ctx = Ctx::Justice;
                    let Some(expr) = self.bool_expr(e, scope) else {
                        continue;
                    };
                    if expr.mentions_next() {
                        // GF φ(s, s') becomes GF a with a generated sys-owned `a` and the
                        // safety guarantee next(a) <-> φ(s, s').
                        let name = format!("__live{}", self.next_aux);
                        self.next_aux += 1;
                        let var = self.vars.len();
                        self.vars.push(core::Var {
                            name,
                            owner: Owner::Sys,
                            domain: Domain::Bool,
                            hidden: true,
                            span: c.span,
                            sense: None,
                        });
                        self.clauses.push(core::Clause {
                            kind: ClauseKind::SysSafety,
                            label: label.as_ref().map(|l| format!("{l} (next)")),
                            span: c.span,
                            expr: Expr::Iff(
                                Box::new(Expr::Var { var, next: true }),
                                Box::new(expr),
                            ),
                            generated: true,
                        });
                        self.clauses.push(core::Clause {
                            kind,
                            label,
                            span: c.span,
                            expr: Expr::Var { var, next: false },
                            generated: false,
                        });
                    } else {
                        self.clauses.push(core::Clause {
                            kind,
                            label,
                            span: c.span,
                            expr,
                            generated: false,
                        });
                    }
                }
                ClauseBody::Topology {
                    directed,
                    var,
                    edges,
                } => {
                    self.ctx = if assume {
                        Ctx::EnvSafety
                    } else {
                        Ctx::SysSafety
                    };
                    if let Some(e) = self.topology(*directed, var, edges, assume) {
                        self.clauses.push(core::Clause {
                            kind: if assume {
                                ClauseKind::EnvSafety
                            } else {
                                ClauseKind::SysSafety
                            },
                            label,
                            span: c.span,
                            expr: e,
                            generated: false,
                        });
                    }
                }
                ClauseBody::For { var, values, body } => {
                    if self.var_index.contains_key(&var.name)
                        || self.arrays.contains_key(&var.name)
                        || scope.contains_key(&var.name)
                    {
                        self.err(
                            var.span,
                            format!("loop variable `{}` shadows another name", var.name),
                        );
                        continue;
                    }
                    let saved = self.ctx;
                    self.ctx = Ctx::Free;
                    let mut vals = Vec::new();
                    for v in values {
                        if let Some((e, t)) = self.expr(v, false, scope) {
                            if e.mentions_next() || !is_constant(&e) {
                                self.err(v.span, "loop values must be constants");
                                continue;
                            }
                            let text = self.value_display(&e, t);
                            vals.push((e, t, text));
                        }
                    }
                    self.ctx = saved;
                    for (e, t, text) in vals {
                        let mut inner = scope.clone();
                        let span = var.span;
                        inner.insert(
                            var.name.clone(),
                            Binding {
                                expr: e,
                                ty: t,
                                span,
                                arr: None,
                            },
                        );
                        let suf = format!("{suffix}[{text}]");
                        let outer = c.label.as_ref().map(|l| l.name.as_str()).or(outer);
                        self.clauses_block(body, assume, &inner, &suf, outer);
                    }
                }
                // Expanded by `crate::pattern` before checking; left only inside `for`, which
                // the expansion reports.
                ClauseBody::Use { path, .. } => {
                    self.err(
                        path[0].span,
                        "a pattern cannot be used inside `for`: write one instance per value",
                    );
                }
            }
        }
    }

    fn simple_clause(
        &mut self,
        c: &ast::Clause,
        e: &ast::Expr,
        ctx: Ctx,
        kind: ClauseKind,
        label: Option<String>,
        scope: &Scope,
    ) {
        self.ctx = ctx;
        if let Some(expr) = self.bool_expr(e, scope) {
            self.clauses.push(core::Clause {
                kind,
                label,
                span: c.span,
                expr,
                generated: false,
            });
        }
    }

    /// `invariant e;`, as Spectra's translator reads `alw e` (its `StateInvTranslator`):
    /// * `e` uses `next`: the same as `always e`;
    /// * a guarantee: `init e`, and `always e` if `e` reads an env variable, else
    ///   `always next(e)` (the state the system moves to);
    /// * an assumption over env variables only: `init e` and `always next(e)`; one that reads
    ///   a sys variable: `always e`.
    ///
    /// The initial part is labelled `label (initially)`.
    fn invariant(
        &mut self,
        c: &ast::Clause,
        e: &ast::Expr,
        assume: bool,
        label: Option<String>,
        scope: &Scope,
    ) {
        let (ctx, kind) = safety_kind(assume);
        self.ctx = ctx;
        let Some(step) = self.bool_expr(e, scope) else {
            return;
        };
        let mut env = false;
        let mut sys = false;
        step.visit_vars(&mut |v, _| match self.vars[v].owner {
            Owner::Env => env = true,
            _ => sys = true,
        });
        let as_always = step.mentions_next() || (assume && sys);
        let push = |ck: &mut Self, kind, label, expr| {
            ck.clauses.push(core::Clause {
                kind,
                label,
                span: c.span,
                expr,
                generated: false,
            });
        };
        if as_always {
            push(self, kind, label, step);
            return;
        }
        // Checked again for step 0, where past operators read their initial memory.
        let (ictx, ikind) = init_kind(assume);
        self.ctx = ictx;
        let first = self.bool_expr(e, scope);
        self.ctx = ctx;
        let step = if !assume && env {
            step
        } else {
            self.shift_next(&step, c.span)
        };
        if let Some(first) = first {
            let l = label.as_ref().map(|l| format!("{l} (initially)"));
            push(self, ikind, l, first);
        }
        push(self, kind, label, step);
    }

    fn topology(
        &mut self,
        directed: bool,
        var: &Ident,
        edges: &[(Ident, Ident)],
        assume: bool,
    ) -> Option<Expr> {
        let Some(&v) = self.var_index.get(&var.name) else {
            self.err(var.span, format!("unknown variable `{}`", var.name));
            return None;
        };
        let Domain::Enum(e) = self.vars[v].domain else {
            self.err(
                var.span,
                format!(
                    "`topology` needs an enum variable; `{}` is not one",
                    var.name
                ),
            );
            return None;
        };
        if assume && self.vars[v].owner != Owner::Env {
            self.err(
                var.span,
                format!(
                    "an assumption cannot constrain the next value of sys variable `{}`",
                    var.name
                ),
            );
            return None;
        }
        self.used.insert(v);
        let n = self.enums[e].variants.len();
        let mut succ: Vec<Vec<usize>> = (0..n).map(|i| vec![i]).collect();
        let mut ok = true;
        for (a, b) in edges {
            let ia = self.variant_of(e, a);
            let ib = self.variant_of(e, b);
            match (ia, ib) {
                (Some(ia), Some(ib)) => {
                    succ[ia].push(ib);
                    if !directed {
                        succ[ib].push(ia);
                    }
                }
                _ => ok = false,
            }
        }
        if !ok {
            return None;
        }
        let cur = Expr::Var {
            var: v,
            next: false,
        };
        let nxt = Expr::Var { var: v, next: true };
        let mut conj = Vec::new();
        for (i, s) in succ.iter_mut().enumerate() {
            s.sort_unstable();
            s.dedup();
            let here = Expr::Cmp(
                CmpOp::Eq,
                Box::new(cur.clone()),
                Box::new(Expr::Int(i as i64)),
            );
            let moves = Expr::Or(
                s.iter()
                    .map(|j| {
                        Expr::Cmp(
                            CmpOp::Eq,
                            Box::new(nxt.clone()),
                            Box::new(Expr::Int(*j as i64)),
                        )
                    })
                    .collect(),
            );
            conj.push(Expr::Implies(Box::new(here), Box::new(moves)));
        }
        Some(Expr::And(conj))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn errors(text: &str) -> String {
        check_str(text).unwrap_err().to_string()
    }

    fn labels(text: &str) -> Vec<String> {
        check_str(text).unwrap().specs[0]
            .clauses
            .iter()
            .filter_map(|c| c.label.clone())
            .collect()
    }

    #[test]
    fn for_labels_use_values_and_outer_labels() {
        let l = labels(
            "const N: u32 = 2;
             machine M { sys { x: 0..=3 }
               guarantee {
                 reach: for k in [N, 1 + 2] { infinitely_often x == k; }
                 for k in [0] { own: infinitely_often x == k; }
               } }",
        );
        assert_eq!(l, vec!["reach[2]", "reach[3]", "own[0]"]);
    }

    #[test]
    fn duplicate_labels_are_errors() {
        let e = errors("machine M { sys { a: bool } guarantee { d: always a; d: always !a; } }");
        assert!(e.contains("label `d` is used twice"), "{e}");
        let e = errors(
            "machine M { sys { a: bool } guarantee { for k in [true, true] { d: always a == k; } } }",
        );
        assert!(e.contains("label `d[true]` is used twice"), "{e}");
    }

    #[test]
    fn unused_defines_are_checked() {
        let e = errors("machine M { sys { a: bool } define junk = zzz; guarantee { always a; } }");
        assert!(e.contains("unknown name `zzz`"), "{e}");
        let e = errors(
            "machine M { sys { a: bool } define f(x: bool) = x + 1; guarantee { always a; } }",
        );
        assert!(e.contains("`+` needs integers"), "{e}");
    }

    #[test]
    fn init_sugar_reads_the_variable_and_errors_hide_unused_warnings() {
        let c = check_str(
            "machine M { env { a: bool = false } sys { b: bool } guarantee { always b; } }",
        )
        .unwrap();
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
        let e = check_str(
            "machine M { env { a: bool } sys { b: bool } guarantee { always nope(a); } }",
        )
        .unwrap_err();
        assert!(e.0.iter().all(|d| d.is_error()), "{e}");
    }

    #[test]
    fn docs_before_clauses_inner_docs_and_pub_const_parse() {
        check_str(
            "//! A file doc.
             pub const N: u8 = 3;
             machine M { sys { x: 0..=N } guarantee { /// Goal.
               g: infinitely_often x == N; } }",
        )
        .unwrap();
    }

    #[test]
    fn constant_types_are_checked() {
        assert!(errors("const A: u8 = 300; machine M { sys { a: bool } }")
            .contains("does not fit its type `u8`"));
        assert!(errors("const A: foo = 1; machine M { sys { a: bool } }")
            .contains("unknown constant type `foo`"));
    }

    #[test]
    fn match_patterns() {
        check_str(
            "machine M { env { a: bool, b: bool } sys { x: -1..=1 }
               guarantee { always next(x) == match a & b { true => -1, false => 1 };
                           always match x { -1 => a, _ => b }; } }",
        )
        .unwrap();
        let e = errors("machine M { sys { n: 0..=1, b: bool } guarantee { always b == match n { 5 => true, _ => false }; } }");
        assert!(e.contains("pattern 5 is out of the range 0..=1"), "{e}");
    }

    #[test]
    fn shadowing_is_an_error() {
        let e = errors("const N: u32 = 1; machine M { const N: u32 = 2; sys { a: bool } }");
        assert!(e.contains("shadows a file-level constant"), "{e}");
        let e = errors("machine M { enum E { a, b } env { a: bool } sys { e: E } }");
        assert!(e.contains("has the name of a variant of enum `E`"), "{e}");
    }

    #[test]
    fn deep_nesting_is_an_error() {
        // As in the CLI and in rustc, with a stack of some megabytes (a test thread has 2).
        std::thread::Builder::new()
            .stack_size(16 << 20)
            .spawn(|| {
                for deep in [
                    "!".repeat(300) + "a",
                    "(".repeat(300) + "a" + &")".repeat(300),
                ] {
                    let e = errors(&format!(
                        "machine M {{ sys {{ a: bool }} guarantee {{ always {deep}; }} }}"
                    ));
                    assert!(
                        e.contains("expression nested too deeply (more than 256 levels)"),
                        "{e}"
                    );
                }
                let ok = format!(
                    "machine M {{ sys {{ a: bool }} guarantee {{ always {}a; }} }}",
                    "!".repeat(200)
                );
                check_str(&ok).unwrap();
            })
            .unwrap()
            .join()
            .unwrap();
    }

    #[test]
    fn zero_parameter_define_needs_parentheses() {
        let e = errors("machine M { sys { a: bool } define f() = a; guarantee { always f; } }");
        assert!(e.contains("write `f()`"), "{e}");
    }

    #[test]
    fn primes_get_a_hint() {
        let e = check_str("machine M { sys { a: bool } guarantee { always a' ; } }").unwrap_err();
        let text = e.0.iter().map(|d| format!("{d:?}")).collect::<String>();
        assert!(text.contains("write `next(x)`"), "{text}");
    }

    #[test]
    fn attributes_are_kept() {
        let s = check_str(
            "#[gr1(expect = \"unrealizable\", export = \"slugs\", strategy = \"symbolic\", init = \"all\", node_limit = 1000)]
             machine M { sys { a: bool } }",
        )
        .unwrap()
        .specs
        .remove(0);
        assert_eq!(s.attrs.expect_realizable, Some(false));
        assert_eq!(s.attrs.export, vec!["slugs"]);
        assert_eq!(s.attrs.strategy.as_deref(), Some("symbolic"));
        assert_eq!(s.init, InitSemantics::All);
        assert_eq!(s.node_limit, Some(1000));
        let e = errors("#[gr1(colour = \"red\")] machine M { sys { a: bool } }");
        assert!(e.contains("unknown `gr1` attribute `colour`"), "{e}");
    }
}
