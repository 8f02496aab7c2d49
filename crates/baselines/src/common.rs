//! Pieces both baselines share: dead reckoning, the object memory, the view footprint, and the
//! adapters to what other crates provide (navigator, text similarity, known free space).

use nlslam_sim::{Action, Detection, Odometry};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Errors building a baseline agent for an episode.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BaselineError {
    /// The parsed instruction names no landmark, so there is nothing to search for.
    #[error("episode {episode}: the parsed instruction names no landmark")]
    NoLandmarks {
        /// Episode id.
        episode: String,
    },
    /// The free-space grid is malformed.
    #[error("free-space grid: {reason}")]
    BadGrid {
        /// What is wrong.
        reason: String,
    },
    /// A config value is out of range.
    #[error("config key `{key}`: {reason}")]
    BadConfig {
        /// Dotted key.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The start pose is not finite or not on free space.
    #[error("episode {episode}: start pose {pose:?} is not a finite pose on free space")]
    BadStart {
        /// Episode id.
        episode: String,
        /// The pose `[x_m, y_m, theta_rad]`.
        pose: [f64; 3],
    },
}

/// Wrap an angle (rad) to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let mut r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r -= 2.0 * PI;
    }
    r
}

/// Dead reckoning: the estimated pose `T_world_robot` obtained by composing the start pose with
/// every reported [`Odometry`] increment (each in the frame of the previous estimate).
#[derive(Debug, Clone, PartialEq)]
pub struct DeadReckoning {
    pose: [f64; 3],
    rejected: usize,
}

impl DeadReckoning {
    /// Start at `start` = `[x_m, y_m, theta_rad]` in the world frame.
    pub fn new(start: [f64; 3]) -> Self {
        DeadReckoning {
            pose: [start[0], start[1], wrap_angle(start[2])],
            rejected: 0,
        }
    }

    /// Compose one odometry increment; a non-finite increment is ignored (and counted).
    pub fn update(&mut self, odometry: &Odometry) -> [f64; 3] {
        let Odometry {
            dx_m,
            dy_m,
            dtheta_rad,
        } = *odometry;
        if !(dx_m.is_finite() && dy_m.is_finite() && dtheta_rad.is_finite()) {
            self.rejected += 1;
            return self.pose;
        }
        let [x, y, th] = self.pose;
        let (s, c) = th.sin_cos();
        self.pose = [
            x + c * dx_m - s * dy_m,
            y + s * dx_m + c * dy_m,
            wrap_angle(th + dtheta_rad),
        ];
        self.pose
    }

    /// The current estimate `[x_m, y_m, theta_rad]`.
    pub fn pose(&self) -> [f64; 3] {
        self.pose
    }

    /// How many non-finite odometry increments were ignored.
    pub fn rejected(&self) -> usize {
        self.rejected
    }
}

/// World position `[x_m, y_m]` of a range/bearing detection seen from `pose`.
pub fn detection_position(pose: [f64; 3], detection: &Detection) -> Option<[f64; 2]> {
    let (r, b) = (detection.range_m, detection.bearing_rad);
    if !(r.is_finite() && b.is_finite()) || r < 0.0 {
        return None;
    }
    let a = pose[2] + b;
    Some([pose[0] + r * a.cos(), pose[1] + r * a.sin()])
}

/// The text a detection is compared with: its attributes, then its label (`"blue chair"`).
pub fn detection_text(detection: &Detection) -> String {
    let mut t = String::new();
    for a in &detection.attributes {
        t.push_str(a);
        t.push(' ');
    }
    t.push_str(&detection.label);
    t
}

/// A text similarity between an instruction phrase and a detection text, in [−1, 1] (cosine-like;
/// 1 = same meaning). The language crate's embedding similarity is the one the runner uses.
pub trait TextSimilarity: Send + Sync {
    /// Similarity of `phrase` (from the instruction) and `observed` (detection text).
    fn similarity(&self, phrase: &str, observed: &str) -> f64;
}

impl<F: Fn(&str, &str) -> f64 + Send + Sync> TextSimilarity for F {
    fn similarity(&self, phrase: &str, observed: &str) -> f64 {
        self(phrase, observed)
    }
}

/// A deterministic stand-in similarity for tests and fixtures: the Dice coefficient of the two
/// word sets (`"blue chair"` vs `"chair"` = 2·1/3). It knows no synonyms.
#[derive(Debug, Clone, Copy, Default)]
pub struct WordOverlap;

impl TextSimilarity for WordOverlap {
    fn similarity(&self, phrase: &str, observed: &str) -> f64 {
        let a: std::collections::BTreeSet<&str> = phrase.split_whitespace().collect();
        let b: std::collections::BTreeSet<&str> = observed.split_whitespace().collect();
        if a.is_empty() || b.is_empty() {
            return 0.0;
        }
        2.0 * a.intersection(&b).count() as f64 / (a.len() + b.len()) as f64
    }
}

/// What the navigator says about reaching a goal from the current estimated pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NavStep {
    /// Take this action (never [`Action::Stop`]).
    Act(Action),
    /// The goal is reached (within the navigator's own tolerance).
    Arrived,
    /// No path to the goal on the free space.
    Unreachable,
}

/// A point-goal navigator (the analog of the paper's PointNav policy): from an estimated pose
/// towards a goal position, one discrete action at a time. The runner adapts the agent crate's
/// geodesic navigator to this trait.
pub trait PointNavigator: Send {
    /// Next step from `pose` = `[x_m, y_m, theta_rad]` (estimated, world frame) towards `goal_m`.
    fn next_action(&mut self, pose: [f64; 3], goal_m: [f64; 2]) -> NavStep;
}

/// The robot's view footprint, as the baselines assume it for mapping what they have seen
/// (set it from the simulator's detector config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewConfig {
    /// Maximum range at which the robot sees (and detects) objects, metres. Default 5.0.
    pub range_m: f64,
    /// Horizontal field of view, degrees. Default 79 (Habitat's HFOV in VLN-CE).
    pub fov_deg: f64,
}

impl Default for ViewConfig {
    fn default() -> Self {
        ViewConfig {
            range_m: 5.0,
            fov_deg: 79.0,
        }
    }
}

impl ViewConfig {
    /// Check the values are usable.
    pub fn validate(&self, prefix: &str) -> Result<(), BaselineError> {
        if !(self.range_m.is_finite() && self.range_m > 0.0) {
            return Err(BaselineError::BadConfig {
                key: format!("{prefix}range_m"),
                reason: format!("must be a positive number of metres, got {}", self.range_m),
            });
        }
        if !(self.fov_deg.is_finite() && self.fov_deg > 0.0 && self.fov_deg <= 360.0) {
            return Err(BaselineError::BadConfig {
                key: format!("{prefix}fov_deg"),
                reason: format!("must be in (0, 360] degrees, got {}", self.fov_deg),
            });
        }
        Ok(())
    }
}

/// The known free space (traversability) on a regular grid: cell `(i, j)` (column `i` along x,
/// row `j` along y) covers `[origin + i·res, origin + (i+1)·res) × [...]` in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeSpace {
    origin_m: [f64; 2],
    resolution_m: f64,
    width: usize,
    height: usize,
    free: Vec<bool>,
}

impl FreeSpace {
    /// A grid from its lower-left corner `origin_m`, cell size `resolution_m` and row-major
    /// `free` flags (`free[j * width + i]`).
    pub fn new(
        origin_m: [f64; 2],
        resolution_m: f64,
        width: usize,
        height: usize,
        free: Vec<bool>,
    ) -> Result<Self, BaselineError> {
        let bad = |reason: String| Err(BaselineError::BadGrid { reason });
        if !(resolution_m.is_finite() && resolution_m > 0.0) {
            return bad(format!("resolution {resolution_m} m is not positive"));
        }
        if !(origin_m[0].is_finite() && origin_m[1].is_finite()) {
            return bad(format!("origin {origin_m:?} is not finite"));
        }
        if width == 0 || height == 0 || width.checked_mul(height) != Some(free.len()) {
            return bad(format!("{width}×{height} cells but {} flags", free.len()));
        }
        Ok(FreeSpace {
            origin_m,
            resolution_m,
            width,
            height,
            free,
        })
    }

    /// Cell size, metres.
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }
    /// Number of columns (x).
    pub fn width(&self) -> usize {
        self.width
    }
    /// Number of rows (y).
    pub fn height(&self) -> usize {
        self.height
    }
    /// Flat index of a cell.
    pub fn index(&self, cell: (usize, usize)) -> usize {
        cell.1 * self.width + cell.0
    }
    /// The cell containing `p` (world frame, metres), if inside the grid.
    pub fn cell_of(&self, p: [f64; 2]) -> Option<(usize, usize)> {
        let fx = (p[0] - self.origin_m[0]) / self.resolution_m;
        let fy = (p[1] - self.origin_m[1]) / self.resolution_m;
        if !(fx.is_finite() && fy.is_finite()) || fx < 0.0 || fy < 0.0 {
            return None;
        }
        let (i, j) = (fx as usize, fy as usize);
        (i < self.width && j < self.height).then_some((i, j))
    }
    /// Centre of a cell, world frame, metres.
    pub fn center(&self, cell: (usize, usize)) -> [f64; 2] {
        [
            self.origin_m[0] + (cell.0 as f64 + 0.5) * self.resolution_m,
            self.origin_m[1] + (cell.1 as f64 + 0.5) * self.resolution_m,
        ]
    }
    /// Whether a cell is free.
    pub fn is_free(&self, cell: (usize, usize)) -> bool {
        self.free[self.index(cell)]
    }
    /// Whether the point `p` lies on a free cell.
    pub fn is_free_at(&self, p: [f64; 2]) -> bool {
        self.cell_of(p).is_some_and(|c| self.is_free(c))
    }
    /// The free cell centre nearest to `p` within `max_radius_m` (ties: lowest row, then column).
    pub fn nearest_free(&self, p: [f64; 2], max_radius_m: f64) -> Option<[f64; 2]> {
        let r = (max_radius_m / self.resolution_m).ceil().max(0.0) as i64;
        let fx = ((p[0] - self.origin_m[0]) / self.resolution_m).floor();
        let fy = ((p[1] - self.origin_m[1]) / self.resolution_m).floor();
        if !(fx.is_finite() && fy.is_finite()) {
            return None;
        }
        let (ci, cj) = (fx as i64, fy as i64);
        let mut best: Option<(f64, [f64; 2])> = None;
        for j in (cj - r)..=(cj + r) {
            for i in (ci - r)..=(ci + r) {
                if i < 0 || j < 0 || i as usize >= self.width || j as usize >= self.height {
                    continue;
                }
                let cell = (i as usize, j as usize);
                if !self.is_free(cell) {
                    continue;
                }
                let c = self.center(cell);
                let d = (c[0] - p[0]).hypot(c[1] - p[1]);
                if d <= max_radius_m && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, c));
                }
            }
        }
        best.map(|(_, c)| c)
    }
}

/// One object the robot has detected, in the estimated world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RememberedObject {
    /// Detected label.
    pub label: String,
    /// The detection text compared with instruction phrases (`"blue chair"`).
    pub text: String,
    /// Mean estimated position, world frame, metres.
    pub position_m: [f64; 2],
    /// Number of detections merged into it.
    pub count: usize,
}

/// Objects detected so far, merged by label and proximity. Order is first-detection order, so
/// iteration is deterministic.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjectMemory {
    objects: Vec<RememberedObject>,
    merge_radius_m: f64,
}

impl ObjectMemory {
    /// An empty memory; detections with the same text within `merge_radius_m` of a remembered
    /// object are averaged into it.
    pub fn new(merge_radius_m: f64) -> Self {
        ObjectMemory {
            objects: Vec::new(),
            merge_radius_m,
        }
    }

    /// Add a detection seen from the estimated `pose`; returns the index of the object it was
    /// merged into (or created), `None` when its range/bearing are not finite.
    pub fn add(&mut self, pose: [f64; 3], detection: &Detection) -> Option<usize> {
        let p = detection_position(pose, detection)?;
        let text = detection_text(detection);
        let near = self
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.text == text)
            .map(|(k, o)| (k, (o.position_m[0] - p[0]).hypot(o.position_m[1] - p[1])))
            .filter(|&(_, d)| d <= self.merge_radius_m)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((k, _)) = near {
            let o = &mut self.objects[k];
            let n = o.count as f64;
            o.position_m = [
                (o.position_m[0] * n + p[0]) / (n + 1.0),
                (o.position_m[1] * n + p[1]) / (n + 1.0),
            ];
            o.count += 1;
            Some(k)
        } else {
            self.objects.push(RememberedObject {
                label: detection.label.clone(),
                text,
                position_m: p,
                count: 1,
            });
            Some(self.objects.len() - 1)
        }
    }

    /// All remembered objects.
    pub fn objects(&self) -> &[RememberedObject] {
        &self.objects
    }

    /// The remembered object that best matches `phrase` with similarity ≥ `threshold`: highest
    /// similarity, ties broken by distance from `from_m`, then by first detection.
    pub fn best_match(
        &self,
        phrase: &str,
        similarity: &dyn TextSimilarity,
        threshold: f64,
        from_m: [f64; 2],
    ) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64, f64)> = None;
        for (k, o) in self.objects.iter().enumerate() {
            let s = similarity.similarity(phrase, &o.text);
            if !(s >= threshold) {
                continue;
            }
            let d = (o.position_m[0] - from_m[0]).hypot(o.position_m[1] - from_m[1]);
            let better = match best {
                None => true,
                Some((_, bs, bd)) => s > bs || (s == bs && d < bd),
            };
            if better {
                best = Some((k, s, d));
            }
        }
        best.map(|(k, s, _)| (k, s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(label: &str, r: f64, b: f64) -> Detection {
        Detection {
            label: label.into(),
            attributes: vec![],
            range_m: r,
            bearing_rad: b,
            truth: None,
        }
    }

    #[test]
    fn dead_reckoning_composes_in_body_frame() {
        let mut dr = DeadReckoning::new([1.0, 2.0, PI / 2.0]);
        dr.update(&Odometry {
            dx_m: 1.0,
            dy_m: 0.5,
            dtheta_rad: PI / 2.0,
        });
        let p = dr.pose();
        assert!((p[0] - 0.5).abs() < 1e-12, "{p:?}");
        assert!((p[1] - 3.0).abs() < 1e-12, "{p:?}");
        assert!((p[2] - PI).abs() < 1e-12, "{p:?}");
        dr.update(&Odometry {
            dx_m: f64::NAN,
            dy_m: 0.0,
            dtheta_rad: 0.0,
        });
        assert_eq!(dr.pose(), p);
        assert_eq!(dr.rejected(), 1);
    }

    #[test]
    fn memory_merges_same_text_nearby() {
        let mut m = ObjectMemory::new(0.5);
        let pose = [0.0, 0.0, 0.0];
        assert_eq!(m.add(pose, &det("chair", 2.0, 0.0)), Some(0));
        assert_eq!(m.add(pose, &det("chair", 2.2, 0.0)), Some(0));
        assert_eq!(m.add(pose, &det("table", 2.0, 0.0)), Some(1));
        assert_eq!(m.add(pose, &det("chair", 4.0, 0.0)), Some(2));
        assert_eq!(m.add(pose, &det("chair", f64::NAN, 0.0)), None);
        assert!((m.objects()[0].position_m[0] - 2.1).abs() < 1e-12);
        let best = m
            .best_match("chair", &WordOverlap, 0.9, [3.9, 0.0])
            .unwrap();
        assert_eq!(best.0, 2, "nearer of two equal matches");
        assert!(
            m.best_match("sofa", &WordOverlap, 0.1, [0.0, 0.0])
                .is_none()
        );
    }

    #[test]
    fn free_space_queries() {
        let mut free = vec![true; 12];
        free[1 * 4 + 1] = false;
        let g = FreeSpace::new([-1.0, 0.0], 0.5, 4, 3, free).unwrap();
        assert_eq!(g.cell_of([-0.6, 0.7]), Some((0, 1)));
        assert_eq!(g.cell_of([-1.1, 0.0]), None);
        assert!(!g.is_free_at([-0.3, 0.6]));
        let n = g.nearest_free([-0.25, 0.75], 1.0).unwrap();
        assert!(g.is_free_at(n));
        assert!(FreeSpace::new([0.0, 0.0], 0.0, 1, 1, vec![true]).is_err());
        assert!(FreeSpace::new([0.0, 0.0], 1.0, 2, 1, vec![true]).is_err());
    }
}
