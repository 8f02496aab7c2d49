//! Episodes and the instruction generator (our OC-VLN).
//!
//! - [`Episode`]: one object-centric instruction-following episode (a line of
//!   `instructions/*.jsonl`); [`read_jsonl`] / [`write_jsonl`] (atomic) and validation
//!   ([`check_episode`], [`validate_in_world`]).
//! - [`generate_episode`] / [`generate_set`]: routes in a world ([`NavWorld`]) turned into English
//!   instructions and gold language-inferred graphs, configured by [`EpisodeGeneratorConfig`].
//! - [`DatasetStats`]: the paper's Table I statistics.
//!
//! Frames and units: world frame, metres, radians (CCW from +x).
#![warn(missing_docs)]

pub mod episode;
pub mod generator;
pub mod io;
pub mod manoeuvre;
pub mod nav;
pub mod paraphrase;
pub mod reference;
pub mod render;
pub mod route;
pub mod stats;
/// A small hand-built world for tests (feature `testing`; not part of the API).
#[cfg(any(test, feature = "testing"))]
pub mod synthetic;
pub mod world_map;

pub use episode::Episode;
pub use generator::{EpisodeGenerateError, EpisodeGeneratorConfig, generate_episode, generate_set};
pub use io::{
    EpisodeError, PathCheck, check_episode, parse_jsonl, read_jsonl, validate_in_world,
    validate_in_world_with, write_jsonl,
};
pub use nav::{DistanceToSource, NavWorld};
pub use reference::ReferenceConfig;
pub use route::ActionSpace;
pub use stats::{AmbiguityStats, DatasetStats};
pub use world_map::{MapError, WorldMap};
