//! From instructions to language-inferred graphs.
#![warn(missing_docs)]

pub mod spec;

pub use spec::{ActionKind, InferredGraph, LandmarkSpec, Relation, RelationKind, Transition};
