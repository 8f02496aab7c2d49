//! [`AgentConfig`]: every knob of the NL-SLAM agent, with documented defaults.
//!
//! Overridable with `--set key=value` through `nlslam-config` (`alpha=0.5`,
//! `agent.association=joint`, `agent.alpha=2`, ...; the navigator's keys are the run's
//! `navigation.*` section).

use nlslam_language::factors::FactorTable;
use nlslam_nav::NavigatorConfig;
use serde::{Deserialize, Serialize};

/// The uncertainty measure `u(w_j)` of the waypoint-selection rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Uncertainty {
    /// `tr(Λ)`, the trace of the information matrix `Σ⁻¹` of the waypoint's position, as the
    /// paper writes it (taken literally this *prefers* the least-known waypoint: exploration).
    Information,
    /// `tr(Σ)`, the trace of the position covariance (m²): prefers well-localised waypoints.
    Covariance,
}

/// How detections are associated to the instruction's (inferred) landmarks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssociationMode {
    /// The paper: each detection goes to the inferred landmark of highest text cosine
    /// similarity, if it is above [`AgentConfig::similarity_threshold`].
    Pairwise,
    /// Ours: text *and* spatial prior. Candidates by (a lower) text similarity, gated by the
    /// Mahalanobis distance to the inferred landmark's current marginal, assigned one-to-one per
    /// step by least joint cost, ordinals respected, robust (Huber) observation factors.
    Joint,
    /// Ours, instance level (`factored` estimation only): every detection goes to an object
    /// instance (its SLAM landmark); after every solve each inferred landmark is assigned *one*
    /// instance or none, the one whose fused sightings best fit the landmark's predictive (the
    /// instruction's geometry and the other landmarks' matches, its own left out) among those
    /// whose mean text similarity reaches [`AgentConfig::similarity_threshold`]; one-to-one,
    /// ordinals as ranks, revisited as instances are seen ([`InstanceAssociationConfig`]).
    Instances,
}

/// How the language-inferred graph and the SLAM graph are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimation {
    /// The paper's factorisation `p(X, L | Z) · p(W, L̂ | X, Z, R)` (its §III-C): poses `X` and
    /// observed landmarks `L` come from ordinary landmark SLAM over *every* detection; the
    /// waypoints `W` and inferred landmarks `L̂` are then solved conditioned on those poses, each
    /// associated detection becoming a world-frame point observation of its inferred landmark.
    /// The instruction's prior and a wrong association can move `W` and `L̂`, never the robot's
    /// own pose estimate.
    Factored,
    /// One joint MAP over `X, L, W, L̂` in a single graph: associated detections observe the
    /// inferred landmark directly from the pose, so the language prior (and a wrong match)
    /// also pulls the robot's poses. Kept for comparison (results/failure_modes.md).
    Joint,
}

/// Which pose the navigator plans from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NavigatorKind {
    /// Geodesic planner on the (coarsened) navigable grid, from the *estimated* pose.
    Planner,
    /// True pose (`Observation::true_pose`) and exact shortest paths on the world grid: the
    /// ablation that removes localisation error from navigation.
    Oracle,
}

/// Odometry noise the agent assumes for its between factors (per step, 1σ).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdometryNoise {
    /// Forward σ per step, plus this fraction of the step's translation (m). Default 0.02 m.
    pub x_m: f64,
    /// Lateral σ per step (m). Default 0.02 m.
    pub y_m: f64,
    /// Heading σ per step (rad). Default 0.035 rad (2°).
    pub theta_rad: f64,
    /// Extra forward σ per metre travelled (m/m). Default 0.05.
    pub x_per_m: f64,
    /// Extra heading σ per radian turned (rad/rad). Default 0.05.
    pub theta_per_rad: f64,
}

impl Default for OdometryNoise {
    fn default() -> Self {
        OdometryNoise {
            x_m: 0.02,
            y_m: 0.02,
            theta_rad: 0.035,
            x_per_m: 0.05,
            theta_per_rad: 0.05,
        }
    }
}

/// Landmark measurement noise the agent assumes for its range-bearing factors (1σ).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LandmarkNoise {
    /// Range σ at zero range (m). Default 0.1 m.
    pub range_m: f64,
    /// Extra range σ per metre of range (m/m). Default 0.05.
    pub range_per_m: f64,
    /// Bearing σ (rad). Default 0.05 rad (≈ 3°).
    pub bearing_rad: f64,
}

impl Default for LandmarkNoise {
    fn default() -> Self {
        LandmarkNoise {
            range_m: 0.1,
            range_per_m: 0.05,
            bearing_rad: 0.05,
        }
    }
}

/// Parameters of the joint (text + spatial) association.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointAssociationConfig {
    /// Lowest text similarity for a detection to be a candidate of an inferred landmark (lower
    /// than the pairwise threshold, so that a look-alike label can still match where the spatial
    /// prior agrees). Default 0.5.
    pub min_similarity: f64,
    /// Chi-square gate on the squared Mahalanobis distance (2 dof) between the detection and the
    /// inferred landmark's marginal. Default 9.21 (99 %).
    pub gate_chi2: f64,
    /// Weight of the text term in the assignment cost `D² + text_weight·(1 − sim)/(1 − min_sim)`
    /// (dimensionless, like D²). Default 6.
    pub text_weight: f64,
    /// Huber threshold (whitened units) on the observation factors of inferred landmarks, so a
    /// wrong match weighs less. 0 disables. Default 2.
    pub huber_k: f64,
    /// Two sightings of one category closer than this (m, world frame, from the estimate) are
    /// taken as the same object when counting instances for ordinals ("the second door").
    /// Default 1.0 m.
    pub same_object_m: f64,
}

impl Default for JointAssociationConfig {
    fn default() -> Self {
        JointAssociationConfig {
            min_similarity: 0.5,
            gate_chi2: 9.21,
            text_weight: 6.0,
            huber_k: 2.0,
            same_object_m: 1.0,
        }
    }
}

/// Parameters of instance-level association (`association = instances`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InstanceAssociationConfig {
    /// Chi-square gate (2 dof) on the squared Mahalanobis distance between an instance's fused
    /// sightings and the inferred landmark's predictive. Default 9.21 (99 %).
    pub gate_chi2: f64,
    /// Weight of the text term in the assignment cost
    /// `D² + text_weight·(1 − sim)/(1 − similarity_threshold)` (dimensionless, like D²).
    /// Default 2.
    pub text_weight: f64,
    /// Landmarks are met in the order the instruction names them: a landmark related to
    /// waypoint `w_i` may be matched only once `i ≤ progress + lookahead_waypoints`, where
    /// `progress` is the first waypoint not yet reached or the furthest waypoint whose matched
    /// landmark the robot has come within `progress_radius_m` of, whichever is further (so a
    /// "table" seen at the start is not taken for the goal's table eight waypoints on; it is
    /// considered again, from the SLAM map, once the robot has progressed). A large value
    /// (e.g. 1000) turns the rule off. Default 2.
    pub lookahead_waypoints: usize,
    /// See `lookahead_waypoints` (m, estimated positions). Default 3 m.
    pub progress_radius_m: f64,
}

impl Default for InstanceAssociationConfig {
    fn default() -> Self {
        InstanceAssociationConfig {
            gate_chi2: 9.21,
            text_weight: 2.0,
            lookahead_waypoints: 2,
            progress_radius_m: 3.0,
        }
    }
}

/// Searching for the goal before stopping (`search.rounds > 0`): ours, not the paper's.
///
/// The paper stops at the last waypoint's estimate whether or not its landmark was ever seen;
/// when it was not, that estimate is the instruction's prior alone, metres off. With search, on
/// reaching the last waypoint while its (main) landmark has no match, the robot first turns a
/// full circle in place (`scan_turns` turns), then, if the landmark is still unmatched, walks
/// to a point drawn from the waypoint's posterior at least `min_move_m` away and scans again,
/// up to `rounds` scans; then it stops. A match at any time ends the search: the waypoint's
/// estimate moves to the landmark and the ordinary reach rule stops there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SearchConfig {
    /// Scans before stopping unmatched (0: stop at once, the paper's rule). Default 4
    /// (results/association.md, val_unseen: chosen with `association = instances` and
    /// `target.redraw_after_steps = 50` by the rule declared there).
    pub rounds: usize,
    /// Turns of one scan (24 × 15° = a full circle with VLN-CE's turn). Default 24.
    pub scan_turns: usize,
    /// Smallest distance (m) from the robot of the point walked to between scans (drawn from
    /// the waypoint's posterior, at most `target.max_draws` tries). Default 1.5 m.
    pub min_move_m: f64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            rounds: 4,
            scan_turns: 24,
            min_move_m: 1.5,
        }
    }
}

/// When and how the navigation target is drawn from the chosen waypoint's posterior.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetConfig {
    /// Rejection-sampling attempts for a navigable target before falling back to the navigable
    /// cell nearest the posterior mean. Default 32.
    pub max_draws: usize,
    /// Resample when the chosen waypoint's mean moved this far (m) since the draw. Default 0.5 m.
    pub resample_shift_m: f64,
    /// Resample when the trace of the chosen waypoint's position covariance fell below this
    /// fraction of its value at the draw. Default 0.5.
    pub resample_trace_ratio: f64,
    /// Fewest steps between two draws for the same waypoint (bounds planning cost), except when
    /// the target is reached or unreachable. Default 10.
    pub min_steps_between_draws: usize,
    /// Scale on the posterior σ when sampling (1 = the posterior itself). Default 1.
    pub sigma_scale: f64,
    /// When neither a draw nor a redraw can be reached (the drawn target lies in a pocket the
    /// planner finds cut off, or the waypoint in furniture or outside the mapped house), the
    /// target becomes the reachable place nearest the waypoint's mean within this radius (m;
    /// `nlslam_nav::Navigator::reachable_approach_point`); 0 turns this off (the robot then
    /// steers at the mean, else turns in place, as before). Default 0 (off): on val_unseen 1.5 m
    /// (the baselines' approach radius) changed the outcome of 2 of 325 episodes, SR 0.683 →
    /// 0.677 (train 0.638 → 0.640), so it did not earn the default (`results/tuning.md`).
    pub reachable_radius_m: f64,
    /// A target not reached this many steps after it was drawn is drawn again (from the same
    /// waypoint's posterior): on the sensed map, unknown space is planned through as free, so a
    /// target drawn beyond an outer wall can keep the robot looking for a way round until the
    /// step limit. 0 disables (the target stays until reached, unreachable or moved). Default 50
    /// (results/association.md).
    pub redraw_after_steps: usize,
}

impl Default for TargetConfig {
    fn default() -> Self {
        TargetConfig {
            max_draws: 32,
            resample_shift_m: 0.5,
            resample_trace_ratio: 0.5,
            min_steps_between_draws: 10,
            sigma_scale: 1.0,
            reachable_radius_m: 0.0,
            redraw_after_steps: 50,
        }
    }
}

/// All parameters of the NL-SLAM agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentConfig {
    /// α of the waypoint-selection rule `‖w_j ⊖ x_i‖² + α·u(w_j)` (m² per unit of `u`).
    /// Default 10, set from the α study (results/alpha.md, `uncertainty = covariance`): on the
    /// first 250 oc2d episodes × 2 seeds α ∈ [8, 16] beat the earlier default 0.5 by
    /// SR +0.03–0.04 and SPL +0.04–0.05 (intervals exclude 0); on the disjoint episodes
    /// 250–1399 (seed 0) α = 10 vs 0.5 gave SR +0.010 [−0.010, +0.030], SPL +0.030
    /// [+0.014, +0.045], nDTW +0.018 [+0.005, +0.031].
    pub alpha: f64,
    /// The measure `u`. Default `covariance` (see the crate README for the study).
    pub uncertainty: Uncertainty,
    /// Cosine similarity of text embeddings above which a detection matches an inferred
    /// landmark (pairwise and instances modes). Default 0.75, chosen with `waypoint_reached_m` by the tuning
    /// protocol every method gets (`tools/tune.sh`, `results/tuning.md`: 3 × 3 grid on
    /// val_unseen, SR then SPL; 0.8 before).
    pub similarity_threshold: f64,
    /// Association mode. Default `instances` (since issue 15: on val_unseen, with the search
    /// before stopping and the stale-target redraw, SR +0.09 [+0.05, +0.14] over `pairwise`,
    /// world-cluster interval, 3 seeds, results/association.md; `pairwise` is the paper's rule,
    /// `--set association=pairwise agent.search.rounds=0 agent.target.redraw_after_steps=0`
    /// restores the former defaults).
    pub association: AssociationMode,
    /// Attribute containment in the text similarity: when a detection carries every attribute
    /// the instruction's landmark names, its similarity is the larger of the plain cosine and
    /// the cosine with only those attributes kept, so a detector that reports more attributes
    /// than the instruction mentions ("large black bathtub" for "the black bathtub") is not
    /// penalised; a detection missing a named attribute gets the plain cosine. With `false`:
    /// the plain cosine of the full phrases (the paper's rule taken literally). Default `true`
    /// (measured: results/table3.md, oracle detector).
    pub attribute_containment: bool,
    /// How the language-inferred graph is combined with SLAM. Default `factored` (the paper's
    /// decomposition).
    pub estimation: Estimation,
    /// `factored` only: an inferred landmark's point observation carries the observing pose's
    /// covariance (first order, at observation time) besides the range-bearing noise. With
    /// `false` the poses are taken as exact (strict conditioning). Default `true`.
    pub inferred_observation_pose_cov: bool,
    /// `factored` only: Gauss-Newton iterations of the (small) language graph per solve, warm
    /// started from its last estimate. Default 5.
    pub language_solver_iterations: usize,
    /// Navigator. Default `planner`.
    pub navigator: NavigatorKind,
    /// A waypoint is reached when the *estimated* pose is within this distance (m) of its
    /// estimated position. Default 0.75 m, chosen by the tuning protocol (`results/tuning.md`,
    /// val_unseen); the paper's 0.5 m before, which on
    /// the sensed map let the robot pass the stop waypoint and walk on.
    pub waypoint_reached_m: f64,
    /// A waypoint whose estimated position lies off the navigable space (typically the stop
    /// waypoint "at the table", whose relation puts it at the object's centre) is also reached
    /// within `waypoint_reached_m` of the navigable point nearest to it (searched up to
    /// `navigation.snap_radius_m`): the robot cannot stand inside furniture, and in our 2D
    /// world objects are solid (in the paper's Habitat scenes the agent can get closer). With
    /// `false`, only the literal 0.5 m test. Default `true`.
    pub reach_nearest_navigable: bool,
    /// Also count the chosen *intermediate* waypoint as reached when the navigator arrives at the navigation
    /// target drawn from its posterior (the draw *is* the agent's realisation of the
    /// waypoint). Without this, a waypoint whose posterior stays broad (its landmark never
    /// seen) is chased target after target until the step limit. The last (stop) waypoint
    /// counts only when the trace of its position covariance is at most
    /// `stop_arrival_max_trace_m2`. Default `false`: the strict reading of the paper (only the
    /// 0.5 m test against the estimate). Measured on the first 100 oc2d episodes (seed 1):
    /// with `true` and `stop_arrival_max_trace_m2=1e9` SR rose 0.26 → 0.34 (SPL 0.17 → 0.29,
    /// nDTW 0.42 → 0.54), but it stops early in a hand-checked episode, so it is not the default.
    pub arrival_reaches_waypoint: bool,
    /// See `arrival_reaches_waypoint`: the largest trace of the stop waypoint's position
    /// covariance (m²) at which arriving at its drawn target stops the episode. Default
    /// 0.25 m² (σ ≈ 0.35 m per axis).
    pub stop_arrival_max_trace_m2: f64,
    /// The agent stops by itself after this many steps (VLN-CE's limit). Default 500.
    pub max_steps: usize,
    /// Prior σ on the start pose `[x_m, y_m, θ_rad]` (the start pose is given). Default
    /// `[0.01, 0.01, 0.01]`.
    pub start_sigma: [f64; 3],
    /// σ `[x_m, y_m, θ_rad]` the agent assumes for a pose-sensor reading: when the observation
    /// carries one (`sim.pose_sensor.mode = gps_compass`), each keyframe gets a prior at the
    /// reading with this σ, so SLAM is anchored to the sensor as well as to odometry and
    /// landmarks. Default `[0.05, 0.05, 0.02]` (a floor also for an exact sensor: a zero σ would
    /// make the prior singular).
    pub pose_sensor_sigma: [f64; 3],
    /// σ of the tie between the start pose and waypoint `w0` `[x_m, y_m, θ_rad]`. Default
    /// `[0.05, 0.05, 0.05]`.
    pub start_waypoint_sigma: [f64; 3],
    /// Assumed odometry noise.
    pub odometry_noise: OdometryNoise,
    /// Assumed landmark measurement noise.
    pub landmark_noise: LandmarkNoise,
    /// Chi-square gate (2 dof) for associating a detection with an existing SLAM landmark of the
    /// same label; otherwise it starts a new one. Default 9.21 (99 %).
    pub slam_gate_chi2: f64,
    /// Solver iterations per keyframe: 1 = one iSAM2 update (partial re-elimination, fluid
    /// relinearisation: the standard per-step use); each extra one adds a full Gauss-Newton
    /// step and a relinearisation before the marginals. Default 1. Measured on the first 200
    /// oc2d episodes (seed 1, 2 threads, same run): 1 vs 2 gave SR 0.68 vs 0.68, SPL 0.43 vs
    /// 0.45, nDTW 0.53 vs 0.56 (intervals ±0.04–0.07) for 3.66 vs 13.6 s of CPU (3.7× less).
    pub solver_iterations: usize,
    /// A new pose variable (keyframe) is added at a step with detections only when at least
    /// this many steps passed since the last one; the detections of the steps in between are
    /// not used (the same objects are seen again). Bounds the graph size and the solves per
    /// episode. Default 2.
    pub min_steps_between_keyframes: usize,
    /// Detections beyond this range (m) are ignored (their bearing is too noisy). Default 8 m.
    pub max_detection_range_m: f64,
    /// Joint association parameters.
    pub joint: JointAssociationConfig,
    /// Instance-level association parameters.
    pub instances: InstanceAssociationConfig,
    /// Searching for the goal before stopping.
    pub search: SearchConfig,
    /// Whether waypoint selection may skip a waypoint whose landmark is matched. `true` is the
    /// paper's rule (`argmin` over every remaining waypoint). With `false`, the selection only
    /// considers the remaining waypoints up to the first one with a matched landmark: uncertain
    /// waypoints may still be skipped, but the instruction's order is kept through the ones the
    /// robot has found (so a wrong match further on cannot draw the robot past them). Default
    /// `true`.
    pub skip_matched_waypoints: bool,
    /// Navigation-target sampling.
    pub target: TargetConfig,
    /// The navigator's parameters. Not part of the agent's config section: a run's navigator is
    /// configured once for every method, in the top-level `navigation` section, which the
    /// runner copies here (`nlslam_eval::RunConfig::navigation`).
    #[serde(skip)]
    pub navigation: NavigatorConfig,
    /// The factor table (defaults: the language crate's `data/factor_table.toml`).
    pub factor_table: FactorTable,
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            alpha: 10.0,
            uncertainty: Uncertainty::Covariance,
            similarity_threshold: 0.75,
            association: AssociationMode::Instances,
            attribute_containment: true,
            estimation: Estimation::Factored,
            inferred_observation_pose_cov: true,
            language_solver_iterations: 5,
            navigator: NavigatorKind::Planner,
            waypoint_reached_m: 0.75,
            reach_nearest_navigable: true,
            arrival_reaches_waypoint: false,
            stop_arrival_max_trace_m2: 0.25,
            max_steps: 500,
            start_sigma: [0.01, 0.01, 0.01],
            pose_sensor_sigma: [0.05, 0.05, 0.02],
            start_waypoint_sigma: [0.05, 0.05, 0.05],
            odometry_noise: OdometryNoise::default(),
            landmark_noise: LandmarkNoise::default(),
            slam_gate_chi2: 9.21,
            solver_iterations: 1,
            min_steps_between_keyframes: 2,
            max_detection_range_m: 8.0,
            joint: JointAssociationConfig::default(),
            instances: InstanceAssociationConfig::default(),
            search: SearchConfig::default(),
            skip_matched_waypoints: true,
            target: TargetConfig::default(),
            navigation: NavigatorConfig::default(),
            factor_table: FactorTable::default(),
        }
    }
}

/// A configuration value out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("agent config `{key}` = {value}: {problem}")]
pub struct ConfigRangeError {
    /// Dotted key.
    pub key: String,
    /// The value, formatted.
    pub value: String,
    /// What is wrong.
    pub problem: String,
}

impl AgentConfig {
    /// Checks every number is finite and in range.
    pub fn validate(&self) -> Result<(), ConfigRangeError> {
        let positive = [
            ("waypoint_reached_m", self.waypoint_reached_m),
            ("start_sigma[0]", self.start_sigma[0]),
            ("start_sigma[1]", self.start_sigma[1]),
            ("start_sigma[2]", self.start_sigma[2]),
            ("pose_sensor_sigma[0]", self.pose_sensor_sigma[0]),
            ("pose_sensor_sigma[1]", self.pose_sensor_sigma[1]),
            ("pose_sensor_sigma[2]", self.pose_sensor_sigma[2]),
            ("start_waypoint_sigma[0]", self.start_waypoint_sigma[0]),
            ("start_waypoint_sigma[1]", self.start_waypoint_sigma[1]),
            ("start_waypoint_sigma[2]", self.start_waypoint_sigma[2]),
            ("odometry_noise.x_m", self.odometry_noise.x_m),
            ("odometry_noise.y_m", self.odometry_noise.y_m),
            ("odometry_noise.theta_rad", self.odometry_noise.theta_rad),
            ("landmark_noise.range_m", self.landmark_noise.range_m),
            (
                "landmark_noise.bearing_rad",
                self.landmark_noise.bearing_rad,
            ),
            ("slam_gate_chi2", self.slam_gate_chi2),
            ("max_detection_range_m", self.max_detection_range_m),
            ("joint.gate_chi2", self.joint.gate_chi2),
            ("joint.same_object_m", self.joint.same_object_m),
            ("instances.gate_chi2", self.instances.gate_chi2),
            ("target.resample_shift_m", self.target.resample_shift_m),
            ("target.sigma_scale", self.target.sigma_scale),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigRangeError {
                    key: key.into(),
                    value: v.to_string(),
                    problem: "must be finite and positive".into(),
                });
            }
        }
        let non_negative = [
            ("alpha", self.alpha),
            ("odometry_noise.x_per_m", self.odometry_noise.x_per_m),
            (
                "odometry_noise.theta_per_rad",
                self.odometry_noise.theta_per_rad,
            ),
            (
                "landmark_noise.range_per_m",
                self.landmark_noise.range_per_m,
            ),
            ("joint.text_weight", self.joint.text_weight),
            ("joint.huber_k", self.joint.huber_k),
            ("instances.text_weight", self.instances.text_weight),
            ("search.min_move_m", self.search.min_move_m),
            (
                "instances.progress_radius_m",
                self.instances.progress_radius_m,
            ),
            ("target.reachable_radius_m", self.target.reachable_radius_m),
        ];
        for (key, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigRangeError {
                    key: key.into(),
                    value: v.to_string(),
                    problem: "must be finite and non-negative".into(),
                });
            }
        }
        let unit = [
            ("similarity_threshold", self.similarity_threshold),
            ("joint.min_similarity", self.joint.min_similarity),
            (
                "target.resample_trace_ratio",
                self.target.resample_trace_ratio,
            ),
        ];
        for (key, v) in unit {
            if !(v.is_finite() && (-1.0..1.0).contains(&v)) {
                return Err(ConfigRangeError {
                    key: key.into(),
                    value: v.to_string(),
                    problem: "must lie in [-1, 1)".into(),
                });
            }
        }
        if let Err(e) = self.navigation.validate("navigation") {
            return Err(ConfigRangeError {
                key: e.key,
                value: e.value,
                problem: e.problem,
            });
        }
        if self.association == AssociationMode::Instances && self.estimation != Estimation::Factored
        {
            return Err(ConfigRangeError {
                key: "association".into(),
                value: "instances".into(),
                problem: "needs estimation = factored (instances observe the language graph)"
                    .into(),
            });
        }
        if self.solver_iterations == 0 {
            return Err(ConfigRangeError {
                key: "solver_iterations".into(),
                value: "0".into(),
                problem: "must be at least 1".into(),
            });
        }
        if self.language_solver_iterations == 0 {
            return Err(ConfigRangeError {
                key: "language_solver_iterations".into(),
                value: "0".into(),
                problem: "must be at least 1".into(),
            });
        }
        if self.min_steps_between_keyframes == 0 {
            return Err(ConfigRangeError {
                key: "min_steps_between_keyframes".into(),
                value: "0".into(),
                problem: "must be at least 1".into(),
            });
        }
        if let Err((key, problem)) = self.factor_table.validate() {
            return Err(ConfigRangeError {
                key: format!("factor_table.{key}"),
                value: String::new(),
                problem,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = AgentConfig::default();
        c.validate().unwrap();
        let j = serde_json::to_string(&c).unwrap();
        let back: AgentConfig = serde_json::from_str(&j).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_rejected() {
        assert!(serde_json::from_str::<AgentConfig>(r#"{"alfa": 1}"#).is_err());
        let c: AgentConfig =
            serde_json::from_str(r#"{"alpha": 2, "uncertainty": "information"}"#).unwrap();
        assert_eq!(c.uncertainty, Uncertainty::Information);
        let bad = AgentConfig {
            waypoint_reached_m: f64::NAN,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().key, "waypoint_reached_m");
    }

    #[test]
    fn overrides_through_nlslam_config() {
        let sets = [
            nlslam_config::Override::parse("association=joint").unwrap(),
            nlslam_config::Override::parse("alpha=0.75").unwrap(),
        ];
        let c: AgentConfig = nlslam_config::apply(&AgentConfig::default(), &sets, &[]).unwrap();
        assert_eq!(c.association, AssociationMode::Joint);
        assert_eq!(c.alpha, 0.75);
        // The navigator is configured in the run's `navigation` section, not here.
        let nav = [nlslam_config::Override::parse("navigation.lookahead_m=0.75").unwrap()];
        assert!(nlslam_config::apply(&AgentConfig::default(), &nav, &[]).is_err());
    }
}
