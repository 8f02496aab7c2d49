//! The NL-SLAM agent: implements [`nlslam_sim::Agent`].
//!
//! Per step: compose odometry → (if there are detections) add a keyframe, associate each
//! detection to an inferred landmark (pairwise or joint rule) or a SLAM landmark, add
//! range-bearing factors, solve, refresh marginals → check whether the chosen waypoint is
//! reached (estimated pose within `waypoint_reached_m` of its estimate; `Stop` at the last) →
//! select the waypoint of least `‖w_j ⊖ x_i‖² + α·u(w_j)` among the remaining ones → (re)sample
//! the navigation target from its posterior → one navigator decision.

use crate::association::{
    DetectionCandidate, Gaussian2, InferredCandidate, InstanceCandidate, InstanceMemory,
    InstanceParams, JointParams, LandmarkPredictive, Match, SlamLandmarks, associate_instances,
    associate_joint, associate_pairwise, text_similarity,
};
use crate::config::{AgentConfig, AssociationMode, Estimation, NavigatorKind};
use crate::estimator::{
    Estimator, EstimatorError, SolveTimes, detection_in_world, ns_since, slam_key,
};
use crate::policy::{TargetSource, WaypointBelief, sample_target, select_waypoint};
use crate::trace::{
    AssociationRecord, AssociationTarget, LandmarkEstimate, StepTrace, Trace, WaypointEstimate,
};
use nalgebra::Matrix2;
use nlslam_language::embeddings::TextEmbeddings;
use nlslam_language::{InferredGraph, ValidGraph};
use nlslam_nav::MapSetting;
use nlslam_nav::{NavDecision, Navigator, PlanningGrid};
use nlslam_seed::{Purpose, Rng, Stream};
use nlslam_sim::{Action, Agent, Detection, Observation, Pose2};
use nlslam_solver::{Key, RobustKernel};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

/// Errors constructing the agent.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// The configuration is out of range.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigRangeError),
    /// The inferred graph or start pose is unusable.
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
}

/// The current navigation target and the posterior it was drawn from.
#[derive(Debug, Clone, Copy)]
struct TargetState {
    waypoint: usize,
    point: [f64; 2],
    source: TargetSource,
    mean_at_draw: [f64; 2],
    trace_at_draw: f64,
    step_at_draw: usize,
}

/// Where the search for an unmatched goal stands (see [`crate::config::SearchConfig`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum SearchPhase {
    /// Not searching.
    #[default]
    Idle,
    /// Turning in place; turns left in this scan.
    Scanning(usize),
    /// Walking to the next place to scan from.
    Moving([f64; 2]),
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct SearchState {
    phase: SearchPhase,
    /// Scans started so far.
    rounds: usize,
}

/// Counters over an episode.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AgentStats {
    /// Steps taken (calls to `act`).
    pub steps: usize,
    /// Solver failures (the previous estimate was kept).
    pub solver_failures: usize,
    /// Detections associated to inferred landmarks.
    pub inferred_matches: usize,
    /// Detections associated to SLAM landmarks.
    pub slam_matches: usize,
    /// Navigation targets drawn.
    pub targets_drawn: usize,
    /// Distance fields computed by the navigator.
    pub fields_computed: usize,
}

/// Wall-clock time of the agent's own stages, nanoseconds summed over the episode (the
/// estimator's parts come from [`crate::estimator::SolveTimes`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct StageClock {
    /// Odometry composition, detection filtering, world-frame Gaussians.
    sensing_ns: u64,
    /// Text similarities of detections to the inferred landmarks (memo misses: embedding
    /// lookups, or the run's encoder for a phrase it had not encoded up front).
    text_ns: u64,
    /// Association rules, keyframe creation, adding factors.
    association_ns: u64,
    /// Waypoint selection, reach tests, target draws (decide minus navigator calls).
    policy_ns: u64,
    /// Navigator calls (distance fields, lookahead, motion decision).
    navigation_ns: u64,
    /// Range-scan integration into the sensed map.
    mapping_ns: u64,
    /// Loop-closure checks of the sensed map and the rebuilds they trigger.
    map_rebuild_ns: u64,
    /// Whole `act` calls.
    total_ns: u64,
}

/// The NL-SLAM agent of one episode.
pub struct NlSlamAgent {
    /// The true pose behind the current observation, when the episode loop hands it over
    /// (the oracle navigator's method declares privileges; `nlslam run --trace` records it).
    truth: Option<Pose2>,
    config: AgentConfig,
    spec: ValidGraph,
    embeddings: Arc<TextEmbeddings>,
    estimator: Estimator,
    navigator: Navigator,
    rng: Rng,
    /// Lowest waypoint index not yet reached (w0, the start, is reached at once).
    next: usize,
    chosen: Option<usize>,
    target: Option<TargetState>,
    slam: SlamLandmarks,
    instances: InstanceMemory,
    /// Instance-level association: per SLAM landmark, the text similarities of its sightings
    /// to each inferred landmark summed, and the number of sightings.
    instance_text: BTreeMap<usize, (Vec<f64>, usize)>,
    /// The first waypoint each inferred landmark is related to (`usize::MAX`: none).
    landmark_waypoint: Vec<usize>,
    /// Whether each inferred landmark has a match now (instances: an assigned instance).
    matched: Vec<bool>,
    /// Instances: the furthest waypoint whose matched landmark the robot came near.
    progress: usize,
    /// The last waypoint's main landmark (its first relation's), if it has one.
    goal_landmark: Option<usize>,
    search: SearchState,
    sim_memo: BTreeMap<String, Vec<f64>>,
    step: usize,
    stopped: bool,
    stats: AgentStats,
    trace: Option<Trace>,
    latencies_us: Vec<f64>,
    last_error: Option<String>,
    clock: StageClock,
    /// The estimator's solve times after its first solve (in `new`, outside `act`), so that
    /// the stage profile counts `act` only.
    setup_solve: SolveTimes,
}

impl NlSlamAgent {
    /// An agent for one episode: `spec` is the parsed instruction, `start` the start pose
    /// `T_world_robot`, `grid` the world's navigable grid (inflated by the
    /// robot radius); target draws come from `Stream(run_seed, episode_id, Purpose::Policy)`.
    pub fn new(
        config: AgentConfig,
        spec: InferredGraph,
        start: Pose2,
        grid: &PlanningGrid,
        run_seed: u64,
        episode_id: &str,
    ) -> Result<NlSlamAgent, AgentError> {
        config.validate()?;
        // The one check of the graph (`InferredGraph::validate`'s rules); the estimator reads
        // the indexed form and does not check again.
        let spec = spec
            .into_valid()
            .map_err(|e| EstimatorError::Graph(e.to_string()))?;
        let estimator = Estimator::new(&spec, &config.factor_table, start, &config)?;
        let setup_solve = estimator.solve_times();
        let last = spec.waypoints.len().saturating_sub(1);
        let goal_landmark = spec
            .indexed_relations()
            .iter()
            .find(|r| r.waypoint == last)
            .map(|r| r.landmark);
        let matched = vec![false; spec.landmarks.len()];
        let mut landmark_waypoint = vec![usize::MAX; spec.landmarks.len()];
        for r in spec.indexed_relations() {
            for l in std::iter::once(r.landmark).chain(r.other) {
                landmark_waypoint[l] = landmark_waypoint[l].min(r.waypoint);
            }
        }
        // The oracle navigator (true pose) plans on the true map with `map = known`, on the
        // sensed map with `map = sensed` (true pose + sensed map).
        let navigator = match (config.navigator, config.navigation.map) {
            (NavigatorKind::Oracle, MapSetting::Known) => {
                Navigator::oracle(grid, config.navigation.clone())
            }
            _ => Navigator::planner(grid, config.navigation.clone()),
        };
        Ok(NlSlamAgent {
            truth: None,
            spec,
            embeddings: TextEmbeddings::builtin_shared(),
            estimator,
            navigator,
            rng: Stream::new(run_seed, episode_id, Purpose::Policy),
            next: 1,
            chosen: None,
            target: None,
            slam: SlamLandmarks::default(),
            instances: InstanceMemory::default(),
            instance_text: BTreeMap::new(),
            landmark_waypoint,
            matched,
            progress: 0,
            goal_landmark,
            search: SearchState::default(),
            sim_memo: BTreeMap::new(),
            step: 0,
            stopped: false,
            stats: AgentStats::default(),
            trace: None,
            latencies_us: Vec::new(),
            last_error: None,
            clock: StageClock::default(),
            setup_solve,
            config,
        })
    }

    /// Associate with the run's phrase vectors (the compiled-in table otherwise).
    pub fn with_embeddings(mut self, embeddings: Arc<TextEmbeddings>) -> NlSlamAgent {
        self.embeddings = embeddings;
        self.sim_memo.clear();
        self
    }

    /// Record a per-step [`Trace`] from now on.
    pub fn with_trace(mut self) -> NlSlamAgent {
        self.trace = Some(Trace {
            inferred_graph: self.spec.graph().clone(),
            steps: Vec::new(),
        });
        self
    }

    /// The recorded trace, if requested.
    pub fn trace(&self) -> Option<&Trace> {
        self.trace.as_ref()
    }

    /// Take the recorded trace.
    pub fn take_trace(&mut self) -> Option<Trace> {
        self.trace.take()
    }

    /// Wall-clock latency of every `act` call so far (µs).
    pub fn latencies_us(&self) -> &[f64] {
        &self.latencies_us
    }

    /// Episode counters.
    pub fn stats(&self) -> AgentStats {
        let mut s = self.stats;
        s.fields_computed = self.navigator.fields_computed();
        s
    }

    /// The estimator (for tests and diagnostics).
    pub fn estimator(&self) -> &Estimator {
        &self.estimator
    }

    /// The waypoint currently chosen by the policy.
    pub fn chosen_waypoint(&self) -> Option<usize> {
        self.chosen
    }

    /// The current navigation target (world frame, m).
    pub fn target(&self) -> Option<[f64; 2]> {
        self.target.map(|t| t.point)
    }

    /// The last solver error message, if any.
    pub fn last_error(&self) -> Option<&str> {
        self.last_error.as_deref()
    }

    /// The posterior of waypoint `j` as the policy sees it.
    pub fn waypoint_belief(&self, j: usize) -> Option<WaypointBelief> {
        let w = self.estimator.waypoint(j)?;
        let c = self.estimator.waypoint_cov_xy(j)?;
        Some(WaypointBelief {
            index: j,
            mean: [w.x, w.y, w.theta],
            cov_xy: [[c[(0, 0)], c[(0, 1)]], [c[(1, 0)], c[(1, 1)]]],
        })
    }

    fn similarities(&mut self, d: &Detection) -> Vec<f64> {
        let phrase = TextEmbeddings::detection_phrase(&d.label, &d.attributes);
        if let Some(v) = self.sim_memo.get(&phrase) {
            return v.clone();
        }
        let v: Vec<f64> = self
            .spec
            .landmarks
            .iter()
            .map(|l| {
                text_similarity(
                    &self.embeddings,
                    l,
                    &d.label,
                    &d.attributes,
                    self.config.attribute_containment,
                )
            })
            .collect();
        self.sim_memo.insert(phrase, v.clone());
        v
    }

    /// World-frame Gaussian of a detection from the current pose estimate: measurement noise
    /// and pose uncertainty propagated to first order.
    fn detection_world(&self, d: &Detection) -> Gaussian2 {
        let (s_b, s_r) = self.meas_sigmas(d.range_m);
        let (p, cov) = detection_in_world(
            &self.estimator.current_pose(),
            &self.estimator.current_pose_cov(),
            d.bearing_rad,
            d.range_m,
            s_b,
            s_r,
        );
        Gaussian2::from_parts(p, cov)
    }

    fn meas_sigmas(&self, range_m: f64) -> (f64, f64) {
        let n = &self.config.landmark_noise;
        (n.bearing_rad, n.range_m + n.range_per_m * range_m)
    }

    /// Sense → associate → solve. Returns the associations made.
    fn sense(&mut self, obs: &Observation) -> Vec<AssociationRecord> {
        let t_sense = Instant::now();
        let dets: Vec<&Detection> = obs
            .detections
            .iter()
            .filter(|d| {
                d.range_m.is_finite()
                    && d.bearing_rad.is_finite()
                    && d.range_m > 0.0
                    && d.range_m <= self.config.max_detection_range_m
            })
            .collect();
        if dets.is_empty()
            || (self.step > 0
                && self.estimator.steps_since_keyframe() < self.config.min_steps_between_keyframes)
        {
            self.clock.sensing_ns += ns_since(t_sense);
            return Vec::new();
        }
        let world: Vec<Gaussian2> = dets.iter().map(|d| self.detection_world(d)).collect();
        let t_text = Instant::now();
        let sim: Vec<Vec<f64>> = dets.iter().map(|d| self.similarities(d)).collect();
        let text_ns = ns_since(t_text);
        self.clock.text_ns += text_ns;
        // Only landmarks with a variable can take observations.
        let usable: Vec<bool> = (0..self.spec.landmarks.len())
            .map(|j| self.estimator.has_landmark(j))
            .collect();
        let sim_usable: Vec<Vec<f64>> = sim
            .iter()
            .map(|row| {
                row.iter()
                    .enumerate()
                    .map(|(j, &s)| if usable[j] { s } else { f64::NEG_INFINITY })
                    .collect()
            })
            .collect();
        self.clock.sensing_ns += ns_since(t_sense).saturating_sub(text_ns);
        let matches: Vec<Match> = match self.config.association {
            // Decided per instance after the solve (below).
            AssociationMode::Instances => Vec::new(),
            AssociationMode::Pairwise => {
                associate_pairwise(&sim_usable, self.config.similarity_threshold)
            }
            AssociationMode::Joint => {
                let cands: Vec<DetectionCandidate> = dets
                    .iter()
                    .zip(&world)
                    .map(|(d, g)| DetectionCandidate {
                        position: *g,
                        instance: Some(self.instances.observe(
                            &d.label,
                            g.mean,
                            self.config.joint.same_object_m,
                        )),
                    })
                    .collect();
                let lms: Vec<InferredCandidate> = (0..self.spec.landmarks.len())
                    .map(|j| {
                        let mean = self
                            .estimator
                            .point(Key::landmark(j as u64))
                            .unwrap_or_default();
                        let cov = self
                            .estimator
                            .landmark_cov(j)
                            .unwrap_or_else(|| Matrix2::identity() * 1e6);
                        InferredCandidate {
                            belief: Gaussian2::from_parts(mean, cov),
                            ordinal: self.spec.landmarks[j].ordinal,
                        }
                    })
                    .collect();
                let j = &self.config.joint;
                associate_joint(
                    &sim_usable,
                    &cands,
                    &lms,
                    &JointParams {
                        min_similarity: j.min_similarity,
                        gate_chi2: j.gate_chi2,
                        text_weight: j.text_weight,
                    },
                )
            }
        };
        let oracle = self.config.navigator == NavigatorKind::Oracle;
        // The keyframe's absolute anchor: the true pose for the oracle navigator, else the pose
        // sensor's reading when the robot carries one (odometry alone otherwise).
        let anchor = if oracle {
            Some((self.true_pose(), &self.config.start_sigma))
        } else {
            obs.pose_sensor.map(|p| (p, &self.config.pose_sensor_sigma))
        };
        let kf = match self.estimator.add_keyframe(anchor) {
            Ok(k) => k,
            Err(e) => {
                self.stats.solver_failures += 1;
                self.last_error = Some(e.to_string());
                return Vec::new();
            }
        };
        let mut records = Vec::new();
        let mut matched = vec![None; dets.len()];
        for m in &matches {
            matched[m.detection] = Some(*m);
        }
        let robust = if self.config.association == AssociationMode::Joint
            && self.config.joint.huber_k > 0.0
        {
            RobustKernel::Huber {
                k: self.config.joint.huber_k,
            }
        } else {
            RobustKernel::None
        };
        let factored = self.config.estimation == Estimation::Factored;
        // Instance-level association: (detection, instance) of this keyframe.
        let mut sighted: Vec<(usize, usize)> = Vec::new();
        for (i, d) in dets.iter().enumerate() {
            let (s_b, s_r) = self.meas_sigmas(d.range_m);
            // The inferred landmark it matches, if any.
            if let Some(m) = matched[i] {
                self.stats.inferred_matches += 1;
                match self.estimator.add_inferred_observation(
                    kf,
                    m.landmark,
                    d.bearing_rad,
                    d.range_m,
                    s_b,
                    s_r,
                    robust,
                    world[i].mean,
                ) {
                    Ok(()) => {
                        self.matched[m.landmark] = true;
                        records.push(AssociationRecord {
                            detection: i,
                            label: d.label.clone(),
                            target: AssociationTarget::Inferred {
                                landmark: m.landmark,
                                similarity: m.similarity,
                                mahalanobis2: m.mahalanobis2,
                            },
                        })
                    }
                    Err(e) => {
                        self.stats.solver_failures += 1;
                        self.last_error = Some(e.to_string());
                    }
                }
                if !factored {
                    // Joint MAP: the match replaces the SLAM landmark.
                    continue;
                }
            }
            // Ordinary landmark SLAM: every detection (factored) or the unmatched ones (joint).
            let (s, is_new) = self
                .slam
                .associate(&d.label, &world[i], self.config.slam_gate_chi2);
            self.stats.slam_matches += 1;
            if let Err(e) = self.estimator.add_observation(
                kf,
                slam_key(s),
                d.bearing_rad,
                d.range_m,
                s_b,
                s_r,
                RobustKernel::None,
                world[i].mean,
            ) {
                self.stats.solver_failures += 1;
                self.last_error = Some(e.to_string());
                continue;
            }
            records.push(AssociationRecord {
                detection: i,
                label: d.label.clone(),
                target: AssociationTarget::Slam {
                    landmark: s,
                    new: is_new,
                },
            });
            if self.config.association == AssociationMode::Instances {
                let row = &sim_usable[i];
                let e = self
                    .instance_text
                    .entry(s)
                    .or_insert_with(|| (vec![0.0; row.len()], 0));
                for (acc, v) in e.0.iter_mut().zip(row) {
                    *acc += v;
                }
                e.1 += 1;
                let text_match = row
                    .iter()
                    .any(|v| v.is_finite() && *v >= self.config.similarity_threshold);
                if text_match
                    && let Err(e) = self.estimator.add_instance_observation(
                        kf,
                        s,
                        d.bearing_rad,
                        d.range_m,
                        s_b,
                        s_r,
                    )
                {
                    self.stats.solver_failures += 1;
                    self.last_error = Some(e.to_string());
                }
                sighted.push((i, s));
            }
        }
        if let Err(e) = self.estimator.solve() {
            self.stats.solver_failures += 1;
            self.last_error = Some(e.to_string());
        }
        if self.config.association == AssociationMode::Instances {
            self.associate_instances(&sighted, &dets, &mut records);
        }
        for l in 0..self.slam.landmarks.len() {
            if let Some(p) = self.estimator.point(slam_key(l)) {
                self.slam.set_mean(l, [p.x, p.y]);
            }
        }
        records
    }

    /// Instance-level association after a solve: assigns each inferred landmark one instance
    /// (or none) against its predictive, re-solves the language graph when the assignment
    /// changed, and records this keyframe's detections whose instance is assigned.
    fn associate_instances(
        &mut self,
        sighted: &[(usize, usize)],
        dets: &[&Detection],
        records: &mut Vec<AssociationRecord>,
    ) {
        // Progress along the instruction: the first waypoint not reached, or the furthest one
        // whose matched landmark the robot has come within `progress_radius_m` of.
        let here = self.estimator.current_pose().translation();
        for j in 0..self.matched.len() {
            if self.matched[j]
                && self.landmark_waypoint[j] != usize::MAX
                && let Some(p) = self.estimator.point(Key::landmark(j as u64))
                && (p - here).norm() <= self.config.instances.progress_radius_m
            {
                self.progress = self.progress.max(self.landmark_waypoint[j]);
            }
        }
        let horizon = self
            .progress
            .max(self.next)
            .saturating_add(self.config.instances.lookahead_waypoints);
        let landmarks: Vec<LandmarkPredictive> = (0..self.spec.landmarks.len())
            .map(|j| LandmarkPredictive {
                // Not yet in reach of the instruction's order: no candidate.
                predictive: (self.landmark_waypoint[j] <= horizon)
                    .then(|| self.estimator.landmark_predictive(j))
                    .flatten()
                    .map(|(m, c)| Gaussian2::from_parts(m, c)),
                ordinal: self.spec.landmarks[j].ordinal,
            })
            .collect();
        let candidates: Vec<InstanceCandidate> = self
            .instance_text
            .iter()
            .filter_map(|(&s, (sum, n))| {
                let (mean, cov) = self.estimator.instance_sighting(s)?;
                Some(InstanceCandidate {
                    instance: s,
                    sighting: Gaussian2::from_parts(mean, cov),
                    similarity: sum.iter().map(|v| v / *n as f64).collect(),
                })
            })
            .collect();
        let params = InstanceParams {
            min_similarity: self.config.similarity_threshold,
            gate_chi2: self.config.instances.gate_chi2,
            text_weight: self.config.instances.text_weight,
        };
        let assignment = associate_instances(&landmarks, &candidates, &params);
        match self.estimator.assign(&assignment) {
            Ok(_) => {
                for (m, a) in self.matched.iter_mut().zip(&assignment) {
                    *m = a.is_some();
                }
            }
            Err(e) => {
                self.stats.solver_failures += 1;
                self.last_error = Some(e.to_string());
            }
        }
        for &(i, s) in sighted {
            let Some(j) = assignment.iter().position(|a| *a == Some(s)) else {
                continue;
            };
            let Some(c) = candidates.iter().find(|c| c.instance == s) else {
                continue;
            };
            self.stats.inferred_matches += 1;
            let m2 = landmarks[j]
                .predictive
                .map(|p| crate::association::mahalanobis2(&c.sighting, &p));
            records.push(AssociationRecord {
                detection: i,
                label: dets[i].label.clone(),
                target: AssociationTarget::Inferred {
                    landmark: j,
                    similarity: c.similarity[j],
                    mahalanobis2: m2,
                },
            });
        }
    }

    /// Integrates the range scan into the sensed map at the pose the navigator uses (the
    /// current keyframe's estimate ⊕ the odometry since, or the truth for the oracle
    /// navigator); after a solve that moved keyframes past the thresholds, rebuilds the map
    /// from the stored scans (loop closure).
    fn map(&mut self, obs: &Observation, solved: bool) {
        if self.navigator.sensed_map().is_none() {
            return;
        }
        if solved && self.config.navigator == NavigatorKind::Planner {
            let t = Instant::now();
            let est = &self.estimator;
            self.navigator
                .relocalise(|k| est.keyframe_pose(k).map(Pose2::from));
            self.clock.map_rebuild_ns += ns_since(t);
        }
        let t = Instant::now();
        match self.config.navigator {
            NavigatorKind::Oracle => self.navigator.observe_at(self.true_pose(), &obs.scan),
            NavigatorKind::Planner => {
                let kf = self.estimator.keyframes() as u64 - 1;
                let at = self.estimator.keyframe_pose(kf).unwrap_or_default();
                let rel = self.estimator.pose_since_keyframe();
                self.navigator.observe(kf, at.into(), rel.into(), &obs.scan);
            }
        }
        self.clock.mapping_ns += ns_since(t);
    }

    /// The sensed map's work counters (`None` on the known map).
    pub fn map_stats(&self) -> Option<nlslam_nav::MapStats> {
        self.navigator.sensed_map().map(|m| m.stats())
    }

    /// The true pose handed over by the episode loop (the oracle navigator only; checked at
    /// the top of [`Agent::act`]).
    fn true_pose(&self) -> Pose2 {
        self.truth.unwrap_or(Pose2::from([f64::NAN; 3]))
    }

    /// The pose the policy and navigator use: the estimate, or the truth for the oracle.
    fn nav_pose(&self, _obs: &Observation) -> Pose2 {
        match self.config.navigator {
            NavigatorKind::Oracle => self.true_pose(),
            NavigatorKind::Planner => self.estimator.current_pose().into(),
        }
    }

    fn draw_target(&mut self, w: &WaypointBelief) -> TargetState {
        let (point, source) = sample_target(
            &mut self.rng,
            w,
            self.navigator.grid(),
            &self.config.target,
            self.config.navigation.snap_radius_m,
        );
        self.stats.targets_drawn += 1;
        TargetState {
            waypoint: w.index,
            point,
            source,
            mean_at_draw: [w.mean[0], w.mean[1]],
            trace_at_draw: w.cov_xy[0][0] + w.cov_xy[1][1],
            step_at_draw: self.step,
        }
    }

    fn needs_redraw(&self, w: &WaypointBelief) -> bool {
        let Some(t) = self.target else {
            return true;
        };
        if t.waypoint != w.index {
            return true;
        }
        if self.step < t.step_at_draw + self.config.target.min_steps_between_draws {
            return false;
        }
        let stale = self.config.target.redraw_after_steps;
        if stale > 0 && self.step >= t.step_at_draw + stale {
            return true;
        }
        let shift = (w.mean[0] - t.mean_at_draw[0]).hypot(w.mean[1] - t.mean_at_draw[1]);
        let tr = w.cov_xy[0][0] + w.cov_xy[1][1];
        shift > self.config.target.resample_shift_m
            || tr < self.config.target.resample_trace_ratio * t.trace_at_draw
    }

    /// One navigator call, timed.
    fn nav_step(&mut self, pose: Pose2, target: [f64; 2], collided: bool) -> NavDecision {
        let t = Instant::now();
        let d = self.navigator.step(pose, target, collided);
        self.clock.navigation_ns += ns_since(t);
        d
    }

    /// Whether the robot at `xy` has reached a waypoint estimated at `w` (see
    /// [`AgentConfig::reach_nearest_navigable`]).
    fn is_reached(&self, w: [f64; 2], xy: [f64; 2]) -> bool {
        let r = self.config.waypoint_reached_m;
        if !self.config.reach_nearest_navigable {
            return (w[0] - xy[0]).hypot(w[1] - xy[1]) <= r;
        }
        self.navigator
            .within_reach(xy, w, r, self.config.navigation.snap_radius_m)
    }

    fn decide(&mut self, obs: &Observation) -> (Action, Option<usize>) {
        let n = self.estimator.num_waypoints();
        if self.step >= self.config.max_steps || n <= 1 {
            return (Action::Stop, None);
        }
        let pose = self.nav_pose(obs);
        let xy = pose.position();
        if self.search.phase != SearchPhase::Idle {
            if self.goal_unmatched() {
                return self.search_step(pose, obs.collided, n - 1);
            }
            // Found: back to the ordinary rules, which now lead to the match.
            self.search.phase = SearchPhase::Idle;
            self.target = None;
        }
        // Reached the chosen waypoint?
        if let Some(j) = self.chosen
            && let Some(w) = self.estimator.waypoint(j)
            && self.is_reached([w.x, w.y], xy)
        {
            if j + 1 >= n {
                return self.stop_or_search(pose, obs.collided, j);
            }
            self.next = self.next.max(j + 1);
            self.target = None;
        }
        let last = if self.config.skip_matched_waypoints {
            n
        } else {
            // Up to (and including) the first remaining waypoint with a matched landmark.
            (self.next..n)
                .find(|&i| {
                    (0..self.matched.len())
                        .any(|j| self.matched[j] && self.landmark_waypoint[j] == i)
                })
                .map_or(n, |i| i + 1)
        };
        let remaining: Vec<WaypointBelief> = (self.next..last)
            .filter_map(|j| self.waypoint_belief(j))
            .collect();
        let Some((j, _)) =
            select_waypoint(xy, &remaining, self.config.alpha, self.config.uncertainty)
        else {
            return (Action::Stop, None);
        };
        self.chosen = Some(j);
        let w = remaining
            .iter()
            .find(|b| b.index == j)
            .copied()
            .expect("selected from remaining");
        if self.needs_redraw(&w) {
            self.target = Some(self.draw_target(&w));
        }
        // At most two navigator calls: after an arrival at (or no path to) a target that is not
        // the waypoint, draw a new one once.
        for attempt in 0..2 {
            let t = self.target.expect("drawn above").point;
            match self.nav_step(pose, t, obs.collided) {
                NavDecision::Act(a) => return (a, Some(j)),
                NavDecision::Arrived
                    if self.config.arrival_reaches_waypoint
                        && (j + 1 < n
                            || w.cov_xy[0][0] + w.cov_xy[1][1]
                                <= self.config.stop_arrival_max_trace_m2) =>
                {
                    // The drawn target stands for the waypoint: reached. The stop waypoint
                    // only once its posterior is tight (its landmark has been observed).
                    if j + 1 >= n {
                        return self.stop_or_search(pose, obs.collided, j);
                    }
                    self.next = self.next.max(j + 1);
                    self.target = None;
                    self.chosen = None;
                    return self.decide(obs);
                }
                NavDecision::Arrived | NavDecision::Unreachable if attempt == 0 => {
                    self.target = Some(self.draw_target(&w));
                }
                _ => {}
            }
        }
        // Still nowhere to go: the reachable place nearest the waypoint, kept as the target (so
        // it is not redrawn into the same pocket every step); else steer at the waypoint mean
        // itself, else turn in place.
        let r = self.config.target.reachable_radius_m;
        if r > 0.0 {
            let t0 = Instant::now();
            let reachable = self
                .navigator
                .reachable_approach_point(xy, [w.mean[0], w.mean[1]], r);
            self.clock.navigation_ns += ns_since(t0);
            if let Some(point) = reachable {
                self.target = Some(TargetState {
                    waypoint: w.index,
                    point,
                    source: TargetSource::Reachable,
                    mean_at_draw: [w.mean[0], w.mean[1]],
                    trace_at_draw: w.cov_xy[0][0] + w.cov_xy[1][1],
                    step_at_draw: self.step,
                });
                // Arrived there: the next step's first attempt applies the arrival rule.
                return match self.nav_step(pose, point, obs.collided) {
                    NavDecision::Act(a) => (a, Some(j)),
                    _ => (Action::TurnLeft, Some(j)),
                };
            }
        }
        match self.nav_step(pose, [w.mean[0], w.mean[1]], obs.collided) {
            NavDecision::Act(a) => (a, Some(j)),
            _ => (Action::TurnLeft, Some(j)),
        }
    }

    /// Whether the last waypoint's main landmark has no match (false without one).
    fn goal_unmatched(&self) -> bool {
        self.goal_landmark
            .is_some_and(|g| !self.matched.get(g).copied().unwrap_or(true))
    }

    /// At the last waypoint `j`: stop, or search first while its landmark has no match and
    /// scans are left (see [`crate::config::SearchConfig`]).
    fn stop_or_search(&mut self, pose: Pose2, collided: bool, j: usize) -> (Action, Option<usize>) {
        if self.goal_unmatched() && self.search.rounds < self.config.search.rounds {
            self.search.rounds += 1;
            self.search.phase = SearchPhase::Scanning(self.config.search.scan_turns);
            return self.search_step(pose, collided, j);
        }
        (Action::Stop, Some(j))
    }

    /// One step of the search for the last waypoint `j`'s landmark.
    fn search_step(&mut self, pose: Pose2, collided: bool, j: usize) -> (Action, Option<usize>) {
        loop {
            match self.search.phase {
                SearchPhase::Idle => return (Action::Stop, Some(j)),
                SearchPhase::Scanning(left) if left > 0 => {
                    self.search.phase = SearchPhase::Scanning(left - 1);
                    return (Action::TurnLeft, Some(j));
                }
                SearchPhase::Scanning(_) => {
                    if self.search.rounds >= self.config.search.rounds {
                        self.search.phase = SearchPhase::Idle;
                        return (Action::Stop, Some(j));
                    }
                    let Some(w) = self.waypoint_belief(j) else {
                        self.search.phase = SearchPhase::Idle;
                        return (Action::Stop, Some(j));
                    };
                    let xy = pose.position();
                    let mut point = [w.mean[0], w.mean[1]];
                    for _ in 0..self.config.target.max_draws.max(1) {
                        point = sample_target(
                            &mut self.rng,
                            &w,
                            self.navigator.grid(),
                            &self.config.target,
                            self.config.navigation.snap_radius_m,
                        )
                        .0;
                        if (point[0] - xy[0]).hypot(point[1] - xy[1])
                            >= self.config.search.min_move_m
                        {
                            break;
                        }
                    }
                    self.stats.targets_drawn += 1;
                    self.search.phase = SearchPhase::Moving(point);
                }
                SearchPhase::Moving(t) => match self.nav_step(pose, t, collided) {
                    NavDecision::Act(a) => return (a, Some(j)),
                    // There (or no way there): scan from here.
                    _ => {
                        self.search.rounds += 1;
                        self.search.phase = SearchPhase::Scanning(self.config.search.scan_turns);
                    }
                },
            }
        }
    }

    fn record(&mut self, obs: &Observation, assoc: Vec<AssociationRecord>, action: Action) {
        if self.trace.is_none() {
            return;
        }
        let est = self.estimator.current_pose();
        let cov = self.estimator.current_pose_cov();
        let waypoints = (0..self.estimator.num_waypoints())
            .filter_map(|j| self.waypoint_belief(j))
            .map(|b| WaypointEstimate {
                index: b.index,
                mean: b.mean,
                cov_xy: b.cov_xy,
            })
            .collect();
        let mut landmarks: Vec<LandmarkEstimate> = (0..self.spec.landmarks.len())
            .filter_map(|j| {
                let p = self.estimator.point(Key::landmark(j as u64))?;
                let c = self.estimator.landmark_cov(j)?;
                Some(LandmarkEstimate {
                    kind: "inferred".into(),
                    index: j,
                    label: self.spec.landmarks[j].phrase.clone(),
                    mean: [p.x, p.y],
                    cov: [[c[(0, 0)], c[(0, 1)]], [c[(1, 0)], c[(1, 1)]]],
                })
            })
            .collect();
        for l in &self.slam.landmarks {
            landmarks.push(LandmarkEstimate {
                kind: "slam".into(),
                index: l.index,
                label: l.label.clone(),
                mean: l.belief.mean,
                cov: l.belief.cov,
            });
        }
        let step = StepTrace {
            step: obs.step,
            true_pose: self.truth,
            estimated_pose: est.into(),
            pose_cov: [
                [cov[(0, 0)], cov[(0, 1)], cov[(0, 2)]],
                [cov[(1, 0)], cov[(1, 1)], cov[(1, 2)]],
                [cov[(2, 0)], cov[(2, 1)], cov[(2, 2)]],
            ],
            waypoints,
            landmarks,
            associations: assoc,
            chosen_waypoint: self.chosen,
            next_waypoint: self.next,
            target: self.target.map(|t| t.point),
            target_source: self.target.map(|t| t.source),
            action,
        };
        if let Some(t) = self.trace.as_mut() {
            t.steps.push(step);
        }
    }
}

impl Agent for NlSlamAgent {
    fn observe_truth(&mut self, truth: &nlslam_sim::Truth) {
        self.truth = Some(truth.pose);
    }

    fn act(&mut self, obs: &Observation) -> Action {
        let t0 = Instant::now();
        if self.stopped {
            return Action::Stop;
        }
        if self.config.navigator == NavigatorKind::Oracle && self.truth.is_none() {
            // A method that runs the oracle navigator declares privileges; without the truth
            // the agent does not guess.
            self.last_error =
                Some("the oracle navigator needs the true pose, which was not handed over".into());
            self.stopped = true;
            return Action::Stop;
        }
        if obs.step > 0 {
            let o = obs.odometry;
            if o.dx_m.is_finite() && o.dy_m.is_finite() && o.dtheta_rad.is_finite() {
                self.estimator.predict(&o, &self.config.odometry_noise);
            }
        }
        let predicted_ns = ns_since(t0);
        let solve_before = self.estimator.solve_times();
        let sensing_before = self.clock.sensing_ns;
        let text_before = self.clock.text_ns;
        let t_sense = Instant::now();
        let keyframes_before = self.estimator.keyframes();
        let assoc = self.sense(obs);
        let sense_ns = ns_since(t_sense);
        let solve_after = self.estimator.solve_times();
        let solve_ns = solve_after.since(&solve_before).total_ns();
        // A new keyframe comes with a solve (deterministic, unlike the clock).
        let solved = self.estimator.keyframes() > keyframes_before;
        self.map(obs, solved);
        let sensing_part = self.clock.sensing_ns - sensing_before;
        let text_part = self.clock.text_ns - text_before;
        self.clock.sensing_ns += predicted_ns;
        self.clock.association_ns += sense_ns.saturating_sub(sensing_part + text_part + solve_ns);
        let nav_before = self.clock.navigation_ns;
        let t_decide = Instant::now();
        let (action, _) = self.decide(obs);
        let decide_ns = ns_since(t_decide);
        self.clock.policy_ns += decide_ns.saturating_sub(self.clock.navigation_ns - nav_before);
        if action == Action::Stop {
            self.stopped = true;
        }
        self.step += 1;
        self.stats.steps = self.step;
        // Latency of the agent step proper (the optional trace recording is not counted).
        let total = t0.elapsed();
        self.clock.total_ns += total.as_nanos().min(u64::MAX as u128) as u64;
        self.latencies_us.push(total.as_secs_f64() * 1e6);
        self.record(obs, assoc, action);
        action
    }

    /// The SLAM estimate of the current pose (the latest keyframe's estimate ⊕ the odometry
    /// since), the pose the trace records as `estimated_pose`.
    fn estimated_pose(&self) -> Option<Pose2> {
        Some(self.estimator.current_pose().into())
    }

    fn stage_times_ns(&self) -> Vec<(&'static str, u64)> {
        let c = self.clock;
        let e = self.estimator.solve_times().since(&self.setup_solve);
        let parts = [
            ("sensing", c.sensing_ns),
            ("text", c.text_ns),
            ("association", c.association_ns),
            ("solve", e.update_ns),
            ("marginals", e.marginals_ns),
            ("language", e.language_ns),
            ("policy", c.policy_ns),
            ("navigation", c.navigation_ns),
            ("mapping", c.mapping_ns),
            ("map_rebuild", c.map_rebuild_ns),
        ];
        let counted: u64 = parts.iter().map(|p| p.1).sum();
        let mut v = parts.to_vec();
        v.push(("other", c.total_ns.saturating_sub(counted)));
        v
    }
}
