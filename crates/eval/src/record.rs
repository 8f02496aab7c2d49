//! The per-episode lines of a run: `episodes.jsonl` (deterministic) and `timings.jsonl`
//! (wall-clock, kept apart so that `episodes.jsonl` is byte-identical across thread counts).

use crate::metrics::{EpisodeMetrics, Point};
use serde::{Deserialize, Serialize};

/// Why an episode failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// The agent never called `Stop` within the step limit.
    StepLimit,
    /// The agent stopped farther than the success distance from the goal and was never within
    /// it (it never found the goal).
    StoppedFar,
    /// The agent came within the success distance at some step but stopped elsewhere (the
    /// SR–OSR gap of the paper).
    PassedGoal,
    /// The method could not build its agent for the episode (e.g. the instruction did not
    /// parse); the robot stayed at the start.
    AgentSetup,
}

/// One line of `episodes.jsonl`: the outcome and metrics of one episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeRecord {
    /// Position of the episode in its episode file (0-based): the sort key of the file.
    pub index: usize,
    /// Episode id.
    pub id: String,
    /// Success at the configured success distance (3.0 m by default).
    pub success: bool,
    /// Oracle success at the same distance.
    pub oracle_success: bool,
    /// SPL.
    pub spl: f64,
    /// nDTW.
    pub ndtw: f64,
    /// SDTW.
    pub sdtw: f64,
    /// Navigation error (geodesic), metres.
    pub ne: f64,
    /// Trajectory length (Euclidean), metres.
    pub tl: f64,
    /// Actions issued, the final `Stop` included.
    pub steps: usize,
    /// Geodesic start-to-goal distance `d0`, metres.
    pub shortest_path_length: f64,
    /// Success at the strict distance (1.0 m by default).
    pub success_1m: bool,
    /// SPL at the strict distance.
    pub spl_1m: f64,
    /// The agent's true positions: the start, then one per executed motion action (world, m).
    pub path: Vec<Point>,
    /// The episode's reference path (world, m).
    pub reference_path: Vec<Point>,
    /// The goal position (world, m).
    pub goal: Point,
    /// Why the episode failed; `null` on success.
    pub failure: Option<Failure>,
}

impl EpisodeRecord {
    /// Assemble a record from an episode's metrics and paths.
    pub fn new(
        index: usize,
        id: &str,
        m: &EpisodeMetrics,
        called_stop: bool,
        path: Vec<Point>,
        reference_path: Vec<Point>,
        goal: Point,
    ) -> Self {
        let failure = if m.success {
            None
        } else if !called_stop {
            Some(Failure::StepLimit)
        } else if m.oracle_success {
            Some(Failure::PassedGoal)
        } else {
            Some(Failure::StoppedFar)
        };
        EpisodeRecord {
            index,
            id: id.to_string(),
            success: m.success,
            oracle_success: m.oracle_success,
            spl: m.spl,
            ndtw: m.ndtw,
            sdtw: m.sdtw,
            ne: m.ne_m,
            tl: m.tl_m,
            steps: m.steps,
            shortest_path_length: m.shortest_path_length_m,
            success_1m: m.success_strict,
            spl_1m: m.spl_strict,
            path,
            reference_path,
            goal,
            failure,
        }
    }

    /// An all-zero record with the given id (for tests and fixtures).
    pub fn placeholder(id: &str) -> Self {
        EpisodeRecord {
            index: 0,
            id: id.to_string(),
            success: false,
            oracle_success: false,
            spl: 0.0,
            ndtw: 0.0,
            sdtw: 0.0,
            ne: 0.0,
            tl: 0.0,
            steps: 0,
            shortest_path_length: 0.0,
            success_1m: false,
            spl_1m: 0.0,
            path: Vec::new(),
            reference_path: Vec::new(),
            goal: [0.0, 0.0],
            failure: None,
        }
    }
}

/// One line of `timings.jsonl`: wall-clock measurements of one episode (not deterministic).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingRecord {
    /// Position of the episode in its episode file.
    pub index: usize,
    /// Episode id.
    pub id: String,
    /// Whole episode (set-up, loop, metrics), microseconds.
    pub episode_us: u64,
    /// Time of each `Agent::act` call, microseconds, in step order.
    pub step_us: Vec<u64>,
}
