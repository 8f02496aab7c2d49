//! `nlslam solve FILE`: optimise a 2D pose-graph / landmark-SLAM dataset (g2o, TORO, GTSAM text,
//! iSAM text) with Levenberg-Marquardt or Gauss-Newton, anchoring the first pose with a prior
//! as GTSAM's examples do. `--robust` puts a robust kernel on the loop closures (or every
//! factor) or runs graduated non-convexity (GNC) over LM.

use anyhow::Context;
use nlslam_solver::io::{self, Format};
use nlslam_solver::{
    FactorGraph, GaussNewton, GaussNewtonParams, Gnc, GncLoss, GncParams, KnownInliers,
    LevenbergMarquardt, LevenbergMarquardtParams, RobustKernel,
};
use std::path::PathBuf;
use std::time::Instant;

/// Optimiser choice.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Method {
    /// Levenberg-Marquardt (GTSAM defaults).
    Lm,
    /// Gauss-Newton (GTSAM defaults).
    Gn,
}

/// Robust estimation choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Robust {
    /// Plain least squares.
    None,
    /// Huber kernel (default k 1.345, whitened units).
    Huber,
    /// Cauchy kernel (default k 0.1).
    Cauchy,
    /// Geman-McClure kernel (default k 1.0).
    Gm,
    /// Tukey's biweight (default k 4.6851).
    Tukey,
    /// Welsch kernel (default k 2.9846).
    Welsch,
    /// Graduated non-convexity over LM with truncated least squares (GTSAM 4.3's
    /// GncLMOptimizer default).
    Gnc,
    /// Graduated non-convexity with the Geman-McClure surrogate.
    GncGm,
}

impl Robust {
    fn kernel(self) -> Option<RobustKernel> {
        match self {
            Robust::None => Some(RobustKernel::None),
            Robust::Huber => Some(RobustKernel::HUBER),
            Robust::Cauchy => Some(RobustKernel::CAUCHY),
            Robust::Gm => Some(RobustKernel::GEMAN_MCCLURE),
            Robust::Tukey => Some(RobustKernel::TUKEY),
            Robust::Welsch => Some(RobustKernel::WELSCH),
            Robust::Gnc | Robust::GncGm => None,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Robust::GncGm => "gnc-gm",
            Robust::Gnc => "gnc",
            k => k.kernel().map(|k| k.name()).unwrap_or("none"),
        }
    }
}

/// Which factors `--robust KERNEL` applies to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RobustOn {
    /// Every factor except the priors and the odometry (between consecutive poses), the
    /// factors GNC treats as known inliers.
    Closures,
    /// Every factor.
    All,
}

/// Arguments of `nlslam solve`.
#[derive(clap::Args)]
pub struct Args {
    /// The dataset file.
    pub file: PathBuf,
    /// Optimiser.
    #[arg(long, value_enum, default_value = "lm")]
    pub method: Method,
    /// File format (g2o, toro, gtsam, isam); detected from the extension and tags if absent.
    #[arg(long)]
    pub format: Option<Format>,
    /// Print one JSON object (poses, landmarks, edges, initial_error, final_error, iterations,
    /// solve_ms, ...) instead of a text summary.
    #[arg(long)]
    pub json: bool,
    /// Write the optimised graph to this g2o file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Sigmas of the prior on the first pose: x (m), y (m), θ (rad).
    #[arg(long, num_args = 3, value_names = ["X", "Y", "THETA"], default_values_t = [1e-3, 1e-3, 1e-4])]
    pub prior_sigmas: Vec<f64>,
    /// Robust estimation: a kernel (IRLS in LM / GN / the incremental solver) or GNC over LM.
    #[arg(long, value_enum, default_value = "none")]
    pub robust: Robust,
    /// The kernel's parameter k (whitened units, finite and > 0); default GTSAM's for the kernel.
    #[arg(long, value_name = "K")]
    pub robust_k: Option<f64>,
    /// Which factors get the kernel of `--robust` (GNC always estimates the weights of every
    /// factor but the priors and odometry).
    #[arg(long, value_enum, default_value = "closures")]
    pub robust_on: RobustOn,
    /// Override an optimiser parameter, e.g. `--set lambda_initial=1e-3` or
    /// `--set stopping.max_iterations=50` (fields of LevenbergMarquardtParams / GaussNewtonParams,
    /// or of GncParams with `--robust gnc`, e.g. `--set mu_step=2 --set inner.lambda_initial=1e-3`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Replay the dataset pose by pose through the incremental solver (one update per pose, as
    /// iSAM2 benchmarks do) and report per-update latency percentiles instead of a batch solve.
    #[arg(long)]
    pub incremental: bool,
    /// Repeat the optimisation this many times and report the median solve time.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
}

/// Applies `key=value` overrides (dotted paths) to a serde-serialisable parameter struct.
fn apply_overrides<T: serde::Serialize + serde::de::DeserializeOwned>(
    params: T,
    sets: &[String],
) -> anyhow::Result<T> {
    let mut v = serde_json::to_value(params)?;
    for s in sets {
        let (key, val) = s
            .split_once('=')
            .with_context(|| format!("--set `{s}`: expected KEY=VALUE"))?;
        let mut cur = &mut v;
        for part in key.split('.') {
            cur = cur
                .get_mut(part)
                .with_context(|| format!("--set: unknown parameter `{key}`"))?;
        }
        let parsed: serde_json::Value = serde_json::from_str(val)
            .with_context(|| format!("--set {key}: `{val}` is not a number or boolean"))?;
        *cur = parsed;
    }
    serde_json::from_value(v).context("--set: invalid parameter value")
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    nlslam_solver::set_sequential();
    let sig: [f64; 3] = args
        .prior_sigmas
        .clone()
        .try_into()
        .map_err(|_| anyhow::anyhow!("--prior-sigmas needs three numbers"))?;
    let kernel = robust_kernel(&args)?;
    let gnc = matches!(args.robust, Robust::Gnc | Robust::GncGm);
    if gnc && matches!(args.method, Method::Gn) {
        anyhow::bail!(
            "--robust {}: GNC's variable updates are LM; drop --method gn",
            args.robust.name()
        );
    }
    if gnc && args.incremental {
        anyhow::bail!(
            "--robust {} is batch only; --incremental takes a kernel (huber, cauchy, gm, tukey, welsch)",
            args.robust.name()
        );
    }
    let mut ds = io::read(&args.file, args.format)?;
    ds.anchor_first_pose(sig)
        .with_context(|| format!("{}: anchoring the first pose", args.file.display()))?;
    if kernel != RobustKernel::None {
        ds.graph = with_kernel(&ds.graph, kernel, args.robust_on)?;
    }
    if args.incremental {
        return run_incremental(&args, &ds);
    }
    if gnc {
        return run_gnc(&args, &ds);
    }
    let repeat = args.repeat.max(1);
    let mut times = Vec::with_capacity(repeat);
    let mut result = None;
    for _ in 0..repeat {
        let t = Instant::now();
        let r = match args.method {
            Method::Lm => {
                let p = apply_overrides(LevenbergMarquardtParams::default(), &args.set)?;
                LevenbergMarquardt::new(p).optimize(&ds.graph, &ds.initial)
            }
            Method::Gn => {
                let p = apply_overrides(GaussNewtonParams::default(), &args.set)?;
                GaussNewton::new(p).optimize(&ds.graph, &ds.initial)
            }
        }
        .with_context(|| format!("{}: optimisation failed", args.file.display()))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        result = Some(r);
    }
    let r = result.context("no run")?;
    times.sort_by(f64::total_cmp);
    let solve_ms = times[times.len() / 2];
    if let Some(out) = &args.out {
        io::write_g2o(out, &ds.graph, &r.values)?;
    }
    let method = match args.method {
        Method::Lm => "lm",
        Method::Gn => "gn",
    };
    if args.json {
        let j = serde_json::json!({
            "file": args.file.display().to_string(),
            "format": ds.format,
            "method": method,
            "robust": args.robust.name(),
            "robust_k": kernel.parameter(),
            "poses": ds.num_poses,
            "landmarks": ds.num_landmarks,
            "edges": ds.graph.len() - 1,
            "initial_error": r.initial_error,
            "final_error": r.final_error,
            "iterations": r.iterations,
            "linear_solves": r.linear_solves,
            "lambda": r.lambda,
            "termination": r.termination,
            "solve_ms": solve_ms,
            "solve_ms_all": times,
        });
        outln!("{j}")?;
    } else {
        outln!(
            "{}: {} poses, {} landmarks, {} edges; {method}{}: error {:.6} -> {:.6} in {} iterations ({:?}), {:.2} ms",
            args.file.display(),
            ds.num_poses,
            ds.num_landmarks,
            ds.graph.len() - 1,
            if kernel == RobustKernel::None {
                String::new()
            } else {
                format!(
                    " ({} k = {})",
                    kernel.name(),
                    kernel.parameter().unwrap_or(0.0)
                )
            },
            r.initial_error,
            r.final_error,
            r.iterations,
            r.termination,
            solve_ms
        )?;
    }
    Ok(())
}

/// The kernel of `--robust` / `--robust-k`, validated (`None` for GNC and plain runs).
fn robust_kernel(args: &Args) -> anyhow::Result<RobustKernel> {
    let Some(kernel) = args.robust.kernel() else {
        if args.robust_k.is_some() {
            anyhow::bail!(
                "--robust-k: --robust {} has no kernel parameter (set GNC's inlier threshold with --set inlier_probability=P)",
                args.robust.name()
            );
        }
        return Ok(RobustKernel::None);
    };
    match (kernel, args.robust_k) {
        (RobustKernel::None, Some(_)) => {
            anyhow::bail!("--robust-k needs a kernel: --robust huber|cauchy|gm|tukey|welsch")
        }
        (k, Some(v)) => {
            if !(v.is_finite() && v > 0.0) {
                anyhow::bail!("--robust-k {v}: must be finite and > 0 (whitened units)");
            }
            Ok(k.with_parameter(v))
        }
        (k, None) => Ok(k),
    }
}

/// `graph` with `kernel` on every factor (`RobustOn::All`) or on all but the priors and the
/// odometry (`RobustOn::Closures`).
fn with_kernel(
    graph: &FactorGraph,
    kernel: RobustKernel,
    on: RobustOn,
) -> anyhow::Result<FactorGraph> {
    let mut g = FactorGraph::new();
    for f in graph.factors() {
        let robust = on == RobustOn::All || !KnownInliers::PriorsAndOdometry.contains(f);
        g.add(if robust { f.with_robust(kernel) } else { *f })?;
    }
    Ok(g)
}

/// `--robust gnc|gnc-gm`: graduated non-convexity over LM.
fn run_gnc(args: &Args, ds: &io::Dataset) -> anyhow::Result<()> {
    let mut params = apply_overrides(GncParams::default(), &args.set)?;
    if args.robust == Robust::GncGm {
        params.loss = GncLoss::GemanMcClure;
    }
    let repeat = args.repeat.max(1);
    let mut times = Vec::with_capacity(repeat);
    let mut result = None;
    for _ in 0..repeat {
        let t = Instant::now();
        let r = Gnc::new(params)
            .optimize(&ds.graph, &ds.initial)
            .with_context(|| format!("{}: GNC failed", args.file.display()))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        result = Some(r);
    }
    let r = result.context("no run")?;
    times.sort_by(f64::total_cmp);
    let solve_ms = times[times.len() / 2];
    if let Some(out) = &args.out {
        io::write_g2o(out, &ds.graph, &r.values)?;
    }
    let rejected: Vec<usize> = (0..r.weights.len())
        .filter(|&i| r.weights[i] < 0.5)
        .collect();
    let initial_error = ds.graph.error(&ds.initial)?;
    let final_error = ds.graph.error(&r.values)?;
    if args.json {
        let j = serde_json::json!({
            "file": args.file.display().to_string(),
            "format": ds.format,
            "method": "lm",
            "robust": args.robust.name(),
            "poses": ds.num_poses,
            "landmarks": ds.num_landmarks,
            "edges": ds.graph.len() - 1,
            "initial_error": initial_error,
            "final_error": r.weighted_cost,
            "least_squares_error": final_error,
            "iterations": r.iterations,
            "inner_iterations": r.inner_iterations,
            "recheck_rounds": r.recheck_rounds,
            "mu": r.mu,
            "termination": r.termination,
            "failure": r.failure.as_ref().map(|e| e.to_string()),
            "rejected": rejected,
            "solve_ms": solve_ms,
            "solve_ms_all": times,
        });
        outln!("{j}")?;
    } else {
        outln!(
            "{}: {} poses, {} landmarks, {} edges; {}: {} of {} factors rejected, weighted cost {:.6} after {} GNC iterations ({} LM iterations, {:?}{}), {:.2} ms",
            args.file.display(),
            ds.num_poses,
            ds.num_landmarks,
            ds.graph.len() - 1,
            args.robust.name(),
            rejected.len(),
            ds.graph.len(),
            r.weighted_cost,
            r.iterations,
            r.inner_iterations,
            r.termination,
            r.failure
                .as_ref()
                .map(|e| format!(": {e}"))
                .unwrap_or_default(),
            solve_ms
        )?;
    }
    Ok(())
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

/// `--incremental`: one `IncrementalSolver::update` per pose, timed.
fn run_incremental(args: &Args, ds: &io::Dataset) -> anyhow::Result<()> {
    use nlslam_solver::incremental::{pose_by_pose, step_initial_values};
    use nlslam_solver::{IncrementalParams, IncrementalSolver};
    let params = apply_overrides(IncrementalParams::default(), &args.set)?;
    let steps = pose_by_pose(&ds.graph);
    let mut inc = IncrementalSolver::new(params);
    let mut times = Vec::with_capacity(steps.len());
    let (mut rebuilt, mut shortcut, mut fallback) = (0usize, 0usize, 0usize);
    for (i, step) in steps.iter().enumerate() {
        let nv = step_initial_values(step, inc.estimate(), &ds.initial);
        let t = Instant::now();
        let rep = inc
            .update(&step.factors, &nv)
            .with_context(|| format!("{}: incremental update {i}", args.file.display()))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        rebuilt += rep.rebuilt_structure as usize;
        shortcut += rep.leaf_shortcut as usize;
        fallback += rep.fallback as usize;
    }
    let final_error = inc.error()?;
    let total: f64 = times.iter().sum();
    let t = Instant::now();
    let batch = inc.relinearize_all()?;
    let final_ms = t.elapsed().as_secs_f64() * 1e3;
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let j = serde_json::json!({
        "file": args.file.display().to_string(),
        "mode": "incremental",
        "updates": times.len(),
        "per_update_ms_p50": percentile(&sorted, 0.5),
        "per_update_ms_p99": percentile(&sorted, 0.99),
        "per_update_ms_max": sorted.last().copied().unwrap_or(f64::NAN),
        "total_update_s": total / 1e3,
        "final_error": final_error,
        "final_error_after_batch": batch.error_after,
        "final_batch_ms": final_ms,
        "structure_rebuilds": rebuilt,
        "leaf_shortcuts": shortcut,
        "lm_fallbacks": fallback,
    });
    if args.json {
        outln!("{j}")?;
    } else {
        outln!(
            "{}: {} updates, per update p50 {:.3} ms, p99 {:.3} ms, final error {:.6} ({:.6} after a final batch LM)",
            args.file.display(),
            times.len(),
            percentile(&sorted, 0.5),
            percentile(&sorted, 0.99),
            final_error,
            batch.error_after
        )?;
    }
    Ok(())
}
