//! BDD operations that `biodivine-lib-bdd` does not offer in the form a GR(1) solver needs.
//!
//! * [`and_exists`]: the relational product `∃V. a ∧ b` in one memoized pass over both node
//!   arrays. It stops as soon as one branch of a quantified variable is `true`, and it can be
//!   given a node budget. The library's `binary_op_with_exists` builds `a ∧ b` first and
//!   quantifies afterwards, which is the hot spot of every GR(1) fixpoint.
//! * [`shift`]: renames every variable `v` to `v + d`, the "priming" of a state set, as a
//!   relabelling of the node array. Sound because the variable order interleaves each
//!   unprimed bit with its primed copy, so the relabelling preserves the order; checked.

use biodivine_lib_bdd::{Bdd, BddNode, BddPointer, BddVariable};

pub(crate) mod manager;

/// The node budget of an operation was exceeded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct NodeLimitExceeded {
    /// The budget that was exceeded.
    pub limit: usize,
}

impl std::fmt::Display for NodeLimitExceeded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "a BDD grew beyond the node budget of {} nodes; raise it with `--node-limit` or `#[gr1(node_limit = N)]`",
            self.limit
        )
    }
}

impl std::error::Error for NodeLimitExceeded {}

const ZERO: u32 = 0;
const ONE: u32 = 1;
const EMPTY: u32 = u32::MAX;

#[inline]
fn mix(a: u64) -> u64 {
    // A 64-bit finalizer (murmur3's fmix64): cheap and well spread.
    let mut h = a;
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    h ^ (h >> 33)
}

#[inline]
fn hash3(v: u16, lo: u32, hi: u32) -> u64 {
    mix(((v as u64) << 48) ^ ((lo as u64) << 24) ^ (hi as u64) ^ ((hi as u64) << 40))
}

/// A lossy, direct-mapped memo of binary results (as in CUDD's computed table): a miss only
/// costs recomputation, never correctness.
struct Memo {
    slots: Vec<(u32, u32, u32)>,
    mask: usize,
}

impl Memo {
    fn new(hint: usize) -> Memo {
        let size = hint.clamp(1 << 10, 1 << 24).next_power_of_two();
        Memo {
            slots: vec![(EMPTY, EMPTY, EMPTY); size],
            mask: size - 1,
        }
    }
    #[inline]
    fn slot(&self, a: u32, b: u32) -> usize {
        (mix(((a as u64) << 32) | b as u64) as usize) & self.mask
    }
    #[inline]
    fn get(&self, a: u32, b: u32) -> Option<u32> {
        let e = self.slots[self.slot(a, b)];
        (e.0 == a && e.1 == b).then_some(e.2)
    }
    #[inline]
    fn put(&mut self, a: u32, b: u32, r: u32) {
        let i = self.slot(a, b);
        self.slots[i] = (a, b, r);
    }
}

/// The output of an operation: a hash-consed node table with 0 = false and 1 = true.
struct Arena {
    num_vars: u16,
    nodes: Vec<(u16, u32, u32)>,
    /// Open-addressing unique table of node ids (`EMPTY` = free).
    table: Vec<u32>,
    or_memo: Memo,
    limit: usize,
    /// Calls of [`Arena::or`] past the terminal cases (a measure of work).
    steps: u64,
}

impl Arena {
    fn new(num_vars: u16, limit: usize, hint: usize) -> Arena {
        let cap = (hint * 2).clamp(1 << 10, 1 << 26).next_power_of_two();
        let mut nodes = Vec::with_capacity(hint.min(1 << 24));
        nodes.push((num_vars, 0, 0));
        nodes.push((num_vars, 1, 1));
        Arena {
            num_vars,
            nodes,
            table: vec![EMPTY; cap],
            or_memo: Memo::new(hint),
            limit,
            steps: 0,
        }
    }

    #[inline]
    fn var(&self, n: u32) -> u16 {
        self.nodes[n as usize].0
    }

    fn grow(&mut self) {
        let cap = self.table.len() * 2;
        let mut table = vec![EMPTY; cap];
        let mask = cap - 1;
        for (id, &(v, lo, hi)) in self.nodes.iter().enumerate().skip(2) {
            let mut i = hash3(v, lo, hi) as usize & mask;
            while table[i] != EMPTY {
                i = (i + 1) & mask;
            }
            table[i] = id as u32;
        }
        self.table = table;
    }

    #[inline]
    fn mk(&mut self, var: u16, lo: u32, hi: u32) -> Result<u32, NodeLimitExceeded> {
        if lo == hi {
            return Ok(lo);
        }
        let mask = self.table.len() - 1;
        let mut i = hash3(var, lo, hi) as usize & mask;
        loop {
            let id = self.table[i];
            if id == EMPTY {
                break;
            }
            if self.nodes[id as usize] == (var, lo, hi) {
                return Ok(id);
            }
            i = (i + 1) & mask;
        }
        if self.nodes.len() >= self.limit {
            return Err(NodeLimitExceeded { limit: self.limit });
        }
        let n = self.nodes.len() as u32;
        self.nodes.push((var, lo, hi));
        self.table[i] = n;
        if self.nodes.len() * 2 > self.table.len() {
            self.grow();
        }
        Ok(n)
    }

    fn or(&mut self, a: u32, b: u32) -> Result<u32, NodeLimitExceeded> {
        if a == ONE || b == ONE {
            return Ok(ONE);
        }
        if a == ZERO || a == b {
            return Ok(b);
        }
        if b == ZERO {
            return Ok(a);
        }
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        self.steps += 1;
        if let Some(r) = self.or_memo.get(a, b) {
            return Ok(r);
        }
        let (va, vb) = (self.var(a), self.var(b));
        let v = va.min(vb);
        let (a0, a1) = if va == v {
            let n = self.nodes[a as usize];
            (n.1, n.2)
        } else {
            (a, a)
        };
        let (b0, b1) = if vb == v {
            let n = self.nodes[b as usize];
            (n.1, n.2)
        } else {
            (b, b)
        };
        let lo = self.or(a0, b0)?;
        let hi = self.or(a1, b1)?;
        let r = self.mk(v, lo, hi)?;
        self.or_memo.put(a, b, r);
        Ok(r)
    }

    /// Copies the BDD rooted at `root` into a `biodivine` [`Bdd`] (children before parents).
    fn export(&self, root: u32) -> Bdd {
        let mut out = vec![BddNode::mk_zero(self.num_vars)];
        if root == ZERO {
            return Bdd::from_nodes(&out).expect("false is a valid BDD");
        }
        out.push(BddNode::mk_one(self.num_vars));
        if root == ONE {
            return Bdd::from_nodes(&out).expect("true is a valid BDD");
        }
        post_order(
            root,
            self.nodes.len(),
            |n| self.nodes[n as usize],
            |v, lo, hi| {
                out.push(BddNode::mk_node(
                    BddVariable::from_index(v as usize),
                    BddPointer::from_index(lo as usize),
                    BddPointer::from_index(hi as usize),
                ));
                out.len() as u32 - 1
            },
        );
        Bdd::from_nodes(&out).expect("exported nodes form a valid BDD")
    }
}

/// Visits the inner nodes reachable from `root` (a node id below `len`, not a terminal),
/// children before parents and low child first, with an explicit stack. `node` reads a node
/// `(var, low, high)`; `emit` gets each node with its children already renamed (terminals
/// stay 0 and 1) and returns the node's new id.
fn post_order(
    root: u32,
    len: usize,
    node: impl Fn(u32) -> (u16, u32, u32),
    mut emit: impl FnMut(u16, u32, u32) -> u32,
) {
    let mut map = vec![EMPTY; len];
    map[0] = 0;
    map[1] = 1;
    let mut stack = vec![(root, false)];
    while let Some((n, expanded)) = stack.pop() {
        if map[n as usize] != EMPTY {
            continue;
        }
        let (v, lo, hi) = node(n);
        if expanded {
            map[n as usize] = emit(v, map[lo as usize], map[hi as usize]);
        } else {
            stack.push((n, true));
            if map[hi as usize] == EMPTY {
                stack.push((hi, false));
            }
            if map[lo as usize] == EMPTY {
                stack.push((lo, false));
            }
        }
    }
}

/// `true` for each variable index to quantify.
pub type VarMask = [bool];

struct AndExists<'a> {
    a: &'a Bdd,
    b: &'a Bdd,
    quant: &'a VarMask,
    arena: Arena,
    cache: Memo,
    /// Calls of [`AndExists::rec`] (a measure of work).
    steps: u64,
    /// The steps this operation may take ([`with_work_budget`]).
    max_steps: u64,
    /// The pointer of `b` that stands for `false` (1 instead of 0 when `b` is negated).
    b_false: u32,
    /// The pointer of `b` that stands for `true`.
    b_true: u32,
}

impl AndExists<'_> {
    #[inline]
    fn node(bdd: &Bdd, p: u32) -> (u16, u32, u32) {
        let ptr = BddPointer::from_index(p as usize);
        (
            var_index(bdd.var_of(ptr)),
            bdd.low_link_of(ptr).to_index() as u32,
            bdd.high_link_of(ptr).to_index() as u32,
        )
    }

    fn rec(&mut self, pa: u32, pb: u32) -> Result<u32, NodeLimitExceeded> {
        self.steps += 1;
        if self.steps > self.max_steps {
            return Err(NodeLimitExceeded {
                limit: self.arena.limit,
            });
        }
        // `b_false`/`b_true`: the terminals of `b`, swapped when `b` is read negated.
        if pa == ZERO || pb == self.b_false {
            return Ok(ZERO);
        }
        if pa == ONE && pb == self.b_true {
            return Ok(ONE);
        }
        if let Some(r) = self.cache.get(pa, pb) {
            return Ok(r);
        }
        let (va, a0, a1) = Self::node(self.a, pa);
        let (vb, b0, b1) = Self::node(self.b, pb);
        let v = va.min(vb);
        let (a0, a1) = if va == v { (a0, a1) } else { (pa, pa) };
        let (b0, b1) = if vb == v { (b0, b1) } else { (pb, pb) };
        let r = if self.quant[v as usize] {
            let lo = self.rec(a0, b0)?;
            if lo == ONE {
                ONE
            } else {
                let hi = self.rec(a1, b1)?;
                self.arena.or(lo, hi)?
            }
        } else {
            let lo = self.rec(a0, b0)?;
            let hi = self.rec(a1, b1)?;
            self.arena.mk(v, lo, hi)?
        };
        self.cache.put(pa, pb, r);
        Ok(r)
    }
}

fn var_index(v: BddVariable) -> u16 {
    v.to_index() as u16
}

fn root(b: &Bdd) -> u32 {
    if b.is_false() {
        ZERO
    } else if b.is_true() {
        ONE
    } else {
        b.root_pointer().to_index() as u32
    }
}

thread_local! {
    static WORK: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
    /// The value of [`work`] past which [`and_exists`] and its kin fail.
    static WORK_LIMIT: std::cell::Cell<u64> = const { std::cell::Cell::new(u64::MAX) };
}

/// Runs `f` with a budget of `budget` more recursion steps ([`work`]) on this thread: an
/// [`and_exists`] (or [`exists`], ..) that would pass it stops and fails with
/// [`NodeLimitExceeded`], as if over its node budget. For trials that compare candidates and
/// drop every one that costs more than the best so far.
pub fn with_work_budget<T>(budget: u64, f: impl FnOnce() -> T) -> T {
    /// Restores the outer limit however `f` ends (a panic caught further up, as in a
    /// proc-macro host, must not leave later operations on this thread with the budget).
    struct Restore(u64);
    impl Drop for Restore {
        fn drop(&mut self) {
            WORK_LIMIT.with(|l| l.set(self.0));
        }
    }
    let outer = WORK_LIMIT.with(|l| l.get());
    let _restore = Restore(outer);
    WORK_LIMIT.with(|l| l.set(work().saturating_add(budget).min(outer)));
    f()
}

/// The recursion steps that [`and_exists`] (and [`exists`]) took so far on this thread: a
/// deterministic measure of work, for comparing encodings by trial.
pub fn work() -> u64 {
    WORK.with(|w| w.get())
}

/// `∃ {v | quant[v]}. a ∧ b`, failing if the result table grows beyond `limit` nodes.
pub fn and_exists(
    a: &Bdd,
    b: &Bdd,
    quant: &VarMask,
    limit: usize,
) -> Result<Bdd, NodeLimitExceeded> {
    and_exists_neg(a, b, false, quant, limit)
}

/// `∃ {v | quant[v]}. a ∧ ¬b`, without building `¬b`.
pub fn and_not_exists(
    a: &Bdd,
    b: &Bdd,
    quant: &VarMask,
    limit: usize,
) -> Result<Bdd, NodeLimitExceeded> {
    and_exists_neg(a, b, true, quant, limit)
}

fn and_exists_neg(
    a: &Bdd,
    b: &Bdd,
    negate_b: bool,
    quant: &VarMask,
    limit: usize,
) -> Result<Bdd, NodeLimitExceeded> {
    let num_vars = a.num_vars();
    debug_assert_eq!(num_vars, b.num_vars());
    let hint = (a.size() + b.size()) * 4;
    let mut op = AndExists {
        a,
        b,
        quant,
        arena: Arena::new(num_vars, limit, hint),
        cache: Memo::new(hint),
        steps: 0,
        max_steps: WORK_LIMIT.with(|l| l.get()).saturating_sub(work()),
        b_false: if negate_b { ONE } else { ZERO },
        b_true: if negate_b { ZERO } else { ONE },
    };
    // Terminal pointers are 0/1 in biodivine's arrays too, so roots map directly.
    let r = op.rec(root(a), root(b));
    WORK.with(|w| w.set(w.get() + op.steps + op.arena.steps));
    Ok(op.arena.export(r?))
}

/// `∃ {v | quant[v]}. a`.
pub fn exists(a: &Bdd, quant: &VarMask, limit: usize) -> Result<Bdd, NodeLimitExceeded> {
    and_exists(a, &true_over(a.num_vars()), quant, limit)
}

/// `∃ {v | quant[v]}. ¬a`, without building `¬a`.
pub fn not_exists(a: &Bdd, quant: &VarMask, limit: usize) -> Result<Bdd, NodeLimitExceeded> {
    and_not_exists(&true_over(a.num_vars()), a, quant, limit)
}

/// `true` over `num_vars` variables.
fn true_over(num_vars: u16) -> Bdd {
    Bdd::from_nodes(&[BddNode::mk_zero(num_vars), BddNode::mk_one(num_vars)])
        .expect("true is a valid BDD")
}

/// Renames every variable `v` of `b` to `v + delta` (a negative `delta` renames down).
///
/// Returns `None` if a renamed variable falls outside the variable set or if the renaming
/// would break the variable order (it never does for the interleaved order of
/// the encoder, where each primed bit directly follows its unprimed bit).
pub fn shift(b: &Bdd, delta: i32) -> Option<Bdd> {
    if b.is_false() || b.is_true() {
        return Some(b.clone());
    }
    let n = b.num_vars() as i32;
    let mut nodes = b.clone().to_nodes();
    for node in nodes.iter_mut().skip(2) {
        let v = node.var.to_index() as i32 + delta;
        if v < 0 || v >= n {
            return None;
        }
        node.var = BddVariable::from_index(v as usize);
    }
    // `from_nodes` checks that every edge still goes to a later variable.
    Bdd::from_nodes(&nodes).ok()
}

/// A hash of the function `b` represents, independent of how its node array is laid out
/// (two BDDs of one function under one order get the same fingerprint): a depth-first
/// numbering of the reduced graph, hashed. Equal fingerprints do not prove equality.
#[cfg(test)]
pub fn fingerprint(b: &Bdd) -> u64 {
    let mut h = mix(b.num_vars() as u64 ^ 0x9e37_79b9_7f4a_7c15);
    if b.is_false() || b.is_true() {
        return mix(h ^ b.is_true() as u64);
    }
    // Canonical ids: terminals keep 0 and 1, inner nodes are numbered in post-order.
    let mut next = 1u32;
    post_order(
        root(b),
        b.size(),
        |n| AndExists::node(b, n),
        |v, lo, hi| {
            h = mix(h ^ hash3(v, lo, hi));
            next += 1;
            next
        },
    );
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use biodivine_lib_bdd::BddVariableSet;

    /// Over 16 variables: `v_i <-> v_{i+8}` for `i < 8` (exponential under this order).
    fn far_pairs() -> (BddVariableSet, Vec<BddVariable>, Bdd) {
        let vars = BddVariableSet::new_anonymous(16);
        let v: Vec<_> = vars.variables();
        let mut a = vars.mk_true();
        for i in 0..8 {
            a = a.and(&vars.mk_var(v[i]).iff(&vars.mk_var(v[i + 8])));
        }
        (vars, v, a)
    }

    #[test]
    fn and_exists_matches_the_library() {
        let vars = BddVariableSet::new_anonymous(6);
        let v: Vec<_> = vars.variables();
        let a = vars
            .mk_var(v[0])
            .iff(&vars.mk_var(v[1]))
            .and(&vars.mk_var(v[3]).or(&vars.mk_var(v[4])));
        let b = vars
            .mk_var(v[1])
            .xor(&vars.mk_var(v[2]))
            .or(&vars.mk_not_var(v[5]).and(&vars.mk_var(v[0])));
        for mask_bits in 0..64u32 {
            let mask: Vec<bool> = (0..6).map(|i| mask_bits & (1 << i) != 0).collect();
            let qs: Vec<BddVariable> = (0..6).filter(|i| mask[*i]).map(|i| v[i]).collect();
            let expect = a.and(&b).exists(&qs);
            let got = and_exists(&a, &b, &mask, 1 << 20).unwrap();
            assert!(got.iff(&expect).is_true(), "mask {mask_bits:b}");
            let expect_not = a.and_not(&b).exists(&qs);
            let got_not = and_not_exists(&a, &b, &mask, 1 << 20).unwrap();
            assert!(got_not.iff(&expect_not).is_true(), "mask {mask_bits:b}");
            let t = vars.mk_true();
            let f = vars.mk_false();
            assert!(and_not_exists(&a, &f, &mask, 1 << 20)
                .unwrap()
                .iff(&a.exists(&qs))
                .is_true());
            assert!(and_not_exists(&a, &t, &mask, 1 << 20).unwrap().is_false());
            assert!(and_not_exists(&t, &b, &mask, 1 << 20)
                .unwrap()
                .iff(&b.not().exists(&qs))
                .is_true());
            assert!(not_exists(&b, &mask, 1 << 20)
                .unwrap()
                .iff(&b.not().exists(&qs))
                .is_true());
            assert!(exists(&a, &mask, 1 << 20)
                .unwrap()
                .iff(&a.exists(&qs))
                .is_true());
        }
    }

    #[test]
    fn fingerprint_ignores_the_layout_and_tells_functions_apart() {
        let vars = BddVariableSet::new_anonymous(6);
        let v: Vec<_> = vars.variables();
        let a = vars
            .mk_var(v[0])
            .and(&vars.mk_var(v[3]))
            .or(&vars.mk_not_var(v[1]).and(&vars.mk_var(v[5])));
        // The same function through the arena: another node layout.
        let relaid = exists(&a, &[false; 6], 1 << 20).unwrap();
        assert!(relaid.iff(&a).is_true());
        assert_ne!(
            relaid.clone().to_nodes(),
            a.clone().to_nodes(),
            "the test needs two layouts"
        );
        assert_eq!(fingerprint(&relaid), fingerprint(&a));
        let other = a.xor(&vars.mk_var(v[4]));
        assert_ne!(fingerprint(&other), fingerprint(&a));
        assert_ne!(fingerprint(&vars.mk_true()), fingerprint(&vars.mk_false()));
    }

    #[test]
    fn a_work_budget_stops_an_operation_and_is_restored() {
        let (vars, v, a) = far_pairs();
        let b = vars.mk_var(v[0]).or(&vars.mk_var(v[15]));
        let mask = vec![false; 16];
        let w0 = work();
        let full = and_exists(&a, &b, &mask, 1 << 20).unwrap();
        let cost = work() - w0;
        assert!(cost > 10, "the operation takes {cost} steps");
        let over = with_work_budget(cost / 2, || and_exists(&a, &b, &mask, 1 << 20));
        assert!(over.is_err(), "half the steps are not enough");
        let within = with_work_budget(cost * 2, || and_exists(&a, &b, &mask, 1 << 20));
        assert!(within.unwrap().iff(&full).is_true());
        // A nested budget cannot widen the outer one, and both end with their closures.
        let nested = with_work_budget(cost / 2, || {
            with_work_budget(cost * 10, || and_exists(&a, &b, &mask, 1 << 20))
        });
        assert!(nested.is_err());
        assert!(and_exists(&a, &b, &mask, 1 << 20).is_ok());
        // A panic inside the closure does not leave the budget behind.
        let caught = std::panic::catch_unwind(|| with_work_budget(0, || panic!("inside")));
        assert!(caught.is_err());
        assert!(and_exists(&a, &b, &mask, 1 << 20).is_ok());
    }

    #[test]
    fn node_limit_is_reported() {
        let (vars, _, a) = far_pairs();
        let mask = vec![false; 16];
        assert_eq!(
            and_exists(&a, &vars.mk_true(), &mask, 10),
            Err(NodeLimitExceeded { limit: 10 })
        );
    }

    #[test]
    fn shift_primes_and_unprimes() {
        let vars = BddVariableSet::new_anonymous(4);
        let v: Vec<_> = vars.variables();
        let a = vars.mk_var(v[0]).and(&vars.mk_not_var(v[2]));
        let primed = shift(&a, 1).unwrap();
        assert!(primed
            .iff(&vars.mk_var(v[1]).and(&vars.mk_not_var(v[3])))
            .is_true());
        assert!(shift(&primed, -1).unwrap().iff(&a).is_true());
        assert!(shift(&primed, 1).is_none());
    }
}
