//! Episodes and the instruction generator.
#![warn(missing_docs)]

pub mod episode;

pub use episode::Episode;
