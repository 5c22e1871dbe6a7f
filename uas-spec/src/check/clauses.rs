//! Clauses: a block of `assume` or `guarantee` clauses checked into [`crate::core::Clause`]s,
//! labelled, with `for` clauses instantiated and `invariant` and `topology` desugared.

use super::checker::{is_constant, Binding, Checker, Ctx, Scope, CLAUSE_NODES};
use crate::ast::{self, ClauseBody, Ident};
use crate::core::{self, ClauseKind, CmpOp, Domain, Expr, Owner};

/// The context and kind of an `init` clause in `assume` (or `guarantee`).
pub(super) fn init_kind(assume: bool) -> (Ctx, ClauseKind) {
    if assume {
        (Ctx::EnvInit, ClauseKind::EnvInit)
    } else {
        (Ctx::SysInit, ClauseKind::SysInit)
    }
}

/// The context and kind of an `always` clause in `assume` (or `guarantee`).
pub(super) fn safety_kind(assume: bool) -> (Ctx, ClauseKind) {
    if assume {
        (Ctx::EnvSafety, ClauseKind::EnvSafety)
    } else {
        (Ctx::SysSafety, ClauseKind::SysSafety)
    }
}

impl<'a> Checker<'a> {
    /// Checks a block of clauses. Inside `for` loops, `suffix` is `[v1][v2]..` and `outer` the
    /// label of the innermost labelled loop, used for clauses without a label of their own.
    pub(super) fn clauses_block(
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

    pub(super) fn simple_clause(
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
    pub(super) fn invariant(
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

    pub(super) fn topology(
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
