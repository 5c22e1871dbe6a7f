//! Delta debugging (Zeller and Hildebrandt's `ddmin`) over clause indices.

/// The smallest subset of `items` that still `holds`, by `ddmin`: split into `n` chunks, keep
/// a chunk or a complement that still holds, refine the split when none does. The result is
/// 1-minimal: removing any single element makes `holds` false (the last round tests every
/// complement of size `|c| - 1`). `holds(items)` is assumed; it is not tested again.
///
/// `holds` returns `Err` to abort (budget, cancellation); the error is passed through.
pub fn ddmin<E>(
    items: &[usize],
    mut holds: impl FnMut(&[usize]) -> Result<bool, E>,
) -> Result<Vec<usize>, E> {
    let mut c: Vec<usize> = items.to_vec();
    if c.is_empty() {
        return Ok(c);
    }
    // A conflict often needs no guarantee at all (e.g. generated definitions alone).
    if holds(&[])? {
        return Ok(Vec::new());
    }
    let mut n = 2usize;
    while c.len() >= 2 {
        let chunks = split(&c, n);
        let mut reduced = false;
        // Try each chunk alone.
        for ch in &chunks {
            if holds(ch)? {
                c = ch.clone();
                n = 2;
                reduced = true;
                break;
            }
        }
        if !reduced && n > 2 {
            // Try each complement (with two chunks the complements are the chunks).
            for k in 0..chunks.len() {
                let comp: Vec<usize> = chunks
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != k)
                    .flat_map(|(_, ch)| ch.iter().copied())
                    .collect();
                if holds(&comp)? {
                    c = comp;
                    n = (n - 1).max(2);
                    reduced = true;
                    break;
                }
            }
        }
        if !reduced {
            if n >= c.len() {
                break;
            }
            n = (2 * n).min(c.len());
        }
    }
    // `c` has one element here only if the empty set does not hold (tested above), so it
    // is minimal.
    Ok(c)
}

fn split(c: &[usize], n: usize) -> Vec<Vec<usize>> {
    let n = n.min(c.len()).max(1);
    let mut out = Vec::with_capacity(n);
    let mut start = 0;
    for k in 0..n {
        let end = start + (c.len() - start) / (n - k);
        out.push(c[start..end].to_vec());
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The property "contains all of `need`": the minimum is exactly `need`. Returns the
    /// core and the number of tests a caller with the engine's pruning would run (a set is
    /// not tested when a known holding subset or a known failing superset decides it, as
    /// `SubsetSolver` does).
    fn run(n: usize, need: &[usize]) -> (Vec<usize>, usize) {
        let items: Vec<usize> = (0..n).collect();
        let mut known: Vec<(Vec<usize>, bool)> = Vec::new();
        let mut calls = 0;
        let core = ddmin::<()>(&items, |s| {
            let sub = |a: &[usize], b: &[usize]| a.iter().all(|x| b.contains(x));
            for (k, r) in &known {
                if *r && sub(k, s) {
                    return Ok(true);
                }
                if !*r && sub(s, k) {
                    return Ok(false);
                }
            }
            calls += 1;
            let r = need.iter().all(|x| s.contains(x));
            known.push((s.to_vec(), r));
            Ok(r)
        })
        .unwrap();
        (core, calls)
    }

    #[test]
    fn finds_the_needed_elements() {
        for (n, need) in [
            (1usize, vec![0usize]),
            (2, vec![1]),
            (8, vec![3]),
            (8, vec![0, 7]),
            (50, vec![4, 17, 33]),
            (50, (0..50).collect()),
            (13, vec![2, 3, 5, 7, 11]),
        ] {
            let (mut core, _) = run(n, &need);
            core.sort();
            assert_eq!(core, need, "n = {n}");
        }
    }

    #[test]
    fn empty_core_when_nothing_is_needed() {
        assert_eq!(run(10, &[]).0, Vec::<usize>::new());
    }

    #[test]
    fn small_cores_take_few_tests() {
        // One needed element among 64: a binary search, not 64 tests.
        let (_, calls) = run(64, &[41]);
        assert!(calls <= 20, "{calls} tests");
        // A few needed elements among many: far fewer tests than one per element.
        let (_, calls) = run(50, &[4, 17, 33]);
        eprintln!("3 of 50: {calls} tests");
        assert!(calls <= 45, "{calls} tests");
        let (_, calls) = run(500, &[4, 170, 333, 499]);
        eprintln!("4 of 500: {calls} tests");
        assert!(calls <= 120, "{calls} tests");
    }

    #[test]
    fn one_minimal_for_non_monotone_properties() {
        // "an even number of elements, at least two": every single removal breaks it.
        let items: Vec<usize> = (0..8).collect();
        let core = ddmin::<()>(&items, |s| Ok(s.len() >= 2 && s.len() % 2 == 0)).unwrap();
        assert_eq!(core.len(), 2);
    }

    #[test]
    fn errors_abort() {
        let items: Vec<usize> = (0..9).collect();
        let mut calls = 0;
        let r = ddmin(&items, |_| {
            calls += 1;
            if calls > 2 {
                Err("stop")
            } else {
                Ok(false)
            }
        });
        assert_eq!(r, Err("stop"));
    }
}
