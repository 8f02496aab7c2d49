//! Gaussian noise models (square-root information form) and robust kernels.
//!
//! A [`Gaussian`] of dimension `m ≤ 3` stores the upper-triangular square-root information
//! `R` with `Σ⁻¹ = Rᵀ R`; the whitened residual of a factor is `R r`, and its error is
//! `0.5 ‖R r‖²` (GTSAM's definition), or `ρ(‖R r‖)` under a [`RobustKernel`].

use crate::error::SolverError;
use nalgebra::{DMatrix, Matrix3};
use serde::{Deserialize, Serialize};

/// A zero-mean Gaussian noise model of dimension 1..=3, in square-root information form.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gaussian {
    dim: usize,
    /// Upper-triangular square-root information, padded with zeros beyond `dim`.
    sqrt_info: Matrix3<f64>,
}

fn check_dim(dim: usize) -> Result<(), SolverError> {
    if (1..=3).contains(&dim) {
        Ok(())
    } else {
        Err(SolverError::InvalidNoise(format!(
            "dimension {dim} not in 1..=3"
        )))
    }
}

impl Gaussian {
    /// From standard deviations (units of the residual components: m, rad).
    pub fn from_sigmas(sigmas: &[f64]) -> Result<Gaussian, SolverError> {
        check_dim(sigmas.len())?;
        let mut r = Matrix3::zeros();
        for (i, &s) in sigmas.iter().enumerate() {
            if !(s.is_finite() && s > 0.0) {
                return Err(SolverError::InvalidNoise(format!(
                    "sigma {i} = {s} is not finite and positive"
                )));
            }
            r[(i, i)] = 1.0 / s;
        }
        Ok(Gaussian {
            dim: sigmas.len(),
            sqrt_info: r,
        })
    }
    /// Isotropic noise: `dim` components with the same sigma.
    pub fn isotropic(dim: usize, sigma: f64) -> Result<Gaussian, SolverError> {
        check_dim(dim)?;
        Gaussian::from_sigmas(&vec![sigma; dim])
    }
    /// From an information matrix `Σ⁻¹` (`dim × dim`, row-major slice or any `DMatrix`).
    pub fn from_information(info: &DMatrix<f64>) -> Result<Gaussian, SolverError> {
        let dim = info.nrows();
        check_dim(dim)?;
        if info.ncols() != dim {
            return Err(SolverError::InvalidNoise(
                "information is not square".into(),
            ));
        }
        if info.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::InvalidNoise(
                "information has a non-finite entry".into(),
            ));
        }
        let sym = (info + info.transpose()) * 0.5;
        let chol = nalgebra::linalg::Cholesky::new(sym).ok_or_else(|| {
            SolverError::InvalidNoise("information is not positive definite".into())
        })?;
        let r = chol.l().transpose();
        let mut m = Matrix3::zeros();
        for i in 0..dim {
            for j in i..dim {
                m[(i, j)] = r[(i, j)];
            }
        }
        Ok(Gaussian { dim, sqrt_info: m })
    }
    /// From a covariance matrix `Σ` (`dim × dim`).
    pub fn from_covariance(cov: &DMatrix<f64>) -> Result<Gaussian, SolverError> {
        let dim = cov.nrows();
        check_dim(dim)?;
        if cov.ncols() != dim || cov.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::InvalidNoise(
                "covariance is not square or has a non-finite entry".into(),
            ));
        }
        let sym = (cov + cov.transpose()) * 0.5;
        let chol = nalgebra::linalg::Cholesky::new(sym).ok_or_else(|| {
            SolverError::InvalidNoise("covariance is not positive definite".into())
        })?;
        Gaussian::from_information(&chol.inverse())
    }
    /// From an upper-triangular square-root information `R` (`Σ⁻¹ = Rᵀ R`), as iSAM stores it.
    /// Entries below the diagonal are ignored.
    pub fn from_sqrt_information(r: &DMatrix<f64>) -> Result<Gaussian, SolverError> {
        let dim = r.nrows();
        check_dim(dim)?;
        if r.ncols() != dim || r.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::InvalidNoise(
                "square-root information is not square or not finite".into(),
            ));
        }
        let mut m = Matrix3::zeros();
        for i in 0..dim {
            if r[(i, i)] == 0.0 {
                return Err(SolverError::InvalidNoise(
                    "square-root information is singular".into(),
                ));
            }
            for j in i..dim {
                m[(i, j)] = r[(i, j)];
            }
        }
        // Normalise to a positive diagonal (R and −R give the same information).
        for i in 0..dim {
            if m[(i, i)] < 0.0 {
                for j in i..dim {
                    m[(i, j)] = -m[(i, j)];
                }
            }
        }
        Ok(Gaussian { dim, sqrt_info: m })
    }
    /// Residual dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Upper-triangular square-root information `R`, padded to 3×3 with zeros.
    pub fn sqrt_information(&self) -> &Matrix3<f64> {
        &self.sqrt_info
    }
    /// Information matrix `Σ⁻¹ = Rᵀ R` (`dim × dim`).
    pub fn information(&self) -> DMatrix<f64> {
        let r = self
            .sqrt_info
            .view((0, 0), (self.dim, self.dim))
            .into_owned();
        r.transpose() * r
    }
    /// Covariance `Σ` (`dim × dim`).
    pub fn covariance(&self) -> DMatrix<f64> {
        self.information()
            .try_inverse()
            .unwrap_or_else(|| DMatrix::zeros(self.dim, self.dim))
    }
}

/// A robust kernel (M-estimator) applied to the norm `e = ‖R r‖` of a whitened residual.
/// Solved by iteratively reweighted least squares with weight `w(e) = ρ'(e)/e`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RobustKernel {
    /// Plain least squares: `ρ(e) = e²/2`.
    #[default]
    None,
    /// Huber: `ρ(e) = e²/2` for `e ≤ k`, `k e − k²/2` beyond (k in whitened units, GTSAM 1.345).
    Huber {
        /// Threshold (whitened units).
        k: f64,
    },
    /// Cauchy: `ρ(e) = k²/2 · ln(1 + e²/k²)` (k in whitened units, GTSAM 0.1).
    Cauchy {
        /// Scale (whitened units).
        k: f64,
    },
}

impl RobustKernel {
    /// The loss `ρ(e)` of a whitened-residual norm `e`.
    pub fn loss(&self, e: f64) -> f64 {
        match *self {
            RobustKernel::None => 0.5 * e * e,
            RobustKernel::Huber { k } => {
                if e.abs() <= k {
                    0.5 * e * e
                } else {
                    k * e.abs() - 0.5 * k * k
                }
            }
            RobustKernel::Cauchy { k } => 0.5 * k * k * (1.0 + e * e / (k * k)).ln(),
        }
    }
    /// The IRLS weight `w(e) = ρ'(e)/e`.
    pub fn weight(&self, e: f64) -> f64 {
        match *self {
            RobustKernel::None => 1.0,
            RobustKernel::Huber { k } => {
                if e.abs() <= k {
                    1.0
                } else {
                    k / e.abs()
                }
            }
            RobustKernel::Cauchy { k } => 1.0 / (1.0 + e * e / (k * k)),
        }
    }
    /// Checks the parameter is finite and positive.
    pub fn validate(&self) -> Result<(), SolverError> {
        match *self {
            RobustKernel::None => Ok(()),
            RobustKernel::Huber { k } | RobustKernel::Cauchy { k } => {
                if k.is_finite() && k > 0.0 {
                    Ok(())
                } else {
                    Err(SolverError::InvalidNoise(format!(
                        "robust kernel parameter {k} is not finite and positive"
                    )))
                }
            }
        }
    }
}
