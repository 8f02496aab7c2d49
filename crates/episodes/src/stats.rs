//! Dataset statistics in the layout of the paper's Table I (path length, actions, instruction
//! length), plus objects per instruction and the shares of the failure-mode tags.

use crate::episode::Episode;
use crate::route::{ActionSpace, polyline_length, vlnce_action_count};
use std::collections::BTreeSet;

/// Averages over a set of episodes.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DatasetStats {
    /// Number of episodes.
    pub episodes: usize,
    /// Number of distinct worlds.
    pub worlds: usize,
    /// Mean reference path length, metres.
    pub path_length_m: f64,
    /// Mean shortest-path VLN-CE action count (see [`vlnce_action_count`]).
    pub actions: f64,
    /// Mean instruction length, words (whitespace separated).
    pub words: f64,
    /// Mean number of objects (gold landmarks) per instruction.
    pub objects: f64,
    /// Mean number of turn transitions per instruction.
    pub turns: f64,
    /// Share of episodes tagged `multi_instance`.
    pub multi_instance_share: f64,
    /// Share of episodes tagged `lookalike`.
    pub lookalike_share: f64,
    /// Share of episodes tagged `ambiguous`.
    pub ambiguous_share: f64,
    /// Distinct landmark categories named over the set.
    pub categories: usize,
}

impl DatasetStats {
    /// Compute the statistics of `episodes` with the action space `space`.
    pub fn compute(episodes: &[Episode], space: &ActionSpace) -> DatasetStats {
        let n = episodes.len().max(1) as f64;
        let mean = |f: &dyn Fn(&Episode) -> f64| episodes.iter().map(f).sum::<f64>() / n;
        let share = |tag: &str| mean(&|e| e.tags.iter().any(|t| t == tag) as u8 as f64);
        let worlds: BTreeSet<&str> = episodes.iter().map(|e| e.world.as_str()).collect();
        let cats: BTreeSet<&str> = episodes
            .iter()
            .flat_map(|e| e.gold.landmarks.iter().map(|l| l.category.as_str()))
            .collect();
        DatasetStats {
            episodes: episodes.len(),
            worlds: worlds.len(),
            path_length_m: mean(&|e| polyline_length(&e.reference_path)),
            actions: mean(&|e| {
                vlnce_action_count(&e.reference_path, e.start.theta_rad, space) as f64
            }),
            words: mean(&|e| e.instruction.split_whitespace().count() as f64),
            objects: mean(&|e| e.gold.landmarks.len() as f64),
            turns: mean(&|e| {
                e.gold
                    .transitions
                    .iter()
                    .filter(|t| {
                        use nlslam_language::ActionKind::*;
                        matches!(t.action, TurnLeft | TurnRight | TurnAround)
                    })
                    .count() as f64
            }),
            multi_instance_share: share("multi_instance"),
            lookalike_share: share("lookalike"),
            ambiguous_share: share("ambiguous"),
            categories: cats.len(),
        }
    }

    /// A markdown table in the layout of the paper's Table I, with the paper's rows for
    /// comparison and ours last (`name` names our row).
    pub fn table_markdown(&self, name: &str) -> String {
        let mut s = String::new();
        s.push_str("| Dataset | Environment | Action Space | Path Length (m) | Actions | Instr. Len (words) | Objects |\n");
        s.push_str("|---|---|---|---:|---:|---:|---:|\n");
        s.push_str("| R2R (paper) | Discrete | Graph-based | 10.0 | 5 | 29 | – |\n");
        s.push_str("| RxR (paper) | Discrete | Graph-based | 14.9 | 8 | 129 | – |\n");
        s.push_str("| VLN-CE (paper) | Continuous | 2DoF | 11.1 | 56 | 19 | – |\n");
        s.push_str("| OC-VLN (paper) | Continuous | 2DoF | 7.3 | 44 | 29 | 8 |\n");
        s.push_str(&format!(
            "| {name} | Continuous 2D | 2DoF | {:.1} | {:.0} | {:.0} | {:.1} |\n",
            self.path_length_m, self.actions, self.words, self.objects
        ));
        s
    }

    /// A one-screen plain-text summary (what `nlslam generate` prints).
    pub fn summary(&self) -> String {
        format!(
            "episodes {}  worlds {}  path length {:.2} m  actions {:.1}  words {:.1}  objects {:.2}  turns {:.2}\n\
             tags: multi_instance {:.0}%  lookalike {:.0}%  ambiguous {:.0}%  categories named {}",
            self.episodes,
            self.worlds,
            self.path_length_m,
            self.actions,
            self.words,
            self.objects,
            self.turns,
            100.0 * self.multi_instance_share,
            100.0 * self.lookalike_share,
            100.0 * self.ambiguous_share,
            self.categories
        )
    }
}

/// Range of the key-object, goal-confuser and look-alike tests of [`AmbiguityStats`], metres.
pub const KEY_RANGE_M: f64 = 4.0;
/// Half field of view of the first and last "frames" of [`AmbiguityStats::key_objects`],
/// degrees (a 90° camera).
pub const KEY_HALF_FOV_DEG: f64 = 45.0;

/// Statistics that need the episodes' worlds: how ambiguous the goals are, how many landmarks
/// are named out of sight, and the objects in view at the start and the goal.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AmbiguityStats {
    /// Episodes counted (those whose world was given).
    pub episodes: usize,
    /// Mean number of distinct objects (doors included) in line of sight within
    /// [`KEY_RANGE_M`] and ±[`KEY_HALF_FOV_DEG`] of the heading at the start (start heading)
    /// or at the goal (final heading of the reference path): our reading of OC-VLN's "8 objects"
    /// (its Stage 1 extracts the key objects of the first and last frames).
    pub key_objects: f64,
    /// Share of episodes whose goal category occurs more than once in the world (tag
    /// `goal_multi_instance`).
    pub goal_multi_instance_share: f64,
    /// Share of episodes with another instance of the goal's category in line of sight within
    /// [`KEY_RANGE_M`] of the goal point (the generator's `goal_confuser_share` target).
    pub goal_confuser_in_sight_share: f64,
    /// Share of episodes with an object of a look-alike category of the goal in line of sight
    /// within [`KEY_RANGE_M`] of the goal point.
    pub goal_lookalike_in_sight_share: f64,
    /// Share of episodes whose goal phrase matches several objects (tag `goal_ambiguous`).
    pub goal_ambiguous_share: f64,
    /// Share of named non-door landmarks (goal excluded) not in line of sight from the pose of
    /// the waypoint they are named at.
    pub landmarks_off_sight_share: f64,
}

impl AmbiguityStats {
    /// Compute over `episodes`, looking each one's world up by name in `worlds`; episodes of
    /// other worlds are skipped.
    pub fn compute(
        episodes: &[Episode],
        worlds: &std::collections::BTreeMap<String, &dyn crate::NavWorld>,
        vocab: &nlslam_world::Vocabulary,
    ) -> AmbiguityStats {
        let (mut n, mut key, mut multi, mut conf, mut look, mut amb) = (0usize, 0usize, 0, 0, 0, 0);
        let (mut named, mut off) = (0usize, 0usize);
        let half_fov = KEY_HALF_FOV_DEG.to_radians();
        for e in episodes {
            let Some(w) = worlds.get(&e.world) else {
                continue;
            };
            n += 1;
            let objs = w.objects();
            let end = e.reference_path[e.reference_path.len() - 1];
            let before = e.reference_path[e.reference_path.len().saturating_sub(2)];
            let end_heading = (end[1] - before[1]).atan2(end[0] - before[0]);
            let mut seen = BTreeSet::new();
            for (p, h) in [(e.start.position(), e.start.theta_rad), (end, end_heading)] {
                for o in objs {
                    let d = crate::route::dist(o.position, p);
                    let b = nlslam_geometry::wrap_angle(
                        (o.position[1] - p[1]).atan2(o.position[0] - p[0]) - h,
                    );
                    if d <= KEY_RANGE_M && (b.abs() <= half_fov || d < 0.5) && w.visible(p, o.id) {
                        seen.insert(o.id);
                    }
                }
            }
            key += seen.len();
            let tag = |t: &str| e.tags.iter().any(|x| x == t);
            multi += usize::from(tag("goal_multi_instance"));
            amb += usize::from(tag("goal_ambiguous"));
            if let Some(g) = objs.iter().find(|o| o.id == e.goal_object) {
                conf += usize::from(crate::generator::has_goal_confuser(
                    *w,
                    g,
                    e.goal,
                    KEY_RANGE_M,
                ));
                look += usize::from(objs.iter().any(|o| {
                    vocab.are_look_alikes(&g.category, &o.category)
                        && crate::route::dist(o.position, e.goal) <= KEY_RANGE_M
                        && w.visible(e.goal, o.id)
                }));
            }
            // Named landmarks against the waypoint they are named at.
            if e.gold_landmark_objects.len() == e.gold.landmarks.len()
                && e.gold_waypoint_poses.len() == e.gold.waypoints.len()
            {
                for r in &e.gold.relations {
                    let Some(li) = e.gold.landmarks.iter().position(|l| l.id == r.landmark) else {
                        continue;
                    };
                    let Some(wi) = e.gold.waypoints.iter().position(|x| *x == r.waypoint) else {
                        continue;
                    };
                    let oid = e.gold_landmark_objects[li];
                    if oid == e.goal_object || e.gold.landmarks[li].category == "door" {
                        continue;
                    }
                    let pose = e.gold_waypoint_poses[wi];
                    named += 1;
                    off += usize::from(!w.visible(pose.position(), oid));
                }
            }
        }
        let share = |k: usize, of: usize| k as f64 / of.max(1) as f64;
        AmbiguityStats {
            episodes: n,
            key_objects: share(key, n),
            goal_multi_instance_share: share(multi, n),
            goal_confuser_in_sight_share: share(conf, n),
            goal_lookalike_in_sight_share: share(look, n),
            goal_ambiguous_share: share(amb, n),
            landmarks_off_sight_share: share(off, named),
        }
    }

    /// One line for `nlslam generate`.
    pub fn summary(&self) -> String {
        format!(
            "key objects (in view at start or goal) {:.2}  goal: multi-instance {:.0}%  confuser in sight {:.0}%  look-alike in sight {:.0}%  ambiguous phrase {:.0}%  landmarks off sight {:.0}%",
            self.key_objects,
            100.0 * self.goal_multi_instance_share,
            100.0 * self.goal_confuser_in_sight_share,
            100.0 * self.goal_lookalike_in_sight_share,
            100.0 * self.goal_ambiguous_share,
            100.0 * self.landmarks_off_sight_share
        )
    }
}
