//! The instruction generator (our OC-VLN): from a world, a start pose and a goal object to an
//! [`Episode`] with an object-centric English instruction and its gold graph.
//!
//! Pipeline for one episode, all draws from `Stream::new(seed, id, Purpose::EpisodeGen)`:
//! 1. **Start**: a navigable point drawn uniformly in the world's bounds; heading aligned with the
//!    route (± noise) with probability `start_aligned_prob`, uniform otherwise (then the
//!    instruction starts by turning).
//! 2. **Goal**: a goal object drawn among those whose goal point is reachable at a geodesic
//!    distance in `[min_path_m, max_path_m]` and that can be named (see
//!    [`crate::reference::refer`]). The goal point is *the navigable point reachable from the
//!    start closest to the object's centre*, searched on rings of radius 0, `goal_ring_step_m`, ...
//!    up to half the object's diagonal plus `goal_standoff_max_m`, in `goal_ring_directions`
//!    directions; among the points of the first ring that has any, the one with the smallest
//!    geodesic distance from the start. The object must be in line of sight from it.
//! 3. **Route**: the geodesic path (world crate), string-pulled into a polyline whose shortcuts
//!    stay navigable, resampled at `spacing_m` into `reference_path`.
//! 4. **Manoeuvres**: turns and door crossings ([`crate::manoeuvre::segment`]).
//! 5. **Landmarks** per step, from the objects in line of sight within a few metres, preferring
//!    distinctive ones and the nearest; then **rendering** ([`crate::render`]).

use crate::episode::Episode;
use crate::manoeuvre::{EventKind, SegmentConfig, segment};
use crate::nav::{DistanceToSource, NavWorld};
use crate::reference::{Reference, ReferenceConfig, refer};
use crate::render::{Clause, Companion, Forward, Step, render_with};
use crate::route::{
    ActionSpace, Point, dist, heading_at, point_at, polyline_length, resample, string_pull,
};
use nlslam_geometry::{Pose2, wrap_angle};
use nlslam_language::{ActionKind, RelationKind};
use nlslam_seed::{Purpose, Rng, Stream};
use nlslam_world::Vocabulary;
use nlslam_world::WorldObject;
use rand::RngExt;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::f64::consts::PI;

/// Parameters of the instruction generator. Distances in metres, angles in degrees,
/// probabilities in `[0, 1]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeGeneratorConfig {
    /// Shortest accepted geodesic route, metres (default 5.0).
    pub min_path_m: f64,
    /// Longest accepted geodesic route, metres (default 12.0; the paper's OC-VLN averages 7.3 m).
    pub max_path_m: f64,
    /// Spacing of `reference_path`, metres (default 0.25, one VLN-CE forward step).
    pub spacing_m: f64,
    /// Start poses tried per episode before giving up (default 200).
    pub max_attempts: u32,
    /// Random draws tried per start point to find a navigable one (default 2000).
    pub max_start_draws: u32,
    /// Ring spacing of the goal-point search, metres (default 0.05).
    pub goal_ring_step_m: f64,
    /// Directions per ring of the goal-point search (default 32).
    pub goal_ring_directions: u32,
    /// How far beyond half the object's diagonal the goal point may be, metres (default 1.0).
    pub goal_standoff_max_m: f64,
    /// Probability that the start heading is aligned with the route (default 0.6).
    pub start_aligned_prob: f64,
    /// Half-width of the uniform noise on an aligned start heading, degrees (default 20).
    pub start_aligned_noise_deg: f64,
    /// Most landmarks named in one instruction, goal and doors included (default 8).
    pub max_landmarks: usize,
    /// Probability of naming a landmark at a step that has a candidate (default 0.9).
    pub landmark_prob: f64,
    /// Candidates for "to the X" / "turn at the X": within this distance of the waypoint, metres
    /// (default 2.5).
    pub at_range_m: f64,
    /// A waypoint is `at` a landmark when within this distance of its footprint edge, `near`
    /// beyond, metres (default 0.8).
    pub at_relation_max_m: f64,
    /// Candidates for "until you see the X": within this distance ahead, metres (default 4.0).
    pub until_range_m: f64,
    /// ... and within this bearing of the heading, degrees (default 25).
    pub until_cone_deg: f64,
    /// Candidates passed along a run: at most this far from the route, metres (default 1.8).
    pub pass_range_m: f64,
    /// Runs at least this long may get an intermediate "past the X" / "with the X on your left"
    /// waypoint, metres (default 1.25).
    pub split_min_m: f64,
    /// Probability of adding such an intermediate waypoint when a candidate exists (default 0.9).
    pub intermediate_prob: f64,
    /// Runs shorter than this before a turn get no forward clause, metres (default 0.75).
    pub min_run_m: f64,
    /// Probability that a landmark at a turn is named in the turn clause ("turn left at the X")
    /// rather than in the run before it ("walk to the X, turn left") (default 0.4).
    pub turn_at_prob: f64,
    /// Probability of also naming a second landmark in the turn clause when the run before the
    /// turn already named one ("walk to the sofa and turn left at the lamp") (default 0.5).
    pub turn_second_prob: f64,
    /// Probability that a stop clause uses `near` ("stop next to the X") (default 0.2).
    pub stop_near_prob: f64,
    /// Slack of the route-length check of [`crate::validate_in_world`] applied to every
    /// generated episode, metres (default 0.3, for grid discretisation).
    pub validation_slack_m: f64,
    /// Whether every generated episode's reference path must also keep the robot disc free by
    /// the simulator's exact geometry ([`crate::NavWorld::disc_free`], swept every
    /// [`crate::io::DISC_SWEEP_STEP_M`]); the start is always checked that way (default true).
    /// `false` only reproduces `instructions/oc2d.jsonl` (the train split), made before the check
    /// existed: 91 of its 1,400 reference paths graze a wall or object by up to 3 cm.
    pub exact_path_check: bool,
    /// Share of episodes whose goal object has another instance of its category in line of
    /// sight within `goal_confuser_range_m` of the goal point (a goal-level confuser): each
    /// episode draws whether it wants one and draws its goal among the objects that match, when
    /// any does. `None` (default): goals drawn uniformly, no preference (the train split).
    pub goal_confuser_share: Option<f64>,
    /// Range of the goal-confuser test, metres (default 4.0).
    pub goal_confuser_range_m: f64,
    /// Whether a landmark named at a waypoint ("walk to the X", "turn left at the X") or beside
    /// a run must be in line of sight from where it is named (default true). `false` also
    /// admits landmarks behind walls or furniture (still within range), as a person who knows
    /// the house would name them.
    pub landmarks_in_sight: bool,
    /// Probability that the run before a turn is first tried as "go forward until you see the
    /// X" (a landmark ahead, relation `in_front_of`) rather than "walk to the X" (default 0.3).
    pub until_prob: f64,
    /// Probability that an intermediate landmark beside a run is named by "walk past the X"
    /// (relation `past`) rather than "with the X on your left" (`left_of` / `right_of`)
    /// (default 0.5).
    pub past_prob: f64,
    /// Most landmarks one "past" clause names: "walk past the sofa, the lamp and the plant",
    /// each `past` of the clause's waypoint, which then lies 0.5 m after the last of them
    /// (default 1: one landmark per clause, the train split).
    pub past_group_max: usize,
    /// The landmarks of one "past" clause are passed (closest approach) within this arc length
    /// of the first, metres (default 1.5).
    pub past_group_span_m: f64,
    /// Probability that a clause naming a landmark at its waypoint ("walk to the X", "turn left
    /// at the X", "go through the X", "stop at the X") also names a companion landmark in line
    /// of sight within `companion_range_m` of the waypoint: "stop at the table by the lamp"
    /// (relation `near`) (default 0).
    pub companion_prob: f64,
    /// Probability that such a clause names two landmarks flanking its waypoint instead, one
    /// on its left and one on its right (bearing 30°–150°), within `companion_range_m`: "go
    /// through the door between the lamp and the shelf" (relation `between`; tried before
    /// `companion_prob`) (default 0).
    pub between_prob: f64,
    /// Range of companion and "between" landmarks from the waypoint (footprint edge), metres
    /// (default 1.5).
    pub companion_range_m: f64,
    /// Probability that a clause is rendered with its shortest templates ("pass the X", "go to
    /// the X", "turn left", "stop at the X"); when positive, clauses are also joined mostly
    /// without a word (", " or ". "; 5 % ", then ", no " and ") (default 0).
    pub terse_prob: f64,
    /// Paraphrase mode: probability of each rewording of [`crate::paraphrase`] (everyday nouns,
    /// synonyms from `data/paraphrase_lexicon.toml`, fronted turns, dropped articles, casual
    /// casing), from a lexicon the parser never reads (default 0: off, the templates as they are).
    pub paraphrase_prob: f64,
    /// Naming of landmarks: ambiguity and look-alike shares.
    pub reference: ReferenceConfig,
    /// Segmentation of routes into manoeuvres.
    pub segment: SegmentConfig,
    /// Action space for the VLN-CE action count.
    pub actions: ActionSpace,
}

impl Default for EpisodeGeneratorConfig {
    fn default() -> Self {
        EpisodeGeneratorConfig {
            min_path_m: 5.0,
            max_path_m: 12.0,
            spacing_m: 0.25,
            max_attempts: 200,
            max_start_draws: 2000,
            goal_ring_step_m: 0.05,
            goal_ring_directions: 32,
            goal_standoff_max_m: 1.0,
            start_aligned_prob: 0.6,
            start_aligned_noise_deg: 20.0,
            max_landmarks: 8,
            landmark_prob: 0.9,
            at_range_m: 2.5,
            at_relation_max_m: 0.8,
            until_range_m: 4.0,
            until_cone_deg: 25.0,
            pass_range_m: 1.8,
            split_min_m: 1.25,
            intermediate_prob: 0.9,
            min_run_m: 0.75,
            turn_at_prob: 0.4,
            turn_second_prob: 0.5,
            stop_near_prob: 0.2,
            validation_slack_m: 0.3,
            exact_path_check: true,
            goal_confuser_share: None,
            goal_confuser_range_m: 4.0,
            landmarks_in_sight: true,
            until_prob: 0.3,
            past_prob: 0.5,
            past_group_max: 1,
            past_group_span_m: 1.5,
            companion_prob: 0.0,
            between_prob: 0.0,
            companion_range_m: 1.5,
            terse_prob: 0.0,
            paraphrase_prob: 0.0,
            reference: ReferenceConfig::default(),
            segment: SegmentConfig::default(),
            actions: ActionSpace::default(),
        }
    }
}

/// Why an episode could not be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EpisodeGenerateError {
    /// The config is unusable.
    #[error("generator config: {field}: {problem}")]
    Config {
        /// The offending field.
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// No start/goal pair satisfied the constraints within `max_attempts`.
    #[error(
        "world {world}: episode {id}: no route of {min_m}..{max_m} m to a nameable goal after {attempts} attempts"
    )]
    NoRoute {
        /// World name.
        world: String,
        /// Episode id.
        id: String,
        /// Route length range, metres.
        min_m: f64,
        /// Route length range, metres.
        max_m: f64,
        /// Attempts made.
        attempts: u32,
    },
    /// No world was given.
    #[error("no worlds to generate episodes in")]
    NoWorlds,
}

impl EpisodeGeneratorConfig {
    /// Check ranges (positive distances, probabilities in `[0, 1]`, ordered length range).
    pub fn validate(&self) -> Result<(), EpisodeGenerateError> {
        let bad = |field: &str, problem: String| {
            Err(EpisodeGenerateError::Config {
                field: field.into(),
                problem,
            })
        };
        for (f, v) in [
            ("min_path_m", self.min_path_m),
            ("spacing_m", self.spacing_m),
            ("goal_ring_step_m", self.goal_ring_step_m),
            ("at_range_m", self.at_range_m),
            ("until_range_m", self.until_range_m),
            ("pass_range_m", self.pass_range_m),
            ("goal_confuser_range_m", self.goal_confuser_range_m),
            ("past_group_span_m", self.past_group_span_m),
            ("companion_range_m", self.companion_range_m),
            ("actions.forward_m", self.actions.forward_m),
            ("actions.turn_deg", self.actions.turn_deg),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(f, format!("must be a positive number, got {v}"));
            }
        }
        if !(self.max_path_m.is_finite() && self.max_path_m >= self.min_path_m) {
            return bad(
                "max_path_m",
                format!("must be ≥ min_path_m, got {}", self.max_path_m),
            );
        }
        for (f, p) in [
            ("start_aligned_prob", self.start_aligned_prob),
            ("landmark_prob", self.landmark_prob),
            ("intermediate_prob", self.intermediate_prob),
            ("turn_at_prob", self.turn_at_prob),
            ("turn_second_prob", self.turn_second_prob),
            ("stop_near_prob", self.stop_near_prob),
            ("until_prob", self.until_prob),
            ("past_prob", self.past_prob),
            ("companion_prob", self.companion_prob),
            ("between_prob", self.between_prob),
            ("terse_prob", self.terse_prob),
            ("paraphrase_prob", self.paraphrase_prob),
            (
                "goal_confuser_share",
                self.goal_confuser_share.unwrap_or(0.0),
            ),
            ("reference.ambiguous_share", self.reference.ambiguous_share),
            ("reference.lookalike_keep", self.reference.lookalike_keep),
            ("reference.attribute_prob", self.reference.attribute_prob),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return bad(f, format!("must be a probability in [0, 1], got {p}"));
            }
        }
        if self.past_group_max == 0 {
            return bad("past_group_max", "must be at least 1".into());
        }
        if self.max_landmarks == 0 {
            return bad("max_landmarks", "must be at least 1 (the goal)".into());
        }
        if self.goal_ring_directions == 0 || self.max_attempts == 0 {
            return bad(
                "goal_ring_directions/max_attempts",
                "must be positive".into(),
            );
        }
        Ok(())
    }
}

/// Bearing of `p` from pose (`at`, `h`), radians in `(-π, π]` (positive = on the left).
fn bearing(at: Point, h: f64, p: Point) -> f64 {
    wrap_angle((p[1] - at[1]).atan2(p[0] - at[0]) - h)
}

/// Distance from `p` to the footprint edge of `o` (approximated by a disc of the smaller half
/// extent), metres, at least 0.
fn edge_distance(o: &WorldObject, p: Point) -> f64 {
    (dist(o.position, p) - 0.5 * o.size_m[0].min(o.size_m[1])).max(0.0)
}

/// The goal point of object `o` from a field rooted at the start: see the module docs.
fn goal_point(
    world: &dyn NavWorld,
    field: &dyn DistanceToSource,
    o: &WorldObject,
    cfg: &EpisodeGeneratorConfig,
) -> Option<(Point, f64)> {
    let r_max = 0.5 * o.size_m[0].hypot(o.size_m[1]) + cfg.goal_standoff_max_m;
    let n_rings = (r_max / cfg.goal_ring_step_m).ceil() as usize;
    for ring in 0..=n_rings {
        let r = ring as f64 * cfg.goal_ring_step_m;
        let dirs = if ring == 0 {
            1
        } else {
            cfg.goal_ring_directions
        };
        let mut best: Option<(Point, f64)> = None;
        for k in 0..dirs {
            let a = 2.0 * PI * k as f64 / dirs as f64;
            let p = [o.position[0] + r * a.cos(), o.position[1] + r * a.sin()];
            if !world.is_navigable(p) {
                continue;
            }
            if let Some(d) = field.distance_m(p)
                && best.is_none_or(|(_, bd)| d < bd)
            {
                best = Some((p, d));
            }
        }
        if let Some((p, d)) = best {
            return world.visible(p, o.id).then_some((p, d));
        }
    }
    None
}

/// Whether an object can be a landmark at all (doors only in door clauses).
fn is_landmark_candidate(o: &WorldObject) -> bool {
    o.category != "door"
}

struct Planner<'a> {
    world: &'a dyn NavWorld,
    objects: &'a [WorldObject],
    vocab: &'a Vocabulary,
    cfg: &'a EpisodeGeneratorConfig,
    route: &'a [Point],
    used: BTreeSet<u32>,
    /// Phrases already used in this instruction: two objects are never named alike.
    phrases: BTreeSet<String>,
    budget: usize,
}

impl<'a> Planner<'a> {
    /// Name one of `cands` (already sorted by preference), skipping those `refer` declines.
    fn name_first(&mut self, cands: &[&WorldObject], rng: &mut Rng) -> Option<Reference> {
        if self.budget == 0 || rng.random::<f64>() >= self.cfg.landmark_prob {
            return None;
        }
        for o in cands {
            if let Some(r) = refer(o, self.objects, self.vocab, &self.cfg.reference, false, rng)
                && !self.phrases.contains(&r.phrase)
            {
                self.used.insert(o.id);
                self.phrases.insert(r.phrase.clone());
                self.budget -= 1;
                return Some(r);
            }
        }
        None
    }

    fn free_candidates(&self) -> impl Iterator<Item = &'a WorldObject> + '_ {
        let objects: &'a [WorldObject] = self.objects;
        objects
            .iter()
            .filter(|o| is_landmark_candidate(o) && !self.used.contains(&o.id))
    }

    /// Landmarks near a waypoint at `p`, nearest first (unique objects before multi-instance
    /// ones at equal rank).
    fn near(&self, p: Point, range_m: f64) -> Vec<&'a WorldObject> {
        let mut v: Vec<(&'a WorldObject, f64)> = self
            .free_candidates()
            .map(|o| (o, edge_distance(o, p)))
            .filter(|&(o, d)| d <= range_m && self.sighted(p, o.id))
            .collect();
        v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.id.cmp(&b.0.id)));
        v.into_iter().map(|(o, _)| o).collect()
    }

    /// Landmarks ahead of pose (`p`, `h`) within the "until you see" cone.
    fn ahead(&self, p: Point, h: f64) -> Vec<&'a WorldObject> {
        let cone = self.cfg.until_cone_deg.to_radians();
        let mut v: Vec<(&'a WorldObject, f64)> = self
            .free_candidates()
            .map(|o| (o, dist(o.position, p)))
            .filter(|&(o, d)| {
                d <= self.cfg.until_range_m
                    && d > 1.0
                    && bearing(p, h, o.position).abs() <= cone
                    && self.world.visible(p, o.id)
            })
            .collect();
        v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.id.cmp(&b.0.id)));
        v.into_iter().map(|(o, _)| o).collect()
    }

    /// Landmarks passed beside the route between arc lengths `s0` and `s1`: (object, arc length
    /// of closest approach), closest first.
    fn beside(&self, s0: f64, s1: f64) -> Vec<(&'a WorldObject, f64)> {
        let n = ((s1 - s0) / 0.25).ceil().max(1.0) as usize;
        let samples: Vec<(f64, Point)> = (0..=n)
            .map(|k| {
                let s = s0 + (s1 - s0) * k as f64 / n as f64;
                (s, point_at(self.route, s))
            })
            .collect();
        let mut v: Vec<(&'a WorldObject, f64, f64)> = Vec::new();
        for o in self.free_candidates() {
            let Some(&(s, p)) = samples
                .iter()
                .min_by(|a, b| dist(a.1, o.position).total_cmp(&dist(b.1, o.position)))
            else {
                continue;
            };
            let d = edge_distance(o, p);
            let b = bearing(p, heading_at(self.route, s), o.position).abs();
            if d <= self.cfg.pass_range_m
                && s > s0 + 0.3
                && s < s1 - 0.3
                && (PI / 3.0..=2.0 * PI / 3.0).contains(&b)
                && self.sighted(p, o.id)
            {
                v.push((o, s, d));
            }
        }
        v.sort_by(|a, b| a.2.total_cmp(&b.2).then(a.0.id.cmp(&b.0.id)));
        v.into_iter().map(|(o, s, _)| (o, s)).collect()
    }

    /// Whether object `id` may be named from `p`: in line of sight, or anywhere when
    /// `landmarks_in_sight` is off.
    fn sighted(&self, p: Point, id: u32) -> bool {
        !self.cfg.landmarks_in_sight || self.world.visible(p, id)
    }

    /// Further landmarks for a clause whose waypoint is `pose`: a pair flanking it ("between
    /// the X and the Y") with probability `between_prob`, else one near it ("by the X") with
    /// probability `companion_prob`. Draws nothing when both are 0 (the train split).
    fn companion(&mut self, pose: [f64; 3], rng: &mut Rng) -> Companion {
        let cfg = self.cfg;
        let (p, h) = ([pose[0], pose[1]], pose[2]);
        if cfg.between_prob > 0.0 && rng.random::<f64>() < cfg.between_prob && self.budget >= 2 {
            let near = self.near(p, cfg.companion_range_m);
            let side = |left: bool| -> Vec<&'a WorldObject> {
                near.iter()
                    .copied()
                    .filter(|o| {
                        let b = bearing(p, h, o.position);
                        let b = if left { b } else { -b };
                        (PI / 6.0..=5.0 * PI / 6.0).contains(&b)
                    })
                    .collect()
            };
            let (lefts, rights) = (side(true), side(false));
            if !lefts.is_empty()
                && !rights.is_empty()
                && let Some(l) = self.name_first(&lefts, rng)
            {
                return match self.name_first(&rights, rng) {
                    Some(r) => Companion::Between(l, r),
                    None => Companion::By(l),
                };
            }
        }
        if cfg.companion_prob > 0.0 && rng.random::<f64>() < cfg.companion_prob {
            let near = self.near(p, cfg.companion_range_m);
            if let Some(c) = self.name_first(&near, rng) {
                return Companion::By(c);
            }
        }
        Companion::None
    }

    fn pose(&self, s: f64, heading_s: f64) -> [f64; 3] {
        let p = point_at(self.route, s);
        [p[0], p[1], heading_at(self.route, heading_s)]
    }
}

/// Intermediate waypoints beside landmarks on the run `[s0, s1]`: up to one per `split_min_m`
/// of run, each with probability `intermediate_prob`, at least 1 m apart. Returns the arc
/// length of the last waypoint placed (or `s0`).
fn intermediates(
    pl: &mut Planner<'_>,
    steps: &mut Vec<Step>,
    s0: f64,
    s1: f64,
    rng: &mut Rng,
) -> f64 {
    let cfg = pl.cfg;
    let route = pl.route;
    let mut s_prev = s0;
    let slots = ((s1 - s0) / cfg.split_min_m).floor() as usize;
    for _ in 0..slots {
        if pl.budget == 0
            || s1 - s_prev < cfg.split_min_m
            || rng.random::<f64>() >= cfg.intermediate_prob
        {
            continue;
        }
        let mut cands = pl.beside(s_prev, s1);
        // Earliest first among the nearest few, so later slots still have room.
        cands.truncate(3);
        cands.sort_by(|a, b| a.1.total_cmp(&b.1));
        let objs: Vec<&WorldObject> = cands.iter().map(|c| c.0).collect();
        let past = rng.random::<f64>() < cfg.past_prob;
        let Some(r) = pl.name_first(&objs, rng) else {
            continue;
        };
        let s = cands
            .iter()
            .find(|c| c.0.id == r.object_id)
            .map_or(s_prev, |c| c.1);
        let left = pl
            .objects
            .iter()
            .find(|o| o.id == r.object_id)
            .is_some_and(|o| bearing(point_at(route, s), heading_at(route, s), o.position) > 0.0);
        let (f, s_wp, with) = if past {
            // "walk past the sofa, the lamp and the plant": more landmarks passed nearby.
            let mut group = vec![(r, s)];
            if cfg.past_group_max > 1 {
                let mut more = pl.beside(s_prev, s1);
                more.retain(|c| (c.1 - s).abs() <= cfg.past_group_span_m);
                more.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.id.cmp(&b.0.id)));
                for (o, so) in more {
                    if group.len() >= cfg.past_group_max {
                        break;
                    }
                    if let Some(r2) = pl.name_first(&[o], rng) {
                        group.push((r2, so));
                    }
                }
                group.sort_by(|a, b| a.1.total_cmp(&b.1));
            }
            let s_last = group.iter().map(|g| g.1).fold(s, f64::max);
            let mut refs = group.into_iter().map(|g| g.0);
            let first = refs.next().expect("the group holds r");
            let rest: Vec<Reference> = refs.collect();
            let with = if rest.is_empty() {
                Companion::None
            } else {
                Companion::Also(rest)
            };
            (Forward::Past(first), (s_last + 0.5).min(s1 - 0.25), with)
        } else {
            (Forward::Side(r, left), s, Companion::None)
        };
        steps.push(Step {
            clause: Clause::Forward(f),
            pose: pl.pose(s_wp, s_wp),
            with,
        });
        s_prev = s_wp.max(s_prev);
        if s1 - s_prev < 1.0 {
            break;
        }
    }
    s_prev
}

fn turn_action(angle: f64, around: bool) -> ActionKind {
    if around {
        ActionKind::TurnAround
    } else if angle > 0.0 {
        ActionKind::TurnLeft
    } else {
        ActionKind::TurnRight
    }
}

/// Plan the steps of an instruction along `route` (a string-pulled polyline from start to goal).
#[allow(clippy::too_many_arguments)]
fn plan(
    world: &dyn NavWorld,
    vocab: &Vocabulary,
    cfg: &EpisodeGeneratorConfig,
    route: &[Point],
    start_theta: f64,
    goal: Reference,
    rng: &mut Rng,
) -> Vec<Step> {
    let objects = world.objects();
    let doors: Vec<&WorldObject> = objects.iter().filter(|o| o.category == "door").collect();
    let events = segment(route, &doors, &cfg.segment);
    let total = polyline_length(route);
    let mut pl = Planner {
        world,
        objects,
        vocab,
        cfg,
        route,
        used: BTreeSet::from([goal.object_id]),
        phrases: BTreeSet::from([goal.phrase.clone()]),
        budget: cfg.max_landmarks.saturating_sub(1),
    };
    let mut steps = Vec::new();
    let h0 = heading_at(route, 0.0);
    let init = wrap_angle(h0 - start_theta);
    let min_turn = cfg.segment.min_turn_deg.to_radians();
    if init.abs() >= min_turn {
        let around = init.abs() >= cfg.segment.turn_around_deg.to_radians();
        steps.push(Step::new(
            Clause::Orient(turn_action(init, around)),
            [route[0][0], route[0][1], h0],
        ));
    }
    let mut s_prev = 0.0;
    for e in &events {
        s_prev = intermediates(&mut pl, &mut steps, s_prev, e.s_m, rng);
        match e.kind {
            EventKind::Door { object_id } => {
                if let Some(o) = objects.iter().find(|o| o.id == object_id) {
                    let r = refer(o, objects, vocab, &cfg.reference, true, rng)
                        .expect("forced references always exist");
                    pl.used.insert(object_id);
                    pl.budget = pl.budget.saturating_sub(1);
                    let pose = pl.pose(e.s_m, e.s_m);
                    let with = pl.companion(pose, rng);
                    steps.push(Step {
                        clause: Clause::Door(r),
                        pose,
                        with,
                    });
                }
            }
            EventKind::Turn { angle_rad, around } => {
                let action = turn_action(angle_rad, around);
                let s_before = (e.s_m - 0.3).max(0.0);
                let s_after = (e.s_m + cfg.segment.merge_m).min(total);
                let run = e.s_m - s_prev;
                let at_turn = run < cfg.min_run_m || rng.random::<f64>() < cfg.turn_at_prob;
                let h_before = heading_at(route, s_before);
                let mut turn_ref = None;
                if !at_turn {
                    let near = pl.near(e.position, cfg.at_range_m);
                    let fwd = if rng.random::<f64>() < cfg.until_prob {
                        let ahead = pl.ahead(e.position, h_before);
                        pl.name_first(&ahead, rng).map(Forward::Until)
                    } else {
                        None
                    };
                    let fwd = fwd.or_else(|| {
                        pl.name_first(&near, rng).map(|r| {
                            let d = objects
                                .iter()
                                .find(|o| o.id == r.object_id)
                                .map_or(0.0, |o| edge_distance(o, e.position));
                            let k = if d <= cfg.at_relation_max_m {
                                RelationKind::At
                            } else {
                                RelationKind::Near
                            };
                            Forward::To(r, k)
                        })
                    });
                    // "walk to the sofa and turn left at the lamp": a second landmark at the turn.
                    if fwd.is_some() && rng.random::<f64>() < cfg.turn_second_prob {
                        let near = pl.near(e.position, cfg.at_range_m);
                        turn_ref = pl.name_first(&near, rng);
                    }
                    let pose = pl.pose(e.s_m, s_before);
                    let with = if matches!(fwd, Some(Forward::To(..))) {
                        pl.companion(pose, rng)
                    } else {
                        Companion::None
                    };
                    steps.push(Step {
                        clause: Clause::Forward(fwd.unwrap_or(Forward::Plain)),
                        pose,
                        with,
                    });
                } else {
                    let near = pl.near(e.position, cfg.at_range_m);
                    turn_ref = pl.name_first(&near, rng);
                    if run >= cfg.min_run_m {
                        steps.push(Step::new(
                            Clause::Forward(Forward::Plain),
                            pl.pose(e.s_m, s_before),
                        ));
                    }
                }
                let pose = pl.pose(e.s_m, s_after);
                let with = if turn_ref.is_some() {
                    pl.companion(pose, rng)
                } else {
                    Companion::None
                };
                steps.push(Step {
                    clause: Clause::Turn(action, turn_ref),
                    pose,
                    with,
                });
            }
        }
        s_prev = e.s_m;
    }
    s_prev = intermediates(&mut pl, &mut steps, s_prev, total, rng);
    let moving = total - s_prev >= cfg.min_run_m || steps.is_empty();
    let relation = if rng.random::<f64>() < cfg.stop_near_prob {
        RelationKind::Near
    } else {
        RelationKind::At
    };
    let end = *route.last().unwrap_or(&[0.0, 0.0]);
    let pose = [end[0], end[1], heading_at(route, total)];
    let with = pl.companion(pose, rng);
    steps.push(Step {
        clause: Clause::Stop {
            goal,
            moving,
            relation,
        },
        pose,
        with,
    });
    steps
}

/// Whether another object of `goal`'s category is in line of sight from the goal point `at`
/// within `range_m` (a goal-level confuser).
pub fn has_goal_confuser(
    world: &dyn NavWorld,
    goal: &WorldObject,
    at: Point,
    range_m: f64,
) -> bool {
    world.objects().iter().any(|o| {
        o.id != goal.id
            && o.category == goal.category
            && dist(o.position, at) <= range_m
            && world.visible(at, o.id)
    })
}

/// A start pose and route candidate.
struct RouteChoice {
    start: Point,
    goal_object: u32,
    goal: Point,
    reference: Reference,
    route: Vec<Point>,
}

fn choose_route(
    world: &dyn NavWorld,
    vocab: &Vocabulary,
    cfg: &EpisodeGeneratorConfig,
    rng: &mut Rng,
) -> Option<RouteChoice> {
    let (lo, hi) = world.bounds();
    let start = (0..cfg.max_start_draws).find_map(|_| {
        let p = [
            rng.random_range(lo[0]..=hi[0]),
            rng.random_range(lo[1]..=hi[1]),
        ];
        world.is_navigable(p).then_some(p)
    })?;
    let field = world.distance_field(start)?;
    let objects = world.objects();
    let mut goals: Vec<(&WorldObject, Point)> = objects
        .iter()
        .filter(|o| is_landmark_candidate(o))
        .filter_map(|o| {
            let (p, d) = goal_point(world, field.as_ref(), o, cfg)?;
            (d >= cfg.min_path_m && d <= cfg.max_path_m).then_some((o, p))
        })
        .collect();
    if let Some(share) = cfg.goal_confuser_share {
        let want = rng.random::<f64>() < share;
        let matching: Vec<(&WorldObject, Point)> = goals
            .iter()
            .copied()
            .filter(|(o, p)| has_goal_confuser(world, o, *p, cfg.goal_confuser_range_m) == want)
            .collect();
        if !matching.is_empty() {
            goals = matching;
        }
    }
    // Draw goals without replacement until one can be named.
    while !goals.is_empty() {
        let k = rng.random_range(0..goals.len());
        let (o, p) = goals.swap_remove(k);
        let Some(reference) = refer(o, objects, vocab, &cfg.reference, false, rng) else {
            continue;
        };
        let mut raw = field.path_to_source(p)?;
        raw.reverse();
        let mut path = vec![start];
        path.extend(raw);
        path.push(p);
        let path = crate::route::dedup(&path, 1e-9);
        let free = |q: Point| world.is_navigable(q);
        let route = string_pull(&path, 0.5 * world.resolution_m(), 60, &free);
        return Some(RouteChoice {
            start,
            goal_object: o.id,
            goal: p,
            reference,
            route,
        });
    }
    None
}

/// Generate one episode with id `id` in `world` from the run seed `seed`.
pub fn generate_episode(
    world: &dyn NavWorld,
    id: &str,
    seed: u64,
    cfg: &EpisodeGeneratorConfig,
) -> Result<Episode, EpisodeGenerateError> {
    cfg.validate()?;
    let vocab = Vocabulary::builtin();
    let mut rng = Stream::new(seed, id, Purpose::EpisodeGen);
    for _ in 0..cfg.max_attempts {
        let Some(choice) = choose_route(world, vocab, cfg, &mut rng) else {
            continue;
        };
        let route = &choice.route;
        let h0 = heading_at(route, 0.0);
        let theta = if rng.random::<f64>() < cfg.start_aligned_prob {
            let n = cfg.start_aligned_noise_deg.to_radians();
            wrap_angle(h0 + rng.random_range(-n..=n))
        } else {
            wrap_angle(rng.random_range(-PI..PI))
        };
        let steps = plan(
            world,
            vocab,
            cfg,
            route,
            theta,
            choice.reference.clone(),
            &mut rng,
        );
        let start_pose = [choice.start[0], choice.start[1], theta];
        let mut out = render_with(&steps, start_pose, cfg.terse_prob, &mut rng);
        if cfg.paraphrase_prob > 0.0 {
            // its own stream, so that the routes and templates are those of the plain run
            let mut words = Stream::new(seed, id, Purpose::Other("paraphrase"));
            out.text = crate::paraphrase::paraphrase(
                &out.text,
                &mut out.gold,
                cfg.paraphrase_prob,
                &mut words,
            );
        }
        let tags = episode_tags(world.objects(), vocab, &steps);
        let reference_path = resample(route, cfg.spacing_m);
        let episode = round_for_file(Episode {
            id: id.to_string(),
            world: world.name().to_string(),
            start: Pose2::from(start_pose),
            goal_object: choice.goal_object,
            goal: choice.goal,
            reference_path,
            instruction: out.text,
            gold: out.gold,
            tags,
            gold_waypoint_poses: out.waypoint_poses.into_iter().map(Pose2::from).collect(),
            gold_landmark_objects: out.landmark_objects,
        });
        // Rounding may, rarely, move a point off the navigable grid: try again then.
        let check = if cfg.exact_path_check {
            crate::io::PathCheck::Exact
        } else {
            crate::io::PathCheck::StartOnly
        };
        if crate::io::validate_in_world_with(&episode, world, cfg.validation_slack_m, check).is_ok()
        {
            return Ok(episode);
        }
    }
    Err(EpisodeGenerateError::NoRoute {
        world: world.name().to_string(),
        id: id.to_string(),
        min_m: cfg.min_path_m,
        max_m: cfg.max_path_m,
        attempts: cfg.max_attempts,
    })
}

/// The failure-mode tags of an instruction, over the landmarks it names:
/// `multi_instance` (a named non-door landmark's category has several instances in the world),
/// `lookalike` (a look-alike category of a named non-door landmark is present), `ambiguous` (a
/// non-door landmark's phrase matches several objects) and `ambiguous_door` (a door is named by a
/// phrase that matches several doors). Doors are kept apart because nearly every world has several
/// of them, which would make the other tags cover almost every episode. The same three tags
/// prefixed `goal_` look at the goal object only (a sharper slice).
pub fn episode_tags(objects: &[WorldObject], vocab: &Vocabulary, steps: &[Step]) -> Vec<String> {
    let mut tags = BTreeSet::new();
    for st in steps {
        let main = match &st.clause {
            Clause::Forward(
                Forward::To(r, _) | Forward::Until(r) | Forward::Side(r, _) | Forward::Past(r),
            ) => Some(r),
            Clause::Turn(_, r) => r.as_ref(),
            Clause::Door(r) | Clause::Stop { goal: r, .. } => Some(r),
            _ => None,
        };
        let is_stop = matches!(st.clause, Clause::Stop { .. });
        // Companions follow the main landmark; only a stop clause's main landmark is the goal.
        for (i, r) in main.into_iter().chain(st.with.references()).enumerate() {
            let is_goal = i == 0 && is_stop;
            if r.category == "door" {
                if r.ambiguous {
                    tags.insert("ambiguous_door");
                }
                continue;
            }
            if objects.iter().filter(|x| x.category == r.category).count() > 1 {
                tags.insert("multi_instance");
            }
            if objects
                .iter()
                .any(|x| vocab.are_look_alikes(&r.category, &x.category))
            {
                tags.insert("lookalike");
            }
            if r.ambiguous {
                tags.insert("ambiguous");
            }
            if is_goal {
                if objects.iter().filter(|x| x.category == r.category).count() > 1 {
                    tags.insert("goal_multi_instance");
                }
                if objects
                    .iter()
                    .any(|x| vocab.are_look_alikes(&r.category, &x.category))
                {
                    tags.insert("goal_lookalike");
                }
                if r.ambiguous {
                    tags.insert("goal_ambiguous");
                }
            }
        }
    }
    tags.into_iter().map(String::from).collect()
}

/// Positions in episode files are rounded to this many decimals of a metre (0.1 mm).
pub const POSITION_DECIMALS: i32 = 4;
/// Angles in episode files are rounded to this many decimals of a radian.
pub const ANGLE_DECIMALS: i32 = 5;

/// Round positions to [`POSITION_DECIMALS`] and angles to [`ANGLE_DECIMALS`] decimals, so that
/// files are compact and values survive a text round trip unchanged.
pub fn round_for_file(mut e: Episode) -> Episode {
    // Divide by an exact power of ten (correctly rounded) so values print in short form.
    let (sp, sa) = (10f64.powi(POSITION_DECIMALS), 10f64.powi(ANGLE_DECIMALS));
    let rp = |x: f64| (x * sp).round() / sp;
    let ra = |x: f64| (x * sa).round() / sa;
    let pose = |p: &mut Pose2| {
        p.x_m = rp(p.x_m);
        p.y_m = rp(p.y_m);
        p.theta_rad = ra(p.theta_rad);
    };
    pose(&mut e.start);
    e.goal = e.goal.map(rp);
    for p in &mut e.reference_path {
        *p = p.map(rp);
    }
    e.gold_waypoint_poses.iter_mut().for_each(pose);
    e
}

/// Generate `n` episodes over `worlds` (round robin in the given order), ids
/// `"{prefix}-{i:05}"`, each from its own stream keyed by (seed, id).
pub fn generate_set(
    worlds: &[&dyn NavWorld],
    n: usize,
    seed: u64,
    prefix: &str,
    cfg: &EpisodeGeneratorConfig,
) -> Result<Vec<Episode>, EpisodeGenerateError> {
    if worlds.is_empty() {
        return Err(EpisodeGenerateError::NoWorlds);
    }
    cfg.validate()?;
    (0..n)
        .map(|i| {
            let id = format!("{prefix}-{i:05}");
            generate_episode(worlds[i % worlds.len()], &id, seed, cfg)
        })
        .collect()
}
