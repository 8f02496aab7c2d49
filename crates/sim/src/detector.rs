//! The landmark detector: which objects the robot sees from a pose, and how it reports them.
//!
//! See [`DetectorConfig`] for the model. Detections come back sorted by bearing (then range),
//! so their order carries no hint of which are false positives.

use crate::config::{DetectorConfig, DetectorMode};
use crate::geometry::Geometry;
use crate::interface::{Detection, Sighting};
use crate::kinematics::{Pose2, wrap_angle};
use nlslam_seed::Rng;
use nlslam_world::{Vocabulary, WorldObject};
use rand::RngExt;
use rand_distr::{Distribution, Poisson, StandardNormal};

/// The detector model bound to one world's objects (its landmarks: [`WorldObject`]s, of which
/// it reads the id, category, attributes and position).
#[derive(Debug, Clone)]
pub struct Detector {
    config: DetectorConfig,
    half_fov_rad: f64,
    landmarks: Vec<WorldObject>,
    /// Look-alike category names of each landmark (same order as `landmarks`).
    look_alikes: Vec<Vec<String>>,
    /// For false positives: each vocabulary category with its allowed attribute words.
    categories: Vec<FalsePositiveCategory>,
    false_positives: Option<Poisson<f64>>,
}

#[derive(Debug, Clone)]
struct FalsePositiveCategory {
    name: String,
    attribute_kinds: [Vec<String>; 3],
}

impl Detector {
    /// A detector for `landmarks`, with confusions and false-positive categories taken from
    /// `vocabulary`. The configuration is assumed valid ([`crate::SimConfig::validate`]).
    pub fn new(
        config: &DetectorConfig,
        vocabulary: &Vocabulary,
        landmarks: Vec<WorldObject>,
    ) -> Self {
        let look_alikes = landmarks
            .iter()
            .map(|l| vocabulary.look_alikes(&l.category).to_vec())
            .collect();
        let categories = vocabulary
            .categories
            .iter()
            .map(|c| FalsePositiveCategory {
                name: c.name.clone(),
                attribute_kinds: [c.colours.clone(), c.materials.clone(), c.sizes.clone()],
            })
            .collect();
        let false_positives = if config.false_positives_per_step > 0.0 {
            Poisson::new(config.false_positives_per_step).ok()
        } else {
            None
        };
        Detector {
            config: config.clone(),
            half_fov_rad: config.fov_deg.to_radians() / 2.0,
            landmarks,
            look_alikes,
            categories,
            false_positives,
        }
    }

    /// The objects this detector knows (its landmarks), in the order given to [`Detector::new`].
    pub fn objects(&self) -> &[WorldObject] {
        &self.landmarks
    }

    /// Indices (into [`Detector::objects`]) of the landmarks in view from `pose`: centre
    /// within range and field of view, and (with occlusion on) in line of sight. Returned with
    /// their true range (metres) and bearing (radians, robot frame).
    pub fn in_view<G: Geometry + ?Sized>(
        &self,
        geometry: &G,
        pose: &Pose2,
    ) -> Vec<(usize, f64, f64)> {
        let max_r = self.config.max_range_m;
        let mut out = Vec::new();
        for (i, l) in self.landmarks.iter().enumerate() {
            let dx = l.position[0] - pose.x_m;
            let dy = l.position[1] - pose.y_m;
            let r2 = dx * dx + dy * dy;
            if r2 > max_r * max_r {
                continue;
            }
            let bearing = wrap_angle(dy.atan2(dx) - pose.theta_rad);
            if bearing.abs() > self.half_fov_rad {
                continue;
            }
            if self.config.occlusion && !geometry.line_of_sight(pose.position(), l.id, l.position) {
                continue;
            }
            out.push((i, r2.sqrt(), bearing));
        }
        out
    }

    /// One observation from `pose`: every landmark in view reported according to the mode,
    /// plus false positives in `noisy` mode, sorted by bearing.
    pub fn detect<G: Geometry + ?Sized>(
        &self,
        geometry: &G,
        pose: &Pose2,
        rng: &mut Rng,
    ) -> Vec<Sighting> {
        let mut out: Vec<Sighting> = Vec::new();
        for (i, range, bearing) in self.in_view(geometry, pose) {
            let l = &self.landmarks[i];
            match self.config.mode {
                DetectorMode::Oracle => out.push(Sighting {
                    detection: Detection {
                        label: self.config.labels.label(&l.category).to_string(),
                        attributes: l.attributes.clone(),
                        range_m: range,
                        bearing_rad: bearing,
                    },
                    truth: Some(l.id),
                }),
                DetectorMode::Noisy => {
                    if let Some(d) = self.noisy(i, range, bearing, rng) {
                        out.push(d);
                    }
                }
            }
        }
        if self.config.mode == DetectorMode::Noisy {
            self.add_false_positives(&mut out, rng);
        }
        out.sort_by(|a, b| {
            a.bearing_rad
                .total_cmp(&b.bearing_rad)
                .then(a.range_m.total_cmp(&b.range_m))
        });
        out
    }

    fn noisy(&self, i: usize, range: f64, bearing: f64, rng: &mut Rng) -> Option<Sighting> {
        let c = &self.config;
        let l = &self.landmarks[i];
        if rng.random::<f64>() >= c.detection_probability(range) {
            return None;
        }
        let alikes = &self.look_alikes[i];
        let category = if !alikes.is_empty() && rng.random::<f64>() < c.misclassification_prob {
            alikes[rng.random_range(0..alikes.len())].as_str()
        } else {
            l.category.as_str()
        };
        let label = c.labels.label(category).to_string();
        let attributes = l
            .attributes
            .iter()
            .filter(|_| rng.random::<f64>() >= c.attribute_drop_prob)
            .cloned()
            .collect();
        let nr: f64 = StandardNormal.sample(rng);
        let nb: f64 = StandardNormal.sample(rng);
        Some(Sighting {
            detection: Detection {
                label,
                attributes,
                // A range measurement is never negative.
                range_m: (range + c.range_sigma_at(range) * nr).max(0.0),
                bearing_rad: wrap_angle(bearing + c.bearing_sigma_at(range) * nb),
            },
            truth: Some(l.id),
        })
    }

    fn add_false_positives(&self, out: &mut Vec<Sighting>, rng: &mut Rng) {
        let Some(poisson) = &self.false_positives else {
            return;
        };
        if self.categories.is_empty() {
            return;
        }
        let k = poisson.sample(rng) as usize;
        for _ in 0..k {
            let cat = &self.categories[rng.random_range(0..self.categories.len())];
            let mut attributes = Vec::new();
            for words in &cat.attribute_kinds {
                if !words.is_empty()
                    && rng.random::<f64>() < self.config.false_positive_attribute_prob
                {
                    attributes.push(words[rng.random_range(0..words.len())].clone());
                }
            }
            // Uniform over the area of the field-of-view sector.
            let range = self.config.max_range_m * rng.random::<f64>().sqrt();
            let bearing = wrap_angle((2.0 * rng.random::<f64>() - 1.0) * self.half_fov_rad);
            out.push(Sighting {
                detection: Detection {
                    label: self.config.labels.label(&cat.name).to_string(),
                    attributes,
                    range_m: range,
                    bearing_rad: bearing,
                },
                truth: None,
            });
        }
    }
}
