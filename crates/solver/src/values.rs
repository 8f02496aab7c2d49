//! Variable values: SE(2) poses and R² points keyed by [`Key`].

use crate::error::SolverError;
use crate::geometry::{Point2, Pose2};
use crate::key::Key;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The value of one variable.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Variable {
    /// An SE(2) pose (robot pose or waypoint); tangent dimension 3 `(δx, δy, δθ)`.
    Pose2(Pose2),
    /// An R² point (landmark); tangent dimension 2.
    Point2 {
        /// x (m).
        x: f64,
        /// y (m).
        y: f64,
    },
}

impl Variable {
    /// Tangent-space dimension (3 for SE(2), 2 for R²).
    pub fn dim(&self) -> usize {
        match self {
            Variable::Pose2(_) => 3,
            Variable::Point2 { .. } => 2,
        }
    }
    /// Name of the type, for error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Variable::Pose2(_) => "SE(2)",
            Variable::Point2 { .. } => "R2",
        }
    }
    /// True when all components are finite.
    pub fn is_finite(&self) -> bool {
        match self {
            Variable::Pose2(p) => p.is_finite(),
            Variable::Point2 { x, y } => x.is_finite() && y.is_finite(),
        }
    }
    /// Retraction by the first `dim()` entries of `d` (see [`Pose2::retract`]; R²: `p + δ`).
    pub fn retract(&self, d: &[f64]) -> Variable {
        match self {
            Variable::Pose2(p) => {
                Variable::Pose2(p.retract(&nalgebra::Vector3::new(d[0], d[1], d[2])))
            }
            Variable::Point2 { x, y } => Variable::Point2 {
                x: x + d[0],
                y: y + d[1],
            },
        }
    }
}

/// A set of variable values, one per key. Iteration is in key order (deterministic).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Values {
    map: BTreeMap<Key, Variable>,
}

impl Values {
    /// Empty values.
    pub fn new() -> Values {
        Values::default()
    }
    /// Inserts a new variable; [`SolverError::DuplicateKey`] if `key` is present,
    /// [`SolverError::NonFiniteValue`] if the value holds NaN/inf.
    pub fn insert(&mut self, key: Key, v: Variable) -> Result<(), SolverError> {
        if !v.is_finite() {
            return Err(SolverError::NonFiniteValue(key));
        }
        if self.map.contains_key(&key) {
            return Err(SolverError::DuplicateKey(key));
        }
        self.map.insert(key, v);
        Ok(())
    }
    /// Inserts a pose (see [`Values::insert`]).
    pub fn insert_pose(&mut self, key: Key, p: Pose2) -> Result<(), SolverError> {
        self.insert(key, Variable::Pose2(p))
    }
    /// Inserts a point (see [`Values::insert`]).
    pub fn insert_point(&mut self, key: Key, p: Point2) -> Result<(), SolverError> {
        self.insert(key, Variable::Point2 { x: p.x, y: p.y })
    }
    /// Sets (inserts or overwrites) a value.
    pub fn set(&mut self, key: Key, v: Variable) {
        self.map.insert(key, v);
    }
    /// The value of `key`.
    pub fn get(&self, key: Key) -> Option<&Variable> {
        self.map.get(&key)
    }
    /// The pose at `key`, if present and SE(2).
    pub fn pose(&self, key: Key) -> Option<Pose2> {
        match self.map.get(&key) {
            Some(Variable::Pose2(p)) => Some(*p),
            _ => None,
        }
    }
    /// The point at `key`, if present and R².
    pub fn point(&self, key: Key) -> Option<Point2> {
        match self.map.get(&key) {
            Some(Variable::Point2 { x, y }) => Some(Point2::new(*x, *y)),
            _ => None,
        }
    }
    /// True if `key` has a value.
    pub fn contains(&self, key: Key) -> bool {
        self.map.contains_key(&key)
    }
    /// Number of variables.
    pub fn len(&self) -> usize {
        self.map.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }
    /// Iterates in key order.
    pub fn iter(&self) -> impl Iterator<Item = (Key, &Variable)> {
        self.map.iter().map(|(k, v)| (*k, v))
    }
    /// Keys in order.
    pub fn keys(&self) -> impl Iterator<Item = Key> + '_ {
        self.map.keys().copied()
    }
    /// Values from `(key, value)` pairs in key order (bulk-built; a repeated key keeps the last
    /// value). Not checked for finiteness: for the solver's own results.
    pub(crate) fn from_sorted_pairs(iter: impl IntoIterator<Item = (Key, Variable)>) -> Values {
        Values {
            map: iter.into_iter().collect(),
        }
    }
    /// Inserts all values of `other`; duplicates are an error.
    pub fn extend(&mut self, other: &Values) -> Result<(), SolverError> {
        for (k, v) in other.iter() {
            self.insert(k, *v)?;
        }
        Ok(())
    }
}
