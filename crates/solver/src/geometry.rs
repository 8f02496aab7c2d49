//! SE(2) poses and R² points, with the retraction and local coordinates the solver uses.
//!
//! A [`Pose2`] `T_world_body = (t, θ)` maps body-frame points to the world frame:
//! `p_world = R(θ) p_body + t`. Composition `a * b` is `(t_a + R(θ_a) t_b, θ_a + θ_b)`.
//!
//! **Retraction** (what the PyPI build of GTSAM 4.3 uses for `Pose2`, checked numerically):
//! the exponential map on the right, `x ⊕ δ = x · Exp(δ)` for a tangent vector
//! `δ = (v_x, v_y, ω)` in the body frame, and `local(a, b) = Log(a⁻¹ b)` with the angle in
//! (−π, π]. `Exp(v, ω) = (V(ω) v, ω)` with `V(ω) = [[sin ω/ω, −(1−cos ω)/ω], [(1−cos ω)/ω, sin ω/ω]]`.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// A point in R² (metres).
pub type Point2 = Vector2<f64>;

/// Wraps an angle (rad) to (−π, π] (the workspace's one `wrap_angle`, re-exported so that the
/// solver can be used on its own).
pub use nlslam_geometry::wrap_angle;

/// 2×2 rotation matrix `R(θ)` (θ in rad).
pub fn rot(theta: f64) -> Matrix2<f64> {
    let (s, c) = theta.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// A rigid transform in SE(2): translation `(x, y)` in metres and heading `theta` in radians.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Pose2 {
    /// x translation (m).
    pub x: f64,
    /// y translation (m).
    pub y: f64,
    /// heading (rad), kept in (−π, π] by the constructors.
    pub theta: f64,
}

impl Pose2 {
    /// A pose from `x`, `y` (m) and `theta` (rad, wrapped to (−π, π]).
    pub fn new(x: f64, y: f64, theta: f64) -> Pose2 {
        Pose2 {
            x,
            y,
            theta: wrap_angle(theta),
        }
    }
    /// The identity transform.
    pub fn identity() -> Pose2 {
        Pose2::default()
    }
    /// Translation (m).
    pub fn translation(&self) -> Point2 {
        Point2::new(self.x, self.y)
    }
    /// Rotation matrix `R(θ)`.
    pub fn rotation(&self) -> Matrix2<f64> {
        rot(self.theta)
    }
    /// `[x, y, θ]`.
    pub fn to_vector(&self) -> Vector3<f64> {
        Vector3::new(self.x, self.y, self.theta)
    }
    /// Composition `self * other`.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let t = self.translation() + self.rotation() * other.translation();
        Pose2::new(t.x, t.y, self.theta + other.theta)
    }
    /// Inverse transform.
    pub fn inverse(&self) -> Pose2 {
        let t = -(self.rotation().transpose() * self.translation());
        Pose2::new(t.x, t.y, -self.theta)
    }
    /// `self⁻¹ * other`: `other` expressed in the frame of `self`.
    pub fn between(&self, other: &Pose2) -> Pose2 {
        let rt = self.rotation().transpose();
        let t = rt * (other.translation() - self.translation());
        Pose2::new(t.x, t.y, other.theta - self.theta)
    }
    /// Maps a body-frame point to the world frame: `R p + t`.
    pub fn transform_from(&self, p: &Point2) -> Point2 {
        self.rotation() * p + self.translation()
    }
    /// Maps a world-frame point into the body frame: `Rᵀ (p − t)`.
    pub fn transform_to(&self, p: &Point2) -> Point2 {
        self.rotation().transpose() * (p - self.translation())
    }
    /// Retraction `self ⊕ δ = self · Exp(δ)` (see the module docs).
    pub fn retract(&self, d: &Vector3<f64>) -> Pose2 {
        self.compose(&Pose2::exp(d))
    }
    /// Local coordinates `Log(self⁻¹ other)` (inverse of [`Pose2::retract`]).
    pub fn local(&self, other: &Pose2) -> Vector3<f64> {
        self.between(other).log()
    }
    /// Exponential map of `(v_x, v_y, ω)`.
    pub fn exp(d: &Vector3<f64>) -> Pose2 {
        let (a, b) = v_coeffs(d.z);
        Pose2::new(a * d.x - b * d.y, b * d.x + a * d.y, d.z)
    }
    /// Logarithm map: `(V(θ)⁻¹ t, θ)`.
    pub fn log(&self) -> Vector3<f64> {
        let (s, c) = sin_cos_unless_small(self.theta);
        self.log_sc(s, c)
    }
    /// [`Pose2::log`] given `(sin θ, cos θ)` (ignored below the small-angle threshold), so a
    /// caller that also needs [`right_jacobian_inv_sc`] evaluates the trigonometry once.
    pub(crate) fn log_sc(&self, s: f64, c: f64) -> Vector3<f64> {
        let (a, b) = v_coeffs_sc(self.theta, s, c);
        let den = a * a + b * b;
        Vector3::new(
            (a * self.x + b * self.y) / den,
            (-b * self.x + a * self.y) / den,
            self.theta,
        )
    }
    /// Adjoint map `Ad_T = [[R, (y, −x)ᵀ], [0, 0, 1]]` (tangent order v_x, v_y, ω).
    pub fn adjoint(&self) -> Matrix3<f64> {
        let (s, c) = self.theta.sin_cos();
        Matrix3::new(c, -s, self.y, s, c, -self.x, 0.0, 0.0, 1.0)
    }
}

/// `V(ω) = a I + b [[0, −1], [1, 0]]` with `a = sin ω / ω`, `b = (1 − cos ω) / ω`.
fn v_coeffs(w: f64) -> (f64, f64) {
    let (s, c) = sin_cos_unless_small(w);
    v_coeffs_sc(w, s, c)
}

/// [`v_coeffs`] given `(sin ω, cos ω)`; below [`SMALL_ANGLE`] the series is used and `s`, `c`
/// are ignored.
fn v_coeffs_sc(w: f64, s: f64, c: f64) -> (f64, f64) {
    if w.abs() < SMALL_ANGLE {
        let w2 = w * w;
        (1.0 - w2 / 6.0, w / 2.0 - w * w2 / 24.0)
    } else {
        (s / w, (1.0 - c) / w)
    }
}

/// `(sin w, cos w)`, or `(0, 1)` below [`SMALL_ANGLE`] where the series forms need neither.
pub(crate) fn sin_cos_unless_small(w: f64) -> (f64, f64) {
    if w.abs() < SMALL_ANGLE {
        (0.0, 1.0)
    } else {
        w.sin_cos()
    }
}

/// Below this angle (rad) the series forms of `V(ω)` and `J_r` are used.
const SMALL_ANGLE: f64 = 1e-5;

/// Right Jacobian of SE(2)'s exponential map: `Exp(ξ + δ) ≈ Exp(ξ) Exp(J_r(ξ) δ)`.
pub fn right_jacobian(xi: &Vector3<f64>) -> Matrix3<f64> {
    let (s, c) = sin_cos_unless_small(xi.z);
    right_jacobian_sc(xi, s, c)
}

/// [`right_jacobian`] given `(sin ξ_θ, cos ξ_θ)` (ignored below the small-angle threshold).
fn right_jacobian_sc(xi: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let (v0, v1, w) = (xi.x, xi.y, xi.z);
    if w.abs() < SMALL_ANGLE {
        Matrix3::new(
            1.0 - w * w / 6.0,
            w / 2.0,
            -v1 / 2.0 + v0 * w / 6.0,
            -w / 2.0,
            1.0 - w * w / 6.0,
            v0 / 2.0 + v1 * w / 6.0,
            0.0,
            0.0,
            1.0,
        )
    } else {
        let w2 = w * w;
        Matrix3::new(
            s / w,
            (1.0 - c) / w,
            (w * v0 - v1 + v1 * c - v0 * s) / w2,
            (c - 1.0) / w,
            s / w,
            (v0 + w * v1 - v0 * c - v1 * s) / w2,
            0.0,
            0.0,
            1.0,
        )
    }
}

/// Inverse of [`right_jacobian`]: `Log(Exp(ξ) Exp(δ)) ≈ ξ + J_r⁻¹(ξ) δ`.
pub fn right_jacobian_inv(xi: &Vector3<f64>) -> Matrix3<f64> {
    let (s, c) = sin_cos_unless_small(xi.z);
    right_jacobian_inv_sc(xi, s, c)
}

/// [`right_jacobian_inv`] given `(sin ξ_θ, cos ξ_θ)` (ignored below the small-angle threshold).
pub(crate) fn right_jacobian_inv_sc(xi: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    // J_r = [[A, b], [0, 1]] ⇒ J_r⁻¹ = [[A⁻¹, −A⁻¹ b], [0, 1]]
    let j = right_jacobian_sc(xi, s, c);
    let a = nalgebra::Matrix2::new(j[(0, 0)], j[(0, 1)], j[(1, 0)], j[(1, 1)]);
    let det = a.determinant();
    let ai = nalgebra::Matrix2::new(a[(1, 1)], -a[(0, 1)], -a[(1, 0)], a[(0, 0)]) / det;
    let b = ai * nalgebra::Vector2::new(j[(0, 2)], j[(1, 2)]);
    Matrix3::new(
        ai[(0, 0)],
        ai[(0, 1)],
        -b.x,
        ai[(1, 0)],
        ai[(1, 1)],
        -b.y,
        0.0,
        0.0,
        1.0,
    )
}

impl Pose2 {
    /// True when all components are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

/// The workspace's boundary pose (`T_a_b` of `nlslam-geometry`) as a solver variable; the heading
/// is wrapped, as by [`Pose2::new`].
impl From<nlslam_geometry::Pose2> for Pose2 {
    fn from(p: nlslam_geometry::Pose2) -> Self {
        Pose2::new(p.x_m, p.y_m, p.theta_rad)
    }
}

/// A solver pose as the workspace's boundary pose, bit for bit.
impl From<Pose2> for nlslam_geometry::Pose2 {
    fn from(p: Pose2) -> Self {
        nlslam_geometry::Pose2 {
            x_m: p.x,
            y_m: p.y,
            theta_rad: p.theta,
        }
    }
}
