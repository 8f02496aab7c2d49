//! The per-episode lines of a run: `episodes.jsonl` (deterministic) and `timings.jsonl`
//! (wall-clock, kept apart so that `episodes.jsonl` is byte-identical across thread counts).

use nlslam_episodes::Episode;
use nlslam_rollout::{EpisodeMetrics, Point};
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
    /// The episode cannot be run as written (start inside an obstacle, unreachable goal,
    /// unusable reference path): a dataset bug, left out of every metric and counted apart
    /// (`invalid_reason` says why).
    InvalidEpisode,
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
    /// Why the episode is invalid (only with `failure: invalid_episode`; absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub invalid_reason: Option<String>,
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
            invalid_reason: None,
        }
    }

    /// The record of an episode that cannot be run as written, with the reason.
    pub fn invalid(index: usize, episode: &Episode, reason: &str) -> Self {
        let mut r = Self::placeholder(&episode.id);
        r.index = index;
        r.reference_path = episode.reference_path.clone();
        r.goal = episode.goal;
        r.failure = Some(Failure::InvalidEpisode);
        r.invalid_reason = Some(reason.to_string());
        r
    }

    /// Whether this is the record of an invalid episode (left out of the metrics).
    pub fn is_invalid(&self) -> bool {
        self.failure == Some(Failure::InvalidEpisode)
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
            invalid_reason: None,
        }
    }
}

/// One line of `timings.jsonl`: wall-clock measurements of one episode (not deterministic).
///
/// Written with nanosecond fields (`episode_ns`, `step_ns`, `stages_ns`). Lines of the
/// earlier microsecond format (`episode_us`, `step_us`, no stages) are still read, converted
/// to nanoseconds, so that a run directory made before the change resumes and merges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TimingWire")]
pub struct TimingRecord {
    /// Position of the episode in its episode file.
    pub index: usize,
    /// Episode id.
    pub id: String,
    /// Whole episode (set-up, loop, metrics), nanoseconds.
    pub episode_ns: u64,
    /// Time of each `Agent::act` call, nanoseconds, in step order.
    pub step_ns: Vec<u64>,
    /// Wall-clock time per stage, nanoseconds summed over the episode, as `[name, ns]` pairs in
    /// profile order: the runner's `setup` and `simulator`, the agent's own stages
    /// ([`nlslam_sim::Agent::stage_times_ns`]; `agent` — the sum of `step_ns` — when it reports
    /// none), then the runner's `metrics`. Empty in lines of the old format.
    #[serde(default)]
    pub stages_ns: Vec<(String, u64)>,
}

/// Either format of a `timings.jsonl` line, as read.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TimingWire {
    index: usize,
    id: String,
    episode_ns: Option<u64>,
    step_ns: Option<Vec<u64>>,
    #[serde(default)]
    stages_ns: Vec<(String, u64)>,
    episode_us: Option<u64>,
    step_us: Option<Vec<u64>>,
}

/// Nanoseconds per microsecond.
const NS_PER_US: u64 = 1_000;

impl TryFrom<TimingWire> for TimingRecord {
    type Error = String;
    fn try_from(w: TimingWire) -> Result<Self, String> {
        let episode_ns = match (w.episode_ns, w.episode_us) {
            (Some(ns), None) => ns,
            (None, Some(us)) => us.saturating_mul(NS_PER_US),
            _ => return Err("expected exactly one of `episode_ns` and `episode_us`".into()),
        };
        let step_ns = match (w.step_ns, w.step_us) {
            (Some(ns), None) => ns,
            (None, Some(us)) => us
                .into_iter()
                .map(|u| u.saturating_mul(NS_PER_US))
                .collect(),
            _ => return Err("expected exactly one of `step_ns` and `step_us`".into()),
        };
        Ok(TimingRecord {
            index: w.index,
            id: w.id,
            episode_ns,
            step_ns,
            stages_ns: w.stages_ns,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timings_read_both_formats() {
        let new = TimingRecord {
            index: 3,
            id: "e".into(),
            episode_ns: 12_345,
            step_ns: vec![1_234, 5],
            stages_ns: vec![("simulator".into(), 7), ("agent".into(), 1_239)],
        };
        let text = serde_json::to_string(&new).unwrap();
        assert!(text.contains("\"step_ns\":[1234,5]"), "{text}");
        assert_eq!(serde_json::from_str::<TimingRecord>(&text).unwrap(), new);
        let old: TimingRecord =
            serde_json::from_str(r#"{"index":1,"id":"x","episode_us":40,"step_us":[1,2]}"#)
                .unwrap();
        assert_eq!(
            (old.episode_ns, old.step_ns.clone()),
            (40_000, vec![1_000, 2_000])
        );
        assert!(old.stages_ns.is_empty());
        for bad in [
            r#"{"index":1,"id":"x","episode_us":40,"episode_ns":4,"step_us":[]}"#,
            r#"{"index":1,"id":"x","step_ns":[]}"#,
            r#"{"index":1,"id":"x","episode_ns":4,"step_ns":[],"extra":1}"#,
        ] {
            assert!(serde_json::from_str::<TimingRecord>(bad).is_err(), "{bad}");
        }
    }
}
