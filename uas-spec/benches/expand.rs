//! Expansion time of `gr1!` on the Example 1 actuator: cold (parse, check, solve, extract,
//! emit), from the on-disk cache and from the in-process memo.
//!
//! `cargo bench -p uas-spec --bench expand`

use proc_macro2::TokenStream;
use std::str::FromStr;
use std::time::{Duration, Instant};
use uas_spec::expand::{expand_with, CacheUse, ExpandOptions};

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn time(runs: usize, opts: &ExpandOptions, src: &TokenStream, want: CacheUse) -> Duration {
    median(
        (0..runs)
            .map(|_| {
                let t = Instant::now();
                let e = expand_with(src.clone(), opts);
                let d = t.elapsed();
                assert_eq!(e.cache, want);
                std::hint::black_box(e.tokens);
                d
            })
            .collect(),
    )
}

fn main() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/specs/example1_actuator.gr1"
    ))
    .expect("the spec");
    let src = TokenStream::from_str(&text).expect("tokens");
    let dir = std::env::temp_dir().join(format!("uas-spec-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);

    let cold = time(20, &ExpandOptions::default(), &src, CacheUse::Synthesized);
    let disk = ExpandOptions::default().with_cache_dir(Some(dir.clone()));
    let first = time(1, &disk, &src, CacheUse::Synthesized);
    let cached = time(200, &disk, &src, CacheUse::Disk);
    let memo = ExpandOptions::default().with_memo(true);
    time(1, &memo, &src, CacheUse::Synthesized);
    let memoized = time(200, &memo, &src, CacheUse::Memo);
    let _ = std::fs::remove_dir_all(&dir);

    println!("gr1! expansion of examples/specs/example1_actuator.gr1 (median):");
    println!(
        "  cold (no cache)        {:>10.3} ms",
        cold.as_secs_f64() * 1e3
    );
    println!(
        "  cold, writing the cache{:>10.3} ms",
        first.as_secs_f64() * 1e3
    );
    println!(
        "  from the disk cache    {:>10.3} ms",
        cached.as_secs_f64() * 1e3
    );
    println!(
        "  from the memo          {:>10.3} ms",
        memoized.as_secs_f64() * 1e3
    );
}
