//! Pieces both baselines share: dead reckoning, the object memory, the view footprint, the
//! text-similarity adapter, and helpers on the agent crate's [`PlanningGrid`].

use nlslam_geometry::Pose2;
use nlslam_nav::PlanningGrid;
use nlslam_sim::{Detection, DetectorConfig, Observation, Odometry};
use serde::{Deserialize, Serialize};

/// Errors building a baseline agent for an episode.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BaselineError {
    /// The parsed instruction names no landmark, so there is nothing to search for.
    #[error("episode {episode}: the parsed instruction names no landmark")]
    NoLandmarks {
        /// Episode id.
        episode: String,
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

/// Dead reckoning: the estimated pose `T_world_robot` obtained by composing the start pose with
/// every reported [`Odometry`] increment (each in the frame of the previous estimate).
#[derive(Debug, Clone, PartialEq)]
pub struct DeadReckoning {
    pose: Pose2,
    rejected: usize,
}

impl DeadReckoning {
    /// Start at `start` = `[x_m, y_m, theta_rad]` in the world frame.
    pub fn new(start: Pose2) -> Self {
        DeadReckoning {
            pose: Pose2::new(start.x_m, start.y_m, start.theta_rad),
            rejected: 0,
        }
    }

    /// Compose one odometry increment; a non-finite increment is ignored (and counted).
    pub fn update(&mut self, odometry: &Odometry) -> Pose2 {
        let Odometry {
            dx_m,
            dy_m,
            dtheta_rad,
        } = *odometry;
        if !(dx_m.is_finite() && dy_m.is_finite() && dtheta_rad.is_finite()) {
            self.rejected += 1;
            return self.pose;
        }
        self.pose = self.pose.compose(&Pose2 {
            x_m: dx_m,
            y_m: dy_m,
            theta_rad: dtheta_rad,
        });
        self.pose
    }

    /// The current estimate `[x_m, y_m, theta_rad]`.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// How many non-finite odometry increments were ignored.
    pub fn rejected(&self) -> usize {
        self.rejected
    }
}

/// Where a baseline takes its pose from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Localization {
    /// Dead reckoning of the reported odometry from the start pose (the default: no SLAM).
    #[default]
    DeadReckoning,
    /// The simulator's true pose (an oracle): separates the baseline's decisions from its drift
    /// in ablations.
    TruePose,
    /// The pose sensor's reading (`sim.pose_sensor.mode = gps_compass`, as Habitat gives VLFM in
    /// ObjectNav); dead reckoning on a step without a reading (the run's configuration check
    /// refuses this setting when the robot carries no pose sensor).
    GpsCompass,
}

impl Localization {
    /// The pose to act on this step: updates `dead_reckoning` with the observation's odometry
    /// either way, and returns the estimate, the true pose (`truth`, handed over by the episode
    /// loop to methods that declare privileges; dead reckoning when absent) or the pose
    /// sensor's reading.
    pub fn pose(
        self,
        dead_reckoning: &mut DeadReckoning,
        observation: &Observation,
        truth: Option<Pose2>,
    ) -> Pose2 {
        let estimate = dead_reckoning.update(&observation.odometry);
        match self {
            Localization::DeadReckoning => estimate,
            Localization::TruePose => truth.unwrap_or(estimate),
            Localization::GpsCompass => observation.pose_sensor.unwrap_or(estimate),
        }
    }
}

/// Which detected attributes take part in matching a detection against an instruction phrase.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AttributeMatch {
    /// Only the attributes the instruction names (default): "the door" matches a detected
    /// "wooden door" as well as a "glass door" (an open-vocabulary detector prompted with the
    /// phrase, as VLFM's, does the same); "the blue chair" still needs "blue".
    #[default]
    Named,
    /// Every detected attribute (the NL-SLAM agent's pairwise rule compares the full texts).
    All,
}

/// The text of a detection (`label`, `attributes`) to compare with a phrase naming
/// `named_attributes`: the kept attributes, then the label (`"blue chair"`).
pub fn match_text(
    mode: AttributeMatch,
    named_attributes: &[String],
    label: &str,
    attributes: &[String],
) -> String {
    let mut t = String::new();
    for a in attributes {
        if mode == AttributeMatch::All || named_attributes.contains(a) {
            t.push_str(a);
            t.push(' ');
        }
    }
    t.push_str(label);
    t
}

/// World position `[x_m, y_m]` of a range/bearing detection seen from `pose`.
pub fn detection_position(pose: Pose2, detection: &Detection) -> Option<[f64; 2]> {
    let (r, b) = (detection.range_m, detection.bearing_rad);
    if !(r.is_finite() && b.is_finite()) || r < 0.0 {
        return None;
    }
    let a = pose.theta_rad + b;
    Some([pose.x_m + r * a.cos(), pose.y_m + r * a.sin()])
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

/// The similarity the NL-SLAM agent associates with: cosine of the language crate's compiled-in
/// all-MiniLM-L6-v2 phrase vectors ([`nlslam_language::TextEmbeddings::builtin`]). The default
/// for the baselines, so that every method matches text the same way.
#[derive(Debug, Clone, Copy, Default)]
pub struct EmbeddingSimilarity;

impl TextSimilarity for EmbeddingSimilarity {
    fn similarity(&self, phrase: &str, observed: &str) -> f64 {
        nlslam_language::TextEmbeddings::builtin().similarity(phrase, observed)
    }
}

/// The similarity of a run's phrase vectors (the compiled-in table, a user's table file, or
/// the sentence encoder the run loaded): what the runner hands every method, so that all
/// methods match text with the same vectors.
#[derive(Debug, Clone)]
pub struct TableSimilarity(pub std::sync::Arc<nlslam_language::TextEmbeddings>);

impl TextSimilarity for TableSimilarity {
    fn similarity(&self, phrase: &str, observed: &str) -> f64 {
        self.0.similarity(phrase, observed)
    }
}

/// Memoised similarities of instruction phrases against detection texts, per agent (texts
/// repeat every step; the embedding lookup does not need to).
pub struct SimilarityMemo {
    similarity: std::sync::Arc<dyn TextSimilarity>,
    /// phrase → observed text → similarity (looked up by `&str`: a hit allocates nothing).
    memo: std::collections::BTreeMap<String, std::collections::BTreeMap<String, f64>>,
}

impl SimilarityMemo {
    /// Memoise `similarity`.
    pub fn new(similarity: std::sync::Arc<dyn TextSimilarity>) -> Self {
        SimilarityMemo {
            similarity,
            memo: std::collections::BTreeMap::new(),
        }
    }

    /// `similarity(phrase, observed)`, computed once per pair; non-finite values become −1.
    pub fn get(&mut self, phrase: &str, observed: &str) -> f64 {
        if let Some(&s) = self.memo.get(phrase).and_then(|m| m.get(observed)) {
            return s;
        }
        let s = self.similarity.similarity(phrase, observed);
        let s = if s.is_finite() { s } else { -1.0 };
        self.memo
            .entry(phrase.to_string())
            .or_default()
            .insert(observed.to_string(), s);
        s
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

/// The robot's view footprint, as the baselines assume it for mapping what they have seen. It is
/// taken from the simulator's detector config ([`ViewConfig::from_detector`]), so there is one
/// source of truth for the field of view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewConfig {
    /// Maximum range at which the robot sees (and detects) objects, metres. Default: the
    /// detector's default `max_range_m` (5 m).
    pub range_m: f64,
    /// Horizontal field of view, degrees. Default: the detector's default `fov_deg` (90°).
    pub fov_deg: f64,
}

impl Default for ViewConfig {
    fn default() -> Self {
        ViewConfig::from_detector(&DetectorConfig::default())
    }
}

impl ViewConfig {
    /// The view of the simulator's detector.
    pub fn from_detector(detector: &DetectorConfig) -> Self {
        ViewConfig {
            range_m: detector.max_range_m,
            fov_deg: detector.fov_deg,
        }
    }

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

/// The navigable cell centre nearest to `p` within `max_radius_m`, if any.
pub fn nearest_navigable_point(
    grid: &PlanningGrid,
    p: [f64; 2],
    max_radius_m: f64,
) -> Option<[f64; 2]> {
    if grid.is_navigable_point(p) {
        return Some(p);
    }
    grid.nearest_navigable(p, max_radius_m)
        .map(|c| grid.center(c))
}

/// One object the robot has detected, in the estimated world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RememberedObject {
    /// Detected label.
    pub label: String,
    /// The detection text, attributes then label (`"blue chair"`): the merge key.
    pub text: String,
    /// Detected attributes.
    pub attributes: Vec<String>,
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
    pub fn add(&mut self, pose: Pose2, detection: &Detection) -> Option<usize> {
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
                attributes: detection.attributes.clone(),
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
            if s.is_nan() || s < threshold {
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
    use std::f64::consts::PI;

    fn det(label: &str, r: f64, b: f64) -> Detection {
        Detection {
            label: label.into(),
            attributes: vec![],
            range_m: r,
            bearing_rad: b,
        }
    }

    #[test]
    fn dead_reckoning_composes_in_body_frame() {
        let mut dr = DeadReckoning::new(Pose2::new(1.0, 2.0, PI / 2.0));
        dr.update(&Odometry {
            dx_m: 1.0,
            dy_m: 0.5,
            dtheta_rad: PI / 2.0,
        });
        let p = dr.pose().to_array();
        assert!((p[0] - 0.5).abs() < 1e-12, "{p:?}");
        assert!((p[1] - 3.0).abs() < 1e-12, "{p:?}");
        assert!((p[2] - PI).abs() < 1e-12, "{p:?}");
        dr.update(&Odometry {
            dx_m: f64::NAN,
            dy_m: 0.0,
            dtheta_rad: 0.0,
        });
        assert_eq!(dr.pose().to_array(), p);
        assert_eq!(dr.rejected(), 1);
    }

    #[test]
    fn embedding_similarity_orders_sensibly() {
        let s = EmbeddingSimilarity;
        let same = s.similarity("blue chair", "blue chair");
        let dropped = s.similarity("blue chair", "chair");
        let other = s.similarity("blue chair", "refrigerator");
        assert!((same - 1.0).abs() < 1e-6, "{same}");
        assert!(dropped > other, "{dropped} vs {other}");
        for (a, b) in [
            ("blue chair", "chair"),
            ("wooden table", "table"),
            ("table", "coffee table"),
            ("chair", "armchair"),
            ("television", "fireplace"),
            ("chair", "refrigerator"),
            ("wooden table", "black table"),
        ] {
            eprintln!("sim({a:?}, {b:?}) = {:.3}", s.similarity(a, b));
        }
    }

    #[test]
    fn match_text_keeps_named_attributes_only() {
        let attrs = vec!["wooden".to_string(), "large".to_string()];
        let named = vec!["large".to_string()];
        assert_eq!(
            match_text(AttributeMatch::Named, &[], "door", &attrs),
            "door"
        );
        assert_eq!(
            match_text(AttributeMatch::Named, &named, "door", &attrs),
            "large door"
        );
        assert_eq!(
            match_text(AttributeMatch::All, &[], "door", &attrs),
            "wooden large door"
        );
    }

    #[test]
    fn memory_merges_same_text_nearby() {
        let mut m = ObjectMemory::new(0.5);
        let pose = Pose2::IDENTITY;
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
}
