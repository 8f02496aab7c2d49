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
use crate::factor::Factor;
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
    /// Gauss-Newton met a singular (not positive definite) system after at least one step:
    /// the result is the last estimate, and `key` the variable at the failed pivot. (On the
    /// first linearisation there is no estimate yet: that is [`SolverError::Singular`].)
    Singular {
        /// The variable at the failed pivot.
        key: Key,
    },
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

/// Gauss-Newton: undamped steps. A singular system on the first linearisation is an error;
/// later, the run ends with the last estimate and [`Termination::Singular`].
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
        vars.push(*sys.layout.index.get(k).ok_or(SolverError::UnknownKey(*k))?);
    }
    sys.linearize(graph.factors(), state);
    sys.factorize(0.0, false, 0.0, 0.0)?;
    let joint = sys.covariance(&vars)?;
    let mut out = Vec::with_capacity(vars.len());
    let mut o = 0;
    for &v in &vars {
        let d = sys.layout.dims[v];
        out.push(joint.view((o, o), (d, d)).into_owned());
        o += d;
    }
    Ok(out)
}

/// What one outer iteration of an optimiser did.
pub(crate) enum Step {
    /// Moved to a new estimate with this error.
    Moved(Vec<Variable>, f64),
    /// No step can be taken: stop with this reason (the iteration still counts, as GTSAM's).
    Stop(Termination),
}

/// The part of an optimiser that differs between Gauss-Newton and Levenberg-Marquardt: one outer
/// iteration (relinearisation) from `state` at error `error`. `iteration` is its 1-based number.
pub(crate) trait StepRule {
    fn step(
        &mut self,
        sys: &mut LinearSystem,
        factors: &[Factor],
        state: &[Variable],
        error: f64,
        iteration: usize,
    ) -> Result<Step, SolverError>;
}

/// (initial error, final error, iterations, termination) of an optimisation run.
pub(crate) type LoopStats = (f64, f64, usize, Termination);

/// The optimisation loop both optimisers share (GTSAM's `NonlinearOptimizer::defaultOptimize`):
/// stop at once when the initial error is ≤ `error_tol`; otherwise take steps until a
/// convergence criterion holds between two errors, `max_iterations` is reached, or the rule
/// stops. A singular system after the first iteration ends the run with the last estimate and
/// [`Termination::Singular`]; on the first it is [`SolverError::Singular`]. A non-finite initial
/// error is [`SolverError::NonFiniteError`].
pub(crate) fn optimize_loop(
    sys: &mut LinearSystem,
    factors: &[Factor],
    mut state: Vec<Variable>,
    stop: &StoppingCriteria,
    rule: &mut impl StepRule,
) -> Result<(Vec<Variable>, LoopStats), SolverError> {
    let e0 = sys.error(factors, &state);
    if !e0.is_finite() {
        return Err(SolverError::NonFiniteError { iteration: 0 });
    }
    let mut err = e0;
    let mut it = 0;
    let mut term = Termination::MaxIterations;
    if err <= stop.error_tol {
        term = Termination::Converged;
    }
    while term != Termination::Converged && it < stop.max_iterations {
        let step = match rule.step(sys, factors, &state, err, it + 1) {
            Ok(step) => step,
            Err(SolverError::Singular { key }) if it > 0 => {
                term = Termination::Singular { key };
                break;
            }
            Err(e) => return Err(e),
        };
        it += 1;
        match step {
            Step::Moved(new_state, new_err) => {
                let conv = stop.converged(err, new_err);
                state = new_state;
                err = new_err;
                if conv {
                    term = Termination::Converged;
                }
            }
            Step::Stop(t) => {
                term = t;
                break;
            }
        }
    }
    Ok((state, (e0, err, it, term)))
}

/// Gauss-Newton's step: the undamped normal equations; a non-finite new error is an error.
struct GaussNewtonStep;

impl StepRule for GaussNewtonStep {
    fn step(
        &mut self,
        sys: &mut LinearSystem,
        factors: &[Factor],
        state: &[Variable],
        _error: f64,
        iteration: usize,
    ) -> Result<Step, SolverError> {
        sys.linearize(factors, state);
        sys.factorize(0.0, false, 0.0, 0.0)?;
        let d = sys.solve();
        let new_state = sys.retract(state, &d);
        let new_err = sys.error(factors, &new_state);
        if !new_err.is_finite() {
            return Err(SolverError::NonFiniteError { iteration });
        }
        Ok(Step::Moved(new_state, new_err))
    }
}

/// The GN loop on a prepared system; returns (state, (initial error, final error, iterations,
/// termination)).
pub(crate) fn gauss_newton_core(
    sys: &mut LinearSystem,
    graph: &FactorGraph,
    state: Vec<Variable>,
    stop: &StoppingCriteria,
) -> Result<(Vec<Variable>, LoopStats), SolverError> {
    optimize_loop(sys, graph.factors(), state, stop, &mut GaussNewtonStep)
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

/// Levenberg-Marquardt's step: relinearise once, then try `(H + λD) δ = −g` with growing λ
/// until a step passes the model-fidelity test (then λ shrinks) or λ reaches its upper bound.
/// A failed factorisation or a non-finite trial error counts as a rejection.
struct LevenbergMarquardtStep<'a> {
    p: &'a LevenbergMarquardtParams,
    lambda: f64,
    solves: usize,
}

impl StepRule for LevenbergMarquardtStep<'_> {
    fn step(
        &mut self,
        sys: &mut LinearSystem,
        factors: &[Factor],
        state: &[Variable],
        err: f64,
        _iteration: usize,
    ) -> Result<Step, SolverError> {
        let p = self.p;
        sys.linearize(factors, state);
        loop {
            self.solves += 1;
            let ok = sys
                .factorize(
                    self.lambda,
                    p.diagonal_damping,
                    p.min_diagonal,
                    p.max_diagonal,
                )
                .is_ok();
            if ok {
                let d = sys.solve();
                // predicted decrease of 0.5‖J δ + r‖²: −(gᵀδ + 0.5 δᵀHδ)
                let gd: f64 = sys.g.iter().zip(&d).map(|(a, b)| a * b).sum();
                let lin_change = -(gd + 0.5 * sys.quad(&d));
                if lin_change >= 0.0 {
                    let cand = sys.retract(state, &d);
                    let e = sys.error(factors, &cand);
                    if e.is_finite() {
                        let change = err - e;
                        let fidelity_ok = if lin_change > f64::EPSILON * err {
                            change / lin_change > p.min_model_fidelity
                        } else {
                            change >= 0.0
                        };
                        if fidelity_ok {
                            self.lambda = (self.lambda / p.lambda_factor).max(p.lambda_lower_bound);
                            return Ok(Step::Moved(cand, e));
                        }
                    }
                }
            }
            self.lambda *= p.lambda_factor;
            if self.lambda >= p.lambda_upper_bound {
                return Ok(Step::Stop(Termination::LambdaUpperBound));
            }
        }
    }
}

/// The LM loop on a prepared system. `factors` must have the structure `sys` was built for
/// (same keys in the same order); their noise models may differ (GNC reweights them).
pub(crate) fn levenberg_marquardt_core(
    sys: &mut LinearSystem,
    factors: &[Factor],
    state: Vec<Variable>,
    p: &LevenbergMarquardtParams,
) -> Result<(Vec<Variable>, LmStats), SolverError> {
    let mut rule = LevenbergMarquardtStep {
        p,
        lambda: p.lambda_initial,
        solves: 0,
    };
    let (state, (e0, err, it, term)) = optimize_loop(sys, factors, state, &p.stopping, &mut rule)?;
    Ok((
        state,
        LmStats {
            initial_error: e0,
            final_error: err,
            iterations: it,
            linear_solves: rule.solves,
            lambda: rule.lambda,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;
    use crate::noise::Gaussian;

    /// Gauss-Newton's step for the first `ok` iterations, then a singular system at `key`.
    struct SingularAfter {
        ok: usize,
        key: Key,
    }

    impl StepRule for SingularAfter {
        fn step(
            &mut self,
            sys: &mut LinearSystem,
            factors: &[Factor],
            state: &[Variable],
            error: f64,
            iteration: usize,
        ) -> Result<Step, SolverError> {
            if iteration > self.ok {
                return Err(SolverError::Singular { key: self.key });
            }
            GaussNewtonStep.step(sys, factors, state, error, iteration)
        }
    }

    fn chain() -> (FactorGraph, Values) {
        let s = Gaussian::from_sigmas(&[0.1, 0.1, 0.05]).unwrap();
        let mut g = FactorGraph::new();
        g.add(Factor::prior_pose2(Key::pose(0), Pose2::identity(), s))
            .unwrap();
        for i in 0..3 {
            let m = Pose2::new(1.0, 0.2, 0.4);
            g.add(Factor::between_pose2(Key::pose(i), Key::pose(i + 1), m, s))
                .unwrap();
        }
        let mut v = Values::new();
        for i in 0..4 {
            v.insert_pose(
                Key::pose(i),
                Pose2::new(0.7 * i as f64, -0.3, 0.9 * i as f64),
            )
            .unwrap();
        }
        (g, v)
    }

    /// A system that turns singular after a step ends the run with that step's estimate and
    /// the failed pivot's key, as factrs returns its last values; on the first linearisation
    /// there is no estimate, so it stays an error.
    #[test]
    fn singular_mid_run_returns_the_last_estimate_with_the_reason() {
        let (g, v) = chain();
        let stop = StoppingCriteria::default();
        let key = Key::pose(2);
        // reference: one plain GN iteration
        let (mut sys, state) = prepare(&g, &v).unwrap();
        let one = StoppingCriteria {
            max_iterations: 1,
            ..stop
        };
        let (want, (_, want_err, _, _)) = gauss_newton_core(&mut sys, &g, state, &one).unwrap();

        let (mut sys, state) = prepare(&g, &v).unwrap();
        let mut rule = SingularAfter { ok: 1, key };
        let (got, (e0, err, it, term)) =
            optimize_loop(&mut sys, g.factors(), state, &stop, &mut rule).unwrap();
        assert_eq!(term, Termination::Singular { key });
        assert_eq!(it, 1);
        assert_eq!(got, want);
        assert_eq!(err.to_bits(), want_err.to_bits());
        assert!(err < e0);

        let (mut sys, state) = prepare(&g, &v).unwrap();
        let mut rule = SingularAfter { ok: 0, key };
        let e = optimize_loop(&mut sys, g.factors(), state, &stop, &mut rule).unwrap_err();
        assert!(
            matches!(e, SolverError::Singular { key: k } if k == key),
            "{e}"
        );
    }
}
