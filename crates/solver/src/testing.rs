//! Test helpers: numerical Jacobians by central differences, and Jacobian checks that any
//! factor (present or future) can be run through.

use crate::factor::{Factor, VarType};
use crate::geometry::{Pose2, wrap_angle};
use crate::values::Variable;
use nalgebra::Matrix3;

/// Central-difference Jacobians `∂r(x ⊕ δ)/∂δ` of `f`'s unwhitened residual at (`a`, `b`),
/// step `h` in tangent units. Differences are angle-wrapped (only matters across ±π).
pub fn numerical_jacobians(f: &Factor, a: &Variable, b: &Variable, h: f64) -> [Matrix3<f64>; 2] {
    let mut out = [Matrix3::zeros(), Matrix3::zeros()];
    let m = f.measurement.dim();
    for (slot, jac) in out.iter_mut().enumerate().take(f.keys().len()) {
        let v = if slot == 0 { a } else { b };
        for k in 0..v.dim() {
            let mut d = [0.0; 3];
            d[k] = h;
            let vp = v.retract(&d);
            d[k] = -h;
            let vm = v.retract(&d);
            let (rp, rm) = if slot == 0 {
                (f.residual(&vp, b), f.residual(&vm, b))
            } else {
                (f.residual(a, &vp), f.residual(a, &vm))
            };
            for r in 0..m {
                jac[(r, k)] = wrap_angle(rp[r] - rm[r]) / (2.0 * h);
            }
        }
    }
    out
}

/// Largest absolute difference between the analytic and numerical Jacobians of `f` at
/// (`a`, `b`), scaled by `max(1, |J|)` entry-wise.
pub fn jacobian_error(f: &Factor, a: &Variable, b: &Variable, h: f64) -> f64 {
    let lin = f.linearize(a, b);
    let num = numerical_jacobians(f, a, b, h);
    let mut worst: f64 = 0.0;
    for (ja, jn) in lin.j.iter().zip(num.iter()).take(f.keys().len()) {
        for (x, y) in ja.iter().zip(jn.iter()) {
            worst = worst.max((x - y).abs() / x.abs().max(1.0));
        }
    }
    worst
}

/// A variable of type `t` from uniform draws `u` in [0, 1): poses in [−s, s]² × (−π, π],
/// points in [−s, s]².
pub fn variable_from_unit(t: VarType, u: [f64; 3], s: f64) -> Variable {
    match t {
        VarType::Pose2 => Variable::Pose2(Pose2::new(
            s * (2.0 * u[0] - 1.0),
            s * (2.0 * u[1] - 1.0),
            std::f64::consts::PI * (2.0 * u[2] - 1.0),
        )),
        VarType::Point2 => Variable::Point2 {
            x: s * (2.0 * u[0] - 1.0),
            y: s * (2.0 * u[1] - 1.0),
        },
    }
}

/// Largest difference between the IRLS gradient `J_wᵀ r_w` of `f` (from
/// [`Factor::linearize_whitened`], robust weight included) and a central difference of the
/// factor's (robust) error `ρ(‖R r(x ⊕ δ)‖)` over each variable's tangent, step `h`; scaled by
/// `max(1, |g|)` entry-wise. IRLS makes this gradient exact for every kernel.
pub fn robust_gradient_error(f: &Factor, a: &Variable, b: &Variable, h: f64) -> f64 {
    let (lin, _) = f.linearize_whitened(a, b);
    let mut worst: f64 = 0.0;
    for slot in 0..f.keys().len() {
        let v = if slot == 0 { a } else { b };
        let g = lin.j[slot].tr_mul(&lin.r);
        for k in 0..v.dim() {
            let mut d = [0.0; 3];
            d[k] = h;
            let vp = v.retract(&d);
            d[k] = -h;
            let vm = v.retract(&d);
            let (ep, em) = if slot == 0 {
                (f.error(&vp, b), f.error(&vm, b))
            } else {
                (f.error(a, &vp), f.error(a, &vm))
            };
            let num = (ep - em) / (2.0 * h);
            worst = worst.max((g[k] - num).abs() / g[k].abs().max(1.0));
        }
    }
    worst
}
