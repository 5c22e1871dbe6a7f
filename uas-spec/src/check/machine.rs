//! One machine, in passes: its `#[gr1(..)]` attributes; its enums and constants; its
//! variables (env, then sys, then aux); its defines; its clauses (initial values first);
//! then the unused defines (checked with placeholder parameters), unique labels and unread
//! env variables; and, with `#[gr1(assumptions = "spectra")]`, Spectra's reading of `next`
//! of a sys variable in an assumption.

use super::arrays;
use super::checker::{ty_of_domain, Arr, Binding, Checker, Ctx, Define, Param, Scope, Ty};
use super::consts::{eval_const_decl, ConstVal};
use super::lower_past::PastOp;
use crate::ast::{self, Ident, MachineItem, TypeExpr, VarKind};
use crate::core::{self, ClauseKind, CmpOp, EnumType, Expr, InitSemantics, Owner, Spec};
use crate::diag::{Diagnostic, Span};
use std::collections::{HashMap, HashSet};

/// `500ms`, `2s`, `1min`, `1.5s` in milliseconds.
pub(super) fn parse_duration_ms(s: &str) -> Option<u64> {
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

pub(super) fn check_machine(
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
pub(super) fn spectra_previous_values(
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
