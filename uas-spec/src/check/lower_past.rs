//! Past-time and bounded operators (`prev`, `once`, `historically`, `since`, `triggered`,
//! `between`, `held_for`, `within_last`, `pending_for`; `docs/language.md`, "Past and bounded
//! operators") lowered to memory variables: each occurrence becomes a hidden sys variable, a
//! bool latch or a saturating counter, with an initial value and one step guarantee
//! `always next(m) == update(m, args)` ([`PastOp`], [`op_value`], [`op_update`]).

use super::checker::{is_constant, Checker, Ctx, Scope, Ty};
use crate::ast::{self, ExprKind};
use crate::core::{self, ClauseKind, CmpOp, Domain, Expr, Owner};
use crate::diag::Span;
use std::collections::HashMap;

/// The largest sample count `k` of `held_for`, `within_last` and `pending_for` (their
/// counters are ranges of at most 65536 values, the limit of range types).
pub(super) const MAX_SAMPLES: i64 = 1 << 16;

/// A past-time or bounded operator. Each occurrence is compiled into a hidden sys-owned
/// *memory* variable `m` (a bool latch or a saturating counter) that summarizes the steps
/// before the current one: `m` has a constant value at step 0 and one defining clause
/// `always next(m) == update(m, args)`. The operator's value at step `t` is a function of
/// `m` and of the arguments at `t` ([`op_value`]); so it includes the current sample, and
/// `next(op(..))` is `value(update(m, args), next(args))`, which an assumption may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum PastOp {
    Prev,
    Once,
    Historically,
    Since,
    Triggered,
    Between,
    HeldFor,
    WithinLast,
    PendingFor,
}

impl PastOp {
    pub(super) const ALL: [PastOp; 9] = [
        PastOp::Prev,
        PastOp::Once,
        PastOp::Historically,
        PastOp::Since,
        PastOp::Triggered,
        PastOp::Between,
        PastOp::HeldFor,
        PastOp::WithinLast,
        PastOp::PendingFor,
    ];

    pub(super) fn from_name(s: &str) -> Option<PastOp> {
        PastOp::ALL.into_iter().find(|o| o.name() == s)
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            PastOp::Prev => "prev",
            PastOp::Once => "once",
            PastOp::Historically => "historically",
            PastOp::Since => "since",
            PastOp::Triggered => "triggered",
            PastOp::Between => "between",
            PastOp::HeldFor => "held_for",
            PastOp::WithinLast => "within_last",
            PastOp::PendingFor => "pending_for",
        }
    }

    /// The names of the boolean arguments, and whether a sample count `k` follows them.
    pub(super) fn params(self) -> (&'static [&'static str], bool) {
        match self {
            PastOp::Prev | PastOp::Once | PastOp::Historically => (&["p"], false),
            PastOp::Since | PastOp::Triggered => (&["p", "q"], false),
            PastOp::Between => (&["start", "end"], false),
            PastOp::HeldFor | PastOp::WithinLast => (&["p"], true),
            PastOp::PendingFor => (&["trigger", "release"], true),
        }
    }

    /// How the operator is called, for messages: `held_for(p, k)`.
    pub(super) fn signature(self) -> String {
        let (names, k) = self.params();
        let mut ps: Vec<&str> = names.to_vec();
        if k {
            ps.push("k");
        }
        format!("{}({})", self.name(), ps.join(", "))
    }

    /// The memory variable's domain and its value at step 0; `None` when the operator needs
    /// no memory (`held_for(p, 1)` and `within_last(p, 1)` are `p`).
    pub(super) fn memory(self, k: i64) -> Option<(Domain, i64)> {
        match self {
            PastOp::Prev | PastOp::Once | PastOp::Since | PastOp::Between => {
                Some((Domain::Bool, 0))
            }
            PastOp::Historically | PastOp::Triggered => Some((Domain::Bool, 1)),
            PastOp::HeldFor | PastOp::WithinLast if k == 1 => None,
            PastOp::HeldFor | PastOp::WithinLast => Some((Domain::Int { lo: 0, hi: k - 1 }, 0)),
            PastOp::PendingFor => Some((
                Domain::Int {
                    lo: 0,
                    hi: (k - 1).max(1),
                },
                0,
            )),
        }
    }
}

pub(super) fn not(e: Expr) -> Expr {
    Expr::Not(Box::new(e))
}

pub(super) fn cmp(op: CmpOp, a: &Expr, c: i64) -> Expr {
    Expr::Cmp(op, Box::new(a.clone()), Box::new(Expr::Int(c)))
}

pub(super) fn ite(c: Expr, a: Expr, b: Expr) -> Expr {
    Expr::Ite(Box::new(c), Box::new(a), Box::new(b))
}

/// `min(m + 1, cap)` for a counter `m <= cap`.
pub(super) fn inc_saturating(m: &Expr, cap: i64) -> Expr {
    ite(
        cmp(CmpOp::Ge, m, cap),
        Expr::Int(cap),
        Expr::Add(Box::new(m.clone()), Box::new(Expr::Int(1))),
    )
}

/// The operator's value at a step, from its memory `m` and its arguments `xs` at that step.
///
/// The memory, for each operator (the step before the current one is `t - 1`; "none" at
/// step 0, where `m` has its initial value):
/// * `prev`, `once`, `historically`, `since`, `triggered`, `between`: the operator's own
///   value at `t - 1` (initially false; true for `historically` and `triggered`);
/// * `held_for(p, k)`: the number of consecutive samples of `p` ending at `t - 1`, at most
///   `k - 1` (initially 0);
/// * `within_last(p, k)`: for how many more steps, from `t` on, the last `p` before `t`
///   keeps the window open: `k - 1 - (t - 1 - i)` for the last `p` at `i`, or 0;
/// * `pending_for(trigger, release, k)`: the number of samples from the oldest unreleased
///   trigger to `t - 1` (inclusive), at most `max(k - 1, 1)`, or 0 when none is pending.
pub(super) fn op_value(op: PastOp, k: i64, m: &Expr, xs: &[Expr]) -> Expr {
    let m = m.clone();
    match op {
        PastOp::Prev => m,
        PastOp::Once => Expr::Or(vec![m, xs[0].clone()]),
        PastOp::Historically => Expr::And(vec![m, xs[0].clone()]),
        PastOp::Since | PastOp::Triggered => {
            Expr::Or(vec![xs[1].clone(), Expr::And(vec![xs[0].clone(), m])])
        }
        PastOp::Between => Expr::And(vec![not(xs[1].clone()), Expr::Or(vec![xs[0].clone(), m])]),
        PastOp::HeldFor => Expr::And(vec![xs[0].clone(), cmp(CmpOp::Ge, &m, k - 1)]),
        PastOp::WithinLast => Expr::Or(vec![xs[0].clone(), cmp(CmpOp::Gt, &m, 0)]),
        PastOp::PendingFor if k == 1 => Expr::And(vec![
            not(xs[1].clone()),
            Expr::Or(vec![cmp(CmpOp::Gt, &m, 0), xs[0].clone()]),
        ]),
        PastOp::PendingFor => Expr::And(vec![not(xs[1].clone()), cmp(CmpOp::Ge, &m, k - 1)]),
    }
}

/// The memory's next value, from the memory and the arguments now (see [`op_value`]).
pub(super) fn op_update(op: PastOp, k: i64, m: &Expr, xs: &[Expr]) -> Expr {
    match op {
        PastOp::Prev => xs[0].clone(),
        PastOp::Once
        | PastOp::Historically
        | PastOp::Since
        | PastOp::Triggered
        | PastOp::Between => op_value(op, k, m, xs),
        PastOp::HeldFor => ite(xs[0].clone(), inc_saturating(m, k - 1), Expr::Int(0)),
        PastOp::WithinLast => ite(
            xs[0].clone(),
            Expr::Int(k - 1),
            ite(
                cmp(CmpOp::Gt, m, 0),
                Expr::Sub(Box::new(m.clone()), Box::new(Expr::Int(1))),
                Expr::Int(0),
            ),
        ),
        PastOp::PendingFor => ite(
            xs[1].clone(),
            Expr::Int(0),
            ite(
                cmp(CmpOp::Gt, m, 0),
                inc_saturating(m, (k - 1).max(1)),
                ite(xs[0].clone(), Expr::Int(1), Expr::Int(0)),
            ),
        ),
    }
}

impl Checker<'_> {
    /// Checks and lowers a call of a past or bounded operator.
    pub(super) fn past_op(
        &mut self,
        op: PastOp,
        args: &[ast::Expr],
        span: Span,
        in_next: bool,
        scope: &Scope,
    ) -> Option<(Expr, Ty)> {
        let (names, has_k) = op.params();
        let want = names.len() + has_k as usize;
        if args.len() != want {
            self.err(
                span,
                format!(
                    "`{}` takes {want} argument(s), {} given: `{}`",
                    op.name(),
                    args.len(),
                    op.signature()
                ),
            );
            return None;
        }
        // The arguments are read at the step where the operator is evaluated, so they are
        // checked outside any `next`; `next(op(..))` shifts the lowered value below.
        let mut xs = Vec::new();
        let mut ok = true;
        for (a, pname) in args.iter().zip(names) {
            let at = self.written_at(a, scope);
            match self.expr(a, false, scope) {
                // Spectra's `PREV(next(c) - c = 1)`: `prev` reads its argument one step
                // back, where `next(c)` is `c` now (lowered below).
                Some((x, Ty::Bool)) if x.mentions_next() && op == PastOp::Prev => xs.push(x),
                Some((x, Ty::Bool)) if x.mentions_next() => {
                    self.err(
                        at,
                        format!(
                            "argument `{pname}` of `{}` uses `next`; past and bounded operators read the current and earlier steps only",
                            op.name()
                        ),
                    );
                    ok = false;
                }
                Some((x, Ty::Bool)) => xs.push(x),
                Some((_, t)) => {
                    let tn = self.ty_name(t);
                    self.err(
                        at,
                        format!(
                            "argument `{pname}` of `{}` must be bool, found {tn}",
                            op.name()
                        ),
                    );
                    ok = false;
                }
                None => ok = false,
            }
        }
        let k = if has_k {
            self.sample_count(op, &args[names.len()], scope)
        } else {
            Some(1)
        };
        if !ok {
            return None;
        }
        let k = k?;
        if self.ctx == Ctx::Free && !self.placeholders {
            // A loop value or a sample count: constants, which an operator's value is not.
            self.err(
                span,
                format!(
                    "`{}` is not a constant: its value changes along the trace",
                    op.name()
                ),
            );
            return None;
        }
        let at_step0 = matches!(self.ctx, Ctx::EnvInit | Ctx::SysInit);
        if in_next && at_step0 {
            self.err(span, "`next` cannot be used in an `init` clause");
            return None;
        }
        let value = match op.memory(k) {
            // `prev(p)` with `next` in `p`: false at step 0, and after it `p` with `next(v)`
            // read as `v` and `v` as its value one step back.
            Some(_) if op == PastOp::Prev && xs[0].mentions_next() => {
                if at_step0 || self.ctx == Ctx::Free {
                    Expr::Bool(false)
                } else {
                    self.prev_of_step(&xs[0], span)
                }
            }
            None => xs[0].clone(),
            // In `init` clauses the operator is read at step 0, where the memory has its
            // initial value: no variable is needed (nor in a define checked on its own).
            Some((domain, init)) if at_step0 || self.ctx == Ctx::Free => {
                let m = match domain {
                    Domain::Bool => Expr::Bool(init != 0),
                    _ => Expr::Int(init),
                };
                op_value(op, k, &m, &xs)
            }
            Some((domain, init)) => {
                let var = self.memory_var(op, k, &xs, domain, init, span);
                op_value(op, k, &Expr::Var { var, next: false }, &xs)
            }
        };
        if in_next {
            return Some((self.shift_next(&value, span), Ty::Bool));
        }
        Some((value, Ty::Bool))
    }

    /// The sample count `k` of a bounded operator: a constant integer in `1..=65536`.
    pub(super) fn sample_count(&mut self, op: PastOp, a: &ast::Expr, scope: &Scope) -> Option<i64> {
        let at = self.written_at(a, scope);
        // Checked as a constant: a variable here is "not a constant", whatever the clause.
        let saved = self.ctx;
        self.ctx = Ctx::Free;
        let r = self.expr(a, false, scope);
        self.ctx = saved;
        let (x, t) = r?;
        let what = format!("the sample count `k` of `{}`", op.signature());
        if t != Ty::Int || !is_constant(&x) {
            self.err(
                at,
                format!(
                    "{what} must be a constant integer (a literal, a `const` or a `for` value)"
                ),
            );
            return None;
        }
        match x.try_eval(&[], &[]) {
            Some(k) if (1..=MAX_SAMPLES).contains(&k) => Some(k),
            Some(_) if self.placeholders => Some(1),
            Some(k) => {
                self.err(
                    at,
                    format!("{what} must be between 1 and {MAX_SAMPLES}, found {k}"),
                );
                None
            }
            None => {
                self.err(at, "constant overflows");
                None
            }
        }
    }

    /// Where an argument was written: for a define parameter, at the define's call.
    pub(super) fn written_at(&self, a: &ast::Expr, scope: &Scope) -> Span {
        match &a.kind {
            ExprKind::Path(p) if p.len() == 1 => match scope.get(&p[0].name) {
                Some(b) if b.span.is_known() => b.span,
                _ => a.span,
            },
            _ => a.span,
        }
    }

    /// The memory variable of an operator occurrence, created with its two defining sys
    /// clauses on first use; equal occurrences (same operator, `k` and checked arguments)
    /// share it.
    pub(super) fn memory_var(
        &mut self,
        op: PastOp,
        k: i64,
        xs: &[Expr],
        domain: Domain,
        init: i64,
        span: Span,
    ) -> usize {
        let key = format!("{op:?} {k} {xs:?}");
        if let Some(&var) = self.op_cache.get(&key) {
            return var;
        }
        let (var, name) = self.hidden_var(op.name(), domain.clone(), span);
        let m = Expr::Var { var, next: false };
        let m_next = Expr::Var { var, next: true };
        let update = op_update(op, k, &m, xs);
        let (init_e, step_e) = match domain {
            Domain::Bool => (
                if init != 0 { m.clone() } else { not(m.clone()) },
                Expr::Iff(Box::new(m_next), Box::new(update.clone())),
            ),
            _ => (
                cmp(CmpOp::Eq, &m, init),
                Expr::Cmp(CmpOp::Eq, Box::new(m_next), Box::new(update.clone())),
            ),
        };
        let mut what = op.name().to_string();
        if span.is_known() {
            what += &format!(" at line {}", span.line);
        }
        what += &format!(" ({name}");
        if op.params().1 {
            what += &format!(", k = {k}");
        }
        for (kind, expr, part) in [
            (ClauseKind::SysInit, init_e, "init"),
            (ClauseKind::SysSafety, step_e, "step"),
        ] {
            self.clauses.push(core::Clause {
                kind,
                label: Some(format!("{what}, {part})")),
                span,
                expr,
                generated: true,
            });
        }
        self.memory.insert(var, update);
        self.op_cache.insert(key, var);
        var
    }

    /// `prev(p)` for a `p` that uses `next`, after step 0: `p` one step back, i.e. `next(v)`
    /// read as `v` and `v` as a memory variable holding `v`'s previous value, conjoined with
    /// "this is not step 0" (`prev(true)`).
    pub(super) fn prev_of_step(&mut self, p: &Expr, span: Span) -> Expr {
        let mut now = Vec::new();
        p.visit_vars(&mut |v, next| {
            if !next && !now.contains(&v) {
                now.push(v);
            }
        });
        let copies: HashMap<usize, usize> = now
            .into_iter()
            .map(|v| (v, self.copy_var(v, span)))
            .collect();
        let back = p.map_vars(&|v, next| {
            if next {
                Expr::Var {
                    var: v,
                    next: false,
                }
            } else {
                Expr::Var {
                    var: copies[&v],
                    next: false,
                }
            }
        });
        let started = self.memory_var(PastOp::Prev, 1, &[Expr::Bool(true)], Domain::Bool, 0, span);
        Expr::And(vec![
            Expr::Var {
                var: started,
                next: false,
            },
            back,
        ])
    }

    /// A new hidden sys variable `__{what}N` (an operator's memory), with its name.
    pub(super) fn hidden_var(&mut self, what: &str, domain: Domain, span: Span) -> (usize, String) {
        let var = self.vars.len();
        let name = format!("__{what}{}", self.next_op);
        self.next_op += 1;
        self.vars.push(core::Var {
            name: name.clone(),
            owner: Owner::Sys,
            domain,
            hidden: true,
            span,
            sense: None,
        });
        (var, name)
    }

    /// A memory variable that holds `v`'s value of the step before (its value at step 0 is
    /// the domain's first, and is never read: see [`Checker::prev_of_step`]).
    pub(super) fn copy_var(&mut self, v: usize, span: Span) -> usize {
        let key = format!("copy {v}");
        if let Some(&var) = self.op_cache.get(&key) {
            return var;
        }
        let domain = self.vars[v].domain.clone();
        let (var, name) = self.hidden_var("prev_value", domain.clone(), span);
        let m_next = Expr::Var { var, next: true };
        let now = Expr::Var {
            var: v,
            next: false,
        };
        let step = match domain {
            Domain::Bool => Expr::Iff(Box::new(m_next), Box::new(now.clone())),
            _ => Expr::Cmp(CmpOp::Eq, Box::new(m_next), Box::new(now.clone())),
        };
        let mut what = format!("the previous value of `{}`", self.vars[v].name);
        if span.is_known() {
            what += &format!(" at line {}", span.line);
        }
        self.clauses.push(core::Clause {
            kind: ClauseKind::SysSafety,
            label: Some(format!("{what} ({name}, step)")),
            span,
            expr: step,
            generated: true,
        });
        self.memory.insert(var, now);
        self.op_cache.insert(key, var);
        var
    }

    /// `e` (which has no `next`) one step later. Every variable goes under `next`, except an
    /// operator's memory in an assumption: an assumption cannot read the system's next move,
    /// so `next(m)` becomes the expression it is defined to equal (over current values).
    /// Uses of `next` that the clause does not allow are reported at `at`.
    pub(super) fn shift_next(&mut self, e: &Expr, at: Span) -> Expr {
        let mut plain = Vec::new();
        e.visit_vars(&mut |v, _| {
            if !plain.contains(&v) {
                plain.push(v);
            }
        });
        for v in plain {
            if !self.memory.contains_key(&v) {
                self.use_var(v, true, at);
            }
        }
        let inline = self.ctx == Ctx::EnvSafety;
        let memory = &self.memory;
        e.map_vars(&|v, _| match memory.get(&v) {
            Some(update) if inline => update.clone(),
            _ => Expr::Var { var: v, next: true },
        })
    }
}
