//! The navigation layer shared by NL-SLAM and the baselines: the navigable grid a method plans
//! on ([`NavGrid`]), shortest paths over it ([`DistanceField`]) and the controller that turns a
//! pose and a target into one VLN-CE action ([`Navigator`]), planning on the map the robot
//! senses ([`SensedMap`], the default) or on the known world map (the ablation).
//!
//! Frames: poses are `[x_m, y_m, theta_rad]` in the world frame; targets `[x_m, y_m]`.
#![warn(missing_docs)]

pub mod navigator;
pub mod sensed_map;

pub use navigator::{
    Cell, DistanceField, MapSetting, NavDecision, NavError, NavGrid, Navigator, NavigatorConfig,
};
pub use sensed_map::{CellState, MapChange, MapStats, SensedMap, SensedMapConfig};
