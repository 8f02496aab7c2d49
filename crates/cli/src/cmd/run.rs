//! `nlslam run`: one episode with the NL-SLAM agent; prints its outcome, metrics (the
//! evaluation crate's VLN-CE metric functions) and the per-step latency of the agent step.
//!
//! Same episode, seed and overrides ⇒ the same outcome and metrics (latencies vary).

use anyhow::{Context, bail};
use nlslam_agent::{TRACE_FORMAT, TraceFile};
use nlslam_config::Override;
use nlslam_eval::NlSlam;
use nlslam_eval::RunConfig;
use nlslam_rollout::GraphSource;
use nlslam_rollout::{EpisodeContext, FileWorld, Method, run_with_agent};
use nlslam_sim::Agent;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `nlslam run`.
#[derive(clap::Args)]
pub struct Args {
    /// The episode, as `FILE:ID` (an `instructions/*.jsonl` file and an episode id in it).
    #[arg(long)]
    pub episode: String,
    /// Write the per-step trace (format `nlslam-trace/1`, see the agent crate README) here.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Config override `KEY=VALUE` (repeatable): every key and alias `nlslam eval` takes.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Config file (JSON or TOML), the same files `nlslam eval --config` takes, applied before
    /// `--set`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Run seed (keys the simulator's and the agent's random streams with the episode id).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Folder of world files (default: `worlds/` beside the episode file's folder).
    #[arg(long)]
    pub worlds: Option<PathBuf>,
    /// Use the episode's gold inferred graph instead of parsing the instruction (diagnostics;
    /// the same as `--set graph=gold`).
    #[arg(long)]
    pub gold: bool,
    /// Write the true and the estimated (SLAM) trajectories in TUM format into this folder
    /// (`<id>.true.tum`, `<id>.est.tum`: `timestamp x y z qx qy qz qw`, one line per step,
    /// timestamp = step × 1 s), for `evo_ape tum DIR/<id>.true.tum DIR/<id>.est.tum`.
    #[arg(long, value_name = "DIR")]
    pub tum: Option<PathBuf>,
}

fn split_episode(spec: &str) -> anyhow::Result<(PathBuf, String)> {
    match spec.rsplit_once(':') {
        Some((f, id)) if !f.is_empty() && !id.is_empty() => Ok((PathBuf::from(f), id.to_string())),
        _ => bail!("--episode `{spec}`: expected FILE:ID"),
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    nlslam_solver::set_sequential();
    let (file, id) = split_episode(&args.episode)?;
    let overrides = args
        .set
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    // The same resolution and checks as `nlslam eval`: one schema, one alias list.
    let mut config = RunConfig::resolve(args.config.as_deref(), &overrides)?;
    if args.gold {
        config.eval.inferred_graph = GraphSource::Gold;
    }

    let episodes = nlslam_episodes::io::read_jsonl(&file)
        .with_context(|| format!("episode file {}", file.display()))?;
    let episode = episodes
        .iter()
        .find(|e| e.id == id)
        .with_context(|| format!("{}: no episode with id `{id}`", file.display()))?;
    let worlds_dir = match &args.worlds {
        Some(d) => d.clone(),
        None => super::eval::default_worlds(&file),
    };
    let world_path = worlds_dir.join(&episode.world);
    // The runner's world: the same scene, grids, landmarks and geodesic metric as `eval`.
    let world = FileWorld::load(&episode.world, &world_path, &config.eval.grid)?;

    let text = super::eval::load_text(&config)?;
    let method = NlSlam::new(&config, text.clone());
    // A trace records the true pose beside the estimate, so a traced run hands the agent the
    // truth; only the oracle navigator acts on it (the planner navigator never reads it).
    let privileged = method.privileges() || args.trace.is_some();
    let ctx = EpisodeContext::new(episode, &world, args.seed, privileged);
    let mut agent = method
        .build(&ctx)
        .with_context(|| format!("episode {id}"))?;
    if args.trace.is_some() {
        agent = agent.with_trace();
    }
    // The one episode loop, as `eval` runs it.
    let outcome = run_with_agent(
        episode,
        &world,
        &mut agent,
        config.episode_settings(),
        args.seed,
        privileged,
    )?;
    if let Some(line) = text.flush_encoder() {
        eprintln!("text encoder: {line}");
    }
    let m = &outcome.metrics;
    let path = outcome.rollout.path.clone();
    let called_stop = outcome.rollout.called_stop;
    let steps = outcome.rollout.steps();

    if let Some(out) = &args.trace {
        let trace = agent.take_trace().expect("trace requested");
        let doc = TraceFile {
            format: TRACE_FORMAT.into(),
            episode: episode.id.clone(),
            world: episode.world.clone(),
            seed: args.seed,
            instruction: episode.instruction.clone(),
            goal: episode.goal,
            reference_path: episode.reference_path.clone(),
            path: path.clone(),
            trace,
        };
        let text = serde_json::to_string(&doc)?;
        write_atomic(out, text.as_bytes())?;
    }

    if let Some(dir) = &args.tum {
        let (t, e) = nlslam_eval::write_tum(dir, &episode.id, &outcome.rollout)?;
        eprintln!("trajectories: {} {}", t.display(), e.display());
    }

    let mut lat = agent.latencies_us().to_vec();
    lat.sort_by(f64::total_cmp);
    let stats = agent.stats();
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "episode {} (world {}), seed {}: {} after {} steps ({})",
        episode.id,
        episode.world,
        args.seed,
        if called_stop { "stopped" } else { "step limit" },
        steps,
        if m.success { "success" } else { "failure" }
    )?;
    writeln!(
        out,
        "SR {:.0}  SPL {:.3}  OSR {:.0}  nDTW {:.3}  NE {:.2} m  TL {:.2} m  steps {}",
        f64::from(u8::from(m.success)),
        m.spl,
        f64::from(u8::from(m.oracle_success)),
        m.ndtw,
        m.ne_m,
        m.tl_m,
        m.steps
    )?;
    writeln!(
        out,
        "agent step latency: p50 {:.2} µs, p99 {:.2} µs, max {:.1} µs, mean {:.2} µs over {} steps",
        percentile(&lat, 0.5),
        percentile(&lat, 0.99),
        lat.last().copied().unwrap_or(f64::NAN),
        lat.iter().sum::<f64>() / lat.len().max(1) as f64,
        lat.len()
    )?;
    if let Some(ate) = outcome.rollout.ate_rmse_m() {
        writeln!(
            out,
            "ATE (RMSE of the SLAM position estimate, no alignment): {ate:.9} m over {} poses",
            outcome.rollout.estimate_pairs().len()
        )?;
    }
    let stages = agent.stage_times_ns();
    let total_ns: u64 = stages.iter().map(|(_, ns)| ns).sum();
    if total_ns > 0 {
        let per_step: Vec<String> = stages
            .iter()
            .map(|(name, ns)| {
                format!(
                    "{name} {:.2} ({:.0} %)",
                    *ns as f64 / 1e3 / steps.max(1) as f64,
                    100.0 * *ns as f64 / total_ns as f64
                )
            })
            .collect();
        writeln!(
            out,
            "agent stage latency, µs per step: {}",
            per_step.join(", ")
        )?;
    }
    writeln!(
        out,
        "associations: {} to inferred landmarks, {} to SLAM landmarks; {} targets drawn, {} distance fields, {} solver failures",
        stats.inferred_matches,
        stats.slam_matches,
        stats.targets_drawn,
        stats.fields_computed,
        stats.solver_failures
    )?;
    Ok(())
}

fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    nlslam_world::model::write_atomic(path, bytes)
        .with_context(|| format!("trace {}", path.display()))
}
