//! Odometry model: the noisy relative motion the robot reports (see [`OdometryConfig`] for the
//! four-α model and the biases).

use crate::config::OdometryConfig;
use crate::interface::Odometry;
use crate::kinematics::{Pose2, wrap_angle};
use nlslam_seed::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Below this translation (metres) a motion counts as a pure rotation: `rot1` is then
/// undefined and taken as 0, the whole turn being `rot2`.
const PURE_ROTATION_BELOW_M: f64 = 1e-9;

/// The motion `T_prev_curr` split into `(rot1, trans, rot2)` (radians, metres, radians).
pub fn decompose(delta: &Pose2) -> (f64, f64, f64) {
    let trans = delta.x_m.hypot(delta.y_m);
    let rot1 = if trans < PURE_ROTATION_BELOW_M {
        0.0
    } else {
        delta.y_m.atan2(delta.x_m)
    };
    (rot1, trans, wrap_angle(delta.theta_rad - rot1))
}

/// The odometry sensor model.
#[derive(Debug, Clone)]
pub struct OdometryModel {
    config: OdometryConfig,
}

impl OdometryModel {
    /// The model with the given noise parameters.
    pub fn new(config: &OdometryConfig) -> Self {
        OdometryModel {
            config: config.clone(),
        }
    }

    /// Report the true relative motion `truth` (`T_prev_curr`, robot frame at the previous
    /// pose) with noise and bias, drawing three normals from `rng` (always three, so the
    /// stream stays aligned).
    pub fn measure(&self, truth: &Pose2, rng: &mut Rng) -> Odometry {
        let c = &self.config;
        let (rot1, trans, rot2) = decompose(truth);
        let n: [f64; 3] = [
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
        ];
        let sd_rot1 = (c.alpha1 * rot1 * rot1 + c.alpha2 * trans * trans).sqrt();
        let sd_trans = (c.alpha3 * trans * trans + c.alpha4 * (rot1 * rot1 + rot2 * rot2)).sqrt();
        let sd_rot2 = (c.alpha1 * rot2 * rot2 + c.alpha2 * trans * trans).sqrt();
        let rb = 1.0 + c.rotation_bias_rad_per_rad;
        let r1 = rot1 * rb + sd_rot1 * n[0];
        let t = trans * (1.0 + c.translation_bias_m_per_m) + sd_trans * n[1];
        let r2 = rot2 * rb + c.heading_bias_rad_per_m * trans + sd_rot2 * n[2];
        let (s1, c1) = r1.sin_cos();
        Odometry {
            dx_m: t * c1,
            dy_m: t * s1,
            dtheta_rad: wrap_angle(r1 + r2),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nlslam_seed::{Purpose, Stream};

    fn stats(xs: &[f64]) -> (f64, f64) {
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, v.sqrt())
    }

    #[test]
    fn decompose_round_trip() {
        let d = Pose2::new(0.2, 0.05, 0.3);
        let (r1, t, r2) = decompose(&d);
        assert!((t * r1.cos() - 0.2).abs() < 1e-12 && (t * r1.sin() - 0.05).abs() < 1e-12);
        assert!((r1 + r2 - 0.3).abs() < 1e-12);
        assert_eq!(decompose(&Pose2::new(0.0, 0.0, -0.2)), (0.0, 0.0, -0.2));
    }

    #[test]
    fn noiseless_model_reports_truth() {
        let m = OdometryModel::new(&OdometryConfig {
            alpha1: 0.0,
            alpha2: 0.0,
            alpha3: 0.0,
            alpha4: 0.0,
            ..OdometryConfig::default()
        });
        let mut rng = Stream::new(1, "o", Purpose::Odometry);
        let d = Pose2::new(0.24, -0.02, 0.01);
        let o = m.measure(&d, &mut rng);
        assert!((o.dx_m - d.x_m).abs() < 1e-12 && (o.dy_m - d.y_m).abs() < 1e-12);
        assert!((o.dtheta_rad - d.theta_rad).abs() < 1e-12);
    }

    /// Empirical σ of the reported distance and turn match the α model.
    #[test]
    fn alpha_model_statistics() {
        let cfg = OdometryConfig {
            alpha1: 0.01,
            alpha2: 0.04,
            alpha3: 0.01,
            alpha4: 0.0,
            ..OdometryConfig::default()
        };
        let m = OdometryModel::new(&cfg);
        let mut rng = Stream::new(5, "alpha", Purpose::Odometry);
        let n = 20_000;
        // Straight forward 0.25 m: σ_trans = 0.1·0.25; heading σ² = σ²_rot1 + σ²_rot2 = 2·α2·t².
        let fwd = Pose2::new(0.25, 0.0, 0.0);
        let (mut ts, mut hs) = (Vec::new(), Vec::new());
        for _ in 0..n {
            let o = m.measure(&fwd, &mut rng);
            ts.push(o.dx_m.hypot(o.dy_m));
            hs.push(o.dtheta_rad);
        }
        let (mt, st) = stats(&ts);
        let (mh, sh) = stats(&hs);
        assert!((mt - 0.25).abs() < 0.001, "{mt}");
        assert!((st / 0.025 - 1.0).abs() < 0.03, "{st}");
        assert!(mh.abs() < 0.002, "{mh}");
        let want = (2.0 * 0.04 * 0.0625f64).sqrt();
        assert!((sh / want - 1.0).abs() < 0.03, "{sh} vs {want}");
        // Pure turn of 15°: σ = sqrt(α1)·|turn|.
        let turn = Pose2::new(0.0, 0.0, 15f64.to_radians());
        let hs: Vec<f64> = (0..n)
            .map(|_| m.measure(&turn, &mut rng).dtheta_rad)
            .collect();
        let (mh, sh) = stats(&hs);
        assert!((mh - 15f64.to_radians()).abs() < 0.001, "{mh}");
        assert!((sh / (0.1 * 15f64.to_radians()) - 1.0).abs() < 0.03, "{sh}");
    }

    #[test]
    fn biases_shift_the_mean() {
        let cfg = OdometryConfig {
            translation_bias_m_per_m: 0.1,
            rotation_bias_rad_per_rad: -0.2,
            heading_bias_rad_per_m: 0.04,
            ..OdometryConfig::default()
        };
        let m = OdometryModel::new(&cfg);
        let mut rng = Stream::new(6, "bias", Purpose::Odometry);
        let n = 20_000;
        let fwd = Pose2::new(0.25, 0.0, 0.0);
        let (mut t, mut h) = (0.0, 0.0);
        for _ in 0..n {
            let o = m.measure(&fwd, &mut rng);
            t += o.dx_m.hypot(o.dy_m);
            h += o.dtheta_rad;
        }
        assert!((t / n as f64 - 0.275).abs() < 0.001);
        assert!((h / n as f64 - 0.01).abs() < 0.001);
        let turn = Pose2::new(0.0, 0.0, 0.5);
        let h: f64 = (0..n).map(|_| m.measure(&turn, &mut rng).dtheta_rad).sum();
        assert!((h / n as f64 - 0.4).abs() < 0.002);
    }
}
