//! The estimator: the language-inferred factor graph augmented with robot poses, odometry and
//! landmark observations, solved with `nlslam-solver`.
//!
//! Variables: robot pose keyframes `x_k` (`Key::pose`), inferred waypoints `w_j`
//! (`Key::waypoint`), inferred landmarks `l_j` (`Key::landmark`, index = position in the
//! instruction's landmark list) and SLAM landmarks `s_i` (`Key::new('s', i)`).
//!
//! Factors: a prior on `x_0` at the given start pose; `w_0` tied to `x_0`; one between factor
//! per transition (factor table, action → SE(2) Gaussian); one waypoint-landmark factor per
//! relation (factor table, relation → R² Gaussian; `between` adds the mirrored mean for
//! `other`); odometry between consecutive keyframes; range-bearing factors for detections.
//!
//! **Two estimation modes** ([`Estimation`]):
//! - `factored` (default, the paper's `p(X, L | Z) · p(W, L̂ | X, Z, R)`): the incremental
//!   solver holds only the SLAM graph (start prior, odometry, range-bearing to SLAM landmarks
//!   `s_i`, which every detection observes). A second, small *language graph* holds `w_j`,
//!   `l_j`, transitions, relations, a prior tying `w_0` to the solved `x_0`, and one R² point
//!   observation per detection associated to an inferred landmark: the detection's world
//!   position from the *solved* keyframe pose, with the range-bearing noise (and, by default, the
//!   pose covariance at observation time) propagated to first order. It is re-solved
//!   (warm-started Gauss-Newton) after every SLAM solve, so loop closures that move the poses
//!   move the observations with them.
//! - `joint`: one graph with everything, associated detections observing `l_j` directly
//!   (range-bearing from the pose): a single MAP in which the language prior also acts on poses.
//!
//! **Keyframes.** A pose variable is only created at a step whose detections are added. Between
//! keyframes the odometry is composed (`T_kf_now`) with its covariance propagated in the body
//! tangent (`Σ ← Ad(u⁻¹) Σ Ad(u⁻¹)ᵀ + Σ_u`). This is exact for the MAP estimate: a chain of poses
//! with only odometry is a leaf of the graph and changes no other estimate, so the graph is only
//! re-solved when an observation arrives.

use crate::config::{AgentConfig, Estimation, OdometryNoise};
use nalgebra::{DMatrix, Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};
use nlslam_language::ValidGraph;
use nlslam_language::factors::FactorTable;
use nlslam_sim::Odometry;
use nlslam_solver::{
    Factor, FactorGraph, GaussNewton, GaussNewtonParams, Gaussian, IncrementalParams,
    IncrementalSolver, Key, Point2, Pose2, RobustKernel, SolverError, Values,
};
use std::collections::BTreeMap;
use std::time::Instant;

/// Time spent inside [`Estimator::solve`], nanoseconds summed over the episode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolveTimes {
    /// The incremental solver's update (relinearise, factorise, back-substitute).
    pub update_ns: u64,
    /// Marginal covariances (last keyframe; waypoints and landmarks in `joint` mode).
    pub marginals_ns: u64,
    /// The language graph's solve and marginals (`factored` mode).
    pub language_ns: u64,
}

/// Nanoseconds elapsed since `t` (saturating), for the stage clocks.
pub(crate) fn ns_since(t: Instant) -> u64 {
    t.elapsed().as_nanos().min(u64::MAX as u128) as u64
}

impl SolveTimes {
    /// The time spent since `earlier` (a reading of the same estimator).
    pub fn since(&self, earlier: &SolveTimes) -> SolveTimes {
        SolveTimes {
            update_ns: self.update_ns.saturating_sub(earlier.update_ns),
            marginals_ns: self.marginals_ns.saturating_sub(earlier.marginals_ns),
            language_ns: self.language_ns.saturating_sub(earlier.language_ns),
        }
    }

    /// All three parts together.
    pub fn total_ns(&self) -> u64 {
        self.update_ns + self.marginals_ns + self.language_ns
    }
}

/// Errors building or solving the agent's factor graph.
#[derive(Debug, thiserror::Error)]
pub enum EstimatorError {
    /// The inferred graph is malformed.
    #[error("inferred graph: {0}")]
    Graph(String),
    /// The start pose is not finite.
    #[error("start pose {0:?} is not finite")]
    StartPose([f64; 3]),
    /// The solver failed.
    #[error("solver: {0}")]
    Solver(#[from] SolverError),
}

/// SLAM landmark key.
pub fn slam_key(i: usize) -> Key {
    Key::new('s', i as u64)
}

/// A detection associated to an inferred landmark, kept so that its world-frame point
/// observation can be re-derived from the keyframe's latest estimate (`factored` mode).
#[derive(Debug, Clone, Copy)]
struct InferredObservation {
    pose: Key,
    landmark: Key,
    bearing_rad: f64,
    range_m: f64,
    sigma_bearing_rad: f64,
    sigma_range_m: f64,
    robust: RobustKernel,
    /// Body-tangent covariance of the observing pose when the detection was made (zero when
    /// poses are taken as exact).
    pose_cov: Matrix3<f64>,
}

impl InferredObservation {
    /// The sighting's world-frame point and covariance from its keyframe's estimate in
    /// `estimate` ([`detection_in_world`]); `None` when the keyframe has no estimate (rolled
    /// back after a solver error).
    fn in_world(&self, estimate: &Values) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let pose = estimate.pose(self.pose)?;
        Some(detection_in_world(
            &pose,
            &self.pose_cov,
            self.bearing_rad,
            self.range_m,
            self.sigma_bearing_rad,
            self.sigma_range_m,
        ))
    }
}

/// The language graph of the `factored` mode: waypoints and inferred landmarks, solved
/// conditioned on the SLAM poses.
struct LanguageGraph {
    /// Transitions and relations (fixed).
    prior: Vec<Factor>,
    /// Covariance of the tie of `w_0` to the solved start pose (start prior + tie).
    start_tie: Gaussian,
    observations: Vec<InferredObservation>,
    /// Sightings of object instances (SLAM landmarks) for instance-level association
    /// (`association = instances`): `(instance, sighting)`, the sighting's `landmark` unused. An
    /// instance's sightings observe the inferred landmark the current [`Self::assignment`]
    /// gives it, and no other.
    instance_observations: Vec<(usize, InferredObservation)>,
    /// `assignment[j] = Some(s)`: inferred landmark `j` is instance `s`.
    assignment: Vec<Option<usize>>,
    /// After each solve, per instance with sightings: the information form `(Λ, η)` of its
    /// sightings' world-frame points fused (`Λ = Σ R_k⁻¹`, `η = Σ R_k⁻¹ z_k`), at the current poses.
    instance_info: BTreeMap<usize, (Matrix2<f64>, Vector2<f64>)>,
    /// Current estimate of every `w_j` and `l_j` (warm start of the next solve).
    estimate: Values,
    marginals: BTreeMap<Key, DMatrix<f64>>,
    iterations: usize,
}

/// World-frame position of a range-bearing detection from `pose`, and its covariance: the
/// measurement noise and the pose's body-tangent covariance `pose_cov` propagated to first
/// order. Shared by the agent's association gate and the language graph's point observations.
pub fn detection_in_world(
    pose: &Pose2,
    pose_cov: &Matrix3<f64>,
    bearing_rad: f64,
    range_m: f64,
    sigma_bearing_rad: f64,
    sigma_range_m: f64,
) -> (Vector2<f64>, Matrix2<f64>) {
    let (sb, cb) = bearing_rad.sin_cos();
    let z = Vector2::new(range_m * cb, range_m * sb);
    let r = pose.rotation();
    let p = pose.translation() + r * z;
    // ∂p/∂δ (body tangent): [R, R·(−z_y, z_x)].
    let rz = r * Vector2::new(-z.y, z.x);
    let jx = Matrix2x3::new(r[(0, 0)], r[(0, 1)], rz.x, r[(1, 0)], r[(1, 1)], rz.y);
    // ∂p/∂(bearing, range).
    let jz = r * Matrix2::new(-range_m * sb, cb, range_m * cb, sb);
    let mz = Matrix2::new(
        sigma_bearing_rad * sigma_bearing_rad,
        0.0,
        0.0,
        sigma_range_m * sigma_range_m,
    );
    let cov = jx * pose_cov * jx.transpose() + jz * mz * jz.transpose();
    (p, cov)
}

/// The factor graph (held by the solver's [`IncrementalSolver`]), the factors and values added
/// since the last solve, and the cached marginals.
pub struct Estimator {
    /// The SLAM graph (`factored`) or the whole joint graph (`joint`).
    solver: IncrementalSolver,
    /// `factored` mode only.
    language: Option<LanguageGraph>,
    inferred_pose_cov: bool,
    language_params: GaussNewtonParams,
    /// Factors added since the last solve.
    pending: Vec<Factor>,
    /// New variables since the last solve (initial values).
    pending_values: Values,
    keyframes: usize,
    /// Odometry composed since the last keyframe, `T_kf_now`.
    since_kf: Pose2,
    /// Its covariance in the body tangent at `now` (x, y, θ).
    since_kf_cov: Matrix3<f64>,
    steps_since_kf: usize,
    /// Marginal covariances from the last solve.
    marginals: BTreeMap<Key, DMatrix<f64>>,
    /// Which keys to compute marginals for after each solve (besides the last keyframe).
    marginal_keys: Vec<Key>,
    waypoints: usize,
    /// Inferred landmarks that have a variable (those with at least one relation).
    landmark_vars: Vec<bool>,
    solves: usize,
    iterations: usize,
    times: SolveTimes,
}

fn gaussian(sigmas: &[f64]) -> Result<Gaussian, EstimatorError> {
    Ok(Gaussian::from_sigmas(sigmas)?)
}

impl Estimator {
    /// Builds the language-inferred graph tied to `start` (`T_world_robot`),
    /// initialises every variable by composing factor means, and computes the first marginals.
    pub fn new(
        spec: &ValidGraph,
        table: &FactorTable,
        start: nlslam_sim::Pose2,
        config: &AgentConfig,
    ) -> Result<Estimator, EstimatorError> {
        if !start.is_finite() {
            return Err(EstimatorError::StartPose(start.to_array()));
        }
        let n = spec.waypoints.len();
        if n == 0 {
            return Err(EstimatorError::Graph("no waypoints".into()));
        }
        // `graph`/`values`: the language-inferred part (w, l, transitions, relations); the
        // start prior and the tie of w0 to x0 are added per mode below.
        let mut graph = FactorGraph::new();
        let mut values = Values::new();
        let x0 = Pose2::from(start);
        values.insert_pose(Key::waypoint(0), x0)?;
        // Transitions: the incoming transition of each waypoint (a valid graph has at most one,
        // from the waypoint before it).
        let mut incoming: Vec<Option<(usize, nlslam_language::ActionKind)>> = vec![None; n];
        for t in spec.indexed_transitions() {
            incoming[t.to] = Some((t.from, t.action));
        }
        let mut wp_init = vec![x0; n];
        for (b, inc) in incoming.iter().enumerate().skip(1) {
            // A waypoint with no transition into it gets the broad `go_to` prior from the
            // previous one (documented in the README).
            let (a, action) = inc.unwrap_or((b - 1, nlslam_language::ActionKind::GoTo));
            let g = table.action(action);
            let [mx, my, mt] = g.mean();
            let m = Pose2::new(mx, my, mt);
            graph.add(Factor::between_pose2(
                Key::waypoint(a as u64),
                Key::waypoint(b as u64),
                m,
                gaussian(&g.sigmas())?,
            ))?;
            wp_init[b] = wp_init[a].compose(&m);
            values.insert_pose(Key::waypoint(b as u64), wp_init[b])?;
        }
        // Relations.
        let mut landmark_vars = vec![false; spec.landmarks.len()];
        for r in spec.indexed_relations() {
            let w = r.waypoint;
            let g = table.relation(r.relation);
            let mut pairs = vec![(r.landmark, g.mean())];
            if let Some(lo) = r.other {
                pairs.push((lo, g.mirrored_mean()));
            }
            for (l, mean) in pairs {
                let off = Point2::new(mean[0], mean[1]);
                graph.add(Factor::waypoint_landmark(
                    Key::waypoint(w as u64),
                    Key::landmark(l as u64),
                    off,
                    gaussian(&g.sigmas())?,
                ))?;
                if !landmark_vars[l] {
                    landmark_vars[l] = true;
                    values
                        .insert_point(Key::landmark(l as u64), wp_init[w].transform_from(&off))?;
                }
            }
        }
        let mut marginal_keys: Vec<Key> = (0..n as u64).map(Key::waypoint).collect();
        marginal_keys.extend(
            landmark_vars
                .iter()
                .enumerate()
                .filter(|(_, v)| **v)
                .map(|(i, _)| Key::landmark(i as u64)),
        );
        let start_prior = Factor::prior_pose2(Key::pose(0), x0, gaussian(&config.start_sigma)?);
        let mut slam_values = Values::new();
        slam_values.insert_pose(Key::pose(0), x0)?;
        let (pending, pending_values, language) = match config.estimation {
            Estimation::Joint => {
                let mut all = vec![
                    start_prior,
                    Factor::between_pose2(
                        Key::pose(0),
                        Key::waypoint(0),
                        Pose2::identity(),
                        gaussian(&config.start_waypoint_sigma)?,
                    ),
                ];
                all.extend_from_slice(graph.factors());
                slam_values.extend(&values)?;
                (all, slam_values, None)
            }
            Estimation::Factored => {
                // w0 ~ x0 ⊕ tie, x0 ~ start prior: the two covariances add (both diagonal).
                let tie: Vec<f64> = config
                    .start_sigma
                    .iter()
                    .zip(&config.start_waypoint_sigma)
                    .map(|(a, b)| a.hypot(*b))
                    .collect();
                let language = LanguageGraph {
                    prior: graph.factors().to_vec(),
                    start_tie: gaussian(&tie)?,
                    observations: Vec::new(),
                    instance_observations: Vec::new(),
                    assignment: vec![None; spec.landmarks.len()],
                    instance_info: BTreeMap::new(),
                    estimate: values,
                    marginals: BTreeMap::new(),
                    iterations: 0,
                };
                (vec![start_prior], slam_values, Some(language))
            }
        };
        let mut e = Estimator {
            solver: IncrementalSolver::new(IncrementalParams {
                max_iterations: config.solver_iterations,
                ..Default::default()
            }),
            language,
            inferred_pose_cov: config.inferred_observation_pose_cov,
            language_params: GaussNewtonParams {
                stopping: nlslam_solver::StoppingCriteria {
                    max_iterations: config.language_solver_iterations,
                    ..Default::default()
                },
            },
            pending,
            pending_values,
            keyframes: 1,
            since_kf: Pose2::identity(),
            since_kf_cov: Matrix3::zeros(),
            steps_since_kf: 0,
            marginals: BTreeMap::new(),
            marginal_keys,
            waypoints: n,
            landmark_vars,
            solves: 0,
            iterations: 0,
            times: SolveTimes::default(),
        };
        e.solve()?;
        Ok(e)
    }

    /// Composes one step of reported odometry onto the running estimate.
    pub fn predict(&mut self, odo: &Odometry, noise: &OdometryNoise) {
        let u = Pose2::new(odo.dx_m, odo.dy_m, odo.dtheta_rad);
        let ad = u.inverse().adjoint();
        let sx = noise.x_m + noise.x_per_m * odo.dx_m.hypot(odo.dy_m);
        let st = noise.theta_rad + noise.theta_per_rad * odo.dtheta_rad.abs();
        let q = Matrix3::from_diagonal(&Vector3::new(sx * sx, noise.y_m.powi(2), st * st));
        self.since_kf_cov = ad * self.since_kf_cov * ad.transpose() + q;
        self.since_kf = self.since_kf.compose(&u);
        self.steps_since_kf += 1;
    }

    /// Key of the latest keyframe.
    pub fn last_keyframe(&self) -> Key {
        Key::pose(self.keyframes as u64 - 1)
    }

    /// Number of keyframes so far (ids `0..keyframes()`).
    pub fn keyframes(&self) -> usize {
        self.keyframes
    }

    /// The current estimate of keyframe `index` (`T_world_kf`), if it exists.
    pub fn keyframe_pose(&self, index: u64) -> Option<Pose2> {
        self.pose_value(Key::pose(index))
    }

    /// The odometry composed since the latest keyframe, `T_kf_now`.
    pub fn pose_since_keyframe(&self) -> Pose2 {
        self.since_kf
    }

    /// Steps since the latest keyframe.
    pub fn steps_since_keyframe(&self) -> usize {
        self.steps_since_kf
    }

    /// The current pose estimate `T_world_robot` (last keyframe ⊕ composed odometry).
    pub fn current_pose(&self) -> Pose2 {
        self.pose_value(self.last_keyframe())
            .unwrap_or_default()
            .compose(&self.since_kf)
    }

    /// Covariance of the current pose in its body tangent (x, y, θ): the last keyframe's
    /// marginal carried through the composed odometry, plus the odometry noise.
    pub fn current_pose_cov(&self) -> Matrix3<f64> {
        let kf = self
            .marginals
            .get(&self.last_keyframe())
            .map(|m| Matrix3::from_fn(|i, j| m[(i, j)]))
            .unwrap_or_else(Matrix3::zeros);
        let ad = self.since_kf.inverse().adjoint();
        ad * kf * ad.transpose() + self.since_kf_cov
    }

    /// Adds a keyframe with an odometry factor from the previous one, at the current estimate,
    /// or, with `anchor = (pose, σ)`, initialised at `pose` with a prior there as well: the true
    /// pose for the oracle ablation (tight σ), or a pose-sensor reading. Returns its key.
    pub fn add_keyframe(
        &mut self,
        anchor: Option<(nlslam_sim::Pose2, &[f64; 3])>,
    ) -> Result<Key, EstimatorError> {
        let prev = self.last_keyframe();
        let key = Key::pose(self.keyframes as u64);
        let init = match anchor {
            Some((p, _)) => p.into(),
            None => self.current_pose(),
        };
        let cov = self.since_kf_cov + Matrix3::from_diagonal(&Vector3::new(1e-10, 1e-10, 1e-10));
        let noise = Gaussian::from_covariance(&DMatrix::from_fn(3, 3, |i, j| cov[(i, j)]))?;
        let odo = Factor::between_pose2(prev, key, self.since_kf, noise);
        odo.validate(self.pending.len())?;
        let prior = match anchor {
            Some((p, sigma)) => {
                let f = Factor::prior_pose2(key, p.into(), gaussian(sigma)?);
                f.validate(self.pending.len())?;
                Some(f)
            }
            None => None,
        };
        self.pending_values.insert_pose(key, init)?;
        self.pending.push(odo);
        self.pending.extend(prior);
        self.keyframes += 1;
        self.since_kf = Pose2::identity();
        self.since_kf_cov = Matrix3::zeros();
        self.steps_since_kf = 0;
        Ok(key)
    }

    /// Adds a range-bearing observation of `landmark` from pose `pose` (noise σ in rad, m),
    /// inserting the landmark at `init` (world frame) if it has no value yet.
    #[allow(clippy::too_many_arguments)]
    pub fn add_observation(
        &mut self,
        pose: Key,
        landmark: Key,
        bearing_rad: f64,
        range_m: f64,
        sigma_bearing_rad: f64,
        sigma_range_m: f64,
        robust: RobustKernel,
        init: [f64; 2],
    ) -> Result<(), EstimatorError> {
        let f = Factor::range_bearing(
            pose,
            landmark,
            bearing_rad,
            range_m,
            gaussian(&[sigma_bearing_rad, sigma_range_m])?,
        )
        .with_robust(robust);
        f.validate(self.pending.len())?;
        if !self.solver.estimate().contains(landmark) && !self.pending_values.contains(landmark) {
            self.pending_values
                .insert_point(landmark, Point2::new(init[0], init[1]))?;
        }
        self.pending.push(f);
        Ok(())
    }

    /// Adds a detection associated to inferred landmark `j` seen from keyframe `pose`. In
    /// `joint` mode this is a range-bearing factor on `l_j` (see [`Estimator::add_observation`]);
    /// in `factored` mode it is kept as a point observation of `l_j` for the language graph,
    /// with `pose_cov` (body tangent, the observing pose's covariance now) if configured.
    #[allow(clippy::too_many_arguments)]
    pub fn add_inferred_observation(
        &mut self,
        pose: Key,
        j: usize,
        bearing_rad: f64,
        range_m: f64,
        sigma_bearing_rad: f64,
        sigma_range_m: f64,
        robust: RobustKernel,
        init: [f64; 2],
    ) -> Result<(), EstimatorError> {
        let landmark = Key::landmark(j as u64);
        if !self.has_landmark(j) {
            return Err(EstimatorError::Graph(format!(
                "inferred landmark {j} has no variable"
            )));
        }
        let pose_cov = if self.inferred_pose_cov {
            self.current_pose_cov()
        } else {
            Matrix3::zeros()
        };
        let Some(lang) = self.language.as_mut() else {
            return self.add_observation(
                pose,
                landmark,
                bearing_rad,
                range_m,
                sigma_bearing_rad,
                sigma_range_m,
                robust,
                init,
            );
        };
        // Same checks as the solver applies to a factor (finite measurement, positive σ).
        Factor::range_bearing(
            pose,
            landmark,
            bearing_rad,
            range_m,
            gaussian(&[sigma_bearing_rad, sigma_range_m])?,
        )
        .validate(lang.observations.len())?;
        lang.observations.push(InferredObservation {
            pose,
            landmark,
            bearing_rad,
            range_m,
            sigma_bearing_rad,
            sigma_range_m,
            robust,
            pose_cov,
        });
        Ok(())
    }

    /// Keeps a sighting of object instance `instance` (a SLAM landmark) from keyframe `pose`
    /// for instance-level association (`factored` mode only): at every language solve it is
    /// one point observation of the inferred landmark the instance is assigned to (none while
    /// it is assigned to none), derived from the keyframe's latest estimate like the sightings
    /// of [`Estimator::add_inferred_observation`].
    #[allow(clippy::too_many_arguments)]
    pub fn add_instance_observation(
        &mut self,
        pose: Key,
        instance: usize,
        bearing_rad: f64,
        range_m: f64,
        sigma_bearing_rad: f64,
        sigma_range_m: f64,
    ) -> Result<(), EstimatorError> {
        let pose_cov = if self.inferred_pose_cov {
            self.current_pose_cov()
        } else {
            Matrix3::zeros()
        };
        let Some(lang) = self.language.as_mut() else {
            return Err(EstimatorError::Graph(
                "instance-level association needs factored estimation".into(),
            ));
        };
        let landmark = slam_key(instance);
        Factor::range_bearing(
            pose,
            landmark,
            bearing_rad,
            range_m,
            gaussian(&[sigma_bearing_rad, sigma_range_m])?,
        )
        .validate(lang.instance_observations.len())?;
        lang.instance_observations.push((
            instance,
            InferredObservation {
                pose,
                landmark,
                bearing_rad,
                range_m,
                sigma_bearing_rad,
                sigma_range_m,
                robust: RobustKernel::None,
                pose_cov,
            },
        ));
        Ok(())
    }

    /// The inferred landmark ↔ instance assignment the language graph was last solved with
    /// (`assignment[j] = Some(s)`; empty outside `factored` mode).
    pub fn assignment(&self) -> &[Option<usize>] {
        self.language.as_ref().map_or(&[], |l| &l.assignment)
    }

    /// Sets the assignment; when it differs from the current one, re-solves the language graph
    /// with it (timed as `language`). Returns whether it changed. An entry for a landmark without
    /// a variable, or past the landmark list, is an error.
    pub fn assign(&mut self, assignment: &[Option<usize>]) -> Result<bool, EstimatorError> {
        let Some(lang) = self.language.as_mut() else {
            return Err(EstimatorError::Graph(
                "instance-level association needs factored estimation".into(),
            ));
        };
        if assignment.len() != lang.assignment.len() {
            return Err(EstimatorError::Graph(format!(
                "assignment of {} landmarks for {}",
                assignment.len(),
                lang.assignment.len()
            )));
        }
        if let Some(j) = (0..assignment.len()).find(|&j| {
            assignment[j].is_some() && !self.landmark_vars.get(j).copied().unwrap_or(false)
        }) {
            return Err(EstimatorError::Graph(format!(
                "inferred landmark {j} has no variable"
            )));
        }
        if lang.assignment == assignment {
            return Ok(false);
        }
        lang.assignment = assignment.to_vec();
        let t = Instant::now();
        let solved = self.solve_language();
        self.times.language_ns += ns_since(t);
        solved.map(|()| true)
    }

    /// Instance `s`'s sightings fused in the world frame at the current poses (mean m,
    /// covariance m²), from the last language solve; `None` without sightings.
    pub fn instance_sighting(&self, s: usize) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let (info, eta) = self.language.as_ref()?.instance_info.get(&s)?;
        let cov = info.try_inverse()?;
        Some((cov * eta, cov))
    }

    /// The predictive of inferred landmark `j`: its marginal from the last language solve with
    /// the sightings of its own assigned instance taken out (exact in the linearised system:
    /// they are unary factors on `l_j`, so their information subtracts from `l_j`'s marginal
    /// information), i.e. where the instruction and the *other* landmarks' matches put it.
    /// Without an assigned instance it is the marginal itself. `None` when `j` has no variable
    /// or the downdated information is not positive definite.
    pub fn landmark_predictive(&self, j: usize) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let mean = self.point(Key::landmark(j as u64))?;
        let cov = self.landmark_cov(j)?;
        let lang = self.language.as_ref()?;
        let Some(s) = lang.assignment.get(j).copied().flatten() else {
            return Some((mean, cov));
        };
        let Some((info_s, eta_s)) = lang.instance_info.get(&s) else {
            return Some((mean, cov));
        };
        let info = cov.try_inverse()?;
        let info_p = info - info_s;
        let h_p = info * mean - eta_s;
        // Positive definite: both leading minors positive.
        if !(info_p[(0, 0)] > 0.0 && info_p.determinant() > 0.0) {
            return None;
        }
        let cov_p = info_p.try_inverse()?;
        let cov_p = (cov_p + cov_p.transpose()) * 0.5;
        Some((cov_p * h_p, cov_p))
    }

    /// Hands the pending factors and values to the incremental solver (warm-started
    /// Gauss-Newton, at most `solver_iterations` steps; new leaf variables are placed without a
    /// solve), then refreshes the marginals of the last keyframe and (`joint`) of every waypoint
    /// and inferred landmark; in `factored` mode it then re-solves the language graph on the
    /// new poses. On a solver error the pending factors are dropped (the solver adds nothing on
    /// error) and the keyframe counter is rolled back to the last solved keyframe.
    pub fn solve(&mut self) -> Result<(), EstimatorError> {
        let factors = std::mem::take(&mut self.pending);
        let values = std::mem::take(&mut self.pending_values);
        let t = Instant::now();
        let updated = self.solver.update(&factors, &values);
        self.times.update_ns += ns_since(t);
        match updated {
            Ok(rep) => {
                self.iterations += rep.iterations;
                self.solves += 1;
            }
            Err(e) => {
                // Roll back keyframes that never reached the solver; keep the composed odometry
                // so the running pose stays right.
                while self.keyframes > 1 && !self.solver.estimate().contains(self.last_keyframe()) {
                    self.keyframes -= 1;
                }
                return Err(e.into());
            }
        }
        let mut keys = if self.language.is_some() {
            Vec::new()
        } else {
            self.marginal_keys.clone()
        };
        keys.push(self.last_keyframe());
        let t = Instant::now();
        let covs = self.solver.marginal_covariances(&keys);
        self.times.marginals_ns += ns_since(t);
        self.marginals = keys.into_iter().zip(covs?).collect();
        if self.language.is_some() {
            let t = Instant::now();
            let solved = self.solve_language();
            self.times.language_ns += ns_since(t);
            solved?;
        }
        Ok(())
    }

    /// `factored` mode: solves the language graph conditioned on the current SLAM poses.
    fn solve_language(&mut self) -> Result<(), EstimatorError> {
        let Some(lang) = self.language.as_ref() else {
            return Ok(());
        };
        let x0 = self
            .solver
            .estimate()
            .pose(Key::pose(0))
            .unwrap_or_default();
        let mut graph = FactorGraph::new();
        graph.add(Factor::prior_pose2(Key::waypoint(0), x0, lang.start_tie))?;
        for f in &lang.prior {
            graph.add(*f)?;
        }
        let estimate = self.solver.estimate();
        for o in &lang.observations {
            // A keyframe rolled back after a solver error has no estimate: skip its sightings.
            let Some((p, cov)) = o.in_world(estimate) else {
                continue;
            };
            let noise = Gaussian::from_covariance(&DMatrix::from_fn(2, 2, |i, j| cov[(i, j)]))?;
            graph.add(Factor::prior_point2(o.landmark, p, noise).with_robust(o.robust))?;
        }
        let mut instance_info: BTreeMap<usize, (Matrix2<f64>, Vector2<f64>)> = BTreeMap::new();
        for (s, o) in &lang.instance_observations {
            let Some((p, cov)) = o.in_world(estimate) else {
                continue;
            };
            let Some(ri) = cov.try_inverse() else {
                continue;
            };
            let e = instance_info
                .entry(*s)
                .or_insert((Matrix2::zeros(), Vector2::zeros()));
            e.0 += ri;
            e.1 += ri * p;
        }
        // An assigned instance's sightings are unary point factors on its landmark: one fused
        // factor (information summed) is the same quadratic, at one factor's cost.
        for (j, s) in lang.assignment.iter().enumerate() {
            let Some((info, eta)) = s.and_then(|s| instance_info.get(&s)) else {
                continue;
            };
            let Some(cov) = info.try_inverse() else {
                continue;
            };
            let cov = (cov + cov.transpose()) * 0.5;
            let noise = Gaussian::from_covariance(&DMatrix::from_fn(2, 2, |i, k| cov[(i, k)]))?;
            graph.add(Factor::prior_point2(
                Key::landmark(j as u64),
                cov * eta,
                noise,
            ))?;
        }
        let (res, covs) = GaussNewton::new(self.language_params).optimize_with_marginals(
            &graph,
            &lang.estimate,
            &self.marginal_keys,
        )?;
        let lang = self.language.as_mut().expect("checked above");
        lang.iterations += res.iterations;
        lang.estimate = res.values;
        lang.marginals = self.marginal_keys.iter().copied().zip(covs).collect();
        lang.instance_info = instance_info;
        Ok(())
    }

    fn pose_value(&self, key: Key) -> Option<Pose2> {
        self.pending_values
            .pose(key)
            .or_else(|| self.solver.estimate().pose(key))
    }

    /// Marginal covariance of a waypoint or inferred landmark from the last solve.
    fn language_marginal(&self, key: Key) -> Option<&DMatrix<f64>> {
        match &self.language {
            Some(l) => l.marginals.get(&key),
            None => self.marginals.get(&key),
        }
    }

    /// The estimate of waypoint `j` (world frame).
    pub fn waypoint(&self, j: usize) -> Option<Pose2> {
        let key = Key::waypoint(j as u64);
        match &self.language {
            Some(l) => l.estimate.pose(key),
            None => self.pose_value(key),
        }
    }

    /// World-frame covariance (m²) of waypoint `j`'s position: the body-tangent marginal's
    /// translation block rotated by the waypoint's heading.
    pub fn waypoint_cov_xy(&self, j: usize) -> Option<Matrix2<f64>> {
        let w = self.waypoint(j)?;
        let m = self.language_marginal(Key::waypoint(j as u64))?;
        let c = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        let r = w.rotation();
        Some(r * c * r.transpose())
    }

    /// Whether inferred landmark `j` has a variable.
    pub fn has_landmark(&self, j: usize) -> bool {
        self.landmark_vars.get(j).copied().unwrap_or(false)
    }

    /// The estimate of a point variable (inferred or SLAM landmark), world frame.
    pub fn point(&self, key: Key) -> Option<Vector2<f64>> {
        if let Some(l) = &self.language
            && let Some(p) = l.estimate.point(key)
        {
            return Some(p);
        }
        self.pending_values
            .point(key)
            .or_else(|| self.solver.estimate().point(key))
    }

    /// The marginal covariance (m², world frame) of an inferred landmark from the last solve.
    pub fn landmark_cov(&self, j: usize) -> Option<Matrix2<f64>> {
        let m = self.language_marginal(Key::landmark(j as u64))?;
        Some(Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]))
    }

    /// Number of waypoints.
    pub fn num_waypoints(&self) -> usize {
        self.waypoints
    }

    /// Time spent in [`Estimator::solve`] so far, by part.
    pub fn solve_times(&self) -> SolveTimes {
        self.times
    }

    /// Gauss-Newton iterations of the language graph so far (`factored` mode; 0 in `joint`).
    pub fn language_iterations(&self) -> usize {
        self.language.as_ref().map_or(0, |l| l.iterations)
    }

    /// Detections kept as point observations of inferred landmarks (`factored` mode).
    pub fn inferred_observations(&self) -> usize {
        self.language.as_ref().map_or(0, |l| l.observations.len())
    }

    /// Number of keyframes, factors, solves and Gauss-Newton iterations so far.
    pub fn stats(&self) -> (usize, usize, usize, usize) {
        (
            self.keyframes,
            self.solver.graph().len(),
            self.solves,
            self.iterations,
        )
    }

    /// The graph held by the incremental solver (the SLAM graph in `factored` mode, everything
    /// in `joint`), for diagnostics.
    pub fn graph(&self) -> &FactorGraph {
        self.solver.graph()
    }

    /// The current estimate (for diagnostics).
    pub fn values(&self) -> &Values {
        self.solver.estimate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::OdometryNoise;
    use nlslam_sim::Odometry;

    /// "go forward to the chair": the chair is expected about 2 m ahead. The robot drives 1 m
    /// forward and sees a "chair" 3 m to its *left* (a wrong match), twice.
    fn run(estimation: Estimation) -> (Estimator, Pose2) {
        let spec = nlslam_language::parse("go forward to the chair and stop.")
            .unwrap()
            .graph
            .into_valid()
            .unwrap();
        let config = AgentConfig {
            estimation,
            ..Default::default()
        };
        let mut e = Estimator::new(
            &spec,
            &config.factor_table,
            nlslam_sim::Pose2::IDENTITY,
            &config,
        )
        .unwrap();
        let chair = (0..spec.landmarks.len())
            .find(|&j| e.has_landmark(j))
            .unwrap();
        let noise = OdometryNoise::default();
        for _ in 0..4 {
            e.predict(
                &Odometry {
                    dx_m: 0.25,
                    dy_m: 0.0,
                    dtheta_rad: 0.0,
                },
                &noise,
            );
        }
        let dead_reckoning = e.current_pose();
        for _ in 0..2 {
            let kf = e.add_keyframe(None).unwrap();
            e.add_inferred_observation(
                kf,
                chair,
                std::f64::consts::FRAC_PI_2,
                3.0,
                0.05,
                0.1,
                RobustKernel::None,
                [1.0, 3.0],
            )
            .unwrap();
            e.solve().unwrap();
        }
        (e, dead_reckoning)
    }

    #[test]
    fn factored_estimation_keeps_the_language_prior_off_the_robot_poses() {
        let (e, dr) = run(Estimation::Factored);
        let p = e.current_pose();
        // No SLAM landmark: the pose is dead reckoning, whatever the instruction says.
        assert!((p.x - dr.x).abs() < 1e-9 && (p.y - dr.y).abs() < 1e-9);
        assert!((p.theta - dr.theta).abs() < 1e-9);
        // The inferred chair moved to the observation (1, 3), the prior pulling it ahead a little.
        let chair = e.point(Key::landmark(0)).unwrap();
        assert!((chair - Vector2::new(1.0, 3.0)).norm() < 0.6, "{chair:?}");
        assert_eq!(e.inferred_observations(), 2);
        assert!(e.language_iterations() > 0);
        // The waypoint posteriors are available and finite.
        for j in 0..e.num_waypoints() {
            let c = e.waypoint_cov_xy(j).unwrap();
            assert!(c.iter().all(|v| v.is_finite()) && c[(0, 0)] > 0.0);
        }
    }

    #[test]
    fn joint_estimation_lets_the_prior_pull_the_pose() {
        let (e, dr) = run(Estimation::Joint);
        let p = e.current_pose();
        let moved = (p.x - dr.x).hypot(p.y - dr.y) + (p.theta - dr.theta).abs();
        // (the factored estimate stays within 1e-9 of dead reckoning: the test above)
        assert!(
            moved > 0.01,
            "joint MAP left the pose at dead reckoning ({moved})"
        );
    }

    #[test]
    fn landmark_predictive_is_the_marginal_without_its_own_instance() {
        let spec = nlslam_language::parse("go forward to the chair and stop.")
            .unwrap()
            .graph
            .into_valid()
            .unwrap();
        let config = AgentConfig::default();
        let mut e = Estimator::new(
            &spec,
            &config.factor_table,
            nlslam_sim::Pose2::IDENTITY,
            &config,
        )
        .unwrap();
        let chair = (0..spec.landmarks.len())
            .find(|&j| e.has_landmark(j))
            .unwrap();
        let prior_mean = e.point(Key::landmark(chair as u64)).unwrap();
        let prior_cov = e.landmark_cov(chair).unwrap();
        // Without an assignment the predictive is the marginal.
        let (m0, c0) = e.landmark_predictive(chair).unwrap();
        assert!((m0 - prior_mean).norm() < 1e-12 && (c0 - prior_cov).norm() < 1e-12);
        // Two sightings of instance 7 near where the chair is expected, 0.3 m to the left.
        let target = prior_mean + Vector2::new(0.0, 0.3);
        let bearing = target.y.atan2(target.x);
        for _ in 0..2 {
            let kf = e.add_keyframe(None).unwrap();
            e.add_instance_observation(kf, 7, bearing, target.norm(), 0.05, 0.1)
                .unwrap();
            e.solve().unwrap();
        }
        // Unassigned: the sightings are fused but observe nothing.
        assert!((e.point(Key::landmark(chair as u64)).unwrap() - prior_mean).norm() < 1e-9);
        let (z, r) = e.instance_sighting(7).unwrap();
        assert!((z - target).norm() < 1e-9, "{z:?}");
        let mut a = vec![None; spec.landmarks.len()];
        a[chair] = Some(7);
        assert!(e.assign(&a).unwrap());
        assert!(!e.assign(&a).unwrap(), "same assignment: no re-solve");
        let post = e.point(Key::landmark(chair as u64)).unwrap();
        let post_cov = e.landmark_cov(chair).unwrap();
        assert!((post - z).norm() < 0.1 && post_cov[(0, 0)] < r[(0, 0)] + 1e-12);
        // The predictive takes the instance's own information out again: back to the prior
        // (to the linearisation's accuracy: ~1 mm for this 0.3 m pull).
        let (mp, cp) = e.landmark_predictive(chair).unwrap();
        assert!((mp - prior_mean).norm() < 1e-2, "{mp:?} vs {prior_mean:?}");
        assert!(
            (cp - prior_cov).norm() < 1e-2 * prior_cov.norm(),
            "{cp} vs {prior_cov}"
        );
        // An assignment of the wrong length is refused.
        assert!(e.assign(&vec![None; spec.landmarks.len() + 1]).is_err());
    }

    #[test]
    fn detection_in_world_matches_the_measurement_and_grows_with_pose_uncertainty() {
        let pose = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let (p, c0) = detection_in_world(&pose, &Matrix3::zeros(), 0.0, 2.0, 0.05, 0.1);
        assert!((p - Vector2::new(1.0, 4.0)).norm() < 1e-12);
        // Range noise lies along the world y axis here, bearing noise along x.
        assert!((c0[(1, 1)] - 0.01).abs() < 1e-12);
        assert!((c0[(0, 0)] - (2.0f64 * 0.05).powi(2)).abs() < 1e-12);
        let (_, c1) = detection_in_world(
            &pose,
            &Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.01)),
            0.0,
            2.0,
            0.05,
            0.1,
        );
        assert!(c1[(0, 0)] > c0[(0, 0)] && c1[(1, 1)] > c0[(1, 1)]);
    }
}
