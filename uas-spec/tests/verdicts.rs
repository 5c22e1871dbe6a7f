//! Golden verdicts: the paper's Example 1 and its repairs.

use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn verdict_gr1(rel: &str) -> bool {
    let text = std::fs::read_to_string(root().join(rel)).unwrap();
    let checked =
        uas_spec::check::check_str(&text).unwrap_or_else(|d| panic!("{}", d.render(rel, &text)));
    assert_eq!(checked.specs.len(), 1);
    let (_, sol) = uas_spec::solve_spec(&checked.specs[0]).unwrap();
    sol.realizable
}

#[test]
fn example1_gr1_verdicts() {
    assert!(verdict_gr1("examples/specs/example1_actuator.gr1"));
    assert!(!verdict_gr1("examples/specs/example1_actuator_paper.gr1"));
    assert!(verdict_gr1("examples/specs/example1_monitor.gr1"));
}

#[test]
fn example1_actuator_strategy_extracts() {
    let text =
        std::fs::read_to_string(root().join("examples/specs/example1_actuator.gr1")).unwrap();
    let spec = uas_spec::check::check_str(&text).unwrap().specs.remove(0);
    let (game, sol) = uas_spec::solve_spec(&spec).unwrap();
    let sym = uas_spec::strategy::Symbolic::new(&game, &sol, spec.init).unwrap();
    let ex = uas_spec::strategy::Explicit::extract(&spec, &sym, 100_000).unwrap();
    let min = ex.minimize();
    eprintln!(
        "states {} -> {}, transitions {}",
        ex.states.len(),
        min.states.len(),
        min.transitions()
    );
    assert!(!ex.initial.is_empty());
    assert!(min.states.len() <= ex.states.len());
}

/// The text of a spec of `examples/specs/`.
fn example_spec(name: &str) -> String {
    std::fs::read_to_string(root().join("examples/specs").join(name)).unwrap()
}

fn verdict_slugs(text: &str) -> bool {
    let file = uas_spec::slugs::import(text, "Spec")
        .unwrap_or_else(|d| panic!("{}", d.render("spec", text)));
    let checked =
        uas_spec::check::check_file(&file).unwrap_or_else(|d| panic!("{}", d.render("spec", text)));
    let (_, sol) = uas_spec::solve_spec(&checked.specs[0]).unwrap();
    sol.realizable
}

/// Replaces exactly one occurrence of `from` (so a mutation cannot silently miss).
fn mutate(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "mutation target {from:?}");
    text.replacen(from, to, 1)
}

#[test]
fn example1_slugs_verdicts_match_the_table() {
    let expected = [
        ("example1_actuator_paper.structuredslugs", false),
        ("example1_actuator_priority.structuredslugs", true),
        ("example1_actuator.structuredslugs", true),
        ("example1_monitor_paper.structuredslugs", true),
        ("example1_monitor.structuredslugs", true),
        ("example1_unrealizable_latched.structuredslugs", false),
        ("example1_unrealizable_gf.structuredslugs", false),
    ];
    for (file, realizable) in expected {
        assert_eq!(verdict_slugs(&example_spec(file)), realizable, "{file}");
    }
}

#[test]
fn repaired_actuator_mutations_match_the_table() {
    let base = example_spec("example1_actuator.structuredslugs");
    let takeoff = "TAKEOFF | armed | mode_RTL\n";
    let auto = "AUTO | mode_auto | mode_RTL\n";
    let cases = [
        (
            "both operator assumptions removed",
            mutate(&mutate(&base, takeoff, ""), auto, ""),
            false,
        ),
        (
            "only the take-off assumption removed",
            mutate(&base, takeoff, ""),
            false,
        ),
        (
            "R2 without !mode_RTL",
            mutate(
                &base,
                "(TAKEOFF & !armed & !mode_RTL) -> armed'",
                "(TAKEOFF & !armed) -> armed'",
            ),
            false,
        ),
        (
            "R3 without !mode_RTL",
            mutate(
                &base,
                "(AUTO & armed & !Mnt_WPclearAttack & !mode_RTL) -> mode_auto'",
                "(AUTO & armed & !Mnt_WPclearAttack) -> mode_auto'",
            ),
            false,
        ),
        (
            "R3 in the paper's form",
            mutate(
                &base,
                "(AUTO & armed & !Mnt_WPclearAttack & !mode_RTL) -> mode_auto'",
                "(AUTO & armed) -> mode_auto'",
            ),
            false,
        ),
        (
            "voluntary RTL allowed",
            mutate(
                &base,
                "mode_RTL' <-> (mode_RTL | Mnt_WPclearAttack)",
                "(mode_RTL | Mnt_WPclearAttack) -> mode_RTL'",
            ),
            true,
        ),
    ];
    for (what, text, realizable) in cases {
        assert_eq!(verdict_slugs(&text), realizable, "{what}");
    }
}

#[test]
fn non_latched_rtl_goal_variants() {
    let base = example_spec("example1_unrealizable_gf.structuredslugs");
    let (head, goals) = base.split_once("[SYS_LIVENESS]").unwrap();
    let only = |goal: &str| format!("{head}[SYS_LIVENESS]\n{goal}\n");
    // With the single goal p1 it is realizable, with p2 (or any further zone) it is not.
    assert!(verdict_slugs(&only("p1")));
    assert!(!verdict_slugs(&only("p2")));
    assert!(goals.contains("p2"));
    // Without the assumption GF !alarm, even p1 alone is lost.
    let without = mutate(
        &only("p1"),
        "AUTO | mode_auto\n!Mnt_WPclearAttack\n",
        "AUTO | mode_auto\n",
    );
    assert!(!verdict_slugs(&without));
}

#[test]
fn solver_options_do_not_change_the_answer() {
    use uas_spec::encode::{encode, EncodeOptions, OrderChoice};
    use uas_spec::solve::{SolveOptions, Solver};
    for file in [
        "example1_actuator.structuredslugs",
        "example1_actuator_paper.structuredslugs",
        "example1_unrealizable_gf.structuredslugs",
        "example1_monitor.structuredslugs",
    ] {
        let text = example_spec(file);
        let spec = uas_spec::check::check_file(&uas_spec::slugs::import(&text, "S").unwrap())
            .unwrap()
            .specs
            .remove(0);
        let mut answers = Vec::new();
        for order in [
            OrderChoice::Declaration,
            OrderChoice::FirstUse,
            OrderChoice::Force,
        ] {
            for cluster_size in [50, 200_000] {
                let game = encode(
                    &spec,
                    &EncodeOptions::default()
                        .with_order(order.clone())
                        .with_cluster_size(cluster_size),
                )
                .unwrap();
                for (recycle, early_stop) in
                    [(true, true), (false, true), (true, false), (false, false)]
                {
                    let sol = Solver::new(
                        &game,
                        SolveOptions::default()
                            .with_recycle(recycle)
                            .with_early_stop(early_stop),
                    )
                    .solve()
                    .unwrap();
                    // The exact winning region, counted over all variables, when not stopped early.
                    let count = (!sol.stats.stopped_early).then(|| sol.winning.exact_cardinality());
                    answers.push((sol.realizable, count));
                }
            }
        }
        let realizable = answers[0].0;
        assert!(
            answers.iter().all(|a| a.0 == realizable),
            "{file}: {answers:?}"
        );
        let counts: Vec<_> = answers.iter().filter_map(|a| a.1.clone()).collect();
        assert!(
            counts.windows(2).all(|w| w[0] == w[1]),
            "{file}: {counts:?}"
        );
    }
}

/// `examples/specs/README.md` gives the verdict of every spec file of its directory: each file
/// has exactly one row, and every machine of the file gets the verdict of its row.
#[test]
fn the_specs_readme_states_every_verdict() {
    use uas_spec::load::{check_source_at, name_from_path, Format};
    let dir = root().join("examples/specs");
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    let mut rows = std::collections::BTreeMap::new();
    for line in readme.lines() {
        // `| `file` | verdict | why |` splits into "", "`file`", verdict, why, "".
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let Some(file) = cells
            .get(1)
            .and_then(|c| c.strip_prefix('`'))
            .and_then(|c| c.strip_suffix('`'))
        else {
            continue;
        };
        let realizable = match cells.get(2) {
            Some(&"realizable") => true,
            Some(&"unrealizable") => false,
            other => panic!("README row of {file}: verdict {other:?}"),
        };
        assert!(
            rows.insert(file.to_string(), realizable).is_none(),
            "{file} has two rows"
        );
    }
    let files: std::collections::BTreeSet<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| Format::from_path(p).is_some())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        rows.keys()
            .cloned()
            .collect::<std::collections::BTreeSet<_>>(),
        files,
        "the README's rows and the spec files of examples/specs/"
    );
    for (file, want) in rows {
        let path = dir.join(&file);
        let text = std::fs::read_to_string(&path).unwrap();
        let format = Format::from_path(&path).unwrap();
        let checked = check_source_at(&text, format, &name_from_path(&path), Some(&path))
            .unwrap_or_else(|d| panic!("{}", d.render(&file, &text)));
        assert!(!checked.specs.is_empty(), "{file}: no machine");
        for spec in &checked.specs {
            let (_, sol) = uas_spec::solve_spec(spec).unwrap();
            assert_eq!(sol.realizable, want, "{file}: machine {}", spec.name);
        }
    }
}
