//! `planner`: an InstructNav-like step-by-step planner (the paper's second baseline).
//!
//! InstructNav breaks the instruction into paired actions and landmarks and plans to each
//! landmark in turn. Here the parsed [`InferredGraph`] is compiled into a list of [`PlanStep`]s
//! ([`compile_plan`]) executed in order with **dead reckoning** only (no factor graph, no
//! uncertainty):
//! - `Move { distance_m }`: go straight ahead that far, the goal clipped to the known free space
//!   along the heading, reached with the navigator;
//! - `Turn { angle_rad }`: turn in place until the dead-reckoned heading change covers the angle;
//! - `Find { phrase }`: **greedy landmark search**: if a remembered detection matches the phrase
//!   (similarity ≥ threshold) approach it; otherwise scan a full turn in place, then advance
//!   `search_advance_m` and scan again, up to `max_search_rounds`, then give up on the step.
//!
//! After the last step the agent stops.

use crate::common::{
    AttributeMatch, BaselineError, DeadReckoning, Localization, ObjectMemory, SimilarityMemo,
    TextSimilarity, match_text, nearest_navigable_point,
};
use nlslam_language::{ActionKind, InferredGraph, RelationKind};
use nlslam_nav::{NavDecision, Navigator, PlanningGrid};
use nlslam_sim::{Action, Agent, Observation, Pose2};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;

/// Parameters of the [`PlannerAgent`] (keys under `planner.` in the run config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Minimum text similarity between a landmark phrase and a detection for a match
    /// (similarity units, cosine-like). Default 0.8 (kept by the tuning protocol every method
    /// gets, `tools/tune.sh`, `results/tuning.md`).
    pub similarity_threshold: f64,
    /// Distance of a `forward` with no landmark, metres. Default 2.0 (the paper's 2 m prior mean).
    pub forward_m: f64,
    /// Distance driven on after a `go through` / `pass` landmark (or a `past` relation), metres.
    /// Default 1.0.
    pub past_m: f64,
    /// Distance to a landmark's estimate at which it counts as reached, metres. Default 0.75,
    /// chosen by the tuning protocol (`results/tuning.md`, val_unseen); 1.0 before.
    pub reach_m: f64,
    /// Radius around a landmark's estimate searched for a free cell to navigate to, metres.
    /// Default 1.5.
    pub approach_radius_m: f64,
    /// Advance between two scans of the greedy search, metres. Default 2.0.
    pub search_advance_m: f64,
    /// Scans (each a full turn) before a landmark is given up. Default 3.
    pub max_search_rounds: usize,
    /// Clearance kept from obstacles when a straight move is clipped to free space, metres.
    /// Default 0.3.
    pub wall_margin_m: f64,
    /// Detections of the same text within this distance are one object, metres. Default 1.0.
    pub merge_radius_m: f64,
    /// Which detected attributes are compared: `named` (default: only those the instruction
    /// names) or `all`.
    pub attribute_match: AttributeMatch,
    /// Pose source: `dead_reckoning` (default) or `true_pose` (oracle localization).
    pub localization: Localization,
    /// Actions tried within one step before falling back to a turn (guards against loops).
    /// Default 16.
    pub max_decisions_per_step: usize,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            similarity_threshold: 0.8,
            forward_m: 2.0,
            past_m: 1.0,
            reach_m: 0.75,
            approach_radius_m: 1.5,
            search_advance_m: 2.0,
            max_search_rounds: 3,
            wall_margin_m: 0.3,
            merge_radius_m: 1.0,
            max_decisions_per_step: 16,
            attribute_match: AttributeMatch::Named,
            localization: Localization::DeadReckoning,
        }
    }
}

impl PlannerConfig {
    /// Check every value is in range.
    pub fn validate(&self) -> Result<(), BaselineError> {
        let bad = |key: &str, reason: String| BaselineError::BadConfig {
            key: format!("planner.{key}"),
            reason,
        };
        for (k, v) in [
            ("forward_m", self.forward_m),
            ("reach_m", self.reach_m),
            ("approach_radius_m", self.approach_radius_m),
            ("search_advance_m", self.search_advance_m),
            ("merge_radius_m", self.merge_radius_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(k, format!("must be positive, got {v}")));
            }
        }
        for (k, v) in [
            ("past_m", self.past_m),
            ("wall_margin_m", self.wall_margin_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(k, format!("must be ≥ 0, got {v}")));
            }
        }
        if !self.similarity_threshold.is_finite() {
            return Err(bad("similarity_threshold", "must be finite".into()));
        }
        if self.max_decisions_per_step == 0 {
            return Err(bad("max_decisions_per_step", "must be ≥ 1".into()));
        }
        Ok(())
    }
}

/// One step of the compiled plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStep {
    /// Go straight ahead, metres.
    Move {
        /// Distance, metres.
        distance_m: f64,
    },
    /// Turn in place, radians (counter-clockwise positive).
    Turn {
        /// Angle, radians.
        angle_rad: f64,
    },
    /// Search for a landmark and approach it.
    Find {
        /// The landmark's phrase for similarity: attributes then category (`"blue chair"`).
        phrase: String,
        /// The attributes the instruction names.
        attributes: Vec<String>,
    },
}

/// Compile the parsed instruction into plan steps: for each transition in waypoint order, its
/// action, then the landmark related to the waypoint it leads to (first relation in list order):
/// turns turn first then find; `forward` finds its landmark (or moves `forward_m`);
/// `go_through` / `pass` (and a `past` relation) find the landmark then move `past_m` on.
/// Landmarks related to the start waypoint only are searched first.
pub fn compile_plan(graph: &InferredGraph, config: &PlannerConfig) -> Vec<PlanStep> {
    let landmark_of = |wp: &str| -> Option<(String, Vec<String>, RelationKind)> {
        let r = graph.relations.iter().find(|r| r.waypoint == wp)?;
        let l = graph.landmarks.iter().find(|l| l.id == r.landmark)?;
        Some((l.similarity_phrase(), l.attributes.clone(), r.relation))
    };
    let mut steps = Vec::new();
    for pair in graph.waypoints.windows(2) {
        let (from, to) = (&pair[0], &pair[1]);
        let action = graph
            .transitions
            .iter()
            .find(|t| t.from == *from && t.to == *to)
            .map(|t| t.action);
        let landmark = landmark_of(to);
        let turn = match action {
            Some(ActionKind::TurnLeft) => Some(FRAC_PI_2),
            Some(ActionKind::TurnRight) => Some(-FRAC_PI_2),
            Some(ActionKind::TurnAround) => Some(PI),
            _ => None,
        };
        if let Some(angle_rad) = turn {
            steps.push(PlanStep::Turn { angle_rad });
        }
        match landmark {
            Some((phrase, attributes, relation)) => {
                steps.push(PlanStep::Find { phrase, attributes });
                let past = matches!(action, Some(ActionKind::GoThrough | ActionKind::Pass))
                    || relation == RelationKind::Past;
                if past && config.past_m > 0.0 {
                    steps.push(PlanStep::Move {
                        distance_m: config.past_m,
                    });
                }
            }
            None if turn.is_none() => steps.push(PlanStep::Move {
                distance_m: config.forward_m,
            }),
            None => {}
        }
    }
    if steps.is_empty() {
        // No transitions: go to whatever landmarks are named, in list order.
        for l in &graph.landmarks {
            steps.push(PlanStep::Find {
                phrase: l.similarity_phrase(),
                attributes: l.attributes.clone(),
            });
        }
    }
    steps
}

/// Progress within the current step.
#[derive(Debug, Clone, PartialEq)]
enum Phase {
    /// Not started.
    Start,
    /// Driving to a fixed goal (a move, or a search advance).
    Driving { goal: [f64; 2] },
    /// Turning: radians still to turn (signed), last increment magnitude seen.
    Turning { remaining_rad: f64, last_rad: f64 },
    /// Greedy search: scanning (radians turned so far in this scan), round number.
    Scanning { turned_rad: f64, round: usize },
    /// Greedy search: advancing between scans.
    Advancing { goal: [f64; 2], round: usize },
}

/// Counters describing how the plan went.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlannerStats {
    /// Steps completed.
    pub steps_done: usize,
    /// Landmarks found and approached.
    pub landmarks_reached: usize,
    /// Landmarks given up after the search budget.
    pub landmarks_given_up: usize,
}

/// The InstructNav-like baseline agent for one episode.
pub struct PlannerAgent {
    /// The true pose behind the current observation, when the method declared privileges
    /// (`localization = true_pose`); `None` otherwise.
    truth: Option<Pose2>,
    config: PlannerConfig,
    plan: Vec<PlanStep>,
    current: usize,
    phase: Phase,
    dead_reckoning: DeadReckoning,
    /// The pose the last step acted on (per `localization`), for [`Agent::estimated_pose`].
    acted_pose: Option<Pose2>,
    memory: ObjectMemory,
    banned_objects: Vec<usize>,
    /// Where to stand for remembered object `.0` when its nearest approach point proved cut off
    /// from the robot (see [`Navigator::reachable_approach_point`]).
    approach_override: Option<(usize, [f64; 2])>,
    grid: Arc<PlanningGrid>,
    navigator: Navigator,
    collided: bool,
    similarity: SimilarityMemo,
    stats: PlannerStats,
    stopped: bool,
    /// The last goal given to the navigator (diagnostics).
    last_nav_goal: Option<[f64; 2]>,
}

impl PlannerAgent {
    /// An agent for `episode` following the parsed instruction `graph` over the known navigable
    /// `grid`, moving with `navigator` (fed the dead-reckoned pose) and matching landmark phrases
    /// with `similarity`.
    pub fn new(
        config: PlannerConfig,
        episode_id: &str,
        start: Pose2,
        graph: &InferredGraph,
        grid: Arc<PlanningGrid>,
        navigator: Navigator,
        similarity: Arc<dyn TextSimilarity>,
    ) -> Result<Self, BaselineError> {
        config.validate()?;
        if !start.is_finite() || grid.cell_of(start.position()).is_none() {
            return Err(BaselineError::BadStart {
                episode: episode_id.to_string(),
                pose: start.to_array(),
            });
        }
        let plan = compile_plan(graph, &config);
        Ok(PlannerAgent {
            truth: None,
            memory: ObjectMemory::new(config.merge_radius_m),
            config,
            plan,
            current: 0,
            phase: Phase::Start,
            dead_reckoning: DeadReckoning::new(start),
            acted_pose: None,
            banned_objects: Vec::new(),
            approach_override: None,
            grid,
            navigator,
            collided: false,
            similarity: SimilarityMemo::new(similarity),
            stats: PlannerStats::default(),
            stopped: false,
            last_nav_goal: None,
        })
    }

    /// The compiled plan.
    pub fn plan(&self) -> &[PlanStep] {
        &self.plan
    }
    /// How the plan went so far.
    pub fn stats(&self) -> PlannerStats {
        self.stats
    }
    /// The dead-reckoned pose `[x_m, y_m, theta_rad]`.
    pub fn estimated_pose(&self) -> Pose2 {
        self.dead_reckoning.pose()
    }
    /// The navigator (diagnostics: its map and planning grid).
    pub fn navigator(&self) -> &Navigator {
        &self.navigator
    }
    /// The index of the current plan step and its phase, as text (diagnostics).
    pub fn progress(&self) -> (usize, String) {
        (self.current, format!("{:?}", self.phase))
    }
    /// The remembered objects (diagnostics).
    pub fn memory(&self) -> &ObjectMemory {
        &self.memory
    }
    /// The last goal given to the navigator (diagnostics).
    pub fn last_nav_goal(&self) -> Option<[f64; 2]> {
        self.last_nav_goal
    }

    /// The grid the robot reasons on at run time: the navigator's sensed map when it plans on
    /// one, else the known navigable grid.
    fn space(&self) -> &PlanningGrid {
        if self.navigator.sensed_map().is_some() {
            self.navigator.grid()
        } else {
            &self.grid
        }
    }

    /// The goal of a straight move of `distance_m` from `pose`: the farthest free point along the
    /// heading, backed off by the wall margin.
    fn straight_goal(&self, pose: Pose2, distance_m: f64) -> [f64; 2] {
        let step = 0.5 * self.space().resolution_m();
        let (s, c) = pose.theta_rad.sin_cos();
        let n = (distance_m / step).ceil() as usize;
        let mut reach = 0.0;
        for k in 1..=n {
            let d = (k as f64 * step).min(distance_m);
            if !self
                .space()
                .is_navigable_point([pose.x_m + d * c, pose.y_m + d * s])
            {
                reach = (d - step - self.config.wall_margin_m).max(0.0);
                break;
            }
            reach = d;
        }
        [pose.x_m + reach * c, pose.y_m + reach * s]
    }

    fn matched(&mut self, phrase: &str, named: &[String], pose: Pose2) -> Option<usize> {
        let mode = self.config.attribute_match;
        let mut best: Option<(usize, f64, f64)> = None;
        for (k, o) in self.memory.objects().iter().enumerate() {
            if self.banned_objects.contains(&k) {
                continue;
            }
            let text = match_text(mode, named, &o.label, &o.attributes);
            let s = self.similarity.get(phrase, &text);
            if s.is_nan() || s < self.config.similarity_threshold {
                continue;
            }
            let d = (o.position_m[0] - pose.x_m).hypot(o.position_m[1] - pose.y_m);
            if best.is_none_or(|(_, bs, bd)| s > bs || (s == bs && d < bd)) {
                best = Some((k, s, d));
            }
        }
        best.map(|(k, _, _)| k)
    }

    fn next_step(&mut self) {
        self.approach_override = None;
        self.current += 1;
        self.stats.steps_done += 1;
        self.phase = Phase::Start;
    }

    /// Drive towards `goal`: `Some(action)` while driving, `None` once there (or blocked).
    fn drive(&mut self, pose: Pose2, goal: [f64; 2]) -> Option<Action> {
        if (goal[0] - pose.x_m).hypot(goal[1] - pose.y_m) < 0.5 * self.space().resolution_m() {
            return None;
        }
        self.last_nav_goal = Some(goal);
        match self.navigator.step(pose, goal, self.collided) {
            NavDecision::Act(a) if a != Action::Stop => Some(a),
            _ => None,
        }
    }

    fn decide(&mut self, pose: Pose2, turned_rad: f64, collided: bool) -> Action {
        let mut turned = Some(turned_rad);
        for _ in 0..self.config.max_decisions_per_step {
            let Some(step) = self.plan.get(self.current).cloned() else {
                self.stopped = true;
                return Action::Stop;
            };
            match (step, self.phase.clone()) {
                (PlanStep::Move { distance_m }, Phase::Start) => {
                    let goal = self.straight_goal(pose, distance_m);
                    self.phase = Phase::Driving { goal };
                }
                (PlanStep::Move { .. }, Phase::Driving { goal }) => {
                    if collided {
                        self.next_step();
                        continue;
                    }
                    match self.drive(pose, goal) {
                        Some(a) => return a,
                        None => self.next_step(),
                    }
                }
                (PlanStep::Turn { angle_rad }, Phase::Start) => {
                    self.phase = Phase::Turning {
                        remaining_rad: angle_rad,
                        last_rad: 0.0,
                    };
                    turned = None;
                }
                (
                    PlanStep::Turn { .. },
                    Phase::Turning {
                        mut remaining_rad,
                        mut last_rad,
                    },
                ) => {
                    if let Some(t) = turned.take() {
                        remaining_rad -= t;
                        if t != 0.0 {
                            last_rad = t.abs();
                        }
                    }
                    // Done when a further turn would overshoot more than it helps.
                    if last_rad > 0.0 && remaining_rad.abs() <= 0.5 * last_rad
                        || remaining_rad.abs() < 1e-9
                    {
                        self.next_step();
                        continue;
                    }
                    self.phase = Phase::Turning {
                        remaining_rad,
                        last_rad,
                    };
                    return if remaining_rad > 0.0 {
                        Action::TurnLeft
                    } else {
                        Action::TurnRight
                    };
                }
                (PlanStep::Find { phrase, attributes }, phase) => {
                    if let Some(k) = self.matched(&phrase, &attributes, pose) {
                        let obj = self.memory.objects()[k].position_m;
                        if (obj[0] - pose.x_m).hypot(obj[1] - pose.y_m) <= self.config.reach_m {
                            self.stats.landmarks_reached += 1;
                            self.next_step();
                            continue;
                        }
                        let goal =
                            if let Some((_, g)) = self.approach_override.filter(|&(o, _)| o == k) {
                                Some(g)
                            } else if self.navigator.sensed_map().is_some() {
                                self.navigator
                                    .approach_point(obj, self.config.approach_radius_m)
                            } else {
                                nearest_navigable_point(
                                    self.space(),
                                    obj,
                                    self.config.approach_radius_m,
                                )
                            }
                            .unwrap_or(obj);
                        self.last_nav_goal = Some(goal);
                        match self.navigator.step(pose, goal, self.collided) {
                            NavDecision::Act(a) if a != Action::Stop => return a,
                            NavDecision::Unreachable => {
                                // The place chosen beside the object is cut off from the
                                // robot: stand at the nearest place near it the robot can
                                // reach; give the object up only when there is none.
                                let alt = self.navigator.reachable_approach_point(
                                    pose.position(),
                                    obj,
                                    self.config.approach_radius_m,
                                );
                                match alt {
                                    Some(g) if (g[0] - goal[0]).hypot(g[1] - goal[1]) > 1e-9 => {
                                        self.approach_override = Some((k, g));
                                    }
                                    _ => {
                                        self.approach_override = None;
                                        self.banned_objects.push(k);
                                    }
                                }
                                continue;
                            }
                            _ => {
                                self.stats.landmarks_reached += 1;
                                self.next_step();
                                continue;
                            }
                        }
                    }
                    match phase {
                        Phase::Scanning { turned_rad, round } => {
                            let total = turned_rad + turned.take().unwrap_or(0.0).abs();
                            if total < 2.0 * PI {
                                self.phase = Phase::Scanning {
                                    turned_rad: total,
                                    round,
                                };
                                return Action::TurnLeft;
                            }
                            if round + 1 >= self.config.max_search_rounds {
                                self.stats.landmarks_given_up += 1;
                                self.next_step();
                                continue;
                            }
                            let goal = self.straight_goal(pose, self.config.search_advance_m);
                            self.phase = Phase::Advancing {
                                goal,
                                round: round + 1,
                            };
                        }
                        Phase::Advancing { goal, round } => {
                            let here = if collided {
                                None
                            } else {
                                self.drive(pose, goal)
                            };
                            match here {
                                Some(a) => return a,
                                None => {
                                    self.phase = Phase::Scanning {
                                        turned_rad: 0.0,
                                        round,
                                    };
                                    turned = None;
                                }
                            }
                        }
                        _ => {
                            self.phase = Phase::Scanning {
                                turned_rad: 0.0,
                                round: 0,
                            };
                            turned = None;
                        }
                    }
                }
                (_, _) => self.phase = Phase::Start,
            }
        }
        Action::TurnLeft
    }
}

impl Agent for PlannerAgent {
    fn observe_truth(&mut self, truth: &nlslam_sim::Truth) {
        self.truth = Some(truth.pose);
    }

    fn act(&mut self, observation: &Observation) -> Action {
        if self.stopped {
            return Action::Stop;
        }
        let pose = self
            .config
            .localization
            .pose(&mut self.dead_reckoning, observation, self.truth);
        self.acted_pose = Some(pose);
        for d in &observation.detections {
            self.memory.add(pose, d);
        }
        self.navigator.observe_at(pose, &observation.scan);
        self.collided = observation.collided;
        let t = observation.odometry.dtheta_rad;
        let turned = if t.is_finite() { t } else { 0.0 };
        self.decide(pose, turned, observation.collided)
    }

    /// The pose the last step acted on: dead reckoning by default (`localization`).
    fn estimated_pose(&self) -> Option<Pose2> {
        self.acted_pose
    }
}
