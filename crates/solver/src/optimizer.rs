//! Batch nonlinear least squares: Gauss-Newton and Levenberg-Marquardt, as GTSAM runs them.
//!
//! Both minimise `E(x) = 0.5 Σ ‖r_i(x)‖²_Σ` by solving the sparse normal equations
//! `(H + λD) δ = −g` (`H = JᵀJ`, `g = Jᵀr`, whitened) and retracting `x ← x ⊕ δ`.
//! Stopping follows GTSAM's `checkConvergence`: stop when the new error is ≤ `error_tol`, or the
//! absolute decrease ≤ `absolute_error_tol`, or the relative decrease ≤ `relative_error_tol`, or
//! after `max_iterations`. LM's λ schedule is GTSAM's default (fixed factor): a step is accepted
//! when the model fidelity (actual / predicted decrease) exceeds `min_model_fidelity`, then
//! `λ ← λ / factor`; otherwise `λ ← λ · factor`, giving up at `lambda_upper_bound`.

use crate::error::SolverError;
use crate::graph::FactorGraph;
use crate::key::Key;
use crate::system::LinearSystem;
use crate::values::{Values, Variable};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Stopping criteria shared by both optimisers (GTSAM's `NonlinearOptimizerParams`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StoppingCriteria {
    /// Maximum outer iterations (default 100).
    pub max_iterations: usize,
    /// Stop when `(E_old − E_new) / E_old ≤` this (default 1e-5, dimensionless).
    pub relative_error_tol: f64,
    /// Stop when `E_old − E_new ≤` this (default 1e-5, error units).
    pub absolute_error_tol: f64,
    /// Stop when `E_new ≤` this (default 0).
    pub error_tol: f64,
}

impl Default for StoppingCriteria {
    fn default() -> Self {
        StoppingCriteria {
            max_iterations: 100,
            relative_error_tol: 1e-5,
            absolute_error_tol: 1e-5,
            error_tol: 0.0,
        }
    }
}

impl StoppingCriteria {
    /// GTSAM's `checkConvergence(relTol, absTol, errTol, currentError, newError)`.
    pub fn converged(&self, current: f64, new: f64) -> bool {
        if new <= self.error_tol {
            return true;
        }
        let abs = current - new;
        let rel = abs / current;
        abs <= self.absolute_error_tol || rel <= self.relative_error_tol
    }
}

/// Parameters of [`GaussNewton`] (GTSAM `GaussNewtonParams` defaults).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GaussNewtonParams {
    /// Stopping criteria.
    pub stopping: StoppingCriteria,
}

/// Parameters of [`LevenbergMarquardt`] (GTSAM `LevenbergMarquardtParams` defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LevenbergMarquardtParams {
    /// Stopping criteria.
    pub stopping: StoppingCriteria,
    /// Initial damping λ (default 1e-5).
    pub lambda_initial: f64,
    /// Multiplier applied to λ on rejection, divisor on acceptance (default 10).
    pub lambda_factor: f64,
    /// Give up when λ reaches this (default 1e5).
    pub lambda_upper_bound: f64,
    /// Floor of λ (default 0).
    pub lambda_lower_bound: f64,
    /// Minimum actual/predicted decrease ratio to accept a step (default 1e-3).
    pub min_model_fidelity: f64,
    /// Damp with `λ diag(H)` instead of `λ I` (default false, as GTSAM).
    pub diagonal_damping: bool,
    /// Clamp of `diag(H)` under diagonal damping (default 1e-6).
    pub min_diagonal: f64,
    /// Clamp of `diag(H)` under diagonal damping (default 1e32).
    pub max_diagonal: f64,
}

impl Default for LevenbergMarquardtParams {
    fn default() -> Self {
        LevenbergMarquardtParams {
            stopping: StoppingCriteria::default(),
            lambda_initial: 1e-5,
            lambda_factor: 10.0,
            lambda_upper_bound: 1e5,
            lambda_lower_bound: 0.0,
            min_model_fidelity: 1e-3,
            diagonal_damping: false,
            min_diagonal: 1e-6,
            max_diagonal: 1e32,
        }
    }
}

/// Why an optimisation stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// A convergence criterion was met.
    Converged,
    /// `max_iterations` was reached first.
    MaxIterations,
    /// LM could not decrease the error with λ at its upper bound.
    LambdaUpperBound,
}

/// The outcome of an optimisation: the last estimate and how it was reached.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OptimizationResult {
    /// The estimate (all input values; those not touched by factors are unchanged).
    pub values: Values,
    /// Error at the initial values.
    pub initial_error: f64,
    /// Error at `values`.
    pub final_error: f64,
    /// Outer iterations (relinearisations), GTSAM's count.
    pub iterations: usize,
    /// Linear solves including rejected LM trials.
    pub linear_solves: usize,
    /// Final λ (LM only; 0 for GN).
    pub lambda: f64,
    /// Why it stopped.
    pub termination: Termination,
}

pub(crate) fn prepare(
    graph: &FactorGraph,
    initial: &Values,
) -> Result<(LinearSystem, Vec<Variable>), SolverError> {
    // graph.check + graph.check_anchored + the structure, in one pass over the factors
    LinearSystem::new_checked(graph.factors(), initial)
}

/// Gauss-Newton: undamped steps; a singular system is an error.
#[derive(Clone, Copy, Debug, Default)]
pub struct GaussNewton {
    /// Parameters.
    pub params: GaussNewtonParams,
}

impl GaussNewton {
    /// A Gauss-Newton optimiser with `params`.
    pub fn new(params: GaussNewtonParams) -> GaussNewton {
        GaussNewton { params }
    }
    /// Optimises `graph` from `initial`.
    pub fn optimize(
        &self,
        graph: &FactorGraph,
        initial: &Values,
    ) -> Result<OptimizationResult, SolverError> {
        self.optimize_impl(graph, initial, &[]).map(|r| r.0)
    }

    /// Optimises, then returns the marginal covariances of `keys` at the result (same as
    /// [`crate::Marginals::new`] on the result, but reusing the ordering and symbolic analysis:
    /// one structure build instead of two).
    pub fn optimize_with_marginals(
        &self,
        graph: &FactorGraph,
        initial: &Values,
        keys: &[Key],
    ) -> Result<(OptimizationResult, Vec<DMatrix<f64>>), SolverError> {
        self.optimize_impl(graph, initial, keys)
    }

    fn optimize_impl(
        &self,
        graph: &FactorGraph,
        initial: &Values,
        keys: &[Key],
    ) -> Result<(OptimizationResult, Vec<DMatrix<f64>>), SolverError> {
        let (mut sys, state) = prepare(graph, initial)?;
        let (state, stats) = gauss_newton_core(&mut sys, graph, state, &self.params.stopping)?;
        let marg = if keys.is_empty() {
            Vec::new()
        } else {
            marginals_on(&mut sys, graph, &state, keys)?
        };
        let values = sys.values_from(initial, &state);
        Ok((
            OptimizationResult {
                values,
                initial_error: stats.0,
                final_error: stats.1,
                iterations: stats.2,
                linear_solves: stats.2,
                lambda: 0.0,
                termination: stats.3,
            },
            marg,
        ))
    }
}

/// Marginal covariances of `keys` at `state`, reusing `sys`'s structure (undamped H).
fn marginals_on(
    sys: &mut LinearSystem,
    graph: &FactorGraph,
    state: &[Variable],
    keys: &[Key],
) -> Result<Vec<DMatrix<f64>>, SolverError> {
    let mut vars = Vec::with_capacity(keys.len());
    for k in keys {
        vars.push(*sys.index.get(k).ok_or(SolverError::UnknownKey(*k))?);
    }
    sys.linearize(graph.factors(), state);
    sys.factorize(0.0, false, 0.0, 0.0)?;
    let joint = sys.covariance(&vars)?;
    let mut out = Vec::with_capacity(vars.len());
    let mut o = 0;
    for &v in &vars {
        let d = sys.dims[v];
        out.push(joint.view((o, o), (d, d)).into_owned());
        o += d;
    }
    Ok(out)
}

/// (initial error, final error, iterations, termination) of a Gauss-Newton run.
pub(crate) type GnStats = (f64, f64, usize, Termination);

/// GN loop on a prepared system; returns (state, (initial error, final error, iterations,
/// termination)).
pub(crate) fn gauss_newton_core(
    sys: &mut LinearSystem,
    graph: &FactorGraph,
    mut state: Vec<Variable>,
    stop: &StoppingCriteria,
) -> Result<(Vec<Variable>, GnStats), SolverError> {
    let factors = graph.factors();
    let e0 = sys.error(factors, &state);
    if !e0.is_finite() {
        return Err(SolverError::NonFiniteError { iteration: 0 });
    }
    let mut err = e0;
    let mut it = 0;
    let mut term = Termination::MaxIterations;
    if err <= stop.error_tol {
        return Ok((state, (e0, err, 0, Termination::Converged)));
    }
    while it < stop.max_iterations {
        sys.linearize(factors, &state);
        sys.factorize(0.0, false, 0.0, 0.0)?;
        let d = sys.solve();
        let new_state = sys.retract(&state, &d);
        let new_err = sys.error(factors, &new_state);
        it += 1;
        if !new_err.is_finite() {
            return Err(SolverError::NonFiniteError { iteration: it });
        }
        let conv = stop.converged(err, new_err);
        state = new_state;
        err = new_err;
        if conv {
            term = Termination::Converged;
            break;
        }
    }
    Ok((state, (e0, err, it, term)))
}

/// Levenberg-Marquardt with GTSAM's λ schedule; a failed factorisation raises λ.
#[derive(Clone, Copy, Debug, Default)]
pub struct LevenbergMarquardt {
    /// Parameters.
    pub params: LevenbergMarquardtParams,
}

impl LevenbergMarquardt {
    /// An LM optimiser with `params`.
    pub fn new(params: LevenbergMarquardtParams) -> LevenbergMarquardt {
        LevenbergMarquardt { params }
    }
    /// Optimises `graph` from `initial`.
    pub fn optimize(
        &self,
        graph: &FactorGraph,
        initial: &Values,
    ) -> Result<OptimizationResult, SolverError> {
        self.optimize_impl(graph, initial, &[]).map(|r| r.0)
    }

    /// Optimises, then returns the marginal covariances of `keys` at the result from the
    /// undamped system (reusing the ordering and symbolic analysis).
    pub fn optimize_with_marginals(
        &self,
        graph: &FactorGraph,
        initial: &Values,
        keys: &[Key],
    ) -> Result<(OptimizationResult, Vec<DMatrix<f64>>), SolverError> {
        self.optimize_impl(graph, initial, keys)
    }

    fn optimize_impl(
        &self,
        graph: &FactorGraph,
        initial: &Values,
        keys: &[Key],
    ) -> Result<(OptimizationResult, Vec<DMatrix<f64>>), SolverError> {
        let (mut sys, state) = prepare(graph, initial)?;
        let (state, stats) =
            levenberg_marquardt_core(&mut sys, graph.factors(), state, &self.params)?;
        let (e0, err, it, solves, lambda, term) = (
            stats.initial_error,
            stats.final_error,
            stats.iterations,
            stats.linear_solves,
            stats.lambda,
            stats.termination,
        );
        let marg = if keys.is_empty() {
            Vec::new()
        } else {
            marginals_on(&mut sys, graph, &state, keys)?
        };
        let values = sys.values_from(initial, &state);
        Ok((
            OptimizationResult {
                values,
                initial_error: e0,
                final_error: err,
                iterations: it,
                linear_solves: solves,
                lambda,
                termination: term,
            },
            marg,
        ))
    }
}

/// What one Levenberg-Marquardt run on a prepared system reports.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LmStats {
    pub initial_error: f64,
    pub final_error: f64,
    pub iterations: usize,
    pub linear_solves: usize,
    pub lambda: f64,
    pub termination: Termination,
}

/// The LM loop on a prepared system. `factors` must have the structure `sys` was built for
/// (same keys in the same order); their noise models may differ (GNC reweights them).
pub(crate) fn levenberg_marquardt_core(
    sys: &mut LinearSystem,
    factors: &[crate::factor::Factor],
    state: Vec<Variable>,
    p: &LevenbergMarquardtParams,
) -> Result<(Vec<Variable>, LmStats), SolverError> {
    let e0 = sys.error(factors, &state);
    if !e0.is_finite() {
        return Err(SolverError::NonFiniteError { iteration: 0 });
    }
    let mut state = state;
    let mut err = e0;
    let mut lambda = p.lambda_initial;
    let mut it = 0;
    let mut solves = 0;
    let mut term = Termination::MaxIterations;
    if err <= p.stopping.error_tol {
        term = Termination::Converged;
    }
    'outer: while term != Termination::Converged && it < p.stopping.max_iterations {
        sys.linearize(factors, &state);
        let mut new_err;
        loop {
            solves += 1;
            let ok = sys
                .factorize(lambda, p.diagonal_damping, p.min_diagonal, p.max_diagonal)
                .is_ok();
            let mut accepted = false;
            new_err = err;
            if ok {
                let d = sys.solve();
                // predicted decrease of 0.5‖J δ + r‖²: −(gᵀδ + 0.5 δᵀHδ)
                let gd: f64 = sys.g.iter().zip(&d).map(|(a, b)| a * b).sum();
                let lin_change = -(gd + 0.5 * sys.quad(&d));
                if lin_change >= 0.0 {
                    let cand = sys.retract(&state, &d);
                    let e = sys.error(factors, &cand);
                    if e.is_finite() {
                        let change = err - e;
                        let fidelity_ok = if lin_change > f64::EPSILON * err {
                            change / lin_change > p.min_model_fidelity
                        } else {
                            change >= 0.0
                        };
                        if fidelity_ok {
                            accepted = true;
                            new_err = e;
                            state = cand;
                        }
                    }
                }
            }
            if accepted {
                lambda = (lambda / p.lambda_factor).max(p.lambda_lower_bound);
                break;
            }
            lambda *= p.lambda_factor;
            if lambda >= p.lambda_upper_bound {
                it += 1;
                term = Termination::LambdaUpperBound;
                break 'outer;
            }
        }
        it += 1;
        let conv = p.stopping.converged(err, new_err);
        err = new_err;
        if conv {
            term = Termination::Converged;
        }
    }
    Ok((
        state,
        LmStats {
            initial_error: e0,
            final_error: err,
            iterations: it,
            linear_solves: solves,
            lambda,
            termination: term,
        },
    ))
}

/// Wall time (ms) of each phase of one Gauss-Newton iteration on `graph` at `values`:
/// `[checks + ordering + symbolic (paid once per solve), linearise, factorise, solve,
/// retract + error, result values (once per solve)]`. For benchmarks and profiling.
#[doc(hidden)]
pub fn profile_phases(graph: &FactorGraph, values: &Values) -> Result<[f64; 6], SolverError> {
    use std::time::Instant;
    let t0 = Instant::now();
    let (mut sys, state) = prepare(graph, values)?;
    let t1 = Instant::now();
    sys.linearize(graph.factors(), &state);
    let t2 = Instant::now();
    sys.factorize(0.0, false, 0.0, 0.0)?;
    let t3 = Instant::now();
    let d = sys.solve();
    let t4 = Instant::now();
    let s2 = sys.retract(&state, &d);
    let _ = sys.error(graph.factors(), &s2);
    let t5 = Instant::now();
    let _ = sys.values_from(values, &s2);
    let t6 = Instant::now();
    let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
    Ok([
        ms(t0, t1),
        ms(t1, t2),
        ms(t2, t3),
        ms(t3, t4),
        ms(t4, t5),
        ms(t5, t6),
    ])
}
