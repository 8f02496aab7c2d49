//! Optimisers, marginals and typed errors on small graphs.

use nalgebra::{DMatrix, DVector};
use nlslam_seed::{Purpose, Stream};
use nlslam_solver::*;
use rand::RngExt;
use rand_distr::{Distribution, Normal};

fn sig3() -> Gaussian {
    Gaussian::from_sigmas(&[0.1, 0.1, 0.05]).unwrap()
}

/// A random small SLAM graph: a chain of poses with loop closures, landmarks seen by
/// range-bearing and pose-point factors, a waypoint with a relation; noisy initial values.
fn random_graph(seed: u64, n_poses: u64, n_lm: u64) -> (FactorGraph, Values) {
    let mut rng = Stream::new(seed, "solver-random-graph", Purpose::Other("test"));
    let noise = Normal::new(0.0, 0.05).unwrap();
    let mut g = FactorGraph::new();
    let mut v = Values::new();
    let mut truth = vec![Pose2::identity()];
    for i in 1..n_poses {
        let step = Pose2::new(
            rng.random_range(0.5..1.5),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.6..0.6),
        );
        truth.push(truth[i as usize - 1].compose(&step));
    }
    g.add(Factor::prior_pose2(
        Key::pose(0),
        truth[0],
        Gaussian::from_sigmas(&[1e-2, 1e-2, 1e-3]).unwrap(),
    ))
    .unwrap();
    for i in 1..n_poses {
        let z = truth[i as usize - 1].between(&truth[i as usize]);
        g.add(Factor::between_pose2(
            Key::pose(i - 1),
            Key::pose(i),
            z,
            sig3(),
        ))
        .unwrap();
        if i >= 5 && i % 4 == 0 {
            let j = rng.random_range(0..i - 2);
            let z = truth[j as usize].between(&truth[i as usize]);
            g.add(Factor::between_pose2(Key::pose(j), Key::pose(i), z, sig3()))
                .unwrap();
        }
    }
    let mut lms = vec![];
    for k in 0..n_lm {
        let p = truth[rng.random_range(0..n_poses) as usize].transform_from(&Point2::new(2.0, 1.0));
        lms.push(p);
        for _ in 0..3 {
            let i = rng.random_range(0..n_poses);
            let q = truth[i as usize].transform_to(&p);
            if k % 2 == 0 {
                g.add(Factor::range_bearing(
                    Key::pose(i),
                    Key::landmark(k),
                    q.y.atan2(q.x),
                    q.norm(),
                    Gaussian::from_sigmas(&[0.05, 0.1]).unwrap(),
                ))
                .unwrap();
            } else {
                g.add(Factor::pose_point(
                    Key::pose(i),
                    Key::landmark(k),
                    q,
                    Gaussian::from_sigmas(&[0.1, 0.1]).unwrap(),
                ))
                .unwrap();
            }
        }
        v.insert_point(
            Key::landmark(k),
            p + Point2::new(noise.sample(&mut rng), noise.sample(&mut rng)),
        )
        .unwrap();
    }
    // a waypoint between two poses, with a relation to landmark 0
    let w = truth[1];
    g.add(Factor::between_pose2(
        Key::pose(1),
        Key::waypoint(0),
        Pose2::identity(),
        sig3(),
    ))
    .unwrap();
    g.add(Factor::waypoint_landmark(
        Key::waypoint(0),
        Key::landmark(0),
        w.transform_to(&lms[0]),
        Gaussian::from_sigmas(&[0.5, 0.5]).unwrap(),
    ))
    .unwrap();
    v.insert_pose(
        Key::waypoint(0),
        Pose2::new(w.x + 0.1, w.y - 0.1, w.theta + 0.05),
    )
    .unwrap();
    for (i, t) in truth.iter().enumerate() {
        v.insert_pose(
            Key::pose(i as u64),
            Pose2::new(
                t.x + noise.sample(&mut rng),
                t.y + noise.sample(&mut rng),
                t.theta + 0.2 * noise.sample(&mut rng),
            ),
        )
        .unwrap();
    }
    (g, v)
}

/// Dense J (whitened) at `values`, columns in the order of `keys`, by central differences of
/// the whitened residuals — an independent path to H = JᵀJ.
fn dense_hessian(g: &FactorGraph, values: &Values, keys: &[Key]) -> DMatrix<f64> {
    let mut off = std::collections::BTreeMap::new();
    let mut n = 0;
    for k in keys {
        off.insert(*k, n);
        n += values.get(*k).unwrap().dim();
    }
    let m: usize = g.factors().iter().map(|f| f.measurement.dim()).sum();
    let mut j = DMatrix::<f64>::zeros(m, n);
    let mut row = 0;
    for f in g.factors() {
        let ks = f.keys();
        let a = *values.get(ks[0]).unwrap();
        let b = if ks.len() == 2 {
            *values.get(ks[1]).unwrap()
        } else {
            a
        };
        let d = f.measurement.dim();
        let num = testing::numerical_jacobians(f, &a, &b, 1e-6);
        let r = f.noise.sqrt_information();
        for (s, k) in ks.iter().enumerate() {
            let jw = r * num[s];
            let o = off[k];
            for p in 0..d {
                for q in 0..values.get(*k).unwrap().dim() {
                    j[(row + p, o + q)] += jw[(p, q)];
                }
            }
        }
        row += d;
    }
    j.transpose() * j
}

#[test]
fn gn_and_lm_reach_the_same_minimum_with_zero_gradient() {
    for seed in 0..5 {
        let (g, v) = random_graph(seed, 40, 6);
        let lm = LevenbergMarquardt::default().optimize(&g, &v).unwrap();
        let gn = GaussNewton::default().optimize(&g, &v).unwrap();
        assert_eq!(lm.termination, Termination::Converged);
        assert!(lm.final_error < lm.initial_error);
        assert!(
            (lm.final_error - gn.final_error).abs() <= 1e-6 * lm.final_error.max(1.0),
            "{} vs {}",
            lm.final_error,
            gn.final_error
        );
        // noiseless measurements: the minimum is (nearly) zero
        assert!(lm.final_error < 1e-6, "seed {seed}: {}", lm.final_error);
        assert!((g.error(&lm.values).unwrap() - lm.final_error).abs() < 1e-12);
    }
}

#[test]
fn marginals_agree_with_dense_inverse() {
    for seed in 0..4 {
        let (g, v) = random_graph(100 + seed, 25, 5);
        let res = LevenbergMarquardt::default().optimize(&g, &v).unwrap();
        let keys: Vec<Key> = res.values.keys().collect();
        let h = dense_hessian(&g, &res.values, &keys);
        let cov = h.try_inverse().unwrap();
        let m = Marginals::new(&g, &res.values).unwrap();
        let mut off = 0;
        for k in &keys {
            let d = res.values.get(*k).unwrap().dim();
            let dense = cov.view((off, off), (d, d)).into_owned();
            let sparse = m.marginal_covariance(*k).unwrap();
            let rel = (&dense - &sparse).norm() / dense.norm();
            assert!(
                rel < 1e-5,
                "seed {seed} key {k}: rel {rel}\n{dense}\n{sparse}"
            );
            off += d;
        }
        // joint block of two keys, off-diagonal included
        let pick = [Key::waypoint(0), Key::landmark(0)];
        let joint = m.joint_covariance(&pick).unwrap();
        let (ow, ol) = {
            let mut o = 0;
            let mut ow = 0;
            let mut ol = 0;
            for k in &keys {
                if *k == pick[0] {
                    ow = o;
                }
                if *k == pick[1] {
                    ol = o;
                }
                o += res.values.get(*k).unwrap().dim();
            }
            (ow, ol)
        };
        for p in 0..3 {
            for q in 0..2 {
                let d = cov[(ow + p, ol + q)];
                assert!(
                    (joint[(p, 3 + q)] - d).abs() < 1e-5 * cov.norm(),
                    "joint off-diagonal"
                );
            }
        }
    }
}

#[test]
fn optimize_with_marginals_matches_separate_marginals() {
    let (g, v) = random_graph(5, 30, 4);
    let keys = [Key::waypoint(0), Key::landmark(1), Key::pose(29)];
    for lm in [true, false] {
        let (r, m) = if lm {
            LevenbergMarquardt::default()
                .optimize_with_marginals(&g, &v, &keys)
                .unwrap()
        } else {
            GaussNewton::default()
                .optimize_with_marginals(&g, &v, &keys)
                .unwrap()
        };
        let sep = Marginals::new(&g, &r.values)
            .unwrap()
            .marginal_covariances(&keys)
            .unwrap();
        for (a, b) in m.iter().zip(&sep) {
            assert!((a - b).norm() <= 1e-9 * b.norm());
        }
    }
    let e = GaussNewton::default()
        .optimize_with_marginals(&g, &v, &[Key::pose(999)])
        .unwrap_err();
    assert!(matches!(e, SolverError::UnknownKey(_)));
}

#[test]
fn marginal_of_single_prior_is_its_covariance() {
    let mut g = FactorGraph::new();
    let cov = DMatrix::from_row_slice(
        3,
        3,
        &[0.04, 0.01, 0.0, 0.01, 0.09, 0.002, 0.0, 0.002, 0.01],
    );
    g.add(Factor::prior_pose2(
        Key::pose(0),
        Pose2::new(1.0, 2.0, 0.3),
        Gaussian::from_covariance(&cov).unwrap(),
    ))
    .unwrap();
    let mut v = Values::new();
    v.insert_pose(Key::pose(0), Pose2::new(1.0, 2.0, 0.3))
        .unwrap();
    let m = Marginals::new(&g, &v).unwrap();
    let c = m.marginal_covariance(Key::pose(0)).unwrap();
    assert!((c - &cov).norm() < 1e-12);
    let info = m.marginal_information(Key::pose(0)).unwrap();
    assert!((info * cov - DMatrix::identity(3, 3)).norm() < 1e-9);
}

#[test]
fn robust_kernels_downweight_an_outlier() {
    let (mut g, v) = random_graph(9, 30, 1);
    // a gross wrong loop closure
    g.add(Factor::between_pose2(
        Key::pose(3),
        Key::pose(20),
        Pose2::new(50.0, -20.0, 2.0),
        sig3(),
    ))
    .unwrap();
    let plain = LevenbergMarquardt::default().optimize(&g, &v).unwrap();
    let mut gr = FactorGraph::new();
    for (i, f) in g.factors().iter().enumerate() {
        let f = if i == g.len() - 1 {
            f.with_robust(RobustKernel::Cauchy { k: 1.0 })
        } else {
            *f
        };
        gr.add(f).unwrap();
    }
    let robust = LevenbergMarquardt::default().optimize(&gr, &v).unwrap();
    let truth_err = |vals: &Values| {
        let mut gi = FactorGraph::new();
        for f in &g.factors()[..g.len() - 1] {
            gi.add(*f).unwrap();
        }
        gi.error(vals).unwrap()
    };
    assert!(
        truth_err(&robust.values) < 0.01 * truth_err(&plain.values),
        "{} vs {}",
        truth_err(&robust.values),
        truth_err(&plain.values)
    );
    // the loss values
    let h = RobustKernel::Huber { k: 1.0 };
    assert_eq!(h.loss(0.5), 0.125);
    assert_eq!(h.loss(3.0), 2.5);
    assert_eq!(h.weight(4.0), 0.25);
    let c = RobustKernel::Cauchy { k: 2.0 };
    assert!((c.loss(2.0) - 2.0 * 2f64.ln()).abs() < 1e-12);
    assert!((c.weight(2.0) - 0.5).abs() < 1e-12);
}

#[test]
fn noise_model_constructors_agree() {
    let cov = DMatrix::from_row_slice(2, 2, &[0.5, 0.1, 0.1, 0.2]);
    let a = Gaussian::from_covariance(&cov).unwrap();
    let info = cov.clone().try_inverse().unwrap();
    let b = Gaussian::from_information(&info).unwrap();
    assert!((a.information() - &info).norm() < 1e-10);
    assert!((b.covariance() - &cov).norm() < 1e-10);
    let r = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.0, 3.0]);
    let c = Gaussian::from_sqrt_information(&r).unwrap();
    assert!((c.information() - r.transpose() * &r).norm() < 1e-12);
    let s = Gaussian::from_sigmas(&[0.5, 2.0]).unwrap();
    assert!(
        (s.covariance() - DMatrix::from_diagonal(&DVector::from_vec(vec![0.25, 4.0]))).norm()
            < 1e-12
    );
}

// ---------- typed errors ----------

fn two_pose_values() -> Values {
    let mut v = Values::new();
    v.insert_pose(Key::pose(0), Pose2::identity()).unwrap();
    v.insert_pose(Key::pose(1), Pose2::new(1.0, 0.0, 0.0))
        .unwrap();
    v
}

#[test]
fn unanchored_graph_is_a_typed_error() {
    let mut g = FactorGraph::new();
    g.add(Factor::between_pose2(
        Key::pose(0),
        Key::pose(1),
        Pose2::new(1.0, 0.0, 0.0),
        sig3(),
    ))
    .unwrap();
    let e = LevenbergMarquardt::default()
        .optimize(&g, &two_pose_values())
        .unwrap_err();
    assert!(matches!(e, SolverError::Unanchored { .. }), "{e}");
    let e = GaussNewton::default()
        .optimize(&g, &two_pose_values())
        .unwrap_err();
    assert!(matches!(e, SolverError::Unanchored { .. }), "{e}");
}

#[test]
fn singular_system_is_a_typed_error() {
    // a landmark seen only by range-bearing... from a pose at the same point: degenerate,
    // and a landmark with a single range-bearing at zero range has a rank-deficient Jacobian.
    let mut g = FactorGraph::new();
    g.add(Factor::prior_pose2(Key::pose(0), Pose2::identity(), sig3()))
        .unwrap();
    g.add(Factor::range_bearing(
        Key::pose(0),
        Key::landmark(0),
        0.0,
        1.0,
        Gaussian::from_sigmas(&[0.1, 0.1]).unwrap(),
    ))
    .unwrap();
    let mut v = Values::new();
    v.insert_pose(Key::pose(0), Pose2::identity()).unwrap();
    v.insert_point(Key::landmark(0), Point2::new(0.0, 0.0))
        .unwrap();
    let e = GaussNewton::default().optimize(&g, &v).unwrap_err();
    assert!(
        matches!(e, SolverError::Singular { key } if key == Key::landmark(0)),
        "{e}"
    );
    let e = Marginals::new(&g, &v).err().unwrap();
    assert!(matches!(e, SolverError::Singular { .. }), "{e}");
}

#[test]
fn non_finite_measurement_is_a_typed_error() {
    let mut g = FactorGraph::new();
    let e = g
        .add(Factor::between_pose2(
            Key::pose(0),
            Key::pose(1),
            Pose2 {
                x: f64::NAN,
                y: 0.0,
                theta: 0.0,
            },
            sig3(),
        ))
        .unwrap_err();
    assert!(
        matches!(e, SolverError::NonFiniteMeasurement { factor: 0, .. }),
        "{e}"
    );
    let e = g
        .add(Factor::range_bearing(
            Key::pose(0),
            Key::landmark(1),
            0.0,
            f64::INFINITY,
            Gaussian::from_sigmas(&[0.1, 0.1]).unwrap(),
        ))
        .unwrap_err();
    assert!(matches!(e, SolverError::NonFiniteMeasurement { .. }), "{e}");
    assert!(Gaussian::from_sigmas(&[0.1, f64::NAN]).is_err());
    assert!(Gaussian::from_sigmas(&[0.1, 0.0]).is_err());
    assert!(
        Gaussian::from_covariance(&DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0])).is_err()
    );
    let mut v = Values::new();
    assert!(matches!(
        v.insert_pose(
            Key::pose(0),
            Pose2 {
                x: f64::NAN,
                y: 0.0,
                theta: 0.0
            }
        ),
        Err(SolverError::NonFiniteValue(_))
    ));
}

#[test]
fn missing_variable_duplicate_key_and_wrong_type_are_typed_errors() {
    let mut g = FactorGraph::new();
    g.add(Factor::prior_pose2(Key::pose(0), Pose2::identity(), sig3()))
        .unwrap();
    g.add(Factor::between_pose2(
        Key::pose(0),
        Key::pose(2),
        Pose2::identity(),
        sig3(),
    ))
    .unwrap();
    let e = LevenbergMarquardt::default()
        .optimize(&g, &two_pose_values())
        .unwrap_err();
    assert!(
        matches!(e, SolverError::MissingVariable { factor: 1, key } if key == Key::pose(2)),
        "{e}"
    );
    let mut v = two_pose_values();
    let e = v.insert_pose(Key::pose(1), Pose2::identity()).unwrap_err();
    assert!(matches!(e, SolverError::DuplicateKey(k) if k == Key::pose(1)));
    let e = FactorGraph::new()
        .add(Factor::between_pose2(
            Key::pose(0),
            Key::pose(0),
            Pose2::identity(),
            sig3(),
        ))
        .unwrap_err();
    assert!(matches!(e, SolverError::DuplicateKey(_)));
    let mut g = FactorGraph::new();
    g.add(Factor::prior_point2(
        Key::pose(0),
        Point2::zeros(),
        Gaussian::from_sigmas(&[1.0, 1.0]).unwrap(),
    ))
    .unwrap();
    let e = GaussNewton::default()
        .optimize(&g, &two_pose_values())
        .unwrap_err();
    assert!(matches!(e, SolverError::WrongVariableType { .. }), "{e}");
    // noise dimension must match the residual
    let e = FactorGraph::new()
        .add(Factor::prior_pose2(
            Key::pose(0),
            Pose2::identity(),
            Gaussian::from_sigmas(&[1.0]).unwrap(),
        ))
        .unwrap_err();
    assert!(matches!(e, SolverError::InvalidNoise(_)));
}

// ---------- incremental ----------

#[test]
fn incremental_matches_batch_and_gives_marginals() {
    let (g, v) = random_graph(42, 60, 6);
    let mut inc = IncrementalSolver::new(IncrementalParams::default());
    // feed factors in order; each update brings the values its factors first need
    let mut known = std::collections::BTreeSet::new();
    let mut pending: Vec<Factor> = vec![];
    for f in g.factors() {
        pending.push(*f);
        let mut nv = Values::new();
        for p in &pending {
            for k in p.keys() {
                if !known.contains(k) {
                    nv.set(*k, *v.get(*k).unwrap());
                }
            }
        }
        match inc.update(&pending, &nv) {
            Ok(_) => {
                for k in nv.keys() {
                    known.insert(k);
                }
                pending.clear();
            }
            Err(SolverError::Unanchored { .. }) => continue, // wait for the anchoring factor
            Err(e) => panic!("{e}"),
        }
        if known.contains(&Key::waypoint(0)) {
            let m = inc.marginal_covariances(&[Key::waypoint(0)]).unwrap();
            assert_eq!(m[0].nrows(), 3);
            assert!(m[0][(0, 0)] > 0.0);
        }
    }
    assert!(pending.is_empty());
    inc.relinearize_all().unwrap();
    let batch = LevenbergMarquardt::default().optimize(&g, &v).unwrap();
    let e_inc = inc.error().unwrap();
    assert!(
        (e_inc - batch.final_error).abs() <= 1e-6 * batch.final_error.max(1e-3),
        "{e_inc} vs {}",
        batch.final_error
    );
    let mb = Marginals::new(&g, &batch.values)
        .unwrap()
        .marginal_covariance(Key::waypoint(0))
        .unwrap();
    let mi = inc.marginal_covariances(&[Key::waypoint(0)]).unwrap();
    assert!((&mb - &mi[0]).norm() < 1e-6 * mb.norm());
}

#[test]
fn incremental_rejects_bad_updates_atomically() {
    let mut inc = IncrementalSolver::new(IncrementalParams::default());
    let mut v = Values::new();
    v.insert_pose(Key::pose(0), Pose2::identity()).unwrap();
    inc.update(
        &[Factor::prior_pose2(Key::pose(0), Pose2::identity(), sig3())],
        &v,
    )
    .unwrap();
    // duplicate value
    assert!(matches!(
        inc.update(&[], &v),
        Err(SolverError::DuplicateKey(_))
    ));
    // missing variable
    let f = Factor::between_pose2(Key::pose(0), Key::pose(5), Pose2::identity(), sig3());
    assert!(matches!(
        inc.update(&[f], &Values::new()),
        Err(SolverError::MissingVariable { .. })
    ));
    // unanchored island
    let mut v2 = Values::new();
    v2.insert_pose(Key::pose(7), Pose2::identity()).unwrap();
    v2.insert_pose(Key::pose(8), Pose2::identity()).unwrap();
    let f = Factor::between_pose2(Key::pose(7), Key::pose(8), Pose2::identity(), sig3());
    assert!(matches!(
        inc.update(&[f], &v2),
        Err(SolverError::Unanchored { .. })
    ));
    assert_eq!(inc.graph().len(), 1);
    assert_eq!(inc.estimate().len(), 1);
    // a good update still works afterwards
    let mut v3 = Values::new();
    v3.insert_pose(Key::pose(1), Pose2::new(0.5, 0.0, 0.0))
        .unwrap();
    let r = inc
        .update(
            &[Factor::between_pose2(
                Key::pose(0),
                Key::pose(1),
                Pose2::new(1.0, 0.0, 0.0),
                sig3(),
            )],
            &v3,
        )
        .unwrap();
    assert!(r.leaf_shortcut);
    assert!((inc.estimate().pose(Key::pose(1)).unwrap().x - 1.0).abs() < 1e-12);
}

#[test]
fn incremental_invalidates_cached_structure_on_new_pairs_only() {
    let (g, v) = random_graph(77, 20, 1);
    let mut inc = IncrementalSolver::new(IncrementalParams {
        max_iterations: 10,
        ..Default::default()
    });
    inc.update(g.factors(), &v).unwrap();
    // same pair again (a repeated odometry measurement): structure reused
    let again = Factor::between_pose2(
        Key::pose(3),
        Key::pose(4),
        Pose2::new(1.0, 0.0, 0.0),
        sig3(),
    );
    let r = inc.update(&[again], &Values::new()).unwrap();
    assert!(!r.rebuilt_structure);
    // a new loop closure between existing poses: new pair, the structure must be rebuilt
    let est = inc.estimate();
    let z = est
        .pose(Key::pose(0))
        .unwrap()
        .between(&est.pose(Key::pose(19)).unwrap());
    let lc = Factor::between_pose2(
        Key::pose(0),
        Key::pose(19),
        z.compose(&Pose2::new(0.2, -0.1, 0.05)),
        sig3(),
    );
    let r = inc.update(&[lc], &Values::new()).unwrap();
    assert!(r.rebuilt_structure);
    // and the incremental estimate is the batch optimum of the whole graph
    let mut all = g.clone();
    all.add(again).unwrap();
    all.add(lc).unwrap();
    let batch = LevenbergMarquardt::default().optimize(&all, &v).unwrap();
    let e = inc.error().unwrap();
    assert!(
        (e - batch.final_error).abs() <= 1e-6 * batch.final_error,
        "{e} vs {}",
        batch.final_error
    );
    let m_inc = inc.marginal_covariances(&[Key::pose(19)]).unwrap();
    let m_b = Marginals::new(&all, &batch.values)
        .unwrap()
        .marginal_covariance(Key::pose(19))
        .unwrap();
    assert!((&m_inc[0] - &m_b).norm() <= 1e-5 * m_b.norm());
}
