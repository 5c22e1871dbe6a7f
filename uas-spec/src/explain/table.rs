//! Plays as tables, as the diagnostics print them: one row per step, the environment's
//! values, then the system's, generated variables left out.

use super::counter::{Play, PlayEnd};
use crate::core::{Owner, Spec};

fn loop_start(p: &Play) -> Option<usize> {
    match p.end {
        PlayEnd::Loop { start, .. } => Some(start),
        _ => None,
    }
}

/// A value as the user writes it in a table: `true`, `3`, `P2` (the variant alone).
pub fn plain_value(spec: &Spec, v: usize, value: i64) -> String {
    let s = spec.format_value(v, value);
    match s.rsplit_once("::") {
        Some((_, variant)) => variant.to_string(),
        None => s,
    }
}
/// The play's table: its steps, and a dead end as a last row with the environment's move and
/// `-` for every output (no output is legal there).
pub fn play_table(spec: &Spec, play: &Play) -> String {
    match &play.end {
        PlayEnd::DeadEnd { env } | PlayEnd::NoInitialOutput { env, .. } => {
            table(spec, &play.steps, None, Some(env))
        }
        _ => table(spec, &play.steps, loop_start(play), None),
    }
}

/// The steps of a play as a table: `step | env values | sys values`, generated variables left
/// out, the first step of a loop marked with `>`.
pub fn render_table(spec: &Spec, steps: &[Vec<i64>], loop_start: Option<usize>) -> String {
    table(spec, steps, loop_start, None)
}

/// [`render_table`], with a dead end's row after the steps when `dead_end` gives the
/// environment's move into it.
fn table(
    spec: &Spec,
    steps: &[Vec<i64>],
    loop_start: Option<usize>,
    dead_end: Option<&[i64]>,
) -> String {
    let shown: Vec<usize> = spec
        .vars_of(Owner::Env)
        .chain(spec.vars_of(Owner::Sys))
        .filter(|(_, v)| !v.name.starts_with("__"))
        .map(|(i, _)| i)
        .collect();
    let n_env = shown
        .iter()
        .filter(|&&v| spec.vars[v].owner == Owner::Env)
        .count();
    let mut cells: Vec<Vec<String>> = steps
        .iter()
        .map(|vals| {
            shown
                .iter()
                .map(|&v| plain_value(spec, v, vals[v]))
                .collect()
        })
        .collect();
    if let Some(env) = dead_end {
        cells.push(
            shown
                .iter()
                .map(|&v| match spec.vars[v].owner {
                    Owner::Env => plain_value(spec, v, env[v]),
                    Owner::Sys => "-".to_string(),
                })
                .collect(),
        );
    }
    let widths: Vec<usize> = shown
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            cells
                .iter()
                .map(|r| r[k].len())
                .chain([spec.vars[v].name.len()])
                .max()
                .unwrap_or(1)
        })
        .collect();
    let row = |label: String, items: Vec<String>| -> String {
        let mut s = format!("  {label:>6} |");
        for (k, it) in items.iter().enumerate() {
            if k == n_env {
                s.push_str(" |");
            }
            s.push_str(&format!(" {:<w$}", it, w = widths[k]));
        }
        if n_env == items.len() {
            s.push_str(" |");
        }
        s.trim_end().to_string() + "\n"
    };
    let mut out = row(
        "step".into(),
        shown.iter().map(|&v| spec.vars[v].name.clone()).collect(),
    );
    for (t, r) in cells.into_iter().enumerate() {
        let label = if loop_start == Some(t) {
            format!("> {t}")
        } else {
            t.to_string()
        };
        out.push_str(&row(label, r));
    }
    out
}
