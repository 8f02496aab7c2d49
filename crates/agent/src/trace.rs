//! The per-step trace (written as JSON by `nlslam run --trace OUT.json`): enough to draw the
//! paper's "NL-SLAM in action" figure. Format documented in the crate README.

use crate::policy::TargetSource;
use nlslam_language::InferredGraph;
use nlslam_sim::{Action, Pose2};
use serde::{Deserialize, Serialize};

/// A whole episode's trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// The inferred graph the agent used (parsed from the instruction).
    pub inferred_graph: InferredGraph,
    /// One record per agent step.
    pub steps: Vec<StepTrace>,
}

/// One step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepTrace {
    /// Step index (the observation's).
    pub step: usize,
    /// True pose `T_world_robot`, when the agent was handed the ground truth
    /// (the oracle navigator, or `nlslam run --trace`, which records it beside the estimate;
    /// the planner navigator never reads it).
    pub true_pose: Option<Pose2>,
    /// Estimated pose `T_world_robot`.
    pub estimated_pose: Pose2,
    /// Covariance of the estimated pose in its body tangent (x, y, θ; m², rad²).
    pub pose_cov: [[f64; 3]; 3],
    /// Every waypoint's estimate.
    pub waypoints: Vec<WaypointEstimate>,
    /// Inferred and SLAM landmark estimates.
    pub landmarks: Vec<LandmarkEstimate>,
    /// Associations made this step.
    pub associations: Vec<AssociationRecord>,
    /// Waypoint chosen by the selection rule.
    pub chosen_waypoint: Option<usize>,
    /// Lowest waypoint index not yet reached.
    pub next_waypoint: usize,
    /// Navigation target `[x_m, y_m]`, world frame.
    pub target: Option<[f64; 2]>,
    /// How the target was obtained.
    pub target_source: Option<TargetSource>,
    /// The action taken.
    pub action: Action,
}

/// A waypoint's estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointEstimate {
    /// Index in the inferred graph.
    pub index: usize,
    /// Mean `[x_m, y_m, θ_rad]`, world frame.
    pub mean: [f64; 3],
    /// Position covariance (m², world frame).
    pub cov_xy: [[f64; 2]; 2],
}

/// A landmark's estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LandmarkEstimate {
    /// `"inferred"` (from the instruction) or `"slam"`.
    pub kind: String,
    /// Index (inferred: in the graph's landmark list; slam: SLAM landmark index).
    pub index: usize,
    /// Phrase (inferred) or detector label (slam).
    pub label: String,
    /// Mean `[x_m, y_m]`, world frame.
    pub mean: [f64; 2],
    /// Covariance (m², world frame); for SLAM landmarks the gating covariance.
    pub cov: [[f64; 2]; 2],
}

/// One association made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssociationRecord {
    /// Detection index in the step's (range-filtered) detections.
    pub detection: usize,
    /// The detector's label.
    pub label: String,
    /// Where it went.
    pub target: AssociationTarget,
}

/// Where a detection was associated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AssociationTarget {
    /// An inferred landmark.
    Inferred {
        /// Its index.
        landmark: usize,
        /// Text similarity.
        similarity: f64,
        /// Squared Mahalanobis distance (joint mode).
        mahalanobis2: Option<f64>,
    },
    /// A SLAM landmark.
    Slam {
        /// Its index.
        landmark: usize,
        /// Whether it was created by this detection.
        new: bool,
    },
}

/// The document `nlslam run --trace OUT.json` writes (format `nlslam-trace/1`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceFile {
    /// `"nlslam-trace/1"`.
    pub format: String,
    /// Episode id.
    pub episode: String,
    /// World file name (relative to `worlds/`).
    pub world: String,
    /// Run seed.
    pub seed: u64,
    /// The instruction.
    pub instruction: String,
    /// Goal `[x_m, y_m]`, world frame.
    pub goal: [f64; 2],
    /// Reference path `[[x_m, y_m], ...]`, world frame.
    pub reference_path: Vec<[f64; 2]>,
    /// True positions `[x_m, y_m]`: the start, then after each action.
    pub path: Vec<[f64; 2]>,
    /// The agent's per-step trace.
    #[serde(flatten)]
    pub trace: Trace,
}

/// The format tag of [`TraceFile`].
pub const TRACE_FORMAT: &str = "nlslam-trace/1";
