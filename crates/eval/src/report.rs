//! Reports: the metrics table (markdown, with intervals) of one or more runs, and plots.

use crate::runner::MetricsFile;
use std::collections::BTreeSet;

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

/// The per-episode CSV `nlslam report` writes beside its README.md.
pub const CSV_FILE: &str = "episodes.csv";

/// Its header: the run, then VLN-CE's metric names (habitat-lab's measures:
/// `distance_to_goal` is the geodesic navigation error in metres, `path_length` the Euclidean
/// trajectory length in metres, `success` / `oracle_success` 0 or 1 at the run's success
/// distance, `steps_taken` the actions issued, the final stop included).
pub const CSV_HEADER: &str = "run,method,seed,episode,distance_to_goal,success,spl,ndtw,sdtw,path_length,oracle_success,steps_taken";

/// One CSV row of `rec` (nothing for an invalid episode, which no metric counts).
fn csv_row(out: &mut String, run: &str, method: &str, seed: u64, rec: &crate::EpisodeRecord) {
    if rec.invalid_reason.is_some() {
        return;
    }
    let quote = |s: &str| {
        if s.contains([',', '"', '\n']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    out.push_str(&format!(
        "{},{},{seed},{},{},{},{},{},{},{},{},{}\n",
        quote(run),
        quote(method),
        quote(&rec.id),
        rec.ne,
        u8::from(rec.success),
        rec.spl,
        rec.ndtw,
        rec.sdtw,
        rec.tl,
        u8::from(rec.oracle_success),
        rec.steps
    ));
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

/// A markdown table, one row per run, of the world-cluster bootstrap intervals (worlds
/// resampled, then episodes within them) of SR, SPL, OSR and nDTW; empty when no run has them.
pub fn world_cluster_table(runs: &[(String, MetricsFile)]) -> String {
    if runs.iter().all(|(_, m)| m.ci95_world.is_empty()) {
        return String::new();
    }
    let keys = ["SR", "SPL", "OSR", "nDTW"];
    let mut out = String::from("| method | worlds |");
    let mut rule = String::from("|---|---:|");
    for k in keys {
        out.push_str(&format!(" {k} (world-cluster) |"));
        rule.push_str("---:|");
    }
    out.push('\n');
    out.push_str(&rule);
    out.push('\n');
    for (name, m) in runs {
        out.push_str(&format!("| {name} | {} |", m.worlds));
        for k in keys {
            let v = m.means.get(k).copied().unwrap_or(f64::NAN);
            match m.ci95_world.get(k) {
                Some([lo, hi]) => out.push_str(&format!(" {v:.2} [{lo:.2}, {hi:.2}] |")),
                None => out.push_str(&format!(" {v:.2} |")),
            }
        }
        out.push('\n');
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

/// Metrics of the world-cluster section of [`write_report_with_worlds`].
pub const CLUSTERED: [&str; 4] = ["SR", "SPL", "OSR", "nDTW"];

/// The world-cluster section: per run, the per-episode and world-cluster bootstrap intervals of
/// [`CLUSTERED`]; then, for every run after the first, the paired difference (run − first) on
/// the episodes both ran, with both intervals. `worlds` maps episode ids to world names; seeds
/// and replicate counts are the first run's.
pub fn cluster_section(
    runs: &[(String, MetricsFile, Vec<crate::record::EpisodeRecord>)],
    worlds: &std::collections::BTreeMap<String, String>,
) -> String {
    use crate::summary::{cluster_intervals, metric_values, paired_difference, summarise};
    let Some((_, first, _)) = runs.first() else {
        return String::new();
    };
    let (seed, cfg) = (first.seed, first.config.eval.summary.clone());
    let world_of = |r: &crate::record::EpisodeRecord| -> &str {
        worlds.get(&r.id).map_or("?", String::as_str)
    };
    let mut md = String::from(
        "\n## World-cluster intervals\n\nEpisodes of one world are not independent: each cell \
         gives the mean, the per-episode bootstrap interval and the world-cluster bootstrap \
         interval (worlds resampled, then episodes within them; `crates/eval/src/summary.rs`).\n\n\
         | method | episodes | worlds |",
    );
    let mut rule = String::from("|---|---:|---:|");
    for m in CLUSTERED {
        md.push_str(&format!(" {m} |"));
        rule.push_str("---|");
    }
    md.push('\n');
    md.push_str(&rule);
    md.push('\n');
    for (name, _, recs) in runs {
        let clusters: Vec<&str> = recs.iter().map(world_of).collect();
        let per = summarise(recs, seed, &cfg);
        let cl = cluster_intervals(recs, &clusters, seed, &cfg);
        let n_worlds = clusters
            .iter()
            .collect::<std::collections::BTreeSet<_>>()
            .len();
        md.push_str(&format!("| {name} | {} | {n_worlds} |", recs.len()));
        for m in CLUSTERED {
            let iv = |i: Option<&[f64; 2]>| {
                i.map_or("–".to_string(), |[lo, hi]| format!("[{lo:.2}, {hi:.2}]"))
            };
            md.push_str(&format!(
                " {:.2} {} {} |",
                per.means.get(m).copied().unwrap_or(f64::NAN),
                iv(per.intervals.get(m)),
                iv(cl.get(m))
            ));
        }
        md.push('\n');
    }
    if runs.len() > 1 {
        md.push_str(&format!(
            "\nPaired differences against `{}` on the episodes both ran: mean, per-episode \
             interval, world-cluster interval.\n\n| method | episodes | worlds |",
            runs[0].0
        ));
        let mut rule = String::from("|---|---:|---:|");
        for m in CLUSTERED {
            md.push_str(&format!(" Δ{m} |"));
            rule.push_str("---|");
        }
        md.push('\n');
        md.push_str(&rule);
        md.push('\n');
        let base: std::collections::BTreeMap<&str, &crate::record::EpisodeRecord> =
            runs[0].2.iter().map(|r| (r.id.as_str(), r)).collect();
        for (name, _, recs) in &runs[1..] {
            let pairs: Vec<(&crate::record::EpisodeRecord, &crate::record::EpisodeRecord)> = recs
                .iter()
                .filter_map(|r| base.get(r.id.as_str()).map(|a| (*a, r)))
                .collect();
            let a: Vec<crate::record::EpisodeRecord> = pairs.iter().map(|p| p.0.clone()).collect();
            let b: Vec<crate::record::EpisodeRecord> = pairs.iter().map(|p| p.1.clone()).collect();
            let clusters: Vec<&str> = a.iter().map(world_of).collect();
            let mut row = String::new();
            let mut counts = (pairs.len(), 0);
            for m in CLUSTERED {
                let (va, vb) = (
                    metric_values(&a, m).unwrap_or_default(),
                    metric_values(&b, m).unwrap_or_default(),
                );
                match paired_difference(&va, &vb, &clusters, seed, &cfg) {
                    Some(d) => {
                        counts.1 = d.worlds;
                        row.push_str(&format!(
                            " {:+.3} [{:+.3}, {:+.3}] [{:+.3}, {:+.3}] |",
                            d.mean,
                            d.episode_interval[0],
                            d.episode_interval[1],
                            d.cluster_interval[0],
                            d.cluster_interval[1]
                        ));
                    }
                    None => row.push_str(" – |"),
                }
            }
            md.push_str(&format!("| {name} | {} | {} |{row}\n", counts.0, counts.1));
        }
    }
    md
}

/// Write `out/README.md` (the table, the runs it came from, the command that made it) and
/// `out/metrics.svg` from the run directories `dirs`, plus the world-cluster section
/// ([`cluster_section`]) when `episodes` (the episode file the runs ran) is given, so that each
/// episode's world is known.
pub fn write_report_with_worlds(
    dirs: &[std::path::PathBuf],
    out: &std::path::Path,
    command: &str,
    episodes: Option<&std::path::Path>,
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
    // Which encoder made the phrase vectors of the figures, never left implicit.
    let encoders: BTreeSet<String> = runs
        .iter()
        .filter_map(|(_, m)| m.text_encoder.as_ref().map(|e| e.summary()))
        .collect();
    if !encoders.is_empty() {
        md.push_str("Text encoder (phrase vectors of association): ");
        md.push_str(&encoders.into_iter().collect::<Vec<_>>().join("; "));
        md.push_str(".\n\n");
    }
    md.push_str(&table);
    md.push_str("\n![metrics](metrics.svg)\n\n| run | method | seed | episodes | map | localisation | text encoder | source commit | config fingerprint |\n|---|---|---:|---:|---|---|---|---|---|\n");
    for (d, m) in &runs {
        md.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} | `{}` | `{}` |\n",
            d.display(),
            m.method,
            m.seed,
            m.episodes,
            if m.method == "oracle" {
                "true"
            } else {
                m.config.map_setting()
            },
            m.config.localisation(&m.method),
            m.text_encoder.as_ref().map_or_else(
                || "none".to_string(),
                |e| format!(
                    "{} `{}`",
                    e.kind,
                    e.checksum.chars().take(23).collect::<String>()
                )
            ),
            m.source_commit.as_deref().unwrap_or("unknown"),
            crate::config::RunConfig::fingerprint(&m.config)
        ));
    }
    let mut table = table;
    if let Some(path) = episodes {
        let eps = nlslam_episodes::read_jsonl(path).map_err(|e| crate::EvalError::Malformed {
            path: path.to_path_buf(),
            line: 0,
            message: e.to_string(),
        })?;
        let worlds = eps.into_iter().map(|e| (e.id, e.world)).collect();
        // The runs' records, read in parallel (large files: every path point); order kept.
        use rayon::prelude::*;
        let with_records = runs
            .par_iter()
            .zip(named.par_iter())
            .map(|((d, _), (name, m))| {
                let recs = crate::rundir::read_records(d)?
                    .into_iter()
                    .map(|l| l.value)
                    .collect();
                Ok((name.clone(), m.clone(), recs))
            })
            .collect::<Result<Vec<_>, crate::EvalError>>()?;
        let section = cluster_section(&with_records, &worlds);
        md.push_str(&section);
        table.push_str(&section);
    }
    md.push_str(&timing_section(&named));
    md.push_str(&format!(
        "\nPer-episode metrics of every run, with VLN-CE's names as columns: [`{CSV_FILE}`]({CSV_FILE}).\n"
    ));
    let mut csv = String::from(CSV_HEADER);
    csv.push('\n');
    for (d, m) in &runs {
        for l in crate::rundir::read_records(d)? {
            csv_row(
                &mut csv,
                &d.display().to_string(),
                &m.method,
                m.seed,
                &l.value,
            );
        }
    }
    crate::rundir::write_atomic(&out.join(CSV_FILE), csv.as_bytes())?;
    crate::rundir::write_atomic(&out.join("README.md"), md.as_bytes())?;
    let svg = plot_methods(&named).map_err(|message| crate::EvalError::Malformed {
        path: out.join("metrics.svg"),
        line: 0,
        message,
    })?;
    crate::rundir::write_atomic(&out.join("metrics.svg"), svg.as_bytes())?;
    Ok(table)
}
