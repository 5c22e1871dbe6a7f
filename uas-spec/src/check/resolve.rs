//! Names: what a name in an expression stands for (a variable, a constant, an enum variant,
//! a name bound by `for` or a define parameter, a define), types by name, the uses of
//! variables (`next` where the clause allows it), and calls: of defines (each use expands
//! the define's body with its arguments bound) and of the built-in functions.

use super::checker::{
    measure, ty_of_domain, Binding, Checker, Ctx, Scope, Ty, MAX_EXPANSION_DEPTH,
};
use super::consts::{eval_const, ConstVal};
use super::lower_past::PastOp;
use crate::ast::{self, Ident, TypeExpr};
use crate::core::{CmpOp, Domain, Expr, Owner};
use crate::diag::Span;
use std::collections::HashMap;

impl<'a> Checker<'a> {
    pub(super) fn const_int(&mut self, e: &ast::Expr) -> Option<i64> {
        match eval_const(e, &self.consts, self.diags)? {
            ConstVal::Int(i) => Some(i),
            ConstVal::Bool(_) => {
                self.err(e.span, "expected an integer constant");
                None
            }
        }
    }

    pub(super) fn resolve_type(&mut self, t: &TypeExpr) -> Option<Domain> {
        match t {
            TypeExpr::Bool(_) => Some(Domain::Bool),
            TypeExpr::Range(lo, hi, span) => {
                let lo = self.const_int(lo);
                let hi = self.const_int(hi);
                let (lo, hi) = (lo?, hi?);
                if lo > hi {
                    self.err(*span, format!("empty range {lo}..={hi}"));
                    return None;
                }
                if hi.abs_diff(lo) >= 1 << 16 {
                    self.err(
                        *span,
                        format!("range {lo}..={hi} is too large (at most 65536 values)"),
                    );
                    return None;
                }
                Some(Domain::Int { lo, hi })
            }
            TypeExpr::Array(_, _, span) => {
                self.err(
                    *span,
                    "an array type is only allowed for a variable or a define parameter (`x: [T; N]`)",
                );
                None
            }
            TypeExpr::Named(id) => match self.enum_index.get(&id.name) {
                Some(e) => Some(Domain::Enum(*e)),
                None => {
                    self.err(
                        id.span,
                        format!("unknown type `{}`; expected `bool`, `lo..=hi` or an enum of this machine", id.name),
                    );
                    None
                }
            },
        }
    }

    pub(super) fn variant_of(&mut self, e: usize, id: &Ident) -> Option<usize> {
        let pos = self.enums[e].variants.iter().position(|v| *v == id.name);
        if pos.is_none() {
            let name = self.enums[e].name.clone();
            self.err(
                id.span,
                format!("`{}` is not a variant of `{name}`", id.name),
            );
        }
        pos
    }

    pub(super) fn path(
        &mut self,
        p: &[Ident],
        span: Span,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        if p.len() == 2 {
            let Some(&e) = self.enum_index.get(&p[0].name) else {
                self.err(p[0].span, format!("unknown enum `{}`", p[0].name));
                return None;
            };
            let idx = self.variant_of(e, &p[1])?;
            return Some((Expr::Int(idx as i64), Ty::Enum(e)));
        }
        if p.len() > 2 {
            self.err(span, "paths have the form `Enum::Variant`");
            return None;
        }
        let id = &p[0];
        if let Some(Binding { arr: Some(a), .. }) = scope.get(&id.name) {
            let n = a.len();
            self.not_a_single_value(span, &id.name, n);
            return None;
        }
        if let Some(b) = scope.get(&id.name) {
            // The argument's tree is copied here: count it against the limits.
            let room = MAX_EXPANSION_DEPTH.saturating_sub(self.depth);
            let (depth, nodes) = match measure(&b.expr, room) {
                Some(n) => (0, n),
                None => (room + 1, 1),
            };
            if !self.within_limits(span, depth, nodes) {
                return None;
            }
            if in_next {
                if b.expr.mentions_next() {
                    self.err(span, "`next` cannot be nested");
                    return None;
                }
                // A define parameter under `next`: its argument one step later, checked
                // (for assumptions and `init`) at the argument.
                let at = if b.span.is_known() { b.span } else { span };
                let (e, ty) = (b.expr.clone(), b.ty);
                return Some((self.shift_next(&e, at), ty));
            }
            return Some((b.expr.clone(), b.ty));
        }
        if let Some(&v) = self.var_index.get(&id.name) {
            self.use_var(v, in_next, span);
            return Some((
                Expr::Var {
                    var: v,
                    next: in_next,
                },
                ty_of_domain(&self.vars[v].domain),
            ));
        }
        if let Some(a) = self.arrays.get(&id.name) {
            let n: usize = a.dims.iter().product();
            self.not_a_single_value(span, &id.name, n);
            return None;
        }
        if self.defines.contains_key(&id.name) {
            let d: &ast::Define = self.defines[&id.name].ast;
            if d.params.is_empty() && self.array_rank(&d.body, &HashMap::new(), 1) > 0 {
                self.err(
                    span,
                    format!(
                        "define `{}` is an array, not a single value: index it (`{}[i]`) or aggregate it (`all`, `any`, `count`, `sum`, `min`, `max`)",
                        id.name, id.name
                    ),
                );
                return None;
            }
            return self.expand_define(id, &[], span, in_next, scope, false);
        }
        if let Some((c, _)) = self.consts.get(&id.name) {
            return Some(match c {
                ConstVal::Int(i) => (Expr::Int(*i), Ty::Int),
                ConstVal::Bool(b) => (Expr::Bool(*b), Ty::Bool),
            });
        }
        // A bare variant, if exactly one enum has it (or the enum of the other operand,
        // `enum_hint`, is one of several that have it).
        let mut owners: Vec<usize> = (0..self.enums.len())
            .filter(|&e| self.enums[e].variants.contains(&id.name))
            .collect();
        if let Some(t) = self.enum_hint.take() {
            if owners.len() > 1 && owners.contains(&t) {
                owners = vec![t];
            }
        }
        match owners.as_slice() {
            [e] => {
                let idx = self.enums[*e]
                    .variants
                    .iter()
                    .position(|v| *v == id.name)
                    .unwrap();
                Some((Expr::Int(idx as i64), Ty::Enum(*e)))
            }
            [] => {
                self.err(span, format!("unknown name `{}`", id.name));
                None
            }
            _ => {
                let names: Vec<String> = owners
                    .iter()
                    .map(|e| format!("`{}::{}`", self.enums[*e].name, id.name))
                    .collect();
                self.err(
                    span,
                    format!(
                        "`{}` is ambiguous; write one of {}",
                        id.name,
                        names.join(", ")
                    ),
                );
                None
            }
        }
    }

    /// An array (variable or parameter) `name` of `n` elements used as a single value.
    pub(super) fn not_a_single_value(&mut self, span: Span, name: &str, n: usize) {
        self.err(
            span,
            format!(
                "`{name}` is an array of {n} elements, not a single value: index it (`{name}[i]`) or aggregate it (`all`, `any`, `count`, `sum`, `min`, `max`)"
            ),
        );
    }

    pub(super) fn use_var(&mut self, v: usize, in_next: bool, span: Span) {
        let name = self.vars[v].name.clone();
        self.use_var_as(v, in_next, span, &name);
    }

    /// [`Checker::use_var`], naming the variable `name` in messages (an array for a use of
    /// all its elements).
    pub(super) fn use_var_as(&mut self, v: usize, in_next: bool, span: Span, name: &str) {
        self.used.insert(v);
        let owner = self.vars[v].owner;
        match self.ctx {
            // Spectra's reading: the solver projects the sys variables out of the initial
            // assumptions (`encode`), and `next` of a sys variable in an assumption reads its
            // previous value (`spectra_previous_values`).
            Ctx::EnvInit
                if owner == Owner::Sys
                    && self.spectra_assumptions
                    && !in_next
                    && (!self.expanding.is_empty() || self.vars[v].hidden) => {}
            // `next` in an initial assumption: projected away too (Spectra's initial check
            // quantifies the primed variables universally, over `θe → ..`).
            Ctx::EnvInit
                if in_next
                    && self.spectra_assumptions
                    && (!self.direct_next || self.vars[v].hidden) => {}
            Ctx::EnvSafety
                if in_next
                    && owner == Owner::Sys
                    && self.spectra_assumptions
                    && (!self.direct_next || self.vars[v].hidden) => {}
            Ctx::EnvInit if owner == Owner::Sys => self.err(
                span,
                format!("an initial assumption may only use env variables; `{name}` is a sys variable"),
            ),
            Ctx::EnvInit | Ctx::SysInit if in_next => {
                self.err(span, "`next` cannot be used in an `init` clause")
            }
            Ctx::EnvSafety if in_next && owner == Owner::Sys => self.err(
                span,
                format!("an assumption cannot use `next` of sys variable `{name}`: the environment moves first"),
            ),
            _ => {}
        }
    }

    pub(super) fn call(
        &mut self,
        f: &Ident,
        args: &[ast::Expr],
        span: Span,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        match f.name.as_str() {
            "next" => {
                if args.len() != 1 {
                    self.err(span, "`next` takes one argument");
                    return None;
                }
                if in_next {
                    self.err(span, "`next` cannot be nested");
                    return None;
                }
                // Under `assumptions = "spectra"`, Spectra's validator forbids `next(y)` of a
                // declared sys variable written directly in an assumption (not through a
                // define, not inside an expression).
                let direct = self.spectra_assumptions
                    && self.expanding.is_empty()
                    && self.names_declared_var(&args[0], scope);
                let outer = std::mem::replace(&mut self.direct_next, direct);
                let r = self.expr(&args[0], true, scope);
                self.direct_next = outer;
                r
            }
            "ite" => {
                if args.len() != 3 {
                    self.err(
                        span,
                        "`ite` takes three arguments: ite(condition, then, else)",
                    );
                    return None;
                }
                let c = self.expr(&args[0], in_next, scope);
                let a = self.expr(&args[1], in_next, scope);
                let b = self.expr(&args[2], in_next, scope);
                let ((c, tc), (a, ta), (b, tb)) = (c?, a?, b?);
                if tc != Ty::Bool {
                    let tn = self.ty_name(tc);
                    self.err(
                        args[0].span,
                        format!("the condition of `ite` must be boolean, found {tn}"),
                    );
                    return None;
                }
                if !self.same_type(ta, tb, span) {
                    return None;
                }
                Some((Expr::Ite(Box::new(c), Box::new(a), Box::new(b)), ta))
            }
            "all" | "any" | "count" | "sum" => self.aggregate(f, args, span, in_next, scope),
            "min" | "max" if args.len() == 1 => self.aggregate(f, args, span, in_next, scope),
            "min" | "max" => {
                if args.len() != 2 {
                    self.err(
                        span,
                        format!(
                            "`{}` takes two integers (`{}(a, b)`) or one array (`{}(x)`)",
                            f.name, f.name, f.name
                        ),
                    );
                    return None;
                }
                let a = self.expr(&args[0], in_next, scope);
                let b = self.expr(&args[1], in_next, scope);
                let ((a, ta), (b, tb)) = (a?, b?);
                if ta != Ty::Int || tb != Ty::Int {
                    self.err(span, format!("`{}` needs integers", f.name));
                    return None;
                }
                let op = if f.name == "min" {
                    CmpOp::Le
                } else {
                    CmpOp::Ge
                };
                let c = Expr::Cmp(op, Box::new(a.clone()), Box::new(b.clone()));
                Some((Expr::Ite(Box::new(c), Box::new(a), Box::new(b)), Ty::Int))
            }
            name if PastOp::from_name(name).is_some() => {
                let op = PastOp::from_name(name).expect("checked by the guard");
                self.past_op(op, args, span, in_next, scope)
            }
            _ if self.defines.contains_key(&f.name) => {
                self.expand_define(f, args, span, in_next, scope, true)
            }
            _ => {
                let hint = if self.var_index.contains_key(&f.name) {
                    format!("`{}` is a variable, not a function", f.name)
                } else {
                    format!("unknown function `{}`", f.name)
                };
                self.err(f.span, hint);
                None
            }
        }
    }

    pub(super) fn expand_define(
        &mut self,
        id: &Ident,
        args: &[ast::Expr],
        span: Span,
        in_next: bool,
        scope: &Scope,
        called: bool,
    ) -> Option<(Expr, Ty)> {
        let (d, inner) = self.bind_define(id, args, span, scope, called)?;
        self.used_defines.insert(id.name.clone());
        self.expanding.push(id.name.clone());
        let r = self.expr(&d.body, in_next, &inner);
        self.expanding.pop();
        r
    }

    /// The define `id` and the scope of its body for a use with `args` (checked here, at the
    /// use); `None` (reported) if the use is wrong.
    pub(super) fn bind_define(
        &mut self,
        id: &Ident,
        args: &[ast::Expr],
        span: Span,
        scope: &Scope,
        called: bool,
    ) -> Option<(&'a ast::Define, Scope)> {
        if self.expanding.contains(&id.name) {
            let chain = self.expanding.join(" -> ");
            self.err(
                span,
                format!("define `{}` is recursive ({chain} -> {})", id.name, id.name),
            );
            return None;
        }
        let (d, params) = {
            let d = &self.defines[&id.name];
            (d.ast, d.params.clone())
        };
        if !called && d.has_parens {
            let msg = if params.is_empty() {
                format!(
                    "define `{}` is declared with parentheses: write `{}()`",
                    id.name, id.name
                )
            } else {
                format!("define `{}` takes {} argument(s)", id.name, params.len())
            };
            self.err(span, msg);
            return None;
        }
        if called && args.len() != params.len() {
            self.err(
                span,
                format!(
                    "define `{}` takes {} argument(s), {} given",
                    id.name,
                    params.len(),
                    args.len()
                ),
            );
            return None;
        }
        let mut inner: Scope = HashMap::new();
        let mut ok = true;
        for (param, a) in params.iter().zip(args) {
            if !param.dims.is_empty() {
                ok &= self.bind_array_param(id, param, a, scope, &mut inner);
                continue;
            }
            let (pname, pty) = (&param.name, &param.ty);
            // Arguments are stored as written (their current-step value); a body under
            // `next` shifts each use of the parameter (`Checker::path`).
            match self.expr(a, false, scope) {
                Some((x, t)) if t == *pty => {
                    let span = a.span;
                    inner.insert(
                        pname.clone(),
                        Binding {
                            expr: x,
                            ty: t,
                            span,
                            arr: None,
                        },
                    );
                }
                Some((_, t)) => {
                    let (want, got) = (self.ty_name(*pty), self.ty_name(t));
                    self.err(
                        a.span,
                        format!(
                            "argument `{pname}` of `{}` must be {want}, found {got}",
                            id.name
                        ),
                    );
                    ok = false;
                }
                None => ok = false,
            }
        }
        if !ok {
            return None;
        }
        Some((d, inner))
    }
}
