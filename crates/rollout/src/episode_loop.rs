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
use nlslam_sim::{Action, Agent, Geometry, Observation, Pose2, SimConfig, Simulator};
use std::time::Instant;

/// What one pass of the loop produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// Actions issued, in order (the final `Stop` included when the agent stopped).
    pub actions: Vec<Action>,
    /// True positions `[x_m, y_m]` (world frame): the start, then one per executed motion.
    pub path: Vec<Point>,
    /// True poses `T_world_robot`, one per entry of `path`.
    pub poses: Vec<Pose2>,
    /// The agent's own estimate of its pose after each `act` ([`Agent::estimated_pose`]): entry
    /// `k` estimates `poses[k]` (the pose of the `k`-th observation); `None` where the agent
    /// keeps no estimate. One per action, so a run that hit the step limit has no estimate
    /// of its last pose (the agent never observed it).
    pub estimated: Vec<Option<Pose2>>,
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

    /// The steps with an estimate: `(step index, estimated pose, true pose)`, in order.
    pub fn estimate_pairs(&self) -> Vec<(usize, Pose2, Pose2)> {
        self.estimated
            .iter()
            .zip(&self.poses)
            .enumerate()
            .filter_map(|(k, (e, t))| e.map(|e| (k, e, *t)))
            .collect()
    }

    /// The absolute trajectory error of the agent's estimate ([`ate_rmse_m`] over
    /// [`Rollout::estimate_pairs`]), `None` when the agent estimated nothing.
    pub fn ate_rmse_m(&self) -> Option<f64> {
        ate_rmse_m(self.estimate_pairs().iter().map(|&(_, e, t)| (e, t)))
    }
}

/// Absolute trajectory error, metres: the root mean square of the position errors
/// `‖p_est − p_true‖` over `(estimate, truth)` pose pairs, with no alignment (both are in the
/// world frame from the same start), as `evo_ape tum true est` computes it (translation part,
/// no `--align`). `None` for no pairs.
pub fn ate_rmse_m(pairs: impl IntoIterator<Item = (Pose2, Pose2)>) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (e, t) in pairs {
        sum += (e.x_m - t.x_m).powi(2) + (e.y_m - t.y_m).powi(2);
        n += 1;
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// The state of the loop between two steps: the latest observation, what was done so far.
/// [`roll_out`] drives it with an [`Agent`]; [`EpisodeRunner`] hands it to a caller that
/// chooses the actions itself (the Python environment), one [`LoopState::apply`] per action.
#[derive(Debug)]
pub struct LoopState {
    obs: Observation,
    max_steps: usize,
    actions: Vec<Action>,
    estimated: Vec<Option<Pose2>>,
    step_ns: Vec<u64>,
    simulator_ns: u64,
    called_stop: bool,
}

impl LoopState {
    /// The loop at the simulator's current pose: its first observation is taken here.
    pub fn new<G: Geometry + ?Sized>(sim: &mut Simulator<'_, G>, max_steps: usize) -> Self {
        LoopState {
            obs: sim.observe(),
            max_steps,
            actions: Vec::with_capacity(max_steps.min(1024)),
            estimated: Vec::with_capacity(max_steps.min(1024)),
            step_ns: Vec::with_capacity(max_steps.min(1024)),
            simulator_ns: 0,
            called_stop: false,
        }
    }

    /// The observation the next action answers.
    pub fn observation(&self) -> &Observation {
        &self.obs
    }

    /// Whether the episode is over: `Stop` was issued or the step limit reached.
    pub fn is_done(&self) -> bool {
        self.called_stop || self.actions.len() >= self.max_steps
    }

    /// Whether the agent said `Stop`.
    pub fn called_stop(&self) -> bool {
        self.called_stop
    }

    /// Actions issued so far (the final `Stop` included).
    pub fn steps(&self) -> usize {
        self.actions.len()
    }

    /// The step limit.
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// Records `action` (decided in `act_ns`, with the deciding agent's pose estimate) and,
    /// unless it is `Stop`, executes it: the next observation replaces the current one.
    /// Does nothing once the episode is over ([`LoopState::is_done`]).
    pub fn apply<G: Geometry + ?Sized>(
        &mut self,
        sim: &mut Simulator<'_, G>,
        action: Action,
        act_ns: u64,
        estimate: Option<Pose2>,
    ) {
        if self.is_done() {
            return;
        }
        self.step_ns.push(act_ns);
        self.actions.push(action);
        self.estimated.push(estimate);
        if action == Action::Stop {
            self.called_stop = true;
            return;
        }
        let t = Instant::now();
        self.obs = sim.step(action);
        self.simulator_ns += elapsed_ns(t);
    }

    /// What the loop produced, the true path read from `sim`.
    pub fn finish<G: Geometry + ?Sized>(self, sim: &Simulator<'_, G>) -> Rollout {
        let traj = sim.trajectory();
        Rollout {
            actions: self.actions,
            path: traj.iter().map(|p| p.position()).collect(),
            poses: traj.to_vec(),
            estimated: self.estimated,
            called_stop: self.called_stop,
            step_ns: self.step_ns,
            simulator_ns: self.simulator_ns,
        }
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
    let mut state = LoopState::new(sim, max_steps);
    drive(sim, &mut state, agent, privileged);
    state.finish(sim)
}

/// The loop itself: `agent` acts on `state`'s observation until the episode is over.
fn drive<G: Geometry + ?Sized>(
    sim: &mut Simulator<'_, G>,
    state: &mut LoopState,
    agent: &mut dyn Agent,
    privileged: bool,
) {
    while !state.is_done() {
        let t = Instant::now();
        if privileged {
            agent.observe_truth(sim.truth());
        }
        let action = agent.act(state.observation());
        let act_ns = elapsed_ns(t);
        state.apply(sim, action, act_ns, agent.estimated_pose());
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

/// One episode as the benchmark defines it, advanced step by step: the seeded simulator at
/// the episode's start, the goal's geodesic field, the [`LoopState`], and the VLN-CE metrics
/// at the end. [`run_episode`] and [`run_with_agent`] drive it with an agent through the one
/// loop ([`EpisodeRunner::run_agent`]); a caller that picks the actions itself (the Python
/// environment) calls [`EpisodeRunner::step`].
///
/// A runner is `Send`: the Python package's vectorised environment steps many of them at once
/// on a thread pool (each draws only from its own episode's streams, so the thread that steps
/// it changes nothing).
pub struct EpisodeRunner<'a> {
    episode: &'a Episode,
    world: &'a dyn EnvWorld,
    sim: Simulator<'a, dyn Geometry + Sync + 'a>,
    geodesic: GeodesicFn<'a>,
    geodesic_ns: u64,
    state: LoopState,
    metrics: MetricsConfig,
    run_seed: u64,
}

impl<'a> EpisodeRunner<'a> {
    /// The episode at its start, seeded by `run_seed` (the simulator's streams are keyed by
    /// the run seed and the episode id): its first observation is taken. An episode whose
    /// start or goal is unusable is an [`InvalidEpisode`].
    pub fn start(
        episode: &'a Episode,
        world: &'a dyn EnvWorld,
        settings: EpisodeSettings<'_>,
        run_seed: u64,
    ) -> Result<Self, InvalidEpisode> {
        let invalid = |reason: String| InvalidEpisode {
            episode: episode.id.clone(),
            reason,
        };
        let Pose2 {
            x_m,
            y_m,
            theta_rad,
        } = episode.start;
        let start = Isometry2::new(Vector2::new(x_m, y_m), theta_rad);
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
        // The goal's geodesic field before the agent moves: an unreachable goal is the
        // dataset's fault, found before any step is spent on it. (Its time is booked under
        // metrics.)
        let t_geodesic = Instant::now();
        let geodesic: GeodesicFn<'a> = world
            .geodesic_to(episode.goal)
            .map_err(|e| invalid(format!("goal {:?}: {e}", episode.goal)))?;
        let geodesic_ns = elapsed_ns(t_geodesic);
        let state = LoopState::new(&mut sim, settings.max_steps);
        Ok(EpisodeRunner {
            episode,
            world,
            sim,
            geodesic,
            geodesic_ns,
            state,
            metrics: settings.metrics.clone(),
            run_seed,
        })
    }

    /// What a method is given to build its agent (the ground truth only when `privileged`).
    pub fn context(&self, privileged: bool) -> EpisodeContext<'a> {
        EpisodeContext::new(self.episode, self.world, self.run_seed, privileged)
    }

    /// The episode.
    pub fn episode(&self) -> &'a Episode {
        self.episode
    }

    /// The observation the next action answers (the robot's view only).
    pub fn observation(&self) -> &Observation {
        self.state.observation()
    }

    /// The ground truth behind [`EpisodeRunner::observation`] (for privileged agents and
    /// diagnostics; never part of the observation).
    pub fn truth(&self) -> &nlslam_sim::Truth {
        self.sim.truth()
    }

    /// The loop's state (steps taken, whether it is over).
    pub fn state(&self) -> &LoopState {
        &self.state
    }

    /// The true poses `T_world_robot` so far: the start, then one per motion.
    pub fn true_poses(&self) -> Vec<Pose2> {
        self.sim.trajectory().to_vec()
    }

    /// Executes `action` (see [`LoopState::apply`]); `estimate` is the deciding agent's pose
    /// estimate, when it has one.
    pub fn step(&mut self, action: Action, act_ns: u64, estimate: Option<Pose2>) {
        self.state.apply(&mut self.sim, action, act_ns, estimate);
    }

    /// Runs `agent` through the one loop until the episode is over.
    pub fn run_agent(&mut self, agent: &mut dyn Agent, privileged: bool) {
        drive(&mut self.sim, &mut self.state, agent, privileged);
    }

    /// The rollout so far and its VLN-CE metrics (an episode cut short counts as it stands:
    /// not stopped). Returns the rollout, the metrics and the nanoseconds the metrics took
    /// (the goal's geodesic field included).
    pub fn finish(self) -> Result<(Rollout, EpisodeMetrics, u64), InvalidEpisode> {
        let rollout = self.state.finish(&self.sim);
        let t = Instant::now();
        let metrics = episode_metrics(
            Trajectory {
                path: &rollout.path,
                called_stop: rollout.called_stop,
                steps: rollout.steps(),
            },
            &self.episode.reference_path,
            &*self.geodesic,
            &self.metrics,
        )
        .map_err(|e| InvalidEpisode {
            episode: self.episode.id.clone(),
            reason: format!("metrics: {e}"),
        })?;
        let metrics_ns = elapsed_ns(t) + self.geodesic_ns;
        Ok((rollout, metrics, metrics_ns))
    }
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
    let mut runner = EpisodeRunner::start(episode, world, settings, run_seed)?;
    let ctx = runner.context(privileged);
    let (mut slot, setup_failure) = match build(&ctx) {
        Ok(slot) => (slot, None),
        Err(e) => (AgentSlot::Owned(Box::new(StopAgent)), Some(e)),
    };
    let agent: &mut dyn Agent = match &mut slot {
        AgentSlot::Owned(a) => a.as_mut(),
        AgentSlot::Borrowed(a) => *a,
    };
    let setup_ns = elapsed_ns(t0).saturating_sub(runner.geodesic_ns);
    runner.run_agent(agent, privileged);
    let agent_stages_ns = if setup_failure.is_some() {
        Vec::new()
    } else {
        agent.stage_times_ns()
    };
    drop(slot);
    let (rollout, metrics, metrics_ns) = runner.finish()?;
    Ok(EpisodeOutcome {
        rollout,
        metrics,
        setup_failure,
        setup_ns,
        metrics_ns,
        agent_stages_ns,
    })
}

/// A runner moves between threads (checked at compile time).
const _: fn() = || {
    fn is_send<T: Send>() {}
    is_send::<EpisodeRunner<'static>>();
};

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
