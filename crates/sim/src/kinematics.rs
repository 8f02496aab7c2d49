//! SE(2) poses and closed-form unicycle kinematics.
//!
//! Frames: a [`Pose2`] is `T_world_robot`: the robot's position in the world frame (metres) and
//! its heading (radians, counter-clockwise from the world x axis, wrapped to `(-π, π]`). The
//! robot frame has x forward and y to the left.

use nalgebra::{Isometry2, Vector2};
pub use nlslam_geometry::wrap_angle;
use serde::{Deserialize, Serialize};

/// A planar pose `T_world_robot`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// Position x in the world frame, metres.
    pub x_m: f64,
    /// Position y in the world frame, metres.
    pub y_m: f64,
    /// Heading, radians, counter-clockwise from the world x axis, in `(-π, π]`.
    pub theta_rad: f64,
}

impl Pose2 {
    /// A pose from its parts; the heading is wrapped to `(-π, π]`.
    pub fn new(x_m: f64, y_m: f64, theta_rad: f64) -> Self {
        Pose2 {
            x_m,
            y_m,
            theta_rad: wrap_angle(theta_rad),
        }
    }

    /// The position `[x, y]`, metres.
    pub fn position(&self) -> [f64; 2] {
        [self.x_m, self.y_m]
    }

    /// As an nalgebra isometry.
    pub fn to_isometry(&self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x_m, self.y_m), self.theta_rad)
    }

    /// From an nalgebra isometry.
    pub fn from_isometry(iso: &Isometry2<f64>) -> Self {
        Pose2::new(
            iso.translation.vector.x,
            iso.translation.vector.y,
            iso.rotation.angle(),
        )
    }

    /// `T_self_other`: the pose of `other` expressed in the frame of `self`.
    pub fn between(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta_rad.sin_cos();
        let dx = other.x_m - self.x_m;
        let dy = other.y_m - self.y_m;
        Pose2::new(
            c * dx + s * dy,
            -s * dx + c * dy,
            other.theta_rad - self.theta_rad,
        )
    }

    /// `self ⊕ delta`: compose a motion `delta` given in the frame of `self`.
    pub fn compose(&self, delta: &Pose2) -> Pose2 {
        let (s, c) = self.theta_rad.sin_cos();
        Pose2::new(
            self.x_m + c * delta.x_m - s * delta.y_m,
            self.y_m + s * delta.x_m + c * delta.y_m,
            self.theta_rad + delta.theta_rad,
        )
    }
}

/// Closed-form unicycle motion in the robot frame: drive an arc of length `arc_m` while the
/// heading changes uniformly by `dtheta_rad`. Returns `T_before_after`.
///
/// The displacement is `arc·(sin Δθ / Δθ, (1 − cos Δθ) / Δθ)`, with its Taylor series for
/// `|Δθ| < 1e-6` (exact to rounding there). A pure turn is `arc_m = 0`.
pub fn unicycle_delta(arc_m: f64, dtheta_rad: f64) -> Pose2 {
    // Below this |Δθ| (radians) the series form is used: its truncation error is O(Δθ³).
    const SERIES_BELOW_RAD: f64 = 1e-6;
    let (fx, fy) = if dtheta_rad.abs() < SERIES_BELOW_RAD {
        (1.0 - dtheta_rad * dtheta_rad / 6.0, dtheta_rad / 2.0)
    } else {
        (
            dtheta_rad.sin() / dtheta_rad,
            (1.0 - dtheta_rad.cos()) / dtheta_rad,
        )
    };
    Pose2 {
        x_m: arc_m * fx,
        y_m: arc_m * fy,
        theta_rad: wrap_angle(dtheta_rad),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn between_inverts_compose() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let d = Pose2::new(0.3, 0.1, -1.2);
        let b = a.compose(&d);
        let back = a.between(&b);
        assert!((back.x_m - d.x_m).abs() < 1e-12);
        assert!((back.y_m - d.y_m).abs() < 1e-12);
        assert!((back.theta_rad - d.theta_rad).abs() < 1e-12);
        let iso = b.to_isometry();
        let b2 = Pose2::from_isometry(&iso);
        assert!((b2.x_m - b.x_m).abs() < 1e-12 && (b2.theta_rad - b.theta_rad).abs() < 1e-12);
    }

    /// The closed form agrees with integrating the unicycle in many tiny steps.
    #[test]
    fn unicycle_matches_numerical_integration() {
        for &(arc, dth) in &[
            (0.25, 0.0),
            (0.25, 0.3),
            (1.0, -2.0),
            (0.5, 1e-8),
            (0.0, 0.5),
        ] {
            let n = 100_000;
            let mut p = Pose2::default();
            for _ in 0..n {
                // Midpoint rule.
                let h = p.theta_rad + dth / n as f64 / 2.0;
                p.x_m += arc / n as f64 * h.cos();
                p.y_m += arc / n as f64 * h.sin();
                p.theta_rad += dth / n as f64;
            }
            let c = unicycle_delta(arc, dth);
            assert!((c.x_m - p.x_m).abs() < 1e-9, "{arc} {dth}: {c:?} vs {p:?}");
            assert!((c.y_m - p.y_m).abs() < 1e-9, "{arc} {dth}: {c:?} vs {p:?}");
            assert!((c.theta_rad - wrap_angle(p.theta_rad)).abs() < 1e-9);
        }
    }
}
