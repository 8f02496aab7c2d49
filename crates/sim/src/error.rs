//! Typed errors of the simulator.

/// What can go wrong when configuring or starting a simulation. Every variant names the field
/// or word at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A configuration value is out of range or not finite.
    #[error("config key `{key}`: {problem}")]
    Config {
        /// The dotted `--set` key, e.g. `sim.detector.p_far`.
        key: String,
        /// What is wrong with its value.
        problem: String,
    },
    /// The start pose is not finite or puts the robot inside an obstacle.
    #[error("start pose: `{field}`: {problem}")]
    StartPose {
        /// `start.x`, `start.y`, `start.theta` or `start` (the whole pose).
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// A word of an action sequence is not a VLN-CE action.
    #[error(
        "actions: word {index} `{word}` is not an action (expected forward, turn_left, turn_right or stop)"
    )]
    UnknownAction {
        /// Zero-based position of the word in the sequence.
        index: usize,
        /// The word as given.
        word: String,
    },
    /// The world holds no navigable place for the robot to start from.
    #[error("world: no collision-free start pose for a robot of radius {radius_m} m")]
    NoFreeStart {
        /// Robot radius, metres.
        radius_m: f64,
    },
}
