//! The state of checking one machine ([`Checker`]): what it has declared so far, the names in
//! scope and their types, the arrays being checked, and the limits on expansion. Every stage
//! of the check (`resolve`, `types`, `lower_past`, `arrays`, `clauses`) adds methods to
//! [`Checker`]; this module is what they share.

use super::consts::ConstVal;
use crate::ast;
use crate::core::{self, Domain, EnumType, Expr};
use crate::diag::{Diagnostic, Span};
use std::collections::{HashMap, HashSet};

/// The type of a checked expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Ty {
    Bool,
    Int,
    Enum(usize),
}

/// A name bound by `for` or a define parameter: a checked expression (its value at the step
/// where it was written), its type, and where it was written.
#[derive(Clone, Debug)]
pub(super) struct Binding {
    pub(super) expr: Expr,
    pub(super) ty: Ty,
    pub(super) span: Span,
    /// For an array parameter, the array its argument is (`expr` is unused then).
    pub(super) arr: Option<Arr>,
}

pub(super) struct Define<'a> {
    pub(super) ast: &'a ast::Define,
    pub(super) params: Vec<Param>,
}

/// A define's parameter: its name, its (element) type and, for an array parameter, its
/// dimensions, outermost first (empty: a single value).
#[derive(Clone)]
pub(super) struct Param {
    pub(super) name: String,
    pub(super) ty: Ty,
    pub(super) dims: Vec<usize>,
}

/// What a clause being checked may refer to.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Ctx {
    EnvInit,
    SysInit,
    EnvSafety,
    SysSafety,
    Justice,
    /// Not a clause (define bodies checked on their own are never checked this way).
    Free,
}

pub(super) struct Checker<'a> {
    pub(super) diags: &'a mut Vec<Diagnostic>,
    pub(super) consts: HashMap<String, (ConstVal, Span)>,
    pub(super) enums: Vec<EnumType>,
    pub(super) enum_index: HashMap<String, usize>,
    pub(super) enum_spans: Vec<Span>,
    pub(super) vars: Vec<core::Var>,
    pub(super) var_index: HashMap<String, usize>,
    pub(super) defines: HashMap<String, Define<'a>>,
    /// Defines being expanded (recursion detection).
    pub(super) expanding: Vec<String>,
    pub(super) used: HashSet<usize>,
    pub(super) used_defines: HashSet<String>,
    pub(super) clauses: Vec<core::Clause>,
    pub(super) ctx: Ctx,
    pub(super) next_aux: usize,
    /// Memory variables of past and bounded operators, with the expression (over current
    /// values) that their next value equals: their defining clause `next(m) == update`.
    pub(super) memory: HashMap<usize, Expr>,
    /// Operator occurrences already lowered (operator, sample count, arguments), so that
    /// equal occurrences share one memory variable.
    pub(super) op_cache: HashMap<String, usize>,
    /// Counter for the names of operator memory variables (`__once0`, `__held_for1`, ..).
    pub(super) next_op: usize,
    /// Checking an unused define, whose parameters are placeholders (whose values say
    /// nothing about a sample count computed from them).
    pub(super) placeholders: bool,
    /// Nesting of [`Checker::expr`] calls, through define bodies too (see [`MAX_EXPANSION_DEPTH`]).
    pub(super) depth: usize,
    /// Expression nodes built so far in this machine (see [`MAX_EXPANSION_NODES`]).
    pub(super) nodes: usize,
    /// Array variables by name (their elements are in `vars`).
    pub(super) arrays: HashMap<String, ArrayInfo>,
    /// The arrays in declaration order, for [`Spec::arrays`](crate::core::Spec::arrays).
    pub(super) array_list: Vec<core::ArrayVar>,
    /// Nesting of quantifiers being unrolled (for the message when the budget runs out).
    pub(super) unrolling: usize,
    /// The enum type a bare variant shared by several enums is read as: set while checking
    /// one operand of `==`, `!=`, a comparison or `in` whose other operand has that type
    /// (`mot == SLEEP` with `mot: MotorMode`), as Spectra resolves its enum literals.
    pub(super) enum_hint: Option<usize>,
    /// `#[gr1(assumptions = "spectra")]`: assumptions read sys variables as Spectra's solver
    /// does (see [`spectra_previous_values`](super::machine::spectra_previous_values)), where Spectra's validator lets them: not a
    /// declared sys variable named directly (outside a define; `aux` variables, which stand
    /// for Spectra's counters and monitors, may be).
    pub(super) spectra_assumptions: bool,
    /// Checking the argument of a `next` that names a variable directly (see
    /// [`Checker::spectra_assumptions`]).
    pub(super) direct_next: bool,
}

/// How deeply expressions may nest once defines are expanded and arguments substituted (the
/// parser limits each written expression to 256 levels, but a chain of defines stacks them).
/// Deeper trees would overflow the stack of the stages that recurse over them.
pub(super) const MAX_EXPANSION_DEPTH: usize = 2048;

/// How many expression nodes one machine may expand to (defines used several times, `for`
/// loops and define arguments multiply): beyond this the expansion is reported, not built.
pub(super) const MAX_EXPANSION_NODES: usize = 1 << 22;

/// What one clause (written or instantiated by a `for`) counts against [`MAX_EXPANSION_NODES`].
pub(super) const CLAUSE_NODES: usize = 32;

/// The node count of `e`, or `None` if it is deeper than `max_depth`; the recursion never
/// goes deeper than `max_depth`.
pub(super) fn measure(e: &Expr, max_depth: usize) -> Option<usize> {
    if max_depth == 0 {
        return None;
    }
    let d = max_depth - 1;
    Some(
        1 + match e {
            Expr::Bool(_) | Expr::Int(_) | Expr::Var { .. } => 0,
            Expr::Not(a) => measure(a, d)?,
            Expr::And(es) | Expr::Or(es) => {
                let mut n = 0;
                for e in es {
                    n += measure(e, d)?;
                }
                n
            }
            Expr::Implies(a, b)
            | Expr::Iff(a, b)
            | Expr::Xor(a, b)
            | Expr::Cmp(_, a, b)
            | Expr::Add(a, b)
            | Expr::Sub(a, b)
            | Expr::Mul(a, b) => measure(a, d)? + measure(b, d)?,
            Expr::Mod(a, _) => measure(a, d)? + 1,
            Expr::Ite(c, a, b) => measure(c, d)? + measure(a, d)? + measure(b, d)?,
        },
    )
}

pub(super) fn ty_of_domain(d: &Domain) -> Ty {
    match d {
        Domain::Bool => Ty::Bool,
        Domain::Int { .. } => Ty::Int,
        Domain::Enum(e) => Ty::Enum(*e),
    }
}

pub(super) type Scope = HashMap<String, Binding>;

impl<'a> Checker<'a> {
    pub(super) fn err(&mut self, span: Span, msg: impl Into<String>) {
        let d = Diagnostic::error(span, msg);
        // The same message at the same place once (a define parameter used twice, say).
        let same = |o: &Diagnostic| {
            o.is_error()
                && o.message == d.message
                && (o.span.line, o.span.col, o.span.end_line, o.span.end_col)
                    == (span.line, span.col, span.end_line, span.end_col)
        };
        if !self.diags.iter().any(same) {
            self.diags.push(d);
        }
    }

    pub(super) fn ty_name(&self, t: Ty) -> String {
        match t {
            Ty::Bool => "bool".into(),
            Ty::Int => "integer".into(),
            Ty::Enum(e) => format!("`{}`", self.enums[e].name),
        }
    }
}

pub(super) fn is_constant(e: &Expr) -> bool {
    let mut has_var = false;
    e.visit_vars(&mut |_, _| has_var = true);
    !has_var
}

/// An array variable of the machine being checked.
pub(super) struct ArrayInfo {
    /// The dimensions, outermost first.
    pub(super) dims: Vec<usize>,
    /// The first element in `Checker::vars`.
    pub(super) first: usize,
    /// The element type.
    pub(super) ty: Ty,
}

/// An array value being checked: its shape, element type and elements.
#[derive(Clone, Debug)]
pub(super) struct Arr {
    pub(super) dims: Vec<usize>,
    pub(super) ty: Ty,
    pub(super) src: Src,
    /// How messages name it: `x`, `x[1]`, `next(x)`, `the array value`.
    pub(super) name: String,
    /// Where it was written (uses of its variables are reported here).
    pub(super) span: Span,
}

#[derive(Clone, Debug)]
pub(super) enum Src {
    /// Consecutive element variables from `first` (a whole array variable or one of its
    /// rows), now or at the next step.
    Vars { first: usize, next: bool },
    /// Checked element expressions, row-major.
    Exprs(Vec<Expr>),
}

impl Arr {
    pub(super) fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// An array of `dims` whose elements are all `elem`: an unused define's array parameter,
    /// checked with placeholder values.
    pub(super) fn placeholder(
        dims: Vec<usize>,
        ty: Ty,
        elem: &Expr,
        name: &str,
        span: Span,
    ) -> Arr {
        let n = dims.iter().product();
        Arr {
            dims,
            ty,
            src: Src::Exprs(vec![elem.clone(); n]),
            name: name.to_string(),
            span,
        }
    }
}
