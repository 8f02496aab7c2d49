//! The iSAM2 engine behind `IncrementalSolver`: pose-by-pose replays reach the batch minimum
//! (random graphs, INTEL and M3500 prefixes), marginals match the batch ones, runs are
//! deterministic. Data: `../shared/data/posegraphs` beside the repository.

use nlslam_seed::{Purpose, Stream};
use nlslam_solver::incremental::{pose_by_pose, step_initial_values};
use nlslam_solver::*;
use rand::RngExt;
use std::path::PathBuf;

fn data() -> PathBuf {
    nlslam_shared_data::path("posegraphs")
}

fn sig3() -> Gaussian {
    Gaussian::from_sigmas(&[0.1, 0.1, 0.05]).unwrap()
}

/// A random pose graph with loop closures and landmarks (range-bearing and pose-point), noisy
/// initial values.
fn random_graph(seed: u64, n: u64) -> (FactorGraph, Values) {
    let mut rng = Stream::new(seed, "isam2-test", Purpose::Other("test"));
    let det = Gaussian::from_sigmas(&[0.05, 0.2]).unwrap();
    let mut g = FactorGraph::new();
    let mut v = Values::new();
    let mut truth = vec![Pose2::identity()];
    g.add(Factor::prior_pose2(
        Key::pose(0),
        truth[0],
        Gaussian::from_sigmas(&[1e-2, 1e-2, 1e-3]).unwrap(),
    ))
    .unwrap();
    v.insert_pose(Key::pose(0), truth[0]).unwrap();
    let mut n_lm = 0;
    for i in 1..n {
        let z = Pose2::new(
            rng.random_range(0.5..1.5),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.6..0.6),
        );
        let p = truth[i as usize - 1].compose(&z);
        truth.push(p);
        g.add(Factor::between_pose2(
            Key::pose(i - 1),
            Key::pose(i),
            z,
            sig3(),
        ))
        .unwrap();
        v.insert_pose(
            Key::pose(i),
            p.retract(&nalgebra::Vector3::new(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.1..0.1),
            )),
        )
        .unwrap();
        if i > 4 && rng.random::<f64>() < 0.3 {
            let j = rng.random_range(0..i - 2);
            let zl = truth[j as usize]
                .between(&p)
                .retract(&nalgebra::Vector3::new(0.05, -0.05, 0.02));
            g.add(Factor::between_pose2(
                Key::pose(j),
                Key::pose(i),
                zl,
                sig3(),
            ))
            .unwrap();
        }
        if rng.random::<f64>() < 0.15 {
            let l = Key::landmark(n_lm);
            n_lm += 1;
            let w = p.transform_from(&Point2::new(2.0, 1.0));
            v.insert_point(l, Point2::new(w.x + 0.2, w.y - 0.1))
                .unwrap();
            g.add(Factor::range_bearing(
                Key::pose(i),
                l,
                0.5f64.atan2(1.0),
                5f64.sqrt(),
                det,
            ))
            .unwrap();
            let k = rng.random_range(0..=i);
            g.add(Factor::pose_point(
                Key::pose(k),
                l,
                truth[k as usize].transform_to(&w),
                det,
            ))
            .unwrap();
        }
    }
    (g, v)
}

/// Feeds `graph` pose by pose; returns the solver.
fn replay(graph: &FactorGraph, initial: &Values, params: IncrementalParams) -> IncrementalSolver {
    let mut inc = IncrementalSolver::new(params);
    for step in pose_by_pose(graph) {
        let nv = step_initial_values(&step, inc.estimate(), initial);
        inc.update(&step.factors, &nv).unwrap();
    }
    inc
}

fn prefix(graph: &FactorGraph, max_pose: u64) -> FactorGraph {
    let mut g = FactorGraph::new();
    for f in graph.factors() {
        if f.keys().iter().all(|k| k.index() < max_pose) {
            g.add(*f).unwrap();
        }
    }
    g
}

#[test]
fn random_graphs_reach_the_batch_minimum() {
    for seed in 0..4 {
        let (g, v) = random_graph(seed, 120);
        let batch = LevenbergMarquardt::default().optimize(&g, &v).unwrap();
        // iSAM2 defaults: within the relinearisation threshold's reach of the minimum (these
        // graphs start 0.3 m / 0.1 rad off, far more than the datasets)
        let inc = replay(&g, &v, IncrementalParams::default());
        let e = inc.error().unwrap();
        assert!(
            e <= batch.final_error * (1.0 + 5e-2),
            "seed {seed}: {e} vs {}",
            batch.final_error
        );
        // with Gauss-Newton iterations per update, the minimum itself
        let inc = replay(
            &g,
            &v,
            IncrementalParams {
                max_iterations: 10,
                ..Default::default()
            },
        );
        let e = inc.error().unwrap();
        assert!(
            (e - batch.final_error).abs() <= 1e-6 * batch.final_error,
            "seed {seed}: {e} vs {}",
            batch.final_error
        );
    }
}

#[test]
fn marginals_match_batch_marginals() {
    let (g, v) = random_graph(9, 80);
    let mut inc = replay(
        &g,
        &v,
        IncrementalParams {
            max_iterations: 10,
            ..Default::default()
        },
    );
    let keys: Vec<Key> = inc.estimate().keys().collect();
    let got = inc.marginal_covariances(&keys).unwrap();
    let m = Marginals::new(&g, inc.estimate()).unwrap();
    for (k, c) in keys.iter().zip(&got) {
        let want = m.marginal_covariance(*k).unwrap();
        assert!(
            (&want - c).norm() <= 1e-6 * want.norm(),
            "{k}: {want} vs {c}"
        );
    }
    // after relinearize_all the tree is rebuilt at the optimum: the batch marginals exactly
    inc.relinearize_all().unwrap();
    let got = inc.marginal_covariances(&keys).unwrap();
    let m = Marginals::new(&g, inc.estimate()).unwrap();
    for (k, c) in keys.iter().zip(&got) {
        let want = m.marginal_covariance(*k).unwrap();
        assert!((&want - c).norm() <= 1e-9 * want.norm(), "{k}");
    }
    assert!(matches!(
        inc.marginal_covariances(&[Key::pose(10_000)]),
        Err(SolverError::UnknownKey(_))
    ));
}

#[test]
fn marginals_between_updates_with_leaf_shortcuts() {
    // queries after leaf-only updates hand the pending leaves to the tree first
    let (g, v) = random_graph(3, 60);
    let mut inc = IncrementalSolver::new(IncrementalParams::default());
    for step in pose_by_pose(&g) {
        let nv = step_initial_values(&step, inc.estimate(), &v);
        inc.update(&step.factors, &nv).unwrap();
        let last = *step.new_keys.last().unwrap_or(&Key::pose(0));
        let c = inc.marginal_covariances(&[last, Key::pose(0)]).unwrap();
        assert!(c.iter().all(|m| m[(0, 0)] > 0.0 && m[(1, 1)] > 0.0));
    }
}

#[test]
fn replay_is_deterministic() {
    let (g, v) = random_graph(5, 100);
    let a = replay(&g, &v, IncrementalParams::default());
    let b = replay(&g, &v, IncrementalParams::default());
    assert_eq!(a.estimate(), b.estimate());
}

fn dataset_prefix(file: &str, poses: u64, tol: f64) {
    let mut ds = io::read(&data().join(file), None).unwrap();
    ds.anchor_first_pose([1e-3, 1e-3, 1e-4]).unwrap();
    let g = prefix(&ds.graph, poses);
    let mut init = Values::new();
    for f in g.factors() {
        for k in f.keys() {
            init.set(*k, *ds.initial.get(*k).unwrap());
        }
    }
    let batch = LevenbergMarquardt::default().optimize(&g, &init).unwrap();
    let mut inc = replay(&g, &init, IncrementalParams::default());
    // hand the trailing leaf-shortcut poses to the tree (a marginal query does)
    inc.marginal_covariances(&[Key::pose(0)]).unwrap();
    let e = inc.error().unwrap();
    assert!(
        e <= batch.final_error * (1.0 + tol),
        "{file}: {e} vs batch {}",
        batch.final_error
    );
}

#[test]
fn intel_prefix_reaches_the_batch_minimum() {
    dataset_prefix("intel.g2o", 600, 2e-3);
}

#[test]
fn m3500_prefix_reaches_the_batch_minimum() {
    dataset_prefix("M3500.g2o", 1000, 2e-3);
}
