//! `nlslam sim`: run the simulator on a fixed action sequence and print the trajectory,
//! odometry and detections as JSON (format `nlslam-sim-output/2`).
//!
//! Same world, seed, episode id, actions, start and overrides ⇒ byte-identical output.

use anyhow::Context;
use nalgebra::{Isometry2, Vector2};
use nlslam_config::Override;
use nlslam_sim::{Action, Observation, Pose2, SimConfig, Simulator};
use nlslam_world::{Scene, World};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Arguments of `nlslam sim`.
#[derive(clap::Args)]
pub struct Args {
    /// World file (`nlslam-world/1` JSON).
    #[arg(long)]
    pub world: PathBuf,
    /// Run seed: with the episode id it keys the actuation, odometry and detector streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episode id (the second key of the random streams).
    #[arg(long, default_value = "sim")]
    pub episode: String,
    /// Whitespace-separated actions: forward, turn_left, turn_right, stop.
    #[arg(long, allow_hyphen_values = true)]
    pub actions: String,
    /// Start pose `x,y,theta` (metres, metres, radians; world frame). Without it: the centroid
    /// of the first room that holds it and is free, else the first free doorway, else the
    /// free point nearest the world's centre, heading 0 (see `nlslam_sim::default_start`).
    #[arg(long, allow_hyphen_values = true)]
    pub start: Option<String>,
    /// Config override `KEY=VALUE` (repeatable), keys `sim.robot.*`, `sim.odometry.*`,
    /// `sim.detector.*`, e.g. `sim.detector.mode=oracle`, `sim.detector.fov_deg=120`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Config file (JSON or TOML) with a `[sim]` section, applied before `--set`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write the JSON here (atomically) instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The configuration tree as users address it (`sim.detector.fov_deg`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Root {
    sim: SimConfig,
}

/// The output document.
#[derive(Serialize)]
struct SimOutput<'a> {
    format: &'static str,
    world: &'a str,
    seed: u64,
    episode: &'a str,
    config_fingerprint: String,
    config: &'a SimConfig,
    /// `"given"` or `"default"`.
    start_source: &'static str,
    /// True poses `T_world_robot` (`[x_m, y_m, theta_rad]`): the start, then after each action.
    trajectory: Vec<Pose2>,
    /// One record per observation: step 0 (before any action), then one per action.
    steps: Vec<StepRecord>,
}

#[derive(Serialize)]
struct StepRecord {
    /// The action that led to this observation (`null` at step 0).
    action: Option<Action>,
    #[serde(flatten)]
    observation: Observation,
    /// The ground truth behind the observation (the true pose; the object id of each
    /// detection, `null` for a false positive): the simulator's, never the agent's.
    true_pose: Pose2,
    truth_ids: Vec<Option<u32>>,
}

fn parse_start(text: &str) -> anyhow::Result<Isometry2<f64>> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        anyhow::bail!("--start {text:?}: expected x,y,theta (metres, metres, radians)");
    }
    let mut v = [0.0; 3];
    for (k, (p, name)) in parts.iter().zip(["x", "y", "theta"]).enumerate() {
        v[k] = p
            .parse::<f64>()
            .map_err(|_| anyhow::anyhow!("--start: `{name}` = {p:?} is not a number"))?;
    }
    Ok(Isometry2::new(Vector2::new(v[0], v[1]), v[2]))
}

/// The output as JSON text: one top-level key per line in declaration order, and one line
/// per trajectory pose and per step record (compact inside), so that long runs stay readable
/// and diffable.
fn layout(output: &SimOutput) -> anyhow::Result<String> {
    use serde_json::to_string as compact;
    let fields: [(&str, String); 8] = [
        ("format", compact(output.format)?),
        ("world", compact(output.world)?),
        ("seed", compact(&output.seed)?),
        ("episode", compact(output.episode)?),
        ("config_fingerprint", compact(&output.config_fingerprint)?),
        ("config", compact(output.config)?),
        ("start_source", compact(output.start_source)?),
        ("trajectory", lines(&output.trajectory)?),
    ];
    let mut text = String::from("{\n");
    for (key, value) in fields {
        text.push_str(&format!("  \"{key}\": {value},\n"));
    }
    text.push_str(&format!("  \"steps\": {}\n}}\n", lines(&output.steps)?));
    Ok(text)
}

/// A JSON array with one compact item per line.
fn lines<T: Serialize>(items: &[T]) -> anyhow::Result<String> {
    let mut text = String::from("[\n");
    for (k, item) in items.iter().enumerate() {
        text.push_str("    ");
        text.push_str(&serde_json::to_string(item)?);
        text.push_str(if k + 1 < items.len() { ",\n" } else { "\n" });
    }
    text.push_str("  ]");
    Ok(text)
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let actions = nlslam_sim::parse_actions(&args.actions)?;
    let mut root = Root::default();
    if let Some(path) = &args.config {
        root = nlslam_config::load_file(path, &root)?;
    }
    let overrides = args
        .set
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    let root: Root = nlslam_config::apply(&root, &overrides, &[])?;
    let config = root.sim;
    config.validate()?;

    // The world error's message already names the file and the cause; chaining its source
    // as well would print the cause twice.
    let world = World::load(&args.world).map_err(|e| anyhow::anyhow!("{e}"))?;
    let scene = Scene::new(&world);
    let (start, start_source) = match &args.start {
        Some(s) => (parse_start(s)?, "given"),
        None => (
            nlslam_sim::default_start(&world, &scene, config.robot.radius_m)
                .with_context(|| args.world.display().to_string())?,
            "default",
        ),
    };
    let mut sim = Simulator::new(&world, &scene, start, &config, args.seed, &args.episode)?;

    let mut steps = Vec::with_capacity(actions.len() + 1);
    let record = |action, observation, sim: &Simulator<'_, Scene>| StepRecord {
        action,
        observation,
        true_pose: sim.truth().pose,
        truth_ids: sim.truth().detections.clone(),
    };
    let first = sim.observe();
    steps.push(record(None, first, &sim));
    for &a in &actions {
        let o = sim.step(a);
        steps.push(record(Some(a), o, &sim));
    }
    let output = SimOutput {
        format: "nlslam-sim-output/2",
        world: &world.name,
        seed: args.seed,
        episode: &args.episode,
        config_fingerprint: nlslam_config::fingerprint(&config),
        config: &config,
        start_source,
        trajectory: sim.trajectory().to_vec(),
        steps,
    };
    let text = layout(&output)?;
    match &args.out {
        Some(path) => nlslam_world::model::write_atomic(path, text.as_bytes())?,
        None => {
            use std::io::Write;
            std::io::stdout()
                .lock()
                .write_all(text.as_bytes())
                .context("writing standard output")?;
        }
    }
    Ok(())
}
