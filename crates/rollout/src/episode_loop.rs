//! The episode loop, written once: observe → act → step until the agent says `Stop` or the step
//! limit is reached ([`roll_out`]), and around it the episode as the benchmark defines it
//! ([`run_episode`], [`run_with_agent`]): the seeded simulator at the episode's start, the
//! agent, the loop, then the VLN-CE metrics on the true trajectory.
//!
//! Who calls it: `nlslam eval` / `benchmark` / `sweep` (through the evaluation crate's parallel
//! runner), `nlslam run`, and the agent's and the baselines' own tests.
//!
//! An episode that cannot be run as written (its start puts the robot inside an obstacle, its
//! goal is unreachable, its reference path is unusable) is an [`InvalidEpisode`]: a dataset
//! bug, reported with its reason and kept out of the metrics by the caller, never turned into
//! a silent failure. An episode whose *agent* cannot be built ([`SetupError`]) is run with an
//! agent that stops at once and counts as a failure of the method.

use crate::method::{EpisodeContext, Method, SetupError};
use crate::metrics::{EpisodeMetrics, MetricsConfig, Point, Trajectory, episode_metrics};
use crate::world::{EnvWorld, GeodesicFn};
use nalgebra::{Isometry2, Vector2};
use nlslam_episodes::Episode;
use nlslam_sim::{Action, Agent, Geometry, Observation, SimConfig, Simulator};
use std::time::Instant;

/// What one pass of the loop produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// Actions issued, in order (the final `Stop` included when the agent stopped).
    pub actions: Vec<Action>,
    /// True positions `[x_m, y_m]` (world frame): the start, then one per executed motion.
    pub path: Vec<Point>,
    /// Whether the agent said `Stop` (false: the step limit ended the episode).
    pub called_stop: bool,
    /// Wall-clock time of each `act` call, nanoseconds (not deterministic).
    pub step_ns: Vec<u64>,
    /// Wall-clock time spent in `Simulator::step`, nanoseconds (not deterministic).
    pub simulator_ns: u64,
}

impl Rollout {
    /// Actions issued, the final `Stop` included.
    pub fn steps(&self) -> usize {
        self.actions.len()
    }

    /// Euclidean distance from the final true position to `p`, metres.
    pub fn final_distance(&self, p: Point) -> f64 {
        self.path
            .last()
            .map_or(f64::INFINITY, |e| (e[0] - p[0]).hypot(e[1] - p[1]))
    }
}

/// Runs `agent` in `sim` for at most `max_steps` actions (the final `Stop` counts as one).
/// The only observe–act–step loop of the workspace.
pub fn roll_out<G: Geometry + ?Sized>(
    sim: &mut Simulator<'_, G>,
    agent: &mut dyn Agent,
    max_steps: usize,
    privileged: bool,
) -> Rollout {
    let mut obs: Observation = sim.observe();
    let mut actions = Vec::with_capacity(max_steps.min(1024));
    let mut step_ns = Vec::with_capacity(max_steps.min(1024));
    let mut simulator_ns = 0u64;
    let mut called_stop = false;
    while actions.len() < max_steps {
        let t = Instant::now();
        if privileged {
            agent.observe_truth(sim.truth());
        }
        let action = agent.act(&obs);
        step_ns.push(elapsed_ns(t));
        actions.push(action);
        if action == Action::Stop {
            called_stop = true;
            break;
        }
        let t = Instant::now();
        obs = sim.step(action);
        simulator_ns += elapsed_ns(t);
    }
    let path = sim.trajectory().iter().map(|p| p.position()).collect();
    Rollout {
        actions,
        path,
        called_stop,
        step_ns,
        simulator_ns,
    }
}

/// Settings of one episode: the simulator, the step limit and the metric thresholds.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeSettings<'a> {
    /// The simulator (robot, odometry, detector).
    pub sim: &'a SimConfig,
    /// Step limit (actions, the final `Stop` included). VLN-CE: 500.
    pub max_steps: usize,
    /// Success distances and the nDTW threshold.
    pub metrics: &'a MetricsConfig,
}

/// An episode that cannot be run as written: a dataset bug, not a method's failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("episode `{episode}` is invalid: {reason}")]
pub struct InvalidEpisode {
    /// Episode id.
    pub episode: String,
    /// Why (start pose, goal, reference path).
    pub reason: String,
}

/// Everything one episode produced.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeOutcome {
    /// The loop's output (actions, true path, timings).
    pub rollout: Rollout,
    /// The VLN-CE metrics of the true path.
    pub metrics: EpisodeMetrics,
    /// Set when the method could not build its agent: the robot stayed at the start.
    pub setup_failure: Option<SetupError>,
    /// Wall-clock nanoseconds to build the simulator and the agent.
    pub setup_ns: u64,
    /// Wall-clock nanoseconds to compute the metrics.
    pub metrics_ns: u64,
    /// The agent's own stage times ([`Agent::stage_times_ns`]), nanoseconds.
    pub agent_stages_ns: Vec<(&'static str, u64)>,
}

/// Run `episode` of `world` with `method`, seeded by `run_seed`.
pub fn run_episode(
    episode: &Episode,
    world: &dyn EnvWorld,
    method: &dyn Method,
    settings: EpisodeSettings<'_>,
    run_seed: u64,
) -> Result<EpisodeOutcome, InvalidEpisode> {
    run_built(
        episode,
        world,
        settings,
        run_seed,
        method.privileges(),
        |ctx| method.agent(ctx).map(AgentSlot::Owned),
    )
}

/// Run `episode` of `world` with an agent the caller built (and keeps, to read its trace or
/// statistics afterwards), seeded by `run_seed`; `privileged` as the agent's method declares
/// ([`Method::privileges`]): whether the agent receives the ground truth each step.
pub fn run_with_agent(
    episode: &Episode,
    world: &dyn EnvWorld,
    agent: &mut dyn Agent,
    settings: EpisodeSettings<'_>,
    run_seed: u64,
    privileged: bool,
) -> Result<EpisodeOutcome, InvalidEpisode> {
    run_built(episode, world, settings, run_seed, privileged, |_| {
        Ok(AgentSlot::Borrowed(agent))
    })
}

enum AgentSlot<'a, 'b> {
    Owned(Box<dyn Agent + 'a>),
    Borrowed(&'b mut dyn Agent),
}

fn run_built<'a, 'b>(
    episode: &'a Episode,
    world: &'a dyn EnvWorld,
    settings: EpisodeSettings<'_>,
    run_seed: u64,
    privileged: bool,
    build: impl FnOnce(&EpisodeContext<'a>) -> Result<AgentSlot<'a, 'b>, SetupError>,
) -> Result<EpisodeOutcome, InvalidEpisode> {
    let t0 = Instant::now();
    let invalid = |reason: String| InvalidEpisode {
        episode: episode.id.clone(),
        reason,
    };
    let [x, y, theta] = episode.start;
    let start = Isometry2::new(Vector2::new(x, y), theta);
    let mut sim = Simulator::from_parts(
        world.geometry(),
        world.landmarks().to_vec(),
        world.vocabulary(),
        start,
        settings.sim,
        run_seed,
        &episode.id,
    )
    .map_err(|e| invalid(e.to_string()))?;
    // The goal's geodesic field before the agent moves: an unreachable goal is the dataset's
    // fault, found before any step is spent on it. (Its time is booked under metrics.)
    let t_geodesic = Instant::now();
    let geodesic: GeodesicFn<'_> = world
        .geodesic_to(episode.goal)
        .map_err(|e| invalid(format!("goal {:?}: {e}", episode.goal)))?;
    let geodesic_ns = elapsed_ns(t_geodesic);
    let ctx = EpisodeContext::new(episode, world, run_seed, privileged);
    let (mut slot, setup_failure) = match build(&ctx) {
        Ok(slot) => (slot, None),
        Err(e) => (AgentSlot::Owned(Box::new(StopAgent)), Some(e)),
    };
    let agent: &mut dyn Agent = match &mut slot {
        AgentSlot::Owned(a) => a.as_mut(),
        AgentSlot::Borrowed(a) => *a,
    };
    let setup_ns = elapsed_ns(t0).saturating_sub(geodesic_ns);
    let rollout = roll_out(&mut sim, agent, settings.max_steps, privileged);
    let agent_stages_ns = if setup_failure.is_some() {
        Vec::new()
    } else {
        agent.stage_times_ns()
    };
    drop(slot);
    let t = Instant::now();
    let metrics = episode_metrics(
        Trajectory {
            path: &rollout.path,
            called_stop: rollout.called_stop,
            steps: rollout.steps(),
        },
        &episode.reference_path,
        &*geodesic,
        settings.metrics,
    )
    .map_err(|e| invalid(format!("metrics: {e}")))?;
    let metrics_ns = elapsed_ns(t) + geodesic_ns;
    Ok(EpisodeOutcome {
        rollout,
        metrics,
        setup_failure,
        setup_ns,
        metrics_ns,
        agent_stages_ns,
    })
}

/// Nanoseconds since `t` (saturating at `u64::MAX`, about 584 years).
pub fn elapsed_ns(t: Instant) -> u64 {
    u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// Stands in for an agent that could not be built: stops at once.
struct StopAgent;

impl Agent for StopAgent {
    fn act(&mut self, _: &Observation) -> Action {
        Action::Stop
    }
}
