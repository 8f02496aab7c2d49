//! The episode record: one JSON object per line in `instructions/*.jsonl`.

use nlslam_geometry::Pose2;
use nlslam_language::InferredGraph;
use serde::{Deserialize, Serialize};

/// One object-centric instruction-following episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Episode {
    /// Unique id within its file (e.g. `"oc2d-00042"`).
    pub id: String,
    /// World file, relative to the repository's `worlds/` folder (e.g. `"house_03.json"`).
    pub world: String,
    /// Start pose `T_world_robot` (in the file: `[x_m, y_m, theta_rad]`).
    pub start: Pose2,
    /// Id of the goal object in the world.
    pub goal_object: u32,
    /// Goal position in the world frame `[x_m, y_m]` (a navigable point next to the goal object;
    /// success is measured from here).
    pub goal: [f64; 2],
    /// Ground-truth route from start to goal, `[[x_m, y_m], ...]` at 0.25 m spacing.
    pub reference_path: Vec<[f64; 2]>,
    /// The natural-language instruction.
    pub instruction: String,
    /// The gold language-inferred graph the generator knows.
    pub gold: InferredGraph,
    /// Properties used to slice results (e.g. `"multi_instance"`, `"lookalike"`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tags: Vec<String>,
    /// Where the generator placed each gold waypoint, `T_world_waypoint` (`[x_m, y_m, theta_rad]`)
    /// (same order and length as `gold.waypoints`; empty for hand-written episodes). For
    /// oracle modes, debugging and pictures; an agent must not read it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gold_waypoint_poses: Vec<Pose2>,
    /// The world object each gold landmark refers to (same order and length as
    /// `gold.landmarks`; empty for hand-written episodes). For data-association studies; an agent
    /// must not read it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gold_landmark_objects: Vec<u32>,
}
