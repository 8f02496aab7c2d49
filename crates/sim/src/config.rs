//! Typed simulator configuration with documented defaults.
//!
//! Every field is exposed to users as a `--set` key under the `sim.` prefix, e.g.
//! `sim.robot.forward_m=0.3`, `sim.detector.fov_deg=120`, `sim.detector.mode=oracle`
//! (applied with [`nlslam_config::apply`]). Unknown keys are rejected
//! (`deny_unknown_fields`); [`SimConfig::validate`] rejects values that are out of range.

use crate::error::SimError;
use serde::{Deserialize, Serialize};

/// All simulator parameters: robot body, odometry, landmark detector, range and pose sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Robot body and actuation.
    pub robot: RobotConfig,
    /// Odometry (what the robot reports about its own motion).
    pub odometry: OdometryConfig,
    /// Landmark (object) detector.
    pub detector: DetectorConfig,
    /// Range sensor (depth fan or lidar) the robot maps with.
    pub range: RangeSensorConfig,
    /// Pose sensor (GPS+compass), off by default.
    pub pose_sensor: PoseSensorConfig,
}

/// Whether the robot carries a pose sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSensorMode {
    /// No pose sensor: the robot knows its start pose and its odometry (the default, as in
    /// VLN-CE, the paper's setting).
    #[default]
    None,
    /// GPS+compass: every observation carries the robot's pose in the world frame, with the
    /// configured noise (Habitat gives this sensor, noiseless, to ObjectNav agents such as VLFM).
    GpsCompass,
}

/// The pose sensor: a reading is the true pose plus independent Gaussian noise on x, y (metres)
/// and heading (degrees). Every observation consumes exactly three normal draws from the
/// [`nlslam_seed::Purpose::PoseSensor`] stream when the sensor is on, none when it is off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseSensorConfig {
    /// `none` (default) or `gps_compass`.
    pub mode: PoseSensorMode,
    /// Position noise σ per axis, metres. Default 0 (Habitat's GPS+compass is exact).
    pub sigma_xy_m: f64,
    /// Heading noise σ, degrees. Default 0.
    pub sigma_theta_deg: f64,
}

impl Default for PoseSensorConfig {
    fn default() -> Self {
        PoseSensorConfig {
            mode: PoseSensorMode::None,
            sigma_xy_m: 0.0,
            sigma_theta_deg: 0.0,
        }
    }
}

/// Which range sensor the robot carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RangeMode {
    /// A depth-camera-like fan of `fov_deg` centred on the heading (Habitat VLN-CE's depth
    /// camera: 90°, 0–10 m), one row of depth pixels as rays.
    Fan,
    /// A 360° planar lidar (`fov_deg` is ignored).
    Lidar,
    /// No range sensor: every scan is empty.
    Off,
}

/// The range sensor (see [`crate::RangeScan`] for the reading semantics). Rays start at the robot
/// centre and see walls and blocking objects only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RangeSensorConfig {
    /// `fan`, `lidar` or `off`. Default `fan`.
    pub mode: RangeMode,
    /// Horizontal field of view of the fan, degrees (1–360). Default 90.
    pub fov_deg: f64,
    /// Angular ray density, rays per degree (0.01–20). Default 1 (91 rays over the 90° fan,
    /// 360 for the lidar).
    pub rays_per_degree: f64,
    /// Minimum reading, metres: nearer returns read this. Default 0 (VLN-CE's depth camera).
    pub min_range_m: f64,
    /// Maximum range, metres: farther (or no) returns read exactly this. Default 10.
    pub max_range_m: f64,
    /// Range noise σ at range 0, metres. Default 0.01.
    pub range_sigma_m: f64,
    /// Growth of the range noise σ with the true range, metres per metre. Default 0.01.
    pub range_sigma_per_m: f64,
    /// Probability that a ray returns nothing at all (a dropout, `null`). Default 0.01.
    pub dropout_prob: f64,
    /// Probability that a ray reads a spurious max-range value (specular or absorbing surface).
    /// Default 0.005.
    pub max_range_prob: f64,
}

impl Default for RangeSensorConfig {
    fn default() -> Self {
        RangeSensorConfig {
            mode: RangeMode::Fan,
            fov_deg: 90.0,
            rays_per_degree: 1.0,
            min_range_m: 0.0,
            max_range_m: 10.0,
            range_sigma_m: 0.01,
            range_sigma_per_m: 0.01,
            dropout_prob: 0.01,
            max_range_prob: 0.005,
        }
    }
}

/// The robot body (a disc) and its VLN-CE discrete actions with actuation noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Radius of the robot disc, metres. Default 0.18 (VLN-CE / LoCoBot).
    pub radius_m: f64,
    /// Commanded displacement of `forward`, metres. Default 0.25.
    pub forward_m: f64,
    /// Commanded rotation of `turn_left` / `turn_right`, degrees. Default 15.
    pub turn_deg: f64,
    /// Standard deviation of the executed forward distance around the command, metres.
    /// Default 0.01.
    pub forward_sigma_m: f64,
    /// Standard deviation of the heading change during `forward` (drift), degrees. Default 0.5.
    pub forward_heading_sigma_deg: f64,
    /// Standard deviation of the executed turn angle around the command, degrees. Default 0.5.
    pub turn_sigma_deg: f64,
    /// Length of the sub-steps at which a motion is checked for collision, metres. Must be
    /// smaller than the thinnest obstacle; default 0.05.
    pub collision_substep_m: f64,
    /// Precision of the contact point found by bisection along a blocked motion, metres.
    /// Default 0.002.
    pub contact_tolerance_m: f64,
    /// How many times a blocked motion may slide along a new contact (corners). Default 2.
    pub max_slides: u32,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            radius_m: 0.18,
            forward_m: 0.25,
            turn_deg: 15.0,
            forward_sigma_m: 0.01,
            forward_heading_sigma_deg: 0.5,
            turn_sigma_deg: 0.5,
            collision_substep_m: 0.05,
            contact_tolerance_m: 0.002,
            max_slides: 2,
        }
    }
}

/// Odometry noise: the classic four-parameter model of Thrun, Burgard & Fox (*Probabilistic
/// Robotics*, §5.4). The true relative motion is split into `rot1` (turn towards the direction
/// of travel), `trans` (distance) and `rot2` (remaining turn); each is reported with zero-mean
/// Gaussian noise of variance
///
/// ```text
/// σ²_rot1  = α1·rot1² + α2·trans²
/// σ²_trans = α3·trans² + α4·(rot1² + rot2²)
/// σ²_rot2  = α1·rot2² + α2·trans²
/// ```
///
/// plus optional constant biases: a scale error on translation and rotation, and a heading drift
/// per metre travelled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdometryConfig {
    /// α1: rotation noise from rotation, rad²/rad². Default 0.0025 (σ = 5 % of the turn).
    pub alpha1: f64,
    /// α2: rotation noise from translation, rad²/m². Default 0.0025 (σ = 0.05 rad per metre).
    pub alpha2: f64,
    /// α3: translation noise from translation, m²/m². Default 0.0025 (σ = 5 % of the distance).
    pub alpha3: f64,
    /// α4: translation noise from rotation, m²/rad². Default 0.0001.
    pub alpha4: f64,
    /// Translation scale bias: the reported distance is `trans·(1 + bias)`, metres per metre.
    /// Default 0.
    pub translation_bias_m_per_m: f64,
    /// Rotation scale bias: reported turns are `rot·(1 + bias)`, radians per radian. Default 0.
    pub rotation_bias_rad_per_rad: f64,
    /// Heading drift added per metre travelled, radians per metre (counter-clockwise
    /// positive). Default 0.
    pub heading_bias_rad_per_m: f64,
}

impl Default for OdometryConfig {
    fn default() -> Self {
        OdometryConfig {
            alpha1: 0.0025,
            alpha2: 0.0025,
            alpha3: 0.0025,
            alpha4: 0.0001,
            translation_bias_m_per_m: 0.0,
            rotation_bias_rad_per_rad: 0.0,
            heading_bias_rad_per_m: 0.0,
        }
    }
}

/// Which detector model runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectorMode {
    /// Misses, range/bearing noise, look-alike confusion, false positives, dropped attributes.
    Noisy,
    /// Every object in the field of view and range with line of sight, exact label,
    /// attributes, range and bearing (the paper's "Oracle detector" ablation).
    Oracle,
}

/// The landmark detector. Range and bearing are measured to the object's centre; the object is
/// in view when its centre is within `max_range_m` and within `±fov_deg/2` of the robot's
/// heading, and (with `occlusion`) the segment from the robot to it crosses no wall and no other
/// blocking object.
///
/// In `noisy` mode, with `r` the true range and `s = r / max_range_m ∈ [0, 1]`:
/// detection probability `p_near + (p_far − p_near)·s`; range σ `range_sigma_m +
/// range_sigma_per_m·r`; bearing σ `bearing_sigma_deg + bearing_sigma_deg_per_m·r`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// `noisy` or `oracle`. Default `noisy`.
    pub mode: DetectorMode,
    /// Horizontal field of view, degrees, centred on the robot's heading. Default 90.
    pub fov_deg: f64,
    /// Maximum detection range, metres (at least 0.01). Default 5.
    pub max_range_m: f64,
    /// Whether walls and other blocking objects hide objects behind them. Default true.
    pub occlusion: bool,
    /// Detection probability of an object in view at range 0. Default 0.95.
    pub p_near: f64,
    /// Detection probability of an object in view at `max_range_m`. Default 0.6.
    pub p_far: f64,
    /// Range noise σ at range 0, metres. Default 0.05.
    pub range_sigma_m: f64,
    /// Growth of the range noise σ with range, metres per metre. Default 0.03.
    pub range_sigma_per_m: f64,
    /// Bearing noise σ at range 0, degrees. Default 1.
    pub bearing_sigma_deg: f64,
    /// Growth of the bearing noise σ with range, degrees per metre. Default 0.5.
    pub bearing_sigma_deg_per_m: f64,
    /// Probability that a detected object whose category has look-alikes (vocabulary table)
    /// is reported as one of them, chosen uniformly. Default 0.1.
    pub misclassification_prob: f64,
    /// Expected number of false positives per observation (Poisson), each with a uniformly
    /// random category of the vocabulary, random allowed attributes, and a position uniform
    /// over the area of the field-of-view sector. Default 0.05.
    pub false_positives_per_step: f64,
    /// Probability that each true attribute of a detected object is left out. Default 0.2.
    pub attribute_drop_prob: f64,
    /// Probability that a false positive carries an attribute of each kind (colour, material,
    /// size) its category allows, chosen uniformly among the allowed words. Default 0.5.
    pub false_positive_attribute_prob: f64,
    /// The names detections carry: `world` (the world's categories, default) or `hm3d` (an
    /// HM3D-trained detector's names, [`crate::LabelSet`]); the instruction's words are not
    /// changed, association bridges the two by text features.
    pub labels: crate::labels::LabelSet,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            mode: DetectorMode::Noisy,
            fov_deg: 90.0,
            max_range_m: 5.0,
            occlusion: true,
            p_near: 0.95,
            p_far: 0.6,
            range_sigma_m: 0.05,
            range_sigma_per_m: 0.03,
            bearing_sigma_deg: 1.0,
            bearing_sigma_deg_per_m: 0.5,
            misclassification_prob: 0.1,
            false_positives_per_step: 0.05,
            attribute_drop_prob: 0.2,
            false_positive_attribute_prob: 0.5,
            labels: crate::labels::LabelSet::World,
        }
    }
}

impl DetectorConfig {
    /// Detection probability of an object in view at true range `range_m` (noisy mode).
    pub fn detection_probability(&self, range_m: f64) -> f64 {
        let s = (range_m / self.max_range_m).clamp(0.0, 1.0);
        self.p_near + (self.p_far - self.p_near) * s
    }

    /// Range noise σ at true range `range_m`, metres.
    pub fn range_sigma_at(&self, range_m: f64) -> f64 {
        self.range_sigma_m + self.range_sigma_per_m * range_m
    }

    /// Bearing noise σ at true range `range_m`, radians.
    pub fn bearing_sigma_at(&self, range_m: f64) -> f64 {
        (self.bearing_sigma_deg + self.bearing_sigma_deg_per_m * range_m).to_radians()
    }
}

impl SimConfig {
    /// Check every value is finite and within its range; the error names the `sim.` key.
    pub fn validate(&self) -> Result<(), SimError> {
        let r = &self.robot;
        let o = &self.odometry;
        let d = &self.detector;
        let checks: [(&str, f64, f64, f64); 28] = [
            // (key, value, min, max) — inclusive bounds.
            ("sim.robot.radius_m", r.radius_m, 1e-3, 10.0),
            ("sim.robot.forward_m", r.forward_m, 0.0, 10.0),
            ("sim.robot.turn_deg", r.turn_deg, 0.0, 180.0),
            ("sim.robot.forward_sigma_m", r.forward_sigma_m, 0.0, 10.0),
            (
                "sim.robot.forward_heading_sigma_deg",
                r.forward_heading_sigma_deg,
                0.0,
                180.0,
            ),
            ("sim.robot.turn_sigma_deg", r.turn_sigma_deg, 0.0, 180.0),
            (
                "sim.robot.collision_substep_m",
                r.collision_substep_m,
                1e-4,
                10.0,
            ),
            (
                "sim.robot.contact_tolerance_m",
                r.contact_tolerance_m,
                1e-6,
                1.0,
            ),
            ("sim.odometry.alpha1", o.alpha1, 0.0, 100.0),
            ("sim.odometry.alpha2", o.alpha2, 0.0, 100.0),
            ("sim.odometry.alpha3", o.alpha3, 0.0, 100.0),
            ("sim.odometry.alpha4", o.alpha4, 0.0, 100.0),
            (
                "sim.odometry.translation_bias_m_per_m",
                o.translation_bias_m_per_m,
                -1.0,
                1.0,
            ),
            (
                "sim.odometry.rotation_bias_rad_per_rad",
                o.rotation_bias_rad_per_rad,
                -1.0,
                1.0,
            ),
            (
                "sim.odometry.heading_bias_rad_per_m",
                o.heading_bias_rad_per_m,
                -10.0,
                10.0,
            ),
            ("sim.detector.fov_deg", d.fov_deg, 0.0, 360.0),
            ("sim.detector.max_range_m", d.max_range_m, 1e-2, 1e4),
            ("sim.detector.p_near", d.p_near, 0.0, 1.0),
            ("sim.detector.p_far", d.p_far, 0.0, 1.0),
            ("sim.detector.range_sigma_m", d.range_sigma_m, 0.0, 100.0),
            (
                "sim.detector.range_sigma_per_m",
                d.range_sigma_per_m,
                0.0,
                100.0,
            ),
            (
                "sim.detector.bearing_sigma_deg",
                d.bearing_sigma_deg,
                0.0,
                180.0,
            ),
            (
                "sim.detector.bearing_sigma_deg_per_m",
                d.bearing_sigma_deg_per_m,
                0.0,
                180.0,
            ),
            (
                "sim.detector.misclassification_prob",
                d.misclassification_prob,
                0.0,
                1.0,
            ),
            (
                "sim.detector.false_positives_per_step",
                d.false_positives_per_step,
                0.0,
                1e3,
            ),
            (
                "sim.detector.attribute_drop_prob",
                d.attribute_drop_prob,
                0.0,
                1.0,
            ),
            (
                "sim.detector.false_positive_attribute_prob",
                d.false_positive_attribute_prob,
                0.0,
                1.0,
            ),
            ("sim.robot.max_slides", f64::from(r.max_slides), 0.0, 16.0),
        ];
        let g = &self.range;
        let p = &self.pose_sensor;
        let pose_checks = [
            ("sim.pose_sensor.sigma_xy_m", p.sigma_xy_m, 0.0, 100.0),
            (
                "sim.pose_sensor.sigma_theta_deg",
                p.sigma_theta_deg,
                0.0,
                180.0,
            ),
        ];
        let range_checks: [(&str, f64, f64, f64); 8] = [
            ("sim.range.fov_deg", g.fov_deg, 1.0, 360.0),
            ("sim.range.rays_per_degree", g.rays_per_degree, 0.01, 20.0),
            ("sim.range.min_range_m", g.min_range_m, 0.0, 1e3),
            ("sim.range.max_range_m", g.max_range_m, 0.1, 1e3),
            ("sim.range.range_sigma_m", g.range_sigma_m, 0.0, 10.0),
            ("sim.range.range_sigma_per_m", g.range_sigma_per_m, 0.0, 1.0),
            ("sim.range.dropout_prob", g.dropout_prob, 0.0, 1.0),
            ("sim.range.max_range_prob", g.max_range_prob, 0.0, 1.0),
        ];
        if g.min_range_m >= g.max_range_m {
            return Err(SimError::Config {
                key: "sim.range.min_range_m".into(),
                problem: format!(
                    "{} must be below sim.range.max_range_m ({})",
                    g.min_range_m, g.max_range_m
                ),
            });
        }
        if g.dropout_prob + g.max_range_prob > 1.0 {
            return Err(SimError::Config {
                key: "sim.range.max_range_prob".into(),
                problem: format!(
                    "{} plus sim.range.dropout_prob ({}) exceeds 1",
                    g.max_range_prob, g.dropout_prob
                ),
            });
        }
        for (key, value, lo, hi) in checks.into_iter().chain(range_checks).chain(pose_checks) {
            if !(value.is_finite() && value >= lo && value <= hi) {
                return Err(SimError::Config {
                    key: key.to_string(),
                    problem: format!("{value} is outside [{lo}, {hi}]"),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip() {
        let c = SimConfig::default();
        c.validate().unwrap();
        let text = serde_json::to_string(&c).unwrap();
        let back: SimConfig = serde_json::from_str(&text).unwrap();
        assert_eq!(back, c);
        // Missing keys take defaults; unknown keys are rejected.
        let partial: SimConfig = serde_json::from_str(r#"{"detector": {"fov_deg": 60}}"#).unwrap();
        assert_eq!(partial.detector.fov_deg, 60.0);
        assert_eq!(partial.robot, RobotConfig::default());
        assert!(serde_json::from_str::<SimConfig>(r#"{"detector": {"fov": 60}}"#).is_err());
    }

    #[test]
    fn overrides_by_dotted_key() {
        let sets = [
            "detector.fov_deg=120",
            "detector.mode=oracle",
            "robot.turn_deg=30",
        ]
        .map(|s| nlslam_config::Override::parse(s).unwrap());
        let c: SimConfig = nlslam_config::apply(&SimConfig::default(), &sets, &[]).unwrap();
        assert_eq!(c.detector.fov_deg, 120.0);
        assert_eq!(c.detector.mode, DetectorMode::Oracle);
        assert_eq!(c.robot.turn_deg, 30.0);
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        let mut c = SimConfig::default();
        c.detector.p_far = 1.5;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("sim.detector.p_far"), "{e}");
        let mut c = SimConfig::default();
        c.robot.radius_m = f64::NAN;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("sim.robot.radius_m"), "{e}");
    }

    /// Regression: a zero range made `detection_probability` 0/0 = NaN, and a NaN probability
    /// detected everything.
    #[test]
    fn zero_max_range_is_rejected() {
        let mut c = SimConfig::default();
        c.detector.max_range_m = 0.0;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("sim.detector.max_range_m"), "{e}");
    }

    #[test]
    fn noise_curves_interpolate() {
        let d = DetectorConfig::default();
        assert!((d.detection_probability(0.0) - 0.95).abs() < 1e-12);
        assert!((d.detection_probability(5.0) - 0.6).abs() < 1e-12);
        assert!((d.detection_probability(2.5) - 0.775).abs() < 1e-12);
        assert!((d.range_sigma_at(2.0) - 0.11).abs() < 1e-12);
        assert!((d.bearing_sigma_at(2.0) - 2f64.to_radians()).abs() < 1e-12);
    }
}
