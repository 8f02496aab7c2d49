//! # nlslam-geometry: the geometry vocabulary the nlslam crates share
//!
//! Two concepts, each written once for every crate:
//!
//! - [`wrap_angle`]: headings into the half-open interval `(−π, π]`, so that a heading computed
//!   in one crate is the same bits in another;
//! - [`Pose2`]: a planar pose `T_a_b` (metres, radians) with its composition, relative pose and
//!   point transforms. It is the pose that crosses crate boundaries (the simulator's truth and
//!   pose sensor, an agent's estimate, an episode's start, a rollout's trajectory); a crate that
//!   needs its own representation (the solver's manifold `Pose2`, parry's `Isometry2`) converts
//!   where it takes the pose in. On disk and in JSON it is `[x_m, y_m, theta_rad]`.
#![warn(missing_docs)]

mod angle;
mod pose;

pub use angle::wrap_angle;
pub use pose::Pose2;
