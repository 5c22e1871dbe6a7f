//! Explanations of unrealizable specs and the sanity checks, against the brute-force oracle
//! (`tests/oracle`): cores are unrealizable and minimal, plays are legal and defeat the
//! system, the environment's winning region is the complement of the system's; and golden
//! cores for the paper's Example 1 and the mutations of the verdict table of `docs/example1.md`.

mod oracle;

use oracle::gen::{gen_spec_with, splitmix, CHOICES};
use oracle::{moves, Space};
use proptest::prelude::*;
use std::path::PathBuf;
use uas_spec::core::{ClauseKind, InitSemantics, Spec};
use uas_spec::encode::{ClauseBdds, EncodeOptions};
use uas_spec::explain::counter::{CounterStrategy, Play, PlayEnd};
use uas_spec::explain::{self, ExplainOptions, UnrealizableCore};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn spec_of(text: &str) -> Spec {
    match uas_spec::check::check_str(text) {
        Ok(mut c) => c.specs.remove(0),
        Err(d) => panic!("{}\n{text}", d.render("test.gr1", text)),
    }
}

fn slugs_spec(text: &str) -> Spec {
    let file = uas_spec::slugs::import(text, "Spec")
        .unwrap_or_else(|d| panic!("{}", d.render("spec", text)));
    uas_spec::check::check_file(&file)
        .unwrap_or_else(|d| panic!("{}", d.render("spec", text)))
        .specs
        .remove(0)
}

/// The text of a spec of `examples/specs/`.
fn example_spec(name: &str) -> String {
    std::fs::read_to_string(root().join("examples/specs").join(name)).unwrap()
}

fn core_of(spec: &Spec) -> UnrealizableCore {
    explain::unrealizable_core(spec, &ExplainOptions::default())
        .unwrap()
        .expect("unrealizable")
}

/// The source text of each core clause (its first line), for readable golden assertions.
fn core_lines(spec: &Spec, text: &str, core: &UnrealizableCore) -> Vec<String> {
    core.guarantees
        .iter()
        .map(|&i| {
            let line = spec.clauses[i].span.line as usize;
            text.lines().nth(line - 1).unwrap().trim().to_string()
        })
        .collect()
}

/// `spec` with only the clauses `keep` (by index).
fn restricted(spec: &Spec, keep: &[bool]) -> Spec {
    let mut s = spec.clone();
    s.clauses = spec
        .clauses
        .iter()
        .zip(keep)
        .filter(|(_, k)| **k)
        .map(|(c, _)| c.clone())
        .collect();
    s
}

fn user_guarantee(spec: &Spec, i: usize) -> bool {
    !spec.clauses[i].generated && !spec.clauses[i].kind.is_env()
}

/// The clauses kept when only the core's guarantees are.
fn core_keep(spec: &Spec, core: &UnrealizableCore) -> Vec<bool> {
    (0..spec.clauses.len())
        .map(|i| !user_guarantee(spec, i) || core.guarantees.contains(&i))
        .collect()
}

/// Checks a core with the oracle: unrealizable, and realizable without any one of its
/// clauses.
fn check_core(spec: &Spec, core: &UnrealizableCore) -> Result<(), String> {
    check_core_by(spec, core, &|s| Ok(oracle::solve(s)?.realizable))
}

/// The same check with the engine's verdicts (for games too big to brute-force quickly; the
/// engine's verdicts are checked against the oracle in `soundness.rs`).
fn check_core_by_engine(spec: &Spec, core: &UnrealizableCore) -> Result<(), String> {
    check_core_by(spec, core, &|s| {
        Ok(uas_spec::solve_spec(s)
            .map_err(|e| e.to_string())?
            .1
            .realizable)
    })
}

fn check_core_by(
    spec: &Spec,
    core: &UnrealizableCore,
    realizable: &dyn Fn(&Spec) -> Result<bool, String>,
) -> Result<(), String> {
    let keep = core_keep(spec, core);
    if realizable(&restricted(spec, &keep))? {
        return Err("the core is realizable".into());
    }
    for &i in &core.guarantees {
        let mut k = keep.clone();
        k[i] = false;
        if !realizable(&restricted(spec, &k))? {
            return Err(format!(
                "the core is not minimal: without `{}` it is still unrealizable",
                spec.clauses[i].display_name()
            ));
        }
    }
    Ok(())
}

/// Checks that the core's play is legal for the core spec and that the system loses it.
fn check_play(spec: &Spec, core: &UnrealizableCore) -> Result<(), String> {
    let play = core.play.as_ref().ok_or("no play")?;
    let r = restricted(spec, &core_keep(spec, core));
    check_play_of(&r, play)
}

/// Checks `play` against `spec` by the oracle's evaluation ([`oracle::moves`]): every step is
/// a legal move of both players given the history (the system's satisfies the initial
/// guarantees at step 0, else the safety guarantees from the step before, and the state
/// invariants at its own step; the environment's the assumptions), and the system loses: the
/// loop closes legally, every assumption holds in it and the starved guarantee never does,
/// or at the dead end no output is legal.
fn check_play_of(spec: &Spec, play: &Play) -> Result<(), String> {
    let space = Space::new(spec, 1 << 16)?;
    let steps = &play.steps;
    for s in steps {
        if space.index(s).is_none() {
            return Err(format!(
                "a value out of its domain: {}",
                oracle::show(spec, s)
            ));
        }
    }
    for (t, s) in steps.iter().enumerate() {
        let prev = t.checked_sub(1).map(|p| steps[p].as_slice());
        if !moves::env_legal(spec, prev, s) {
            return Err(format!(
                "step {t}: the environment's move is illegal: {}",
                oracle::show(spec, s)
            ));
        }
        let broken = moves::sys_violations(spec, prev, s);
        if !broken.is_empty() {
            return Err(format!(
                "step {t}: the system's move {} violates {broken:?}",
                oracle::show(spec, s)
            ));
        }
        if !moves::env_invariants_hold(spec, s) {
            return Err(format!(
                "step {t}: the environment has no move from {}",
                oracle::show(spec, s)
            ));
        }
    }
    let with_sys = |base: &[i64], y: usize| {
        let mut v = base.to_vec();
        space.write_sys(y, &mut v);
        v
    };
    let no_legal_output = |prev: Option<&[i64]>, env: &[i64]| {
        (0..space.ny).all(|y| !moves::sys_legal(spec, prev, &with_sys(env, y)))
    };
    match &play.end {
        PlayEnd::Loop { start, starved } => {
            let last = steps.last().ok_or("an empty loop")?;
            let first = steps.get(*start).ok_or("the loop starts after the play")?;
            if !moves::env_legal(spec, Some(last), first)
                || !moves::sys_legal(spec, Some(last), first)
            {
                return Err("the loop does not close legally".into());
            }
            let lp = &steps[*start..];
            for e in oracle::justice(spec, ClauseKind::EnvJustice) {
                if !lp.iter().any(|s| e.holds(s, s)) {
                    return Err("an assumption never holds in the loop".into());
                }
            }
            let js = oracle::justice(spec, ClauseKind::SysJustice);
            let j = js.get(*starved).ok_or("starved guarantee out of range")?;
            if lp.iter().any(|s| j.holds(s, s)) {
                return Err("the starved guarantee holds in the loop".into());
            }
            Ok(())
        }
        PlayEnd::DeadEnd { env } => {
            let last = steps.last().ok_or("a dead end without a step before it")?;
            if !moves::env_legal(spec, Some(last), env) {
                return Err("the environment's last move is illegal".into());
            }
            if !no_legal_output(Some(last), env) {
                return Err("the system has a legal move at the dead end".into());
            }
            Ok(())
        }
        PlayEnd::NoInitialOutput { env, committed } => {
            if !steps.is_empty() {
                return Err("steps before a dead end at step 0".into());
            }
            if !moves::env_legal(spec, None, env) {
                return Err("the initial input violates the initial assumptions".into());
            }
            match committed {
                None if no_legal_output(None, env) => Ok(()),
                None => Err("the initial input leaves a legal initial output".into()),
                Some(y) => {
                    if space.env_index(y) != space.env_index(env) {
                        return Err("the fixed initial output comes with another input".into());
                    }
                    if moves::sys_legal(spec, None, y) {
                        return Err("the fixed initial output is legal".into());
                    }
                    let allowed = |s: &[i64]| {
                        spec.clauses_of(ClauseKind::SysInit)
                            .all(|(_, c)| c.expr.holds(s, s))
                    };
                    match spec.init {
                        // The initial conditions allow the state.
                        InitSemantics::All if allowed(y) => Ok(()),
                        InitSemantics::All => Err("an initial state the guarantees forbid".into()),
                        // The system committed to an output that some input allows.
                        _ => {
                            let some_input = (0..space.nx).any(|x| {
                                let mut s = y.clone();
                                space.write_env(x, &mut s);
                                moves::env_legal(spec, None, &s) && moves::sys_legal(spec, None, &s)
                            });
                            if some_input {
                                Ok(())
                            } else {
                                Err("the system committed to an output no input allows".into())
                            }
                        }
                    }
                }
            }
        }
        PlayEnd::Truncated => Err("the play was truncated".into()),
    }
}

// ---------------------------------------------------------------------------------------------
// Golden cores

#[test]
fn paper_actuator_core_is_r1_to_r4() {
    let text =
        std::fs::read_to_string(root().join("examples/specs/example1_actuator_paper.gr1")).unwrap();
    let spec = spec_of(&text);
    let core = core_of(&spec);
    assert_eq!(core.core_labels(&spec), ["r1", "r2", "r3", "r4"]);
    check_core(&spec, &core).unwrap();
    check_play(&spec, &core).unwrap();
    // The system arms (r2), then AUTO (r3) and RTL (r4) are both due and r1 forbids both.
    let PlayEnd::DeadEnd { .. } = core.play.as_ref().unwrap().end else {
        panic!("expected a dead end: {:?}", core.play)
    };
    let dead: Vec<String> = core
        .dead_end
        .iter()
        .map(|&i| spec.clauses[i].display_name())
        .collect();
    assert_eq!(dead, ["r1", "r3", "r4"]);
    let diags = core.diagnostics(&spec);
    assert_eq!(diags.len(), 5);
    assert!(diags[0]
        .message
        .contains("`ActuatorPaper` is unrealizable: these 4 guarantees conflict"));
    let rendered: String = diags.iter().map(|d| d.render("paper.gr1", &text)).collect();
    assert!(
        rendered.contains("paper.gr1:16:9: error: `r1` (safety guarantee)"),
        "{rendered}"
    );
    assert!(rendered.contains("how the environment wins"), "{rendered}");
    assert!(
        rendered.contains("| Start "),
        "values as written: {rendered}"
    );
}

/// The vendor's geofence and battery spec of issue 20, with the enum's variants in `order`;
/// `start` is its initial assumption (empty: none).
fn vendor_spec(order: &str, start: &str) -> String {
    format!(
        "machine Vendor {{
    enum Mode {{ {order} }}
    env {{ in_fence: bool, battery: 0..=3, armed: bool }}
    sys {{ alarm: bool, mode: Mode }}
    assume {{
        {start}
        drains: always next(battery) <= battery;
    }}
    guarantee {{
        p14: uas::low_battery(scope = armed, battery_low = battery == 0, alarm = alarm);
        empty_land: always battery == 0 -> mode == Mode::Land;
        fence_rtl: always !in_fence -> mode == Mode::Rtl;
        patrol: infinitely_often mode == Mode::Auto;
    }}
}}"
    )
}

#[test]
fn vendor_play_shows_the_dead_end_instead_of_the_first_variant() {
    for order in ["Auto, Rtl, Land", "Rtl, Land, Auto", "Land, Auto, Rtl"] {
        // Out of the fence with an empty battery at once: step 0 has no legal output.
        let text = vendor_spec(order, "");
        let spec = spec_of(&text);
        let core = core_of(&spec);
        assert_eq!(
            core.core_labels(&spec),
            ["empty_land", "fence_rtl"],
            "{order}"
        );
        check_play(&spec, &core).unwrap_or_else(|e| panic!("{order}: {e}"));
        let play = core.play.as_ref().unwrap();
        assert!(play.steps.is_empty(), "{order}: {play:?}");
        let PlayEnd::NoInitialOutput {
            env,
            committed: None,
        } = &play.end
        else {
            panic!("{order}: expected a dead end at step 0: {play:?}")
        };
        assert_eq!(
            (env[0], env[1]),
            (0, 0),
            "{order}: out of the fence, battery 0"
        );
        let names: Vec<String> = core
            .dead_end
            .iter()
            .map(|&i| spec.clauses[i].display_name())
            .collect();
        assert_eq!(names, ["empty_land", "fence_rtl"], "{order}");
        let shown = core.render_play(&spec).unwrap();
        assert!(
            shown.contains("0 | false    0       false | -     -\n"),
            "{order}: the dead end's row shows no output:\n{shown}"
        );
        assert!(
            shown.contains("no initial output satisfies `empty_land`, `fence_rtl` together"),
            "{order}:\n{shown}"
        );
        for variant in ["Auto", "Rtl", "Land"] {
            assert!(
                !shown.contains(variant),
                "{order}: {variant} printed:\n{shown}"
            );
        }

        // In the fence with a full battery first: a legal step 0, the dead end at step 1.
        let text = vendor_spec(order, "init in_fence & battery == 3;");
        let spec = spec_of(&text);
        let core = core_of(&spec);
        assert_eq!(
            core.core_labels(&spec),
            ["empty_land", "fence_rtl"],
            "{order}"
        );
        check_play(&spec, &core).unwrap_or_else(|e| panic!("{order}: {e}"));
        let play = core.play.as_ref().unwrap();
        assert_eq!(play.steps.len(), 1, "{order}: {play:?}");
        let PlayEnd::DeadEnd { env } = &play.end else {
            panic!("{order}: expected a dead end: {play:?}")
        };
        assert_eq!(
            (env[0], env[1]),
            (0, 0),
            "{order}: out of the fence, battery 0"
        );
        let shown = core.render_play(&spec).unwrap();
        assert!(
            shown.contains("1 | false    0       false | -     -\n"),
            "{order}:\n{shown}"
        );
        assert!(
            shown.contains("at step 1 the environment moves to in_fence = false, battery = 0, armed = false: a dead end, no output satisfies `empty_land`, `fence_rtl` together"),
            "{order}:\n{shown}"
        );
        // The same play in the forced-deadlock finding.
        let r = explain::explain(&spec, &ExplainOptions::default()).unwrap();
        let f = r
            .findings
            .iter()
            .find(|f| f.kind == "forced_deadlock")
            .expect("forced deadlock");
        assert!(
            f.message
                .contains("at step 1 no output satisfies `empty_land`, `fence_rtl`"),
            "{}",
            f.message
        );
        assert!(
            f.example
                .as_deref()
                .unwrap()
                .contains("1 | false    0       false | -     -\n"),
            "{f:?}"
        );
    }
}

#[test]
fn paper_actuator_slugs_core_cites_lines() {
    let text = example_spec("example1_actuator_paper.structuredslugs");
    let spec = slugs_spec(&text);
    let core = core_of(&spec);
    assert_eq!(
        core_lines(&spec, &text, &core),
        [
            "!(mode_auto' & mode_RTL')",
            "(TAKEOFF & !armed) -> armed'",
            "(AUTO & armed & !NoflyZone) -> mode_auto'",
            "Mnt_WPclearAttack -> mode_RTL'",
        ]
    );
    check_play(&spec, &core).unwrap();
}

#[test]
fn latched_abort_core_is_latch_motion_and_a_patrol_goal() {
    let text = example_spec("example1_unrealizable_latched.structuredslugs");
    let spec = slugs_spec(&text);
    let core = core_of(&spec);
    let lines = core_lines(&spec, &text, &core);
    assert!(
        lines.contains(&"mode_RTL' <-> (mode_RTL | Mnt_WPclearAttack)".to_string()),
        "{lines:?}"
    );
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("mode_RTL -> ((StartZone -> StartZone')")),
        "{lines:?}"
    );
    let goals: Vec<usize> = core
        .guarantees
        .iter()
        .copied()
        .filter(|&i| spec.clauses[i].kind == ClauseKind::SysJustice)
        .collect();
    assert_eq!(goals.len(), 1, "{lines:?}");
    // The only other clause: the zones' mutual exclusion, without which the RTL motion can
    // be met by leaving the zone bits ambiguous.
    assert_eq!(lines.len(), 4, "{lines:?}");
    assert!(
        lines.iter().any(|l| l.starts_with("(StartZone' & !p1'")),
        "{lines:?}"
    );
    // The environment raises the alarm and starves that goal forever.
    let play = core.play.as_ref().unwrap();
    assert!(matches!(play.end, PlayEnd::Loop { .. }), "{play:?}");
    assert_eq!(core.starved, Some(goals[0]));
    check_play(&spec, &core).unwrap();
}

#[test]
fn unlatched_rtl_core_has_the_alarm_following_rtl() {
    let text = example_spec("example1_unrealizable_gf.structuredslugs");
    let spec = slugs_spec(&text);
    let core = core_of(&spec);
    let lines = core_lines(&spec, &text, &core);
    assert!(
        lines.contains(&"mode_RTL' <-> Mnt_WPclearAttack".to_string()),
        "{lines:?}"
    );
    check_play(&spec, &core).unwrap();
}

/// Replaces exactly one occurrence of `from`.
fn mutate(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "mutation target {from:?}");
    text.replacen(from, to, 1)
}

#[test]
fn repaired_actuator_mutations_have_the_expected_cores() {
    let base = example_spec("example1_actuator.structuredslugs");
    let takeoff = "TAKEOFF | armed | mode_RTL\n";
    let r2 = "(TAKEOFF & !armed & !mode_RTL) -> armed'";
    let r3 = "(AUTO & armed & !Mnt_WPclearAttack & !mode_RTL) -> mode_auto'";
    // (mutation, a clause the core must contain, clauses it must not contain)
    let cases: [(&str, String, &str); 4] = [
        (
            "take-off assumption removed",
            mutate(&base, takeoff, ""),
            // Without GF takeoff the system can never leave the ground: a patrol goal and
            // the rule that the system does not arm on its own.
            "armed' -> (armed | TAKEOFF)",
        ),
        (
            "R2 without !mode_RTL",
            mutate(&base, r2, "(TAKEOFF & !armed) -> armed'"),
            "(TAKEOFF & !armed) -> armed'",
        ),
        (
            "R3 without !mode_RTL",
            mutate(
                &base,
                r3,
                "(AUTO & armed & !Mnt_WPclearAttack) -> mode_auto'",
            ),
            "(AUTO & armed & !Mnt_WPclearAttack) -> mode_auto'",
        ),
        (
            "R3 in the paper's form",
            mutate(&base, r3, "(AUTO & armed) -> mode_auto'"),
            "(AUTO & armed) -> mode_auto'",
        ),
    ];
    for (what, text, must) in cases {
        let spec = slugs_spec(&text);
        let core = core_of(&spec);
        let lines = core_lines(&spec, &text, &core);
        assert!(lines.contains(&must.to_string()), "{what}: {lines:?}");
        // Every core clause is needed: the oracle confirms it for the first mutation (a
        // 4096-state game takes it seconds per verdict), the engine for the others.
        if what.starts_with("take-off") {
            check_core(&spec, &core).unwrap_or_else(|e| panic!("{what}: {e}"));
        } else {
            check_core_by_engine(&spec, &core).unwrap_or_else(|e| panic!("{what}: {e}"));
        }
        check_play(&spec, &core).unwrap_or_else(|e| panic!("{what}: {e}"));
    }
}

#[test]
fn realizable_specs_have_no_core() {
    let text =
        std::fs::read_to_string(root().join("examples/specs/example1_actuator.gr1")).unwrap();
    let spec = spec_of(&text);
    assert!(
        explain::unrealizable_core(&spec, &ExplainOptions::default())
            .unwrap()
            .is_none()
    );
}

#[test]
fn repaired_actuator_needs_its_operator_assumptions() {
    let text =
        std::fs::read_to_string(root().join("examples/specs/example1_actuator.gr1")).unwrap();
    let spec = spec_of(&text);
    let a = explain::assumption_core(&spec, &ExplainOptions::default())
        .unwrap()
        .expect("realizable");
    let names: Vec<String> = a
        .needed
        .iter()
        .map(|&i| spec.clauses[i].display_name())
        .collect();
    assert!(names.contains(&"op_takeoff".to_string()), "{names:?}");
    // Each needed assumption is needed: without it the spec is unrealizable (oracle).
    for &i in &a.needed {
        let keep: Vec<bool> = (0..spec.clauses.len())
            .map(|k| {
                k != i
                    && (!spec.clauses[k].kind.is_env()
                        || spec.clauses[k].generated
                        || a.needed.contains(&k))
            })
            .collect();
        assert!(!oracle::solve(&restricted(&spec, &keep)).unwrap().realizable);
    }
}

// ---------------------------------------------------------------------------------------------
// Sanity checks

fn findings(text: &str) -> Vec<(String, String)> {
    let spec = spec_of(text);
    let r = explain::explain(&spec, &ExplainOptions::default()).unwrap();
    assert!(r.skipped.is_empty(), "{:?}", r.skipped);
    r.findings
        .iter()
        .map(|f| (f.kind.to_string(), f.message.clone()))
        .collect()
}

fn has(fs: &[(String, String)], kind: &str, text: &str) -> bool {
    fs.iter().any(|(k, m)| k == kind && m.contains(text))
}

#[test]
fn clean_spec_has_no_findings() {
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool }
           assume { a: infinitely_often x; }
           guarantee { g: always next(y) <-> next(x); l: infinitely_often y; } }",
    );
    assert!(fs.is_empty(), "{fs:?}");
}

#[test]
fn unsatisfiable_initial_assumptions() {
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool }
           assume { a1: init x; a2: init !x; }
           guarantee { g: always y; } }",
    );
    assert!(
        has(&fs, "init_assumptions_unsatisfiable", "`a1`, `a2`"),
        "{fs:?}"
    );
}

#[test]
fn no_initial_output_names_the_initial_guarantees() {
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool, z: bool }
           guarantee { g1: init y <-> x; g2: init !y; g3: init z; } }",
    );
    assert!(has(&fs, "no_initial_output", "`g1`, `g2`"), "{fs:?}");
    assert!(!has(&fs, "no_initial_output", "`g3`"), "{fs:?}");
}

#[test]
fn reachable_deadlock() {
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool, c: 0..=2 }
           guarantee {
             init c == 0;
             count: always next(c) == min(c + 1, 2);
             d1: always c == 2 & next(x) -> next(y);
             d2: always c == 2 & next(x) -> !next(y);
           } }",
    );
    assert!(
        has(
            &fs,
            "forced_deadlock",
            "at step 3 no output satisfies `d1`, `d2`"
        ),
        "{fs:?}"
    );
}

#[test]
fn avoidable_deadlock_is_a_warning() {
    // The system may count up to 2, where `x` leaves it no move, but it need not.
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool, c: 0..=2 }
           guarantee {
             init c == 0;
             count: always next(c) == c | next(c) == c + 1;
             d1: always c == 2 & next(x) -> next(y);
             d2: always c == 2 & next(x) -> !next(y);
           } }",
    );
    assert!(has(&fs, "deadlock", "`d1`, `d2`"), "{fs:?}");
    assert!(!fs.iter().any(|(k, _)| k == "forced_deadlock"), "{fs:?}");
}

#[test]
fn unreachable_deadlock_is_not_reported() {
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool, c: 0..=2 }
           guarantee {
             init c == 0;
             count: always next(c) == c;
             d1: always c == 2 & next(x) -> next(y);
             d2: always c == 2 & next(x) -> !next(y);
           } }",
    );
    assert!(!fs.iter().any(|(k, _)| k == "deadlock"), "{fs:?}");
}

#[test]
fn assumption_that_never_holds() {
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool }
           assume { never: infinitely_often x & !x; }
           guarantee { g: infinitely_often y; } }",
    );
    assert!(has(&fs, "assumption_never_holds", "`never`"), "{fs:?}");
}

#[test]
fn assumptions_that_cannot_hold_together() {
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool }
           assume { i: init !x; stay: always !next(x); go: infinitely_often x; }
           guarantee { g: infinitely_often y; } }",
    );
    // `i` is not needed: `stay` already forbids `x` after the first step.
    assert!(
        has(&fs, "assumptions_unsatisfiable", "(`stay`, `go`)"),
        "{fs:?}"
    );
}

#[test]
fn implied_guarantees() {
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool, z: bool }
           guarantee {
             a: always next(y) <-> next(x);
             b: always next(z) -> next(y);
             c: always next(z) & next(x) -> next(y);
             l1: infinitely_often y & z;
             l2: infinitely_often y;
           } }",
    );
    assert!(has(&fs, "implied_guarantee", "`c` follows from"), "{fs:?}");
    assert!(
        has(&fs, "implied_guarantee", "`l2` follows from `l1`"),
        "{fs:?}"
    );
    assert!(!has(&fs, "implied_guarantee", "guarantee `a`"), "{fs:?}");
    assert!(!has(&fs, "implied_guarantee", "guarantee `b`"), "{fs:?}");
    assert!(!has(&fs, "implied_guarantee", "`l1` follows"), "{fs:?}");
}

#[test]
fn equivalent_guarantees_keep_the_first() {
    let fs = findings(
        "machine M { env { x: bool } sys { y: bool }
           guarantee { first: always next(y) <-> next(x); second: always next(x) <-> next(y); } }",
    );
    assert!(
        has(&fs, "implied_guarantee", "`second` follows from `first`"),
        "{fs:?}"
    );
    assert!(!has(&fs, "implied_guarantee", "`first` follows"), "{fs:?}");
}

#[test]
fn not_well_separated() {
    // The environment must answer a request infinitely often, but the system may stop
    // requesting: it can falsify `answered` and win vacuously.
    let fs = findings(
        "machine M { env { ack: bool } sys { req: bool }
           assume { only_on_req: always next(ack) -> req; answered: infinitely_often ack; }
           guarantee { l: infinitely_often req; } }",
    );
    assert!(
        has(&fs, "not_well_separated", "from an initial state"),
        "{fs:?}"
    );
    assert!(has(&fs, "falsifiable_assumption", "`answered`"), "{fs:?}");
}

#[test]
fn free_monitor_alarm() {
    let free = findings(
        "monitor M { env { attack: bool } sys { alarm: bool }
           guarantee { raise: always next(attack) -> next(alarm); } }",
    );
    assert!(has(&free, "free_alarm", "`alarm`"), "{free:?}");
    let pinned = findings(
        "monitor M { env { attack: bool } sys { alarm: bool }
           guarantee { raise: always next(alarm) <-> next(attack); } }",
    );
    assert!(!pinned.iter().any(|(k, _)| k == "free_alarm"), "{pinned:?}");
}

#[test]
fn example1_monitor_alarm_is_determined() {
    let text = std::fs::read_to_string(root().join("examples/specs/example1_monitor.gr1")).unwrap();
    let spec = spec_of(&text);
    let r = explain::explain(&spec, &ExplainOptions::default()).unwrap();
    assert!(
        !r.findings.iter().any(|f| f.kind == "free_alarm"),
        "{:?}",
        r.findings
    );
}

// ---------------------------------------------------------------------------------------------
// Random specs against the oracle

/// Cores and plays of one random spec: checked when it is unrealizable; and the
/// environment's region is the complement of the system's in every case.
fn check_random(text: &str) -> Result<(), String> {
    let spec = spec_of(text);
    let o = oracle::solve(&spec)?;
    // The environment's region is the complement of the system's (oracle).
    let (game, _) = uas_spec::solve_spec(&spec).map_err(|e| e.to_string())?;
    let cs = CounterStrategy::new(&game, None).map_err(|e| e.to_string())?;
    for s in 0..o.win.len() {
        let vals = o.space.values(s);
        let a: Vec<_> = (0..vals.len())
            .flat_map(|v| game.encode_value(v, false, vals[v]))
            .collect();
        if cs.winning().restrict(&a).is_true() == o.win[s] {
            return Err(format!(
                "environment region wrong at {}: oracle says the system {} there\n{text}",
                oracle::show(&spec, &vals),
                if o.win[s] { "wins" } else { "loses" }
            ));
        }
    }
    // A cheap check that says "unrealizable" must be right.
    let (findings, _) = explain::cheap_checks(&spec, &game, None).map_err(|e| e.to_string())?;
    if let Some(f) = findings
        .iter()
        .find(|f| f.severity == uas_spec::diag::Severity::Error)
    {
        if o.realizable {
            return Err(format!(
                "`{}` on a realizable spec: {}\n{text}",
                f.kind, f.message
            ));
        }
    }
    let core =
        explain::unrealizable_core(&spec, &ExplainOptions::default()).map_err(|e| e.to_string())?;
    match (o.realizable, core) {
        (true, None) => Ok(()),
        (true, Some(_)) => Err(format!("a core for a realizable spec\n{text}")),
        (false, None) => Err(format!("no core for an unrealizable spec\n{text}")),
        (false, Some(core)) => {
            check_core(&spec, &core).map_err(|e| format!("{e}\n{text}"))?;
            check_play(&spec, &core).map_err(|e| format!("play: {e}\n{core:?}\n{text}"))
        }
    }
}

#[test]
fn fixed_sample_of_random_specs() {
    let mut seed = 0xc0de;
    for k in 0..100 {
        let data: Vec<u32> = (0..CHOICES).map(|_| splitmix(&mut seed) as u32).collect();
        let text = gen_spec_with(&data, k % 2 == 1);
        check_random(&text).unwrap_or_else(|e| panic!("{e}"));
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("SOUNDNESS_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(100),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn cores_and_plays_agree_with_the_oracle(
        data in proptest::collection::vec(any::<u32>(), CHOICES),
        rich in any::<bool>(),
    ) {
        let text = gen_spec_with(&data, rich);
        if let Err(e) = check_random(&text) {
            return Err(TestCaseError::fail(e));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Plays on whole random specs: only legal moves

/// The environment's play on the whole of `spec` (every guarantee), or `None` if the spec is
/// realizable.
fn full_play(spec: &Spec) -> Result<Option<Play>, String> {
    let (game, sol) = uas_spec::solve_spec(spec).map_err(|e| e.to_string())?;
    if sol.realizable {
        return Ok(None);
    }
    let eo = EncodeOptions::default().with_node_limit(game.node_limit);
    let bank = ClauseBdds::with_order(spec, &game.order, &eo).map_err(|e| e.to_string())?;
    let invariant = explain::state_invariant(spec, &bank, &|_| true);
    let cs = CounterStrategy::new(&game, None).map_err(|e| e.to_string())?;
    cs.play(spec, spec.init, &invariant, 1000).map(Some)
}

/// What kind of end a play has, for the coverage count.
fn end_kind(p: &Play) -> usize {
    match p.end {
        PlayEnd::Loop { .. } => 0,
        PlayEnd::DeadEnd { .. } => 1,
        PlayEnd::NoInitialOutput { .. } => 2,
        PlayEnd::Truncated => 3,
    }
}

/// Checks the play of one random spec by the oracle; returns its end kind, or `None` for a
/// realizable spec.
fn check_random_play(text: &str) -> Result<Option<usize>, String> {
    let spec = spec_of(text);
    let Some(play) = full_play(&spec)? else {
        return Ok(None);
    };
    check_play_of(&spec, &play).map_err(|e| format!("{e}\n{play:?}\n{text}"))?;
    Ok(Some(end_kind(&play)))
}

#[test]
fn fixed_sample_of_random_plays_covers_every_ending() {
    let mut seed = 0x9a1e;
    let mut ends = [0usize; 4];
    let mut with_invariant = 0;
    for k in 0..300 {
        let data: Vec<u32> = (0..CHOICES).map(|_| splitmix(&mut seed) as u32).collect();
        let text = gen_spec_with(&data, k % 2 == 1);
        if let Some(end) = check_random_play(&text).unwrap_or_else(|e| panic!("{e}")) {
            ends[end] += 1;
            let spec = spec_of(&text);
            if (0..spec.clauses.len()).any(|i| explain::is_state_invariant(&spec, i)) {
                with_invariant += 1;
            }
        }
    }
    // The property test below is not vacuous: the generator makes plays of every ending, and
    // specs with state invariants among them.
    assert!(ends[0] > 0 && ends[1] > 0 && ends[2] > 0, "{ends:?}");
    assert_eq!(ends[3], 0, "{ends:?}");
    assert!(with_invariant > 0);
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("SOUNDNESS_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(200),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Every system move a play prints satisfies the system's safety guarantees (the initial
    /// ones at step 0) given the history, as the oracle evaluates them, and every
    /// environment move satisfies the assumptions; at a dead end no output is legal.
    #[test]
    fn plays_show_only_legal_moves(
        data in proptest::collection::vec(any::<u32>(), CHOICES),
        rich in any::<bool>(),
    ) {
        let text = gen_spec_with(&data, rich);
        if let Err(e) = check_random_play(&text) {
            return Err(TestCaseError::fail(e));
        }
    }
}
