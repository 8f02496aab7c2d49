//! Graduated non-convexity (GNC): robust estimation without an initial guess of the inliers.
//!
//! Yang, Antonante, Tzoumas, Carlone, "Graduated Non-Convexity for Robust Spatial Perception:
//! From Non-Minimal Solvers to Global Outlier Rejection" (RA-L 2020), as GTSAM's
//! `GncOptimizer` runs it. GNC minimises `Σ_i ρ_μ(r_i)` for a robust loss `ρ` (Geman-McClure or
//! truncated least squares) by alternating
//!
//! 1. a **variable update**: the weighted least-squares problem `Σ_i w_i · 0.5 ‖R_i r_i‖²`,
//!    solved by [`LevenbergMarquardt`](crate::LevenbergMarquardt) (black-box, any factor type);
//! 2. a **weight update** in closed form from each factor's error `u_i = 0.5 ‖R_i r_i‖²`;
//! 3. a **μ update** that makes the surrogate `ρ_μ` less convex, until it equals `ρ`.
//!
//! With `c̄²_i = 0.5 · χ²⁻¹(p, dim_i)` the inlier cost threshold of factor `i` (GTSAM's
//! `barcSq`, default `p = 0.99`):
//!
//! | loss | weight `w_i(u, μ)` | μ₀ (Remark 5) | μ update | μ converged |
//! |---|---|---|---|---|
//! | GM | `(μ c̄² / (u + μ c̄²))²` | `max_i 2 u_i / c̄²_i` | `max(1, μ / step)` | `μ = 1` |
//! | TLS | `1` if `u ≤ μ/(μ+1) c̄²`, `0` if `u ≥ (μ+1)/μ c̄²`, else `√(c̄² μ (μ+1) / u) − μ` | `min_i c̄²_i / (2 u_i − c̄²_i)` over `2 u_i > c̄²_i`, ≥ 1e-6 | `μ · step` | never |
//!
//! GNC stops when μ has converged, when the weighted cost changes by less than
//! `relative_cost_tol` between two outer iterations, when every TLS weight is within
//! `weights_tol` of 0 or 1, or after `max_iterations`. Known inliers (by default the priors
//! and the odometry, between factors of consecutive poses) keep weight 1 throughout, as
//! GTSAM's `knownInliers`. Robust kernels on the input factors are ignored (GNC replaces them,
//! as GTSAM strips `noiseModel::Robust`).
//!
//! Two differences from GTSAM's implementation, both about speed and both leaving the fixed
//! point of the iteration unchanged: every variable update starts from the previous estimate
//! (GTSAM restarts each from the initial values), and μ₀ is computed from the residuals of the
//! first least-squares solution, as the paper's Remark 5 says (GTSAM uses the initial values,
//! which on datasets with a poor initial guess gives a μ₀ orders of magnitude larger and many
//! more outer iterations). The ordering and symbolic analysis are done once for the whole run.

use crate::error::SolverError;
use crate::factor::{Factor, Measurement};
use crate::graph::FactorGraph;
use crate::noise::RobustKernel;
use crate::optimizer::{LevenbergMarquardtParams, levenberg_marquardt_core, prepare};
use crate::values::Values;
use serde::{Deserialize, Serialize};

/// The robust loss GNC anneals towards.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GncLoss {
    /// Geman-McClure.
    #[serde(alias = "gm")]
    GemanMcClure,
    /// Truncated least squares (the default of GTSAM 4.3's `GncLMParams`).
    #[default]
    #[serde(alias = "tls")]
    TruncatedLeastSquares,
}

/// Which factors GNC treats as known inliers (weight 1 throughout).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KnownInliers {
    /// None: every factor's weight is estimated.
    None,
    /// Unary factors (priors).
    Priors,
    /// Priors and odometry: between factors of two poses with consecutive indices (default).
    #[default]
    PriorsAndOdometry,
}

impl KnownInliers {
    /// Whether factor `f` is a known inlier under this policy.
    pub fn contains(self, f: &Factor) -> bool {
        let unary = f.keys().len() == 1;
        match self {
            KnownInliers::None => false,
            KnownInliers::Priors => unary,
            KnownInliers::PriorsAndOdometry => {
                unary
                    || (matches!(f.measurement, Measurement::BetweenPose2(_)) && {
                        let k = f.keys();
                        k[0].symbol() == k[1].symbol() && k[1].index() == k[0].index() + 1
                    })
            }
        }
    }
}

/// Parameters of [`Gnc`] (the defaults of GTSAM 4.3's `GncLMParams`: TLS, 100 iterations, μ
/// step 1.4, relative cost tolerance 1e-5, weights tolerance 1e-4, inlier probability 0.99).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GncParams {
    /// The robust loss (default truncated least squares, as GTSAM 4.3).
    pub loss: GncLoss,
    /// Maximum outer (μ) iterations (default 100).
    pub max_iterations: usize,
    /// μ factor per outer iteration (default 1.4; GM divides, TLS multiplies).
    pub mu_step: f64,
    /// Stop when the weighted cost changes by less than this, relative (default 1e-5).
    pub relative_cost_tol: f64,
    /// TLS: stop when every weight is within this of 0 or 1 (default 1e-4).
    pub weights_tol: f64,
    /// Inlier threshold: a factor is an inlier when its error is below
    /// `0.5 · χ²⁻¹(inlier_probability, dim)` (GTSAM `barcSq`; default 0.99).
    pub inlier_probability: f64,
    /// Factors whose weight stays 1 (default priors and odometry).
    pub known_inliers: KnownInliers,
    /// The variable update (LM; default GTSAM's `LevenbergMarquardtParams`).
    pub inner: LevenbergMarquardtParams,
}

impl Default for GncParams {
    fn default() -> Self {
        GncParams {
            loss: GncLoss::TruncatedLeastSquares,
            max_iterations: 100,
            mu_step: 1.4,
            relative_cost_tol: 1e-5,
            weights_tol: 1e-4,
            inlier_probability: 0.99,
            known_inliers: KnownInliers::PriorsAndOdometry,
            inner: LevenbergMarquardtParams::default(),
        }
    }
}

impl GncParams {
    /// Checks every parameter is in range; the error names the field.
    pub fn validate(&self) -> Result<(), SolverError> {
        let bad = |field: &str, v: f64, want: &str| {
            Err(SolverError::InvalidParameter(format!(
                "gnc.{field} = {v}: must be {want}"
            )))
        };
        if !(self.mu_step.is_finite() && self.mu_step > 1.0) {
            return bad("mu_step", self.mu_step, "finite and > 1");
        }
        if !(self.relative_cost_tol.is_finite() && self.relative_cost_tol >= 0.0) {
            return bad(
                "relative_cost_tol",
                self.relative_cost_tol,
                "finite and ≥ 0",
            );
        }
        if !(self.weights_tol.is_finite() && (0.0..0.5).contains(&self.weights_tol)) {
            return bad("weights_tol", self.weights_tol, "in [0, 0.5)");
        }
        if !(self.inlier_probability > 0.0 && self.inlier_probability < 1.0) {
            return bad("inlier_probability", self.inlier_probability, "in (0, 1)");
        }
        Ok(())
    }
}

/// Why GNC stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GncTermination {
    /// μ reached the value where the surrogate equals the robust loss (GM: μ = 1).
    MuConverged,
    /// The weighted cost changed by less than `relative_cost_tol`.
    CostConverged,
    /// Every TLS weight is within `weights_tol` of 0 or 1.
    WeightsConverged,
    /// `max_iterations` outer iterations ran.
    MaxIterations,
    /// Nothing to estimate: every factor is a known inlier, or every residual of the
    /// least-squares solution is already below its inlier threshold.
    NoOutliers,
    /// A variable update failed; the result holds the last good estimate and weights, and
    /// [`GncResult::failure`] the error.
    InnerFailure,
}

/// The outcome of a GNC run: the last estimate, the final weights and why it stopped.
#[derive(Debug)]
pub struct GncResult {
    /// The estimate (all input values; those not touched by factors are unchanged).
    pub values: Values,
    /// Final weight of every factor, in graph order (1 = inlier, 0 = outlier).
    pub weights: Vec<f64>,
    /// Final μ.
    pub mu: f64,
    /// Outer (μ) iterations.
    pub iterations: usize,
    /// LM iterations summed over every variable update (the first least-squares solve included).
    pub inner_iterations: usize,
    /// Weighted cost `Σ w_i · 0.5 ‖R_i r_i‖²` at `values`.
    pub weighted_cost: f64,
    /// Why it stopped.
    pub termination: GncTermination,
    /// The error of the failed variable update (`termination == InnerFailure`).
    pub failure: Option<SolverError>,
}

impl GncResult {
    /// Indices of the factors whose final weight is at least 0.5.
    pub fn inliers(&self) -> Vec<usize> {
        (0..self.weights.len())
            .filter(|&i| self.weights[i] >= 0.5)
            .collect()
    }
}

/// Graduated non-convexity over batch Levenberg-Marquardt (see the module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct Gnc {
    /// Parameters.
    pub params: GncParams,
}

impl Gnc {
    /// A GNC optimiser with `params`.
    pub fn new(params: GncParams) -> Gnc {
        Gnc { params }
    }

    /// Runs GNC on `graph` from `initial`, with the known inliers of `params.known_inliers`.
    /// Errors only for a graph that cannot be optimised at all (the checks of
    /// [`LevenbergMarquardt::optimize`](crate::LevenbergMarquardt::optimize), invalid
    /// parameters, or a failure of the very first least-squares solve); later failures return
    /// the last estimate with [`GncTermination::InnerFailure`].
    pub fn optimize(
        &self,
        graph: &FactorGraph,
        initial: &Values,
    ) -> Result<GncResult, SolverError> {
        let known: Vec<bool> = graph
            .factors()
            .iter()
            .map(|f| self.params.known_inliers.contains(f))
            .collect();
        self.optimize_with_known_inliers(graph, initial, &known)
    }

    /// Runs GNC with an explicit known-inlier mask (`known[i]`: factor `i` keeps weight 1).
    pub fn optimize_with_known_inliers(
        &self,
        graph: &FactorGraph,
        initial: &Values,
        known: &[bool],
    ) -> Result<GncResult, SolverError> {
        let p = &self.params;
        p.validate()?;
        if known.len() != graph.len() {
            return Err(SolverError::InvalidParameter(format!(
                "gnc known-inlier mask has {} entries for {} factors",
                known.len(),
                graph.len()
            )));
        }
        // GNC replaces any robust kernel of the input.
        let base: Vec<Factor> = graph
            .factors()
            .iter()
            .map(|f| f.with_robust(RobustKernel::None))
            .collect();
        let bar_c2: Vec<f64> = base
            .iter()
            .map(|f| 0.5 * chi2_inv(p.inlier_probability, f.measurement.dim()))
            .collect();
        let (mut sys, state0) = prepare(graph, initial)?;
        let n = base.len();
        let mut weights = vec![1.0; n];
        let (mut state, stats) = levenberg_marquardt_core(&mut sys, &base, state0, &p.inner)?;
        let mut inner_iterations = stats.iterations;
        let mut prev_cost = stats.final_error;
        let unknown = known.iter().filter(|k| !**k).count();
        // factor errors u_i at the current estimate
        let errors = |sys: &crate::system::LinearSystem, state: &[crate::values::Variable]| {
            sys.factor_errors(&base, state)
        };
        let u = errors(&sys, &state);
        let mut mu = initial_mu(p.loss, &u, &bar_c2, known);
        let finish = |sys: &crate::system::LinearSystem,
                      state: &[crate::values::Variable],
                      weights: Vec<f64>,
                      mu: f64,
                      iterations: usize,
                      inner_iterations: usize,
                      weighted_cost: f64,
                      termination: GncTermination,
                      failure: Option<SolverError>| GncResult {
            values: sys.values_from(initial, state),
            weights,
            mu,
            iterations,
            inner_iterations,
            weighted_cost,
            termination,
            failure,
        };
        if mu <= 0.0 || unknown == 0 {
            return Ok(finish(
                &sys,
                &state,
                weights,
                mu,
                0,
                inner_iterations,
                prev_cost,
                GncTermination::NoOutliers,
                None,
            ));
        }
        let mut weighted: Vec<Factor> = base.clone();
        let mut u = u;
        let mut termination = GncTermination::MaxIterations;
        let mut iterations = 0;
        let mut cost = prev_cost;
        while iterations < p.max_iterations {
            iterations += 1;
            // weight update at the current estimate
            let mut new_w = weights.clone();
            for i in 0..n {
                if !known[i] {
                    new_w[i] = weight(p.loss, u[i], mu, bar_c2[i]);
                }
                weighted[i].noise = base[i].noise.weighted(new_w[i]);
            }
            // variable update, warm-started from the current estimate
            let (next, stats) =
                match levenberg_marquardt_core(&mut sys, &weighted, state.clone(), &p.inner) {
                    Ok(x) => x,
                    Err(e) => {
                        return Ok(finish(
                            &sys,
                            &state,
                            weights,
                            mu,
                            iterations,
                            inner_iterations,
                            cost,
                            GncTermination::InnerFailure,
                            Some(e),
                        ));
                    }
                };
            state = next;
            weights = new_w;
            inner_iterations += stats.iterations;
            cost = stats.final_error;
            u = errors(&sys, &state);
            let cost_conv = (cost - prev_cost).abs() / prev_cost.max(1e-7) < p.relative_cost_tol;
            let weights_conv = p.loss == GncLoss::TruncatedLeastSquares
                && weights
                    .iter()
                    .all(|w| (w - w.round()).abs() <= p.weights_tol);
            let mu_conv = p.loss == GncLoss::GemanMcClure && (mu - 1.0).abs() < 1e-9;
            if cost_conv || weights_conv || mu_conv {
                // GTSAM checks cost, weights, then μ; report the first that holds
                termination = if cost_conv {
                    GncTermination::CostConverged
                } else if weights_conv {
                    GncTermination::WeightsConverged
                } else {
                    GncTermination::MuConverged
                };
                break;
            }
            mu = match p.loss {
                GncLoss::GemanMcClure => (mu / p.mu_step).max(1.0),
                GncLoss::TruncatedLeastSquares => mu * p.mu_step,
            };
            prev_cost = cost;
        }
        Ok(finish(
            &sys,
            &state,
            weights,
            mu,
            iterations,
            inner_iterations,
            cost,
            termination,
            None,
        ))
    }
}

/// μ₀ of the paper's Remark 5 (GTSAM's `initializeMu`) from the factor errors `u`; ≤ 0 means
/// there is nothing to robustify.
fn initial_mu(loss: GncLoss, u: &[f64], bar_c2: &[f64], known: &[bool]) -> f64 {
    match loss {
        GncLoss::GemanMcClure => u
            .iter()
            .zip(bar_c2)
            .zip(known)
            .filter(|(_, k)| !**k)
            .map(|((u, c), _)| 2.0 * u / c)
            .fold(0.0, f64::max),
        GncLoss::TruncatedLeastSquares => {
            let mut mu = f64::INFINITY;
            for ((&u, &c), &k) in u.iter().zip(bar_c2).zip(known) {
                if !k && 2.0 * u - c > 0.0 {
                    mu = mu.min(c / (2.0 * u - c));
                }
            }
            if (0.0..1e-6).contains(&mu) {
                mu = 1e-6;
            }
            if mu > 0.0 && mu.is_finite() { mu } else { -1.0 }
        }
    }
}

/// GNC weight of a factor with error `u` (= 0.5 ‖R r‖²) at `mu`, threshold `c2` (= c̄²).
pub fn weight(loss: GncLoss, u: f64, mu: f64, c2: f64) -> f64 {
    match loss {
        GncLoss::GemanMcClure => {
            let a = mu * c2;
            let w = a / (u + a);
            w * w
        }
        GncLoss::TruncatedLeastSquares => {
            let upper = (mu + 1.0) / mu * c2;
            let lower = mu / (mu + 1.0) * c2;
            if u >= upper {
                0.0
            } else if u <= lower {
                1.0
            } else {
                ((c2 * mu * (mu + 1.0)).sqrt() / u.sqrt() - mu).clamp(0.0, 1.0)
            }
        }
    }
}

/// Quantile of the χ² distribution with `dof` degrees of freedom (1..=3 here, any ≥ 1 works):
/// the `x` with `P(dof/2, x/2) = p`, by bisection on the regularised incomplete gamma function.
pub fn chi2_inv(p: f64, dof: usize) -> f64 {
    let a = dof as f64 / 2.0;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while gamma_p(a, hi / 2.0) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if gamma_p(a, mid / 2.0) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Regularised lower incomplete gamma `P(a, x)` by its power series (fine for the `x ≲ 50`
/// that χ² quantiles of small `dof` need).
fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    // P(a, x) = x^a e^{-x} / Γ(a + 1) · Σ_n x^n / ((a + 1) ⋯ (a + n))
    let mut term = 1.0;
    let mut sum = 1.0;
    let mut n = 1.0;
    while term > 1e-17 * sum {
        term *= x / (a + n);
        sum += term;
        n += 1.0;
    }
    (a * x.ln() - x - ln_gamma(a + 1.0)).exp() * sum
}

/// `ln Γ(z)` for `z > 0` (Lanczos, g = 7, 9 terms: ~1e-15 relative).
fn ln_gamma(z: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if z < 0.5 {
        // reflection
        let pi = std::f64::consts::PI;
        return (pi / (pi * z).sin()).ln() - ln_gamma(1.0 - z);
    }
    let z = z - 1.0;
    let mut x = G[0];
    for (i, g) in G.iter().enumerate().skip(1) {
        x += g / (z + i as f64);
    }
    let t = z + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (z + 0.5) * t.ln() - t + x.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// χ² quantiles against tabulated values (and GTSAM's `Chi2inv`).
    #[test]
    fn chi2_quantiles_match_tables() {
        for (p, dof, want) in [
            (0.99, 1, 6.634_896_601),
            (0.99, 2, 9.210_340_372),
            (0.99, 3, 11.344_866_73),
            (0.95, 1, 3.841_458_821),
            (0.95, 3, 7.814_727_903),
            (0.5, 2, 1.386_294_361),
        ] {
            let x = chi2_inv(p, dof);
            assert!(
                (x - want).abs() < 1e-7 * want,
                "χ²⁻¹({p}, {dof}) = {x}, want {want}"
            );
        }
        // dof 2 has a closed form: −2 ln(1 − p)
        for p in [0.1, 0.5, 0.9, 0.999] {
            assert!((chi2_inv(p, 2) + 2.0 * (1.0f64 - p).ln()).abs() < 1e-10);
        }
    }

    /// The weight formulas of eq. (12) (GM) and (14) (TLS): GM's weight is the IRLS weight of
    /// the scaled Geman-McClure loss and tends to 1 for μ → ∞; TLS is 1 below, 0 above the
    /// threshold band and continuous across it.
    #[test]
    fn gnc_weights_follow_the_paper() {
        let c2 = 3.0;
        for u in [0.0, 0.5, 3.0, 10.0, 1e4] {
            let w = weight(GncLoss::GemanMcClure, u, 1.0, c2);
            // μ = 1: the Geman-McClure kernel with k² = 2 c̄² on e² = 2u
            let gm = RobustKernel::GemanMcClure {
                k: (2.0 * c2).sqrt(),
            };
            assert!((w - gm.weight((2.0 * u).sqrt())).abs() < 1e-12);
            assert!(weight(GncLoss::GemanMcClure, u, 1e12, c2) > 1.0 - 1e-6);
        }
        for mu in [1e-3, 0.5, 2.0, 100.0] {
            let lower = mu / (mu + 1.0) * c2;
            let upper = (mu + 1.0) / mu * c2;
            assert_eq!(
                weight(GncLoss::TruncatedLeastSquares, lower * 0.99, mu, c2),
                1.0
            );
            assert_eq!(
                weight(GncLoss::TruncatedLeastSquares, upper * 1.01, mu, c2),
                0.0
            );
            let e = 1e-9;
            assert!((weight(GncLoss::TruncatedLeastSquares, lower + e, mu, c2) - 1.0).abs() < 1e-6);
            assert!(weight(GncLoss::TruncatedLeastSquares, upper - e, mu, c2) < 1e-6);
        }
    }

    #[test]
    fn bad_parameters_are_typed_errors_naming_the_field() {
        for (p, field) in [
            (
                GncParams {
                    mu_step: 1.0,
                    ..Default::default()
                },
                "mu_step",
            ),
            (
                GncParams {
                    mu_step: f64::NAN,
                    ..Default::default()
                },
                "mu_step",
            ),
            (
                GncParams {
                    inlier_probability: 1.0,
                    ..Default::default()
                },
                "inlier_probability",
            ),
            (
                GncParams {
                    weights_tol: -1.0,
                    ..Default::default()
                },
                "weights_tol",
            ),
            (
                GncParams {
                    relative_cost_tol: f64::INFINITY,
                    ..Default::default()
                },
                "relative_cost_tol",
            ),
        ] {
            let msg = p.validate().unwrap_err().to_string();
            assert!(msg.contains(field), "{msg}");
        }
        let bad: Result<GncParams, _> = serde_json::from_str(r#"{"mu_stepp": 2.0}"#);
        assert!(bad.is_err());
    }
}
