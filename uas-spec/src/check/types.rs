//! Expressions and their types: each operator checked against the type rules (see the
//! module docs of [`crate::check`]) and built as a [`crate::core::Expr`], with the limits on
//! the size and depth of expansions; `match` and the enum-typed hints of comparisons,
//! division and remainder lowered to what the encoder reads.

use super::checker::{measure, Checker, Scope, Ty, MAX_EXPANSION_DEPTH, MAX_EXPANSION_NODES};
use super::consts::{quiet_const, ConstVal};
use super::lower_past::{cmp, ite};
use crate::ast::{self, BinOp, ExprKind, Ident, UnOp};
use crate::core::{CmpOp, Domain, Expr};
use crate::diag::{Diagnostic, Span};
use std::collections::HashMap;

impl<'a> Checker<'a> {
    /// A constant as the user writes it (`P2`, `3`, `true`), for labels.
    pub(super) fn value_display(&self, e: &Expr, t: Ty) -> String {
        let v = e.eval(&[], &[]);
        match t {
            Ty::Bool => (v != 0).to_string(),
            Ty::Int => v.to_string(),
            Ty::Enum(en) => self.enums[en]
                .variants
                .get(v as usize)
                .cloned()
                .unwrap_or_else(|| v.to_string()),
        }
    }

    pub(super) fn bool_expr(&mut self, e: &ast::Expr, scope: &Scope) -> Option<Expr> {
        let (x, t) = self.expr(e, false, scope)?;
        if t != Ty::Bool {
            let tn = self.ty_name(t);
            self.err(e.span, format!("expected a boolean expression, found {tn}"));
            return None;
        }
        Some(x)
    }

    pub(super) fn same_type(&mut self, a: Ty, b: Ty, span: Span) -> bool {
        if a == b {
            true
        } else {
            let (an, bn) = (self.ty_name(a), self.ty_name(b));
            self.err(span, format!("type mismatch: {an} vs {bn}"));
            false
        }
    }

    /// `a == b` (or `a != b` when `!eq`) for operands of type `t`.
    pub(super) fn equality(&self, a: Expr, b: Expr, t: Ty, eq: bool) -> Expr {
        match (t, eq) {
            (Ty::Bool, true) => Expr::Iff(Box::new(a), Box::new(b)),
            (Ty::Bool, false) => Expr::Xor(Box::new(a), Box::new(b)),
            (_, true) => Expr::Cmp(CmpOp::Eq, Box::new(a), Box::new(b)),
            (_, false) => Expr::Cmp(CmpOp::Ne, Box::new(a), Box::new(b)),
        }
    }

    /// Reports `x == 9` where 9 lies outside `x`'s range.
    pub(super) fn range_check_eq(
        &mut self,
        (var, name): (usize, String),
        other: &ast::Expr,
        span: Span,
    ) {
        if let Domain::Int { lo, hi } = self.vars[var].domain {
            if let Some(ConstVal::Int(c)) = quiet_const(other, &self.consts) {
                if c < lo || c > hi {
                    self.err(
                        span,
                        format!("constant {c} is out of the range {lo}..={hi} of `{name}`"),
                    );
                }
            }
        }
    }

    /// The variable that `e` names (`x`, `next(x)`, an array element `x[2]`), with its name
    /// for messages; for an element with a computed index, the first element (all share one
    /// domain) and the array's name.
    pub(super) fn var_of_ast(&self, e: &ast::Expr, scope: &Scope) -> Option<(usize, String)> {
        match &e.kind {
            ExprKind::Path(p) if p.len() == 1 && !scope.contains_key(&p[0].name) => self
                .var_index
                .get(&p[0].name)
                .map(|&v| (v, self.vars[v].name.clone())),
            ExprKind::Call(f, args) if f.name == "next" && args.len() == 1 => {
                self.var_of_ast(&args[0], scope)
            }
            ExprKind::Index(..) => self.element_of_ast(e, scope),
            _ => None,
        }
    }

    /// Checks an expression; `in_next` when inside `next(..)`.
    /// Checks `e`, within the limits of nesting and size of expansions.
    pub(super) fn expr(
        &mut self,
        e: &ast::Expr,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        if !self.within_limits(e.span, 1, 1) {
            return None;
        }
        self.depth += 1;
        let r = self.expr_inner(e, in_next, scope);
        self.depth -= 1;
        r
    }

    /// Whether `nodes` more expression nodes, `depth` levels below the current one, stay
    /// within [`MAX_EXPANSION_NODES`] and [`MAX_EXPANSION_DEPTH`]; reports at `span` if not.
    pub(super) fn within_limits(&mut self, span: Span, depth: usize, nodes: usize) -> bool {
        if self.nodes > MAX_EXPANSION_NODES {
            return false; // Already reported.
        }
        self.nodes = self.nodes.saturating_add(nodes);
        if self.nodes > MAX_EXPANSION_NODES {
            let msg = if self.unrolling > 0 {
                format!(
                    "quantifiers and arrays unroll to more than {MAX_EXPANSION_NODES} expression nodes"
                )
            } else {
                format!(
                    "the machine is too large once defines and loops are expanded \
                     (more than {MAX_EXPANSION_NODES} expression nodes)"
                )
            };
            self.err(span, msg);
            return false;
        }
        if self.depth + depth > MAX_EXPANSION_DEPTH {
            let via = match self.expanding.as_slice() {
                [] => String::new(),
                [d] => format!(" (in define `{d}`)"),
                [d, rest @ ..] => format!(" (in define `{d}` and {} defines it uses)", rest.len()),
            };
            self.err(
                span,
                format!(
                    "expression nested too deeply once defines are expanded \
                     (more than {MAX_EXPANSION_DEPTH} levels){via}"
                ),
            );
            return false;
        }
        true
    }

    pub(super) fn expr_inner(
        &mut self,
        e: &ast::Expr,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        match &e.kind {
            ExprKind::Bool(b) => Some((Expr::Bool(*b), Ty::Bool)),
            ExprKind::Int(i) => Some((Expr::Int(*i), Ty::Int)),
            ExprKind::Path(p) => self.path(p, e.span, in_next, scope),
            ExprKind::Unary(UnOp::Not, a) => {
                let (x, t) = self.expr(a, in_next, scope)?;
                if t != Ty::Bool {
                    let tn = self.ty_name(t);
                    self.err(a.span, format!("`!` needs a boolean, found {tn}"));
                    return None;
                }
                Some((Expr::Not(Box::new(x)), Ty::Bool))
            }
            ExprKind::Unary(UnOp::Neg, a) => {
                let (x, t) = self.expr(a, in_next, scope)?;
                if t != Ty::Int {
                    let tn = self.ty_name(t);
                    self.err(a.span, format!("`-` needs an integer, found {tn}"));
                    return None;
                }
                if let Expr::Int(i) = x {
                    return Some((Expr::Int(-i), Ty::Int));
                }
                Some((Expr::Sub(Box::new(Expr::Int(0)), Box::new(x)), Ty::Int))
            }
            ExprKind::Binary(op @ (BinOp::Eq | BinOp::Ne), a, b)
                if self.array_rank(a, scope, 0) > 0 || self.array_rank(b, scope, 0) > 0 =>
            {
                self.array_equality(*op == BinOp::Eq, a, b, e.span, in_next, scope)
            }
            ExprKind::Binary(op, a, b) => {
                let (l, r) = if op.is_comparison() {
                    self.operands_with_hint(a, b, in_next, scope)
                } else {
                    (self.expr(a, in_next, scope), self.expr(b, in_next, scope))
                };
                let ((x, tx), (y, ty)) = (l?, r?);
                match op {
                    BinOp::And | BinOp::Or | BinOp::Implies | BinOp::Iff | BinOp::Xor => {
                        let mut ok = true;
                        for (t, s) in [(tx, a.span), (ty, b.span)] {
                            if t != Ty::Bool {
                                let tn = self.ty_name(t);
                                self.err(
                                    s,
                                    format!("`{}` needs booleans, found {tn}", op.symbol()),
                                );
                                ok = false;
                            }
                        }
                        if !ok {
                            return None;
                        }
                        let (x, y) = (Box::new(x), Box::new(y));
                        let r = match op {
                            BinOp::And => flatten(true, *x, *y),
                            BinOp::Or => flatten(false, *x, *y),
                            BinOp::Implies => Expr::Implies(x, y),
                            BinOp::Iff => Expr::Iff(x, y),
                            _ => Expr::Xor(x, y),
                        };
                        Some((r, Ty::Bool))
                    }
                    BinOp::Eq | BinOp::Ne => {
                        if !self.same_type(tx, ty, e.span) {
                            return None;
                        }
                        if let Some(v) = self.var_of_ast(a, scope) {
                            self.range_check_eq(v, b, e.span);
                        }
                        if let Some(v) = self.var_of_ast(b, scope) {
                            self.range_check_eq(v, a, e.span);
                        }
                        Some((self.equality(x, y, tx, *op == BinOp::Eq), Ty::Bool))
                    }
                    BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
                        // Integers, or two values of one enum (in declaration order).
                        let ordered = matches!((tx, ty), (Ty::Int, Ty::Int))
                            || matches!((tx, ty), (Ty::Enum(a), Ty::Enum(b)) if a == b);
                        if !ordered {
                            let (an, bn) = (self.ty_name(tx), self.ty_name(ty));
                            self.err(
                                e.span,
                                format!("`{}` compares integers or two values of one enum, found {an} and {bn}", op.symbol()),
                            );
                            return None;
                        }
                        let cop = match op {
                            BinOp::Lt => CmpOp::Lt,
                            BinOp::Le => CmpOp::Le,
                            BinOp::Gt => CmpOp::Gt,
                            _ => CmpOp::Ge,
                        };
                        Some((Expr::Cmp(cop, Box::new(x), Box::new(y)), Ty::Bool))
                    }
                    BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Mod | BinOp::Div => {
                        if tx != Ty::Int || ty != Ty::Int {
                            let (an, bn) = (self.ty_name(tx), self.ty_name(ty));
                            self.err(
                                e.span,
                                format!("`{}` needs integers, found {an} and {bn}", op.symbol()),
                            );
                            return None;
                        }
                        let r = match op {
                            BinOp::Add => Expr::Add(Box::new(x), Box::new(y)),
                            BinOp::Sub => Expr::Sub(Box::new(x), Box::new(y)),
                            BinOp::Mul => Expr::Mul(Box::new(x), Box::new(y)),
                            _ => self.division(*op == BinOp::Div, x, y, a.span, b.span)?,
                        };
                        Some((r, Ty::Int))
                    }
                }
            }
            ExprKind::In(a, set) => {
                let (x, tx) = self.expr(a, in_next, scope)?;
                let mut alts = Vec::new();
                let mut ok = true;
                for s in set {
                    let checked = match tx {
                        Ty::Enum(t) if self.is_shared_variant(s, scope) => {
                            self.expr_with_hint(s, t, in_next, scope)
                        }
                        _ => self.expr(s, in_next, scope),
                    };
                    match checked {
                        Some((y, ty)) if self.same_type(tx, ty, s.span) => {
                            if let Some(v) = self.var_of_ast(a, scope) {
                                self.range_check_eq(v, s, s.span);
                            }
                            alts.push(self.equality(x.clone(), y, tx, true));
                        }
                        _ => ok = false,
                    }
                }
                ok.then_some((Expr::Or(alts), Ty::Bool))
            }
            ExprKind::Match(scrut, arms) => self.match_expr(scrut, arms, e.span, in_next, scope),
            ExprKind::Call(f, args) => self.call(f, args, e.span, in_next, scope),
            ExprKind::Index(..) => self.index_expr(e, in_next, scope),
            ExprKind::Array(_) => {
                self.err(
                    e.span,
                    "an array value `[..]` is not a scalar: use it as an array define's body, an array variable's initial value or an operand of `==` with an array",
                );
                None
            }
            ExprKind::Quant {
                q,
                var,
                lo,
                hi,
                body,
            } => self.quantifier(*q, var, lo, hi, body, e.span, in_next, scope),
        }
    }

    /// Whether `e` is a variable or an element of an array variable, by its own name (not a
    /// define or a bound name).
    pub(super) fn names_declared_var(&self, e: &ast::Expr, scope: &Scope) -> bool {
        match &e.kind {
            ExprKind::Path(p) if p.len() == 1 => {
                let n = &p[0].name;
                !scope.contains_key(n)
                    && (self.var_index.contains_key(n) || self.arrays.contains_key(n))
            }
            ExprKind::Index(a, _) => self.names_declared_var(a, scope),
            _ => false,
        }
    }

    /// `x / y` (`div`, rounding toward zero) or `x % y` (the non-negative remainder, which
    /// needs a positive divisor), lowered to what the encoder reads: `%` by a positive
    /// constant stays `%`; a division by a constant becomes a chain of `ite`s over the
    /// intervals of `x` with one quotient each; a variable divisor is split over its values.
    pub(super) fn division(
        &mut self,
        div: bool,
        x: Expr,
        y: Expr,
        xs: Span,
        ys: Span,
    ) -> Option<Expr> {
        let sym = if div { "/" } else { "%" };
        if let Expr::Int(k) = y {
            if !div {
                if k <= 0 {
                    self.err(ys, "the divisor of `%` must be positive");
                    return None;
                }
                return Some(match x {
                    Expr::Int(v) => Expr::Int(v.rem_euclid(k)),
                    x => Expr::Mod(Box::new(x), k),
                });
            }
            if k == 0 {
                self.err(ys, "division by zero");
                return None;
            }
            if let Expr::Int(v) = x {
                return Some(Expr::Int(v / k));
            }
            let Some((lo, hi)) = self.int_bounds(&x).filter(|(lo, hi)| hi - lo <= 1 << 16) else {
                self.err(
                    xs,
                    "the dividend of `/` has too many possible values (at most 65537)",
                );
                return None;
            };
            // The quotient is monotone in `x`: one interval of `x` per quotient, in order.
            let mut cuts: Vec<(i128, i64)> = Vec::new(); // (last x of the interval, quotient)
            for v in lo..=hi {
                let q = (v / k as i128) as i64;
                match cuts.last_mut() {
                    Some((last, lq)) if *lq == q => *last = v,
                    _ => cuts.push((v, q)),
                }
            }
            let (_, top) = cuts.pop()?;
            let mut r = Expr::Int(top);
            for (last, q) in cuts.into_iter().rev() {
                r = ite(cmp(CmpOp::Le, &x, last as i64), Expr::Int(q), r);
            }
            return Some(r);
        }
        let Some((lo, hi)) = self.int_bounds(&y).filter(|(lo, hi)| hi - lo <= 4096) else {
            self.err(
                ys,
                format!("the divisor of `{sym}` has too many possible values (at most 4097)"),
            );
            return None;
        };
        if lo <= 0 && (!div || hi >= 0) {
            let need = if div {
                "cannot be 0"
            } else {
                "must be positive"
            };
            self.err(
                ys,
                format!("the divisor of `{sym}` {need}, but it ranges over {lo}..={hi}"),
            );
            return None;
        }
        // `ite(y == v1, x op v1, ite(y == v2, x op v2, .. x op vn))`.
        let mut r: Option<Expr> = None;
        for v in (lo..=hi).rev() {
            let v = v as i64;
            if div && v == 0 {
                continue;
            }
            let q = self.division(div, x.clone(), Expr::Int(v), xs, ys)?;
            r = Some(match r {
                None => q,
                Some(rest) => ite(cmp(CmpOp::Eq, &y, v), q, rest),
            });
        }
        r
    }

    /// Whether `e` is a bare name that only a variant of several enums can mean (no
    /// variable, define, constant or parameter has it).
    pub(super) fn is_shared_variant(&self, e: &ast::Expr, scope: &Scope) -> bool {
        let ExprKind::Path(p) = &e.kind else {
            return false;
        };
        let [id] = p.as_slice() else {
            return false;
        };
        let n = &id.name;
        !scope.contains_key(n)
            && !self.var_index.contains_key(n)
            && !self.arrays.contains_key(n)
            && !self.defines.contains_key(n)
            && !self.consts.contains_key(n)
            && self.enums.iter().filter(|t| t.variants.contains(n)).count() > 1
    }

    /// [`Checker::expr`] of `e`, reading a shared bare variant as one of enum `t`.
    pub(super) fn expr_with_hint(
        &mut self,
        e: &ast::Expr,
        t: usize,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        let saved = self.enum_hint.replace(t);
        let r = self.expr(e, in_next, scope);
        self.enum_hint = saved;
        r
    }

    /// The two operands of a comparison; a shared bare variant on one side takes its enum
    /// from the other side's type.
    #[allow(clippy::type_complexity)]
    pub(super) fn operands_with_hint(
        &mut self,
        a: &ast::Expr,
        b: &ast::Expr,
        in_next: bool,
        scope: &Scope,
    ) -> (Option<(Expr, Ty)>, Option<(Expr, Ty)>) {
        if self.is_shared_variant(a, scope) && !self.is_shared_variant(b, scope) {
            let r = self.expr(b, in_next, scope);
            let l = match r {
                Some((_, Ty::Enum(t))) => self.expr_with_hint(a, t, in_next, scope),
                _ => self.expr(a, in_next, scope),
            };
            return (l, r);
        }
        let l = self.expr(a, in_next, scope);
        let r = match l {
            Some((_, Ty::Enum(t))) if self.is_shared_variant(b, scope) => {
                self.expr_with_hint(b, t, in_next, scope)
            }
            _ => self.expr(b, in_next, scope),
        };
        (l, r)
    }

    pub(super) fn match_expr(
        &mut self,
        scrut: &ast::Expr,
        arms: &[(Option<Vec<Ident>>, ast::Expr)],
        span: Span,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        let (s, ts) = self.expr(scrut, in_next, scope)?;
        let mut cases: Vec<(Option<i64>, Expr, Ty, Span)> = Vec::new();
        let mut seen: HashMap<i64, Span> = HashMap::new();
        let mut ok = true;
        let mut has_default = false;
        for (pat, body) in arms {
            let value = match pat {
                None => {
                    has_default = true;
                    None
                }
                Some(p) => {
                    let v = self.pattern_value(p, ts);
                    let range = match self
                        .var_of_ast(scrut, scope)
                        .map(|(x, _)| self.vars[x].domain.clone())
                    {
                        Some(Domain::Int { lo, hi }) => Some((lo, hi)),
                        _ => None,
                    };
                    match v {
                        Some(v) if range.is_some_and(|(lo, hi)| v < lo || v > hi) => {
                            let (lo, hi) = range.unwrap();
                            self.err(
                                p[0].span,
                                format!("pattern {v} is out of the range {lo}..={hi}"),
                            );
                            ok = false;
                            None
                        }
                        Some(v) => {
                            let psp = p[0].span;
                            if let Some(prev) = seen.insert(v, psp) {
                                self.diags.push(
                                    Diagnostic::error(psp, "this pattern is already covered")
                                        .with_note("by this arm", Some(prev)),
                                );
                                ok = false;
                            }
                            Some(v)
                        }
                        None => {
                            ok = false;
                            None
                        }
                    }
                }
            };
            if has_default && pat.is_some() {
                self.err(body.span, "arms after `_ =>` are unreachable");
                ok = false;
            }
            match self.expr(body, in_next, scope) {
                Some((x, t)) => cases.push((value, x, t, body.span)),
                None => ok = false,
            }
        }
        if !ok {
            return None;
        }
        let rty = cases[0].2;
        for (_, _, t, sp) in &cases[1..] {
            if !self.same_type(rty, *t, *sp) {
                return None;
            }
        }
        if !has_default {
            let all: Vec<i64> = match ts {
                Ty::Enum(e) => (0..self.enums[e].variants.len() as i64).collect(),
                Ty::Bool => vec![0, 1],
                Ty::Int => match self
                    .var_of_ast(scrut, scope)
                    .map(|(v, _)| self.vars[v].domain.clone())
                {
                    Some(Domain::Int { lo, hi }) if hi.abs_diff(lo) < 4096 => (lo..=hi).collect(),
                    _ => {
                        self.err(
                            span,
                            "a `match` on an integer expression needs a `_ =>` arm",
                        );
                        return None;
                    }
                },
            };
            let missing: Vec<String> = all
                .iter()
                .filter(|v| !seen.contains_key(v))
                .map(|v| match ts {
                    Ty::Enum(e) => self.enums[e].variants[*v as usize].clone(),
                    Ty::Bool => (*v != 0).to_string(),
                    Ty::Int => v.to_string(),
                })
                .collect();
            if !missing.is_empty() {
                self.err(
                    span,
                    format!("non-exhaustive `match`: missing {}", missing.join(", ")),
                );
                return None;
            }
        }
        // Build an if-then-else chain; the last arm needs no test. It nests one level per
        // arm and copies the scrutinee into each test.
        let copies = cases
            .len()
            .saturating_mul(measure(&s, MAX_EXPANSION_DEPTH).unwrap_or(1));
        if !self.within_limits(span, cases.len(), copies) {
            return None;
        }
        let mut it = cases.into_iter().rev();
        let (_, mut acc, _, _) = it.next().unwrap();
        for (v, x, _, _) in it {
            let v = v.expect("a default arm is last");
            let test = match ts {
                Ty::Bool => {
                    if v != 0 {
                        s.clone()
                    } else {
                        Expr::Not(Box::new(s.clone()))
                    }
                }
                _ => Expr::Cmp(CmpOp::Eq, Box::new(s.clone()), Box::new(Expr::Int(v))),
            };
            acc = Expr::Ite(Box::new(test), Box::new(x), Box::new(acc));
        }
        Some((acc, rty))
    }

    pub(super) fn pattern_value(&mut self, p: &[Ident], ts: Ty) -> Option<i64> {
        match ts {
            Ty::Enum(e) => {
                let id = if p.len() == 2 {
                    if p[0].name != self.enums[e].name {
                        let en = self.enums[e].name.clone();
                        self.err(p[0].span, format!("expected a variant of `{en}`"));
                        return None;
                    }
                    &p[1]
                } else {
                    &p[0]
                };
                self.variant_of(e, id).map(|i| i as i64)
            }
            Ty::Int => match p[0].name.parse::<i64>() {
                Ok(v) if p.len() == 1 => Some(v),
                _ => match self.consts.get(&p[0].name) {
                    Some((ConstVal::Int(i), _)) if p.len() == 1 => Some(*i),
                    _ => {
                        self.err(p[0].span, "expected an integer pattern");
                        None
                    }
                },
            },
            Ty::Bool => match p[0].name.as_str() {
                "true" => Some(1),
                "false" => Some(0),
                _ => {
                    self.err(p[0].span, "expected `true` or `false`");
                    None
                }
            },
        }
    }
}

/// `a & b` (or `a | b`) as one n-ary node: chains stay flat however they were parenthesized.
pub(super) fn flatten(and: bool, a: Expr, b: Expr) -> Expr {
    let mut items = Vec::new();
    for e in [a, b] {
        match (and, e) {
            (true, Expr::And(v)) | (false, Expr::Or(v)) => items.extend(v),
            (_, e) => items.push(e),
        }
    }
    if and {
        Expr::And(items)
    } else {
        Expr::Or(items)
    }
}
