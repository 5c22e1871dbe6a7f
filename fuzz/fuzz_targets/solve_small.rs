//! Target 3: parse, check, encode and solve small specs under a small node budget.
//!
//! Text that starts with `[` is read as structuredslugs, anything else as `.gr1`. Specs whose
//! variables (declared or generated) need more than `MAX_BITS` bits in all, or one variable
//! with more than `MAX_VALUES` values, are skipped: they are legal but not "small", and the
//! point here is panics, not running out of time on big games. Everything else must end in a
//! verdict or a clean error (`NodeLimit`, `IntegerTooLarge`, ..): no panic, no hang, no abort.
//! A realizable verdict must give a strategy (explicit extraction under a state budget
//! either succeeds or reports `TooLarge`, never an internal error).
#![no_main]

use libfuzzer_sys::fuzz_target;
use uas_spec::core::Domain;
use uas_spec::load::{check_source, Format};
use uas_spec::strategy::{Explicit, ExtractError, Symbolic};

const MAX_BITS: usize = 16;
const MAX_VALUES: i64 = 256;
const NODE_LIMIT: usize = 20_000;
const MAX_STATES: usize = 2_000;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let format = if text.starts_with('[') {
        Format::Slugs
    } else {
        Format::Gr1
    };
    let Ok(checked) = check_source(text, format, "Fuzz") else {
        return;
    };
    for mut spec in checked.specs {
        let mut bits = 0;
        let mut small = true;
        for v in &spec.vars {
            let n = match v.domain {
                Domain::Bool => 2,
                Domain::Int { lo, hi } => {
                    (hi as i128 - lo as i128 + 1).min(i64::MAX as i128) as i64
                }
                Domain::Enum(e) => spec.enums[e].variants.len() as i64,
            };
            if n > MAX_VALUES {
                small = false;
                break;
            }
            bits += uas_spec::encode::bits_for(n.max(1));
        }
        if !small || bits > MAX_BITS {
            continue;
        }
        spec.node_limit = Some(spec.node_limit.map_or(NODE_LIMIT, |l| l.min(NODE_LIMIT)));
        let Ok((game, sol)) = uas_spec::solve_spec(&spec) else {
            continue;
        };
        if sol.realizable {
            let strat = Symbolic::new(&game, &sol, spec.init).expect("realizable without memory");
            match Explicit::extract(&spec, &strat, MAX_STATES) {
                Ok(_) | Err(ExtractError::TooLarge { .. }) => {}
                Err(e) => panic!("strategy extraction failed: {e}"),
            }
        }
    }
});
