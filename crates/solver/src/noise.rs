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
    /// The same model with its information scaled by `w ≥ 0` (`R ← √w R`): GNC's per-factor
    /// weight. `w = 0` switches the factor off (zero information), which only the solver's
    /// internal weighted systems use.
    pub(crate) fn weighted(&self, w: f64) -> Gaussian {
        Gaussian {
            dim: self.dim,
            sqrt_info: self.sqrt_info * w.max(0.0).sqrt(),
        }
    }
    /// Covariance `Σ` (`dim × dim`).
    pub fn covariance(&self) -> DMatrix<f64> {
        self.information()
            .try_inverse()
            .unwrap_or_else(|| DMatrix::zeros(self.dim, self.dim))
    }
}

/// A robust kernel (M-estimator) applied to the norm `e = ‖R r‖` of a whitened residual, as
/// GTSAM's `noiseModel::mEstimator` family (same formulas and default parameters).
///
/// Solved by iteratively reweighted least squares the GTSAM way (`Robust::WhitenSystem`): at
/// each linearisation the whitened residual and Jacobians are scaled by `√w(e)` with
/// `w(e) = ρ'(e)/e`, so the step's gradient `Jᵀ w r` is the exact gradient of `Σ ρ(‖R r‖)` and
/// `Jᵀ w J` its Gauss-Newton (IRLS) Hessian. All parameters are in whitened units (a residual
/// of one sigma has `e = 1`).
///
/// | kernel | `ρ(e)` | `w(e)` | GTSAM default `k` |
/// |---|---|---|---|
/// | `None` | `e²/2` | `1` | – |
/// | `Huber` | `e²/2` if `e ≤ k`, else `k e − k²/2` | `1`, else `k/e` | 1.345 |
/// | `Cauchy` | `k²/2 · ln(1 + e²/k²)` | `k²/(k² + e²)` | 0.1 |
/// | `GemanMcClure` | `k² e² / (2 (k² + e²))` | `k⁴/(k² + e²)²` | 1.0 |
/// | `Tukey` | `k²/6 · (1 − (1 − e²/k²)³)` if `e ≤ k`, else `k²/6` | `(1 − e²/k²)²`, else `0` | 4.6851 |
/// | `Welsch` | `k²/2 · (1 − exp(−e²/k²))` | `exp(−e²/k²)` | 2.9846 |
///
/// Tukey gives zero weight beyond `k`: a factor whose residual is that large stops
/// constraining its variables, so a graph held together only by such factors is singular for
/// Gauss-Newton (Levenberg-Marquardt's damping keeps the step defined).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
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
    /// Geman-McClure: `ρ(e) = k² e² / (2 (k² + e²))` (k in whitened units, GTSAM 1.0).
    #[serde(rename = "geman_mcclure", alias = "gm")]
    GemanMcClure {
        /// Scale (whitened units).
        k: f64,
    },
    /// Tukey's biweight: `ρ(e) = k²/6 · (1 − (1 − e²/k²)³)` for `e ≤ k`, `k²/6` beyond
    /// (k in whitened units, GTSAM 4.6851).
    Tukey {
        /// Cut-off (whitened units): residuals beyond it get zero weight.
        k: f64,
    },
    /// Welsch: `ρ(e) = k²/2 · (1 − exp(−e²/k²))` (k in whitened units, GTSAM 2.9846).
    Welsch {
        /// Scale (whitened units).
        k: f64,
    },
}

impl RobustKernel {
    /// Huber with GTSAM's default threshold 1.345.
    pub const HUBER: RobustKernel = RobustKernel::Huber { k: 1.345 };
    /// Cauchy with GTSAM's default scale 0.1.
    pub const CAUCHY: RobustKernel = RobustKernel::Cauchy { k: 0.1 };
    /// Geman-McClure with GTSAM's default scale 1.0.
    pub const GEMAN_MCCLURE: RobustKernel = RobustKernel::GemanMcClure { k: 1.0 };
    /// Tukey with GTSAM's default cut-off 4.6851.
    pub const TUKEY: RobustKernel = RobustKernel::Tukey { k: 4.6851 };
    /// Welsch with GTSAM's default scale 2.9846.
    pub const WELSCH: RobustKernel = RobustKernel::Welsch { k: 2.9846 };

    /// The kernel's name (`none`, `huber`, `cauchy`, `gm`, `tukey`, `welsch`).
    pub fn name(&self) -> &'static str {
        match self {
            RobustKernel::None => "none",
            RobustKernel::Huber { .. } => "huber",
            RobustKernel::Cauchy { .. } => "cauchy",
            RobustKernel::GemanMcClure { .. } => "gm",
            RobustKernel::Tukey { .. } => "tukey",
            RobustKernel::Welsch { .. } => "welsch",
        }
    }

    /// The kernel's parameter `k` (whitened units; `None` has none).
    pub fn parameter(&self) -> Option<f64> {
        match *self {
            RobustKernel::None => None,
            RobustKernel::Huber { k }
            | RobustKernel::Cauchy { k }
            | RobustKernel::GemanMcClure { k }
            | RobustKernel::Tukey { k }
            | RobustKernel::Welsch { k } => Some(k),
        }
    }

    /// The same kernel with parameter `k` (unchanged for `None`).
    pub fn with_parameter(self, k: f64) -> RobustKernel {
        match self {
            RobustKernel::None => RobustKernel::None,
            RobustKernel::Huber { .. } => RobustKernel::Huber { k },
            RobustKernel::Cauchy { .. } => RobustKernel::Cauchy { k },
            RobustKernel::GemanMcClure { .. } => RobustKernel::GemanMcClure { k },
            RobustKernel::Tukey { .. } => RobustKernel::Tukey { k },
            RobustKernel::Welsch { .. } => RobustKernel::Welsch { k },
        }
    }

    /// The loss `ρ(e)` of a whitened-residual norm `e`.
    pub fn loss(&self, e: f64) -> f64 {
        let e = e.abs();
        match *self {
            RobustKernel::None => 0.5 * e * e,
            RobustKernel::Huber { k } => {
                if e <= k {
                    0.5 * e * e
                } else {
                    k * e - 0.5 * k * k
                }
            }
            RobustKernel::Cauchy { k } => 0.5 * k * k * (1.0 + e * e / (k * k)).ln(),
            RobustKernel::GemanMcClure { k } => {
                let (k2, e2) = (k * k, e * e);
                0.5 * k2 * e2 / (k2 + e2)
            }
            RobustKernel::Tukey { k } => {
                let k2 = k * k;
                if e <= k {
                    let t = 1.0 - e * e / k2;
                    k2 / 6.0 * (1.0 - t * t * t)
                } else {
                    k2 / 6.0
                }
            }
            RobustKernel::Welsch { k } => {
                let k2 = k * k;
                0.5 * k2 * -(-e * e / k2).exp_m1()
            }
        }
    }

    /// The IRLS weight `w(e) = ρ'(e)/e` (1 at `e = 0`).
    pub fn weight(&self, e: f64) -> f64 {
        let e = e.abs();
        match *self {
            RobustKernel::None => 1.0,
            RobustKernel::Huber { k } => {
                if e <= k {
                    1.0
                } else {
                    k / e
                }
            }
            RobustKernel::Cauchy { k } => 1.0 / (1.0 + e * e / (k * k)),
            RobustKernel::GemanMcClure { k } => {
                let k2 = k * k;
                let d = k2 + e * e;
                k2 * k2 / (d * d)
            }
            RobustKernel::Tukey { k } => {
                if e <= k {
                    let t = 1.0 - e * e / (k * k);
                    t * t
                } else {
                    0.0
                }
            }
            RobustKernel::Welsch { k } => (-e * e / (k * k)).exp(),
        }
    }

    /// Checks the parameter is finite and positive.
    pub fn validate(&self) -> Result<(), SolverError> {
        match self.parameter() {
            None => Ok(()),
            Some(k) if k.is_finite() && k > 0.0 => Ok(()),
            Some(k) => Err(SolverError::InvalidNoise(format!(
                "robust kernel {} parameter {k} is not finite and positive",
                self.name()
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::RobustKernel;

    const ALL: [RobustKernel; 6] = [
        RobustKernel::None,
        RobustKernel::HUBER,
        RobustKernel::CAUCHY,
        RobustKernel::GEMAN_MCCLURE,
        RobustKernel::TUKEY,
        RobustKernel::WELSCH,
    ];

    /// `w(e) = ρ'(e)/e` against a central difference of `ρ`, below and beyond each kernel's
    /// scale; `ρ(0) = 0`, `w(0) = 1`, `ρ` non-decreasing and `0 ≤ w ≤ 1`.
    fn check_weight_is_derivative_over_e(kernel: RobustKernel) {
        let k = kernel.parameter().unwrap_or(1.0);
        assert_eq!(kernel.loss(0.0), 0.0);
        assert_eq!(kernel.weight(0.0), 1.0);
        let h = 1e-6 * k;
        let mut prev = 0.0;
        for i in 1..400 {
            let e = k * i as f64 * 0.02; // 0.02 k .. 8 k
            // skip the points where Huber's / Tukey's second derivative jumps
            if (e - k).abs() < 1e-3 * k {
                continue;
            }
            let d = (kernel.loss(e + h) - kernel.loss(e - h)) / (2.0 * h);
            let w = kernel.weight(e);
            assert!(
                (d / e - w).abs() <= 1e-6 * (1.0 + w),
                "{kernel:?} at e = {e}: ρ'(e)/e = {} but w = {w}",
                d / e
            );
            assert!((0.0..=1.0).contains(&w), "{kernel:?}: w({e}) = {w}");
            let l = kernel.loss(e);
            assert!(l >= prev, "{kernel:?}: ρ decreases at {e}");
            prev = l;
            // symmetric in e
            assert_eq!(kernel.loss(-e), l);
            assert_eq!(kernel.weight(-e), w);
        }
        // near zero every kernel is least squares
        let e = 1e-4 * k;
        assert!((kernel.loss(e) - 0.5 * e * e).abs() <= 1e-6 * e * e);
    }

    #[test]
    fn none_weight_is_derivative_over_e() {
        check_weight_is_derivative_over_e(RobustKernel::None);
    }
    #[test]
    fn huber_weight_is_derivative_over_e() {
        check_weight_is_derivative_over_e(RobustKernel::HUBER);
        assert_eq!(RobustKernel::Huber { k: 1.0 }.loss(3.0), 2.5);
    }
    #[test]
    fn cauchy_weight_is_derivative_over_e() {
        check_weight_is_derivative_over_e(RobustKernel::CAUCHY);
        check_weight_is_derivative_over_e(RobustKernel::Cauchy { k: 2.0 });
    }
    #[test]
    fn geman_mcclure_weight_is_derivative_over_e() {
        check_weight_is_derivative_over_e(RobustKernel::GEMAN_MCCLURE);
        // GTSAM: loss(e) = 0.5 c² e² / (c² + e²); at c = 1, e = 1: 0.25, weight 0.25
        let gm = RobustKernel::GemanMcClure { k: 1.0 };
        assert!((gm.loss(1.0) - 0.25).abs() < 1e-15);
        assert!((gm.weight(1.0) - 0.25).abs() < 1e-15);
        // bounded: ρ → k²/2
        assert!((gm.loss(1e8) - 0.5).abs() < 1e-12);
    }
    #[test]
    fn tukey_weight_is_derivative_over_e() {
        check_weight_is_derivative_over_e(RobustKernel::TUKEY);
        let t = RobustKernel::Tukey { k: 2.0 };
        assert_eq!(t.weight(2.5), 0.0);
        assert!((t.loss(2.5) - 4.0 / 6.0).abs() < 1e-15);
        // continuous at the cut-off
        assert!((t.loss(2.0 - 1e-9) - t.loss(2.0 + 1e-9)).abs() < 1e-12);
    }
    #[test]
    fn welsch_weight_is_derivative_over_e() {
        check_weight_is_derivative_over_e(RobustKernel::WELSCH);
    }

    #[test]
    fn names_parameters_and_validation() {
        for k in ALL {
            assert_eq!(
                k.with_parameter(0.7).parameter(),
                k.parameter().map(|_| 0.7)
            );
            k.validate().unwrap();
            if k != RobustKernel::None {
                for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
                    let msg = k.with_parameter(bad).validate().unwrap_err().to_string();
                    assert!(msg.contains(k.name()), "{msg}");
                }
            }
        }
        // serde: tagged by kind, unknown fields rejected
        let j = serde_json::to_string(&RobustKernel::TUKEY).unwrap();
        assert_eq!(j, r#"{"kind":"tukey","k":4.6851}"#);
        let back: RobustKernel =
            serde_json::from_str(r#"{"kind":"geman_mcclure","k":2.0}"#).unwrap();
        assert_eq!(back, RobustKernel::GemanMcClure { k: 2.0 });
        assert!(serde_json::from_str::<RobustKernel>(r#"{"kind":"huber","k":1.0,"c":2}"#).is_err());
    }
}
