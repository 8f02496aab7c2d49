//! 2D worlds for nlslam: the `nlslam-world/1` format, the object vocabulary, collision and ray
//! casting, occupancy grids and geodesic distance fields, a seeded world generator, a ROS
//! `map_server` importer and an SVG renderer.
//!
//! Frames and units: every coordinate is in the world frame, metres; angles are radians,
//! counter-clockwise from the world x axis.
#![warn(missing_docs)]

pub mod vocabulary;

pub use vocabulary::{AttributeKind, Category, Mount, Vocabulary, VocabularyError};
pub mod model;
pub mod scene;

pub use model::{
    Doorway, Generator, GeneratorKind, Polygon, Room, WORLD_FORMAT, World, WorldError, WorldObject,
};
pub use scene::{Hit, RayHit, Scene};
pub mod grid;
pub use grid::{
    GeodesicField, GridConfig, GridError, GridGeometry, NavigableGrid, OccupancyGrid, path_length_m,
};
pub mod generate;
pub use generate::{
    FurnitureConfig, GENERATOR_VERSION, LayoutKind, WorldGenerateError, WorldGeneratorConfig,
    generate, place_furniture,
};
pub mod render;
pub use render::{RenderStyle, WorldSvg};
pub mod rooms;
pub use rooms::{RoomRegion, SegmentConfig};
pub mod ros;
pub use ros::{ImportConfig, RoomMethod, RosError, import as import_ros, source_relative_to};
