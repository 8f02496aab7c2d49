//! The simulator loop: determinism, independent streams, start-pose errors, collisions.

use nalgebra::{Isometry2, Vector2};
use nlslam_sim::{
    Aabb, Action, BoxScene, DetectorMode, Geometry, Observation, SimConfig, SimError, Simulator,
};
use nlslam_world::{Vocabulary, WorldObject};

fn scene() -> BoxScene {
    let mut s = BoxScene::room(8.0, 6.0, 0.1);
    s.walls.push(Aabb {
        min: [4.0, 0.0],
        max: [4.1, 4.0],
    });
    s.objects
        .push((3, Aabb::centred([6.0, 2.0], [0.8, 0.8]), true));
    s
}

fn landmarks() -> Vec<WorldObject> {
    [
        (1, "television", [2.0, 4.5]),
        (2, "chair", [3.0, 1.0]),
        (3, "cabinet", [6.0, 2.0]),
        (4, "rug", [6.5, 5.0]),
    ]
    .into_iter()
    .map(|(id, c, p)| WorldObject {
        attributes: vec!["red".into()],
        ..WorldObject::point(id, c, p)
    })
    .collect()
}

fn start() -> Isometry2<f64> {
    Isometry2::new(Vector2::new(1.0, 1.0), 0.3)
}

fn plan() -> Vec<Action> {
    let mut a = Vec::new();
    for i in 0..200 {
        a.push(match i % 9 {
            0..=4 => Action::Forward,
            5 | 6 => Action::TurnLeft,
            7 => Action::TurnRight,
            _ => Action::Forward,
        });
    }
    a.push(Action::Stop);
    a
}

fn run(cfg: &SimConfig, seed: u64, ep: &str) -> (Vec<Observation>, Vec<[f64; 3]>) {
    let scene = scene();
    let mut sim = Simulator::from_parts(
        &scene,
        landmarks(),
        Vocabulary::builtin(),
        start(),
        cfg,
        seed,
        ep,
    )
    .unwrap();
    let mut obs = vec![sim.observe()];
    let mut truth = vec![sim.truth().pose.to_array()];
    for a in plan() {
        obs.push(sim.step(a));
        truth.push(sim.truth().pose.to_array());
        assert!(!scene.disc_collides(sim.true_pose().position(), cfg.robot.radius_m));
        // The truth names one object (or a false positive) per detection.
        assert_eq!(
            sim.truth().detections.len(),
            obs.last().unwrap().detections.len()
        );
    }
    assert_eq!(sim.steps(), plan().len());
    assert_eq!(sim.trajectory().len(), sim.steps() + 1);
    // The truth behind each observation is the trajectory's pose at that step.
    for (t, p) in truth.iter().zip(sim.trajectory()) {
        assert_eq!(*t, [p.x_m, p.y_m, p.theta_rad]);
    }
    let traj = sim
        .trajectory()
        .iter()
        .map(|p| [p.x_m, p.y_m, p.theta_rad])
        .collect();
    (obs, traj)
}

#[test]
fn same_seed_same_everything() {
    let cfg = SimConfig::default();
    let (o1, t1) = run(&cfg, 11, "ep-1");
    let (o2, t2) = run(&cfg, 11, "ep-1");
    assert_eq!(o1, o2);
    assert_eq!(t1, t2);
    // Bit-identical, not just equal within rounding.
    assert_eq!(
        serde_json::to_string(&o1).unwrap(),
        serde_json::to_string(&o2).unwrap()
    );
    let (o3, t3) = run(&cfg, 12, "ep-1");
    assert_ne!(t1, t3);
    assert_ne!(o1, o3);
    let (_, t4) = run(&cfg, 11, "ep-2");
    assert_ne!(t1, t4);
    // Something was seen and something collided along the way.
    assert!(o1.iter().any(|o| !o.detections.is_empty()));
    assert!(o1.iter().any(|o| o.collided));
}

#[test]
fn detector_config_never_changes_the_trajectory_or_odometry() {
    let base = SimConfig::default();
    let mut other = base.clone();
    other.detector.mode = DetectorMode::Oracle;
    other.detector.fov_deg = 170.0;
    other.detector.false_positives_per_step = 2.0;
    let (o1, t1) = run(&base, 5, "ep");
    let (o2, t2) = run(&other, 5, "ep");
    assert_eq!(t1, t2);
    for (a, b) in o1.iter().zip(&o2) {
        assert_eq!(a.odometry, b.odometry);
        assert_eq!(a.collided, b.collided);
    }
    // Odometry noise does not move the robot either.
    let mut noisy_odo = base.clone();
    noisy_odo.odometry.alpha3 = 0.05;
    let (o3, t3) = run(&noisy_odo, 5, "ep");
    assert_eq!(t1, t3);
    assert_ne!(o1[5].odometry, o3[5].odometry);
}

#[test]
fn observations_carry_step_index_and_the_truth_stays_apart() {
    let cfg = SimConfig::default();
    let (obs, traj) = run(&cfg, 1, "ep");
    assert_eq!(obs.len(), traj.len());
    for (k, o) in obs.iter().enumerate() {
        assert_eq!(o.step, k);
    }
    // What the robot receives carries no ground truth (issue 13: by construction).
    let json = serde_json::to_string(&obs[3]).unwrap();
    assert!(
        !json.contains("true_pose") && !json.contains("truth"),
        "{json}"
    );
    assert_eq!(obs[0].odometry, Default::default());
    assert!(!obs[0].collided);
    // The final stop leaves the robot in place.
    let n = traj.len();
    assert_eq!(traj[n - 1], traj[n - 2]);
}

/// With noiseless actuation and odometry, integrating the odometry gives back the trajectory
/// (also through collisions and slides).
#[test]
fn noiseless_odometry_integrates_to_the_trajectory() {
    let mut cfg = SimConfig::default();
    cfg.robot.forward_sigma_m = 0.0;
    cfg.robot.forward_heading_sigma_deg = 0.0;
    cfg.robot.turn_sigma_deg = 0.0;
    cfg.odometry.alpha1 = 0.0;
    cfg.odometry.alpha2 = 0.0;
    cfg.odometry.alpha3 = 0.0;
    cfg.odometry.alpha4 = 0.0;
    let (obs, traj) = run(&cfg, 1, "ep");
    let mut p = nlslam_sim::Pose2::new(traj[0][0], traj[0][1], traj[0][2]);
    for (k, o) in obs.iter().enumerate().skip(1) {
        p = p.compose(&nlslam_sim::Pose2::new(
            o.odometry.dx_m,
            o.odometry.dy_m,
            o.odometry.dtheta_rad,
        ));
        assert!((p.x_m - traj[k][0]).abs() < 1e-9, "step {k}");
        assert!((p.y_m - traj[k][1]).abs() < 1e-9, "step {k}");
        assert!((p.theta_rad - traj[k][2]).abs() < 1e-9, "step {k}");
    }
}

#[test]
fn bad_start_poses_are_typed_errors() {
    let scene = scene();
    let cfg = SimConfig::default();
    let make = |iso: Isometry2<f64>| {
        Simulator::from_parts(
            &scene,
            landmarks(),
            Vocabulary::builtin(),
            iso,
            &cfg,
            1,
            "e",
        )
        .err()
    };
    // Inside the wall at x = 4.
    let e = make(Isometry2::new(Vector2::new(4.05, 2.0), 0.0)).unwrap();
    assert!(
        matches!(&e, SimError::StartPose { field, .. } if field == "start"),
        "{e}"
    );
    // Overlapping the blocking cabinet.
    assert!(make(Isometry2::new(Vector2::new(5.5, 2.0), 0.0)).is_some());
    let e = make(Isometry2::new(Vector2::new(f64::NAN, 2.0), 0.0)).unwrap();
    assert!(e.to_string().contains("start.x"), "{e}");
    let e = make(Isometry2::new(Vector2::new(1.0, f64::INFINITY), 0.0)).unwrap();
    assert!(e.to_string().contains("start.y"), "{e}");
    let e = make(Isometry2::new(Vector2::new(1.0, 1.0), f64::NAN)).unwrap();
    assert!(e.to_string().contains("start.theta"), "{e}");
    // Invalid config is named too.
    let mut bad = SimConfig::default();
    bad.detector.fov_deg = -1.0;
    let e = Simulator::from_parts(
        &scene,
        landmarks(),
        Vocabulary::builtin(),
        start(),
        &bad,
        1,
        "e",
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("sim.detector.fov_deg"), "{e}");
}

/// Golden values: the draws of rand_distr / ChaCha8 are pinned. If this fails after a
/// dependency update, sampled values changed and committed results are no longer reproducible.
#[test]
fn golden_values() {
    let cfg = SimConfig::default();
    let (obs, traj) = run(&cfg, 2026, "golden");
    let last = traj[traj.len() - 1];
    let o = obs[3].odometry;
    let got = format!(
        "{:?} {:?} {} {:?}",
        last,
        [o.dx_m, o.dy_m, o.dtheta_rad],
        obs.iter().map(|o| o.detections.len()).sum::<usize>(),
        obs[0].detections.first().map(|d| d.range_m)
    );
    assert_eq!(got, GOLDEN);
}

const GOLDEN: &str = "[3.819645744012421, 0.1808180060344469, -0.20163646457391993] \
    [0.26278400488283254, 0.0007346699662072755, 0.02096579621263979] 37 Some(1.7889702679354962)";

mod properties {
    use super::*;
    use nlslam_sim::{Pose2, Robot, RobotConfig};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// In a room cluttered with random boxes, a noisy robot never ends a step inside an
        /// obstacle, and a blocked step never moves it further than commanded.
        #[test]
        fn never_inside_an_obstacle(
            boxes in proptest::collection::vec((0.5f64..7.5, 0.5f64..5.5, 0.05f64..1.5, 0.05f64..1.5), 1..12),
            seed in 0u64..1000,
            heading in -3.1f64..3.1,
        ) {
            let mut scene = BoxScene::room(8.0, 6.0, 0.1);
            for (x, y, w, h) in boxes {
                scene.walls.push(Aabb::centred([x, y], [w, h]));
            }
            let cfg = RobotConfig { forward_heading_sigma_deg: 10.0, ..RobotConfig::default() };
            let robot = Robot::new(&cfg);
            // Start at the first free cell of a coarse grid.
            let start = (0..16 * 12)
                .map(|k| [0.25 + 0.5 * (k % 16) as f64, 0.25 + 0.5 * (k / 16) as f64])
                .find(|p| !scene.disc_collides(*p, cfg.radius_m));
            prop_assume!(start.is_some());
            let s = start.unwrap();
            let mut p = Pose2::new(s[0], s[1], heading);
            let mut rng = nlslam_seed::Stream::new(seed, "prop", nlslam_seed::Purpose::Actuation);
            for i in 0..150 {
                let a = if i % 6 == 5 { Action::TurnLeft } else { Action::Forward };
                let m = robot.execute(&scene, p, a, &mut rng);
                prop_assert!(!scene.disc_collides(m.pose.position(), cfg.radius_m), "{:?}", m);
                let moved = (m.pose.x_m - p.x_m).hypot(m.pose.y_m - p.y_m);
                // Forward noise: 0.25 m + 6σ of 0.01 m.
                prop_assert!(moved <= 0.25 + 0.06 + 1e-9, "{} {:?}", moved, m);
                p = m.pose;
            }
        }
    }
}

/// The pose sensor: off, observations carry no reading; on and exact, the reading is the true
/// pose; on and noisy, the noise has the configured spread, is seeded, and never moves the
/// robot (its stream is independent of the body's and the other sensors').
#[test]
fn pose_sensor_reads_the_true_pose_with_the_configured_noise() {
    let off = SimConfig::default();
    let (obs_off, traj_off) = run(&off, 5, "ep");
    assert!(obs_off.iter().all(|o| o.pose_sensor.is_none()));
    let mut exact = SimConfig::default();
    exact.pose_sensor.mode = nlslam_sim::PoseSensorMode::GpsCompass;
    let (obs_exact, traj_exact) = run(&exact, 5, "ep");
    assert_eq!(traj_off, traj_exact, "the pose sensor moved the robot");
    for (o, t) in obs_exact.iter().zip(&traj_exact) {
        assert_eq!(o.pose_sensor.map(|p| p.to_array()), Some(*t));
    }
    let mut noisy = exact.clone();
    noisy.pose_sensor.sigma_xy_m = 0.2;
    noisy.pose_sensor.sigma_theta_deg = 3.0;
    let (obs_noisy, traj_noisy) = run(&noisy, 5, "ep");
    assert_eq!(traj_off, traj_noisy);
    assert_eq!(
        obs_noisy,
        run(&noisy, 5, "ep").0,
        "same seed, same readings"
    );
    let errs: Vec<[f64; 3]> = obs_noisy
        .iter()
        .zip(&traj_noisy)
        .map(|(o, t)| {
            let r = o.pose_sensor.unwrap().to_array();
            [
                r[0] - t[0],
                r[1] - t[1],
                nlslam_sim::wrap_angle(r[2] - t[2]),
            ]
        })
        .collect();
    let rms = |k: usize| (errs.iter().map(|e| e[k] * e[k]).sum::<f64>() / errs.len() as f64).sqrt();
    assert!(
        (rms(0) - 0.2).abs() < 0.04 && (rms(1) - 0.2).abs() < 0.04,
        "{} {}",
        rms(0),
        rms(1)
    );
    assert!(
        (rms(2) - 3f64.to_radians()).abs() < 0.6f64.to_radians(),
        "{}",
        rms(2)
    );
}
