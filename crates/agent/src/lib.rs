//! The NL-SLAM agent: the language-inferred factor graph fused with landmark SLAM, data
//! association of detections to inferred landmarks, and the waypoint-selection policy of the
//! paper, driving a geodesic navigator that emits VLN-CE discrete actions.
#![warn(missing_docs)]

pub mod navigator;

pub use navigator::{
    Cell, DistanceField, NavDecision, NavError, NavGrid, Navigator, NavigatorConfig,
};
