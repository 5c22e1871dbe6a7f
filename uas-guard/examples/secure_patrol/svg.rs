//! An SVG plot of the flown track over the zones and the no-fly area.

#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::Path;

use uas_guard::zones::{ZoneKind, ZoneMap};
use uas_mavlink::telemetry::copter_mode;

use crate::scenario::Outcome;

/// Writes the plot.
pub fn write(path: &Path, zones: &ZoneMap, o: &Outcome) -> std::io::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    std::fs::write(path, render(zones, o))
}

/// One line of a plot: positions with a colour each, and how it is drawn.
pub struct Series {
    /// (lat, lon, colour) per point; a segment takes its end's colour.
    pub points: Vec<(f64, f64, &'static str)>,
    /// Dashed and thinner (a track that is not where the vehicle was: what a spoofed GPS said).
    pub dashed: bool,
}

/// A plot of tracks over the zones and the no-fly area.
pub struct Plot {
    /// The title line.
    pub title: String,
    /// The tracks, drawn in order.
    pub series: Vec<Series>,
    /// Marked positions: (lat, lon, label), drawn as a red cross.
    pub marks: Vec<(f64, f64, String)>,
    /// The legend: (colour, text, dashed).
    pub legend: Vec<(&'static str, String, bool)>,
}

/// Writes a plot.
pub fn write_plot(path: &Path, zones: &ZoneMap, plot: &Plot) -> std::io::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    std::fs::write(path, render_plot(zones, plot))
}

fn render(zones: &ZoneMap, o: &Outcome) -> String {
    // The track, coloured by phase.
    let attack_at = o.attack_at.unwrap_or(f64::MAX);
    let colour = |t: f64, mode: u32, locked: bool| {
        if locked || mode == copter_mode::RTL || mode == copter_mode::LAND {
            "#1a9a3a"
        } else if t >= attack_at {
            "#e07b00"
        } else {
            "#1f4fa0"
        }
    };
    let points = o
        .report
        .track
        .iter()
        .map(|p| (p.lat, p.lon, colour(p.t, p.mode, p.locked)))
        .collect();
    let marks = o
        .report
        .alarms
        .first()
        .and_then(|(tick, name)| {
            let p = o.report.track.iter().find(|p| p.tick >= *tick)?;
            Some((p.lat, p.lon, format!("alarm: {name}")))
        })
        .into_iter()
        .collect();
    render_plot(
        zones,
        &Plot {
            title: "Secure patrol: Example 1 guard, the flown track over the zones (north up)"
                .into(),
            series: vec![Series {
                points,
                dashed: false,
            }],
            marks,
            legend: vec![
                ("#1f4fa0", "patrol (AUTO)".into(), false),
                ("#e07b00", "after the mission was replaced".into(), false),
                ("#1a9a3a", "countermeasure: RTL, land".into(), false),
            ],
        },
    )
}

fn render_plot(zones: &ZoneMap, plot: &Plot) -> String {
    let f = zones.home;
    let mut pts: Vec<(f64, f64)> = zones
        .zones
        .iter()
        .flat_map(|z| z.points.iter().map(|p| f.to_local(p[0], p[1])))
        .collect();
    for se in &plot.series {
        pts.extend(se.points.iter().map(|p| f.to_local(p.0, p.1)));
    }
    pts.push((0.0, 0.0));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in &pts {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let pad = 20.0;
    let (w, h) = (
        800.0,
        800.0 * ((y1 - y0 + 2.0 * pad) / (x1 - x0 + 2.0 * pad)).clamp(0.3, 2.0),
    );
    let s = (w - 40.0) / (x1 - x0 + 2.0 * pad);
    let px = |e: f64| 20.0 + (e - x0 + pad) * s;
    let py = |n: f64| h + 60.0 - 20.0 - (n - y0 + pad) * s;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{:.0}" font-family="sans-serif" font-size="13">"#,
        h + 60.0
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="20" y="24" font-size="16">{}</text>"#,
        plot.title
    );
    // A 50 m scale bar.
    let _ = writeln!(
        out,
        r#"<line x1="{:.1}" y1="50" x2="{:.1}" y2="50" stroke="black" stroke-width="2"/><text x="{:.1}" y="45">50 m</text>"#,
        w - 30.0 - 50.0 * s,
        w - 30.0,
        w - 30.0 - 50.0 * s
    );
    for z in &zones.zones {
        let poly: Vec<String> = z
            .points
            .iter()
            .map(|p| {
                let (e, n) = f.to_local(p[0], p[1]);
                format!("{:.1},{:.1}", px(e), py(n))
            })
            .collect();
        let (fill, stroke) = match z.kind {
            ZoneKind::Nofly => ("#f4a6a6", "#c00000"),
            ZoneKind::Patrol if z.name == "Start" => ("#dddddd", "#777777"),
            ZoneKind::Patrol => ("#cfe3f7", "#3b74b5"),
        };
        let _ = writeln!(
            out,
            r#"<polygon points="{}" fill="{fill}" fill-opacity="0.6" stroke="{stroke}" stroke-width="1.5"/>"#,
            poly.join(" ")
        );
        let (lat, lon) = z.center();
        let (e, n) = f.to_local(lat, lon);
        let label = if z.kind == ZoneKind::Nofly {
            format!("{} (no-fly)", z.name)
        } else {
            z.name.clone()
        };
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" fill="{stroke}">{label}</text>"#,
            px(e),
            py(n) + 4.0
        );
    }
    for se in &plot.series {
        let (width, dash) = if se.dashed {
            ("1.8", r#" stroke-dasharray="6,4""#)
        } else {
            ("2.5", "")
        };
        for w2 in se.points.windows(2) {
            let (a, b) = (f.to_local(w2[0].0, w2[0].1), f.to_local(w2[1].0, w2[1].1));
            let _ = writeln!(
                out,
                r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}" stroke-width="{width}"{dash}/>"#,
                px(a.0),
                py(a.1),
                px(b.0),
                py(b.1),
                w2[1].2
            );
        }
    }
    for (lat, lon, label) in &plot.marks {
        let (e, n) = f.to_local(*lat, *lon);
        let (x, y) = (px(e), py(n));
        let _ = writeln!(
            out,
            r##"<path d="M{:.1},{:.1} l12,12 m0,-12 l-12,12" stroke="#c00000" stroke-width="3"/><text x="{:.1}" y="{:.1}" fill="#c00000">{}</text>"##,
            x - 6.0,
            y - 6.0,
            x + 10.0,
            y - 8.0,
            label
        );
    }
    let _ = writeln!(
        out,
        r#"<path d="M{:.1},{:.1} l8,14 l-16,0 z" fill="black"/><text x="{:.1}" y="{:.1}">home</text>"#,
        px(0.0),
        py(0.0) - 7.0,
        px(0.0) + 10.0,
        py(0.0) + 18.0
    );
    let ly = h + 40.0;
    let step = (w - 40.0) / plot.legend.len().max(1) as f64;
    for (i, (c, t, dashed)) in plot.legend.iter().enumerate() {
        let x = 20.0 + i as f64 * step;
        let dash = if *dashed {
            r#" stroke-dasharray="6,4""#
        } else {
            ""
        };
        let _ = writeln!(
            out,
            r#"<line x1="{x:.0}" y1="{ly:.0}" x2="{:.0}" y2="{ly:.0}" stroke="{c}" stroke-width="4"{dash}/><text x="{:.0}" y="{:.0}">{t}</text>"#,
            x + 30.0,
            x + 36.0,
            ly + 4.0
        );
    }
    out.push_str("</svg>\n");
    out
}
