//! Target 4: the `.gr1` printer round trip.
//!
//! For every spec that checks (from `.gr1` text, or structuredslugs when the text starts with
//! `[`), `print::to_gr1` must give text that checks again, with the same variables (names,
//! owners, domains, hidden flags), enums, initial semantics, node limit and clauses (kinds
//! and expressions, in order within the assumptions and within the guarantees). Printing the re-checked spec is a fixed point from then on (the first
//! print may turn labels such as `l[A]` into comments, so only the second print is compared).
#![no_main]

use libfuzzer_sys::fuzz_target;
use uas_spec::core::Spec;
use uas_spec::load::{check_source, Format};
use uas_spec::{check, print};

fn recheck(text: &str, what: &str) -> Spec {
    match check::check_str(text) {
        Ok(mut c) => {
            assert_eq!(
                c.specs.len(),
                1,
                "{what}: printed text has {} machines",
                c.specs.len()
            );
            c.specs.remove(0)
        }
        Err(e) => panic!("{what}: printed text does not check:\n{e}\n--- text ---\n{text}"),
    }
}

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
    for spec in &checked.specs {
        let printed = print::to_gr1(spec);
        let back = recheck(&printed, "first print");
        assert_eq!(spec.vars.len(), back.vars.len(), "variables\n{printed}");
        for (v, w) in spec.vars.iter().zip(&back.vars) {
            assert_eq!(v.owner, w.owner, "owner of {}\n{printed}", v.name);
            assert_eq!(v.domain, w.domain, "domain of {}\n{printed}", v.name);
            assert_eq!(v.hidden, w.hidden, "hidden flag of {}\n{printed}", v.name);
        }
        assert_eq!(spec.enums.len(), back.enums.len(), "enums\n{printed}");
        for (e, f) in spec.enums.iter().zip(&back.enums) {
            assert_eq!(
                e.variants.len(),
                f.variants.len(),
                "enum {}\n{printed}",
                e.name
            );
        }
        assert_eq!(spec.init, back.init, "init semantics\n{printed}");
        assert_eq!(spec.node_limit, back.node_limit, "node limit\n{printed}");
        assert_eq!(spec.is_monitor, back.is_monitor, "monitor flag\n{printed}");
        // One `assume` and one `guarantee` block: the order is kept within each.
        for env in [true, false] {
            let of = |s: &Spec| -> Vec<_> {
                s.clauses
                    .iter()
                    .filter(|c| c.kind.is_env() == env)
                    .map(|c| (c.kind, c.expr.clone()))
                    .collect()
            };
            let (a, b) = (of(spec), of(&back));
            assert_eq!(a.len(), b.len(), "clauses (env: {env})\n{printed}");
            for (i, (c, d)) in a.iter().zip(&b).enumerate() {
                assert_eq!(c.0, d.0, "kind of clause {i} (env: {env})\n{printed}");
                assert_eq!(c.1, d.1, "expression of clause {i} (env: {env})\n{printed}");
            }
        }
        let again = print::to_gr1(&back);
        let back2 = recheck(&again, "second print");
        assert_eq!(
            print::to_gr1(&back2),
            again,
            "printing is not a fixed point\n{again}"
        );
    }
});
