//! `objectnav`: a VLFM-like sequential object search (the paper's first baseline).
//!
//! The paper runs VLFM once per object extracted from the instruction. Here, per target object
//! in instruction order ([`ordered_targets`]):
//! 1. dead-reckon the pose; remember every detection in the estimated world frame; mark the view
//!    cone seen and write the best similarity between the target phrase and the detections in
//!    view into the value map ([`ExplorationMap`]);
//! 2. if a remembered object matches the target (text similarity ≥ `similarity_threshold`), go
//!    to it; within `reach_m` move on to the next target, or `stop` after the last one;
//! 3. otherwise go to the frontier with the best score `value − distance_cost_per_m · d_geo`,
//!    re-ranked every `replan_every_steps`, with a `switch_margin` bonus for the current one.
//!
//! It starts with a scan in place (VLFM's initial spin) and ignores actions and relations. The
//! value map is target-specific and reset for each target; seen cells and remembered objects
//! persist (a slightly stronger variant than restarting VLFM per object). When
//! no frontier is left the target is skipped (or, for the last one, the agent stops).

use crate::common::{
    AttributeMatch, BaselineError, DeadReckoning, Localization, ObjectMemory, SimilarityMemo,
    TextSimilarity, ViewConfig, match_text, nearest_navigable_point,
};
use crate::explore::{ExplorationMap, FrontierDistances};
use crate::prior::CooccurrencePrior;
use nlslam_language::{InferredGraph, LandmarkSpec, RelationKind};
use nlslam_nav::{NavDecision, Navigator, PlanningGrid};
use nlslam_sim::{Action, Agent, Observation, Pose2};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// Parameters of the [`ObjectNavAgent`] (keys under `objectnav.` in the run config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectNavConfig {
    /// Minimum text similarity between the target phrase and a detection for a match
    /// (similarity units, cosine-like). Default 0.85, chosen by the tuning protocol
    /// (`results/tuning.md`, val_unseen, rerun after the cut-off approach fix); 0.75 before
    /// (0.8 in the paper-era defaults).
    pub similarity_threshold: f64,
    /// Distance to the matched object's estimated position at which a target counts as reached,
    /// metres. Default 0.75, chosen by the tuning protocol every method gets (`tools/tune.sh`,
    /// `results/tuning.md`, val_unseen, rerun after the cut-off approach fix); 1.5 before (1.0 in
    /// the paper-era defaults).
    pub reach_m: f64,
    /// Radius around an object's estimate (or the estimated pose) searched for a navigable cell
    /// to plan to (from), metres. Default 1.5.
    pub approach_radius_m: f64,
    /// Penalty per metre of geodesic distance when ranking frontiers (value units per metre).
    /// Default 0.05.
    pub distance_cost_per_m: f64,
    /// Score bonus of the current frontier when re-ranking (hysteresis, value units). Default 0.1.
    pub switch_margin: f64,
    /// Frontier groups smaller than this are ignored, cells. Default 3.
    pub min_frontier_cells: usize,
    /// Steps between frontier re-rankings. Default 10.
    pub replan_every_steps: usize,
    /// Detections of the same text within this distance are one object, metres. Default 1.0.
    pub merge_radius_m: f64,
    /// Initial scan in place before exploring, degrees (VLFM spins 360°). Default 360.
    pub initial_scan_deg: f64,
    /// Cell size of the exploration map (seen cells, value map, frontiers), metres: the known
    /// navigable grid is coarsened (conservatively) by the nearest integer factor. Default 0.1
    /// (the navigator's planning resolution).
    pub exploration_resolution_m: f64,
    /// Which detected attributes are compared: `named` (default: only those the instruction
    /// names) or `all`.
    pub attribute_match: AttributeMatch,
    /// Pose source: `dead_reckoning` (default) or `true_pose` (oracle localization).
    pub localization: Localization,
    /// Decisions tried within one step before falling back to a turn (guards against loops).
    /// Default 16.
    pub max_decisions_per_step: usize,
    /// Weight of the co-occurrence prior in the value map (unitless, ≥ 0): a detection of
    /// category `c` scores `max(similarity, w · P(target in the same room | c))`, the prior
    /// counted over the train worlds ([`crate::prior`]). VLFM's image–text value carries such a
    /// prior (a bedroom view scores for a bed); 0 scores text similarity alone. Default 1.0
    /// (the probability on the similarity's scale; kept on val_unseen, `results/tuning.md`).
    pub cooccurrence_weight: f64,
}

impl Default for ObjectNavConfig {
    fn default() -> Self {
        ObjectNavConfig {
            similarity_threshold: 0.85,
            reach_m: 0.75,
            approach_radius_m: 1.5,
            distance_cost_per_m: 0.05,
            switch_margin: 0.1,
            min_frontier_cells: 3,
            replan_every_steps: 10,
            merge_radius_m: 1.0,
            initial_scan_deg: 360.0,
            max_decisions_per_step: 16,
            exploration_resolution_m: 0.1,
            attribute_match: AttributeMatch::Named,
            localization: Localization::DeadReckoning,
            cooccurrence_weight: 1.0,
        }
    }
}

impl ObjectNavConfig {
    /// Check every value is in range.
    pub fn validate(&self) -> Result<(), BaselineError> {
        let positive = [
            ("reach_m", self.reach_m),
            ("approach_radius_m", self.approach_radius_m),
            ("merge_radius_m", self.merge_radius_m),
            ("exploration_resolution_m", self.exploration_resolution_m),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(k, format!("must be positive, got {v}")));
            }
        }
        let non_negative = [
            ("distance_cost_per_m", self.distance_cost_per_m),
            ("switch_margin", self.switch_margin),
            ("initial_scan_deg", self.initial_scan_deg),
            ("cooccurrence_weight", self.cooccurrence_weight),
        ];
        for (k, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(k, format!("must be ≥ 0, got {v}")));
            }
        }
        if !self.similarity_threshold.is_finite() {
            return Err(bad("similarity_threshold", "must be finite".into()));
        }
        if self.replan_every_steps == 0 || self.max_decisions_per_step == 0 {
            return Err(bad(
                "replan_every_steps",
                "replan_every_steps and max_decisions_per_step must be ≥ 1".into(),
            ));
        }
        Ok(())
    }
}

fn bad(key: &str, reason: String) -> BaselineError {
    BaselineError::BadConfig {
        key: format!("objectnav.{key}"),
        reason,
    }
}

/// The target landmarks in instruction order: landmarks sorted by the first waypoint they are
/// related to (unrelated ones after), and on the final waypoint the `at` landmark last, so the
/// search ends at the object the robot must stop at. Ties keep the landmark list order.
pub fn ordered_targets(graph: &InferredGraph) -> Vec<LandmarkSpec> {
    let last_wp = graph.waypoints.len().saturating_sub(1);
    let mut keyed: Vec<((usize, bool), usize, LandmarkSpec)> = graph
        .landmarks
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let first = graph
                .relations
                .iter()
                .filter(|r| r.landmark == l.id || r.other.as_deref() == Some(l.id.as_str()))
                .filter_map(|r| {
                    let w = graph.waypoints.iter().position(|w| *w == r.waypoint)?;
                    Some((w, w == last_wp && r.relation == RelationKind::At))
                })
                .min_by_key(|&(w, at)| (w, !at));
            (first.unwrap_or((usize::MAX, false)), k, l.clone())
        })
        .collect();
    keyed.sort_by_key(|k| (k.0, k.1));
    keyed.into_iter().map(|(_, _, p)| p).collect()
}

/// Why the agent stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectNavStop {
    /// It reached the last target object.
    ReachedLastTarget,
    /// It ran out of frontiers without finding the last target.
    LastTargetNotFound,
}

/// Counters of the agent's exploration work (deterministic, for profiles and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObjectNavStats {
    /// Frontier rankings (frontier search, geodesic distances, scores).
    pub rankings: usize,
    /// Geodesic distance fields computed for them (a ranking from the same cell over the same
    /// free space reuses the last one).
    pub distance_fields: usize,
}

/// Wall-clock time of the agent's stages, nanoseconds summed over the episode (not
/// deterministic; [`Agent::stage_times_ns`]).
#[derive(Debug, Clone, Copy, Default)]
struct StageClock {
    /// Scan integration into the navigator's sensed map.
    mapping_ns: u64,
    /// The exploration map's view update (seen cells, value map).
    value_map_ns: u64,
    /// The frontier rankings (frontier search, geodesic distances, scores).
    frontiers_ns: u64,
    /// The navigator's decisions and approach points.
    navigation_ns: u64,
    /// All of `act`.
    total_ns: u64,
}

fn ns_since(t: Instant) -> u64 {
    t.elapsed().as_nanos().min(u128::from(u64::MAX)) as u64
}

/// The VLFM-like baseline agent for one episode.
pub struct ObjectNavAgent {
    /// The true pose behind the current observation, when the method declared privileges
    /// (`localization = true_pose`); `None` otherwise.
    truth: Option<Pose2>,
    config: ObjectNavConfig,
    targets: Vec<LandmarkSpec>,
    phrases: Vec<String>,
    current: usize,
    skipped: usize,
    dead_reckoning: DeadReckoning,
    /// The pose the last step acted on (per `localization`), for [`Agent::estimated_pose`].
    acted_pose: Option<Pose2>,
    memory: ObjectMemory,
    banned_objects: Vec<usize>,
    map: ExplorationMap,
    /// The known grid (coarsened to `exploration_resolution_m`) the map is built over when the
    /// navigator plans on the known map; `None` on the sensed map, whose planning grid the map is
    /// built over (passed by reference on each call, never held, so the navigator's map updates
    /// do not copy it).
    known_space: Option<Arc<PlanningGrid>>,
    distances: FrontierDistances,
    stats: ObjectNavStats,
    clock: StageClock,
    navigator: Navigator,
    view: ViewConfig,
    collided: bool,
    similarity: SimilarityMemo,
    /// The train worlds' co-occurrence prior, and per text (a target's category, a detected
    /// label) the prior's category it stands for (`None`: the prior does not know it).
    prior: &'static CooccurrencePrior,
    prior_categories: std::collections::BTreeMap<String, Option<String>>,
    frontier_goal: Option<[f64; 2]>,
    visited_frontiers: Vec<[f64; 2]>,
    /// Where to stand for remembered object `.0` when its nearest approach point proved cut off
    /// from the robot (see [`Navigator::reachable_approach_point`]).
    approach_override: Option<(usize, [f64; 2])>,
    steps_since_rank: usize,
    scanned_rad: f64,
    scanning: bool,
    stop: Option<ObjectNavStop>,
}

impl ObjectNavAgent {
    /// An agent for `episode`, searching for the landmarks of `graph` (the parsed instruction),
    /// over the known navigable `grid`, seeing through `view`, moving with `navigator` (fed the
    /// dead-reckoned pose) and matching text with `similarity`.
    #[expect(
        clippy::too_many_arguments,
        reason = "each is one of the agent's independent inputs; a struct of them would only rename them"
    )]
    pub fn new(
        config: ObjectNavConfig,
        episode_id: &str,
        start: Pose2,
        graph: &InferredGraph,
        grid: Arc<PlanningGrid>,
        navigator: Navigator,
        view: ViewConfig,
        similarity: Arc<dyn TextSimilarity>,
    ) -> Result<Self, BaselineError> {
        config.validate()?;
        let targets = ordered_targets(graph);
        if targets.is_empty() {
            return Err(BaselineError::NoLandmarks {
                episode: episode_id.to_string(),
            });
        }
        if !start.is_finite() || grid.cell_of(start.position()).is_none() {
            return Err(BaselineError::BadStart {
                episode: episode_id.to_string(),
                pose: start.to_array(),
            });
        }
        let phrases = targets.iter().map(|t| t.similarity_phrase()).collect();
        // On the sensed map the exploration map lives on the navigator's planning grid: the
        // known grid gives only the start check above.
        let known_space = if navigator.sensed_map().is_some() {
            None
        } else {
            let factor = (config.exploration_resolution_m / grid.resolution_m())
                .round()
                .max(1.0) as usize;
            Some(if factor > 1 {
                Arc::new(grid.coarsen(factor))
            } else {
                grid
            })
        };
        let map = ExplorationMap::new(exploration_space(known_space.as_deref(), &navigator));
        Ok(ObjectNavAgent {
            truth: None,
            phrases,
            memory: ObjectMemory::new(config.merge_radius_m),
            scanning: config.initial_scan_deg > 0.0,
            config,
            targets,
            current: 0,
            skipped: 0,
            dead_reckoning: DeadReckoning::new(start),
            acted_pose: None,
            banned_objects: Vec::new(),
            map,
            known_space,
            distances: FrontierDistances::new(),
            stats: ObjectNavStats::default(),
            clock: StageClock::default(),
            navigator,
            view,
            collided: false,
            similarity: SimilarityMemo::new(similarity),
            prior: CooccurrencePrior::train(),
            prior_categories: std::collections::BTreeMap::new(),
            frontier_goal: None,
            visited_frontiers: Vec::new(),
            approach_override: None,
            steps_since_rank: 0,
            scanned_rad: 0.0,
            stop: None,
        })
    }

    /// Target phrases (attributes then category), in search order.
    pub fn targets(&self) -> &[String] {
        &self.phrases
    }
    /// Index of the target being searched for.
    pub fn current_target(&self) -> usize {
        self.current
    }
    /// Targets given up on (no frontier left before they were found).
    pub fn skipped_targets(&self) -> usize {
        self.skipped
    }
    /// The dead-reckoned pose `[x_m, y_m, theta_rad]`.
    pub fn estimated_pose(&self) -> Pose2 {
        self.dead_reckoning.pose()
    }
    /// Why the agent stopped, once it has.
    pub fn stop_reason(&self) -> Option<ObjectNavStop> {
        self.stop
    }
    /// The exploration map built so far.
    pub fn map(&self) -> &ExplorationMap {
        &self.map
    }
    /// The free space the exploration map is built over: the navigator's sensed planning grid,
    /// or the known grid coarsened to `exploration_resolution_m`.
    pub fn exploration_grid(&self) -> &PlanningGrid {
        exploration_space(self.known_space.as_deref(), &self.navigator)
    }
    /// Counters of the exploration work so far.
    pub fn stats(&self) -> ObjectNavStats {
        ObjectNavStats {
            distance_fields: self.distances.fields_computed(),
            ..self.stats
        }
    }
    /// The objects detected so far.
    pub fn memory(&self) -> &ObjectMemory {
        &self.memory
    }

    fn matched_target(&mut self, pose: Pose2) -> Option<usize> {
        let phrase = &self.phrases[self.current];
        let named = &self.targets[self.current].attributes;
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
            let d = dist(o.position_m, pose.position());
            if best.is_none_or(|(_, bs, bd)| s > bs || (s == bs && d < bd)) {
                best = Some((k, s, d));
            }
        }
        best.map(|(k, _, _)| k)
    }

    /// Advance to the next target; `Some(Stop)` after the last one.
    fn advance(&mut self, reason: ObjectNavStop) -> Option<Action> {
        self.frontier_goal = None;
        self.visited_frontiers.clear();
        self.approach_override = None;
        if self.current + 1 >= self.targets.len() {
            self.stop = Some(reason);
            return Some(Action::Stop);
        }
        self.current += 1;
        self.map.reset_values();
        None
    }

    fn rank_frontiers(&mut self, pose: Pose2) -> Option<[f64; 2]> {
        let t = Instant::now();
        let goal = self.rank_frontiers_untimed(pose);
        self.clock.frontiers_ns += ns_since(t);
        goal
    }

    fn rank_frontiers_untimed(&mut self, pose: Pose2) -> Option<[f64; 2]> {
        self.stats.rankings += 1;
        if let Some(m) = self.navigator.sensed_map() {
            // Real frontiers: free sensed cells next to cells the robot has no evidence about.
            self.map.seen_from(m);
        }
        let space = exploration_space(self.known_space.as_deref(), &self.navigator);
        let res = space.resolution_m();
        let near = |a: [f64; 2], b: [f64; 2]| dist(a, b) <= 2.0 * res;
        let frontiers: Vec<_> = self
            .map
            .frontiers(space, self.config.min_frontier_cells)
            .into_iter()
            .filter(|f| !self.visited_frontiers.iter().any(|&v| near(v, f.goal_m)))
            .collect();
        let cells: Vec<_> = frontiers.iter().map(|f| f.cell).collect();
        // A frontier's score at distance 0: its value, plus the margin that keeps the current
        // goal (so the robot does not switch for a marginally better one).
        let upper: Vec<f64> = frontiers
            .iter()
            .map(|f| {
                let keep = self.frontier_goal.is_some_and(|g| near(g, f.goal_m));
                f.value + if keep { self.config.switch_margin } else { 0.0 }
            })
            .collect();
        let cost = self.config.distance_cost_per_m;
        let d = self.distances.for_ranking(
            space,
            pose.position(),
            self.config.approach_radius_m,
            &cells,
            &upper,
            cost,
        );
        let mut best: Option<(f64, [f64; 2])> = None;
        for ((f, d), u) in frontiers.iter().zip(d).zip(&upper) {
            let Some(d) = d else { continue };
            let score = u - cost.max(0.0) * d;
            if best.is_none_or(|(bs, _)| score > bs) {
                best = Some((score, f.goal_m));
            }
        }
        best.map(|(_, g)| g)
    }

    /// [`Navigator::step`], timed as navigation.
    fn navigate(&mut self, pose: Pose2, goal: [f64; 2]) -> NavDecision {
        let t = Instant::now();
        let d = self.navigator.step(pose, goal, self.collided);
        self.clock.navigation_ns += ns_since(t);
        d
    }

    fn decide(&mut self, pose: Pose2) -> Action {
        for _ in 0..self.config.max_decisions_per_step {
            let here = pose.position();
            if let Some(k) = self.matched_target(pose) {
                self.scanning = false;
                let obj = self.memory.objects()[k].position_m;
                if dist(obj, here) <= self.config.reach_m {
                    match self.advance(ObjectNavStop::ReachedLastTarget) {
                        Some(a) => return a,
                        None => continue,
                    }
                }
                let t = Instant::now();
                let goal = match (self.approach_override, self.known_space.as_deref()) {
                    (Some((o, g)), _) if o == k => Some(g),
                    (_, None) => self
                        .navigator
                        .approach_point(obj, self.config.approach_radius_m),
                    (_, Some(space)) => {
                        nearest_navigable_point(space, obj, self.config.approach_radius_m)
                    }
                }
                .unwrap_or(obj);
                self.clock.navigation_ns += ns_since(t);
                match self.navigate(pose, goal) {
                    NavDecision::Act(a) if a != Action::Stop => return a,
                    NavDecision::Act(_) | NavDecision::Arrived => {
                        match self.advance(ObjectNavStop::ReachedLastTarget) {
                            Some(a) => return a,
                            None => continue,
                        }
                    }
                    NavDecision::Unreachable => {
                        // The place chosen beside the object is cut off from the robot (an
                        // unseen pocket behind it, say): stand at the nearest place near it
                        // the robot can reach; give the object up only when there is none.
                        let t = Instant::now();
                        let alt = self.navigator.reachable_approach_point(
                            here,
                            obj,
                            self.config.approach_radius_m,
                        );
                        self.clock.navigation_ns += ns_since(t);
                        match alt {
                            Some(g) if dist(g, goal) > 1e-9 => {
                                self.approach_override = Some((k, g));
                            }
                            _ => {
                                self.approach_override = None;
                                self.banned_objects.push(k);
                            }
                        }
                        continue;
                    }
                }
            }
            if self.scanning {
                if self.scanned_rad < self.config.initial_scan_deg.to_radians() {
                    return Action::TurnLeft;
                }
                self.scanning = false;
            }
            if self.frontier_goal.is_none()
                || self.steps_since_rank >= self.config.replan_every_steps
            {
                self.steps_since_rank = 0;
                self.frontier_goal = self.rank_frontiers(pose);
            }
            let Some(goal) = self.frontier_goal else {
                self.skipped += 1;
                match self.advance(ObjectNavStop::LastTargetNotFound) {
                    Some(a) => return a,
                    None => continue,
                }
            };
            match self.navigate(pose, goal) {
                NavDecision::Act(a) if a != Action::Stop => return a,
                _ => {
                    // Reached (or cannot reach) this frontier: never pick it again for this target.
                    self.visited_frontiers.push(goal);
                    self.frontier_goal = None;
                }
            }
        }
        // Nothing decided within the budget: look around.
        Action::TurnLeft
    }
}

/// The free space the exploration map is built over: the known grid when there is one, else the
/// navigator's (sensed) planning grid.
fn exploration_space<'a>(
    known: Option<&'a PlanningGrid>,
    navigator: &'a Navigator,
) -> &'a PlanningGrid {
    known.unwrap_or_else(|| navigator.grid())
}

/// The prior's category for a text: itself when the prior counted it, else the prior's category
/// most similar to it at or above `threshold` (ties: first in order), else none. Memoised per
/// text in `memo`.
fn prior_category(
    prior: &CooccurrencePrior,
    memo: &mut std::collections::BTreeMap<String, Option<String>>,
    similarity: &mut SimilarityMemo,
    threshold: f64,
    text: &str,
) -> Option<String> {
    if let Some(c) = memo.get(text) {
        return c.clone();
    }
    let c = if prior.knows(text) {
        Some(text.to_string())
    } else {
        let mut best: Option<(f64, &str)> = None;
        for c in prior.categories() {
            let s = similarity.get(text, c);
            if s >= threshold && best.is_none_or(|(b, _)| s > b) {
                best = Some((s, c));
            }
        }
        best.map(|(_, c)| c.to_string())
    };
    memo.insert(text.to_string(), c.clone());
    c
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl Agent for ObjectNavAgent {
    fn observe_truth(&mut self, truth: &nlslam_sim::Truth) {
        self.truth = Some(truth.pose);
    }

    fn act(&mut self, observation: &Observation) -> Action {
        let t0 = Instant::now();
        let action = self.act_untimed(observation);
        self.clock.total_ns += ns_since(t0);
        action
    }

    fn estimated_pose(&self) -> Option<Pose2> {
        self.acted_pose
    }

    fn stage_times_ns(&self) -> Vec<(&'static str, u64)> {
        let c = self.clock;
        let parts = [
            ("mapping", c.mapping_ns),
            ("value_map", c.value_map_ns),
            ("frontiers", c.frontiers_ns),
            ("navigation", c.navigation_ns),
        ];
        let counted: u64 = parts.iter().map(|p| p.1).sum();
        let mut v = parts.to_vec();
        v.push(("other", c.total_ns.saturating_sub(counted)));
        v
    }
}

impl ObjectNavAgent {
    fn act_untimed(&mut self, observation: &Observation) -> Action {
        if self.stop.is_some() {
            return Action::Stop;
        }
        let pose = self
            .config
            .localization
            .pose(&mut self.dead_reckoning, observation, self.truth);
        self.acted_pose = Some(pose);
        if self.scanning && observation.odometry.dtheta_rad.is_finite() {
            self.scanned_rad += observation.odometry.dtheta_rad.abs();
        }
        self.steps_since_rank += 1;
        let phrase = &self.phrases[self.current];
        let named = &self.targets[self.current].attributes;
        let mode = self.config.attribute_match;
        let mut score: f64 = 0.0;
        let w = self.config.cooccurrence_weight;
        let threshold = self.config.similarity_threshold;
        let target = if w > 0.0 {
            prior_category(
                self.prior,
                &mut self.prior_categories,
                &mut self.similarity,
                threshold,
                &self.targets[self.current].category,
            )
        } else {
            None
        };
        for d in &observation.detections {
            self.memory.add(pose, d);
            let text = match_text(mode, named, &d.label, &d.attributes);
            let s = self.similarity.get(phrase, &text);
            if s.is_finite() {
                score = score.max(s.clamp(0.0, 1.0));
            }
            if let Some(t) = &target {
                let c = prior_category(
                    self.prior,
                    &mut self.prior_categories,
                    &mut self.similarity,
                    threshold,
                    &d.label,
                );
                if let Some(c) = c {
                    let p = self.prior.same_room(t, &c).unwrap_or(0.0);
                    score = score.max((w * p).clamp(0.0, 1.0));
                }
            }
        }
        self.collided = observation.collided;
        let t = Instant::now();
        self.navigator.observe_at(pose, &observation.scan);
        self.clock.mapping_ns += ns_since(t);
        // On the sensed map exploration runs over what the robot has mapped, not the world.
        let t = Instant::now();
        let space = exploration_space(self.known_space.as_deref(), &self.navigator);
        self.map.observe(space, pose, &self.view, score);
        self.clock.value_map_ns += ns_since(t);
        self.decide(pose)
    }
}
