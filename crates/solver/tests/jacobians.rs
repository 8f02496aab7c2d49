//! Every factor's analytic Jacobians against central differences, over many seeded random
//! linearisation points; and the SE(2) group laws behind the retraction.

use nlslam_seed::{Purpose, Stream};
use nlslam_solver::testing::{jacobian_error, robust_gradient_error, variable_from_unit};
use nlslam_solver::{Factor, Gaussian, Key, Measurement, Point2, Pose2, RobustKernel, Variable};
use rand::RngExt;

const DRAWS: usize = 500;
const STEP: f64 = 1e-6;
const TOL: f64 = 1e-6;

fn u3(rng: &mut nlslam_seed::Rng) -> [f64; 3] {
    [rng.random(), rng.random(), rng.random()]
}

/// Which measurement variant `m` is. The match is exhaustive on purpose: a new
/// [`Measurement`] variant does not compile here until it is given a number, and
/// [`factors_cover_every_measurement_variant`] then fails until [`factors`] draws it, so no
/// factor reaches the solver without its Jacobian and gradient tests.
fn variant(m: &Measurement) -> usize {
    match m {
        Measurement::PriorPose2(_) => 0,
        Measurement::PriorPoint2 { .. } => 1,
        Measurement::BetweenPose2(_) => 2,
        Measurement::PosePoint { .. } => 3,
        Measurement::RangeBearing { .. } => 4,
        Measurement::WaypointLandmark { .. } => 5,
    }
}

/// The number of [`Measurement`] variants [`variant`] numbers.
const VARIANTS: usize = 6;

#[test]
fn factors_cover_every_measurement_variant() {
    let mut rng = Stream::new(7, "solver-jacobians", Purpose::Other("test"));
    let mut seen = [false; VARIANTS];
    for f in factors(&mut rng) {
        seen[variant(&f.measurement)] = true;
    }
    let missing: Vec<usize> = (0..VARIANTS).filter(|&i| !seen[i]).collect();
    assert!(
        missing.is_empty(),
        "no Jacobian test draws variants {missing:?}"
    );
}

/// One factor of every measurement variant (and a robust one), at random measurements.
fn factors(rng: &mut nlslam_seed::Rng) -> Vec<Factor> {
    let s3 = Gaussian::from_sigmas(&[0.1, 0.2, 0.05]).unwrap();
    let s2 = Gaussian::from_sigmas(&[0.05, 0.3]).unwrap();
    let p = |r: &mut nlslam_seed::Rng| {
        Pose2::new(
            r.random_range(-3.0..3.0),
            r.random_range(-3.0..3.0),
            r.random_range(-3.1..3.1),
        )
    };
    let q = |r: &mut nlslam_seed::Rng| {
        Point2::new(r.random_range(-3.0..3.0), r.random_range(-3.0..3.0))
    };
    let (x, y, l) = (Key::pose(0), Key::pose(1), Key::landmark(0));
    vec![
        Factor::prior_pose2(x, p(rng), s3),
        Factor::prior_point2(l, q(rng), s2),
        Factor::between_pose2(x, y, p(rng), s3),
        Factor::pose_point(x, l, q(rng), s2),
        Factor::range_bearing(
            x,
            l,
            rng.random_range(-3.0..3.0),
            rng.random_range(0.5..5.0),
            s2,
        ),
        Factor::waypoint_landmark(Key::waypoint(0), l, q(rng), s2),
        Factor::between_pose2(x, y, p(rng), s3).with_robust(RobustKernel::Huber { k: 1.345 }),
    ]
}

#[test]
fn every_factor_jacobian_matches_central_differences() {
    let mut rng = Stream::new(7, "solver-jacobians", Purpose::Other("test"));
    let mut worst = 0.0f64;
    let mut checked = 0;
    for _ in 0..DRAWS {
        for f in factors(&mut rng) {
            let types = f.measurement.var_types();
            let a = variable_from_unit(types[0], u3(&mut rng), 4.0);
            let b = if types.len() == 2 {
                variable_from_unit(types[1], u3(&mut rng), 4.0)
            } else {
                a
            };
            // keep range-bearing away from the singular point q = 0
            if let (Variable::Pose2(p), Variable::Point2 { x, y }) = (&a, &b)
                && (p.x - x).hypot(p.y - y) < 0.1
            {
                continue;
            }
            let e = jacobian_error(&f, &a, &b, STEP);
            assert!(
                e < TOL,
                "{} at {a:?}, {b:?}: error {e}",
                f.measurement.kind()
            );
            worst = worst.max(e);
            checked += 1;
        }
    }
    assert!(checked > DRAWS * 6);
    eprintln!("worst Jacobian error {worst:e} over {checked} points");
}

/// Every factor type under every robust kernel: the IRLS gradient `J_wᵀ r_w` (whitened, √w
/// scaled) equals the central difference of the robust cost `ρ(‖R r‖)`, at points whose
/// whitened residuals fall below, around and beyond each kernel's scale.
fn check_robust_gradients(kernel: RobustKernel) {
    let mut rng = Stream::new(7, "solver-robust-gradients", Purpose::Other(kernel.name()));
    let mut checked = 0;
    for draw in 0..DRAWS / 2 {
        // kernel scale relative to the residuals: 0.3×, 3× and 30× the GTSAM default
        let scale = [0.3, 3.0, 30.0][draw % 3];
        let kernel = kernel.with_parameter(kernel.parameter().unwrap_or(1.0) * scale);
        for f in factors(&mut rng) {
            let f = f.with_robust(kernel);
            let types = f.measurement.var_types();
            let a = variable_from_unit(types[0], u3(&mut rng), 1.0);
            let b = if types.len() == 2 {
                variable_from_unit(types[1], u3(&mut rng), 1.0)
            } else {
                a
            };
            if let (Variable::Pose2(p), Variable::Point2 { x, y }) = (&a, &b)
                && (p.x - x).hypot(p.y - y) < 0.1
            {
                continue;
            }
            // the central difference straddles Huber's / Tukey's kink at e = k: skip points
            // within a step of it
            let e = (f.noise.sqrt_information() * f.residual(&a, &b)).norm();
            if let Some(k) = kernel.parameter()
                && (e - k).abs() < 1e-3 * k.max(1.0)
            {
                continue;
            }
            let err = robust_gradient_error(&f, &a, &b, 1e-6);
            assert!(
                err < 1e-5,
                "{kernel:?} {} at {a:?}, {b:?} (e = {e}): gradient error {err}",
                f.measurement.kind()
            );
            checked += 1;
        }
    }
    assert!(checked > DRAWS * 3);
}

#[test]
fn huber_gradient_matches_the_robust_cost() {
    check_robust_gradients(RobustKernel::HUBER);
}

#[test]
fn cauchy_gradient_matches_the_robust_cost() {
    check_robust_gradients(RobustKernel::CAUCHY);
}

#[test]
fn geman_mcclure_gradient_matches_the_robust_cost() {
    check_robust_gradients(RobustKernel::GEMAN_MCCLURE);
}

#[test]
fn tukey_gradient_matches_the_robust_cost() {
    check_robust_gradients(RobustKernel::TUKEY);
}

#[test]
fn welsch_gradient_matches_the_robust_cost() {
    check_robust_gradients(RobustKernel::WELSCH);
}

#[test]
fn least_squares_gradient_matches_the_cost() {
    check_robust_gradients(RobustKernel::None);
}

#[test]
fn se2_exp_log_round_trip_and_retract_local() {
    let mut rng = Stream::new(7, "solver-se2", Purpose::Other("test"));
    for i in 0..DRAWS {
        // include tiny angles to exercise the series branch
        let w = if i % 5 == 0 {
            rng.random_range(-1e-6..1e-6)
        } else {
            rng.random_range(-3.0..3.0)
        };
        let xi =
            nalgebra::Vector3::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0), w);
        let back = Pose2::exp(&xi).log();
        assert!((back - xi).norm() < 1e-9, "{xi:?} -> {back:?}");
        let a = Pose2::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-3.0..3.0),
        );
        let b = a.retract(&xi);
        assert!((a.local(&b) - xi).norm() < 1e-9);
        // composition with the inverse is the identity
        let e = a.compose(&a.inverse());
        assert!(e.x.abs() < 1e-12 && e.y.abs() < 1e-12 && e.theta.abs() < 1e-12);
        // Ad_T ξ = Log(T Exp(ξ) T⁻¹) to first order
        let small = xi * 1e-6;
        let lhs = a.adjoint() * small;
        let rhs = a.compose(&Pose2::exp(&small)).compose(&a.inverse()).log();
        assert!((lhs - rhs).norm() < 1e-11);
    }
}

#[test]
fn error_is_half_squared_mahalanobis_as_gtsam() {
    // GTSAM 4.3 (PyPI) reference: BetweenFactorPose2(m=(0.3,-0.2,0.5)) at a=(1,2,0.3),
    // b=(2.5,1.0,1.9), unit noise: unwhitened error [-0.65555456, -1.39197547, 1.1].
    let f = Factor::between_pose2(
        Key::pose(1),
        Key::pose(2),
        Pose2::new(0.3, -0.2, 0.5),
        Gaussian::from_sigmas(&[1.0, 1.0, 1.0]).unwrap(),
    );
    let a = Variable::Pose2(Pose2::new(1.0, 2.0, 0.3));
    let b = Variable::Pose2(Pose2::new(2.5, 1.0, 1.9));
    let r = f.residual(&a, &b);
    let expect = [-0.65555456, -1.39197547, 1.1];
    for i in 0..3 {
        assert!((r[i] - expect[i]).abs() < 1e-8, "{r:?}");
    }
    let e2: f64 = expect.iter().map(|x| x * x).sum();
    assert!((f.error(&a, &b) - 0.5 * e2).abs() < 1e-7);
    // sigma scaling: error divides by sigma²
    let mut f2 = f;
    f2.noise = Gaussian::from_sigmas(&[2.0, 2.0, 2.0]).unwrap();
    assert!((f2.error(&a, &b) - f.error(&a, &b) / 4.0).abs() < 1e-12);
}
