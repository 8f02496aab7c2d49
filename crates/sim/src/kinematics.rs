//! Closed-form unicycle kinematics.
//!
//! Frames: the robot's pose is a [`Pose2`] `T_world_robot` (the shared pose type of
//! `nlslam-geometry`): its position in the world frame (metres) and its heading (radians,
//! counter-clockwise from the world x axis, wrapped to `(-π, π]`). The robot frame has x forward
//! and y to the left.

pub use nlslam_geometry::{Pose2, wrap_angle};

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
