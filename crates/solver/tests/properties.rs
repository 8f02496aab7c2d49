//! Property tests: SE(2) group laws (compose / inverse / exp / log round trips) and the
//! solver's invariance to the order of its variables.

use nalgebra::Vector3;
use nlslam_solver::*;
use proptest::prelude::*;
use std::f64::consts::PI;

fn pose() -> impl Strategy<Value = Pose2> {
    (-50.0..50.0f64, -50.0..50.0f64, -PI..PI).prop_map(|(x, y, t)| Pose2::new(x, y, t))
}

/// Tangent vectors with |ω| < π (inside the domain where Log inverts Exp).
fn tangent() -> impl Strategy<Value = Vector3<f64>> {
    (-10.0..10.0f64, -10.0..10.0f64, -3.1..3.1f64).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

fn close(a: &Pose2, b: &Pose2, tol: f64) -> bool {
    (a.x - b.x).abs() < tol && (a.y - b.y).abs() < tol && wrap_angle(a.theta - b.theta).abs() < tol
}

proptest! {
    #[test]
    fn compose_with_inverse_is_identity(p in pose()) {
        prop_assert!(close(&p.compose(&p.inverse()), &Pose2::identity(), 1e-9));
        prop_assert!(close(&p.inverse().compose(&p), &Pose2::identity(), 1e-9));
        prop_assert!(close(&p.inverse().inverse(), &p, 1e-9));
    }

    #[test]
    fn compose_is_associative_and_between_undoes_it(a in pose(), b in pose(), c in pose()) {
        prop_assert!(close(&a.compose(&b).compose(&c), &a.compose(&b.compose(&c)), 1e-8));
        prop_assert!(close(&a.between(&a.compose(&b)), &b, 1e-8));
        let q = Point2::new(c.x, c.y);
        let back = a.transform_to(&a.transform_from(&q));
        prop_assert!((back - q).norm() < 1e-9);
    }

    #[test]
    fn log_inverts_exp(d in tangent()) {
        let back = Pose2::exp(&d).log();
        prop_assert!((back - d).norm() < 1e-8, "{d:?} -> {back:?}");
    }

    #[test]
    fn exp_inverts_log(p in pose()) {
        prop_assert!(close(&Pose2::exp(&p.log()), &p, 1e-8));
    }

    #[test]
    fn local_inverts_retract(p in pose(), d in tangent()) {
        let q = p.retract(&d);
        prop_assert!((p.local(&q) - d).norm() < 1e-8);
        prop_assert!(close(&p.retract(&p.local(&q)), &q, 1e-8));
    }

    #[test]
    fn inverse_of_exp_is_exp_of_negation(d in tangent()) {
        prop_assert!(close(&Pose2::exp(&d).inverse(), &Pose2::exp(&(-d)), 1e-9));
    }
}

/// A pose chain with one loop closure and a landmark, every variable keyed through
/// `label` (pose i is `Key::pose(label[i])`), factors added in `factor_order`.
fn graph(
    steps: &[(f64, f64, f64)],
    label: &[u64],
    factor_order: &[usize],
) -> (FactorGraph, Values) {
    let sig = Gaussian::from_sigmas(&[0.1, 0.1, 0.05]).unwrap();
    let mut truth = vec![Pose2::identity()];
    for &(x, y, t) in steps {
        let last = *truth.last().unwrap();
        truth.push(last.compose(&Pose2::new(x, y, t)));
    }
    let n = truth.len();
    let mut factors = vec![Factor::prior_pose2(
        Key::pose(label[0]),
        truth[0],
        Gaussian::from_sigmas(&[1e-2, 1e-2, 1e-3]).unwrap(),
    )];
    for i in 1..n {
        // Odometry biased by a fixed amount, so the loop closure makes the problem non-trivial.
        let z = truth[i - 1]
            .between(&truth[i])
            .compose(&Pose2::new(0.02, -0.01, 0.01));
        factors.push(Factor::between_pose2(
            Key::pose(label[i - 1]),
            Key::pose(label[i]),
            z,
            sig,
        ));
    }
    factors.push(Factor::between_pose2(
        Key::pose(label[n - 1]),
        Key::pose(label[0]),
        truth[n - 1].between(&truth[0]),
        sig,
    ));
    let lm = Point2::new(1.0, 2.0);
    let iso = Gaussian::isotropic(2, 0.1).unwrap();
    for i in [0, n / 2, n - 1] {
        factors.push(Factor::pose_point(
            Key::pose(label[i]),
            Key::landmark(7),
            truth[i].transform_to(&lm),
            iso,
        ));
    }
    let mut g = FactorGraph::new();
    for &i in factor_order {
        g.add(factors[i % factors.len()]).unwrap();
    }
    let mut v = Values::new();
    let mut dead_reckoning = Pose2::identity();
    for i in 0..n {
        if i > 0 {
            dead_reckoning = dead_reckoning.compose(
                &truth[i - 1]
                    .between(&truth[i])
                    .compose(&Pose2::new(0.05, 0.03, 0.02)),
            );
        }
        v.insert_pose(Key::pose(label[i]), dead_reckoning).unwrap();
    }
    v.insert_point(Key::landmark(7), Point2::new(0.5, 1.5))
        .unwrap();
    (g, v)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    /// Relabelling the poses (so the elimination ordering changes) and adding the factors in
    /// another order gives the same minimum, for Gauss-Newton and Levenberg-Marquardt.
    #[test]
    fn minimum_is_invariant_to_variable_and_factor_order(
        steps in prop::collection::vec((0.3..1.5f64, -0.5..0.5f64, -0.8..0.8f64), 3..12),
        seed in any::<u64>(),
    ) {
        let n = steps.len() + 1;
        let m = n + 1 + 3;
        let identity: Vec<u64> = (0..n as u64).collect();
        let in_order: Vec<usize> = (0..m).collect();
        // A seeded permutation of labels (spread apart) and of factors.
        let mut label: Vec<u64> = identity.iter().map(|i| i * 37 + 5).collect();
        let mut order = in_order.clone();
        let mut s = seed | 1;
        let mut next = || { s ^= s << 13; s ^= s >> 7; s ^= s << 17; s };
        for i in (1..n).rev() { let j = (next() % (i as u64 + 1)) as usize; label.swap(i, j); }
        for i in (1..m).rev() { let j = (next() % (i as u64 + 1)) as usize; order.swap(i, j); }
        let (g0, v0) = graph(&steps, &identity, &in_order);
        let (g1, v1) = graph(&steps, &label, &order);
        let gn = GaussNewton::new(GaussNewtonParams::default());
        let lm = LevenbergMarquardt::new(LevenbergMarquardtParams::default());
        for (name, r0, r1) in [
            ("gn", gn.optimize(&g0, &v0).unwrap(), gn.optimize(&g1, &v1).unwrap()),
            ("lm", lm.optimize(&g0, &v0).unwrap(), lm.optimize(&g1, &v1).unwrap()),
        ] {
            prop_assert!((r0.final_error - r1.final_error).abs() <= 1e-9 * (1.0 + r0.final_error),
                "{name}: error {} vs {}", r0.final_error, r1.final_error);
            for i in 0..n {
                let a = r0.values.pose(Key::pose(identity[i])).unwrap();
                let b = r1.values.pose(Key::pose(label[i])).unwrap();
                prop_assert!(close(&a, &b, 1e-6), "{name}: pose {i}: {a:?} vs {b:?}");
            }
        }
    }
}
