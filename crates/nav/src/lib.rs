//! The navigation layer shared by NL-SLAM and the baselines: the navigable grid a method plans
//! on ([`PlanningGrid`]), shortest paths over it ([`DistanceField`], a complete Dijkstra, and
//! [`Replanner`], incremental D* Lite), the map the robot senses ([`SensedMap`], the default
//! planning map) and the controller that turns a pose and a target into one VLN-CE action
//! ([`Navigator`]).
//!
//! Frames: poses are `[x_m, y_m, theta_rad]` in the world frame; targets `[x_m, y_m]`.
#![warn(missing_docs)]

pub mod grid;
pub mod navigator;
pub mod search;
pub mod sensed_map;

pub use grid::{Cell, NavError, PlanningGrid};
pub use navigator::{MapSetting, NavConfigError, NavDecision, Navigator, NavigatorConfig};
pub use search::{DistanceField, Replanner};
pub use sensed_map::{CellState, MapChange, MapStats, SensedMap, SensedMapConfig};
