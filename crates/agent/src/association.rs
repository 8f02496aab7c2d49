//! Data association of detections to the instruction's inferred landmarks, and of the rest to
//! ordinary SLAM landmarks.
//!
//! Both inferred-landmark rules take a text-similarity matrix `sim[d][j]` (cosine similarity of
//! the text embeddings of detection `d`'s "attributes label" phrase and inferred landmark `j`'s
//! phrase), computed by the agent with the language crate's embeddings.
//!
//! * [`associate_pairwise`] — the paper: each detection goes to its most similar inferred
//!   landmark when the similarity reaches the threshold. Several detections may go to one
//!   landmark in the same step; ordinals are ignored; no spatial information is used.
//! * [`associate_joint`] — ours: a pair `(d, j)` is a candidate when `sim ≥ min_similarity`
//!   (lower than the pairwise threshold, so a look-alike label can still match where the spatial
//!   prior agrees), the ordinal of `j` (if any) matches the instance index of `d`, and the
//!   squared Mahalanobis distance `D² = (p_d − μ_j)ᵀ (Σ_j + Σ_d)⁻¹ (p_d − μ_j)` between the
//!   detection's world position and the inferred landmark's current marginal passes the
//!   chi-square gate. Candidates are assigned one-to-one per step by increasing cost
//!   `D² + text_weight·(1 − sim)/(1 − min_similarity)` (greedy; ties by detection then landmark
//!   index). As an inferred landmark is observed its marginal shrinks and the gate rejects other
//!   instances of the same category: the spatial prior disambiguates.
//! * [`associate_instances`] — ours, instance level: every detection goes to an object
//!   instance (a SLAM landmark, below); each inferred landmark is then *one* instance or none,
//!   chosen after every solve against the landmark's predictive (where the instruction and the
//!   other landmarks' matches put it, its own match left out), one-to-one, ordinals as ranks.
//! * [`SlamLandmarks`] — detections left over go to the nearest existing SLAM landmark of the
//!   same label within a Mahalanobis gate, or start a new one.

use nalgebra::{Matrix2, Vector2};
use nlslam_language::LandmarkSpec;
use nlslam_language::embeddings::TextEmbeddings;
use serde::{Deserialize, Serialize};

/// Text similarity of a detection (`label` + `attributes`) to an inferred landmark: the cosine
/// of their phrase embeddings. With `containment`, when the detection carries every attribute
/// the landmark names, the larger of that cosine and the cosine with only the named attributes
/// kept: extra attributes reported by the detector ("large black bathtub" for "the black
/// bathtub") do not count against it; a detection missing a named attribute keeps the plain
/// cosine (see `AgentConfig::attribute_containment`).
pub fn text_similarity(
    embeddings: &TextEmbeddings,
    landmark: &LandmarkSpec,
    label: &str,
    attributes: &[String],
    containment: bool,
) -> f64 {
    let full = embeddings.landmark_detection_similarity(landmark, label, attributes);
    if !containment {
        return full;
    }
    let has = |a: &String| attributes.iter().any(|b| b.eq_ignore_ascii_case(a));
    if !landmark.attributes.iter().all(has) {
        return full;
    }
    let named: Vec<String> = attributes
        .iter()
        .filter(|b| {
            landmark
                .attributes
                .iter()
                .any(|a| a.eq_ignore_ascii_case(b))
        })
        .cloned()
        .collect();
    full.max(embeddings.landmark_detection_similarity(landmark, label, &named))
}

/// A 2D Gaussian in the world frame: mean (m) and covariance (m², row-major).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gaussian2 {
    /// Mean `[x_m, y_m]`.
    pub mean: [f64; 2],
    /// Covariance (m²).
    pub cov: [[f64; 2]; 2],
}

impl Gaussian2 {
    /// Mean as a vector.
    pub fn mean_v(&self) -> Vector2<f64> {
        Vector2::new(self.mean[0], self.mean[1])
    }
    /// Covariance as a matrix.
    pub fn cov_m(&self) -> Matrix2<f64> {
        Matrix2::new(
            self.cov[0][0],
            self.cov[0][1],
            self.cov[1][0],
            self.cov[1][1],
        )
    }
    /// From nalgebra types.
    pub fn from_parts(mean: Vector2<f64>, cov: Matrix2<f64>) -> Gaussian2 {
        Gaussian2 {
            mean: [mean.x, mean.y],
            cov: [[cov[(0, 0)], cov[(0, 1)]], [cov[(1, 0)], cov[(1, 1)]]],
        }
    }
}

/// Squared Mahalanobis distance between two independent 2D Gaussians' means under the sum of
/// their covariances; `INFINITY` when the sum is singular.
pub fn mahalanobis2(a: &Gaussian2, b: &Gaussian2) -> f64 {
    let s = a.cov_m() + b.cov_m();
    let d = a.mean_v() - b.mean_v();
    match s.try_inverse() {
        Some(si) => {
            let m = (d.transpose() * si * d)[(0, 0)];
            if m.is_finite() {
                m.max(0.0)
            } else {
                f64::INFINITY
            }
        }
        None => f64::INFINITY,
    }
}

/// One association decision, for the trace.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Match {
    /// Detection index within the step's observation.
    pub detection: usize,
    /// Inferred landmark index `j` (position in the inferred graph's landmark list).
    pub landmark: usize,
    /// Text similarity of the pair.
    pub similarity: f64,
    /// Squared Mahalanobis distance of the pair (`None` in pairwise mode, which ignores it).
    pub mahalanobis2: Option<f64>,
}

/// The paper's rule: `argmax_j sim[d][j]` for each detection `d`, kept when it reaches
/// `threshold` (ties: lowest `j`).
pub fn associate_pairwise(sim: &[Vec<f64>], threshold: f64) -> Vec<Match> {
    let mut out = Vec::new();
    for (d, row) in sim.iter().enumerate() {
        let mut best: Option<(usize, f64)> = None;
        for (j, &s) in row.iter().enumerate() {
            if s.is_finite() && best.is_none_or(|(_, bs)| s > bs) {
                best = Some((j, s));
            }
        }
        if let Some((j, s)) = best
            && s >= threshold
        {
            out.push(Match {
                detection: d,
                landmark: j,
                similarity: s,
                mahalanobis2: None,
            });
        }
    }
    out
}

/// Inputs of the joint rule for one inferred landmark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InferredCandidate {
    /// Current marginal of the inferred landmark (world frame).
    pub belief: Gaussian2,
    /// The instruction's ordinal ("the second door" → `Some(2)`), if any.
    pub ordinal: Option<u32>,
}

/// Inputs of the joint rule for one detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectionCandidate {
    /// The detection's position in the world frame from the current pose estimate, with the
    /// measurement and pose uncertainty propagated (m, m²).
    pub position: Gaussian2,
    /// 1-based index of the physical instance of its label, by order of first sighting (for
    /// ordinals), if known.
    pub instance: Option<u32>,
}

/// Parameters of [`associate_joint`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointParams {
    /// Lowest similarity of a candidate pair.
    pub min_similarity: f64,
    /// Chi-square gate on D².
    pub gate_chi2: f64,
    /// Weight of the text term in the cost.
    pub text_weight: f64,
}

/// The joint (text + spatial prior) rule; see the module docs.
pub fn associate_joint(
    sim: &[Vec<f64>],
    detections: &[DetectionCandidate],
    landmarks: &[InferredCandidate],
    params: &JointParams,
) -> Vec<Match> {
    let mut cands: Vec<(f64, usize, usize, f64, f64)> = Vec::new();
    let text_scale = (1.0 - params.min_similarity).max(1e-9);
    for (d, row) in sim.iter().enumerate() {
        let Some(det) = detections.get(d) else {
            continue;
        };
        for (j, &s) in row.iter().enumerate() {
            let Some(lm) = landmarks.get(j) else {
                continue;
            };
            if !(s.is_finite() && s >= params.min_similarity) {
                continue;
            }
            if let (Some(o), Some(i)) = (lm.ordinal, det.instance)
                && o != i
            {
                continue;
            }
            let m2 = mahalanobis2(&det.position, &lm.belief);
            if m2 > params.gate_chi2 {
                continue;
            }
            let cost = m2 + params.text_weight * (1.0 - s).max(0.0) / text_scale;
            cands.push((cost, d, j, s, m2));
        }
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut used_d = vec![false; sim.len()];
    let mut used_j = vec![false; landmarks.len()];
    let mut out = Vec::new();
    for (_, d, j, s, m2) in cands {
        if used_d[d] || used_j[j] {
            continue;
        }
        used_d[d] = true;
        used_j[j] = true;
        out.push(Match {
            detection: d,
            landmark: j,
            similarity: s,
            mahalanobis2: Some(m2),
        });
    }
    out.sort_by_key(|m| m.detection);
    out
}

/// One object instance (a SLAM landmark) as instance-level association sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceCandidate {
    /// Its SLAM landmark index (instances are listed in order of first sighting).
    pub instance: usize,
    /// Its sightings fused in the world frame (m, m²).
    pub sighting: Gaussian2,
    /// Mean text similarity of its sightings to each inferred landmark (`NEG_INFINITY` for a
    /// landmark that cannot take observations).
    pub similarity: Vec<f64>,
}

/// One inferred landmark as instance-level association sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandmarkPredictive {
    /// Where the instruction and the other landmarks' matches put it: its marginal without
    /// its own match ([`crate::estimator::Estimator::landmark_predictive`]); `None` for a
    /// landmark without a variable.
    pub predictive: Option<Gaussian2>,
    /// The instruction's ordinal ("the second door" → `Some(2)`), if any.
    pub ordinal: Option<u32>,
}

/// Parameters of [`associate_instances`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstanceParams {
    /// Lowest mean text similarity of an instance to be a candidate of a landmark (the
    /// pairwise rule's threshold).
    pub min_similarity: f64,
    /// Chi-square gate (2 dof) on `D²` between an instance and a landmark's predictive.
    pub gate_chi2: f64,
    /// Weight of the text term in the cost `D² + text_weight·(1 − sim)/(1 − min_similarity)`.
    pub text_weight: f64,
}

/// Instance-level association (`association = instances`), re-decided after every solve: each
/// inferred landmark `j` is one object instance or none, each instance at most one landmark.
///
/// A pair `(j, s)` is a candidate when `s`'s mean text similarity to `j` reaches
/// `min_similarity`, `j`'s ordinal (if any) is `s`'s rank among `j`'s text candidates in order of
/// first sighting, and `D² = (z_s − μ_j)ᵀ (Σ_j + R_s)⁻¹ (z_s − μ_j)` between the instance's fused
/// sightings and the landmark's *predictive* passes the gate. Pairs are taken one-to-one by
/// increasing `D² + text_weight·(1 − sim)/(1 − min_similarity)` (ties: landmark, then instance
/// index). Returns `assignment[j]`, an instance index or `None`.
///
/// Unlike [`associate_pairwise`], the sightings of several doors are never averaged into "the
/// door": one of them is. Unlike [`associate_joint`], the choice is made against the
/// predictive, which leaves out the landmark's own match, so a wrong early match does not
/// shrink the gate around itself, and the choice is revisited as new instances are seen.
pub fn associate_instances(
    landmarks: &[LandmarkPredictive],
    instances: &[InstanceCandidate],
    params: &InstanceParams,
) -> Vec<Option<usize>> {
    let text_scale = (1.0 - params.min_similarity).max(1e-9);
    let mut cands: Vec<(f64, usize, usize)> = Vec::new();
    for (j, lm) in landmarks.iter().enumerate() {
        let Some(pred) = lm.predictive else {
            continue;
        };
        let mut rank = 0u32;
        for (k, inst) in instances.iter().enumerate() {
            let s = inst.similarity.get(j).copied().unwrap_or(f64::NEG_INFINITY);
            if !(s.is_finite() && s >= params.min_similarity) {
                continue;
            }
            rank += 1;
            if lm.ordinal.is_some_and(|o| o != rank) {
                continue;
            }
            let m2 = mahalanobis2(&inst.sighting, &pred);
            if m2.is_nan() || m2 > params.gate_chi2 {
                continue;
            }
            let cost = m2 + params.text_weight * (1.0 - s).max(0.0) / text_scale;
            cands.push((cost, j, k));
        }
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut out = vec![None; landmarks.len()];
    let mut used = vec![false; instances.len()];
    for (_, j, k) in cands {
        if out[j].is_some() || used[k] {
            continue;
        }
        used[k] = true;
        out[j] = Some(instances[k].instance);
    }
    out
}

/// An ordinary SLAM landmark (an object the instruction did not name, or did not match).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlamLandmark {
    /// Index of the landmark's solver variable (`Key::new('s', index)`).
    pub index: usize,
    /// The detector's label.
    pub label: String,
    /// Estimate (world frame). The covariance is the information-form fusion of the sightings'
    /// world-frame covariances (a cheap stand-in for the solver marginal, used for gating only).
    pub belief: Gaussian2,
    /// Number of sightings.
    pub sightings: usize,
}

/// The SLAM landmark map with Mahalanobis-gated nearest-neighbour association.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SlamLandmarks {
    /// The landmarks, by index.
    pub landmarks: Vec<SlamLandmark>,
}

impl SlamLandmarks {
    /// The landmark of `label` with the smallest D² to `detection` within `gate_chi2`, if any.
    pub fn nearest(&self, label: &str, detection: &Gaussian2, gate_chi2: f64) -> Option<usize> {
        let mut best: Option<(f64, usize)> = None;
        for l in &self.landmarks {
            if l.label != label {
                continue;
            }
            let m2 = mahalanobis2(detection, &l.belief);
            if m2 <= gate_chi2 && best.is_none_or(|(bm, _)| m2 < bm) {
                best = Some((m2, l.index));
            }
        }
        best.map(|(_, i)| i)
    }
    /// Associates a detection: returns `(index, is_new)`. A matched landmark's gating belief
    /// is fused with the detection; a new one starts from it.
    pub fn associate(
        &mut self,
        label: &str,
        detection: &Gaussian2,
        gate_chi2: f64,
    ) -> (usize, bool) {
        match self.nearest(label, detection, gate_chi2) {
            Some(i) => {
                let l = &mut self.landmarks[i];
                l.belief = fuse(&l.belief, detection);
                l.sightings += 1;
                (i, false)
            }
            None => {
                let index = self.landmarks.len();
                self.landmarks.push(SlamLandmark {
                    index,
                    label: label.to_string(),
                    belief: *detection,
                    sightings: 1,
                });
                (index, true)
            }
        }
    }
    /// Replaces a landmark's mean by the solver's estimate (keeps the gating covariance).
    pub fn set_mean(&mut self, index: usize, mean: [f64; 2]) {
        if let Some(l) = self.landmarks.get_mut(index) {
            l.belief.mean = mean;
        }
    }
}

/// Information-form fusion of two Gaussians (returns `a` if either is singular).
pub fn fuse(a: &Gaussian2, b: &Gaussian2) -> Gaussian2 {
    let (Some(ia), Some(ib)) = (a.cov_m().try_inverse(), b.cov_m().try_inverse()) else {
        return *a;
    };
    let Some(c) = (ia + ib).try_inverse() else {
        return *a;
    };
    Gaussian2::from_parts(c * (ia * a.mean_v() + ib * b.mean_v()), c)
}

/// Instances of each label seen so far, by order of first sighting, for ordinals.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct InstanceMemory {
    /// `(label, positions of its distinct instances in first-sighting order)`, sorted by label.
    pub instances: Vec<(String, Vec<[f64; 2]>)>,
}

impl InstanceMemory {
    /// The 1-based instance index of a sighting of `label` at `p` (world frame): the first
    /// known instance within `same_object_m`, or a new one.
    pub fn observe(&mut self, label: &str, p: [f64; 2], same_object_m: f64) -> u32 {
        let pos = match self
            .instances
            .binary_search_by(|(l, _)| l.as_str().cmp(label))
        {
            Ok(i) => i,
            Err(i) => {
                self.instances.insert(i, (label.to_string(), Vec::new()));
                i
            }
        };
        let list = &mut self.instances[pos].1;
        for (k, q) in list.iter_mut().enumerate() {
            if (q[0] - p[0]).hypot(q[1] - p[1]) <= same_object_m {
                return k as u32 + 1;
            }
        }
        list.push(p);
        list.len() as u32
    }
}

#[cfg(test)]
mod tests {
    use nlslam_language::LandmarkSpec;
    use nlslam_language::embeddings::TextEmbeddings;

    #[test]
    fn attribute_containment_ignores_extra_attributes_only() {
        let e = TextEmbeddings::builtin();
        let lm = LandmarkSpec {
            id: "l0".into(),
            phrase: "black bathtub".into(),
            category: "bathtub".into(),
            attributes: vec!["black".into()],
            ordinal: None,
        };
        let strs = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let extra = strs(&["large", "black"]);
        let plain = super::text_similarity(e, &lm, "bathtub", &extra, false);
        let contained = super::text_similarity(e, &lm, "bathtub", &extra, true);
        assert!(plain < 0.99, "plain cosine {plain}");
        assert!((contained - 1.0).abs() < 1e-6, "{contained}");
        // A detection missing the named attribute keeps the plain cosine.
        let other = strs(&["large", "white"]);
        assert_eq!(
            super::text_similarity(e, &lm, "bathtub", &other, true),
            super::text_similarity(e, &lm, "bathtub", &other, false)
        );
        // Another category stays far whatever the attributes.
        let sofa = super::text_similarity(e, &lm, "sofa", &strs(&["black"]), true);
        assert!(sofa < contained - 0.2, "{sofa}");
    }

    use super::*;

    fn g(x: f64, y: f64, var: f64) -> Gaussian2 {
        Gaussian2 {
            mean: [x, y],
            cov: [[var, 0.0], [0.0, var]],
        }
    }

    #[test]
    fn pairwise_takes_the_best_text_match_above_threshold() {
        let sim = vec![vec![0.9, 0.95], vec![0.3, 0.2], vec![0.85, 0.1]];
        let m = associate_pairwise(&sim, 0.8);
        assert_eq!(m.len(), 2);
        assert_eq!((m[0].detection, m[0].landmark), (0, 1));
        assert_eq!((m[1].detection, m[1].landmark), (2, 0));
    }

    #[test]
    fn joint_uses_the_spatial_prior_to_pick_the_instance() {
        // Two chairs seen at once, equal text similarity; the inferred chair is expected on the
        // left (y = +2) with 0.5 m σ.
        let sim = vec![vec![1.0], vec![1.0]];
        let dets = [
            DetectionCandidate {
                position: g(3.0, -2.0, 0.04),
                instance: None,
            },
            DetectionCandidate {
                position: g(3.0, 2.2, 0.04),
                instance: None,
            },
        ];
        let lms = [InferredCandidate {
            belief: g(3.0, 2.0, 0.25),
            ordinal: None,
        }];
        let p = JointParams {
            min_similarity: 0.5,
            gate_chi2: 9.21,
            text_weight: 6.0,
        };
        let m = associate_joint(&sim, &dets, &lms, &p);
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].detection, 1);
        // Pairwise, by contrast, takes both.
        assert_eq!(associate_pairwise(&sim, 0.8).len(), 2);
        // A look-alike label (low similarity) still matches when it sits where expected ...
        let m = associate_joint(&[vec![0.6]], &dets[1..], &lms, &p);
        assert_eq!(m.len(), 1);
        // ... but not when far away.
        assert!(associate_joint(&[vec![0.6]], &dets[..1], &lms, &p).is_empty());
    }

    #[test]
    fn joint_respects_ordinals() {
        let sim = vec![vec![1.0], vec![1.0]];
        let dets = [
            DetectionCandidate {
                position: g(1.0, 0.0, 0.04),
                instance: Some(1),
            },
            DetectionCandidate {
                position: g(2.0, 0.0, 0.04),
                instance: Some(2),
            },
        ];
        let lms = [InferredCandidate {
            belief: g(1.5, 0.0, 4.0),
            ordinal: Some(2),
        }];
        let p = JointParams {
            min_similarity: 0.5,
            gate_chi2: 9.21,
            text_weight: 6.0,
        };
        let m = associate_joint(&sim, &dets, &lms, &p);
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].detection, 1);
    }

    fn instance(s: usize, x: f64, y: f64, sim: f64) -> InstanceCandidate {
        InstanceCandidate {
            instance: s,
            sighting: g(x, y, 0.04),
            similarity: vec![sim],
        }
    }

    #[test]
    fn instances_take_the_one_door_the_instruction_places_not_the_average() {
        // Three doors seen; the instruction (with its other matches) expects "the door" near
        // (4, 1) with 1 m σ. Pairwise would match all three; instances takes the one there.
        let doors = [
            instance(0, 0.0, 3.0, 1.0),
            instance(1, 4.2, 0.8, 1.0),
            instance(2, 8.0, -2.0, 1.0),
        ];
        let lm = [LandmarkPredictive {
            predictive: Some(g(4.0, 1.0, 1.0)),
            ordinal: None,
        }];
        let p = InstanceParams {
            min_similarity: 0.75,
            gate_chi2: 9.21,
            text_weight: 2.0,
        };
        assert_eq!(associate_instances(&lm, &doors, &p), vec![Some(1)]);
        // None of them where it is expected: no match (the robot searches on).
        assert_eq!(
            associate_instances(&lm, &[doors[0].clone(), doors[2].clone()], &p),
            vec![None]
        );
        // Below the text threshold: not a candidate, however well placed.
        assert_eq!(
            associate_instances(&lm, &[instance(1, 4.0, 1.0, 0.7)], &p),
            vec![None]
        );
    }

    #[test]
    fn instances_are_one_to_one_and_ordinals_are_ranks_among_text_candidates() {
        let p = InstanceParams {
            min_similarity: 0.75,
            gate_chi2: 9.21,
            text_weight: 2.0,
        };
        // Two landmarks, both "door", both predicted near the same door: the closer pair wins,
        // the other landmark takes the remaining door if it passes its gate.
        let mut a = instance(0, 1.0, 0.0, 1.0);
        a.similarity = vec![1.0, 1.0];
        let mut b = instance(1, 2.5, 0.0, 1.0);
        b.similarity = vec![1.0, 1.0];
        let lms = [
            LandmarkPredictive {
                predictive: Some(g(1.1, 0.0, 1.0)),
                ordinal: None,
            },
            LandmarkPredictive {
                predictive: Some(g(1.0, 0.0, 1.0)),
                ordinal: None,
            },
        ];
        assert_eq!(
            associate_instances(&lms, &[a.clone(), b.clone()], &p),
            vec![Some(1), Some(0)]
        );
        // "The second door": the second text candidate in order of first sighting, even
        // though the first sits nearer the prediction.
        let lm = [LandmarkPredictive {
            predictive: Some(g(1.0, 0.0, 4.0)),
            ordinal: Some(2),
        }];
        let mut a1 = a.clone();
        a1.similarity = vec![1.0];
        let mut b1 = b.clone();
        b1.similarity = vec![1.0];
        let sofa = InstanceCandidate {
            instance: 5,
            sighting: g(1.0, 0.0, 0.04),
            similarity: vec![0.2],
        };
        assert_eq!(associate_instances(&lm, &[a1, sofa, b1], &p), vec![Some(1)]);
        // A landmark without a variable takes nothing.
        let none = [LandmarkPredictive {
            predictive: None,
            ordinal: None,
        }];
        assert_eq!(associate_instances(&none, &[a], &p), vec![None]);
    }

    #[test]
    fn slam_landmarks_gate_by_label_and_distance() {
        let mut s = SlamLandmarks::default();
        assert_eq!(s.associate("chair", &g(1.0, 1.0, 0.01), 9.21), (0, true));
        assert_eq!(s.associate("chair", &g(1.1, 1.0, 0.01), 9.21), (0, false));
        assert_eq!(s.associate("sofa", &g(1.1, 1.0, 0.01), 9.21), (1, true));
        assert_eq!(s.associate("chair", &g(3.0, 1.0, 0.01), 9.21), (2, true));
        // Fusion shrinks the gating covariance.
        assert!(s.landmarks[0].belief.cov[0][0] < 0.01);
        assert_eq!(s.landmarks[0].sightings, 2);
    }

    #[test]
    fn instance_memory_counts_distinct_objects() {
        let mut m = InstanceMemory::default();
        assert_eq!(m.observe("door", [0.0, 0.0], 1.0), 1);
        assert_eq!(m.observe("door", [0.3, 0.0], 1.0), 1);
        assert_eq!(m.observe("door", [4.0, 0.0], 1.0), 2);
        assert_eq!(m.observe("chair", [4.0, 0.0], 1.0), 1);
        assert_eq!(m.observe("door", [0.0, 0.2], 1.0), 1);
    }

    #[test]
    fn mahalanobis_of_singular_sum_is_infinite() {
        assert!(mahalanobis2(&g(0.0, 0.0, 0.0), &g(1.0, 0.0, 0.0)).is_infinite());
        assert!((mahalanobis2(&g(0.0, 0.0, 0.5), &g(1.0, 0.0, 0.5)) - 1.0).abs() < 1e-12);
    }
}
