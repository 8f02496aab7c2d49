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
//! Differences from GTSAM's implementation. Three about speed, leaving the fixed point of the
//! iteration unchanged: every variable update starts from the previous estimate (GTSAM
//! restarts each from the initial values); μ₀ is computed from the residuals of the first
//! least-squares solution, as the paper's Remark 5 says (GTSAM uses the initial values, which
//! on datasets with a poor initial guess gives a μ₀ orders of magnitude larger and many more
//! outer iterations); and the variable updates run on a system of the factors of non-zero
//! weight only ([`GncParams::drop_zero_weights`]), rebuilt when that set changes: a TLS weight
//! of 0 adds nothing to `H`, but a wrong long-range closure left in the sparsity pattern adds
//! its fill to `L`.
//!
//! One about the result, [`GncParams::recheck_rounds`]: a **consistency re-check** after the
//! GNC loop. GNC's fixed point is a local minimum of `Σ min(u_i, c̄²_i)`: on INTEL with as many
//! wrong closures as true ones it kept 2 of 785 wrong closures, lost 3 true ones, and the map
//! bent around them (8 % of its diameter off). The re-check takes the factors of weight ≥ 0.5,
//! solves them by plain LM, linearises at the result and tests every unknown factor against
//! all the others with the χ² statistic of its whitened residual `r` and hat block
//! `P = J H⁻¹ Jᵀ` (`H` of the kept factors): a kept factor by its leave-one-out statistic
//! `rᵀ (I − P)⁻¹ r` (the residual it would have if it were removed, against that residual's
//! covariance), a rejected one by its addition statistic `rᵀ (I + P)⁻¹ r`, both against
//! `χ²⁻¹(p, dim) = 2 c̄²`. Every consistent rejected factor is admitted and the most
//! inconsistent kept one rejected, then LM again, until nothing changes. A kept wrong closure
//! that bends the map has a small residual but a large leave-one-out statistic (it is the only
//! thing holding the bend); a true closure the bend pushed out is consistent again once the
//! bend is gone. `P` comes from forward solves restricted to the elimination-tree paths of the
//! factor's variables (`LinearSystem::leverage_of` in `system/mod.rs`); no covariance is formed.

use crate::error::SolverError;
use crate::factor::{Factor, Measurement};
use crate::graph::FactorGraph;
use crate::noise::RobustKernel;
use crate::optimizer::{LevenbergMarquardtParams, LmStats, levenberg_marquardt_core, prepare};
use crate::system::{LinearSystem, NONE};
use crate::values::{Values, Variable};
use nalgebra::{Matrix3, Vector3};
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
    /// Run each variable update on a system of the factors of non-zero weight only, rebuilt
    /// when that set changes (default true; same iterates up to rounding, much less fill in
    /// `L` once wrong closures are rejected). False: one system of every factor (GTSAM's way).
    pub drop_zero_weights: bool,
    /// Consistency re-check after GNC, at most this many LM runs (default 20; 0 = off, GTSAM's
    /// GNC). See the module docs.
    pub recheck_rounds: usize,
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
            drop_zero_weights: true,
            recheck_rounds: 20,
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
    /// LM iterations summed over every variable update (the first least-squares solve and the
    /// re-check included).
    pub inner_iterations: usize,
    /// LM runs of the consistency re-check (0 when off or not reached).
    pub recheck_rounds: usize,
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
        let errors = |sys: &LinearSystem, state: &[Variable]| sys.factor_errors(&base, state);
        let u = errors(&sys, &state);
        let mut mu = initial_mu(p.loss, &u, &bar_c2, known);
        let finish = |sys: &LinearSystem,
                      state: &[Variable],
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
            recheck_rounds: 0,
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
        let mut active = ActiveSet::all(&base);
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
            }
            // variable update on the factors of non-zero weight, warm-started
            let step = active
                .update(&sys, &base, &new_w, initial, p.drop_zero_weights)
                .and_then(|()| active.solve(&mut sys, &base, &new_w, &state, &p.inner));
            let (next, stats) = match step {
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
        if p.recheck_rounds == 0 {
            return Ok(finish(
                &sys,
                &state,
                weights,
                mu,
                iterations,
                inner_iterations,
                cost,
                termination,
                None,
            ));
        }
        let inliers: Vec<bool> = weights.iter().map(|&w| w >= 0.5).collect();
        match recheck(
            &sys,
            &base,
            known,
            &bar_c2,
            initial,
            state.clone(),
            inliers,
            p.recheck_rounds,
            &p.inner,
        ) {
            Ok(rc) => {
                let w = rc
                    .inliers
                    .iter()
                    .map(|&k| if k { 1.0 } else { 0.0 })
                    .collect();
                let mut r = finish(
                    &sys,
                    &rc.state,
                    w,
                    mu,
                    iterations,
                    inner_iterations + rc.inner_iterations,
                    rc.cost,
                    termination,
                    None,
                );
                r.recheck_rounds = rc.rounds;
                Ok(r)
            }
            Err(e) => Ok(finish(
                &sys,
                &state,
                weights,
                mu,
                iterations,
                inner_iterations,
                cost,
                GncTermination::InnerFailure,
                Some(e),
            )),
        }
    }
}

/// The system GNC's variable updates run on: the factors of non-zero weight.
///
/// A factor of weight 0 adds nothing to `H`, `g` or the error, but in the full system its
/// variable pair keeps its place in the sparsity pattern, and with it its fill in `L`: random
/// long-range wrong closures make `L` many times denser than the clean graph's (M3500 with as
/// many wrong closures as true ones: ≈ 40× the time per factorisation). So whenever the set of
/// non-zero weights changes, the variable update gets a system built for that set alone (AMD
/// ordering and symbolic analysis again); its iterates are the full system's up to rounding.
/// Variables that only zero-weight factors touch keep their value, as in the full system (zero
/// gradient, so a zero step).
struct ActiveSet {
    /// The factors with their current weights, for the full system.
    weighted: Vec<Factor>,
    /// `None` while every factor has a non-zero weight.
    sub: Option<SubSystem>,
}

struct SubSystem {
    /// Indices (graph order) of the factors of non-zero weight.
    members: Vec<usize>,
    sys: LinearSystem,
    /// Per variable of `sys`: its index in the full system.
    var_map: Vec<usize>,
    /// The members with their current weights.
    factors: Vec<Factor>,
}

impl ActiveSet {
    fn all(base: &[Factor]) -> ActiveSet {
        ActiveSet {
            weighted: base.to_vec(),
            sub: None,
        }
    }

    /// Rebuilds the system when the set of non-zero weights `w` changed.
    fn update(
        &mut self,
        full: &LinearSystem,
        base: &[Factor],
        w: &[f64],
        initial: &Values,
        enabled: bool,
    ) -> Result<(), SolverError> {
        let members: Vec<usize> = (0..w.len()).filter(|&i| w[i] > 0.0).collect();
        if !enabled || members.len() == w.len() {
            self.sub = None;
            return Ok(());
        }
        if self.sub.as_ref().is_some_and(|s| s.members == members) {
            return Ok(());
        }
        let factors: Vec<Factor> = members.iter().map(|&i| base[i]).collect();
        let sys = LinearSystem::new(&factors, initial)?;
        let var_map = sys
            .layout
            .keys
            .iter()
            .map(|k| full.layout.index[k])
            .collect();
        self.sub = Some(SubSystem {
            members,
            sys,
            var_map,
            factors,
        });
        Ok(())
    }

    /// LM on the weighted factors from `state` (full system order); returns the new state in
    /// the same order.
    fn solve(
        &mut self,
        full: &mut LinearSystem,
        base: &[Factor],
        w: &[f64],
        state: &[Variable],
        inner: &LevenbergMarquardtParams,
    ) -> Result<(Vec<Variable>, LmStats), SolverError> {
        match &mut self.sub {
            None => {
                for (i, f) in self.weighted.iter_mut().enumerate() {
                    f.noise = base[i].noise.weighted(w[i]);
                }
                levenberg_marquardt_core(full, &self.weighted, state.to_vec(), inner)
            }
            Some(s) => {
                for (f, &i) in s.factors.iter_mut().zip(&s.members) {
                    f.noise = base[i].noise.weighted(w[i]);
                }
                let sub_state: Vec<Variable> = s.var_map.iter().map(|&v| state[v]).collect();
                let (x, stats) =
                    levenberg_marquardt_core(&mut s.sys, &s.factors, sub_state, inner)?;
                let mut out = state.to_vec();
                for (&v, xj) in s.var_map.iter().zip(x) {
                    out[v] = xj;
                }
                Ok((out, stats))
            }
        }
    }
}

/// What the consistency re-check ends with.
struct Recheck {
    state: Vec<Variable>,
    inliers: Vec<bool>,
    rounds: usize,
    inner_iterations: usize,
    cost: f64,
}

/// The consistency re-check after GNC (see the module docs): plain LM on the factors GNC kept,
/// then each unknown factor's χ² statistic against the others; admit every rejected factor
/// that is consistent, reject the kept one that is the most inconsistent; again until nothing
/// changes or `max_rounds` LM runs.
#[allow(clippy::too_many_arguments)]
fn recheck(
    full: &LinearSystem,
    base: &[Factor],
    known: &[bool],
    bar_c2: &[f64],
    initial: &Values,
    mut state: Vec<Variable>,
    mut inliers: Vec<bool>,
    max_rounds: usize,
    inner: &LevenbergMarquardtParams,
) -> Result<Recheck, SolverError> {
    let n = base.len();
    let mut rounds = 0;
    let mut inner_iterations = 0;
    let mut cost;
    let mut full_to_sub = vec![NONE; full.layout.keys.len()];
    loop {
        rounds += 1;
        let members: Vec<usize> = (0..n).filter(|&i| inliers[i]).collect();
        let factors: Vec<Factor> = members.iter().map(|&i| base[i]).collect();
        let mut sys = LinearSystem::new(&factors, initial)?;
        full_to_sub.fill(NONE);
        let var_map: Vec<usize> = sys
            .layout
            .keys
            .iter()
            .map(|k| full.layout.index[k])
            .collect();
        for (j, &v) in var_map.iter().enumerate() {
            full_to_sub[v] = j as u32;
        }
        let sub_state: Vec<Variable> = var_map.iter().map(|&v| state[v]).collect();
        let (x, stats) = levenberg_marquardt_core(&mut sys, &factors, sub_state, inner)?;
        inner_iterations += stats.iterations;
        cost = stats.final_error;
        for (&v, xj) in var_map.iter().zip(&x) {
            state[v] = *xj;
        }
        if rounds >= max_rounds {
            break;
        }
        sys.linearize(&factors, &x);
        if sys.factorize(0.0, false, 0.0, 0.0).is_err() {
            break;
        }
        let mut worst: Option<(f64, usize)> = None;
        let mut admit = Vec::new();
        for i in 0..n {
            if known[i] {
                continue;
            }
            let fv = full.layout.fvars[i];
            let sv = [
                full_to_sub[fv[0] as usize],
                if fv[1] == NONE {
                    NONE
                } else {
                    full_to_sub[fv[1] as usize]
                },
            ];
            if sv[0] == NONE || (fv[1] != NONE && sv[1] == NONE) {
                continue; // a variable no kept factor touches: untestable
            }
            let va = &state[fv[0] as usize];
            let vb = if fv[1] == NONE {
                va
            } else {
                &state[fv[1] as usize]
            };
            let (lin, _) = base[i].linearize_whitened(va, vb);
            let d = base[i].measurement.dim();
            let p = sys.leverage_of(sv, &lin.j, d);
            let Some(stat) = consistency(&lin.r, &p, d, inliers[i]) else {
                continue;
            };
            let ratio = stat / (2.0 * bar_c2[i]);
            if inliers[i] && ratio > 1.0 && worst.is_none_or(|(r, _)| ratio > r) {
                worst = Some((ratio, i));
            }
            if !inliers[i] && ratio <= 1.0 {
                admit.push(i);
            }
        }
        if worst.is_none() && admit.is_empty() {
            break;
        }
        for i in admit {
            inliers[i] = true;
        }
        if let Some((_, i)) = worst {
            inliers[i] = false;
        }
    }
    Ok(Recheck {
        state,
        inliers,
        rounds,
        inner_iterations,
        cost,
    })
}

/// χ² statistic of a factor with whitened residual `r` (dimension `d`) and hat block
/// `p = J H⁻¹ Jᵀ` against the other factors: kept (`included`), the leave-one-out statistic
/// `rᵀ (I − P)⁻¹ r`; rejected, the addition statistic `rᵀ (I + P)⁻¹ r`. `None` when `I − P`
/// is not positive definite (the factor alone determines part of the estimate: untestable).
fn consistency(r: &Vector3<f64>, p: &Matrix3<f64>, d: usize, included: bool) -> Option<f64> {
    let mut c = Matrix3::identity();
    for a in 0..d {
        for b in 0..d {
            c[(a, b)] += if included { -p[(a, b)] } else { p[(a, b)] };
        }
    }
    // relative floor on the pivots: I − P with P ≈ I is untestable, not infinitely wrong
    let ch = c.cholesky()?;
    let l = ch.l();
    #[expect(
        clippy::neg_cmp_op_on_partial_ord,
        reason = "a NaN pivot must fail the test"
    )]
    if (0..d).any(|k| !(l[(k, k)] * l[(k, k)] > 1e-9)) {
        return None;
    }
    let y = ch.solve(r);
    Some(r.dot(&y))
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

    /// Three laps of a circle (40 poses a lap) with noisy odometry, true closures one lap apart
    /// every 4 poses, and one wrong closure claiming poses 10 and 70 (opposite sides of the
    /// circle) coincide. Returns the graph, the odometry initial values and the wrong closure's
    /// index (the last factor).
    fn laps() -> (FactorGraph, Values, usize) {
        use crate::geometry::Pose2;
        use crate::key::Key;
        use crate::noise::Gaussian;
        use nlslam_seed::{Purpose, Stream};
        use rand::RngExt;
        let mut rng = Stream::new(7, "solver-gnc-recheck", Purpose::Other("test"));
        let s = Gaussian::from_sigmas(&[0.1, 0.1, 0.05]).unwrap();
        let n = 120usize;
        let turn = std::f64::consts::TAU / 40.0;
        let truth: Vec<Pose2> = (0..n)
            .scan(Pose2::identity(), |p, i| {
                if i > 0 {
                    *p = p.compose(&Pose2::new(1.0, 0.0, turn));
                }
                Some(*p)
            })
            .collect();
        let mut g = FactorGraph::new();
        let mut init = Values::new();
        g.add(Factor::prior_pose2(
            Key::pose(0),
            truth[0],
            Gaussian::from_sigmas(&[1e-3, 1e-3, 1e-4]).unwrap(),
        ))
        .unwrap();
        init.insert_pose(Key::pose(0), truth[0]).unwrap();
        let mut odo = truth[0];
        for i in 1..n {
            let z = truth[i - 1].between(&truth[i]);
            let z = Pose2::new(
                z.x + rng.random_range(-0.03..0.03),
                z.y + rng.random_range(-0.03..0.03),
                z.theta + rng.random_range(-0.01..0.01),
            );
            let (a, b) = (Key::pose(i as u64 - 1), Key::pose(i as u64));
            g.add(Factor::between_pose2(a, b, z, s)).unwrap();
            odo = odo.compose(&z);
            init.insert_pose(b, odo).unwrap();
        }
        for i in (40..n).step_by(4) {
            let m = truth[i - 40].between(&truth[i]);
            g.add(Factor::between_pose2(
                Key::pose(i as u64 - 40),
                Key::pose(i as u64),
                m,
                s,
            ))
            .unwrap();
        }
        let w = g
            .add(Factor::between_pose2(
                Key::pose(10),
                Key::pose(70),
                Pose2::new(0.5, 0.0, 0.1),
                s,
            ))
            .unwrap();
        (g, init, w)
    }

    /// The re-check rejects a kept wrong closure that bends the map and re-admits the true
    /// closures the bend pushed out, ending at the least-squares minimum of the true closures.
    #[test]
    fn recheck_swaps_a_kept_wrong_closure_for_the_true_ones_it_displaced() {
        let (g, init, wrong) = laps();
        let base: Vec<Factor> = g.factors().to_vec();
        let known: Vec<bool> = base
            .iter()
            .map(|f| KnownInliers::PriorsAndOdometry.contains(f))
            .collect();
        let bar_c2: Vec<f64> = base
            .iter()
            .map(|f| 0.5 * chi2_inv(0.99, f.measurement.dim()))
            .collect();
        let (sys, state) = prepare(&g, &init).unwrap();
        // GNC's bad end: the wrong closure kept, the two true closures nearest to it lost
        let mut inliers = vec![true; base.len()];
        let lost: Vec<usize> = (0..base.len())
            .filter(|&i| {
                let k = base[i].keys();
                !known[i] && i != wrong && [8u64, 68].contains(&k[0].index())
            })
            .collect();
        assert_eq!(lost.len(), 2);
        for &i in &lost {
            inliers[i] = false;
        }
        let rc = recheck(
            &sys,
            &base,
            &known,
            &bar_c2,
            &init,
            state,
            inliers,
            20,
            &LevenbergMarquardtParams::default(),
        )
        .unwrap();
        assert!(!rc.inliers[wrong], "wrong closure kept");
        for i in 0..base.len() {
            if i != wrong {
                assert!(rc.inliers[i], "true closure {i} rejected");
            }
        }
        assert!(rc.rounds <= 5, "{} rounds", rc.rounds);
        let mut clean = FactorGraph::new();
        for (i, f) in base.iter().enumerate() {
            if i != wrong {
                clean.add(*f).unwrap();
            }
        }
        let want = crate::LevenbergMarquardt::default()
            .optimize(&clean, &init)
            .unwrap();
        let got = sys.values_from(&init, &rc.state);
        for (k, v) in want.values.iter() {
            let (crate::values::Variable::Pose2(a), Some(crate::values::Variable::Pose2(b))) =
                (v, got.get(k))
            else {
                panic!("{k:?}");
            };
            assert!((a.x - b.x).hypot(a.y - b.y) < 1e-4, "{k:?}");
        }
    }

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
