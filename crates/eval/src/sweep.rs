//! Monte Carlo sweeps: one evaluation per cell of a grid of config values × run seeds.
//!
//! A sweep over axes `alpha=0,0.5,1` and `uncertainty=information,covariance` with `K` seeds
//! has `3 · 2 · K` cells, enumerated row-major in the order the axes are given, seeds innermost
//! (seed `s0, s0+1, …, s0+K−1`). Each cell is an ordinary run (all cells share one pool,
//! [`crate::evaluate_together`]; each writes what [`crate::evaluate`] would: the method's
//! agent on the episode file, with the cell's values applied as `--set` overrides after the
//! base config), into its own run directory `DIR/cells/<key=value>__…__seed=<s>/`, so a sweep
//! is resumable cell by cell and episode by episode (a finished cell is skipped on re-run; a
//! killed one resumes where it stopped) and refuses a directory made with another config.
//!
//! Outputs (written atomically):
//! - `DIR/sweep.csv`: one row per cell: the axis values, `seed`, `episodes`, then for each of
//!   SR, SPL, OSR, nDTW the mean and its bootstrap interval (`SR`, `SR_lo`, `SR_hi`, …; level
//!   `eval.summary.confidence`, 95 % by default), then `dir` (the cell directory, relative).
//! - `DIR/sweep_by_<key>.csv` and `DIR/sweep_<key>.svg` for each axis: the episodes of every
//!   cell with that value (all seeds, and all values of the other axes: the marginal effect)
//!   pooled, with a bootstrap interval over the pooled episodes (seeded by the first seed),
//!   plotted as SR / SPL / nDTW against the value with interval bars.
//!
//! Every cell's configuration is built and validated before the first episode runs, so a
//! misspelt key or an ill-typed value fails the sweep at once with the key named.

use crate::config::RunConfig;
use crate::error::EvalError;
use crate::method::method_with_text;
use crate::record::EpisodeRecord;
use crate::rundir;
use crate::runner::{Run, RunRequest, evaluate_together};
use crate::summary::{MetricsSummary, summarise};
use nlslam_config::Override;
use nlslam_rollout::WorldSource;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The metrics a sweep reports, in column order.
pub const SWEEP_METRICS: [&str; 4] = ["SR", "SPL", "OSR", "nDTW"];

/// The metrics a sweep plots against each key.
pub const PLOTTED_METRICS: [&str; 3] = ["SR", "SPL", "nDTW"];

/// Errors of a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A `--grid` argument is not `KEY=V1,V2,...`.
    #[error("--grid `{0}`: expected KEY=V1,V2,... with a key and at least one value")]
    BadAxis(String),
    /// The same key is swept twice.
    #[error("--grid: key `{0}` given twice")]
    DuplicateAxis(String),
    /// No seeds asked for.
    #[error("--seeds must be at least 1")]
    NoSeeds,
    /// A cell's configuration is invalid.
    #[error("cell {cell}: {source}")]
    Cell {
        /// The cell name (`alpha=0.5__seed=1`).
        cell: String,
        /// What the config loader said.
        source: nlslam_config::ConfigError,
    },
    /// The evaluation of a cell failed.
    #[error("cell {cell}: {source}")]
    Eval {
        /// The cell name.
        cell: String,
        /// What the runner said (boxed: keeps every sweep `Result` small).
        source: Box<EvalError>,
    },
    /// Writing an output or drawing a plot failed.
    #[error("{}: {message}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Anything else from the evaluation crate (unknown method, I/O).
    #[error(transparent)]
    Other(#[from] EvalError),
}

/// One swept key and its values (as `--set` value texts).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepAxis {
    /// Dotted config key or alias (`alpha`, `sim.detector.fov_deg`).
    pub key: String,
    /// Values in the order given.
    pub values: Vec<String>,
}

impl SweepAxis {
    /// Parse `KEY=V1,V2,...` (spaces around items are trimmed).
    pub fn parse(s: &str) -> Result<SweepAxis, SweepError> {
        let bad = || SweepError::BadAxis(s.to_string());
        let (k, v) = s.split_once('=').ok_or_else(bad)?;
        let key = k.trim();
        let values: Vec<String> = v.split(',').map(|x| x.trim().to_string()).collect();
        if key.is_empty() || values.iter().any(|x| x.is_empty()) {
            return Err(bad());
        }
        Ok(SweepAxis {
            key: key.to_string(),
            values,
        })
    }
}

/// What `nlslam sweep` was asked to do.
#[derive(Debug, Clone)]
pub struct SweepRequest {
    /// The episode file.
    pub episodes_file: PathBuf,
    /// Method name.
    pub method: String,
    /// The swept keys.
    pub axes: Vec<SweepAxis>,
    /// Seeds per grid point (`K`).
    pub seeds: usize,
    /// The first seed; the cells use `first_seed .. first_seed + K`.
    pub first_seed: u64,
    /// Output directory.
    pub out: PathBuf,
    /// Worker threads of each cell's evaluation.
    pub threads: usize,
    /// Only the first `limit` episodes of the file.
    pub limit: Option<usize>,
    /// Base config file (before the overrides).
    pub config_file: Option<PathBuf>,
    /// Overrides applied to every cell before the cell's own values.
    pub sets: Vec<Override>,
}

/// One cell of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCell {
    /// `(key, value)` for each axis, in axis order.
    pub values: Vec<(String, String)>,
    /// The run seed.
    pub seed: u64,
}

impl SweepCell {
    /// The cell's name and directory name: `key=value` parts and `seed=S` joined by `__`,
    /// characters other than `[A-Za-z0-9._=+-]` replaced by `_`.
    pub fn name(&self) -> String {
        let mut parts: Vec<String> = self
            .values
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        parts.push(format!("seed={}", self.seed));
        parts
            .join("__")
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "._=+-".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    }
}

/// The Cartesian product of the axes × seeds, row-major in axis order, seeds innermost.
pub fn cells(axes: &[SweepAxis], first_seed: u64, seeds: usize) -> Vec<SweepCell> {
    let mut combos: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for axis in axes {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                axis.values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push((axis.key.clone(), v.clone()));
                    c
                })
            })
            .collect();
    }
    combos
        .into_iter()
        .flat_map(|values| {
            (0..seeds as u64).map(move |s| SweepCell {
                values: values.clone(),
                seed: first_seed + s,
            })
        })
        .collect()
}

/// One finished cell.
#[derive(Debug, Clone, PartialEq)]
pub struct CellResult {
    /// The cell.
    pub cell: SweepCell,
    /// Its run directory.
    pub dir: PathBuf,
    /// Episodes aggregated.
    pub episodes: usize,
    /// Means and intervals of [`SWEEP_METRICS`] (name → (mean, [lo, hi])).
    pub metrics: Vec<(String, f64, [f64; 2])>,
}

/// What a sweep produced.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// Every cell, in [`cells`] order.
    pub cells: Vec<CellResult>,
    /// Cells run (fully or partly) by this invocation.
    pub ran: usize,
    /// Cells already complete in `DIR`.
    pub skipped: usize,
    /// The files written.
    pub outputs: Vec<PathBuf>,
    /// One line per model-backed `text` section: what its vector cache read and wrote.
    pub text_notes: Vec<String>,
}

fn cell_config(
    req: &SweepRequest,
    cell: &SweepCell,
) -> Result<RunConfig, nlslam_config::ConfigError> {
    let mut sets = req.sets.clone();
    for (k, v) in &cell.values {
        sets.push(Override {
            key: k.clone(),
            value: v.clone(),
        });
    }
    RunConfig::resolve(req.config_file.as_deref(), &sets)
}

fn pick(summary: &MetricsSummary) -> Vec<(String, f64, [f64; 2])> {
    SWEEP_METRICS
        .iter()
        .map(|m| {
            let mean = summary.means.get(*m).copied().unwrap_or(f64::NAN);
            let ci = summary
                .intervals
                .get(*m)
                .copied()
                .unwrap_or([f64::NAN, f64::NAN]);
            (m.to_string(), mean, ci)
        })
        .collect()
}

/// Run (or resume) a sweep into `req.out`: every cell on one thread pool
/// ([`crate::evaluate_together`]: episodes interleaved across cells, one tail).
/// `progress(done, total)` counts the episode runs of all cells, after each finished one.
pub fn run_sweep(
    req: &SweepRequest,
    worlds: &dyn WorldSource,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SweepReport, SweepError> {
    if req.seeds == 0 {
        return Err(SweepError::NoSeeds);
    }
    for (i, a) in req.axes.iter().enumerate() {
        if req.axes[..i].iter().any(|b| b.key == a.key) {
            return Err(SweepError::DuplicateAxis(a.key.clone()));
        }
    }
    let all = cells(&req.axes, req.first_seed, req.seeds);
    // Validate every cell's config before running anything.
    let configs: Vec<RunConfig> = all
        .iter()
        .map(|c| {
            cell_config(req, c).map_err(|source| SweepError::Cell {
                cell: c.name(),
                source,
            })
        })
        .collect::<Result<_, _>>()?;
    // Each cell's method carries that cell's (validated) configuration, and the phrase vectors
    // of its `text` section (loaded once per distinct section; a cell without its model falls
    // back to the compiled-in table, as `run.json`/`metrics.json` then record).
    let mut texts: Vec<(
        nlslam_encoder::TextConfig,
        Arc<nlslam_language::TextEmbeddings>,
    )> = Vec::new();
    let mut methods = Vec::with_capacity(configs.len());
    for c in &configs {
        let text = match texts.iter().find(|(t, _)| *t == c.text) {
            Some((_, e)) => e.clone(),
            None => {
                let e = c.text.load().map_err(EvalError::from)?.embeddings;
                texts.push((c.text.clone(), e.clone()));
                e
            }
        };
        methods.push(method_with_text(&req.method, c, text)?);
    }
    let cells_dir = req.out.join("cells");
    std::fs::create_dir_all(&cells_dir).map_err(|e| EvalError::io(&cells_dir, e))?;
    let n = all.len();
    let mut results = Vec::with_capacity(n);
    let (mut ran, mut skipped) = (0, 0);
    let requests: Vec<RunRequest> = all
        .iter()
        .map(|cell| RunRequest {
            episodes_file: req.episodes_file.clone(),
            method: req.method.clone(),
            seed: cell.seed,
            threads: req.threads.max(1),
            out: cells_dir.join(cell.name()),
            shard: None,
            limit: req.limit,
            repair: false,
            tum: None,
        })
        .collect();
    let runs: Vec<Run<'_>> = requests
        .iter()
        .zip(&configs)
        .zip(&methods)
        .map(|((request, config), method)| Run {
            request,
            config,
            method: method.as_ref(),
        })
        .collect();
    let reports =
        evaluate_together(&runs, worlds, progress).map_err(|source| SweepError::Eval {
            cell: format!("{n} cells"),
            source: Box::new(source),
        })?;
    // what the models computed goes to their vector caches (`text.cache_dir`)
    let text_notes: Vec<String> = texts
        .iter()
        .filter_map(|(_, text)| text.flush_encoder())
        .collect();
    for (cell, report) in all.iter().zip(&reports) {
        let name = cell.name();
        if report.ran == 0 {
            skipped += 1;
        } else {
            ran += 1;
        }
        let m = &report.metrics;
        let metrics = SWEEP_METRICS
            .iter()
            .map(|name| {
                let mean = m.means.get(*name).copied().unwrap_or(f64::NAN);
                let ci = m.ci95.get(*name).copied().unwrap_or([f64::NAN, f64::NAN]);
                (name.to_string(), mean, ci)
            })
            .collect();
        results.push(CellResult {
            cell: cell.clone(),
            dir: PathBuf::from("cells").join(&name),
            episodes: m.episodes,
            metrics,
        });
    }
    let mut outputs = Vec::new();
    let csv_path = req.out.join("sweep.csv");
    write_file(&csv_path, sweep_csv(&req.axes, &results).as_bytes())?;
    outputs.push(csv_path);
    for (a, axis) in req.axes.iter().enumerate() {
        let pooled = pool_axis(req, &configs, &results, a)?;
        let stem = file_stem(&axis.key);
        let by_path = req.out.join(format!("sweep_by_{stem}.csv"));
        write_file(&by_path, pooled_csv(&axis.key, &pooled).as_bytes())?;
        outputs.push(by_path);
        let svg_path = req.out.join(format!("sweep_{stem}.svg"));
        let svg = plot_axis(&axis.key, &pooled).map_err(|message| SweepError::Output {
            path: svg_path.clone(),
            message,
        })?;
        write_file(&svg_path, svg.as_bytes())?;
        outputs.push(svg_path);
    }
    Ok(SweepReport {
        cells: results,
        ran,
        skipped,
        outputs,
        text_notes,
    })
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    rundir::write_atomic(path, bytes).map_err(SweepError::from)
}

fn file_stem(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A CSV field: quoted when it holds a comma, quote or newline.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.6}")
    } else {
        String::new()
    }
}

/// The text of `sweep.csv`.
pub fn sweep_csv(axes: &[SweepAxis], results: &[CellResult]) -> String {
    let mut s = String::new();
    let mut header: Vec<String> = axes.iter().map(|a| csv_field(&a.key)).collect();
    header.push("seed".into());
    header.push("episodes".into());
    for m in SWEEP_METRICS {
        header.push(m.into());
        header.push(format!("{m}_lo"));
        header.push(format!("{m}_hi"));
    }
    header.push("dir".into());
    s.push_str(&header.join(","));
    s.push('\n');
    for r in results {
        let mut row: Vec<String> = r.cell.values.iter().map(|(_, v)| csv_field(v)).collect();
        row.push(r.cell.seed.to_string());
        row.push(r.episodes.to_string());
        for (_, mean, ci) in &r.metrics {
            row.push(num(*mean));
            row.push(num(ci[0]));
            row.push(num(ci[1]));
        }
        row.push(csv_field(&r.dir.display().to_string()));
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// The pooled results of one value of one axis.
#[derive(Debug, Clone, PartialEq)]
pub struct PooledPoint {
    /// The value text.
    pub value: String,
    /// Cells pooled.
    pub cells: usize,
    /// Episodes pooled.
    pub episodes: usize,
    /// Means and intervals of [`SWEEP_METRICS`].
    pub metrics: Vec<(String, f64, [f64; 2])>,
}

fn pool_axis(
    req: &SweepRequest,
    configs: &[RunConfig],
    results: &[CellResult],
    axis: usize,
) -> Result<Vec<PooledPoint>, SweepError> {
    let mut out = Vec::new();
    for value in &req.axes[axis].values {
        let mut records: Vec<EpisodeRecord> = Vec::new();
        let mut cells = 0;
        let mut summary_cfg = None;
        for (r, cfg) in results.iter().zip(configs) {
            if r.cell.values[axis].1 != *value {
                continue;
            }
            cells += 1;
            summary_cfg.get_or_insert_with(|| cfg.eval.summary.clone());
            let dir = req.out.join(&r.dir);
            records.extend(rundir::read_records(&dir)?.into_iter().map(|l| l.value));
        }
        let cfg = summary_cfg.unwrap_or_default();
        let summary = summarise(&records, req.first_seed, &cfg);
        out.push(PooledPoint {
            value: value.clone(),
            cells,
            episodes: summary.episodes,
            metrics: pick(&summary),
        });
    }
    Ok(out)
}

/// The text of `sweep_by_<key>.csv`.
pub fn pooled_csv(key: &str, points: &[PooledPoint]) -> String {
    let mut s = String::new();
    let mut header = vec![csv_field(key), "cells".into(), "episodes".into()];
    for m in SWEEP_METRICS {
        header.push(m.into());
        header.push(format!("{m}_lo"));
        header.push(format!("{m}_hi"));
    }
    s.push_str(&header.join(","));
    s.push('\n');
    for p in points {
        let mut row = vec![
            csv_field(&p.value),
            p.cells.to_string(),
            p.episodes.to_string(),
        ];
        for (_, mean, ci) in &p.metrics {
            row.push(num(*mean));
            row.push(num(ci[0]));
            row.push(num(ci[1]));
        }
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// Plot layout, in SVG pixels.
const PLOT_W: u32 = 640;
const PLOT_H: u32 = 400;
const MARGIN_L: i32 = 60;
const MARGIN_R: i32 = 130;
const MARGIN_T: i32 = 40;
const MARGIN_B: i32 = 50;
/// Half-width of an interval bar's cap, pixels.
const CAP_PX: i32 = 4;

/// SR / SPL / nDTW against the values of `key`, with interval bars: an SVG document drawn
/// with plotters' SVG backend. Text is emitted as SVG `<text>` without font metrics (no system
/// fonts needed). Numeric values are placed on a linear axis; otherwise values are evenly spaced
/// in the order given.
pub fn plot_axis(key: &str, points: &[PooledPoint]) -> Result<String, String> {
    use crate::plot::{Frame, PALETTE, err, text, whisker};
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, VPos};

    let numeric: Option<Vec<f64>> = points
        .iter()
        .map(|p| p.value.parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect();
    let xs: Vec<f64> = match &numeric {
        Some(v) => v.clone(),
        None => (0..points.len()).map(|i| i as f64).collect(),
    };
    let (mut x0, mut x1) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    #[expect(
        clippy::neg_cmp_op_on_partial_ord,
        reason = "a NaN bound must widen too"
    )]
    if !(x1 > x0) {
        x0 -= 0.5;
        x1 += 0.5;
    }
    let pad = 0.05 * (x1 - x0);
    let (x0, x1) = (x0 - pad, x1 + pad);
    let f = Frame::new((PLOT_W, PLOT_H), [MARGIN_L, MARGIN_R, MARGIN_T, MARGIN_B]);
    let px = |x: f64| f.l + ((x - x0) / (x1 - x0) * (f.r - f.l) as f64).round() as i32;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (PLOT_W, PLOT_H)).into_drawing_area();
        let axis = BLACK.stroke_width(1);
        f.draw_unit_axes(&root)?;
        // x axis ticks at the swept values.
        for (p, &x) in points.iter().zip(&xs) {
            let xx = px(x);
            root.draw(&PathElement::new(vec![(xx, f.b), (xx, f.b + 4)], axis))
                .map_err(err)?;
            root.draw(&text(p.value.clone(), xx, f.b + 8, HPos::Center, VPos::Top))
                .map_err(err)?;
        }
        root.draw(&text(
            key.to_string(),
            (f.l + f.r) / 2,
            PLOT_H as i32 - 14,
            HPos::Center,
            VPos::Center,
        ))
        .map_err(err)?;
        root.draw(&text(
            format!("SR / SPL / nDTW vs {key} (bars: interval)"),
            (f.l + f.r) / 2,
            16,
            HPos::Center,
            VPos::Center,
        ))
        .map_err(err)?;
        for (m, (name, colour)) in PLOTTED_METRICS.iter().zip(PALETTE).enumerate() {
            let series: Vec<(i32, f64, [f64; 2])> = points
                .iter()
                .zip(&xs)
                .filter_map(|(p, &x)| {
                    let (_, mean, ci) = p.metrics.iter().find(|(n, _, _)| n == name)?;
                    mean.is_finite().then_some((px(x), *mean, *ci))
                })
                .collect();
            // Offset the series a little so that their bars do not hide each other.
            let dx = (m as i32 - 1) * 3;
            let style = colour.stroke_width(2);
            root.draw(&PathElement::new(
                series
                    .iter()
                    .map(|&(x, y, _)| (x + dx, f.py(y)))
                    .collect::<Vec<_>>(),
                style,
            ))
            .map_err(err)?;
            for &(x, y, ci) in &series {
                let x = x + dx;
                if ci[0].is_finite() && ci[1].is_finite() {
                    whisker(&root, &f, x, ci, CAP_PX, colour.stroke_width(1))?;
                }
                root.draw(&Circle::new((x, f.py(y)), 3, colour.filled()))
                    .map_err(err)?;
            }
            // Legend.
            let ly = f.t + 10 + 20 * m as i32;
            root.draw(&PathElement::new(
                vec![(f.r + 15, ly), (f.r + 40, ly)],
                style,
            ))
            .map_err(err)?;
            root.draw(&text(
                name.to_string(),
                f.r + 46,
                ly,
                HPos::Left,
                VPos::Center,
            ))
            .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_and_cells_enumerate_row_major() {
        let a = SweepAxis::parse("alpha=0, 0.5,1").unwrap();
        assert_eq!(a.values, ["0", "0.5", "1"]);
        assert!(SweepAxis::parse("alpha").is_err());
        assert!(SweepAxis::parse("=1,2").is_err());
        assert!(SweepAxis::parse("alpha=1,,2").is_err());
        let b = SweepAxis::parse("u=information,covariance").unwrap();
        let c = cells(&[a, b], 10, 2);
        assert_eq!(c.len(), 12);
        assert_eq!(c[0].name(), "alpha=0__u=information__seed=10");
        assert_eq!(c[1].name(), "alpha=0__u=information__seed=11");
        assert_eq!(c[2].name(), "alpha=0__u=covariance__seed=10");
        assert_eq!(c[11].name(), "alpha=1__u=covariance__seed=11");
        let odd = SweepCell {
            values: vec![("k".into(), "a/b c".into())],
            seed: 0,
        };
        assert_eq!(odd.name(), "k=a_b_c__seed=0");
    }

    #[test]
    fn csv_rows_have_the_header_width() {
        let axes = vec![SweepAxis::parse("alpha=0,1").unwrap()];
        let results: Vec<CellResult> = cells(&axes, 0, 1)
            .into_iter()
            .map(|cell| CellResult {
                dir: PathBuf::from("cells").join(cell.name()),
                cell,
                episodes: 3,
                metrics: SWEEP_METRICS
                    .iter()
                    .map(|m| (m.to_string(), 0.5, [0.25, 0.75]))
                    .collect(),
            })
            .collect();
        let csv = sweep_csv(&axes, &results);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        let width = lines[0].split(',').count();
        assert_eq!(width, 1 + 2 + 12 + 1);
        assert!(lines.iter().all(|l| l.split(',').count() == width));
        assert!(lines[1].starts_with("0,0,3,0.500000,0.250000,0.750000,"));
    }

    #[test]
    fn plots_draw_without_fonts() {
        let pts: Vec<PooledPoint> = ["0", "0.5", "2"]
            .iter()
            .enumerate()
            .map(|(i, v)| PooledPoint {
                value: v.to_string(),
                cells: 1,
                episodes: 10,
                metrics: SWEEP_METRICS
                    .iter()
                    .map(|m| {
                        (
                            m.to_string(),
                            0.2 * i as f64,
                            [0.1 * i as f64, 0.3 * i as f64],
                        )
                    })
                    .collect(),
            })
            .collect();
        let svg = plot_axis("alpha", &pts).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
        assert!(svg.contains("alpha") && svg.contains("nDTW"));
        let cat: Vec<PooledPoint> = pts
            .into_iter()
            .zip(["information", "covariance", "x"])
            .map(|(mut p, v)| {
                p.value = v.into();
                p
            })
            .collect();
        assert!(plot_axis("u", &cat).unwrap().contains("covariance"));
    }
}
