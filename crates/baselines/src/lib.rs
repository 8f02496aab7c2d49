//! Baselines for object-centric instruction following, 2D analogs of the paper's comparison
//! methods, faithful at the decision level:
//!
//! - [`objectnav`]: a VLFM-like sequential object search. The objects named by the parsed
//!   instruction are searched for one after the other by frontier exploration of the map seen so
//!   far, frontiers ranked by a value map of text similarity (VLFM's BLIP-2 value map analog) and
//!   by geodesic distance; actions and spatial relations are ignored.
//! - [`oracle`]: follows the ground-truth reference path with the true pose (the upper bound,
//!   SR = 1; it alone reads `Observation::true_pose`).
//! - [`planner`]: an InstructNav-like step-by-step planner. The parsed actions and landmarks are
//!   executed in order with dead reckoning and a greedy landmark search (scan in place, approach);
//!   no factor graph, no uncertainty.
//!
//! Both implement [`nlslam_sim::Agent`]. They share the pieces in [`common`]: dead reckoning of
//! the reported odometry ([`common::DeadReckoning`]), a memory of detected objects in the
//! estimated world frame ([`common::ObjectMemory`]) and a text-similarity adapter
//! ([`common::TextSimilarity`]). They navigate with the agent crate's geodesic
//! [`nlslam_nav::Navigator`] from the dead-reckoned pose, on the known navigable grid
//! ([`nlslam_nav::PlanningGrid`], the world's occupancy inflated by the robot radius).
//!
//! Frames and units: every position is in the world frame in metres, headings in radians
//! counter-clockwise from the world x axis. "Estimated" poses are dead-reckoned from the start
//! pose and the reported odometry; the baselines never read the true pose.
#![warn(missing_docs)]

pub mod common;
pub mod explore;
pub mod objectnav;
pub mod oracle;
pub mod planner;
pub mod prior;

pub use common::{
    AttributeMatch, BaselineError, DeadReckoning, EmbeddingSimilarity, Localization, ObjectMemory,
    TableSimilarity, TextSimilarity, ViewConfig, WordOverlap,
};
pub use explore::{ExplorationMap, Frontier, FrontierDistances};
pub use objectnav::{ObjectNavAgent, ObjectNavConfig, ObjectNavStats};
pub use oracle::{OracleAgent, OracleConfig};
pub use planner::{PlannerAgent, PlannerConfig};
pub use prior::CooccurrencePrior;
