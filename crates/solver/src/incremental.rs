//! Incremental solving for the per-step loop: add variables and factors, re-solve warm-started.
//!
//! Each [`IncrementalSolver::update`] appends new values and factors, then:
//! * if the new factors only attach new *leaf* variables (each new variable is reached by one new
//!   factor from an existing variable, e.g. plain odometry), the new variables are set where
//!   their factor's residual is zero. The optimum of the other variables is unchanged, so no solve
//!   is needed (exact when the previous estimate was the optimum);
//! * otherwise it runs warm-started Gauss-Newton steps (up to `max_iterations`, GTSAM-style
//!   stopping). The structure (ordering, CSC pattern, symbolic Cholesky) is rebuilt only when
//!   variables or variable pairs were added; otherwise the cached symbolic analysis is reused.
//!   If a Gauss-Newton step would raise the error, it falls back to Levenberg-Marquardt.
//!
//! [`IncrementalSolver::marginal_covariances`] returns covariance blocks of the requested keys
//! from the undamped system linearised at the current estimate.

use crate::error::SolverError;
use crate::factor::{Factor, Measurement};
use crate::geometry::Point2;
use crate::graph::{FactorGraph, UnionFind};
use crate::key::Key;
use crate::optimizer::{LevenbergMarquardt, LevenbergMarquardtParams, StoppingCriteria};
use crate::system::LinearSystem;
use crate::values::{Values, Variable};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// Parameters of the [`IncrementalSolver`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct IncrementalParams {
    /// Gauss-Newton steps per update at most (default 1, as iSAM2); stopping as GTSAM's.
    pub max_iterations: usize,
    /// Convergence test between steps (GTSAM defaults; its `max_iterations` is unused).
    pub stopping: StoppingCriteria,
    /// Place new leaf variables analytically and skip the solve (default true).
    pub leaf_shortcut: bool,
    /// LM parameters for the fallback when a Gauss-Newton step raises the error.
    pub fallback: LevenbergMarquardtParams,
}

impl Default for IncrementalParams {
    fn default() -> Self {
        IncrementalParams {
            max_iterations: 1,
            stopping: StoppingCriteria::default(),
            leaf_shortcut: true,
            fallback: LevenbergMarquardtParams::default(),
        }
    }
}

/// What one update did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateReport {
    /// Error of the whole graph before the solve (new variables at their initial values).
    pub error_before: f64,
    /// Error after.
    pub error_after: f64,
    /// Gauss-Newton steps taken (0 for the leaf shortcut).
    pub iterations: usize,
    /// True when the ordering and symbolic analysis were rebuilt.
    pub rebuilt_structure: bool,
    /// True when new leaves were placed analytically without a solve.
    pub leaf_shortcut: bool,
    /// True when the LM fallback ran.
    pub fallback: bool,
}

/// An incremental factor-graph solver (see the module docs).
pub struct IncrementalSolver {
    params: IncrementalParams,
    graph: FactorGraph,
    values: Values,
    /// Variable id (first-appearance order) of each key, for anchoring checks.
    ids: BTreeMap<Key, usize>,
    uf: UnionFind,
    anchored: Vec<bool>,
    pairs: BTreeSet<(Key, Key)>,
    sys: Option<LinearSystem>,
    structure_dirty: bool,
    /// The system holds a factorisation of the undamped H at the current estimate.
    factorized_current: bool,
}

impl IncrementalSolver {
    /// An empty solver.
    pub fn new(params: IncrementalParams) -> IncrementalSolver {
        IncrementalSolver {
            params,
            graph: FactorGraph::new(),
            values: Values::new(),
            ids: BTreeMap::new(),
            uf: UnionFind::new(0),
            anchored: Vec::new(),
            pairs: BTreeSet::new(),
            sys: None,
            structure_dirty: true,
            factorized_current: false,
        }
    }

    /// Replaces the parameters (takes effect at the next update).
    pub fn set_params(&mut self, params: IncrementalParams) {
        self.params = params;
    }
    /// The current estimate.
    pub fn estimate(&self) -> &Values {
        &self.values
    }
    /// All factors so far.
    pub fn graph(&self) -> &FactorGraph {
        &self.graph
    }
    /// Current total error.
    pub fn error(&self) -> Result<f64, SolverError> {
        self.graph.error(&self.values)
    }

    fn id(&mut self, k: Key) -> usize {
        if let Some(&i) = self.ids.get(&k) {
            return i;
        }
        let i = self.ids.len();
        self.ids.insert(k, i);
        self.uf_push();
        i
    }

    fn uf_push(&mut self) {
        let n = self.anchored.len();
        let mut uf = std::mem::replace(&mut self.uf, UnionFind::new(0));
        uf.grow(n + 1);
        self.uf = uf;
        self.anchored.push(false);
    }

    /// Adds `new_values` (keys must be new) and `new_factors` (whose keys must exist in the
    /// estimate or in `new_values`), then re-solves (see the module docs). On a validation
    /// error (duplicate or missing key, wrong type, non-finite value, unanchored) nothing is
    /// added; if the solve itself fails (singular system), the factors stay added and the
    /// estimate is the last one.
    pub fn update(
        &mut self,
        new_factors: &[Factor],
        new_values: &Values,
    ) -> Result<UpdateReport, SolverError> {
        // validate everything before touching state
        for (k, _) in new_values.iter() {
            if self.values.contains(k) {
                return Err(SolverError::DuplicateKey(k));
            }
        }
        let base = self.graph.len();
        for (i, f) in new_factors.iter().enumerate() {
            f.validate(base + i)?;
            for (k, t) in f.keys().iter().zip(f.measurement.var_types()) {
                let v = self.values.get(*k).or_else(|| new_values.get(*k));
                match v {
                    None => {
                        return Err(SolverError::MissingVariable {
                            factor: base + i,
                            key: *k,
                        });
                    }
                    Some(v) if v.dim() != t.dim() => {
                        return Err(SolverError::WrongVariableType {
                            factor: base + i,
                            key: *k,
                            expected: t.name(),
                            found: v.type_name(),
                        });
                    }
                    _ => {}
                }
            }
        }
        // anchoring, on a copy of the union-find
        let saved = (self.ids.clone(), self.uf.clone(), self.anchored.clone());
        for f in new_factors {
            let k = f.keys();
            let a = self.id(k[0]);
            if k.len() == 2 {
                let b = self.id(k[1]);
                let (ra, rb) = (self.uf.find(a), self.uf.find(b));
                let anch = self.anchored[ra] || self.anchored[rb];
                self.uf.union(a, b);
                let r = self.uf.find(a);
                self.anchored[r] = anch;
            } else {
                let r = self.uf.find(a);
                self.anchored[r] = true;
            }
        }
        let mut unanchored = None;
        for f in new_factors {
            for k in f.keys() {
                let r = self.uf.find(self.ids[k]);
                if !self.anchored[r] {
                    unanchored = Some(*k);
                }
            }
        }
        if let Some(key) = unanchored {
            (self.ids, self.uf, self.anchored) = saved;
            return Err(SolverError::Unanchored { key });
        }
        // commit
        let leaf = if self.params.leaf_shortcut {
            self.leaf_extension(new_factors, new_values)
        } else {
            None
        };
        for (k, v) in new_values.iter() {
            self.values.set(k, *v);
        }
        for f in new_factors {
            let k = f.keys();
            if k.len() == 2 {
                let p = (k[0].min(k[1]), k[0].max(k[1]));
                if self.pairs.insert(p) {
                    self.structure_dirty = true;
                }
            }
            self.graph.add(*f)?;
        }
        if !new_values.is_empty() {
            self.structure_dirty = true;
        }
        self.factorized_current = false;
        let mut rep = UpdateReport::default();
        if let Some(new_ends) = leaf {
            for (f, k) in new_factors.iter().zip(new_ends) {
                self.place_leaf(f, k);
            }
            rep.leaf_shortcut = true;
            return Ok(rep);
        }
        self.solve(&mut rep)?;
        Ok(rep)
    }

    /// True when each new factor joins exactly one new variable to old ones, and each new
    /// variable is reached by exactly one new factor, of an invertible kind.
    /// The new end of each factor.
    fn leaf_extension(&self, fs: &[Factor], nv: &Values) -> Option<Vec<Key>> {
        if self.graph.is_empty() || fs.is_empty() {
            return None;
        }
        let mut seen = BTreeSet::new();
        let mut ends = Vec::with_capacity(fs.len());
        for f in fs {
            let k = f.keys();
            if k.len() != 2 {
                return None;
            }
            let (new0, new1) = (nv.contains(k[0]), nv.contains(k[1]));
            let newk = match (new0, new1) {
                (false, true) => k[1],
                (true, false) if matches!(f.measurement, Measurement::BetweenPose2(_)) => k[0],
                _ => return None,
            };
            if !seen.insert(newk) {
                return None;
            }
            ends.push(newk);
        }
        (seen.len() == nv.len()).then_some(ends)
    }

    fn place_leaf(&mut self, f: &Factor, new_end: Key) {
        let k = f.keys();
        let (a, b) = (k[0], k[1]);
        match f.measurement {
            Measurement::BetweenPose2(z) => {
                if new_end == b {
                    if let Some(pa) = self.values.pose(a) {
                        self.values.set(b, Variable::Pose2(pa.compose(&z)));
                    }
                } else if let Some(pb) = self.values.pose(b) {
                    self.values
                        .set(a, Variable::Pose2(pb.compose(&z.inverse())));
                }
            }
            Measurement::PosePoint { x, y } | Measurement::WaypointLandmark { x, y } => {
                if let Some(p) = self.values.pose(a) {
                    let l = p.transform_from(&Point2::new(x, y));
                    self.values.set(b, Variable::Point2 { x: l.x, y: l.y });
                }
            }
            Measurement::RangeBearing {
                bearing_rad,
                range_m,
            } => {
                if let Some(p) = self.values.pose(a) {
                    let l = p.transform_from(&Point2::new(
                        range_m * bearing_rad.cos(),
                        range_m * bearing_rad.sin(),
                    ));
                    self.values.set(b, Variable::Point2 { x: l.x, y: l.y });
                }
            }
            _ => {}
        }
    }

    fn ensure_system(&mut self, rep: &mut UpdateReport) -> Result<(), SolverError> {
        if !self.structure_dirty
            && let Some(sys) = self.sys.as_mut()
        {
            let have = sys.num_factors();
            if have < self.graph.len() && !sys.try_extend(&self.graph.factors()[have..]) {
                self.structure_dirty = true;
            }
        }
        if self.structure_dirty || self.sys.is_none() {
            self.sys = Some(LinearSystem::new(self.graph.factors(), &self.values)?);
            self.structure_dirty = false;
            rep.rebuilt_structure = true;
        }
        Ok(())
    }

    fn solve(&mut self, rep: &mut UpdateReport) -> Result<(), SolverError> {
        self.ensure_system(rep)?;
        let Some(sys) = self.sys.as_mut() else {
            return Ok(());
        };
        let factors = self.graph.factors();
        let mut state = sys.gather(&self.values);
        let mut err = sys.error(factors, &state);
        rep.error_before = err;
        let mut fallback = false;
        for _ in 0..self.params.max_iterations {
            sys.linearize(factors, &state);
            if sys.factorize(0.0, false, 0.0, 0.0).is_err() {
                fallback = true;
                break;
            }
            let d = sys.solve();
            let cand = sys.retract(&state, &d);
            let e = sys.error(factors, &cand);
            rep.iterations += 1;
            if !(e.is_finite() && e <= err) {
                fallback = true;
                break;
            }
            let conv = self.params.stopping.converged(err, e);
            state = cand;
            err = e;
            if conv {
                break;
            }
        }
        sys.scatter(&state, &mut self.values);
        if fallback {
            let r = LevenbergMarquardt::new(self.params.fallback)
                .optimize(&self.graph, &self.values)?;
            self.values = r.values;
            err = r.final_error;
            rep.fallback = true;
        }
        rep.error_after = err;
        Ok(())
    }

    /// Runs Gauss-Newton / LM to convergence from the current estimate (e.g. at the end of an
    /// episode, or after many leaf shortcuts).
    pub fn relinearize_all(&mut self) -> Result<UpdateReport, SolverError> {
        let mut rep = UpdateReport::default();
        let r =
            LevenbergMarquardt::new(self.params.fallback).optimize(&self.graph, &self.values)?;
        rep.error_before = r.initial_error;
        rep.error_after = r.final_error;
        rep.iterations = r.iterations;
        self.values = r.values;
        self.factorized_current = false;
        Ok(rep)
    }

    /// Marginal covariances of `keys` (in the order given) from the undamped system at the
    /// current estimate; see [`crate::Marginals`] for the tangent coordinates.
    pub fn marginal_covariances(&mut self, keys: &[Key]) -> Result<Vec<DMatrix<f64>>, SolverError> {
        let mut rep = UpdateReport::default();
        self.ensure_system(&mut rep)?;
        let Some(sys) = self.sys.as_mut() else {
            return Err(SolverError::UnknownKey(
                keys.first().copied().unwrap_or(Key::pose(0)),
            ));
        };
        if !self.factorized_current {
            let state = sys.gather(&self.values);
            sys.linearize(self.graph.factors(), &state);
            sys.factorize(0.0, false, 0.0, 0.0)?;
            self.factorized_current = true;
        }
        let mut out = Vec::with_capacity(keys.len());
        let mut vars = Vec::with_capacity(keys.len());
        for k in keys {
            vars.push(*sys.index.get(k).ok_or(SolverError::UnknownKey(*k))?);
        }
        let joint = sys.covariance(&vars)?;
        let mut o = 0;
        for &v in &vars {
            let d = sys.dims[v];
            out.push(joint.view((o, o), (d, d)).into_owned());
            o += d;
        }
        Ok(out)
    }
}

/// One update of a pose-by-pose replay of a dataset (see [`pose_by_pose`]).
#[derive(Clone, Debug)]
pub struct ReplayStep {
    /// Factors whose newest pose is this step's pose (in file order).
    pub factors: Vec<Factor>,
    /// Variables first touched at this step.
    pub new_keys: Vec<Key>,
}

/// Splits a dataset into one update per pose, as iSAM2 benchmarks feed it: step `i` holds the
/// factors whose highest pose index is `i`, and the variables they introduce. Factors on
/// landmarks only (priors) go with the first step.
pub fn pose_by_pose(graph: &FactorGraph) -> Vec<ReplayStep> {
    let mut by_step: BTreeMap<u64, Vec<Factor>> = BTreeMap::new();
    for f in graph.factors() {
        let t = f
            .keys()
            .iter()
            .filter(|k| k.symbol() == 'x')
            .map(|k| k.index())
            .max()
            .unwrap_or(0);
        by_step.entry(t).or_default().push(*f);
    }
    let mut seen = BTreeSet::new();
    let mut out = Vec::with_capacity(by_step.len());
    for (_, factors) in by_step {
        let mut new_keys = Vec::new();
        for f in &factors {
            for k in f.keys() {
                if seen.insert(*k) {
                    new_keys.push(*k);
                }
            }
        }
        out.push(ReplayStep { factors, new_keys });
    }
    out
}

/// Initial values for a replay step's new variables: a pose from the current estimate of an
/// earlier pose composed with a between factor of the step (odometry), a landmark from its
/// first observation in the step; otherwise `fallback` (e.g. the file's initial values).
pub fn step_initial_values(step: &ReplayStep, estimate: &Values, fallback: &Values) -> Values {
    let mut nv = Values::new();
    let known = |k: &Key, nv: &Values| estimate.contains(*k) || nv.contains(*k);
    // poses first, in order, so chains within a step compose
    for _ in 0..2 {
        for f in &step.factors {
            let k = f.keys();
            if let Measurement::BetweenPose2(z) = f.measurement {
                let get = |key: Key, nv: &Values| estimate.pose(key).or_else(|| nv.pose(key));
                if known(&k[0], &nv) && !known(&k[1], &nv) {
                    if let Some(p) = get(k[0], &nv) {
                        nv.set(k[1], Variable::Pose2(p.compose(&z)));
                    }
                } else if known(&k[1], &nv)
                    && !known(&k[0], &nv)
                    && let Some(p) = get(k[1], &nv)
                {
                    nv.set(k[0], Variable::Pose2(p.compose(&z.inverse())));
                }
            }
        }
    }
    for k in &step.new_keys {
        if !nv.contains(*k)
            && k.symbol() == 'x'
            && let Some(v) = fallback.get(*k)
        {
            nv.set(*k, *v);
        }
    }
    for f in &step.factors {
        let k = f.keys();
        if k.len() != 2 || known(&k[1], &nv) {
            continue;
        }
        let Some(p) = estimate.pose(k[0]).or_else(|| nv.pose(k[0])) else {
            continue;
        };
        let local = match f.measurement {
            Measurement::PosePoint { x, y } | Measurement::WaypointLandmark { x, y } => {
                Point2::new(x, y)
            }
            Measurement::RangeBearing {
                bearing_rad,
                range_m,
            } => Point2::new(range_m * bearing_rad.cos(), range_m * bearing_rad.sin()),
            _ => continue,
        };
        let l = p.transform_from(&local);
        nv.set(k[1], Variable::Point2 { x: l.x, y: l.y });
    }
    for k in &step.new_keys {
        if !nv.contains(*k)
            && let Some(v) = fallback.get(*k)
        {
            nv.set(*k, *v);
        }
    }
    nv
}
