//! Deterministic 2D simulator.
#![warn(missing_docs)]

pub mod interface;

pub use interface::{Action, Agent, Detection, Observation, Odometry};
