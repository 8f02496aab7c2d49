//! The pose fast path of linearisation: SE(2) priors and betweens (most of a pose graph's
//! factors) linearised and evaluated with each variable's heading trigonometry computed once per
//! state ([`heading_cs`]) and each measurement's once per structure ([`measurement_cs`]), with the
//! same maths as [`Factor::residual`] and [`Factor::linearize_whitened`].

use crate::factor::{Factor, Linearization, Measurement};
use crate::geometry::{Pose2, right_jacobian_inv_sc, sin_cos_unless_small, wrap_angle};
use crate::noise::RobustKernel;
use crate::values::Variable;
use nalgebra::{Matrix3, Vector3};

use super::NONE;

/// `(cos, sin)` of a factor's measured heading.
pub(super) fn measurement_cs(f: &Factor) -> [f64; 2] {
    match &f.measurement {
        Measurement::PriorPose2(m) | Measurement::BetweenPose2(m) => {
            let (s, c) = m.theta.sin_cos();
            [c, s]
        }
        _ => [1.0, 0.0],
    }
}

/// `(cos θ, sin θ)` of every SE(2) variable of `state` (`(1, 0)` for points), so per-factor
/// code needs no trigonometry for the variables.
pub(super) fn heading_cs(state: &[Variable]) -> Vec<[f64; 2]> {
    state
        .iter()
        .map(|v| match v {
            Variable::Pose2(p) => {
                let (s, c) = p.theta.sin_cos();
                [c, s]
            }
            Variable::Point2 { .. } => [1.0, 0.0],
        })
        .collect()
}

/// The residual of an SE(2) prior or between factor from cached headings, with the pieces its
/// Jacobians need.
pub(super) struct PoseResidual {
    /// `Log(m⁻¹ x)` or `Log(m⁻¹ a⁻¹ b)`.
    pub xi: Vector3<f64>,
    /// `(sin, cos)` of `xi.z` as [`crate::geometry::sin_cos_unless_small`] gives them.
    sc: (f64, f64),
    /// Between only: `a⁻¹ b` as (x, y, cos, sin).
    rel: [f64; 4],
}

/// `m⁻¹ p` for a measurement `m` with `(cos, sin)` `mc` and a pose `(x, y, θ)`.
#[inline]
pub(super) fn local_of(m: &Pose2, mc: [f64; 2], x: f64, y: f64, theta: f64) -> Pose2 {
    let (ux, uy) = (x - m.x, y - m.y);
    Pose2 {
        x: mc[0] * ux + mc[1] * uy,
        y: -mc[1] * ux + mc[0] * uy,
        theta: wrap_angle(theta - m.theta),
    }
}

/// Residual of a prior / between on poses (same maths as [`Factor::residual`], with the
/// variables' trigonometry taken from `cs`); `None` for other factors.
#[inline]
pub(super) fn pose_residual(
    f: &Factor,
    mc: [f64; 2],
    state: &[Variable],
    cs: &[[f64; 2]],
    v: [u32; 2],
) -> Option<PoseResidual> {
    match (&f.measurement, &state[v[0] as usize]) {
        (Measurement::PriorPose2(m), Variable::Pose2(x)) => {
            let e = local_of(m, mc, x.x, x.y, x.theta);
            let sc = sin_cos_unless_small(e.theta);
            Some(PoseResidual {
                xi: e.log_sc(sc.0, sc.1),
                sc,
                rel: [0.0; 4],
            })
        }
        (Measurement::BetweenPose2(m), Variable::Pose2(a)) => {
            let Variable::Pose2(b) = &state[v[1] as usize] else {
                return None;
            };
            let [ca, sa] = cs[v[0] as usize];
            let [cb, sb] = cs[v[1] as usize];
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let tx = ca * dx + sa * dy;
            let ty = -sa * dx + ca * dy;
            let th = wrap_angle(b.theta - a.theta);
            let e = local_of(m, mc, tx, ty, th);
            let sc = sin_cos_unless_small(e.theta);
            Some(PoseResidual {
                xi: e.log_sc(sc.0, sc.1),
                sc,
                rel: [tx, ty, cb * ca + sb * sa, sb * ca - cb * sa],
            })
        }
        _ => None,
    }
}

/// Whitened linearisation of a prior / between on poses (same maths as
/// [`Factor::linearize_whitened`]); `None` for other factors.
#[inline]
pub(super) fn pose_linearization(
    f: &Factor,
    mc: [f64; 2],
    state: &[Variable],
    cs: &[[f64; 2]],
    v: [u32; 2],
) -> Option<(Linearization, f64)> {
    let pr = pose_residual(f, mc, state, cs, v)?;
    let jinv = right_jacobian_inv_sc(&pr.xi, pr.sc.0, pr.sc.1);
    let mut l = Linearization {
        r: pr.xi,
        j: [jinv, Matrix3::zeros()],
    };
    if v[1] != NONE {
        // Ad((a⁻¹ b)⁻¹) = [[c, s, y'], [−s, c, −x'], [0, 0, 1]] with (x', y') = −Rᵀ t
        let [tx, ty, c, s] = pr.rel;
        let xi = -(c * tx + s * ty);
        let yi = -(-s * tx + c * ty);
        let ad = Matrix3::new(c, s, yi, -s, c, -xi, 0.0, 0.0, 1.0);
        l.j = [-(jinv * ad), jinv];
    }
    let r = f.noise.sqrt_information();
    l.r = r * l.r;
    l.j[0] = r * l.j[0];
    l.j[1] = r * l.j[1];
    let e2 = l.r.norm_squared();
    match f.robust {
        RobustKernel::None => Some((l, 0.5 * e2)),
        k => {
            let e = e2.sqrt();
            let w = k.weight(e).sqrt();
            l.r *= w;
            l.j[0] *= w;
            l.j[1] *= w;
            Some((l, k.loss(e)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::key::Key;
    use crate::noise::Gaussian;
    use crate::system::tests::pose;
    use nalgebra::DMatrix;
    use nlslam_seed::{Purpose, Stream};

    /// The cached-trigonometry prior / between paths agree with `Factor::linearize_whitened`
    /// and `Factor::error`, including near-zero residual angles, angles near ±π and robust
    /// kernels.
    #[test]
    fn pose_fast_paths_match_the_factor_code() {
        let mut rng = Stream::new(11, "solver-system-fast-path", Purpose::Other("test"));
        let info =
            DMatrix::from_row_slice(3, 3, &[40.0, 3.0, 1.0, 3.0, 20.0, -2.0, 1.0, -2.0, 90.0]);
        let noise = Gaussian::from_information(&info).unwrap();
        let kernels = [
            RobustKernel::None,
            RobustKernel::Huber { k: 1.345 },
            RobustKernel::Cauchy { k: 0.1 },
            RobustKernel::GemanMcClure { k: 1.0 },
            RobustKernel::Tukey { k: 4.6851 },
            RobustKernel::Welsch { k: 2.9846 },
        ];
        for draw in 0..600 {
            let small = draw % 3 == 0;
            let a = pose(&mut rng, small);
            let b = if small {
                // b ≈ a ∘ m so that the residual angle is tiny
                a.compose(&pose(&mut rng, true))
            } else {
                pose(&mut rng, false)
            };
            let m = pose(&mut rng, small);
            let k = kernels[draw % kernels.len()];
            let fs = [
                Factor::prior_pose2(Key::pose(0), m, noise).with_robust(k),
                Factor::between_pose2(Key::pose(0), Key::pose(1), m, noise).with_robust(k),
            ];
            let state = [Variable::Pose2(a), Variable::Pose2(b)];
            let cs = heading_cs(&state);
            for (fi, f) in fs.iter().enumerate() {
                let v = if fi == 0 { [0, NONE] } else { [0, 1] };
                let (fast, e_fast) =
                    pose_linearization(f, measurement_cs(f), &state, &cs, v).unwrap();
                let (slow, e_slow) = f.linearize_whitened(&state[0], &state[1]);
                let scale = 1.0 + slow.r.norm() + slow.j[0].norm() + slow.j[1].norm();
                assert!((fast.r - slow.r).norm() <= 1e-10 * scale, "{draw} {fi} r");
                assert!(
                    (fast.j[0] - slow.j[0]).norm() <= 1e-10 * scale,
                    "{draw} {fi} ja"
                );
                assert!(
                    (fast.j[1] - slow.j[1]).norm() <= 1e-10 * scale,
                    "{draw} {fi} jb"
                );
                assert!(
                    (e_fast - e_slow).abs() <= 1e-10 * (1.0 + e_slow),
                    "{draw} {fi} e"
                );
                let pr = pose_residual(f, measurement_cs(f), &state, &cs, v).unwrap();
                let w = f.noise.sqrt_information() * pr.xi;
                let e_res = f.robust.loss(w.norm());
                let e_ref = f.error(&state[0], &state[1]);
                assert!(
                    (e_res - e_ref).abs() <= 1e-10 * (1.0 + e_ref),
                    "{draw} {fi} err"
                );
            }
        }
    }
}
