//! Typed errors of the solver and its readers.

use crate::key::Key;

/// Everything that can go wrong in building, optimising or reading a factor graph.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// A factor refers to a variable that has no value.
    #[error("factor {factor} refers to variable {key}, which has no value")]
    MissingVariable {
        /// Index of the factor in its graph.
        factor: usize,
        /// The missing key.
        key: Key,
    },
    /// A value was inserted twice, or a factor connects a variable to itself.
    #[error("duplicate key {0}")]
    DuplicateKey(Key),
    /// A variable has the wrong type for a factor (SE(2) expected, R² given, ...).
    #[error("variable {key} is {found}, factor {factor} needs {expected}")]
    WrongVariableType {
        /// Index of the factor.
        factor: usize,
        /// The key.
        key: Key,
        /// What the factor needs.
        expected: &'static str,
        /// What the values hold.
        found: &'static str,
    },
    /// A measurement or noise model holds NaN or an infinite number.
    #[error("factor {factor} ({kind}) has a non-finite measurement")]
    NonFiniteMeasurement {
        /// Index of the factor.
        factor: usize,
        /// Factor kind.
        kind: &'static str,
    },
    /// A value holds NaN or an infinite number.
    #[error("value of {0} is not finite")]
    NonFiniteValue(Key),
    /// A noise model or robust kernel is invalid.
    #[error("invalid noise model: {0}")]
    InvalidNoise(String),
    /// A connected part of the graph has no unary factor (prior): its gauge is free.
    #[error("the graph is unanchored: the component of {key} has no prior (gauge freedom)")]
    Unanchored {
        /// A variable of the unanchored component.
        key: Key,
    },
    /// The normal equations are not positive definite (under-constrained or degenerate).
    #[error("indeterminate (singular) linear system near variable {key}")]
    Singular {
        /// The variable whose pivot failed.
        key: Key,
    },
    /// The error became non-finite during optimisation.
    #[error("the error became non-finite at iteration {iteration}")]
    NonFiniteError {
        /// Iteration at which it happened.
        iteration: usize,
    },
    /// An optimiser parameter is out of range (the message names the field).
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A marginal was asked for a key the graph does not optimise.
    #[error("no marginal for {0}: not a variable of the optimised graph")]
    UnknownKey(Key),
    /// Sparse linear algebra failed (allocation or index overflow).
    #[error("sparse linear algebra: {0}")]
    LinearAlgebra(String),
    /// A dataset file could not be read or parsed.
    #[error("{path}:{line}: {msg}")]
    Parse {
        /// File path.
        path: String,
        /// 1-based line number (0 if not line-specific).
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// An I/O error on a file.
    #[error("{path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}
