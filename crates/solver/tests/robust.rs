//! Robust estimation: every robust kernel in batch LM and in the incremental (iSAM2) solver,
//! and graduated non-convexity on pose graphs with wrong loop closures.

use nlslam_seed::{Purpose, Stream};
use nlslam_solver::incremental::{pose_by_pose, step_initial_values};
use nlslam_solver::*;
use rand::RngExt;
use rand_distr::{Distribution, Normal};

const KERNELS: [RobustKernel; 5] = [
    RobustKernel::HUBER,
    RobustKernel::Cauchy { k: 1.0 },
    RobustKernel::GEMAN_MCCLURE,
    RobustKernel::TUKEY,
    RobustKernel::WELSCH,
];

fn sig3() -> Gaussian {
    Gaussian::from_sigmas(&[0.1, 0.1, 0.05]).unwrap()
}

/// A pose graph with noisy odometry and true loop closures, plus `outliers` wrong loop
/// closures (random pose pairs, random measurements); initial values from the odometry.
struct Outliers {
    graph: FactorGraph,
    clean: FactorGraph,
    initial: Values,
    first_outlier: usize,
}

fn pose_graph(seed: u64, n: u64, outlier_ratio: f64, kernel: RobustKernel) -> Outliers {
    let mut rng = Stream::new(seed, "solver-robust-graph", Purpose::Other("test"));
    let odo_noise = Normal::new(0.0, 0.02).unwrap();
    let mut truth = vec![Pose2::identity()];
    for _ in 1..n as usize {
        // laps of a circle of radius ≈ 6.4 m (40 poses a lap) that revisit places
        let turn = std::f64::consts::TAU / 40.0 + rng.random_range(-0.02..0.02);
        truth.push(truth.last().unwrap().compose(&Pose2::new(1.0, 0.0, turn)));
    }
    let mut g = FactorGraph::new();
    g.add(Factor::prior_pose2(
        Key::pose(0),
        truth[0],
        Gaussian::from_sigmas(&[1e-3, 1e-3, 1e-4]).unwrap(),
    ))
    .unwrap();
    let mut init = Values::new();
    init.insert_pose(Key::pose(0), truth[0]).unwrap();
    let mut odo_pose = truth[0];
    for i in 1..n as usize {
        let z = truth[i - 1].between(&truth[i]);
        let z = Pose2::new(
            z.x + odo_noise.sample(&mut rng),
            z.y + odo_noise.sample(&mut rng),
            z.theta + 0.5 * odo_noise.sample(&mut rng),
        );
        g.add(Factor::between_pose2(
            Key::pose(i as u64 - 1),
            Key::pose(i as u64),
            z,
            sig3(),
        ))
        .unwrap();
        odo_pose = odo_pose.compose(&z);
        init.insert_pose(Key::pose(i as u64), odo_pose).unwrap();
    }
    // true loop closures: pairs of poses within 2 m of each other, at least 10 steps apart
    let mut closures = 0;
    for i in (10..n as usize).step_by(3) {
        for j in (0..i - 10).step_by(7) {
            let (a, b) = (&truth[j], &truth[i]);
            if (a.x - b.x).hypot(a.y - b.y) < 2.0 {
                g.add(
                    Factor::between_pose2(
                        Key::pose(j as u64),
                        Key::pose(i as u64),
                        a.between(b),
                        sig3(),
                    )
                    .with_robust(kernel),
                )
                .unwrap();
                closures += 1;
            }
        }
    }
    assert!(closures >= 5, "{closures} true closures");
    let clean = g.clone();
    let first_outlier = g.len();
    let wrong = (outlier_ratio / (1.0 - outlier_ratio) * closures as f64).round() as usize;
    for _ in 0..wrong {
        let i = rng.random_range(2..n);
        let j = rng.random_range(0..i - 1);
        let z = Pose2::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-3.1..3.1),
        );
        g.add(Factor::between_pose2(Key::pose(j), Key::pose(i), z, sig3()).with_robust(kernel))
            .unwrap();
    }
    Outliers {
        graph: g,
        clean,
        initial: init,
        first_outlier,
    }
}

fn max_position_diff(a: &Values, b: &Values, n: u64) -> f64 {
    (0..n)
        .map(|i| {
            let (p, q) = (a.pose(Key::pose(i)).unwrap(), b.pose(Key::pose(i)).unwrap());
            (p.x - q.x).hypot(p.y - q.y)
        })
        .fold(0.0, f64::max)
}

/// Every kernel, batch LM from the odometry guess: a few gross wrong closures move the
/// estimate far less than under least squares.
#[test]
fn every_kernel_downweights_wrong_closures_in_batch_lm() {
    let n = 150;
    let plain = pose_graph(3, n, 0.1, RobustKernel::None);
    let reference = LevenbergMarquardt::default()
        .optimize(&plain.clean, &plain.initial)
        .unwrap();
    let ls = LevenbergMarquardt::default()
        .optimize(&plain.graph, &plain.initial)
        .unwrap();
    let ls_diff = max_position_diff(&ls.values, &reference.values, n);
    assert!(
        ls_diff > 1.0,
        "least squares should be pulled off by the outliers: {ls_diff}"
    );
    for k in KERNELS {
        let o = pose_graph(3, n, 0.1, k);
        let r = LevenbergMarquardt::default()
            .optimize(&o.graph, &o.initial)
            .unwrap();
        let diff = max_position_diff(&r.values, &reference.values, n);
        assert!(
            diff < 0.25 * ls_diff,
            "{k:?}: max position error {diff} m vs least squares {ls_diff} m"
        );
        // the reported error is the robust cost
        assert!((r.final_error - o.graph.error(&r.values).unwrap()).abs() < 1e-9 * r.final_error);
    }
}

/// Every kernel: the incremental solver (one update per pose, iSAM2) reaches the batch
/// robust minimum.
#[test]
fn every_kernel_in_the_incremental_solver_reaches_the_batch_minimum() {
    let n = 120;
    for k in KERNELS {
        let o = pose_graph(5, n, 0.1, k);
        let batch = LevenbergMarquardt::default()
            .optimize(&o.graph, &o.initial)
            .unwrap();
        let mut inc = IncrementalSolver::new(IncrementalParams::default());
        for step in pose_by_pose(&o.graph) {
            let nv = step_initial_values(&step, inc.estimate(), &o.initial);
            inc.update(&step.factors, &nv).unwrap();
        }
        let e_inc = inc.error().unwrap();
        // robust costs are non-convex and iSAM2 relinearises (and so reweights) only the
        // variables that moved more than the threshold: the two may settle in nearby minima
        // (measured: within 4 % in cost and 2 cm for Geman-McClure); they must agree closely
        let diff = max_position_diff(inc.estimate(), &batch.values, n);
        assert!(
            e_inc <= batch.final_error * 1.05 + 1e-6 && diff < 0.05,
            "{k:?}: incremental error {e_inc} vs batch {}, max position diff {diff} m",
            batch.final_error
        );
    }
}

fn check_gnc(loss: GncLoss, ratio: f64) {
    let n = 200;
    let o = pose_graph(11, n, ratio, RobustKernel::None);
    let reference = LevenbergMarquardt::default()
        .optimize(&o.clean, &o.initial)
        .unwrap();
    let params = GncParams {
        loss,
        ..Default::default()
    };
    let r = Gnc::new(params).optimize(&o.graph, &o.initial).unwrap();
    assert!(
        matches!(
            r.termination,
            GncTermination::CostConverged
                | GncTermination::MuConverged
                | GncTermination::WeightsConverged
        ),
        "{loss:?}: stopped with {:?}",
        r.termination
    );
    assert!(r.failure.is_none());
    let diff = max_position_diff(&r.values, &reference.values, n);
    assert!(
        diff < 0.05,
        "{loss:?} at {ratio}: max position error {diff} m"
    );
    assert_eq!(r.weights.len(), o.graph.len());
    for (i, f) in o.graph.factors().iter().enumerate() {
        let w = r.weights[i];
        if KnownInliers::PriorsAndOdometry.contains(f) {
            assert_eq!(w, 1.0, "known inlier {i} reweighted");
        } else if i >= o.first_outlier {
            assert!(w < 0.05, "{loss:?}: wrong closure {i} kept with weight {w}");
        } else {
            assert!(w > 0.5, "{loss:?}: true closure {i} rejected (weight {w})");
        }
    }
    assert_eq!(r.inliers().len(), o.first_outlier);
}

#[test]
fn gnc_gm_rejects_half_the_loop_closures_wrong() {
    check_gnc(GncLoss::GemanMcClure, 0.5);
}

#[test]
fn gnc_tls_rejects_half_the_loop_closures_wrong() {
    check_gnc(GncLoss::TruncatedLeastSquares, 0.5);
}

#[test]
fn gnc_gm_with_few_wrong_closures() {
    check_gnc(GncLoss::GemanMcClure, 0.1);
}

/// Variable updates on a system of the non-zero weights only (rebuilt as the weights change)
/// give the same GNC run as one system of every factor, up to rounding.
#[test]
fn gnc_dropping_zero_weights_changes_nothing_but_rounding() {
    let n = 200;
    let o = pose_graph(11, n, 0.5, RobustKernel::None);
    let run = |drop_zero_weights| {
        Gnc::new(GncParams {
            drop_zero_weights,
            recheck_rounds: 0,
            ..Default::default()
        })
        .optimize(&o.graph, &o.initial)
        .unwrap()
    };
    let (a, b) = (run(true), run(false));
    assert!(a.weights.contains(&0.0), "no zero weight: nothing dropped");
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.termination, b.termination);
    for (wa, wb) in a.weights.iter().zip(&b.weights) {
        assert!((wa - wb).abs() < 1e-6, "{wa} vs {wb}");
    }
    assert!(max_position_diff(&a.values, &b.values, n) < 1e-6);
    assert!((a.weighted_cost - b.weighted_cost).abs() <= 1e-6 * b.weighted_cost.max(1.0));
}

/// With the re-check on (the default) the weights end binary, every wrong closure rejected
/// and every true one kept, at the least-squares minimum of the true closures.
#[test]
fn gnc_recheck_ends_at_the_clean_minimum() {
    let n = 200;
    let o = pose_graph(11, n, 0.5, RobustKernel::None);
    let r = Gnc::default().optimize(&o.graph, &o.initial).unwrap();
    assert!(r.recheck_rounds >= 1);
    assert!(r.weights.iter().all(|w| *w == 0.0 || *w == 1.0));
    assert_eq!(r.inliers().len(), o.first_outlier);
    let reference = LevenbergMarquardt::default()
        .optimize(&o.clean, &o.initial)
        .unwrap();
    assert!(max_position_diff(&r.values, &reference.values, n) < 1e-4);
    let off = Gnc::new(GncParams {
        recheck_rounds: 0,
        ..Default::default()
    })
    .optimize(&o.graph, &o.initial)
    .unwrap();
    assert_eq!(off.recheck_rounds, 0);
}

/// On a graph without wrong closures GNC stops early (nothing above the inlier thresholds)
/// or keeps every factor, and returns the least-squares minimum.
#[test]
fn gnc_without_outliers_is_least_squares() {
    let n = 100;
    let o = pose_graph(13, n, 0.0, RobustKernel::None);
    let reference = LevenbergMarquardt::default()
        .optimize(&o.graph, &o.initial)
        .unwrap();
    for loss in [GncLoss::GemanMcClure, GncLoss::TruncatedLeastSquares] {
        let r = Gnc::new(GncParams {
            loss,
            ..Default::default()
        })
        .optimize(&o.graph, &o.initial)
        .unwrap();
        assert!(
            r.weights.iter().all(|w| *w > 0.5),
            "{loss:?}: {:?}",
            r.termination
        );
        assert!(max_position_diff(&r.values, &reference.values, n) < 1e-2);
    }
    // every factor a known inlier: nothing to estimate
    let all = vec![true; o.graph.len()];
    let r = Gnc::default()
        .optimize_with_known_inliers(&o.graph, &o.initial, &all)
        .unwrap();
    assert_eq!(r.termination, GncTermination::NoOutliers);
    assert!((r.weighted_cost - reference.final_error).abs() < 1e-9 * reference.final_error);
}

/// Bad input: a wrong-sized mask and bad parameters are typed errors, never panics.
#[test]
fn gnc_bad_input_is_a_typed_error() {
    let o = pose_graph(17, 100, 0.3, RobustKernel::None);
    let e = Gnc::default()
        .optimize_with_known_inliers(&o.graph, &o.initial, &[true])
        .unwrap_err();
    assert!(matches!(e, SolverError::InvalidParameter(_)), "{e}");
    let e = Gnc::new(GncParams {
        mu_step: 0.5,
        ..Default::default()
    })
    .optimize(&o.graph, &o.initial)
    .unwrap_err();
    assert!(e.to_string().contains("mu_step"), "{e}");
}

/// Stopping on `max_iterations` still returns the last estimate, its weights and the reason.
#[test]
fn gnc_max_iterations_returns_the_last_estimate() {
    let o = pose_graph(19, 100, 0.5, RobustKernel::None);
    let r = Gnc::new(GncParams {
        max_iterations: 2,
        ..Default::default()
    })
    .optimize(&o.graph, &o.initial)
    .unwrap();
    assert_eq!(r.termination, GncTermination::MaxIterations);
    assert_eq!(r.iterations, 2);
    assert!(r.weighted_cost.is_finite());
    assert_eq!(r.values.len(), o.initial.len());
}
