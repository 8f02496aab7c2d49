//! Reports: the metrics table (markdown, with intervals) of one or more runs, and plots.

use crate::runner::MetricsFile;

/// Columns of the metrics table: `(metrics.json key, header)`.
pub const TABLE_COLUMNS: &[(&str, &str)] = &[
    ("SR", "SR"),
    ("SPL", "SPL"),
    ("OSR", "OSR"),
    ("nDTW", "nDTW"),
    ("SDTW", "SDTW"),
    ("SR@1m", "SR@1m"),
    ("SPL@1m", "SPL@1m"),
    ("NE", "NE (m)"),
    ("TL", "TL (m)"),
    ("steps", "steps"),
];

fn cell(m: &MetricsFile, key: &str) -> String {
    let v = m.means.get(key).copied().unwrap_or(f64::NAN);
    let (digits, iv) = match key {
        "NE" | "TL" | "steps" => (1, m.ci95.get(key)),
        _ => (2, m.ci95.get(key)),
    };
    match iv {
        Some([lo, hi]) => format!("{v:.digits$} [{lo:.digits$}, {hi:.digits$}]"),
        None => format!("{v:.digits$}"),
    }
}

/// A markdown table, one row per run: means with their bootstrap intervals, and the OSR − SR
/// gap.
pub fn metrics_table(runs: &[(String, MetricsFile)]) -> String {
    let mut out = String::from("| method | episodes |");
    let mut rule = String::from("|---|---:|");
    for (_, h) in TABLE_COLUMNS {
        out.push_str(&format!(" {h} |"));
        rule.push_str("---:|");
    }
    out.push_str(" OSR−SR |\n");
    rule.push_str("---:|\n");
    out.push_str(&rule);
    for (name, m) in runs {
        out.push_str(&format!("| {name} | {} |", m.episodes));
        for (k, _) in TABLE_COLUMNS {
            out.push_str(&format!(" {} |", cell(m, k)));
        }
        out.push_str(&format!(" {:.2} |\n", m.sr_osr_gap));
    }
    out
}

/// Metrics drawn by [`plot_methods`], all rates in [0, 1].
pub const PLOTTED: [&str; 5] = ["SR", "SPL", "OSR", "nDTW", "SR@1m"];

/// Plot size, pixels.
const PLOT_W: u32 = 760;
const PLOT_H: u32 = 360;
const MARGIN_L: i32 = 50;
const MARGIN_R: i32 = 20;
const MARGIN_T: i32 = 40;
const MARGIN_B: i32 = 60;
/// Half-width of an interval whisker's cap, pixels.
const CAP_PX: i32 = 3;

/// A grouped bar chart (SVG) of [`PLOTTED`] per run, with bootstrap-interval whiskers. Text is
/// SVG `<text>` with no font metrics, so no system font is needed.
pub fn plot_methods(runs: &[(String, MetricsFile)]) -> Result<String, String> {
    use crate::plot::{Frame, PALETTE, err, text, whisker};
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, VPos};
    let f = Frame::new((PLOT_W, PLOT_H), [MARGIN_L, MARGIN_R, MARGIN_T, MARGIN_B]);
    let groups = PLOTTED.len() as i32;
    let group_w = (f.r - f.l) / groups.max(1);
    let n = runs.len().max(1) as i32;
    let bar_w = ((group_w - 16) / n).max(2);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (PLOT_W, PLOT_H)).into_drawing_area();
        f.draw_unit_axes(&root)?;
        for (g, metric) in PLOTTED.iter().enumerate() {
            let gx = f.l + g as i32 * group_w + 8;
            root.draw(&text(
                metric.to_string(),
                gx + (bar_w * n) / 2,
                f.b + 8,
                HPos::Center,
                VPos::Top,
            ))
            .map_err(err)?;
            for (r, (_, m)) in runs.iter().enumerate() {
                let colour = PALETTE[r % PALETTE.len()];
                let x0 = gx + r as i32 * bar_w;
                let v = m.means.get(*metric).copied().unwrap_or(f64::NAN);
                if v.is_finite() {
                    root.draw(&Rectangle::new(
                        [(x0, f.py(v)), (x0 + bar_w - 1, f.b)],
                        colour.filled(),
                    ))
                    .map_err(err)?;
                }
                if let Some(ci) = m.ci95.get(*metric) {
                    whisker(
                        &root,
                        &f,
                        x0 + bar_w / 2,
                        *ci,
                        CAP_PX,
                        BLACK.stroke_width(1),
                    )?;
                }
            }
        }
        // Legend along the bottom.
        let mut lx = f.l;
        for (r, (name, _)) in runs.iter().enumerate() {
            let colour = PALETTE[r % PALETTE.len()];
            let ly = PLOT_H as i32 - 18;
            root.draw(&Rectangle::new(
                [(lx, ly - 5), (lx + 10, ly + 5)],
                colour.filled(),
            ))
            .map_err(err)?;
            root.draw(&text(name.clone(), lx + 14, ly, HPos::Left, VPos::Center))
                .map_err(err)?;
            lx += 24 + 8 * name.chars().count() as i32;
        }
        root.draw(&text(
            "mean per method, whiskers: 95% bootstrap interval".into(),
            (f.l + f.r) / 2,
            16,
            HPos::Center,
            VPos::Center,
        ))
        .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// The speed of each run (wall clock, not deterministic): throughput, agent step latency, and
/// the per-stage profile where the timings carry one.
pub fn timing_section(runs: &[(String, MetricsFile)]) -> String {
    let mut md = String::from(
        "\n## Speed (wall clock, not deterministic)\n\n| method | episodes/s | threads | step p50 (µs) | p90 | p99 | max | mean |\n|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for (name, m) in runs {
        let l = &m.step_latency_us;
        md.push_str(&format!(
            "| {name} | {:.1} | {} | {:.2} | {:.2} | {:.2} | {:.1} | {:.2} |\n",
            m.episodes_per_s, m.threads, l.p50, l.p90, l.p99, l.max, l.mean
        ));
    }
    for (name, m) in runs {
        let t = crate::summary::profile_table(&m.stage_profile);
        if !t.is_empty() {
            md.push_str(&format!(
                "\nWhere {name}'s episode time went ({} episodes, {} steps):\n\n{t}",
                m.stage_profile.episodes, m.stage_profile.steps
            ));
        }
    }
    md
}

/// Labels for runs: the method name, or `method (dir name)` when several runs share a method.
pub fn labels(runs: &[(std::path::PathBuf, MetricsFile)]) -> Vec<String> {
    runs.iter()
        .map(|(dir, m)| {
            let dup = runs.iter().filter(|(_, o)| o.method == m.method).count() > 1;
            if dup {
                let d = dir
                    .file_name()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                format!("{} ({d})", m.method)
            } else {
                m.method.clone()
            }
        })
        .collect()
}

/// Write `out/README.md` (the table, the runs it came from, the command that made it) and
/// `out/metrics.svg` from the run directories `dirs`.
pub fn write_report(
    dirs: &[std::path::PathBuf],
    out: &std::path::Path,
    command: &str,
) -> Result<String, crate::EvalError> {
    let mut runs = Vec::new();
    for d in dirs {
        runs.push((d.clone(), crate::runner::read_metrics(d)?));
    }
    let named: Vec<(String, MetricsFile)> = labels(&runs)
        .into_iter()
        .zip(runs.iter().map(|(_, m)| m.clone()))
        .collect();
    let table = metrics_table(&named);
    std::fs::create_dir_all(out).map_err(|e| crate::EvalError::io(out, e))?;
    let mut md = String::from("# Results\n\n");
    md.push_str(&format!("Made by:\n\n```sh\n{command}\n```\n\n"));
    md.push_str(
        "Means over episodes with 95% percentile-bootstrap intervals (seeded by the run seed). ",
    );
    md.push_str(
        "SR/SPL/OSR at 3.0 m (VLN-CE), SR@1m/SPL@1m at 1.0 m; NE geodesic, TL Euclidean.\n\n",
    );
    md.push_str(&table);
    md.push_str("\n![metrics](metrics.svg)\n\n| run | method | seed | episodes | config fingerprint |\n|---|---|---:|---:|---|\n");
    for (d, m) in &runs {
        md.push_str(&format!(
            "| `{}` | {} | {} | {} | `{}` |\n",
            d.display(),
            m.method,
            m.seed,
            m.episodes,
            crate::config::RunConfig::fingerprint(&m.config)
        ));
    }
    md.push_str(&timing_section(&named));
    crate::rundir::write_atomic(&out.join("README.md"), md.as_bytes())?;
    let svg = plot_methods(&named).map_err(|message| crate::EvalError::Malformed {
        path: out.join("metrics.svg"),
        line: 0,
        message,
    })?;
    crate::rundir::write_atomic(&out.join("metrics.svg"), svg.as_bytes())?;
    Ok(table)
}
