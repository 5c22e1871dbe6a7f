//! Arrays, indexing, aggregates and quantifiers (`docs/language.md` §5a and §9).
//!
//! An array variable `x: [T; N]` becomes `N` scalar variables `x[0]` .. `x[N-1]` (row-major
//! for `[[T; C]; R]`: `x[0][0]`, `x[0][1]`, ..), consecutive in [`crate::core::Spec::vars`] and listed in
//! [`crate::core::Spec::arrays`]. Everything else is lowered here, over those elements:
//!
//! * `x[k]` with a constant `k` is the element (an index outside the array is an error);
//!   with a computed `k` it selects by cases, a balanced `ite` tree over the values `k` can
//!   take, **clamped**: a value below 0 reads `x[0]`, one above `N-1` reads `x[N-1]`;
//! * `all`, `any`, `count`, `sum`, `min`, `max` of an array fold its elements (`count` and
//!   `sum` as balanced sums, `min` and `max` as balanced `ite` trees);
//! * `forall`, `exists`, `sum` and `count` over `lo..=hi` instantiate their body once per
//!   value, with the bound variable replaced by the value;
//! * `a == b` and `a != b` on arrays of one shape compare element by element;
//! * `[a, b, c]` is an array value (a define's body, an initial value, an operand of `==`).
//!
//! Arrays have at most [`MAX_ELEMENTS`] elements and a quantifier's range spans at most
//! [`MAX_RANGE`] (`hi - lo`); every element and instance counts against the machine's
//! expansion budget.

use super::checker::{
    is_constant, measure, ty_of_domain, Arr, ArrayInfo, Binding, Checker, Ctx, Param, Scope, Src,
    Ty, MAX_EXPANSION_DEPTH,
};
use super::consts::ConstVal;
use crate::ast::{self, ExprKind, Ident, Quantifier, TypeExpr, VarKind};
use crate::core::{self, ClauseKind, CmpOp, Domain, Expr};
use crate::diag::Span;

/// The built-in functions over arrays that are not also functions of two integers (`min` and
/// `max` are, and are reserved as such); defines may not take these names.
pub(super) const AGGREGATES: &[&str] = &["all", "any", "count", "sum"];

/// The most elements an array may have.
pub(super) const MAX_ELEMENTS: usize = 4096;

/// The widest range of a quantifier, `hi - lo` (so at most 4097 values, as Spectra's
/// `Int(0..4096)`).
pub(super) const MAX_RANGE: usize = 4096;

impl Arr {}

/// `[bool; 4]`, `[[0..=3; 3]; 2]`: a shape for messages.
fn shape(dims: &[usize]) -> String {
    match dims {
        [] => "a single value".into(),
        [n] => format!("{n} elements"),
        _ => dims
            .iter()
            .map(|d| d.to_string())
            .collect::<Vec<_>>()
            .join("x"),
    }
}

fn ite(c: Expr, a: Expr, b: Expr) -> Expr {
    Expr::Ite(Box::new(c), Box::new(a), Box::new(b))
}

/// The conjunction (`and`) or disjunction of `terms`, as the parser and checker build one
/// from `a & b & ..`: nested ones merged, one term alone, none `true` (`false`). So an
/// unrolled quantifier is the expression its unrolled text gives.
fn junction(and: bool, terms: Vec<Expr>) -> Expr {
    let mut items = Vec::with_capacity(terms.len());
    for t in terms {
        match (and, t) {
            (true, Expr::And(v)) | (false, Expr::Or(v)) => items.extend(v),
            (_, t) => items.push(t),
        }
    }
    match items.len() {
        0 => Expr::Bool(and),
        1 => items.pop().expect("one term"),
        _ if and => Expr::And(items),
        _ => Expr::Or(items),
    }
}

/// `xs[0] + xs[1] + ..` as a balanced tree (`0` when empty).
fn balanced_add(mut xs: Vec<Expr>) -> Expr {
    match xs.len() {
        0 => Expr::Int(0),
        1 => xs.pop().expect("one term"),
        n => {
            let right = xs.split_off(n / 2);
            Expr::Add(Box::new(balanced_add(xs)), Box::new(balanced_add(right)))
        }
    }
}

/// The smallest (`op` is `<=`) or largest (`>=`) of `xs`, as a balanced `ite` tree.
fn balanced_pick(xs: &[Expr], op: CmpOp) -> Expr {
    if xs.len() == 1 {
        return xs[0].clone();
    }
    let (l, r) = xs.split_at(xs.len() / 2);
    let (a, b) = (balanced_pick(l, op), balanced_pick(r, op));
    ite(
        Expr::Cmp(op, Box::new(a.clone()), Box::new(b.clone())),
        a,
        b,
    )
}

/// The element of `elems[lo..=hi]` (each a row of `stride` values; `j` picks the value in
/// the row) that the index `ix` selects, clamped to `lo` and `hi`: a balanced `ite` tree.
fn select_by_cases(
    ix: &Expr,
    elems: &[Expr],
    stride: usize,
    j: usize,
    lo: usize,
    hi: usize,
) -> Expr {
    if lo == hi {
        return elems[lo * stride + j].clone();
    }
    let mid = lo + (hi - lo) / 2;
    ite(
        Expr::Cmp(
            CmpOp::Le,
            Box::new(ix.clone()),
            Box::new(Expr::Int(mid as i64)),
        ),
        select_by_cases(ix, elems, stride, j, lo, mid),
        select_by_cases(ix, elems, stride, j, mid + 1, hi),
    )
}

impl Checker<'_> {
    /// A variable's type: the scalar domain and, for an array, its dimensions (outermost
    /// first; empty for a scalar).
    pub(super) fn resolve_var_type(&mut self, t: &TypeExpr) -> Option<(Domain, Vec<usize>)> {
        let mut dims = Vec::new();
        let mut t = t;
        let whole = t.span();
        while let TypeExpr::Array(elem, len, _) = t {
            let n = self.const_int(len)?;
            if n < 1 {
                self.err(
                    len.span,
                    format!("an array has at least one element; this length is {n}"),
                );
                return None;
            }
            if n > MAX_ELEMENTS as i64 {
                self.err(
                    len.span,
                    format!("an array has at most {MAX_ELEMENTS} elements; this length is {n}"),
                );
                return None;
            }
            dims.push(n as usize);
            t = elem;
        }
        let total = dims.iter().try_fold(1usize, |acc, d| acc.checked_mul(*d));
        if total.is_none_or(|n| n > MAX_ELEMENTS) {
            self.err(
                whole,
                format!(
                    "an array has at most {MAX_ELEMENTS} elements; this one has {}",
                    shape(&dims)
                ),
            );
            return None;
        }
        let domain = self.resolve_type(t)?;
        Some((domain, dims))
    }

    /// [`Checker::within_limits`] for nodes that arrays unroll to.
    fn unroll_limits(&mut self, span: Span, depth: usize, nodes: usize) -> bool {
        self.unrolling += 1;
        let ok = self.within_limits(span, depth, nodes);
        self.unrolling -= 1;
        ok
    }

    /// Declares the array variable `v` and its elements.
    pub(super) fn declare_array(
        &mut self,
        v: &ast::VarDecl,
        kind: VarKind,
        domain: Domain,
        dims: Vec<usize>,
    ) {
        if let Some((_, sp)) = &v.sense {
            self.err(
                *sp,
                format!(
                    "`#[sense(..)]` computes one input; `{}` is an array (sense scalar inputs instead)",
                    v.name.name
                ),
            );
        }
        let first = self.vars.len();
        let info = core::ArrayVar {
            name: v.name.name.clone(),
            dims: dims.clone(),
            first,
            span: v.name.span,
        };
        for k in 0..info.len() {
            self.vars.push(core::Var {
                name: core::ArrayVar::element_name(&v.name.name, &info.indices(k)),
                owner: if kind == VarKind::Env {
                    core::Owner::Env
                } else {
                    core::Owner::Sys
                },
                domain: domain.clone(),
                hidden: kind == VarKind::Aux,
                span: v.name.span,
                sense: None,
            });
        }
        self.arrays.insert(
            v.name.name.clone(),
            ArrayInfo {
                dims,
                first,
                ty: ty_of_domain(&domain),
            },
        );
        self.array_list.push(info);
    }

    /// `x: [T; N] = e`: an initial clause, element by element (`e` an array of the same
    /// shape, or one value for every element).
    pub(super) fn array_init(&mut self, v: &ast::VarDecl, init: &ast::Expr, kind: ClauseKind) {
        let name = &v.name.name;
        let target = self.array_var(name, false, v.name.span);
        let empty = Scope::new();
        let expr = if self.array_rank(init, &empty, 0) > 0 {
            let Some(value) = self.array_of(init, false, &empty) else {
                return;
            };
            self.elementwise(true, target, value, init.span)
        } else {
            let Some((x, t)) = self.expr(init, false, &empty) else {
                return;
            };
            if !self.same_type(target.ty, t, init.span) {
                return;
            }
            let elems = self.elements(&target);
            Some(junction(
                true,
                elems
                    .into_iter()
                    .map(|e| self.equality(e, x.clone(), t, true))
                    .collect(),
            ))
        };
        if let Some(expr) = expr {
            self.clauses.push(core::Clause {
                kind,
                label: None,
                span: v.name.span.join(init.span),
                expr,
                generated: false,
            });
        }
    }

    fn array_var(&self, name: &str, next: bool, span: Span) -> Arr {
        let info = &self.arrays[name];
        Arr {
            dims: info.dims.clone(),
            ty: info.ty,
            src: Src::Vars {
                first: info.first,
                next,
            },
            name: if next {
                format!("next({name})")
            } else {
                name.to_string()
            },
            span,
        }
    }

    /// How many array dimensions `e` has (0: a single value), judged from its form: an
    /// array variable, a row of one, an array define, `next` of one, `[..]`.
    pub(super) fn array_rank(&self, e: &ast::Expr, scope: &Scope, depth: usize) -> usize {
        self.rank_in(
            e,
            &|n| {
                scope
                    .get(n)
                    .map(|b| b.arr.as_ref().map_or(0, |a| a.dims.len()))
            },
            depth,
        )
    }

    /// `local(name)`: the rank of a name bound in the scope (a parameter or loop value),
    /// which hides any variable or define of that name.
    fn rank_in(&self, e: &ast::Expr, local: &dyn Fn(&str) -> Option<usize>, depth: usize) -> usize {
        if depth > 64 {
            return 0;
        }
        match &e.kind {
            ExprKind::Array(items) => {
                1 + items
                    .first()
                    .map_or(0, |i| self.rank_in(i, local, depth + 1))
            }
            ExprKind::Path(p) if p.len() == 1 => {
                let n = &p[0].name;
                if let Some(rank) = local(n) {
                    rank
                } else if let Some(a) = self.arrays.get(n) {
                    a.dims.len()
                } else if self.var_index.contains_key(n) {
                    0
                } else {
                    match self.defines.get(n) {
                        Some(d) if d.params.is_empty() => {
                            self.rank_in(&d.ast.body, &|_| None, depth + 1)
                        }
                        _ => 0,
                    }
                }
            }
            ExprKind::Call(f, args) if f.name == "next" && args.len() == 1 => {
                self.rank_in(&args[0], local, depth + 1)
            }
            ExprKind::Call(f, _) => match self.defines.get(&f.name) {
                Some(d) => {
                    let local =
                        |n: &str| d.params.iter().find(|p| p.name == n).map(|p| p.dims.len());
                    self.rank_in(&d.ast.body, &local, depth + 1)
                }
                None => 0,
            },
            ExprKind::Index(b, _) => self.rank_in(b, local, depth + 1).saturating_sub(1),
            _ => 0,
        }
    }

    /// Checks an expression that must be an array.
    pub(super) fn array_of(&mut self, e: &ast::Expr, in_next: bool, scope: &Scope) -> Option<Arr> {
        if !self.within_limits(e.span, 1, 1) {
            return None;
        }
        self.depth += 1;
        let r = self.array_of_inner(e, in_next, scope);
        self.depth -= 1;
        r
    }

    fn array_of_inner(&mut self, e: &ast::Expr, in_next: bool, scope: &Scope) -> Option<Arr> {
        match &e.kind {
            ExprKind::Path(p)
                if p.len() == 1
                    && matches!(scope.get(&p[0].name), Some(Binding { arr: Some(_), .. })) =>
            {
                let Some(Binding { arr: Some(a), .. }) = scope.get(&p[0].name) else {
                    return None;
                };
                let mut a = a.clone();
                if in_next {
                    // The argument was taken at the current step: one step later.
                    a.src = match a.src {
                        Src::Vars { next: true, .. } => {
                            self.err(e.span, "`next` cannot be nested");
                            return None;
                        }
                        Src::Vars { first, .. } => Src::Vars { first, next: true },
                        Src::Exprs(xs) => {
                            if xs.iter().any(|x| x.mentions_next()) {
                                self.err(e.span, "`next` cannot be nested");
                                return None;
                            }
                            Src::Exprs(xs.iter().map(|x| self.shift_next(x, e.span)).collect())
                        }
                    };
                    a.name = format!("next({})", a.name);
                }
                Some(a)
            }
            ExprKind::Path(p) if p.len() == 1 && !scope.contains_key(&p[0].name) => {
                let n = &p[0].name;
                if self.arrays.contains_key(n) {
                    return Some(self.array_var(n, in_next, e.span));
                }
                if self.defines.contains_key(n) {
                    return self.expand_define_array(&p[0], &[], e.span, in_next, scope, false);
                }
                if self.var_index.contains_key(n) || self.consts.contains_key(n) {
                    self.err(e.span, format!("`{n}` is not an array"));
                } else {
                    self.err(e.span, format!("unknown name `{n}`"));
                }
                None
            }
            ExprKind::Call(f, args) if f.name == "next" => {
                if args.len() != 1 {
                    self.err(e.span, "`next` takes one argument");
                    return None;
                }
                if in_next {
                    self.err(e.span, "`next` cannot be nested");
                    return None;
                }
                self.array_of(&args[0], true, scope)
            }
            ExprKind::Call(f, args) if self.defines.contains_key(&f.name) => {
                self.expand_define_array(f, args, e.span, in_next, scope, true)
            }
            ExprKind::Index(b, i) => {
                let base = self.array_of(b, in_next, scope)?;
                if base.dims.len() < 2 {
                    self.err(
                        e.span,
                        format!(
                            "`{}` has one dimension: its elements are single values, not arrays",
                            base.name
                        ),
                    );
                    return None;
                }
                self.select(base, i, in_next, scope)
            }
            ExprKind::Array(items) => self.array_value(items, e.span, in_next, scope),
            _ => {
                self.err(
                    e.span,
                    "expected an array: an array variable, a row `grid[i]` of a multi-dimensional array, an array define or `[a, b, ..]`",
                );
                None
            }
        }
    }

    /// `[a, b, c]`: single values of one type, or arrays of one shape (the rows).
    fn array_value(
        &mut self,
        items: &[ast::Expr],
        span: Span,
        in_next: bool,
        scope: &Scope,
    ) -> Option<Arr> {
        if items.is_empty() {
            self.err(span, "an array value needs at least one element");
            return None;
        }
        if items.len() > MAX_ELEMENTS {
            self.err(
                span,
                format!(
                    "an array has at most {MAX_ELEMENTS} elements; this one has {}",
                    items.len()
                ),
            );
            return None;
        }
        let nested = self.array_rank(&items[0], scope, 0) > 0;
        let mut elems = Vec::new();
        let mut ty = None;
        let mut inner_dims: Option<Vec<usize>> = None;
        let mut ok = true;
        for it in items {
            let (t, dims) = if nested {
                let Some(row) = self.array_of(it, in_next, scope) else {
                    ok = false;
                    continue;
                };
                elems.extend(self.elements(&row));
                (row.ty, row.dims)
            } else {
                let Some((x, t)) = self.expr(it, in_next, scope) else {
                    ok = false;
                    continue;
                };
                elems.push(x);
                (t, Vec::new())
            };
            match (&ty, &inner_dims) {
                (Some(t0), Some(d0)) => {
                    if !self.same_type(*t0, t, it.span) {
                        ok = false;
                    } else if *d0 != dims {
                        self.err(
                            it.span,
                            format!(
                                "the rows of an array value must have one shape: {} vs {}",
                                shape(d0),
                                shape(&dims)
                            ),
                        );
                        ok = false;
                    }
                }
                _ => {
                    ty = Some(t);
                    inner_dims = Some(dims);
                }
            }
        }
        if !ok {
            return None;
        }
        let mut dims = vec![items.len()];
        dims.extend(inner_dims.unwrap_or_default());
        if dims.iter().product::<usize>() > MAX_ELEMENTS {
            self.err(
                span,
                format!(
                    "an array has at most {MAX_ELEMENTS} elements; this one has {}",
                    shape(&dims)
                ),
            );
            return None;
        }
        Some(Arr {
            dims,
            ty: ty?,
            src: Src::Exprs(elems),
            name: "the array value".into(),
            span,
        })
    }

    /// The elements of `a`, row-major, with their uses recorded (for a whole array of
    /// variables, once, under the array's name).
    fn elements(&mut self, a: &Arr) -> Vec<Expr> {
        let n = a.len();
        match &a.src {
            Src::Exprs(xs) => xs.clone(),
            Src::Vars { first, next } => {
                let (first, next) = (*first, *next);
                if !self.unroll_limits(a.span, 0, n) {
                    return (first..first + n)
                        .map(|var| Expr::Var { var, next })
                        .collect();
                }
                if n == 1 {
                    self.use_var(first, next, a.span);
                } else {
                    let shown = a.name.trim_start_matches("next(").trim_end_matches(')');
                    let shown = shown.to_string();
                    self.use_var_as(first, next, a.span, &shown);
                    for v in first + 1..first + n {
                        self.used.insert(v);
                    }
                }
                (first..first + n)
                    .map(|var| Expr::Var { var, next })
                    .collect()
            }
        }
    }

    /// `base[i]`: a row of `base` (or, for one dimension, an array of one element).
    fn select(&mut self, base: Arr, i: &ast::Expr, in_next: bool, scope: &Scope) -> Option<Arr> {
        let at = i.span;
        let (ix, t) = self.expr(i, in_next, scope)?;
        if t != Ty::Int {
            let tn = self.ty_name(t);
            self.err(at, format!("an array index must be an integer, found {tn}"));
            return None;
        }
        let n = base.dims[0];
        let rest: Vec<usize> = base.dims[1..].to_vec();
        let stride: usize = rest.iter().product();
        if is_constant(&ix) {
            let k = match ix.try_eval(&[], &[]) {
                Some(k) if (0..n as i64).contains(&k) => k as usize,
                Some(k) if self.placeholders => k.clamp(0, n as i64 - 1) as usize,
                Some(k) => {
                    self.err(
                        at,
                        format!(
                            "index {k} is out of the range 0..={} of `{}`",
                            n - 1,
                            base.name
                        ),
                    );
                    return None;
                }
                None => {
                    self.err(at, "constant overflows");
                    return None;
                }
            };
            let name = format!("{}[{k}]", base.name);
            let src = match base.src {
                Src::Vars { first, next } => Src::Vars {
                    first: first + k * stride,
                    next,
                },
                Src::Exprs(xs) => Src::Exprs(xs[k * stride..(k + 1) * stride].to_vec()),
            };
            return Some(Arr {
                dims: rest,
                ty: base.ty,
                src,
                name,
                span: base.span.join(at),
            });
        }
        // A computed index: by cases over the values it can take, clamped to the array.
        let (blo, bhi) = self
            .int_bounds(&ix)
            .unwrap_or((i64::MIN as i128, i64::MAX as i128));
        let top = n as i128 - 1;
        let lo = blo.clamp(0, top) as usize;
        let hi = bhi.clamp(0, top) as usize;
        let cases = hi - lo + 1;
        let copies = cases
            .saturating_mul(stride)
            .saturating_mul(measure(&ix, MAX_EXPANSION_DEPTH).unwrap_or(1) + 2);
        let levels = usize::BITS as usize - cases.leading_zeros() as usize + 1;
        if !self.unroll_limits(at, levels, copies) {
            return None;
        }
        let elems = self.elements(&base);
        let values = (0..stride)
            .map(|j| select_by_cases(&ix, &elems, stride, j, lo, hi))
            .collect();
        Some(Arr {
            dims: rest,
            ty: base.ty,
            src: Src::Exprs(values),
            name: format!("{}[..]", base.name),
            span: base.span.join(at),
        })
    }

    /// The values an integer expression can take, as a range (`None` when unknown).
    pub(super) fn int_bounds(&self, e: &Expr) -> Option<(i128, i128)> {
        let b = |x: &Expr| self.int_bounds(x);
        Some(match e {
            Expr::Int(c) => (*c as i128, *c as i128),
            Expr::Var { var, .. } => match &self.vars[*var].domain {
                Domain::Bool => (0, 1),
                Domain::Int { lo, hi } => (*lo as i128, *hi as i128),
                Domain::Enum(en) => (0, self.enums[*en].variants.len() as i128 - 1),
            },
            Expr::Add(x, y) => {
                let ((a, c), (d, f)) = (b(x)?, b(y)?);
                (a.checked_add(d)?, c.checked_add(f)?)
            }
            Expr::Sub(x, y) => {
                let ((a, c), (d, f)) = (b(x)?, b(y)?);
                (a.checked_sub(f)?, c.checked_sub(d)?)
            }
            Expr::Mul(x, y) => {
                let ((a, c), (d, f)) = (b(x)?, b(y)?);
                let ps = [
                    a.checked_mul(d)?,
                    a.checked_mul(f)?,
                    c.checked_mul(d)?,
                    c.checked_mul(f)?,
                ];
                (*ps.iter().min()?, *ps.iter().max()?)
            }
            Expr::Mod(_, k) => (0, *k as i128 - 1),
            Expr::Ite(_, x, y) => {
                let ((a, c), (d, f)) = (b(x)?, b(y)?);
                (a.min(d), c.max(f))
            }
            _ => return None,
        })
    }

    /// `a[i]` as a single value.
    pub(super) fn index_expr(
        &mut self,
        e: &ast::Expr,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        let ExprKind::Index(b, i) = &e.kind else {
            unreachable!("called on an index");
        };
        let base = self.array_of(b, in_next, scope)?;
        let sel = self.select(base, i, in_next, scope)?;
        if !sel.dims.is_empty() {
            self.err(
                e.span,
                format!(
                    "`{}` is a row of {}, not a single value: index it again or aggregate it (`all`, `any`, `count`, `sum`, `min`, `max`)",
                    sel.name,
                    shape(&sel.dims)
                ),
            );
            return None;
        }
        let ty = sel.ty;
        let x = self.elements(&sel).pop()?;
        Some((x, ty))
    }

    /// `all(x)`, `any(x)`, `count(x)`, `sum(x)`, `min(x)`, `max(x)`.
    pub(super) fn aggregate(
        &mut self,
        f: &Ident,
        args: &[ast::Expr],
        span: Span,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        let name = f.name.as_str();
        if args.len() != 1 {
            self.err(span, format!("`{name}` takes one array: `{name}(x)`"));
            return None;
        }
        let a = self.array_of(&args[0], in_next, scope)?;
        let want = match name {
            "all" | "any" | "count" => Ty::Bool,
            _ => Ty::Int,
        };
        if a.ty != want {
            let plural = |c: &Self, t: Ty| match t {
                Ty::Bool => "booleans".to_string(),
                Ty::Int => "integers".to_string(),
                Ty::Enum(_) => format!("{} values", c.ty_name(t)),
            };
            let (w, g) = (plural(self, want), plural(self, a.ty));
            let hint = match (name, a.ty) {
                ("sum", Ty::Bool) => "; `count(x)` counts the true elements",
                ("count", Ty::Int) => "; `sum(x)` adds integers",
                _ => "",
            };
            self.err(
                args[0].span,
                format!("`{name}` needs an array of {w}, found an array of {g}{hint}"),
            );
            return None;
        }
        let n = a.len();
        let xs = self.elements(&a);
        let r = match name {
            "all" => junction(true, xs),
            "any" => junction(false, xs),
            "count" => balanced_add(
                xs.into_iter()
                    .map(|x| ite(x, Expr::Int(1), Expr::Int(0)))
                    .collect(),
            ),
            "sum" => balanced_add(xs),
            _ => {
                // A balanced tree of pairwise `ite`s: each level copies its operands twice.
                let levels = 2 * (usize::BITS as usize - n.leading_zeros() as usize);
                if !self.unroll_limits(span, levels, n.saturating_mul(n).saturating_mul(2)) {
                    return None;
                }
                let op = if name == "min" { CmpOp::Le } else { CmpOp::Ge };
                balanced_pick(&xs, op)
            }
        };
        let ty = if matches!(name, "all" | "any") {
            Ty::Bool
        } else {
            Ty::Int
        };
        Some((r, ty))
    }

    /// `forall i in lo..=hi { body }` and the other quantifiers.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn quantifier(
        &mut self,
        q: Quantifier,
        var: &Ident,
        lo: &ast::Expr,
        hi: &ast::Expr,
        body: &ast::Expr,
        span: Span,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        let kw = q.keyword();
        let n = &var.name;
        if scope.contains_key(n)
            || self.var_index.contains_key(n)
            || self.arrays.contains_key(n)
            || self.defines.contains_key(n)
            || self.consts.contains_key(n)
        {
            self.err(
                var.span,
                format!("the variable `{n}` of `{kw}` shadows another name"),
            );
            return None;
        }
        let saved = self.ctx;
        self.ctx = Ctx::Free;
        let l = self.quant_bound(q, lo, scope);
        let h = self.quant_bound(q, hi, scope);
        self.ctx = saved;
        let (l, h) = (l?, h?);
        let count = (h as i128 - l as i128 + 1).max(0);
        if count > MAX_RANGE as i128 + 1 {
            self.err(
                span,
                format!(
                    "a quantifier ranges over 1 to {} values, or none (`lo > hi`); `{kw}` over {l}..={h} has {count}",
                    MAX_RANGE + 1
                ),
            );
            return None;
        }
        let want = match q {
            Quantifier::Sum => Ty::Int,
            _ => Ty::Bool,
        };
        let mut terms = Vec::with_capacity(count as usize);
        // Running out of budget here is reported as unrolling (`Checker::within_limits`).
        self.unrolling += 1;
        let done = (|| {
            if count == 0 {
                return Some(());
            }
            for k in l..=h {
                let mut inner = scope.clone();
                inner.insert(
                    n.clone(),
                    Binding {
                        expr: Expr::Int(k),
                        ty: Ty::Int,
                        span: var.span,
                        arr: None,
                    },
                );
                let (x, t) = self.expr(body, in_next, &inner)?;
                if t != want {
                    let (w, g) = (self.ty_name(want), self.ty_name(t));
                    let w = if want == Ty::Bool {
                        "boolean".into()
                    } else {
                        w
                    };
                    self.err(
                        body.span,
                        format!("the body of `{kw}` must be {w}, found {g}"),
                    );
                    return None;
                }
                terms.push(x);
            }
            Some(())
        })();
        self.unrolling -= 1;
        done?;
        Some(match q {
            Quantifier::Forall => (junction(true, terms), Ty::Bool),
            Quantifier::Exists => (junction(false, terms), Ty::Bool),
            Quantifier::Sum => (balanced_add(terms), Ty::Int),
            Quantifier::Count => (
                balanced_add(
                    terms
                        .into_iter()
                        .map(|x| ite(x, Expr::Int(1), Expr::Int(0)))
                        .collect(),
                ),
                Ty::Int,
            ),
        })
    }

    /// A bound of a quantifier's range: a constant integer.
    fn quant_bound(&mut self, q: Quantifier, b: &ast::Expr, scope: &Scope) -> Option<i64> {
        let (x, t) = self.expr(b, false, scope)?;
        if t != Ty::Int || !is_constant(&x) {
            self.err(
                b.span,
                format!(
                    "the bounds of `{}` must be constant integers (literals, constants, loop values)",
                    q.keyword()
                ),
            );
            return None;
        }
        match x.try_eval(&[], &[]) {
            Some(v) => Some(v),
            None => {
                self.err(b.span, "constant overflows");
                None
            }
        }
    }

    /// `a == b` (`eq`) or `a != b` where one side is an array.
    pub(super) fn array_equality(
        &mut self,
        eq: bool,
        a: &ast::Expr,
        b: &ast::Expr,
        span: Span,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        let op = if eq { "==" } else { "!=" };
        for side in [a, b] {
            if self.array_rank(side, scope, 0) == 0 {
                self.err(
                    span,
                    format!("`{op}` compares an array with a single value; compare elements (`x[i]`) or use `all`/`any`"),
                );
                return None;
            }
        }
        let x = self.array_of(a, in_next, scope);
        let y = self.array_of(b, in_next, scope);
        let (x, y) = (x?, y?);
        let r = self.elementwise(eq, x, y, span)?;
        Some((r, Ty::Bool))
    }

    /// Element by element: all equal (`eq`), or some differ.
    fn elementwise(&mut self, eq: bool, x: Arr, y: Arr, span: Span) -> Option<Expr> {
        if x.dims != y.dims {
            self.err(
                span,
                format!(
                    "`{}` has {} but `{}` has {}",
                    x.name,
                    shape(&x.dims),
                    y.name,
                    shape(&y.dims)
                ),
            );
            return None;
        }
        if !self.same_type(x.ty, y.ty, span) {
            return None;
        }
        let ty = x.ty;
        let xs = self.elements(&x);
        let ys = self.elements(&y);
        let parts: Vec<Expr> = xs
            .into_iter()
            .zip(ys)
            .map(|(a, b)| self.equality(a, b, ty, eq))
            .collect();
        Some(junction(eq, parts))
    }

    /// Binds the array parameter `param` of define `id` to its argument `a`, which must be an
    /// array of the parameter's shape and element type; reports and returns false otherwise.
    pub(super) fn bind_array_param(
        &mut self,
        id: &Ident,
        param: &Param,
        a: &ast::Expr,
        scope: &Scope,
        inner: &mut Scope,
    ) -> bool {
        let (pname, ty, dims) = (&param.name, param.ty, &param.dims[..]);
        if self.array_rank(a, scope, 0) == 0 {
            let want = self.array_type_name(ty, dims);
            self.err(
                a.span,
                format!(
                    "argument `{pname}` of `{}` must be an array {want}, found a single value",
                    id.name
                ),
            );
            return false;
        }
        let Some(arr) = self.array_of(a, false, scope) else {
            return false;
        };
        if arr.dims != dims || arr.ty != ty {
            let want = self.array_type_name(ty, dims);
            let got = self.array_type_name(arr.ty, &arr.dims);
            self.err(
                a.span,
                format!(
                    "argument `{pname}` of `{}` must be {want}, found {got}",
                    id.name
                ),
            );
            return false;
        }
        inner.insert(
            pname.clone(),
            Binding {
                expr: Expr::Bool(false),
                ty,
                span: a.span,
                arr: Some(arr),
            },
        );
        true
    }

    /// `[bool; 2]`, `[[integer; 3]; 2]`, `[Light; 4]`: an array type for messages.
    fn array_type_name(&self, ty: Ty, dims: &[usize]) -> String {
        let mut t = match ty {
            Ty::Bool => "bool".to_string(),
            Ty::Int => "integer".to_string(),
            Ty::Enum(e) => self.enums[e].name.clone(),
        };
        for d in dims.iter().rev() {
            t = format!("[{t}; {d}]");
        }
        t
    }

    /// An array define used as an array.
    fn expand_define_array(
        &mut self,
        id: &Ident,
        args: &[ast::Expr],
        span: Span,
        in_next: bool,
        scope: &Scope,
        called: bool,
    ) -> Option<Arr> {
        let (d, inner) = self.bind_define(id, args, span, scope, called)?;
        self.used_defines.insert(id.name.clone());
        self.expanding.push(id.name.clone());
        let r = self.array_of(&d.body, in_next, &inner);
        self.expanding.pop();
        r.map(|mut a| {
            a.name = id.name.clone();
            a
        })
    }

    /// The element that `e` (an index of an array variable) names, with its name; for an
    /// index that is not a constant, the first element and the array's name.
    pub(super) fn element_of_ast(&self, e: &ast::Expr, scope: &Scope) -> Option<(usize, String)> {
        let mut idx = Vec::new();
        let mut cur = e;
        while let ExprKind::Index(b, i) = &cur.kind {
            idx.push(i.as_ref());
            cur = b;
        }
        idx.reverse();
        let cur = match &cur.kind {
            ExprKind::Call(f, args) if f.name == "next" && args.len() == 1 => &args[0],
            _ => cur,
        };
        let ExprKind::Path(p) = &cur.kind else {
            return None;
        };
        if p.len() != 1 || scope.contains_key(&p[0].name) {
            return None;
        }
        let name = &p[0].name;
        let a = self.arrays.get(name)?;
        if idx.len() != a.dims.len() {
            return None;
        }
        let mut k = 0usize;
        for (i, d) in idx.iter().zip(&a.dims) {
            match self.quiet_index(i, scope, 0) {
                Some(v) if (0..*d as i64).contains(&v) => k = k * d + v as usize,
                _ => return Some((a.first, name.clone())),
            }
        }
        Some((a.first + k, self.vars[a.first + k].name.clone()))
    }

    /// A constant index, if it is one (no messages).
    fn quiet_index(&self, e: &ast::Expr, scope: &Scope, depth: usize) -> Option<i64> {
        if depth > 32 {
            return None;
        }
        let q = |x: &ast::Expr| self.quiet_index(x, scope, depth + 1);
        match &e.kind {
            ExprKind::Int(v) => Some(*v),
            ExprKind::Path(p) if p.len() == 1 => match scope.get(&p[0].name) {
                Some(Binding {
                    expr: Expr::Int(v), ..
                }) => Some(*v),
                Some(_) => None,
                None => match self.consts.get(&p[0].name) {
                    Some((ConstVal::Int(v), _)) => Some(*v),
                    _ => None,
                },
            },
            ExprKind::Unary(ast::UnOp::Neg, a) => q(a)?.checked_neg(),
            ExprKind::Binary(ast::BinOp::Add, a, b) => q(a)?.checked_add(q(b)?),
            ExprKind::Binary(ast::BinOp::Sub, a, b) => q(a)?.checked_sub(q(b)?),
            ExprKind::Binary(ast::BinOp::Mul, a, b) => q(a)?.checked_mul(q(b)?),
            ExprKind::Binary(ast::BinOp::Div, a, b) => q(a)?.checked_div(q(b)?),
            ExprKind::Binary(ast::BinOp::Mod, a, b) => {
                let k = q(b)?;
                (k > 0).then(|| q(a).map(|x| x.rem_euclid(k))).flatten()
            }
            _ => None,
        }
    }
}
