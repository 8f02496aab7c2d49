//! Incremental solving for the per-step loop: iSAM2 on a Bayes tree ([`crate::isam2`]).
//!
//! Each [`IncrementalSolver::update`] appends new values and factors, then:
//! * if the new factors only attach new *leaf* variables (each new variable is reached by one new
//!   factor from an existing variable, e.g. plain odometry), the new variables are set where
//!   their factor's residual is zero. The optimum of the other variables is unchanged, so no solve
//!   is needed (exact when the previous estimate was the optimum); the factors are handed to the
//!   Bayes tree with the next non-leaf update (or marginal query);
//! * otherwise it runs one iSAM2 step: fluid relinearisation (every `relinearize_skip` updates,
//!   variables whose `max |δ|` exceeds `relinearize_threshold` move their linearisation point),
//!   then the cliques on the paths from the touched variables to the root are removed and
//!   re-eliminated (re-ordered by AMD with the new factors' variables last when the update adds
//!   variables or variable pairs), the untouched subtrees contributing their cached factors,
//!   and wildfire back-substitution updates the estimate where it moved. The cost follows the
//!   size of the removed top of the tree, not the size of the graph.
//! * `max_iterations > 1` adds Gauss-Newton iterations: each relinearises every variable with
//!   `max |δ| > iteration_relinearize_threshold` (default 0: all that moved) and re-solves,
//!   GTSAM-style stopping; if one would raise the error, Levenberg-Marquardt runs instead.
//!
//! [`IncrementalSolver::marginal_covariances`] returns covariance blocks of the requested keys
//! from the Bayes tree (the system linearised at the linearisation points θ, which differ from
//! the estimate θ ⊕ δ by less than the relinearisation threshold; at the estimate after
//! [`IncrementalSolver::relinearize_all`], and with `max_iterations > 1`, where the query first
//! relinearises as an extra iteration does): a top-down pass over the cliques on each key's path
//! to the root, with no sparse solve over the whole graph.

use crate::error::SolverError;
use crate::factor::{Factor, Measurement};
use crate::geometry::Point2;
use crate::graph::FactorGraph;
use crate::isam2::{BayesTree, Stats};
use crate::key::Key;
use crate::optimizer::{LevenbergMarquardt, LevenbergMarquardtParams, StoppingCriteria};
use crate::values::{Values, Variable};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// Parameters of the [`IncrementalSolver`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct IncrementalParams {
    /// iSAM2 step plus Gauss-Newton iterations per update at most (default 1: the iSAM2 step
    /// only, as GTSAM's `ISAM2::update`).
    pub max_iterations: usize,
    /// Convergence test between the extra iterations (GTSAM defaults; its `max_iterations` is
    /// unused).
    pub stopping: StoppingCriteria,
    /// Place new leaf variables analytically and skip the solve (default true).
    pub leaf_shortcut: bool,
    /// LM parameters for the fallback (singular front, or an extra iteration raising the error)
    /// and for [`IncrementalSolver::relinearize_all`].
    pub fallback: LevenbergMarquardtParams,
    /// Fluid relinearisation threshold on `max |δ|` of a variable, tangent units (m, rad)
    /// (default 0.05; GTSAM's `relinearizeThreshold` is 0.1, with which our final error on M3500
    /// ended 1.5e-4 above iSAM2's; see results/solver.md).
    pub relinearize_threshold: f64,
    /// Check for relinearisation every this many updates (default 10, GTSAM's
    /// `relinearizeSkip`; 0 never); a check due at a leaf shortcut runs at the next tree update.
    pub relinearize_skip: usize,
    /// Wildfire threshold: back-substitution stops below a clique whose separator moved by at
    /// most this (`max |Δδ|`, tangent units; default 1e-4; GTSAM's `wildfireThreshold` is
    /// 1e-3, see `relinearize_threshold`).
    pub wildfire_threshold: f64,
    /// Extra iterations (`max_iterations > 1`) relinearise variables with `max |δ|` above this
    /// (tangent units; default 0: every variable that moved, a full Gauss-Newton step).
    pub iteration_relinearize_threshold: f64,
    /// Fill [`UpdateReport::error_before`] / `error_after` (an O(graph) evaluation each;
    /// default false, they are then NaN unless `max_iterations > 1`).
    pub report_errors: bool,
}

impl Default for IncrementalParams {
    fn default() -> Self {
        IncrementalParams {
            max_iterations: 1,
            stopping: StoppingCriteria::default(),
            leaf_shortcut: true,
            fallback: LevenbergMarquardtParams::default(),
            relinearize_threshold: 0.05,
            relinearize_skip: 10,
            wildfire_threshold: 1e-4,
            iteration_relinearize_threshold: 0.0,
            report_errors: false,
        }
    }
}

/// What one update did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateReport {
    /// Error of the whole graph before the solve (new variables at their initial values); NaN
    /// when not computed (see [`IncrementalParams::report_errors`]), 0 for the leaf shortcut.
    pub error_before: f64,
    /// Error after (NaN when not computed, 0 for the leaf shortcut).
    pub error_after: f64,
    /// Tree updates taken: the iSAM2 step plus extra Gauss-Newton iterations (0 for the leaf
    /// shortcut).
    pub iterations: usize,
    /// True when the removed part of the Bayes tree was re-ordered (the update brought new
    /// variables or variable pairs, or the tree was rebuilt).
    pub rebuilt_structure: bool,
    /// True when new leaves were placed analytically without a solve.
    pub leaf_shortcut: bool,
    /// True when the LM fallback ran.
    pub fallback: bool,
    /// Variables re-eliminated in the iSAM2 step.
    pub reeliminated: usize,
    /// Variables relinearised in the iSAM2 step.
    pub relinearized: usize,
    /// Cliques re-solved by back-substitution in the iSAM2 step.
    pub solved_cliques: usize,
}

/// An incremental factor-graph solver (see the module docs).
pub struct IncrementalSolver {
    params: IncrementalParams,
    graph: FactorGraph,
    values: Values,
    /// Connected components and whether each holds a unary factor.
    anchors: Anchors,
    pairs: BTreeSet<(Key, Key)>,
    tree: BayesTree,
    /// False after a failure or [`IncrementalSolver::relinearize_all`]: the next tree update
    /// rebuilds it from the estimate.
    tree_valid: bool,
    /// Factors `graph[..flushed]` are in the tree.
    flushed: usize,
    /// The unflushed factors bring new variables or pairs.
    structure_new: bool,
    tree_updates: usize,
    /// Updates (leaf shortcuts included, as GTSAM counts `update` calls) since the last
    /// relinearisation check.
    updates_since_relin: usize,
    /// Extra iterations ran: marginals relinearise first so they are at the estimate.
    marginals_at_estimate: bool,
}

impl IncrementalSolver {
    /// An empty solver.
    pub fn new(params: IncrementalParams) -> IncrementalSolver {
        IncrementalSolver {
            params,
            graph: FactorGraph::new(),
            values: Values::new(),
            anchors: Anchors::default(),
            pairs: BTreeSet::new(),
            tree: BayesTree::new(),
            tree_valid: true,
            flushed: 0,
            structure_new: false,
            tree_updates: 0,
            updates_since_relin: 0,
            marginals_at_estimate: false,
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
        // anchoring, journaled so a rejected update leaves no trace
        if let Err(e) = self.anchors.add(new_factors) {
            self.anchors.rollback();
            return Err(e);
        }
        for (k, v) in new_values.iter() {
            if !v.is_finite() {
                self.anchors.rollback();
                return Err(SolverError::NonFiniteValue(k));
            }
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
                    self.structure_new = true;
                }
            }
            self.graph.add(*f)?;
        }
        self.updates_since_relin += 1;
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

    /// Hands the unflushed factors (and their new variables) to the tree, or rebuilds it.
    /// Returns (marked variables, constrained variables, reorder).
    fn flush(&mut self) -> (Vec<u32>, Vec<u32>, bool) {
        if !self.tree_valid {
            let mut tree = BayesTree::new();
            for f in self.graph.factors() {
                for k in f.keys() {
                    if !tree.index.contains_key(k)
                        && let Some(v) = self.values.get(*k)
                    {
                        tree.add_variable(*k, *v);
                    }
                }
            }
            for f in self.graph.factors() {
                tree.add_factor(*f);
            }
            self.tree = tree;
            self.tree_valid = true;
            self.flushed = self.graph.len();
            self.structure_new = false;
            return (self.tree.all_vars(), Vec::new(), true);
        }
        let mut marked = Vec::new();
        let mut new_vars = false;
        for fi in self.flushed..self.graph.len() {
            let f = self.graph.factors()[fi];
            for k in f.keys() {
                if !self.tree.index.contains_key(k)
                    && let Some(v) = self.values.get(*k)
                {
                    self.tree.add_variable(*k, *v);
                    new_vars = true;
                }
            }
            let [a, b] = self.tree.add_factor(f);
            marked.push(a);
            if b != u32::MAX {
                marked.push(b);
            }
        }
        marked.sort_unstable();
        marked.dedup();
        self.flushed = self.graph.len();
        let reorder = new_vars || self.structure_new;
        self.structure_new = false;
        (marked.clone(), marked, reorder)
    }

    /// Writes `θ ⊕ δ` of the given tree variables into the estimate.
    fn publish(&mut self, vars: &[u32]) {
        for &v in vars {
            let k = self.tree.keys[v as usize];
            self.values.set(k, self.tree.estimate(v));
        }
    }

    /// One iSAM2 step on the unflushed factors (plus fluid relinearisation).
    fn isam2_step(&mut self, rep: &mut UpdateReport) -> Result<(), SolverError> {
        let (mut marked, constrained, reorder) = self.flush();
        self.tree_updates += 1;
        let skip = self.params.relinearize_skip;
        if skip > 0 && self.updates_since_relin >= skip && !reorder_is_full(&marked, &self.tree) {
            self.updates_since_relin = 0;
            let (m, n) = self.tree.relinearize(self.params.relinearize_threshold);
            rep.relinearized = n;
            marked.extend(m);
            marked.sort_unstable();
            marked.dedup();
        }
        rep.rebuilt_structure = reorder;
        let mut stats = Stats::default();
        let res = self.tree.update(
            &marked,
            &constrained,
            reorder,
            self.params.wildfire_threshold,
            &mut stats,
        );
        rep.reeliminated = stats.removed_vars;
        rep.solved_cliques = stats.solved_cliques;
        match res {
            Ok(updated) => {
                self.publish(&updated);
                Ok(())
            }
            Err(e) => {
                self.tree_valid = false;
                Err(e)
            }
        }
    }

    fn lm_fallback(&mut self, rep: &mut UpdateReport) -> Result<(), SolverError> {
        let r =
            LevenbergMarquardt::new(self.params.fallback).optimize(&self.graph, &self.values)?;
        self.values = r.values;
        self.tree_valid = false;
        rep.fallback = true;
        rep.error_after = r.final_error;
        Ok(())
    }

    fn solve(&mut self, rep: &mut UpdateReport) -> Result<(), SolverError> {
        let extra = self.params.max_iterations > 1;
        let errors = self.params.report_errors || extra;
        rep.error_before = if errors { self.error()? } else { f64::NAN };
        rep.error_after = f64::NAN;
        if self.params.max_iterations == 0 {
            // hand the factors to the tree without solving: nothing to do until the next update
            return Ok(());
        }
        match self.isam2_step(rep) {
            Ok(()) => rep.iterations += 1,
            Err(SolverError::Singular { .. }) => {
                return self.lm_fallback(rep);
            }
            Err(e) => return Err(e),
        }
        if !errors {
            return Ok(());
        }
        let mut err = self.error()?;
        rep.error_after = err;
        self.marginals_at_estimate = extra;
        for _ in 1..self.params.max_iterations {
            let (marked, _) = self
                .tree
                .relinearize(self.params.iteration_relinearize_threshold);
            if marked.is_empty() {
                break;
            }
            let mut stats = Stats::default();
            match self.tree.update(
                &marked,
                &[],
                false,
                self.params.wildfire_threshold,
                &mut stats,
            ) {
                Ok(updated) => self.publish(&updated),
                Err(SolverError::Singular { .. }) => {
                    self.tree_valid = false;
                    return self.lm_fallback(rep);
                }
                Err(e) => {
                    self.tree_valid = false;
                    return Err(e);
                }
            }
            rep.iterations += 1;
            let e = self.error()?;
            if !(e.is_finite() && e <= err) {
                return self.lm_fallback(rep);
            }
            let conv = self.params.stopping.converged(err, e);
            err = e;
            rep.error_after = err;
            if conv {
                break;
            }
        }
        Ok(())
    }

    /// Runs Gauss-Newton / LM to convergence from the current estimate (e.g. at the end of an
    /// episode, or after many leaf shortcuts); the Bayes tree is rebuilt at the result on the
    /// next update or marginal query.
    pub fn relinearize_all(&mut self) -> Result<UpdateReport, SolverError> {
        let mut rep = UpdateReport::default();
        let r =
            LevenbergMarquardt::new(self.params.fallback).optimize(&self.graph, &self.values)?;
        rep.error_before = r.initial_error;
        rep.error_after = r.final_error;
        rep.iterations = r.iterations;
        self.values = r.values;
        self.tree_valid = false;
        Ok(rep)
    }

    /// Marginal covariances of `keys` (in the order given) from the Bayes tree (see the module
    /// docs); see [`crate::Marginals`] for the tangent coordinates. Unflushed leaf factors are
    /// handed to the tree first.
    pub fn marginal_covariances(&mut self, keys: &[Key]) -> Result<Vec<DMatrix<f64>>, SolverError> {
        if !self.tree_valid || self.flushed < self.graph.len() {
            let mut rep = UpdateReport::default();
            self.isam2_step(&mut rep)?;
        }
        if self.marginals_at_estimate {
            // after Gauss-Newton iterations the caller expects marginals at the estimate
            let (marked, _) = self
                .tree
                .relinearize(self.params.iteration_relinearize_threshold);
            let mut stats = Stats::default();
            let res = self.tree.update(
                &marked,
                &[],
                false,
                self.params.wildfire_threshold,
                &mut stats,
            );
            match res {
                Ok(updated) => self.publish(&updated),
                Err(e) => {
                    self.tree_valid = false;
                    return Err(e);
                }
            }
            self.marginals_at_estimate = false;
        }
        let mut vars = Vec::with_capacity(keys.len());
        for k in keys {
            vars.push(*self.tree.index.get(k).ok_or(SolverError::UnknownKey(*k))?);
        }
        self.tree.marginals(&vars)
    }
}

/// Union-find (by size, no path compression) over the keys with an anchored flag per
/// component, and a journal of the last [`Anchors::add`] for [`Anchors::rollback`] (O(changes),
/// where cloning the structure per update would be O(graph)).
#[derive(Default)]
struct Anchors {
    ids: BTreeMap<Key, usize>,
    parent: Vec<usize>,
    size: Vec<usize>,
    anchored: Vec<bool>,
    /// Per change: (root joined under `big`, or `big` itself for a unary factor; `big`; old
    /// size and anchored flag of `big`).
    journal: Vec<(usize, usize, usize, bool)>,
    new_keys: Vec<Key>,
    len0: usize,
}

impl Anchors {
    fn id(&mut self, k: Key) -> usize {
        if let Some(&i) = self.ids.get(&k) {
            return i;
        }
        let i = self.parent.len();
        self.ids.insert(k, i);
        self.new_keys.push(k);
        self.parent.push(i);
        self.size.push(1);
        self.anchored.push(false);
        i
    }
    fn find(&self, mut i: usize) -> usize {
        while self.parent[i] != i {
            i = self.parent[i];
        }
        i
    }
    /// Joins the factors' components; `Unanchored` if a touched component has no unary factor.
    fn add(&mut self, fs: &[Factor]) -> Result<(), SolverError> {
        self.journal.clear();
        self.new_keys.clear();
        self.len0 = self.parent.len();
        for f in fs {
            let k = f.keys();
            let a = self.id(k[0]);
            let ra = self.find(a);
            if k.len() == 2 {
                let b = self.id(k[1]);
                let rb = self.find(b);
                if ra != rb {
                    let (small, big) = if self.size[ra] < self.size[rb] {
                        (ra, rb)
                    } else {
                        (rb, ra)
                    };
                    self.journal
                        .push((small, big, self.size[big], self.anchored[big]));
                    self.parent[small] = big;
                    self.size[big] += self.size[small];
                    self.anchored[big] = self.anchored[big] || self.anchored[small];
                }
            } else {
                self.journal
                    .push((ra, ra, self.size[ra], self.anchored[ra]));
                self.anchored[ra] = true;
            }
        }
        for f in fs {
            for k in f.keys() {
                let r = self.find(self.ids[k]);
                if !self.anchored[r] {
                    return Err(SolverError::Unanchored { key: *k });
                }
            }
        }
        Ok(())
    }
    /// Undoes the last [`Anchors::add`].
    fn rollback(&mut self) {
        while let Some((small, big, big_size, big_anchored)) = self.journal.pop() {
            // `small` was a root before the change
            self.parent[small] = small;
            self.size[big] = big_size;
            self.anchored[big] = big_anchored;
        }
        for k in self.new_keys.drain(..) {
            self.ids.remove(&k);
        }
        self.parent.truncate(self.len0);
        self.size.truncate(self.len0);
        self.anchored.truncate(self.len0);
    }
}

/// True when `marked` is every variable of the tree (a rebuild: nothing to relinearise).
fn reorder_is_full(marked: &[u32], tree: &BayesTree) -> bool {
    marked.len() == tree.num_vars()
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
