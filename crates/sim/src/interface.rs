//! What passes between the simulator and an agent each step.
//!
//! The episode loop (in `nlslam-eval`) is: the simulator produces an [`Observation`], the
//! agent answers with an [`Action`], the simulator applies it, until the agent says
//! [`Action::Stop`] or the step limit is reached.

use crate::kinematics::Pose2;
use crate::range::RangeScan;
use serde::{Deserialize, Serialize};

/// VLN-CE discrete actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Move forward (default 0.25 m).
    Forward,
    /// Turn left in place (default 15°).
    TurnLeft,
    /// Turn right in place (default 15°).
    TurnRight,
    /// End the episode.
    Stop,
}

/// The relative motion the robot reports since the previous step, in the frame of the
/// previous (reported) pose: `T_prev_curr`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Forward displacement, metres.
    pub dx_m: f64,
    /// Leftward displacement, metres.
    pub dy_m: f64,
    /// Heading change, radians (counter-clockwise positive).
    pub dtheta_rad: f64,
}

/// One landmark detection, in the robot frame at the time of the observation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Category label the detector reports (may be a look-alike of the truth).
    pub label: String,
    /// Attributes the detector reports (some may be dropped).
    pub attributes: Vec<String>,
    /// Measured range to the object's centre, metres.
    pub range_m: f64,
    /// Measured bearing, radians, counter-clockwise from the robot's forward axis.
    pub bearing_rad: f64,
}

/// A detection as the simulator knows it: what the robot receives, and the object it came
/// from. Agents get only the [`Detection`]; the object id stays in [`Truth`].
#[derive(Debug, Clone, PartialEq)]
pub struct Sighting {
    /// What the robot receives.
    pub detection: Detection,
    /// The true object id; `None` for a false positive.
    pub truth: Option<u32>,
}

impl std::ops::Deref for Sighting {
    type Target = Detection;
    fn deref(&self) -> &Detection {
        &self.detection
    }
}

/// The ground truth behind the latest [`Observation`]: never part of it, handed by the
/// episode loop only to agents of methods that declare privileges (oracles and oracle
/// ablations, [`Agent::observe_truth`]), and read by diagnostics and tests through
/// `Simulator::truth`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Truth {
    /// The true pose `T_world_robot` after the last action.
    pub pose: Pose2,
    /// The true object id of each of the observation's detections, in the same order
    /// (`None`: a false positive).
    pub detections: Vec<Option<u32>>,
}

/// Everything the agent receives at one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Step index (0 before the first action).
    pub step: usize,
    /// Reported motion since the previous step (zero at step 0).
    pub odometry: Odometry,
    /// Landmark detections at the current pose.
    pub detections: Vec<Detection>,
    /// Whether the last action was blocked by an obstacle (bump sensor).
    pub collided: bool,
    /// The range sensor's scan at the current pose (robot frame; empty when the sensor is off).
    #[serde(default)]
    pub scan: RangeScan,
    /// The pose sensor's reading `T_world_robot` (noisy), when the robot carries one
    /// (`sim.pose_sensor.mode = gps_compass`); `None` otherwise.
    #[serde(default)]
    pub pose_sensor: Option<Pose2>,
}

/// An agent that follows an instruction: one decision per observation.
pub trait Agent {
    /// Decide the next action from the latest observation.
    fn act(&mut self, observation: &Observation) -> Action;

    /// The ground truth behind the observation about to be passed to [`Agent::act`]. The
    /// episode loop calls it (before every `act`) only for methods that declare privileges
    /// (`Method::privileges` in `nlslam-rollout`): an oracle keeps what it needs; every other
    /// agent never receives it. Default: ignored.
    fn observe_truth(&mut self, _truth: &Truth) {}

    /// Wall-clock time spent so far in each stage of `act` (name, nanoseconds), summed over
    /// the episode, for per-stage profiles. Names are the agent's own (the NL-SLAM agent:
    /// `sensing`, `association`, `solve`, `marginals`, `language`, `policy`, `navigation`,
    /// `other`). Default: none (the runner then reports only whole-step latency).
    fn stage_times_ns(&self) -> Vec<(&'static str, u64)> {
        Vec::new()
    }

    /// The agent's own estimate of its pose `T_world_robot` after the
    /// latest [`Agent::act`] (the pose of the observation it was given): a SLAM estimate, dead
    /// reckoning, or the truth for an oracle. The episode loop records it after every `act`
    /// for trajectory files (TUM) and the absolute trajectory error. Default: none.
    fn estimated_pose(&self) -> Option<Pose2> {
        None
    }
}
