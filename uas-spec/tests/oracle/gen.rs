//! Random, well-typed specs for the property tests, from a stream of numbers that proptest
//! shrinks (see [`Choices`]). Two flavors: the basic one (`! & | -> <-> == != <`, `next`,
//! bool / `0..=2` / `1..=3` / a 3-variant enum) and a rich one (also `^ + - ite min max in`,
//! all comparisons, `-1..=1`, `0..=4`, `-2..=2`). Both keep the state space small for the
//! brute-force oracle (at most 324 declared states, `next` in at most two liveness clauses).

/// A stream of choices: proptest shrinks the numbers towards 0, and choice 0 is always the
/// simplest option, so shrinking simplifies the spec.
struct Choices<'a> {
    data: &'a [u32],
    pos: usize,
}

impl Choices<'_> {
    fn pick(&mut self, n: u32) -> u32 {
        let v = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        v % n
    }
    fn chance(&mut self, percent: u32) -> bool {
        // 0 (the shrunk value) means "no".
        let v = self.pick(100);
        v != 0 && v <= percent
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Ty {
    Bool,
    Int,
    Color,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Ctx {
    EnvInit,
    SysInit,
    EnvSafety,
    SysSafety,
    Justice,
    /// Liveness without `next`.
    JusticeNow,
}

/// Bound on the product of the declared domains of a random spec.
const MAX_PRODUCT: usize = 324;
/// Bound on the liveness clauses with `next` in a random spec.
const MAX_NEXT_LIVENESS: usize = 2;

struct GenVar {
    name: String,
    env: bool,
    ty: Ty,
    /// Domain for ints.
    lo: i64,
    hi: i64,
}

const COLORS: [&str; 3] = ["Red", "Green", "Blue"];

struct Gen<'a> {
    c: Choices<'a>,
    vars: Vec<GenVar>,
    /// Also `+ - ite min max ^ in`, all comparisons, wider and negative ranges.
    rich: bool,
}

impl Gen<'_> {
    fn usable(&self, v: &GenVar, ctx: Ctx, next: bool) -> bool {
        match ctx {
            Ctx::EnvInit => v.env && !next,
            Ctx::SysInit | Ctx::JusticeNow => !next,
            Ctx::EnvSafety => !next || v.env,
            Ctx::SysSafety | Ctx::Justice => true,
        }
    }

    fn next_ok(ctx: Ctx) -> bool {
        matches!(ctx, Ctx::EnvSafety | Ctx::SysSafety | Ctx::Justice)
    }

    /// A variable reference of type `ty`: `(text, var index)`.
    fn var_ref(&mut self, ty: Ty, ctx: Ctx, in_next: bool) -> Option<(String, usize)> {
        let mut opts: Vec<(String, usize)> = Vec::new();
        for (i, v) in self.vars.iter().enumerate() {
            if v.ty != ty {
                continue;
            }
            if in_next {
                if self.usable(v, ctx, true) {
                    opts.push((v.name.clone(), i));
                }
                continue;
            }
            if self.usable(v, ctx, false) {
                opts.push((v.name.clone(), i));
            }
            if Self::next_ok(ctx) && self.usable(v, ctx, true) {
                opts.push((format!("next({})", v.name), i));
            }
        }
        if opts.is_empty() {
            return None;
        }
        let k = self.c.pick(opts.len() as u32) as usize;
        Some(opts.swap_remove(k))
    }

    fn bool_atom(&mut self, ctx: Ctx, in_next: bool) -> String {
        let first = self.c.pick(10);
        for attempt in 0..4 {
            let kind = match (first + attempt * 3) % 10 {
                0..=3 => 0,
                4..=6 => 1,
                7 | 8 => 2,
                _ => 3,
            };
            match kind {
                0 => {
                    if let Some((v, _)) = self.var_ref(Ty::Bool, ctx, in_next) {
                        return if self.c.chance(25) {
                            format!("!{v}")
                        } else {
                            v
                        };
                    }
                }
                1 if self.rich => {
                    if let Some(e) = self.rich_int_atom(ctx, in_next) {
                        return e;
                    }
                }
                1 => {
                    if let Some((a, i)) = self.var_ref(Ty::Int, ctx, in_next) {
                        let op = ["==", "!=", "<", "<"][self.c.pick(4) as usize];
                        let swap = self.c.chance(50);
                        let b = if self.c.chance(50) {
                            self.var_ref(Ty::Int, ctx, in_next)
                                .map(|(b, _)| b)
                                .filter(|b| *b != a)
                        } else {
                            None
                        };
                        let b = b.unwrap_or_else(|| {
                            let (lo, hi) = (self.vars[i].lo, self.vars[i].hi);
                            let k = self.c.pick((hi - lo + 1) as u32) as i64;
                            (lo + k).to_string()
                        });
                        return if swap {
                            format!("{b} {op} {a}")
                        } else {
                            format!("{a} {op} {b}")
                        };
                    }
                }
                2 if self.rich && self.c.chance(30) => {
                    if let Some((a, _)) = self.var_ref(Ty::Color, ctx, in_next) {
                        let mut set: Vec<String> = Vec::new();
                        for c in COLORS {
                            if self.c.chance(50) {
                                set.push(format!("Color::{c}"));
                            }
                        }
                        if set.is_empty() {
                            set.push(format!("Color::{}", COLORS[self.c.pick(3) as usize]));
                        }
                        return format!("{a} in {{{}}}", set.join(", "));
                    }
                }
                2 => {
                    if let Some((a, _)) = self.var_ref(Ty::Color, ctx, in_next) {
                        let op = ["==", "!="][self.c.pick(2) as usize];
                        let b = if self.c.chance(40) {
                            self.var_ref(Ty::Color, ctx, in_next)
                                .map(|(b, _)| b)
                                .filter(|b| *b != a)
                        } else {
                            None
                        };
                        let b = b.unwrap_or_else(|| {
                            format!("Color::{}", COLORS[self.c.pick(3) as usize])
                        });
                        return format!("{a} {op} {b}");
                    }
                }
                _ => {}
            }
        }
        ["true", "false"][self.c.pick(2) as usize].to_string()
    }

    fn bool_expr(&mut self, depth: u32, ctx: Ctx, in_next: bool) -> String {
        if depth == 0 || self.c.pick(4) == 0 {
            return self.bool_atom(ctx, in_next);
        }
        let ops = if Self::next_ok(ctx) && !in_next { 7 } else { 6 };
        if self.rich && self.c.chance(15) {
            let a = self.bool_expr(depth - 1, ctx, in_next);
            let b = self.bool_expr(depth - 1, ctx, in_next);
            return if self.c.chance(50) {
                format!("({a} ^ {b})")
            } else {
                let c = self.bool_expr(depth - 1, ctx, in_next);
                format!("ite({c}, {a}, {b})")
            };
        }
        match self.c.pick(ops) {
            0 => self.bool_atom(ctx, in_next),
            1 => format!("!({})", self.bool_expr(depth - 1, ctx, in_next)),
            6 => format!("next({})", self.bool_expr(depth - 1, ctx, true)),
            k => {
                let op = ["&", "|", "->", "<->"][(k - 2) as usize];
                let a = self.bool_expr(depth - 1, ctx, in_next);
                let b = self.bool_expr(depth - 1, ctx, in_next);
                format!("({a} {op} {b})")
            }
        }
    }

    /// An integer term: `(text, Some(var) if it is a plain variable, whether it mentions no
    /// variable)`.
    fn int_term(&mut self, depth: u32, ctx: Ctx, in_next: bool) -> (String, Option<usize>, bool) {
        let k = if depth == 0 {
            self.c.pick(2)
        } else {
            self.c.pick(7)
        };
        let konst = |c: i64| (c.to_string(), None, true);
        match k {
            0 => match self.var_ref(Ty::Int, ctx, in_next) {
                Some((v, i)) => (v, Some(i), false),
                None => konst(self.c.pick(6) as i64 - 1),
            },
            1 => konst(self.c.pick(6) as i64 - 1),
            2 | 3 => {
                let (a, _, ca) = self.int_term(depth - 1, ctx, in_next);
                let (b, _, cb) = self.int_term(depth - 1, ctx, in_next);
                (
                    format!("({a} {} {b})", if k == 2 { "+" } else { "-" }),
                    None,
                    ca && cb,
                )
            }
            4 => {
                let (a, _, ca) = self.int_term(depth - 1, ctx, in_next);
                (format!("-({a})"), None, ca)
            }
            5 => {
                let c = self.bool_atom(ctx, in_next);
                let (a, _, ca) = self.int_term(depth - 1, ctx, in_next);
                let (b, _, cb) = self.int_term(depth - 1, ctx, in_next);
                let cc = !self.vars.iter().any(|v| c.contains(&v.name));
                (format!("ite({c}, {a}, {b})"), None, ca && cb && cc)
            }
            _ => {
                let (a, _, ca) = self.int_term(depth - 1, ctx, in_next);
                let (b, _, cb) = self.int_term(depth - 1, ctx, in_next);
                let f = ["min", "max"][self.c.pick(2) as usize];
                (format!("{f}({a}, {b})"), None, ca && cb)
            }
        }
    }

    /// A comparison of integer terms.
    fn rich_int_atom(&mut self, ctx: Ctx, in_next: bool) -> Option<String> {
        let (a, av, ac) = match self.var_ref(Ty::Int, ctx, in_next) {
            Some((v, i)) if self.c.chance(60) => (v, Some(i), false),
            Some(_) => self.int_term(1, ctx, in_next),
            None => return None,
        };
        if let Some(i) = av.filter(|_| self.c.chance(20)) {
            // Membership, with values in range.
            let (lo, hi) = (self.vars[i].lo, self.vars[i].hi);
            let mut vals: Vec<String> = (lo..=hi)
                .filter(|_| self.c.chance(50))
                .map(|v| v.to_string())
                .collect();
            if vals.is_empty() {
                vals.push((lo + self.c.pick((hi - lo + 1) as u32) as i64).to_string());
            }
            return Some(format!("{a} in {{{}}}", vals.join(", ")));
        }
        let op = ["==", "!=", "<", "<=", ">", ">="][self.c.pick(6) as usize];
        let (mut b, bv, bc) = self.int_term(1, ctx, in_next);
        let mut a = a;
        if matches!(op, "==" | "!=") {
            // A plain variable may only be equated with a constant in its range.
            let in_range = |g: &mut Self, i: usize| {
                let (lo, hi) = (g.vars[i].lo, g.vars[i].hi);
                (lo + g.c.pick((hi - lo + 1) as u32) as i64).to_string()
            };
            if let (Some(i), true) = (av, bc) {
                b = in_range(self, i);
            } else if let (Some(i), true) = (bv, ac) {
                a = in_range(self, i);
            }
        }
        Some(if self.c.chance(50) {
            format!("{b} {op} {a}")
        } else {
            format!("{a} {op} {b}")
        })
    }

    fn clause(&mut self, ctx: Ctx) -> String {
        let depth = self.c.pick(4);
        self.bool_expr(depth, ctx, false)
    }
}

/// A random, well-typed spec from a choice stream.
pub fn gen_spec(data: &[u32]) -> String {
    gen_spec_with(data, false)
}

/// A random spec; `rich` as in [`Gen::rich`].
pub fn gen_spec_with(data: &[u32], rich: bool) -> String {
    let mut g = Gen {
        c: Choices { data, pos: 0 },
        vars: Vec::new(),
        rich,
    };
    let n_env = 1 + g.c.pick(3);
    let n_sys = 1 + g.c.pick(3);
    for k in 0..(n_env + n_sys) {
        let env = k < n_env;
        let name = if env {
            format!("e{k}")
        } else {
            format!("s{}", k - n_env)
        };
        let (ty, lo, hi) = match g.c.pick(if rich { 8 } else { 5 }) {
            0 | 1 => (Ty::Bool, 0, 1),
            2 => (Ty::Int, 0, 2),
            3 => (Ty::Color, 0, 2),
            4 => (Ty::Int, 1, 3),
            5 => (Ty::Int, -1, 1),
            6 => (Ty::Int, 0, 4),
            _ => (Ty::Int, -2, 2),
        };
        g.vars.push(GenVar {
            name,
            env,
            ty,
            lo,
            hi,
        });
    }
    // Keep the brute-force oracle fast: at most MAX_PRODUCT declared states (later variables
    // become booleans), and `next` in at most MAX_NEXT_LIVENESS liveness clauses (each one
    // adds a generated boolean).
    let size = |vars: &[GenVar]| {
        vars.iter()
            .map(|v| (v.hi - v.lo + 1) as usize)
            .product::<usize>()
    };
    while size(&g.vars) > MAX_PRODUCT {
        let v = g.vars.iter_mut().rev().find(|v| v.ty != Ty::Bool).unwrap();
        (v.ty, v.lo, v.hi) = (Ty::Bool, 0, 1);
    }
    let sem = ["forall_exists", "exists_forall", "all"][g.c.pick(3) as usize];
    let mut assume = Vec::new();
    let mut guarantee = Vec::new();
    for _ in 0..g.c.pick(3) {
        assume.push(format!("init {};", g.clause(Ctx::EnvInit)));
    }
    for _ in 0..g.c.pick(3) {
        guarantee.push(format!("init {};", g.clause(Ctx::SysInit)));
    }
    for _ in 0..g.c.pick(4) {
        assume.push(format!("always {};", g.clause(Ctx::EnvSafety)));
    }
    for _ in 0..1 + g.c.pick(4) {
        guarantee.push(format!("always {};", g.clause(Ctx::SysSafety)));
    }
    let mut with_next = 0;
    let mut live = |g: &mut Gen<'_>| {
        let ctx = if with_next < MAX_NEXT_LIVENESS {
            Ctx::Justice
        } else {
            Ctx::JusticeNow
        };
        let e = g.clause(ctx);
        with_next += e.contains("next(") as usize;
        format!("infinitely_often {e};")
    };
    for _ in 0..g.c.pick(3) {
        assume.push(live(&mut g));
    }
    for _ in 0..g.c.pick(4) {
        guarantee.push(live(&mut g));
    }
    let decl = |env: bool| -> String {
        g.vars
            .iter()
            .filter(|v| v.env == env)
            .map(|v| {
                let ty = match v.ty {
                    Ty::Bool => "bool".to_string(),
                    Ty::Int => format!("{}..={}", v.lo, v.hi),
                    Ty::Color => "Color".to_string(),
                };
                format!("{}: {ty}", v.name)
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let block = |cs: &[String]| {
        cs.iter()
            .map(|c| format!("        {c}\n"))
            .collect::<String>()
    };
    format!(
        "#[gr1(init = \"{sem}\")]\nmachine Random {{\n    enum Color {{ Red, Green, Blue }}\n    env {{ {} }}\n    sys {{ {} }}\n    assume {{\n{}    }}\n    guarantee {{\n{}    }}\n}}\n",
        decl(true),
        decl(false),
        block(&assume),
        block(&guarantee)
    )
}

/// SplitMix64, for the deterministic sample.
pub fn splitmix(seed: &mut u64) -> u64 {
    *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

pub const CHOICES: usize = 256;
