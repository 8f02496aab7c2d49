//! # nlslam-solver: sparse SE(2)/R² factor graphs on faer
//!
//! A small GTSAM-like nonlinear least-squares library for 2D SLAM and for NL-SLAM's
//! language-inferred graphs: typed [`Key`]s, [`Values`] of SE(2) poses ([`Pose2`]) and R²
//! points, [`Factor`]s with [`Gaussian`] noise models and [`RobustKernel`]s, a [`FactorGraph`],
//! batch [`GaussNewton`] and [`LevenbergMarquardt`], graduated non-convexity ([`Gnc`]), an [`IncrementalSolver`] for the per-step
//! loop, and [`Marginals`].
//!
//! ## Error
//! `E(x) = 0.5 Σ_i ‖r_i(x)‖²_{Σ_i} = 0.5 Σ_i ‖R_i r_i(x)‖²` with `Σ_i⁻¹ = R_iᵀ R_i`, exactly
//! GTSAM's `graph.error(values)`. A robust factor contributes `ρ(‖R_i r_i‖)` instead.
//!
//! ## Retraction and Jacobians
//! SE(2): `x ⊕ δ = x · Exp(δ)` (right, body-frame perturbation by the exponential map, as the
//! PyPI GTSAM 4.3 build does), local coordinates `Log(a⁻¹ b)`. R²: `l ⊕ δ = l + δ`.
//! All Jacobians are analytic, `J = ∂r(x ⊕ δ)/∂δ |_{δ=0}`, and tested against central
//! differences ([`testing`]). Covariances from [`Marginals`] are in these tangent coordinates.
//!
//! ## Linear algebra
//! Normal equations `H δ = −g` in faer sparse matrices: AMD ordering on the variable (block)
//! pattern, a lower-triangular CSC pattern fixed per graph structure with Hessian values written
//! straight into it, faer's low-level supernodal Cholesky with a reused symbolic analysis and
//! sequential execution (`Par::Seq`; call [`set_sequential`] once in binaries).
//!
//! ```
//! use nlslam_solver::*;
//! let mut g = FactorGraph::new();
//! let prior = Gaussian::from_sigmas(&[1e-3, 1e-3, 1e-4]).unwrap();
//! let odo = Gaussian::from_sigmas(&[0.1, 0.1, 0.05]).unwrap();
//! g.add(Factor::prior_pose2(Key::pose(0), Pose2::identity(), prior)).unwrap();
//! g.add(Factor::between_pose2(Key::pose(0), Key::pose(1), Pose2::new(1.0, 0.0, 0.0), odo)).unwrap();
//! let mut init = Values::new();
//! init.insert_pose(Key::pose(0), Pose2::new(0.1, 0.0, 0.0)).unwrap();
//! init.insert_pose(Key::pose(1), Pose2::new(0.8, 0.3, 0.2)).unwrap();
//! let res = LevenbergMarquardt::default().optimize(&g, &init).unwrap();
//! assert!(res.final_error < 1e-12);
//! let m = Marginals::new(&g, &res.values).unwrap();
//! let cov = m.marginal_covariance(Key::pose(1)).unwrap();
//! assert!((cov[(0, 0)] - 0.01).abs() < 1e-4);
//! ```
#![warn(missing_docs)]

pub mod error;
pub mod factor;
pub mod geometry;
pub mod gnc;
pub mod graph;
pub mod incremental;
pub mod io;
mod isam2;
pub mod key;
pub mod marginals;
pub mod noise;
pub mod optimizer;
mod system;
pub mod testing;
pub mod values;

pub use error::SolverError;
pub use factor::{Factor, Linearization, Measurement, VarType};
pub use geometry::{Point2, Pose2, wrap_angle};
pub use gnc::{Gnc, GncLoss, GncParams, GncResult, GncTermination, KnownInliers};
pub use graph::FactorGraph;
pub use incremental::{IncrementalParams, IncrementalSolver, UpdateReport};
pub use key::Key;
pub use marginals::Marginals;
pub use noise::{Gaussian, RobustKernel};
pub use optimizer::{
    GaussNewton, GaussNewtonParams, LevenbergMarquardt, LevenbergMarquardtParams,
    OptimizationResult, StoppingCriteria, Termination,
};
pub use values::{Values, Variable};

/// Makes faer run sequentially (`Par::Seq`) process-wide. On 2 cores faer's default Rayon
/// parallelism made factorisation 1.6–2.5× slower, and the evaluation runner parallelises over
/// episodes anyway. The solver's own calls already pass `Par::Seq`; this covers the rest.
pub fn set_sequential() {
    faer::set_global_parallelism(faer::Par::Seq);
}
