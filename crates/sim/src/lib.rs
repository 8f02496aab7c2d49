//! Deterministic 2D simulator for nlslam: a disc robot with VLN-CE discrete actions, noisy
//! odometry and a landmark (object) detector.
//!
//! ```text
//! Simulator::step(action)
//!   ├─ Robot::execute        actuation noise (Purpose::Actuation), unicycle arc, slide on contact
//!   ├─ OdometryModel::measure  α1..α4 noise + bias on T_prev_curr (Purpose::Odometry)
//!   ├─ Detector::detect      FOV / range / line of sight, misses, noise, look-alikes,
//!                            false positives, dropped attributes (Purpose::Detector)
//!   └─ RangeSensor::scan     depth fan (90°, 0–10 m, 1 ray/°) or 360° lidar: parry2d ray casts
//!                            against walls and blocking objects, range noise, dropouts and
//!                            max-range readings (Purpose::RangeSensor)
//! ```
//!
//! Frames: world frame in metres, headings in radians counter-clockwise from the world x axis;
//! odometry is `T_prev_curr` in the previous robot frame; detections are range/bearing in the
//! robot frame at the time of the observation (bearing counter-clockwise from forward).
//!
//! ```
//! use nalgebra::{Isometry2, Vector2};
//! use nlslam_sim::{parse_actions, BoxScene, SimConfig, Simulator};
//! # use nlslam_world::{Vocabulary, WorldObject};
//! let scene = BoxScene::room(6.0, 4.0, 0.1); // a closed 6 m × 4 m room
//! let tv = WorldObject::point(1, "television", [5.0, 2.0]);
//! let start = Isometry2::new(Vector2::new(1.0, 2.0), 0.0);
//! let mut sim = Simulator::from_parts(&scene, vec![tv], Vocabulary::builtin(), start,
//!                                     &SimConfig::default(), 42, "ep-1").unwrap();
//! let first = sim.observe();
//! for a in parse_actions("forward forward turn_left").unwrap() {
//!     let obs = sim.step(a);
//!     assert_eq!(obs.step, sim.steps());
//! }
//! assert_eq!(sim.trajectory().len(), 4);
//! # let _ = first;
//! ```
#![warn(missing_docs)]
// Every type a public item exposes is re-exported at the root (the modules are private).
#![warn(unnameable_types)]

mod actions;
mod config;
mod detector;
mod error;
mod geometry;
mod interface;
mod kinematics;
mod labels;
mod odometry;
mod range;
mod robot;
mod simulator;
mod world_bridge;

pub use actions::parse_actions;
pub use config::{
    DetectorConfig, DetectorMode, OdometryConfig, PoseSensorConfig, PoseSensorMode, RangeMode,
    RangeSensorConfig, RobotConfig, SimConfig,
};
pub use detector::Detector;
pub use error::SimError;
pub use geometry::{Aabb, BoxScene, Geometry};
pub use interface::{Action, Agent, Detection, Observation, Odometry, Sighting, Truth};
pub use kinematics::{Pose2, unicycle_delta, wrap_angle};
pub use labels::LabelSet;
pub use odometry::OdometryModel;
pub use range::{RangeScan, RangeSensor};
pub use robot::{Motion, Robot};
pub use simulator::Simulator;
pub use world_bridge::default_start;
