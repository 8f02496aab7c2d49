//! The NL-SLAM agent: the language-inferred factor graph fused with landmark SLAM, data
//! association of detections to inferred landmarks, and the waypoint-selection policy of the
//! paper, driving a geodesic navigator that emits VLN-CE discrete actions.
//!
//! Data flow per step (see [`agent`]): odometry → keyframe → association
//! ([`association`]) → solve and marginals ([`estimator`]) → waypoint selection and target
//! sampling ([`policy`]) → one action ([`navigator`]); optionally a per-step [`trace`].
#![warn(missing_docs)]

pub mod agent;
pub mod association;
pub mod config;
pub mod estimator;
pub mod policy;
pub mod trace;

pub use agent::{AgentError, AgentStats, NlSlamAgent};
pub use config::{
    AgentConfig, AssociationMode, Estimation, JointAssociationConfig, LandmarkNoise, NavigatorKind,
    OdometryNoise, TargetConfig, Uncertainty,
};
pub use estimator::{Estimator, EstimatorError};
pub use nlslam_nav::{
    Cell, DistanceField, MapSetting, NavDecision, NavError, Navigator, NavigatorConfig,
    PlanningGrid,
};
pub use policy::{TargetSource, WaypointBelief, select_waypoint, selection_score, uncertainty};
pub use trace::{StepTrace, TRACE_FORMAT, Trace, TraceFile};
