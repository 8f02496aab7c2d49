//! The range sensor: a depth-camera-like fan of rays (default) or a 360° lidar, cast against the
//! same geometry the robot collides with (walls and blocking objects; objects that do not block
//! motion, such as rugs, return nothing).
//!
//! A [`RangeScan`] follows the ROS `sensor_msgs/LaserScan` layout: ray `k` points at
//! `angle_min_rad + k·angle_increment_rad`, counter-clockwise from the robot's forward axis, and
//! originates at the robot centre. Each reading is one of
//!
//! - `Some(r)` with `r < max_range_m`: a return at range `r` (metres, noisy);
//! - `Some(max_range_m)`: a max-range reading, nothing returned within range (the ray is free up
//!   to `max_range_m`), or a spurious max-range reading (`max_range_prob`);
//! - `None`: a dropout, no information along that ray (`dropout_prob`).
//!
//! Noise model ([`RangeSensorConfig`]): with true range `t`, a return reads
//! `clamp(t + (σ0 + σ1·t)·n, min_range_m, max_range_m)`, `n ~ N(0, 1)`. Every ray consumes exactly
//! two draws (one uniform, one normal) from the [`nlslam_seed::Purpose::RangeSensor`] stream,
//! whatever it reads, so the stream stays aligned across configurations of the same ray count.

use crate::config::{RangeMode, RangeSensorConfig};
use crate::geometry::Geometry;
use crate::kinematics::Pose2;
use nlslam_seed::Rng;
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// One scan of the range sensor, in the robot frame at the time of the observation.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RangeScan {
    /// Bearing of the first ray, radians, counter-clockwise from the robot's forward axis.
    pub angle_min_rad: f64,
    /// Angle between consecutive rays, radians.
    pub angle_increment_rad: f64,
    /// The sensor's maximum range, metres: a reading equal to it means "nothing within range".
    pub max_range_m: f64,
    /// One reading per ray (see the module docs): `None` is a dropout.
    pub ranges_m: Vec<Option<f64>>,
}

impl RangeScan {
    /// Bearing of ray `k`, radians (robot frame).
    pub fn bearing_rad(&self, k: usize) -> f64 {
        self.angle_min_rad + k as f64 * self.angle_increment_rad
    }

    /// Whether a reading is a return (an obstacle at that range) rather than a max-range reading.
    pub fn is_return(&self, range_m: f64) -> bool {
        range_m < self.max_range_m
    }
}

/// The range sensor model (configuration with derived ray directions).
#[derive(Debug, Clone)]
pub struct RangeSensor {
    config: RangeSensorConfig,
    angle_min_rad: f64,
    angle_increment_rad: f64,
    rays: usize,
}

impl RangeSensor {
    /// A sensor with the given configuration (assumed valid: [`crate::SimConfig::validate`]).
    pub fn new(config: &RangeSensorConfig) -> Self {
        let (angle_min_rad, angle_increment_rad, rays) = config.ray_layout();
        RangeSensor {
            config: config.clone(),
            angle_min_rad,
            angle_increment_rad,
            rays,
        }
    }

    /// Number of rays per scan (0 when the sensor is off).
    pub fn rays(&self) -> usize {
        self.rays
    }

    /// Noise-free ranges from `pose`: the distance along each ray to the first wall or blocking
    /// object, `max_range_m` when there is none within range.
    pub fn ground_truth<G: Geometry + ?Sized>(&self, geometry: &G, pose: &Pose2) -> Vec<f64> {
        let max = self.config.max_range_m;
        (0..self.rays)
            .map(|k| {
                let a = pose.theta_rad + self.angle_min_rad + k as f64 * self.angle_increment_rad;
                let (s, c) = a.sin_cos();
                geometry
                    .ray_distance(pose.position(), [c, s], max)
                    .map_or(max, |d| d.min(max))
            })
            .collect()
    }

    /// One noisy scan from `pose`, drawing from the range-sensor stream `rng`.
    pub fn scan<G: Geometry + ?Sized>(
        &self,
        geometry: &G,
        pose: &Pose2,
        rng: &mut Rng,
    ) -> RangeScan {
        let c = &self.config;
        let max = c.max_range_m;
        let ranges_m = self
            .ground_truth(geometry, pose)
            .into_iter()
            .map(|t| {
                let u: f64 = rng.random();
                let n: f64 = StandardNormal.sample(rng);
                if u < c.dropout_prob {
                    None
                } else if u < c.dropout_prob + c.max_range_prob || t >= max {
                    Some(max)
                } else {
                    let sigma = c.range_sigma_m + c.range_sigma_per_m * t;
                    Some((t + sigma * n).clamp(c.min_range_m, max))
                }
            })
            .collect();
        RangeScan {
            angle_min_rad: self.angle_min_rad,
            angle_increment_rad: self.angle_increment_rad,
            max_range_m: max,
            ranges_m,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &RangeSensorConfig {
        &self.config
    }
}

impl RangeSensorConfig {
    /// `(angle_min_rad, angle_increment_rad, rays)`: a fan spans `±fov_deg/2` with both edge
    /// rays included (`round(fov·rays_per_degree) + 1` rays); a lidar spans the full circle
    /// from −180° without repeating it (`round(360·rays_per_degree)` rays).
    pub fn ray_layout(&self) -> (f64, f64, usize) {
        match self.mode {
            RangeMode::Off => (0.0, 0.0, 0),
            RangeMode::Fan => {
                let gaps = (self.fov_deg * self.rays_per_degree).round().max(1.0);
                let fov = self.fov_deg.to_radians();
                (-fov / 2.0, fov / gaps, gaps as usize + 1)
            }
            RangeMode::Lidar => {
                let n = (360.0 * self.rays_per_degree).round().max(1.0);
                (-std::f64::consts::PI, std::f64::consts::TAU / n, n as usize)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_fan_has_a_ray_per_degree_and_both_edges() {
        let (a0, da, n) = RangeSensorConfig::default().ray_layout();
        assert_eq!(n, 91);
        assert!((a0 + 45f64.to_radians()).abs() < 1e-12);
        assert!((da - 1f64.to_radians()).abs() < 1e-12);
        let lidar = RangeSensorConfig {
            mode: RangeMode::Lidar,
            ..RangeSensorConfig::default()
        };
        let (a0, da, n) = lidar.ray_layout();
        assert_eq!(n, 360);
        assert!(
            (a0 + std::f64::consts::PI).abs() < 1e-12 && (da - 1f64.to_radians()).abs() < 1e-12
        );
    }
}
