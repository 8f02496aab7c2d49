//! Deterministic 2D simulator for nlslam: a disc robot with VLN-CE discrete actions, noisy
//! odometry and a landmark (object) detector.
//!
//! ```text
//! Simulator::step(action)
//!   ├─ Robot::execute        actuation noise (Purpose::Actuation), unicycle arc, slide on contact
//!   ├─ OdometryModel::measure  α1..α4 noise + bias on T_prev_curr (Purpose::Odometry)
//!   └─ Detector::detect      FOV / range / line of sight, misses, noise, look-alikes,
//!                            false positives, dropped attributes (Purpose::Detector)
//! ```
//!
//! Frames: world frame in metres, headings in radians counter-clockwise from the world x axis;
//! odometry is `T_prev_curr` in the previous robot frame; detections are range/bearing in the
//! robot frame at the time of the observation (bearing counter-clockwise from forward).
#![warn(missing_docs)]

pub mod actions;
pub mod config;
pub mod detector;
pub mod error;
pub mod geometry;
pub mod interface;
pub mod kinematics;
pub mod odometry;
pub mod robot;
pub mod simulator;
pub mod world_bridge;

pub use actions::parse_actions;
pub use config::{DetectorConfig, DetectorMode, OdometryConfig, RobotConfig, SimConfig};
pub use detector::{Detector, Landmark};
pub use error::SimError;
pub use geometry::{Aabb, BoxScene, Geometry};
pub use interface::{Action, Agent, Detection, Observation, Odometry};
pub use kinematics::{Pose2, unicycle_delta, wrap_angle};
pub use odometry::OdometryModel;
pub use robot::{Motion, Robot};
pub use simulator::Simulator;
pub use world_bridge::{default_start, landmarks_of};
