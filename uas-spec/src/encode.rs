//! From a checked [`Spec`] to a symbolic game: bits, a static variable order, and BDDs for the
//! initial conditions, the conjunctively partitioned transition relations and the justice sets.
//!
//! * Each variable gets `ceil(log2 |domain|)` bits, value `v` encoded as `v - lo` in binary,
//!   most significant bit first. Domains that are not a power of two get domain constraints:
//!   in the owner's initial condition and, primed, in the owner's transition relation.
//! * The order keeps the bits of a variable together and puts each bit's primed copy directly
//!   after it (BDD variable `2k` is bit `k`, `2k + 1` its primed copy), so priming is a
//!   relabelling (a shift of every variable index by one).
//! * The order of the variables is chosen among a few candidates (FORCE-style placement from
//!   three start orders, order of first use, declaration order) by a short trial: the
//!   candidates whose system transition relation is within 8 times the smallest are encoded,
//!   a few steps of the first inner fixpoint are run under each, and the one whose products
//!   stay smallest wins. (The size of the transition relation alone is a poor predictor of
//!   the solving time: see `docs/PERFORMANCE.md`.)
//! * Transition clauses are ordered greedily, IWLS95-style (next the clause that lets the most
//!   primed variables retire, less the variables it brings into the product), grouped into
//!   clusters of a bounded size, and each primed variable is quantified right after the last
//!   cluster that mentions it. The cap is 200 000 nodes by default (one cluster for the AMBA
//!   and GenBuf relations); under the automatic order, caps of 150 to 1200 nodes are tried
//!   for the system relation as well, by the same kind of trial counting the recursion steps
//!   of the products, and the cheapest partition is kept. One cluster wins on GenBuf (where
//!   partitions build large intermediate products); on AMBA a few clusters of a few hundred
//!   nodes run 2-3 times faster (`docs/PERFORMANCE.md`).

use crate::bdd::{self, NodeLimitExceeded};
use crate::core::{ClauseKind, Domain, Expr, Owner, Spec, VarId};
use biodivine_lib_bdd::{op_function, Bdd, BddVariable, BddVariableSet};
use std::sync::atomic::{AtomicBool, Ordering};

/// How to choose the variable order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum OrderChoice {
    /// Encode under several candidates (hubs-then-blocks on FORCE from two starts, FORCE from
    /// three starts, first use in all transition clauses and in the guarantees' first,
    /// declaration) and keep the one whose first predecessor steps build the smallest BDDs.
    #[default]
    Auto,
    /// Variables in declaration order (env, then sys).
    Declaration,
    /// Variables in order of first use in the transition clauses.
    FirstUse,
    /// FORCE-style placement.
    Force,
}

/// Options of the encoder; build them with [`EncodeOptions::default`] and the `with_` methods.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct EncodeOptions {
    /// Variable order.
    pub order: OrderChoice,
    /// Largest BDD cluster of transition clauses, in nodes. Under [`OrderChoice::Auto`],
    /// smaller caps for the system relation are tried as well and the cheapest is kept.
    pub cluster_size: usize,
    /// Node budget of every operation.
    pub node_limit: usize,
    /// Set from another thread (e.g. on Ctrl-C) to stop the order trial.
    pub cancel: Option<std::sync::Arc<AtomicBool>>,
}

impl Default for EncodeOptions {
    fn default() -> Self {
        EncodeOptions {
            order: OrderChoice::Auto,
            cluster_size: 200_000,
            node_limit: 1 << 25,
            cancel: None,
        }
    }
}

/// Builders: `EncodeOptions::default().with_order(OrderChoice::Declaration)`.
impl EncodeOptions {
    /// These options with the variable order `order`.
    pub fn with_order(mut self, order: OrderChoice) -> Self {
        self.order = order;
        self
    }

    /// These options with the largest cluster of transition clauses `nodes` nodes.
    pub fn with_cluster_size(mut self, nodes: usize) -> Self {
        self.cluster_size = nodes;
        self
    }

    /// These options with the node budget `nodes` for every operation.
    pub fn with_node_limit(mut self, nodes: usize) -> Self {
        self.node_limit = nodes;
        self
    }

    /// These options with the flag that stops the order trial when set (`None`: never).
    pub fn with_cancel(mut self, cancel: Option<std::sync::Arc<AtomicBool>>) -> Self {
        self.cancel = cancel;
        self
    }
}

/// Why a spec could not be encoded.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum EncodeError {
    /// A BDD exceeded the node budget.
    NodeLimit(NodeLimitExceeded),
    /// An integer expression has too many possible values to encode, or overflows `i64`.
    IntegerTooLarge(String),
    /// More bits than the BDD library supports.
    TooManyBits(usize),
    /// The caller asked to stop.
    Cancelled,
}

impl std::fmt::Display for EncodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EncodeError::NodeLimit(e) => e.fmt(f),
            EncodeError::IntegerTooLarge(c) => write!(
                f,
                "the integer expression in clause `{c}` has too many possible values to encode, or leaves the 64-bit range"
            ),
            EncodeError::Cancelled => write!(f, "interrupted"),
            EncodeError::TooManyBits(n) => {
                write!(f, "the spec needs {n} bits; at most 16000 are supported")
            }
        }
    }
}

impl std::error::Error for EncodeError {}

impl From<NodeLimitExceeded> for EncodeError {
    fn from(e: NodeLimitExceeded) -> Self {
        EncodeError::NodeLimit(e)
    }
}

/// A group of transition clauses conjoined into one BDD, with the primed variables that may be
/// quantified right after it.
#[doc(hidden)]
#[derive(Clone, Debug)]
pub struct Cluster {
    /// The conjunction of the clauses.
    pub bdd: Bdd,
    /// BDD variables to quantify after conjoining this cluster.
    pub quantify: Vec<bool>,
}

/// A partitioned transition relation `∧ clusters` with its quantification schedule.
#[doc(hidden)]
#[derive(Clone, Debug)]
pub struct Relation {
    /// Primed variables of the owner that no cluster mentions: quantified first.
    pub pre_quantify: Vec<bool>,
    /// The clusters, in the order they are applied.
    pub clusters: Vec<Cluster>,
}

impl Relation {
    /// `∃ owner's primed variables. (∧ clusters) ∧ target`.
    pub fn and_exists(&self, target: &Bdd, limit: usize) -> Result<Bdd, NodeLimitExceeded> {
        let mut r = if self.pre_quantify.iter().any(|b| *b) {
            bdd::exists(target, &self.pre_quantify, limit)?
        } else {
            target.clone()
        };
        for c in &self.clusters {
            if r.is_false() {
                return Ok(r);
            }
            r = bdd::and_exists(&c.bdd, &r, &c.quantify, limit)?;
        }
        Ok(r)
    }

    /// `∃ owner's primed variables. (∧ clusters) ∧ ¬target`, without building `¬target`.
    pub fn and_not_exists(&self, target: &Bdd, limit: usize) -> Result<Bdd, NodeLimitExceeded> {
        // Quantifying the variables no cluster mentions first shrinks the target cheaply
        // (measured: folding them into the first product is slower).
        let (mut r, rest) = if self.pre_quantify.iter().any(|b| *b) {
            let t = bdd::not_exists(target, &self.pre_quantify, limit)?;
            (t, &self.clusters[..])
        } else if let Some((first, rest)) = self.clusters.split_first() {
            let t = bdd::and_not_exists(&first.bdd, target, &first.quantify, limit)?;
            (t, rest)
        } else {
            return Ok(target.not());
        };
        for c in rest {
            if r.is_false() {
                return Ok(r);
            }
            r = bdd::and_exists(&c.bdd, &r, &c.quantify, limit)?;
        }
        Ok(r)
    }

    /// Total nodes of the clusters.
    pub fn size(&self) -> usize {
        self.clusters.iter().map(|c| c.bdd.size()).sum()
    }
}

/// The symbolic GR(1) game of a spec.
#[derive(Clone, Debug)]
pub struct Game {
    /// The BDD variables: `2k` is bit `k`, `2k + 1` its primed copy.
    #[doc(hidden)]
    pub vars: BddVariableSet,
    /// For each spec variable, its bit slots, most significant first.
    pub var_bits: Vec<Vec<usize>>,
    /// For each spec variable, its smallest value (the code is `value - offset`).
    pub offsets: Vec<i64>,
    /// The spec variables in BDD order.
    pub order: Vec<VarId>,
    /// `true` at the primed BDD variables of env bits.
    pub env_primed: Vec<bool>,
    /// `true` at the primed BDD variables of sys bits.
    pub sys_primed: Vec<bool>,
    /// `true` at the unprimed BDD variables of env bits.
    pub env_unprimed: Vec<bool>,
    /// `true` at the unprimed BDD variables of sys bits.
    pub sys_unprimed: Vec<bool>,
    /// Initial assumption, with env domain constraints.
    #[doc(hidden)]
    pub env_init: Bdd,
    /// Initial guarantee, with sys domain constraints.
    #[doc(hidden)]
    pub sys_init: Bdd,
    /// Safety assumptions.
    #[doc(hidden)]
    pub env_trans: Relation,
    /// Safety guarantees.
    #[doc(hidden)]
    pub sys_trans: Relation,
    /// Liveness assumptions (at least one: `true` if the spec has none).
    #[doc(hidden)]
    pub env_justice: Vec<Bdd>,
    /// Liveness guarantees (at least one: `true` if the spec has none).
    #[doc(hidden)]
    pub sys_justice: Vec<Bdd>,
    /// The node budget of every operation.
    pub node_limit: usize,
    /// The largest cluster of the system relation in nodes (chosen by trial under the
    /// automatic order).
    pub sys_cluster_size: usize,
}

impl Game {
    /// Number of bits (unprimed BDD variables).
    pub fn num_bits(&self) -> usize {
        self.vars.num_vars() as usize / 2
    }

    /// The sizes of the game, for statistics.
    pub fn stats(&self) -> GameStats {
        GameStats {
            bits: self.num_bits(),
            sys_clusters: self.sys_trans.clusters.len(),
            sys_nodes: self.sys_trans.size(),
            env_clusters: self.env_trans.clusters.len(),
            env_nodes: self.env_trans.size(),
            env_liveness: self.env_justice.len(),
            sys_liveness: self.sys_justice.len(),
        }
    }

    /// The BDD variable of bit `slot`, primed or not.
    #[doc(hidden)]
    pub fn bdd_var(&self, slot: usize, primed: bool) -> BddVariable {
        BddVariable::from_index(2 * slot + primed as usize)
    }

    /// Primes a BDD over unprimed variables.
    #[doc(hidden)]
    pub fn prime(&self, b: &Bdd) -> Bdd {
        bdd::shift(b, 1).expect("a state set mentions only unprimed variables")
    }

    /// Unprimes a BDD over primed variables.
    #[doc(hidden)]
    pub fn unprime(&self, b: &Bdd) -> Bdd {
        bdd::shift(b, -1).expect("a primed state set mentions only primed variables")
    }

    /// The value of spec variable `v` in a BDD valuation (`primed` for its next value).
    #[doc(hidden)]
    pub fn decode(&self, v: VarId, primed: bool, val: &biodivine_lib_bdd::BddValuation) -> i64 {
        let mut code = 0i64;
        for &slot in &self.var_bits[v] {
            code = code * 2 + val.value(self.bdd_var(slot, primed)) as i64;
        }
        code + self.offsets[v]
    }

    /// The BDD literal assignments that encode `value` for variable `v`.
    #[doc(hidden)]
    pub fn encode_value(&self, v: VarId, primed: bool, value: i64) -> Vec<(BddVariable, bool)> {
        let code = value - self.offsets[v];
        let n = self.var_bits[v].len();
        self.var_bits[v]
            .iter()
            .enumerate()
            .map(|(i, &slot)| (self.bdd_var(slot, primed), (code >> (n - 1 - i)) & 1 == 1))
            .collect()
    }
}

/// The sizes of a [`Game`] ([`Game::stats`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct GameStats {
    /// Bits (unprimed BDD variables).
    pub bits: usize,
    /// Clusters of the system's transition relation (safety guarantees).
    pub sys_clusters: usize,
    /// BDD nodes of those clusters.
    pub sys_nodes: usize,
    /// Clusters of the environment's transition relation (safety assumptions).
    pub env_clusters: usize,
    /// BDD nodes of those clusters.
    pub env_nodes: usize,
    /// Liveness assumptions (at least one: `true` if the spec has none).
    pub env_liveness: usize,
    /// Liveness guarantees (at least one).
    pub sys_liveness: usize,
}

/// Bits needed for `size` values.
pub fn bits_for(size: i64) -> usize {
    let mut b = 0;
    while (1i64 << b) < size {
        b += 1;
    }
    b
}

enum Val {
    Bool(Bdd),
    Int(Vec<(i64, Bdd)>),
}

const MAX_INT_CASES: usize = 1 << 16;

struct Encoder<'a> {
    spec: &'a Spec,
    vars: BddVariableSet,
    var_bits: Vec<Vec<usize>>,
    offsets: Vec<i64>,
    limit: usize,
}

impl Encoder<'_> {
    fn lit(&self, slot: usize, primed: bool, value: bool) -> Bdd {
        self.vars
            .mk_literal(BddVariable::from_index(2 * slot + primed as usize), value)
    }

    fn value_cube(&self, v: VarId, primed: bool, value: i64) -> Bdd {
        let code = value - self.offsets[v];
        let bits = &self.var_bits[v];
        let n = bits.len();
        let mut r = self.vars.mk_true();
        for (i, &slot) in bits.iter().enumerate().rev() {
            r = r.and(&self.lit(slot, primed, (code >> (n - 1 - i)) & 1 == 1));
        }
        r
    }

    fn var_cases(&self, v: VarId, primed: bool) -> Vec<(i64, Bdd)> {
        self.spec
            .domain_values(&self.spec.vars[v].domain)
            .map(|x| (x, self.value_cube(v, primed, x)))
            .collect()
    }

    /// The domain constraint of `v` (true when its domain size is a power of two).
    fn domain(&self, v: VarId, primed: bool) -> Bdd {
        let size = self.spec.domain_values(&self.spec.vars[v].domain).count() as i64;
        if size == 1i64 << self.var_bits[v].len() {
            return self.vars.mk_true();
        }
        let mut r = self.vars.mk_false();
        for (_, c) in self.var_cases(v, primed) {
            r = r.or(&c);
        }
        r
    }

    fn bool(&self, e: &Expr, ctx: &str) -> Result<Bdd, EncodeError> {
        match self.enc(e, ctx)? {
            Val::Bool(b) => Ok(b),
            Val::Int(_) => unreachable!("the checker types clauses as booleans"),
        }
    }

    fn int(&self, e: &Expr, ctx: &str) -> Result<Vec<(i64, Bdd)>, EncodeError> {
        match self.enc(e, ctx)? {
            Val::Int(c) => Ok(c),
            Val::Bool(b) => Ok(vec![(1, b.clone()), (0, b.not())]),
        }
    }

    /// `op(a, b)`, failing as soon as the result would pass the node limit (a bad variable
    /// order can make one operation exponential: `x[i]` over 40 booleans with `i` below them).
    fn op(
        &self,
        a: &Bdd,
        b: &Bdd,
        op: fn(Option<bool>, Option<bool>) -> Option<bool>,
    ) -> Result<Bdd, EncodeError> {
        Bdd::binary_op_with_limit(self.limit, a, b, op).ok_or(EncodeError::NodeLimit(
            NodeLimitExceeded { limit: self.limit },
        ))
    }

    fn and(&self, a: &Bdd, b: &Bdd) -> Result<Bdd, EncodeError> {
        self.op(a, b, op_function::and)
    }

    fn or(&self, a: &Bdd, b: &Bdd) -> Result<Bdd, EncodeError> {
        self.op(a, b, op_function::or)
    }

    fn enc(&self, e: &Expr, ctx: &str) -> Result<Val, EncodeError> {
        Ok(match e {
            Expr::Bool(b) => Val::Bool(if *b {
                self.vars.mk_true()
            } else {
                self.vars.mk_false()
            }),
            Expr::Int(i) => Val::Int(vec![(*i, self.vars.mk_true())]),
            Expr::Var { var, next } => match self.spec.vars[*var].domain {
                Domain::Bool => Val::Bool(self.lit(self.var_bits[*var][0], *next, true)),
                _ => Val::Int(self.var_cases(*var, *next)),
            },
            Expr::Not(a) => Val::Bool(self.bool(a, ctx)?.not()),
            Expr::And(es) => {
                let mut r = self.vars.mk_true();
                for x in es {
                    r = self.and(&r, &self.bool(x, ctx)?)?;
                    if r.is_false() {
                        break;
                    }
                }
                Val::Bool(r)
            }
            Expr::Or(es) => {
                let mut r = self.vars.mk_false();
                for x in es {
                    r = self.or(&r, &self.bool(x, ctx)?)?;
                    if r.is_true() {
                        break;
                    }
                }
                Val::Bool(r)
            }
            Expr::Implies(a, b) => {
                Val::Bool(self.op(&self.bool(a, ctx)?, &self.bool(b, ctx)?, op_function::imp)?)
            }
            Expr::Iff(a, b) => {
                Val::Bool(self.op(&self.bool(a, ctx)?, &self.bool(b, ctx)?, op_function::iff)?)
            }
            Expr::Xor(a, b) => {
                Val::Bool(self.op(&self.bool(a, ctx)?, &self.bool(b, ctx)?, op_function::xor)?)
            }
            Expr::Cmp(op, a, b) => {
                let (x, y) = (self.int(a, ctx)?, self.int(b, ctx)?);
                if x.len().saturating_mul(y.len()) > MAX_INT_CASES * 16 {
                    return Err(EncodeError::IntegerTooLarge(ctx.to_string()));
                }
                let mut r = self.vars.mk_false();
                for (vx, cx) in &x {
                    // Group the right-hand values that satisfy the comparison.
                    let mut sat = self.vars.mk_false();
                    for (vy, cy) in &y {
                        if op.apply(*vx, *vy) {
                            sat = self.or(&sat, cy)?;
                        }
                    }
                    if !sat.is_false() {
                        r = self.or(&r, &self.and(cx, &sat)?)?;
                    }
                }
                Val::Bool(r)
            }
            Expr::Mod(a, k) => {
                let x = self.int(a, ctx)?;
                let mut out: std::collections::BTreeMap<i64, Bdd> = Default::default();
                for (vx, cx) in &x {
                    let v = vx.rem_euclid(*k);
                    let slot = out.entry(v).or_insert_with(|| self.vars.mk_false());
                    *slot = self.or(slot, cx)?;
                }
                Val::Int(out.into_iter().collect())
            }
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) => {
                let add = matches!(e, Expr::Add(..));
                let mul = matches!(e, Expr::Mul(..));
                let (x, y) = (self.int(a, ctx)?, self.int(b, ctx)?);
                if x.len().saturating_mul(y.len()) > MAX_INT_CASES * 16 {
                    return Err(EncodeError::IntegerTooLarge(ctx.to_string()));
                }
                let mut out: std::collections::BTreeMap<i64, Bdd> = Default::default();
                for (vx, cx) in &x {
                    for (vy, cy) in &y {
                        let c = self.and(cx, cy)?;
                        if c.is_false() {
                            continue;
                        }
                        let v = if add {
                            vx.checked_add(*vy)
                        } else if mul {
                            vx.checked_mul(*vy)
                        } else {
                            vx.checked_sub(*vy)
                        };
                        let Some(v) = v else {
                            return Err(EncodeError::IntegerTooLarge(ctx.to_string()));
                        };
                        let slot = out.entry(v).or_insert_with(|| self.vars.mk_false());
                        *slot = self.or(slot, &c)?;
                    }
                }
                if out.len() > MAX_INT_CASES {
                    return Err(EncodeError::IntegerTooLarge(ctx.to_string()));
                }
                Val::Int(out.into_iter().collect())
            }
            Expr::Ite(c, a, b) => {
                let c = self.bool(c, ctx)?;
                match (self.enc(a, ctx)?, self.enc(b, ctx)?) {
                    (Val::Bool(x), Val::Bool(y)) => {
                        let t = self.and(&c, &x)?;
                        let f = self.op(&y, &c, op_function::and_not)?;
                        Val::Bool(self.or(&t, &f)?)
                    }
                    (x, y) => {
                        let to_cases = |v: Val| match v {
                            Val::Int(cs) => cs,
                            Val::Bool(b) => vec![(1, b.clone()), (0, b.not())],
                        };
                        let nc = c.not();
                        let mut out: std::collections::BTreeMap<i64, Bdd> = Default::default();
                        for (v, cx) in to_cases(x) {
                            let g = self.and(&cx, &c)?;
                            if !g.is_false() {
                                let s = out.entry(v).or_insert_with(|| self.vars.mk_false());
                                *s = self.or(s, &g)?;
                            }
                        }
                        for (v, cy) in to_cases(y) {
                            let g = self.and(&cy, &nc)?;
                            if !g.is_false() {
                                let s = out.entry(v).or_insert_with(|| self.vars.mk_false());
                                *s = self.or(s, &g)?;
                            }
                        }
                        Val::Int(out.into_iter().collect())
                    }
                }
            }
        })
    }
}

/// The variables each clause mentions (for ordering heuristics).
fn clause_supports(spec: &Spec) -> Vec<Vec<VarId>> {
    spec.clauses
        .iter()
        .map(|c| {
            let mut s = Vec::new();
            c.expr.visit_vars(&mut |v, _| {
                if !s.contains(&v) {
                    s.push(v)
                }
            });
            s
        })
        .collect()
}

fn order_declaration(spec: &Spec) -> Vec<VarId> {
    (0..spec.vars.len()).collect()
}

fn order_first_use(spec: &Spec, supports: &[Vec<VarId>]) -> Vec<VarId> {
    first_use_by(spec, supports, |k| match k {
        ClauseKind::SysSafety | ClauseKind::EnvSafety => 0,
        _ => 1,
    })
}

/// First use in the guarantees' transition clauses, then in the assumptions' (then the rest):
/// on GenBuf this puts the FIFO's control (`SLC`, `ENQ`, `DEQ`, ..) right after the senders
/// and the receivers last, which halves the solve at GenBuf 32.
fn order_first_use_guarantees(spec: &Spec, supports: &[Vec<VarId>]) -> Vec<VarId> {
    first_use_by(spec, supports, |k| match k {
        ClauseKind::SysSafety => 0,
        ClauseKind::EnvSafety => 1,
        _ => 2,
    })
}

/// Variables in order of first use, reading the clauses by `rank` of their kind (stable).
fn first_use_by(
    spec: &Spec,
    supports: &[Vec<VarId>],
    rank: impl Fn(ClauseKind) -> u8,
) -> Vec<VarId> {
    let mut order = Vec::new();
    let mut seen = vec![false; spec.vars.len()];
    let mut clauses: Vec<usize> = (0..spec.clauses.len()).collect();
    clauses.sort_by_key(|i| rank(spec.clauses[*i].kind));
    for i in clauses {
        for &v in &supports[i] {
            if !seen[v] {
                seen[v] = true;
                order.push(v);
            }
        }
    }
    for (v, s) in seen.iter().enumerate() {
        if !s {
            order.push(v);
        }
    }
    order
}

/// Clauses over at most this many variables tie their variables into one block
/// ([`order_blocks`]); wider clauses (a request over all masters, an initial condition over all
/// outputs) are read as shared context, not as ties.
const BLOCK_CLAUSE_VARS: usize = 4;

/// Hubs-then-blocks order: the shared variables on top, then each repeated block contiguous.
///
/// A spec over `n` components (masters, senders) typically has a few variables every component
/// reads (`hmaster`, `decide`) and, per component, a small group tied together by narrow
/// clauses. A BDD over such groups stays small when the shared variables come first: below
/// them the function splits into one independent part per group. FORCE does not find this,
/// since the wide clauses pull the groups' variables apart (on AMBA 5 it scatters the masters'
/// variables and the fixpoint sets grow three times as large).
///
/// The blocks are the connected components of the graph in which the variables of every
/// non-initial clause over at most [`BLOCK_CLAUSE_VARS`] variables are tied, after removing
/// hubs (highest degree first) until no component has more than a third of the variables.
/// Blocks of at least two variables that come in a family of three or more alike (same
/// owners and domains, same number of clauses inside) go last, each contiguous, in the order
/// of `base`; every other variable keeps its place in `base` ahead of them. `None` if no such
/// family exists (the order would be `base`).
fn order_blocks(spec: &Spec, supports: &[Vec<VarId>], base: &[VarId]) -> Option<Vec<VarId>> {
    let n = spec.vars.len();
    let narrow: Vec<&Vec<VarId>> = supports
        .iter()
        .zip(&spec.clauses)
        .filter(|(sup, c)| {
            !matches!(c.kind, ClauseKind::EnvInit | ClauseKind::SysInit)
                && sup.len() <= BLOCK_CLAUSE_VARS
        })
        .map(|(sup, _)| sup)
        .collect();
    let mut adj: Vec<Vec<VarId>> = vec![Vec::new(); n];
    for sup in &narrow {
        for &a in sup.iter() {
            for &b in sup.iter() {
                if a != b && !adj[a].contains(&b) {
                    adj[a].push(b);
                }
            }
        }
    }
    let mut pos = vec![0; n];
    for (i, &v) in base.iter().enumerate() {
        pos[v] = i;
    }
    let components = |removed: &[bool]| -> Vec<Vec<VarId>> {
        let mut seen = removed.to_vec();
        let mut out = Vec::new();
        for &v0 in base {
            if seen[v0] {
                continue;
            }
            seen[v0] = true;
            let mut comp = vec![v0];
            let mut i = 0;
            while i < comp.len() {
                for &w in &adj[comp[i]] {
                    if !seen[w] {
                        seen[w] = true;
                        comp.push(w);
                    }
                }
                i += 1;
            }
            comp.sort_by_key(|v| pos[*v]);
            out.push(comp);
        }
        out
    };
    let mut removed = vec![false; n];
    let mut degree: Vec<usize> = adj.iter().map(|a| a.len()).collect();
    let blocks = loop {
        let blocks = components(&removed);
        if blocks.iter().map(|c| c.len()).max().unwrap_or(0) * 3 <= n {
            break blocks;
        }
        // The next hub: highest degree among the remaining variables, earliest in `base`.
        let hub = base
            .iter()
            .copied()
            .filter(|v| !removed[*v])
            .max_by_key(|v| (degree[*v], std::cmp::Reverse(pos[*v])))?;
        removed[hub] = true;
        for &w in &adj[hub] {
            degree[w] -= 1;
        }
    };
    let signature = |block: &[VarId]| {
        let mut vars: Vec<(bool, i64)> = block
            .iter()
            .map(|v| {
                let values = spec.domain_values(&spec.vars[*v].domain);
                (
                    spec.vars[*v].owner == Owner::Env,
                    values.end() - values.start(),
                )
            })
            .collect();
        vars.sort_unstable();
        let inside = narrow
            .iter()
            .filter(|sup| sup.iter().all(|v| block.contains(v)))
            .count();
        (vars, inside)
    };
    let signatures: Vec<_> = blocks.iter().map(|b| signature(b)).collect();
    let mut last = vec![false; n];
    let mut family: Vec<&Vec<VarId>> = Vec::new();
    for (block, sig) in blocks.iter().zip(&signatures) {
        if block.len() >= 2 && signatures.iter().filter(|t| *t == sig).count() >= 3 {
            for &v in block {
                last[v] = true;
            }
            family.push(block);
        }
    }
    if family.is_empty() {
        return None;
    }
    let mut order: Vec<VarId> = base.iter().copied().filter(|v| !last[*v]).collect();
    for block in family {
        order.extend(block);
    }
    Some(order)
}

/// FORCE (Aloul, Markov, Sakallah 2003): move each variable to the mean centre of gravity of
/// the clauses it occurs in, repeatedly.
fn order_force(spec: &Spec, supports: &[Vec<VarId>], start: &[VarId]) -> Vec<VarId> {
    let n = spec.vars.len();
    let mut pos = vec![0f64; n];
    for (i, &v) in start.iter().enumerate() {
        pos[v] = i as f64;
    }
    let edges: Vec<&Vec<VarId>> = supports.iter().filter(|s| s.len() > 1).collect();
    let mut order = start.to_vec();
    for _ in 0..30 {
        let mut sum = vec![0f64; n];
        let mut cnt = vec![0usize; n];
        for e in &edges {
            let c = e.iter().map(|v| pos[*v]).sum::<f64>() / e.len() as f64;
            for &v in e.iter() {
                sum[v] += c;
                cnt[v] += 1;
            }
        }
        let mut next: Vec<(f64, VarId)> = (0..n)
            .map(|v| {
                (
                    if cnt[v] > 0 {
                        sum[v] / cnt[v] as f64
                    } else {
                        pos[v]
                    },
                    v,
                )
            })
            .collect();
        next.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let new_order: Vec<VarId> = next.iter().map(|(_, v)| *v).collect();
        if new_order == order {
            break;
        }
        order = new_order;
        for (i, &v) in order.iter().enumerate() {
            pos[v] = i as f64;
        }
    }
    order
}

/// Encodes a spec under the order options, picking the best candidate order when asked.
pub fn encode(spec: &Spec, opts: &EncodeOptions) -> Result<Game, EncodeError> {
    let supports = clause_supports(spec);
    match fixed_order(spec, &supports, &opts.order) {
        Some(order) => encode_with_order(spec, &order, opts),
        None => encode_by_trial(spec, &supports, opts).map(|(g, _)| g),
    }
}

/// The order `choice` names, or `None` for [`OrderChoice::Auto`] (chosen by trial).
fn fixed_order(spec: &Spec, supports: &[Vec<VarId>], choice: &OrderChoice) -> Option<Vec<VarId>> {
    match choice {
        OrderChoice::Auto => None,
        OrderChoice::Declaration => Some(order_declaration(spec)),
        OrderChoice::FirstUse => Some(order_first_use(spec, supports)),
        OrderChoice::Force => Some(order_force(
            spec,
            supports,
            &order_first_use(spec, supports),
        )),
    }
}

/// Encodes under each candidate order and keeps the game whose trial costs least, with the
/// clause BDDs it was assembled from.
fn encode_by_trial(
    spec: &Spec,
    supports: &[Vec<VarId>],
    opts: &EncodeOptions,
) -> Result<(Game, ClauseBdds), EncodeError> {
    let decl = order_declaration(spec);
    let first = order_first_use(spec, supports);
    let rev: Vec<VarId> = decl.iter().rev().copied().collect();
    let mut candidates: Vec<Vec<VarId>> = Vec::new();
    let force_first = order_force(spec, supports, &first);
    let force_decl = order_force(spec, supports, &decl);
    let blocks = [&force_first, &force_decl]
        .into_iter()
        .filter_map(|base| order_blocks(spec, supports, base));
    let mut all: Vec<Vec<VarId>> = blocks.collect();
    all.extend([
        force_first,
        force_decl,
        order_force(spec, supports, &rev),
        first,
        order_first_use_guarantees(spec, supports),
        decl,
    ]);
    for o in all {
        if !candidates.contains(&o) {
            candidates.push(o);
        }
    }
    // Cheapest first: sort by the size of the system relation (with the probe's budget), so
    // that the first trial is the transition-size choice and bounds the others.
    let mut sized = probe_orders(spec, candidates, opts)?;
    sized.sort_by_key(|(size, _, _)| *size);
    let smallest = sized.first().map_or(0, |(s, _, _)| *s);
    // A relation that outgrew the probe's budget (see `probe_orders`) is far larger, or far
    // costlier to build, than one that did not, though its reported size
    // (budget plus clause sizes) may fall within 8 times the smallest: not worth encoding
    // (on GenBuf 64, four such orders, each over a million nodes, took most of the encoding).
    let any_fits = sized.iter().any(|(_, exceeded, _)| !exceeded);
    let mut best: Option<(usize, u64, Game, ClauseBdds)> = None;
    for (size, exceeded, order) in sized {
        if opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            return Err(EncodeError::Cancelled);
        }
        // Orders whose relation is far larger than the smallest are not tried.
        if best.is_some() && (size > smallest.saturating_mul(8).max(1000) || exceeded && any_fits) {
            continue;
        }
        let encoded = ClauseBdds::with_order(spec, &order, opts)
            .and_then(|bank| Ok((bank.game(spec, |_| true)?, bank)));
        let (game, bank) = match encoded {
            Ok(g) => g,
            Err(EncodeError::NodeLimit(_)) => continue,
            Err(e) => return Err(e),
        };
        // A candidate whose single product outgrows the best total cannot win.
        // The first trial gets a budget proportional to the relation, so that a trial cannot
        // cost more than solving would.
        let first_limit = smallest
            .saturating_mul(20)
            .max(100_000)
            .min(opts.node_limit);
        let limit = best.as_ref().map_or(first_limit, |(c, _, _, _)| *c + 3);
        if let Ok(Some((cost, work))) = trial_cost(&game, limit, u64::MAX, opts.cancel.as_deref()) {
            if best.as_ref().is_none_or(|(c, _, _, _)| cost < *c) {
                best = Some((cost, work, game, bank));
            }
        }
    }
    let (game, mut bank) = match best {
        Some((_, work, g, bank)) => (choose_partition(spec, g, work, &bank, opts)?, bank),
        None => {
            let bank = ClauseBdds::with_order(spec, &order_first_use(spec, supports), opts)?;
            (bank.game(spec, |_| true)?, bank)
        }
    };
    bank.sys_cluster_size = game.sys_cluster_size;
    Ok((game, bank))
}

/// Cluster caps tried for the system relation besides the configured one.
const TRIAL_CAPS: [usize; 4] = [150, 300, 600, 1200];

/// Re-partitions the system relation of `game` into clusters of at most each of
/// [`TRIAL_CAPS`] nodes (those below the configured cap) and keeps the partition whose trial
/// ([`trial_cost`]) does the least work (`work` is that of `game`). One cluster is best for
/// GenBuf; on AMBA, a few clusters of a few hundred nodes each quantify early enough to more
/// than halve the solving time.
fn choose_partition(
    spec: &Spec,
    game: Game,
    work: u64,
    bank: &ClauseBdds,
    opts: &EncodeOptions,
) -> Result<Game, EncodeError> {
    let cancel = opts.cancel.as_deref();
    let mut best_work = work;
    let mut best = game;
    // A candidate's single product may not grow far beyond what the whole relation builds.
    let limit = opts
        .node_limit
        .min(best.sys_trans.size().saturating_mul(40).max(200_000));
    let mut tried: Vec<Vec<usize>> = vec![cluster_sizes(&best.sys_trans)];
    for cap in TRIAL_CAPS.into_iter().filter(|c| *c < opts.cluster_size) {
        let g = match bank.game_with(spec, |_| true, cap) {
            Ok(g) => g,
            Err(EncodeError::NodeLimit(_)) => continue,
            Err(e) => return Err(e),
        };
        let sizes = cluster_sizes(&g.sys_trans);
        if tried.contains(&sizes) {
            continue;
        }
        tried.push(sizes);
        if let Ok(Some((_, w))) = trial_cost(&g, limit, best_work, cancel) {
            if w < best_work {
                best_work = w;
                best = g;
            }
        }
    }
    Ok(best)
}

fn cluster_sizes(r: &Relation) -> Vec<usize> {
    r.clusters.iter().map(|c| c.bdd.size()).collect()
}

/// Nodes of the system products built by a few steps of the first inner fixpoint,
/// `X := (J^s_0 ∧ ◯true) ∨ (¬J^e_0 ∧ ◯X)` from `X = true`: where the solver's time goes,
/// measured under this encoding's order; and the work of those steps ([`bdd::work`]), or
/// `None` (or an error) once it exceeds `budget`.
fn trial_cost(
    g: &Game,
    limit: usize,
    budget: u64,
    cancel: Option<&AtomicBool>,
) -> Result<Option<(usize, u64)>, NodeLimitExceeded> {
    // One step of a trial can take far more than the budget: stop inside the operation.
    bdd::with_work_budget(budget.saturating_add(1), || {
        let w0 = bdd::work();
        let mut cost = 0;
        let mut cox = |s: &Bdd| -> Result<Bdd, NodeLimitExceeded> {
            let sys = g.sys_trans.and_exists(&g.prime(s), limit)?;
            cost += sys.size();
            let bad = g.env_trans.and_not_exists(&sys, limit)?;
            Ok(bad.not())
        };
        let t = g.vars.mk_true();
        let start = cox(&t)?.and(&g.sys_justice[0]);
        let nj = g.env_justice[0].not();
        let mut x = t;
        for _ in 0..6 {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) || bdd::work() - w0 > budget {
                break;
            }
            let xn = start.or(&nj.and(&cox(&x)?));
            if xn.size() == x.size() && xn.iff(&x).is_true() {
                break;
            }
            x = xn;
        }
        let work = bdd::work() - w0;
        Ok((work <= budget).then_some((cost, work)))
    })
}

/// The order probe's budget on the monolithic system relation, before any candidate finished.
const PROBE_NODES: usize = 200_000;

/// A candidate order's monolithic system relation, built one clause at a time.
struct Probe {
    /// The system safety clauses under this order, smallest first.
    clauses: Vec<Bdd>,
    /// Nodes of all clauses together.
    sum: usize,
    /// The conjunction of `clauses[..next]`.
    acc: Bdd,
    next: usize,
    /// Nodes built so far (the sizes of the partial conjunctions, summed).
    work: usize,
    /// The relation's size once finished; past the budget, the budget plus `sum` (so that
    /// among candidates that all exceed it, the one with the smallest clauses sorts first).
    outcome: Option<(usize, bool)>,
}

/// Sizes of the monolithic system transition relation under each order, as
/// `(size, exceeded the budget, order)`; orders whose clauses cannot be encoded within the
/// probe's limits are left out.
///
/// The probes race: the one that has built the fewest nodes so far takes the next step. Once
/// one has finished, the budget becomes 50 times its relation (between 20 000 and 200 000
/// nodes: intermediate conjunctions can exceed the final size), and a probe that has built 8
/// times the nodes the cheapest finished one needed stops as exceeded: such an order is far
/// worse for the transition clauses, and building its relation was most of the encoding time
/// (GenBuf 24: three such candidates took 1.5 s before the 6 000-node one, probed after them,
/// took 0.01 s).
fn probe_orders(
    spec: &Spec,
    orders: Vec<Vec<VarId>>,
    opts: &EncodeOptions,
) -> Result<Vec<(usize, bool, Vec<VarId>)>, EncodeError> {
    let mut probes = Vec::new();
    let mut kept = Vec::new();
    for order in orders {
        let mut enc = encoder(spec, &order, opts)?;
        // A clause far larger than the budget means the order is bad for it: stop encoding it
        // there (the final encoding, under the chosen order, has the full node limit).
        enc.limit = enc.limit.min(PROBE_NODES.saturating_mul(4));
        let mut clauses = Vec::new();
        let mut failed = false;
        for c in spec
            .clauses
            .iter()
            .filter(|c| c.kind == ClauseKind::SysSafety)
        {
            match enc.bool(&c.expr, &c.display_name()) {
                Ok(b) => clauses.push(b),
                Err(EncodeError::NodeLimit(_)) => {
                    failed = true;
                    break;
                }
                Err(e) => return Err(e),
            }
        }
        if failed {
            continue;
        }
        clauses.sort_by_key(|b| b.size());
        probes.push(Probe {
            sum: clauses.iter().map(|b| b.size()).sum(),
            clauses,
            acc: enc.vars.mk_true(),
            next: 0,
            work: 0,
            outcome: None,
        });
        kept.push(order);
    }
    let mut cap = PROBE_NODES;
    let mut cheapest: Option<usize> = None;
    loop {
        if opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            return Err(EncodeError::Cancelled);
        }
        let Some(p) = probes
            .iter_mut()
            .filter(|p| p.outcome.is_none())
            .min_by_key(|p| p.work)
        else {
            break;
        };
        if cheapest.is_some_and(|w| p.work > w.saturating_mul(8)) {
            p.outcome = Some((cap + p.sum, true));
            continue;
        }
        let Some(clause) = p.clauses.get(p.next) else {
            let size = p.acc.size();
            p.outcome = Some((size, false));
            cheapest = Some(cheapest.map_or(p.work, |w| w.min(p.work)));
            cap = cap.min(size.saturating_mul(50).clamp(20_000, PROBE_NODES));
            continue;
        };
        match Bdd::binary_op_with_limit(cap, &p.acc, clause, op_function::and) {
            Some(r) => {
                p.work += r.size();
                p.acc = r;
                p.next += 1;
            }
            None => p.outcome = Some((cap + p.sum, true)),
        }
    }
    Ok(probes
        .into_iter()
        .zip(kept)
        .filter_map(|(p, order)| p.outcome.map(|(size, exceeded)| (size, exceeded, order)))
        .collect())
}

fn encoder<'a>(
    spec: &'a Spec,
    order: &[VarId],
    opts: &EncodeOptions,
) -> Result<Encoder<'a>, EncodeError> {
    let mut var_bits = vec![Vec::new(); spec.vars.len()];
    let mut offsets = vec![0; spec.vars.len()];
    let mut slot = 0;
    for &v in order {
        let d = &spec.vars[v].domain;
        let vals = spec.domain_values(d);
        offsets[v] = *vals.start();
        let size = vals.end() - vals.start() + 1;
        let nb = bits_for(size);
        var_bits[v] = (slot..slot + nb).collect();
        slot += nb;
    }
    if slot > 16000 {
        return Err(EncodeError::TooManyBits(slot));
    }
    let vars = BddVariableSet::new_anonymous((2 * slot) as u16);
    Ok(Encoder {
        spec,
        vars,
        var_bits,
        offsets,
        limit: opts.node_limit,
    })
}

/// Encodes a spec under a given order of its variables.
pub fn encode_with_order(
    spec: &Spec,
    order: &[VarId],
    opts: &EncodeOptions,
) -> Result<Game, EncodeError> {
    ClauseBdds::with_order(spec, order, opts)?.game(spec, |_| true)
}

/// Every clause of a spec encoded once under one variable order. The game of any subset of
/// the clauses is assembled from it without encoding again (the core finder in
/// the explanations check many subsets), and all those games share one BDD variable set.
#[doc(hidden)]
#[derive(Clone, Debug)]
pub struct ClauseBdds {
    vars: BddVariableSet,
    var_bits: Vec<Vec<usize>>,
    offsets: Vec<i64>,
    order: Vec<VarId>,
    masks: [Vec<bool>; 4],
    /// One BDD per clause of [`Spec::clauses`], in the same order.
    pub clauses: Vec<Bdd>,
    /// Domain constraints: env and sys initial (unprimed), env and sys transition (primed).
    domains: [Vec<Bdd>; 4],
    cluster_size: usize,
    /// Cluster cap of the system relation (the order trial may choose one below
    /// `cluster_size`).
    sys_cluster_size: usize,
    node_limit: usize,
}

impl ClauseBdds {
    /// Encodes every clause of `spec`, choosing the order as [`encode`] does.
    pub fn new(spec: &Spec, opts: &EncodeOptions) -> Result<ClauseBdds, EncodeError> {
        let supports = clause_supports(spec);
        match fixed_order(spec, &supports, &opts.order) {
            Some(order) => ClauseBdds::with_order(spec, &order, opts),
            // The trial's winner comes with its clause BDDs (and its system cluster cap).
            None => Ok(encode_by_trial(spec, &supports, opts)?.1),
        }
    }

    /// Encodes every clause of `spec` under `order`.
    pub fn with_order(
        spec: &Spec,
        order: &[VarId],
        opts: &EncodeOptions,
    ) -> Result<ClauseBdds, EncodeError> {
        let enc = encoder(spec, order, opts)?;
        let nv = enc.vars.num_vars() as usize;
        let mut masks = [
            vec![false; nv],
            vec![false; nv],
            vec![false; nv],
            vec![false; nv],
        ];
        for (v, var) in spec.vars.iter().enumerate() {
            for &slot in &enc.var_bits[v] {
                let env = var.owner == Owner::Env;
                masks[if env { 0 } else { 1 }][2 * slot + 1] = true;
                masks[if env { 2 } else { 3 }][2 * slot] = true;
            }
        }
        let mut clauses = Vec::with_capacity(spec.clauses.len());
        for c in &spec.clauses {
            clauses.push(enc.bool(&c.expr, &c.display_name())?);
        }
        let mut domains: [Vec<Bdd>; 4] = Default::default();
        for (v, var) in spec.vars.iter().enumerate() {
            let cur = enc.domain(v, false);
            if cur.is_true() {
                continue;
            }
            let nxt = enc.domain(v, true);
            let env = var.owner == Owner::Env;
            domains[if env { 0 } else { 1 }].push(cur);
            domains[if env { 2 } else { 3 }].push(nxt);
        }
        Ok(ClauseBdds {
            var_bits: enc.var_bits,
            offsets: enc.offsets,
            vars: enc.vars,
            order: order.to_vec(),
            masks,
            clauses,
            domains,
            cluster_size: opts.cluster_size,
            sys_cluster_size: opts.cluster_size,
            node_limit: opts.node_limit,
        })
    }

    /// The conjunction of the domain constraints of `owner`'s variables, current or next.
    pub fn domain(&self, owner: Owner, primed: bool) -> Bdd {
        let k = (owner == Owner::Sys) as usize + 2 * primed as usize;
        let mut r = self.vars.mk_true();
        for d in &self.domains[k] {
            r = r.and(d);
        }
        r
    }

    /// The game of the clauses `i` with `keep(i)` (domain constraints are always kept).
    pub fn game(&self, spec: &Spec, keep: impl Fn(usize) -> bool) -> Result<Game, EncodeError> {
        self.game_with(spec, keep, self.sys_cluster_size)
    }

    /// [`ClauseBdds::game`] with the system relation in clusters of at most `cap` nodes.
    pub fn game_with(
        &self,
        spec: &Spec,
        keep: impl Fn(usize) -> bool,
        cap: usize,
    ) -> Result<Game, EncodeError> {
        let limit = self.node_limit;
        let check = |b: Bdd| -> Result<Bdd, EncodeError> {
            if b.size() > limit {
                Err(EncodeError::NodeLimit(NodeLimitExceeded { limit }))
            } else {
                Ok(b)
            }
        };
        let mut env_init = self.vars.mk_true();
        let mut sys_init = self.vars.mk_true();
        let mut env_safety = Vec::new();
        let mut sys_safety = Vec::new();
        let mut env_justice = Vec::new();
        let mut sys_justice = Vec::new();
        for (i, c) in spec.clauses.iter().enumerate() {
            if !keep(i) {
                continue;
            }
            let b = &self.clauses[i];
            match c.kind {
                ClauseKind::EnvInit => env_init = check(env_init.and(b))?,
                ClauseKind::SysInit => sys_init = check(sys_init.and(b))?,
                ClauseKind::EnvSafety => env_safety.push(b.clone()),
                ClauseKind::SysSafety => sys_safety.push(b.clone()),
                ClauseKind::EnvJustice => env_justice.push(b.clone()),
                ClauseKind::SysJustice => sys_justice.push(b.clone()),
            }
        }
        let [env_dom, sys_dom, env_dom_next, sys_dom_next] = &self.domains;
        for d in env_dom {
            env_init = env_init.and(d);
        }
        // An initial assumption that reads sys variables or next values (Spectra's, through a
        // define or a counter): the environment's initial condition is its projection on the
        // current env variables, `∃y, x', y'. θe`, as Spectra's initial check
        // `∀x. (θe → ∃y. θs ∧ Z)` reads it (the other variables of `θe` are free there, and
        // the check asks for all their values).
        let beyond: Vec<bool> = (0..self.masks[2].len())
            .map(|v| v % 2 == 1 || self.masks[3][v])
            .collect();
        if env_init.support_set().iter().any(|v| beyond[v.to_index()]) {
            env_init = bdd::exists(&env_init, &beyond, limit)?;
        }
        for d in sys_dom {
            sys_init = sys_init.and(d);
        }
        env_safety.extend(env_dom_next.iter().cloned());
        sys_safety.extend(sys_dom_next.iter().cloned());
        if env_justice.is_empty() {
            env_justice.push(self.vars.mk_true());
        }
        if sys_justice.is_empty() {
            sys_justice.push(self.vars.mk_true());
        }
        let [env_primed, sys_primed, env_unprimed, sys_unprimed] = self.masks.clone();
        let env_trans = partition(env_safety, &env_primed, self.cluster_size, limit)?;
        let sys_trans = partition(sys_safety, &sys_primed, cap, limit)?;
        Ok(Game {
            vars: self.vars.clone(),
            var_bits: self.var_bits.clone(),
            offsets: self.offsets.clone(),
            order: self.order.clone(),
            env_primed,
            sys_primed,
            env_unprimed,
            sys_unprimed,
            env_init,
            sys_init,
            env_trans,
            sys_trans,
            env_justice,
            sys_justice,
            node_limit: limit,
            sys_cluster_size: cap,
        })
    }
}

/// Orders the clauses greedily (IWLS95-style), groups neighbours into clusters of at most
/// `cap` nodes, and computes the schedule.
///
/// The order starts from a target that mentions every primed variable (a primed state set)
/// and repeatedly takes the clause that lets the most quantifiable variables retire (no other
/// remaining clause mentions them) minus the variables it brings into the product for the
/// first time; ties go to the smaller clause. Each quantifiable variable is then quantified
/// right after the last cluster that mentions it.
fn partition(
    clauses: Vec<Bdd>,
    primed: &[bool],
    cap: usize,
    limit: usize,
) -> Result<Relation, EncodeError> {
    let nv = primed.len();
    let clauses: Vec<Bdd> = clauses.into_iter().filter(|b| !b.is_true()).collect();
    let supports: Vec<Vec<usize>> = clauses
        .iter()
        .map(|b| b.support_set().into_iter().map(|v| v.to_index()).collect())
        .collect();
    let quant: Vec<Vec<usize>> = supports
        .iter()
        .map(|s| s.iter().copied().filter(|v| primed[*v]).collect())
        .collect();
    let n = clauses.len();
    // `count[v]`: remaining clauses that mention quantifiable `v`; `seen[v]`: whether the
    // product mentions `v` (at the start, the target mentions the primed variables).
    let mut count = vec![0usize; nv];
    let mut occ_q: Vec<Vec<usize>> = vec![Vec::new(); nv];
    let mut occ_s: Vec<Vec<usize>> = vec![Vec::new(); nv];
    let mut seen: Vec<bool> = (0..nv).map(|v| v % 2 == 1).collect();
    for i in 0..n {
        for &v in &quant[i] {
            count[v] += 1;
            occ_q[v].push(i);
        }
        for &v in &supports[i] {
            occ_s[v].push(i);
        }
    }
    let mut retire: Vec<i64> = (0..n)
        .map(|i| quant[i].iter().filter(|v| count[**v] == 1).count() as i64)
        .collect();
    let mut new: Vec<i64> = (0..n)
        .map(|i| supports[i].iter().filter(|v| !seen[**v]).count() as i64)
        .collect();
    let mut alive = vec![true; n];
    let mut ordered: Vec<usize> = Vec::with_capacity(n);
    for _ in 0..n {
        let mut best = usize::MAX;
        let mut best_score = (i64::MIN, i64::MIN);
        for i in (0..n).filter(|i| alive[*i]) {
            let score = (retire[i] - new[i], -(clauses[i].size() as i64));
            if score > best_score {
                best_score = score;
                best = i;
            }
        }
        alive[best] = false;
        ordered.push(best);
        for &v in &quant[best] {
            count[v] -= 1;
            if count[v] == 1 {
                if let Some(&j) = occ_q[v].iter().find(|j| alive[**j]) {
                    retire[j] += 1;
                }
            }
        }
        for &v in &supports[best] {
            if !seen[v] {
                seen[v] = true;
                for &j in occ_s[v].iter().filter(|j| alive[**j]) {
                    new[j] -= 1;
                }
            }
        }
    }
    let mut clusters: Vec<Bdd> = Vec::new();
    // When the whole conjunction fits, build it as a balanced tree of neighbours in that
    // order: conjoining the clauses one by one into a growing relation costs its size per
    // clause (most of the encoding time of GenBuf 64).
    if let Some(all) = conjoin_balanced(ordered.iter().map(|i| &clauses[*i]), cap) {
        clusters.push(all);
    } else {
        // Cluster consecutive clauses up to the size cap.
        for &i in &ordered {
            let b = &clauses[i];
            if let Some(cb) = clusters.last_mut() {
                if cb.size() < cap {
                    if let Some(joined) = Bdd::binary_op_with_limit(
                        cap.max(limit.min(cap * 4)),
                        cb,
                        b,
                        op_function::and,
                    ) {
                        if joined.size() <= cap {
                            *cb = joined;
                            continue;
                        }
                    }
                }
            }
            clusters.push(b.clone());
        }
    }
    // Schedule: a primed variable is quantified after the last cluster mentioning it.
    let mut last = vec![usize::MAX; nv];
    for (k, c) in clusters.iter().enumerate() {
        for v in c.support_set() {
            if primed[v.to_index()] {
                last[v.to_index()] = k;
            }
        }
    }
    let pre_quantify: Vec<bool> = (0..nv)
        .map(|v| primed[v] && last[v] == usize::MAX)
        .collect();
    let clusters = clusters
        .into_iter()
        .enumerate()
        .map(|(k, bdd)| Cluster {
            bdd,
            quantify: (0..nv).map(|v| primed[v] && last[v] == k).collect(),
        })
        .collect();
    Ok(Relation {
        pre_quantify,
        clusters,
    })
}

/// The conjunction of `items` as a balanced tree (neighbours first), or `None` as soon as an
/// intermediate result exceeds `cap` nodes.
fn conjoin_balanced<'b>(items: impl Iterator<Item = &'b Bdd>, cap: usize) -> Option<Bdd> {
    let mut level: Vec<Bdd> = items.cloned().collect();
    if level.is_empty() {
        return None;
    }
    while level.len() > 1 {
        let mut next = Vec::with_capacity(level.len().div_ceil(2));
        let mut it = level.into_iter();
        while let Some(a) = it.next() {
            match it.next() {
                Some(b) => {
                    let c = Bdd::binary_op_with_limit(cap, &a, &b, op_function::and)?;
                    if c.size() > cap {
                        return None;
                    }
                    next.push(c);
                }
                None => next.push(a),
            }
        }
        level = next;
    }
    level.pop().filter(|b| b.size() <= cap)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `picked <-> f[pick]` over 30 flags, written as a chain of `ite`s.
    fn mux_spec() -> Spec {
        let n = 30;
        let flags: Vec<String> = (0..n).map(|i| format!("f{i}: bool")).collect();
        let mut e = "false".to_string();
        for i in (0..n).rev() {
            e = format!("ite(pick == {i}, f{i}, {e})");
        }
        let text = format!(
            "machine M {{ env {{ {}, pick: 0..={} }} sys {{ picked: bool }} guarantee {{ always picked <-> {e}; }} }}",
            flags.join(", "),
            n - 1
        );
        crate::check::check_str(&text).unwrap().specs.remove(0)
    }

    #[test]
    fn an_exponential_clause_under_a_bad_order_stops_at_the_node_limit() {
        let spec = mux_spec();
        // Declaration order puts `pick` below the 30 flags: the clause needs about 2^30 nodes
        // there. Every operation is bounded, so this fails at once instead of eating memory.
        let opts = EncodeOptions {
            node_limit: 1 << 16,
            ..EncodeOptions::default()
        };
        let e = encode_with_order(&spec, &order_declaration(&spec), &opts);
        assert!(matches!(e, Err(EncodeError::NodeLimit(_))), "{:?}", e.err());
        // With `pick` on top it is small, and the automatic choice finds such an order.
        let g = encode(&spec, &EncodeOptions::default()).unwrap();
        assert!(
            g.sys_trans
                .clusters
                .iter()
                .map(|c| c.bdd.size())
                .sum::<usize>()
                < 5000
        );
    }

    #[test]
    fn the_order_probes_race_and_a_costly_order_stops_as_exceeded() {
        // Twelve independent copies of `b_i <-> (a_i & c_i)`: interleaved, the relation is
        // linear; with all `a` first, then all `b`, then all `c`, it is exponential.
        let n = 12;
        let mut decl = Vec::new();
        let mut clauses = Vec::new();
        for i in 0..n {
            decl.push(format!("a{i}: bool, c{i}: bool"));
            clauses.push(format!("always next(b{i}) <-> (a{i} & c{i});"));
        }
        let bs: Vec<String> = (0..n).map(|i| format!("b{i}: bool")).collect();
        let text = format!(
            "machine M {{ env {{ {} }} sys {{ {} }} guarantee {{ {} }} }}",
            decl.join(", "),
            bs.join(", "),
            clauses.join(" ")
        );
        let spec = spec_of(&text);
        let id = |name: &str| spec.vars.iter().position(|v| v.name == name).unwrap();
        let interleaved: Vec<VarId> = (0..n)
            .flat_map(|i| {
                [
                    id(&format!("a{i}")),
                    id(&format!("c{i}")),
                    id(&format!("b{i}")),
                ]
            })
            .collect();
        let separated: Vec<VarId> = ["a", "b", "c"]
            .iter()
            .flat_map(|r| (0..n).map(move |i| format!("{r}{i}")))
            .map(|name| id(&name))
            .collect();
        let probed = probe_orders(
            &spec,
            vec![separated.clone(), interleaved.clone()],
            &EncodeOptions::default(),
        )
        .unwrap();
        let of = |o: &Vec<VarId>| {
            probed
                .iter()
                .find(|(_, _, p)| p == o)
                .map(|(s, e, _)| (*s, *e))
        };
        let (good, good_exceeded) = of(&interleaved).expect("the interleaved order is probed");
        assert!(!good_exceeded && good < 200, "interleaved: {good} nodes");
        if let Some((_, exceeded)) = of(&separated) {
            assert!(
                exceeded,
                "the separated order is far costlier and stops as exceeded"
            );
        }
    }

    #[test]
    fn first_use_reads_the_guarantees_first_when_asked() {
        let spec = spec_of(
            "machine M { env { e: bool, f: bool } sys { s: bool, t: bool }
             assume { always next(e) -> next(f); }
             guarantee { init s; always next(t) <-> s; always next(s) <-> f; } }",
        );
        let supports = clause_supports(&spec);
        let names = |o: Vec<VarId>| -> Vec<String> {
            o.into_iter().map(|v| spec.vars[v].name.clone()).collect()
        };
        assert_eq!(
            names(order_first_use(&spec, &supports)),
            ["e", "f", "t", "s"]
        );
        assert_eq!(
            names(order_first_use_guarantees(&spec, &supports)),
            ["t", "s", "f", "e"]
        );
    }

    fn spec_of(text: &str) -> Spec {
        crate::check::check_str(text).unwrap().specs.remove(0)
    }

    #[test]
    fn hubs_then_blocks_keeps_each_master_together_below_the_shared_variables() {
        let spec = spec_of(&uas_families::amba_gr1(4));
        let supports = clause_supports(&spec);
        let first = order_first_use(&spec, &supports);
        let base = order_force(&spec, &supports, &first);
        let order = order_blocks(&spec, &supports, &base).expect("AMBA has a family of masters");
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(
            sorted,
            (0..spec.vars.len()).collect::<Vec<_>>(),
            "a permutation"
        );
        let at = |name: &str| {
            let v = spec.vars.iter().position(|v| v.name == name).unwrap();
            order.iter().position(|w| *w == v).unwrap()
        };
        for i in 1..4 {
            let mut group: Vec<usize> = ["hbusreq", "hlock", "hgrant", "stateG10_"]
                .iter()
                .map(|r| at(&format!("{r}{i}")))
                .collect();
            group.sort_unstable();
            assert_eq!(
                group[3] - group[0],
                3,
                "master {i} is contiguous: {group:?}"
            );
            for shared in ["hmaster", "decide", "locked", "hready"] {
                assert!(at(shared) < group[0], "{shared} is above master {i}");
            }
        }
        // FORCE alone scatters them (the reason for the candidate).
        let pos = |name: &str| {
            let v = spec.vars.iter().position(|v| v.name == name).unwrap();
            base.iter().position(|w| *w == v).unwrap()
        };
        let spread = (1..4).any(|i| {
            let g: Vec<usize> = ["hbusreq", "hlock", "hgrant", "stateG10_"]
                .iter()
                .map(|r| pos(&format!("{r}{i}")))
                .collect();
            g.iter().max().unwrap() - g.iter().min().unwrap() > 3
        });
        assert!(spread, "FORCE already keeps the masters together");
    }

    #[test]
    fn hubs_then_blocks_needs_a_family() {
        // Two alike blocks are not a family of three: no candidate.
        let spec = spec_of(
            "machine M { env { a0: bool, a1: bool } sys { b0: bool, b1: bool }
             guarantee { always next(b0) <-> a0; always next(b1) <-> a1; } }",
        );
        let supports = clause_supports(&spec);
        assert_eq!(
            order_blocks(&spec, &supports, &order_declaration(&spec)),
            None
        );
        let spec = spec_of(
            "machine M { env { a0: bool, a1: bool, a2: bool, g: bool }
             sys { b0: bool, b1: bool, b2: bool }
             guarantee {
                 always next(b0) <-> (a0 & g); always next(b1) <-> (a1 & g);
                 always next(b2) <-> (a2 & g);
             } }",
        );
        let supports = clause_supports(&spec);
        let order = order_blocks(&spec, &supports, &order_declaration(&spec)).unwrap();
        let names: Vec<&str> = order.iter().map(|v| spec.vars[*v].name.as_str()).collect();
        assert_eq!(names, ["g", "a0", "b0", "a1", "b1", "a2", "b2"]);
    }
}
