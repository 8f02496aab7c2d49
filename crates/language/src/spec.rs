//! The inferred-graph spec: the four lists that both the offline parser and an LLM produce.
//!
//! JSON shape (documented in the crate README as a JSON schema):
//! ```json
//! {
//!   "waypoints":   ["w0", "w1", "w2"],
//!   "landmarks":   [{"id": "l0", "phrase": "blue chair", "category": "chair", "attributes": ["blue"]}],
//!   "transitions": [{"from": "w0", "to": "w1", "action": "forward"}],
//!   "relations":   [{"waypoint": "w1", "landmark": "l0", "relation": "at"}]
//! }
//! ```
//! `w0` is always the start waypoint (tied to the robot's start pose by the agent); the last
//! waypoint is where the robot must stop.

use serde::{Deserialize, Serialize};

/// A language-inferred graph, as the four lists of the paper (waypoints, landmarks,
/// waypoint-to-waypoint transition actions, waypoint-to-landmark spatial relations).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InferredGraph {
    /// Ordered waypoint ids; the first is the start, the last is the stop waypoint.
    pub waypoints: Vec<String>,
    /// Landmarks named by the instruction.
    pub landmarks: Vec<LandmarkSpec>,
    /// Transitions between consecutive waypoints, from action verbs.
    pub transitions: Vec<Transition>,
    /// Spatial relations between a waypoint and a landmark.
    pub relations: Vec<Relation>,
}

/// A landmark mentioned in the instruction (an inferred landmark node, in R²).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkSpec {
    /// Unique id within the graph (`"l0"`, `"l1"`, ...).
    pub id: String,
    /// The noun phrase as written, normalised to lower case (`"blue chair"`).
    pub phrase: String,
    /// Singular, lower-case head noun phrase (`"chair"`, `"coffee table"`).
    pub category: String,
    /// Colour / material / size words (`["blue"]`).
    #[serde(default)]
    pub attributes: Vec<String>,
    /// Ordinal when the instruction says "the second door" (1-based), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ordinal: Option<u32>,
}

/// A waypoint-to-waypoint transition, from an action verb.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transition {
    /// Waypoint id the transition starts from.
    pub from: String,
    /// Waypoint id the transition ends at.
    pub to: String,
    /// The action.
    pub action: ActionKind,
}

/// A waypoint-to-landmark spatial relation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Relation {
    /// Waypoint id.
    pub waypoint: String,
    /// Landmark id.
    pub landmark: String,
    /// The relation, read as "the waypoint is <relation> the landmark"
    /// (e.g. `left_of`: the landmark is on the robot's left at the waypoint).
    pub relation: RelationKind,
    /// Second landmark id, for `between` only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other: Option<String>,
}

/// Closed vocabulary of transition actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionKind {
    /// Move straight ahead (x > 0, y = 0, θ = 0).
    Forward,
    /// Turn left (θ = +90°), little translation.
    TurnLeft,
    /// Turn right (θ = −90°), little translation.
    TurnRight,
    /// Turn around (θ = 180°).
    TurnAround,
    /// Go through a door / doorway / opening.
    GoThrough,
    /// Go past something.
    Pass,
    /// Go to a named thing with no direction given (broad prior).
    GoTo,
}

/// Closed vocabulary of waypoint-landmark relations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RelationKind {
    /// The waypoint is at the landmark (small offset).
    At,
    /// The waypoint is near the landmark (larger offset).
    Near,
    /// The landmark is on the robot's left at the waypoint.
    LeftOf,
    /// The landmark is on the robot's right at the waypoint.
    RightOf,
    /// The waypoint is in front of the landmark (the landmark is ahead of the robot).
    InFrontOf,
    /// The landmark is behind the robot at the waypoint.
    Behind,
    /// The robot has passed the landmark at the waypoint.
    Past,
    /// The waypoint is between the landmark and `other`.
    Between,
}
