//! `nlslam run`: one episode with the NL-SLAM agent; prints its outcome, metrics (the
//! evaluation crate's VLN-CE metric functions) and the per-step latency of the agent step.
//!
//! Same episode, seed and overrides ⇒ the same outcome and metrics (latencies vary).

use anyhow::{Context, bail};
use nalgebra::{Isometry2, Vector2};
use nlslam_agent::{AgentConfig, NlSlamAgent, TRACE_FORMAT, TraceFile};
use nlslam_config::Override;
use nlslam_eval::env::FileWorld;
use nlslam_eval::{EnvWorld, EvalConfig, Trajectory, episode_metrics};
use nlslam_sim::{Action, Agent, SimConfig, Simulator};
use serde::{Deserialize, Serialize};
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
    /// Config override `KEY=VALUE` (repeatable): `agent.*`, `sim.*`, `eval.*`, and the aliases
    /// `alpha`, `uncertainty`, `similarity_threshold`, `association`, `navigator`, `detector`,
    /// `max_steps`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Config file (JSON or TOML) with `agent`, `sim`, `eval` sections, applied before `--set`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Run seed (keys the simulator's and the agent's random streams with the episode id).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Folder of world files (default: `worlds/` beside the episode file's folder).
    #[arg(long)]
    pub worlds: Option<PathBuf>,
    /// Use the episode's gold inferred graph instead of parsing the instruction (diagnostics).
    #[arg(long)]
    pub gold: bool,
}

/// The configuration tree of `nlslam run`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSettings {
    /// The agent.
    pub agent: AgentConfig,
    /// The simulator.
    pub sim: SimConfig,
    /// Step limit, metric thresholds and the metrics' grid.
    pub eval: EvalConfig,
}

/// Short names for the most used keys.
pub const ALIASES: &[(&str, &str)] = &[
    ("alpha", "agent.alpha"),
    ("uncertainty", "agent.uncertainty"),
    ("similarity_threshold", "agent.similarity_threshold"),
    ("association", "agent.association"),
    ("navigator", "agent.navigator"),
    ("detector", "sim.detector.mode"),
    ("max_steps", "eval.max_steps"),
];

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
    let base = match &args.config {
        Some(p) => nlslam_config::load_file(p, &RunSettings::default())?,
        None => RunSettings::default(),
    };
    let mut settings: RunSettings = nlslam_config::apply(&base, &overrides, ALIASES)?;
    // The navigator turns by the simulator's step, and the agent gives up with the runner.
    settings.agent.navigation.turn_step_deg = settings.sim.robot.turn_deg;
    settings.agent.max_steps = settings.agent.max_steps.min(settings.eval.max_steps);
    settings.agent.validate()?;

    let episodes = nlslam_episodes::io::read_jsonl(&file)
        .with_context(|| format!("episode file {}", file.display()))?;
    let episode = episodes
        .iter()
        .find(|e| e.id == id)
        .with_context(|| format!("{}: no episode with id `{id}`", file.display()))?;
    let worlds_dir = match &args.worlds {
        Some(d) => d.clone(),
        None => file
            .parent()
            .map(|p| p.join("..").join("worlds"))
            .unwrap_or_else(|| PathBuf::from("worlds")),
    };
    let world_path = worlds_dir.join(&episode.world);
    let mut grid_cfg = settings.eval.grid.clone();
    grid_cfg.robot_radius_m = settings.sim.robot.radius_m;
    // The runner's world: the same scene, grids, landmarks and geodesic metric as `eval`.
    let world = FileWorld::load(&episode.world, &world_path, &grid_cfg)?;

    let spec = if args.gold {
        episode.gold.clone()
    } else {
        nlslam_language::parse(&episode.instruction)
            .with_context(|| format!("episode {id}: instruction"))?
            .graph
    };
    let mut agent = NlSlamAgent::new(
        settings.agent.clone(),
        spec,
        episode.start,
        world.nav_grid(),
        args.seed,
        &episode.id,
    )
    .with_context(|| format!("episode {id}"))?;
    if args.trace.is_some() {
        agent = agent.with_trace();
    }
    let [x, y, th] = episode.start;
    let start = Isometry2::new(Vector2::new(x, y), th);
    let mut sim = Simulator::from_parts(
        world.geometry(),
        world.landmarks().to_vec(),
        world.vocabulary(),
        start,
        &settings.sim,
        args.seed,
        &episode.id,
    )
    .with_context(|| format!("episode {id}: start"))?;

    let mut obs = sim.observe();
    let mut steps = 0;
    let mut called_stop = false;
    while steps < settings.eval.max_steps {
        let a = agent.act(&obs);
        steps += 1;
        if a == Action::Stop {
            called_stop = true;
            break;
        }
        obs = sim.step(a);
    }
    let path: Vec<[f64; 2]> = sim.trajectory().iter().map(|p| [p.x_m, p.y_m]).collect();

    let geodesic = world
        .geodesic_to(episode.goal)
        .with_context(|| format!("episode {id}: goal"))?;
    let m = episode_metrics(
        Trajectory {
            path: &path,
            called_stop,
            steps,
        },
        &episode.reference_path,
        &*geodesic,
        &settings.eval.metrics,
    )
    .with_context(|| format!("episode {id}: metrics"))?;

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
