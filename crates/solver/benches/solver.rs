//! Criterion benches: the per-step update of an NL-SLAM-sized graph (≈500 poses, 40 landmarks,
//! 8 waypoints, waypoint marginals included; incremental vs a warm batch re-solve measured in the
//! same run), batch LM on real datasets, and robust solves (Huber LM, GNC) of INTEL with 30 %
//! wrong loop closures. `cargo bench -p nlslam-solver`.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nlslam_seed::{Purpose, Stream};
use nlslam_solver::*;
use rand::RngExt;
use rand_distr::{Distribution, Normal};
use std::hint::black_box;

const POSES: u64 = 500;
const LANDMARKS: u64 = 40;
const WAYPOINTS: u64 = 8;

/// The update steps of a synthetic NL-SLAM episode: a language-inferred graph (waypoints
/// chained by transitions, landmarks related to waypoints) then one step per pose (odometry and
/// range-bearing detections of landmarks within 4 m).
fn episode() -> Vec<(Vec<Factor>, Values)> {
    let mut rng = Stream::new(1, "solver-bench", Purpose::Other("bench"));
    let n = Normal::new(0.0, 1.0).unwrap();
    let odo = Gaussian::from_sigmas(&[0.05, 0.05, 0.02]).unwrap();
    let det = Gaussian::from_sigmas(&[0.05, 0.15]).unwrap();
    let rel = Gaussian::from_sigmas(&[1.0, 1.0]).unwrap();
    let trans = Gaussian::from_sigmas(&[2.0, 2.0, 0.5]).unwrap();
    // ground-truth loop-ish trajectory
    let mut truth = vec![Pose2::identity()];
    for i in 1..POSES {
        let turn = if (i / 60) % 2 == 0 { 0.03 } else { -0.02 };
        truth.push(truth[i as usize - 1].compose(&Pose2::new(0.25, 0.0, turn)));
    }
    let lms: Vec<Point2> = (0..LANDMARKS)
        .map(|k| {
            truth[(k * POSES / LANDMARKS) as usize]
                .transform_from(&Point2::new(1.0, if k % 2 == 0 { 1.5 } else { -1.5 }))
        })
        .collect();
    let mut steps = vec![];
    // step 0: inferred graph + first pose
    let mut f0 = vec![Factor::prior_pose2(
        Key::pose(0),
        truth[0],
        Gaussian::from_sigmas(&[1e-3, 1e-3, 1e-4]).unwrap(),
    )];
    let mut v0 = Values::new();
    v0.insert_pose(Key::pose(0), truth[0]).unwrap();
    let wp = |j: u64| truth[((j + 1) * POSES / (WAYPOINTS + 1)) as usize];
    f0.push(Factor::between_pose2(
        Key::pose(0),
        Key::waypoint(0),
        truth[0].between(&wp(0)),
        trans,
    ));
    for j in 0..WAYPOINTS {
        v0.insert_pose(
            Key::waypoint(j),
            wp(j).retract(&nalgebra::Vector3::new(0.5, -0.3, 0.1)),
        )
        .unwrap();
        if j > 0 {
            f0.push(Factor::between_pose2(
                Key::waypoint(j - 1),
                Key::waypoint(j),
                wp(j - 1).between(&wp(j)),
                trans,
            ));
        }
    }
    for k in 0..LANDMARKS {
        let j = (k * WAYPOINTS / LANDMARKS).min(WAYPOINTS - 1);
        f0.push(Factor::waypoint_landmark(
            Key::waypoint(j),
            Key::landmark(k),
            wp(j).transform_to(&lms[k as usize]),
            rel,
        ));
        v0.insert_point(
            Key::landmark(k),
            wp(j).transform_from(&wp(j).transform_to(&lms[k as usize])),
        )
        .unwrap();
    }
    steps.push((f0, v0));
    let mut est = truth[0];
    for i in 1..POSES {
        let z = truth[i as usize - 1].between(&truth[i as usize]);
        let zn = Pose2::new(
            z.x + 0.02 * n.sample(&mut rng),
            z.y + 0.02 * n.sample(&mut rng),
            z.theta + 0.01 * n.sample(&mut rng),
        );
        est = est.compose(&zn);
        let mut fs = vec![Factor::between_pose2(
            Key::pose(i - 1),
            Key::pose(i),
            zn,
            odo,
        )];
        let mut v = Values::new();
        v.insert_pose(Key::pose(i), est).unwrap();
        for (k, l) in lms.iter().enumerate() {
            let q = truth[i as usize].transform_to(l);
            if q.norm() < 4.0 && rng.random::<f64>() < 0.5 {
                fs.push(Factor::range_bearing(
                    Key::pose(i),
                    Key::landmark(k as u64),
                    q.y.atan2(q.x) + 0.05 * n.sample(&mut rng),
                    q.norm() + 0.1 * n.sample(&mut rng),
                    det,
                ));
            }
        }
        steps.push((fs, v));
    }
    steps
}

fn per_step(c: &mut Criterion) {
    set_sequential();
    let steps = episode();
    let waypoints: Vec<Key> = (0..WAYPOINTS).map(Key::waypoint).collect();
    // state just before the last step
    let mut inc = IncrementalSolver::new(IncrementalParams::default());
    for (f, v) in &steps[..steps.len() - 1] {
        inc.update(f, v).unwrap();
        inc.marginal_covariances(&waypoints).unwrap();
    }
    let (last_f, last_v) = steps.last().unwrap().clone();
    let mut g = c.benchmark_group("per_step_500_poses_40_landmarks_8_waypoints");
    g.sample_size(30);
    g.bench_function("incremental_update_plus_waypoint_marginals", |b| {
        b.iter_batched(
            || clone_solver(&steps),
            |mut s| {
                s.update(&last_f, &last_v).unwrap();
                black_box(s.marginal_covariances(&waypoints).unwrap())
            },
            BatchSize::LargeInput,
        )
    });
    g.bench_function("baseline_batch_lm_plus_marginals", |b| {
        let mut graph = inc.graph().clone();
        for f in &last_f {
            graph.add(*f).unwrap();
        }
        let mut vals = inc.estimate().clone();
        vals.extend(&last_v).unwrap();
        b.iter(|| {
            let r = LevenbergMarquardt::default()
                .optimize(&graph, &vals)
                .unwrap();
            let m = Marginals::new(&graph, &r.values).unwrap();
            black_box(m.marginal_covariances(&waypoints).unwrap())
        })
    });
    g.finish();
}

/// A solver fed all steps but the last (rebuilt per sample: the solver is not `Clone`).
fn clone_solver(steps: &[(Vec<Factor>, Values)]) -> IncrementalSolver {
    thread_local! {
        static CACHE: std::cell::RefCell<Option<(FactorGraph, Values)>> = const { std::cell::RefCell::new(None) };
    }
    let (graph, values) = CACHE.with(|c| {
        let mut c = c.borrow_mut();
        if c.is_none() {
            let mut s = IncrementalSolver::new(IncrementalParams::default());
            for (f, v) in &steps[..steps.len() - 1] {
                s.update(f, v).unwrap();
            }
            *c = Some((s.graph().clone(), s.estimate().clone()));
        }
        c.clone().unwrap()
    });
    // one tree update over the whole graph builds the Bayes tree (outside the timed part)
    let mut s = IncrementalSolver::new(IncrementalParams {
        leaf_shortcut: false,
        max_iterations: 1,
        ..Default::default()
    });
    s.update(graph.factors(), &values).unwrap();
    let mut s2 = s;
    s2.set_params(IncrementalParams::default());
    s2
}

fn batch(c: &mut Criterion) {
    set_sequential();
    let data = nlslam_shared_data::path("posegraphs");
    let mut g = c.benchmark_group("batch_lm");
    g.sample_size(10);
    for file in ["intel.g2o", "M3500.g2o", "example.graph"] {
        let Ok(mut ds) = io::read(&data.join(file), None) else {
            continue;
        };
        ds.anchor_first_pose([1e-3, 1e-3, 1e-4]).unwrap();
        g.bench_function(file, |b| {
            b.iter(|| {
                black_box(
                    LevenbergMarquardt::default()
                        .optimize(&ds.graph, &ds.initial)
                        .unwrap(),
                )
            })
        });
    }
    g.finish();
}

/// INTEL with 30 % wrong loop closures (uniform: random pose pairs, random relative poses,
/// the information of the file's first loop closure; seeded), solved by least-squares LM
/// (the reference in the same run), LM with a Huber kernel on the loop closures, and GNC (TLS).
fn robust(c: &mut Criterion) {
    set_sequential();
    let data = nlslam_shared_data::path("posegraphs");
    let Ok(mut ds) = io::read(&data.join("intel.g2o"), None) else {
        return;
    };
    let odometry = |f: &Factor| {
        let k = f.keys();
        k.len() == 2 && k[1].index() == k[0].index() + 1
    };
    let closures: Vec<Factor> = ds
        .graph
        .factors()
        .iter()
        .filter(|f| !odometry(f))
        .copied()
        .collect();
    let noise = closures[0].noise;
    let wrong = (0.3 / 0.7 * closures.len() as f64).round() as usize;
    let n = ds.num_poses as u64;
    let mut rng = Stream::new(1, "bench-robust-intel", Purpose::Other("outliers"));
    for _ in 0..wrong {
        let i = rng.random_range(2..n);
        let j = rng.random_range(0..i - 1);
        let m = Pose2::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-3.1..3.1),
        );
        ds.graph
            .add(Factor::between_pose2(Key::pose(j), Key::pose(i), m, noise))
            .unwrap();
    }
    ds.anchor_first_pose([1e-3, 1e-3, 1e-4]).unwrap();
    let mut huber = FactorGraph::new();
    for f in ds.graph.factors() {
        let known = KnownInliers::PriorsAndOdometry.contains(f);
        huber
            .add(if known {
                *f
            } else {
                f.with_robust(RobustKernel::HUBER)
            })
            .unwrap();
    }
    let mut g = c.benchmark_group("robust_intel_30pct");
    g.sample_size(10);
    g.bench_function("least_squares_lm", |b| {
        b.iter(|| {
            black_box(
                LevenbergMarquardt::default()
                    .optimize(&ds.graph, &ds.initial)
                    .unwrap(),
            )
        })
    });
    g.bench_function("huber_lm", |b| {
        b.iter(|| {
            black_box(
                LevenbergMarquardt::default()
                    .optimize(&huber, &ds.initial)
                    .unwrap(),
            )
        })
    });
    g.bench_function("gnc_tls", |b| {
        b.iter(|| black_box(Gnc::default().optimize(&ds.graph, &ds.initial).unwrap()))
    });
    g.bench_function("gnc_gm", |b| {
        let p = GncParams {
            loss: GncLoss::GemanMcClure,
            ..Default::default()
        };
        b.iter(|| black_box(Gnc::new(p).optimize(&ds.graph, &ds.initial).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, per_step, batch, robust);
criterion_main!(benches);
