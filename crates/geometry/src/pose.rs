//! Planar poses `T_a_b` in SE(2).
//!
//! Frames: a [`Pose2`] `T_a_b` places frame `b` in frame `a`: the origin of `b` at
//! `(x_m, y_m)` in `a` (metres) and `b`'s x axis at `theta_rad` counter-clockwise from `a`'s
//! (radians). The pose the crates pass around is `T_world_robot`, with the robot frame's x axis
//! forward and y to the left.
//!
//! Rounding is part of the contract: [`Pose2::compose`] computes `(x + c·bx) − s·by` and
//! [`Pose2::between`] `c·dx + s·dy` (the order every crate used before the type was shared), so
//! the simulator, the navigation layer and the baselines get the same bits.

use crate::wrap_angle;
use nalgebra::{Isometry2, Vector2};
use serde::{Deserialize, Serialize};

/// A planar pose `T_a_b`; in JSON `[x_m, y_m, theta_rad]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(from = "[f64; 3]", into = "[f64; 3]")]
pub struct Pose2 {
    /// Position x of frame `b`'s origin in frame `a`, metres.
    pub x_m: f64,
    /// Position y of frame `b`'s origin in frame `a`, metres.
    pub y_m: f64,
    /// Heading of `b`'s x axis, radians, counter-clockwise from `a`'s; `(−π, π]` for every pose
    /// made by [`Pose2::new`] or an operation (a pose read from `[x, y, θ]` keeps its θ).
    pub theta_rad: f64,
}

impl Pose2 {
    /// The identity pose (`b` = `a`).
    pub const IDENTITY: Pose2 = Pose2 {
        x_m: 0.0,
        y_m: 0.0,
        theta_rad: 0.0,
    };

    /// A pose from its parts; the heading is wrapped to `(−π, π]` (unchanged, bit for bit, when
    /// already in it).
    pub fn new(x_m: f64, y_m: f64, theta_rad: f64) -> Self {
        Pose2 {
            x_m,
            y_m,
            theta_rad: wrap_angle(theta_rad),
        }
    }

    /// `[x_m, y_m, theta_rad]`, as written to files.
    pub const fn to_array(self) -> [f64; 3] {
        [self.x_m, self.y_m, self.theta_rad]
    }

    /// The position `[x_m, y_m]`.
    pub const fn position(&self) -> [f64; 2] {
        [self.x_m, self.y_m]
    }

    /// Whether all three parts are finite.
    pub fn is_finite(&self) -> bool {
        self.x_m.is_finite() && self.y_m.is_finite() && self.theta_rad.is_finite()
    }

    /// `T_a_c = T_a_b ⊕ T_b_c`: compose a motion `delta` given in the frame of `self`.
    pub fn compose(&self, delta: &Pose2) -> Pose2 {
        let (s, c) = self.theta_rad.sin_cos();
        Pose2::new(
            self.x_m + c * delta.x_m - s * delta.y_m,
            self.y_m + s * delta.x_m + c * delta.y_m,
            self.theta_rad + delta.theta_rad,
        )
    }

    /// `T_b_c = T_a_b⁻¹ ⊕ T_a_c`: the pose `other` (in frame `a`) expressed in the frame of
    /// `self`.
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

    /// A point `p_b` (frame `b`, metres) in frame `a`: `T_a_b · p_b`.
    pub fn transform_point(&self, p: [f64; 2]) -> [f64; 2] {
        let q = self.compose(&Pose2::new(p[0], p[1], 0.0));
        [q.x_m, q.y_m]
    }

    /// A point `p_a` (frame `a`, metres) in frame `b`: `T_a_b⁻¹ · p_a`.
    pub fn inverse_transform_point(&self, p: [f64; 2]) -> [f64; 2] {
        let q = self.between(&Pose2::new(p[0], p[1], 0.0));
        [q.x_m, q.y_m]
    }

    /// As an nalgebra isometry (parry's and rapier's pose type).
    pub fn to_isometry(&self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x_m, self.y_m), self.theta_rad)
    }

    /// From an nalgebra isometry; the heading is the rotation's angle, wrapped.
    pub fn from_isometry(iso: &Isometry2<f64>) -> Self {
        Pose2::new(
            iso.translation.vector.x,
            iso.translation.vector.y,
            iso.rotation.angle(),
        )
    }
}

/// `[x_m, y_m, theta_rad]` as they are (the heading is not wrapped, so a pose read from a file
/// keeps its bits).
impl From<[f64; 3]> for Pose2 {
    fn from([x_m, y_m, theta_rad]: [f64; 3]) -> Self {
        Pose2 {
            x_m,
            y_m,
            theta_rad,
        }
    }
}

impl From<Pose2> for [f64; 3] {
    fn from(p: Pose2) -> Self {
        p.to_array()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Pose2, b: Pose2) -> bool {
        (a.x_m - b.x_m).abs() < 1e-12
            && (a.y_m - b.y_m).abs() < 1e-12
            && wrap_angle(a.theta_rad - b.theta_rad).abs() < 1e-12
    }

    #[test]
    fn between_inverts_compose() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let d = Pose2::new(0.3, 0.1, -1.2);
        let b = a.compose(&d);
        assert!(close(a.between(&b), d));
        let b2 = Pose2::from_isometry(&b.to_isometry());
        assert!(close(b2, b));
    }

    #[test]
    fn compose_agrees_with_the_isometry_product() {
        let a = Pose2::new(-3.0, 0.5, 2.9);
        let d = Pose2::new(0.25, -0.4, 0.6);
        let iso = a.to_isometry() * d.to_isometry();
        assert!(close(a.compose(&d), Pose2::from_isometry(&iso)));
        let p = [0.7, -1.1];
        let q = iso * nalgebra::Point2::new(p[0], p[1]);
        let t = a.compose(&d).transform_point(p);
        assert!((t[0] - q.x).abs() < 1e-12 && (t[1] - q.y).abs() < 1e-12);
        let back = a.compose(&d).inverse_transform_point(t);
        assert!((back[0] - p[0]).abs() < 1e-12 && (back[1] - p[1]).abs() < 1e-12);
    }

    #[test]
    fn the_heading_of_an_operation_is_wrapped() {
        let a = Pose2::new(0.0, 0.0, 3.0);
        let c = a.compose(&Pose2::new(0.0, 0.0, 0.5));
        assert!(c.theta_rad > -std::f64::consts::PI && c.theta_rad <= std::f64::consts::PI);
        assert!((c.theta_rad - (3.5 - std::f64::consts::TAU)).abs() < 1e-12);
    }

    /// Serialised as the `[x, y, θ]` of every file the crates write, read back bit for bit
    /// (a heading outside `(−π, π]` in a file is kept as written).
    #[test]
    fn json_is_a_three_element_array_read_back_bit_for_bit() {
        let p = Pose2::new(1.25, -0.1, 0.1 + 0.2);
        let s = serde_json::to_string(&p).unwrap();
        assert_eq!(s, serde_json::to_string(&[1.25, -0.1, 0.1 + 0.2]).unwrap());
        let q: Pose2 = serde_json::from_str(&s).unwrap();
        assert_eq!(
            q.to_array().map(f64::to_bits),
            p.to_array().map(f64::to_bits)
        );
        let r: Pose2 = serde_json::from_str("[0.0, 0.0, 7.0]").unwrap();
        assert_eq!(r.theta_rad, 7.0);
        assert!(serde_json::from_str::<Pose2>("[1.0, 2.0]").is_err());
    }
}
