//! Factors: measurement models on one or two variables, with analytic Jacobians.
//!
//! Every factor has a residual `r(x)` (unwhitened, in the measurement's units), a
//! [`Gaussian`] noise model with square-root information `R`, and an optional
//! [`RobustKernel`]. Its error is `0.5 ‖R r‖²` (or `ρ(‖R r‖)` when robust). Jacobians are taken
//! with respect to the tangent vectors of the retraction (see [`crate::geometry`]):
//! `J = ∂ r(x ⊕ δ) / ∂δ` at `δ = 0`.
//!
//! | factor | variables | residual `r` |
//! |---|---|---|
//! | [`Measurement::PriorPose2`] `m` | pose `x` | `Log(m⁻¹ x)` |
//! | [`Measurement::PriorPoint2`] `m` | point `l` | `l − m` |
//! | [`Measurement::BetweenPose2`] `m` | poses `a, b` | `Log(m⁻¹ a⁻¹ b)` |
//! | [`Measurement::PosePoint`] `z` | pose `x`, point `l` | `R(θ)ᵀ (l − t) − z` |
//! | [`Measurement::RangeBearing`] `(β, ρ)` | pose `x`, point `l` | `[wrap(atan2(q) − β), ‖q‖ − ρ]`, `q = R(θ)ᵀ(l − t)` |
//! | [`Measurement::WaypointLandmark`] `μ` | waypoint `w`, landmark `l` | `R(θ_w)ᵀ (l − t_w) − μ` |

use crate::error::SolverError;
use crate::geometry::{Point2, Pose2, right_jacobian_inv, wrap_angle};
use crate::key::Key;
use crate::noise::{Gaussian, RobustKernel};
use crate::values::Variable;
use nalgebra::{Matrix2, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// What a factor measures (its kind and measured value).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Measurement {
    /// Prior on an SE(2) variable (world frame).
    PriorPose2(Pose2),
    /// Prior on an R² variable (world frame, m).
    PriorPoint2 {
        /// x (m).
        x: f64,
        /// y (m).
        y: f64,
    },
    /// Relative pose `a⁻¹ b` (odometry, loop closure, inter-waypoint transition).
    BetweenPose2(Pose2),
    /// Landmark position in the pose's body frame (m), e.g. a detection converted to x, y.
    PosePoint {
        /// x in the body frame (m, forward).
        x: f64,
        /// y in the body frame (m, left).
        y: f64,
    },
    /// Bearing (rad, counter-clockwise from the body x axis) and range (m) to a landmark.
    RangeBearing {
        /// Bearing (rad).
        bearing_rad: f64,
        /// Range (m).
        range_m: f64,
    },
    /// Language-inferred relation: the landmark lies at a mean offset in the waypoint's frame
    /// (m), with the factor's covariance ("the chair is 1 m to the left of waypoint 3").
    WaypointLandmark {
        /// Mean offset x in the waypoint frame (m).
        x: f64,
        /// Mean offset y in the waypoint frame (m).
        y: f64,
    },
}

/// The type a factor needs at each of its variable slots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    /// SE(2).
    Pose2,
    /// R².
    Point2,
}

impl VarType {
    /// Name for error messages.
    pub fn name(self) -> &'static str {
        match self {
            VarType::Pose2 => "SE(2)",
            VarType::Point2 => "R2",
        }
    }
    /// Tangent dimension.
    pub fn dim(self) -> usize {
        match self {
            VarType::Pose2 => 3,
            VarType::Point2 => 2,
        }
    }
}

impl Measurement {
    /// Short name of the kind.
    pub fn kind(&self) -> &'static str {
        match self {
            Measurement::PriorPose2(_) => "prior_pose2",
            Measurement::PriorPoint2 { .. } => "prior_point2",
            Measurement::BetweenPose2(_) => "between_pose2",
            Measurement::PosePoint { .. } => "pose_point",
            Measurement::RangeBearing { .. } => "range_bearing",
            Measurement::WaypointLandmark { .. } => "waypoint_landmark",
        }
    }
    /// Residual dimension.
    pub fn dim(&self) -> usize {
        match self {
            Measurement::PriorPose2(_) | Measurement::BetweenPose2(_) => 3,
            _ => 2,
        }
    }
    /// Variable types the factor connects (1 or 2).
    pub fn var_types(&self) -> &'static [VarType] {
        match self {
            Measurement::PriorPose2(_) => &[VarType::Pose2],
            Measurement::PriorPoint2 { .. } => &[VarType::Point2],
            Measurement::BetweenPose2(_) => &[VarType::Pose2, VarType::Pose2],
            Measurement::PosePoint { .. }
            | Measurement::RangeBearing { .. }
            | Measurement::WaypointLandmark { .. } => &[VarType::Pose2, VarType::Point2],
        }
    }
    fn is_finite(&self) -> bool {
        match self {
            Measurement::PriorPose2(p) | Measurement::BetweenPose2(p) => p.is_finite(),
            Measurement::PriorPoint2 { x, y }
            | Measurement::PosePoint { x, y }
            | Measurement::WaypointLandmark { x, y } => x.is_finite() && y.is_finite(),
            Measurement::RangeBearing {
                bearing_rad,
                range_m,
            } => bearing_rad.is_finite() && range_m.is_finite(),
        }
    }
}

/// A factor: a measurement on one or two keyed variables with a noise model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Factor {
    keys: [Key; 2],
    /// The measurement.
    pub measurement: Measurement,
    /// Noise model of the residual.
    pub noise: Gaussian,
    /// Robust kernel (default: none).
    #[serde(default)]
    pub robust: RobustKernel,
}

/// Residual and Jacobians of a factor at a linearisation point, padded to 3×3.
/// Rows beyond `dim` and columns beyond each variable's dimension are zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linearization {
    /// Residual (whitened if produced by [`Factor::linearize_whitened`]).
    pub r: Vector3<f64>,
    /// Jacobian with respect to each variable (the second is zero for unary factors).
    pub j: [Matrix3<f64>; 2],
}

impl Factor {
    fn new(keys: [Key; 2], measurement: Measurement, noise: Gaussian) -> Factor {
        Factor {
            keys,
            measurement,
            noise,
            robust: RobustKernel::None,
        }
    }
    /// Prior on pose `key` at `pose` (noise order x, y, θ).
    pub fn prior_pose2(key: Key, pose: Pose2, noise: Gaussian) -> Factor {
        Factor::new([key, key], Measurement::PriorPose2(pose), noise)
    }
    /// Prior on point `key` at `p`.
    pub fn prior_point2(key: Key, p: Point2, noise: Gaussian) -> Factor {
        Factor::new(
            [key, key],
            Measurement::PriorPoint2 { x: p.x, y: p.y },
            noise,
        )
    }
    /// Relative pose `T_a⁻¹ T_b = m` between poses `a` and `b` (noise order x, y, θ).
    pub fn between_pose2(a: Key, b: Key, m: Pose2, noise: Gaussian) -> Factor {
        Factor::new([a, b], Measurement::BetweenPose2(m), noise)
    }
    /// Landmark `l` observed at `z` (m) in the frame of pose `x`.
    pub fn pose_point(x: Key, l: Key, z: Point2, noise: Gaussian) -> Factor {
        Factor::new([x, l], Measurement::PosePoint { x: z.x, y: z.y }, noise)
    }
    /// Landmark `l` seen from pose `x` at `bearing_rad`, `range_m` (noise order bearing, range).
    pub fn range_bearing(
        x: Key,
        l: Key,
        bearing_rad: f64,
        range_m: f64,
        noise: Gaussian,
    ) -> Factor {
        Factor::new(
            [x, l],
            Measurement::RangeBearing {
                bearing_rad,
                range_m,
            },
            noise,
        )
    }
    /// Language-inferred relation: landmark `l` at mean `offset` (m) in the frame of waypoint `w`.
    pub fn waypoint_landmark(w: Key, l: Key, offset: Point2, noise: Gaussian) -> Factor {
        Factor::new(
            [w, l],
            Measurement::WaypointLandmark {
                x: offset.x,
                y: offset.y,
            },
            noise,
        )
    }
    /// The same factor with a robust kernel.
    pub fn with_robust(mut self, kernel: RobustKernel) -> Factor {
        self.robust = kernel;
        self
    }
    /// The keys (1 or 2).
    pub fn keys(&self) -> &[Key] {
        &self.keys[..self.measurement.var_types().len()]
    }
    /// Checks measurement finiteness, noise dimension, robust parameter and distinct keys.
    pub fn validate(&self, index: usize) -> Result<(), SolverError> {
        if !self.measurement.is_finite() {
            return Err(SolverError::NonFiniteMeasurement {
                factor: index,
                kind: self.measurement.kind(),
            });
        }
        if self.noise.dim() != self.measurement.dim() {
            return Err(SolverError::InvalidNoise(format!(
                "factor {index} ({}): noise dimension {} but residual dimension {}",
                self.measurement.kind(),
                self.noise.dim(),
                self.measurement.dim()
            )));
        }
        self.robust.validate()?;
        let keys = self.keys();
        if keys.len() == 2 && keys[0] == keys[1] {
            return Err(SolverError::DuplicateKey(keys[0]));
        }
        Ok(())
    }

    /// Unwhitened residual and Jacobians at values `a` (first key) and `b` (second key; ignored
    /// for unary factors). Variable types must match [`Measurement::var_types`]; a mismatch gives
    /// a zero linearisation (the graph checks types before optimising).
    pub fn linearize(&self, a: &Variable, b: &Variable) -> Linearization {
        let mut out = Linearization {
            r: Vector3::zeros(),
            j: [Matrix3::zeros(), Matrix3::zeros()],
        };
        match (&self.measurement, a, b) {
            (Measurement::PriorPose2(m), Variable::Pose2(x), _) => {
                let xi = m.between(x).log();
                out.r = xi;
                out.j[0] = right_jacobian_inv(&xi);
            }
            (Measurement::PriorPoint2 { x: mx, y: my }, Variable::Point2 { x, y }, _) => {
                out.r = Vector3::new(x - mx, y - my, 0.0);
                out.j[0][(0, 0)] = 1.0;
                out.j[0][(1, 1)] = 1.0;
            }
            (Measurement::BetweenPose2(m), Variable::Pose2(xa), Variable::Pose2(xb)) => {
                let bt = xa.between(xb);
                let xi = m.between(&bt).log();
                out.r = xi;
                let jinv = right_jacobian_inv(&xi);
                out.j[0] = -(jinv * bt.inverse().adjoint());
                out.j[1] = jinv;
            }
            (
                Measurement::PosePoint { x: zx, y: zy }
                | Measurement::WaypointLandmark { x: zx, y: zy },
                Variable::Pose2(x),
                Variable::Point2 { x: lx, y: ly },
            ) => {
                let (q, jp, jl) = local_point(x, *lx, *ly);
                out.r = Vector3::new(q.x - zx, q.y - zy, 0.0);
                copy_2x3(&mut out.j[0], &jp);
                copy_2x2(&mut out.j[1], &jl);
            }
            (
                Measurement::RangeBearing {
                    bearing_rad,
                    range_m,
                },
                Variable::Pose2(x),
                Variable::Point2 { x: lx, y: ly },
            ) => {
                let (q, jp, jl) = local_point(x, *lx, *ly);
                let rho2 = q.norm_squared();
                let rho = rho2.sqrt();
                out.r = Vector3::new(wrap_angle(q.y.atan2(q.x) - bearing_rad), rho - range_m, 0.0);
                if rho > 0.0 {
                    // d[bearing, range]/dq
                    let d = Matrix2::new(-q.y / rho2, q.x / rho2, q.x / rho, q.y / rho);
                    let jp2 = d * jp;
                    let jl2 = d * jl;
                    copy_2x3(&mut out.j[0], &jp2);
                    copy_2x2(&mut out.j[1], &jl2);
                }
            }
            _ => {}
        }
        out
    }

    /// Whitened (and robust-reweighted) residual and Jacobians, and the factor's error
    /// (`0.5 ‖R r‖²`, or `ρ(‖R r‖)`).
    pub fn linearize_whitened(&self, a: &Variable, b: &Variable) -> (Linearization, f64) {
        let mut l = self.linearize(a, b);
        let r = self.noise.sqrt_information();
        l.r = r * l.r;
        l.j[0] = r * l.j[0];
        l.j[1] = r * l.j[1];
        let e2 = l.r.norm_squared();
        match self.robust {
            RobustKernel::None => (l, 0.5 * e2),
            k => {
                let e = e2.sqrt();
                let s = k.weight(e).sqrt();
                l.r *= s;
                l.j[0] *= s;
                l.j[1] *= s;
                (l, k.loss(e))
            }
        }
    }

    /// The factor's error at `a`, `b` (see [`Factor::linearize_whitened`]).
    pub fn error(&self, a: &Variable, b: &Variable) -> f64 {
        let r = self.residual(a, b);
        let w = self.noise.sqrt_information() * r;
        self.robust.loss(w.norm())
    }

    /// The unwhitened residual only (cheaper than [`Factor::linearize`]).
    pub fn residual(&self, a: &Variable, b: &Variable) -> Vector3<f64> {
        match (&self.measurement, a, b) {
            (Measurement::PriorPose2(m), Variable::Pose2(x), _) => m.between(x).log(),
            (Measurement::BetweenPose2(m), Variable::Pose2(xa), Variable::Pose2(xb)) => {
                m.between(&xa.between(xb)).log()
            }
            _ => self.linearize(a, b).r,
        }
    }
}

/// `q = R(θ)ᵀ (l − t)` with its Jacobians w.r.t. the pose tangent and the point.
fn local_point(x: &Pose2, lx: f64, ly: f64) -> (Point2, nalgebra::Matrix2x3<f64>, Matrix2<f64>) {
    let rt = x.rotation().transpose();
    let q = rt * Point2::new(lx - x.x, ly - x.y);
    let jp = nalgebra::Matrix2x3::new(-1.0, 0.0, q.y, 0.0, -1.0, -q.x);
    (q, jp, rt)
}

fn copy_2x3(dst: &mut Matrix3<f64>, src: &nalgebra::Matrix2x3<f64>) {
    for a in 0..2 {
        for b in 0..3 {
            dst[(a, b)] = src[(a, b)];
        }
    }
}

fn copy_2x2(dst: &mut Matrix3<f64>, src: &Matrix2<f64>) {
    for a in 0..2 {
        for b in 0..2 {
            dst[(a, b)] = src[(a, b)];
        }
    }
}
