//! The range sensor: a scan of a known corridor equals the analytic ray-cast ground truth (on
//! the hand-built box scene and on a real world's parry2d scene), non-blocking objects are not
//! seen, noise / dropout / max-range statistics match the configuration, and scans are seeded
//! from their own stream.

use nalgebra::{Isometry2, Vector2};
use nlslam_seed::{Purpose, Stream};
use nlslam_sim::{
    Aabb, BoxScene, Pose2, RangeMode, RangeSensor, RangeSensorConfig, SimConfig, Simulator,
};
use nlslam_world::{Generator, GeneratorKind, Polygon, Scene, Vocabulary, World, WorldObject};

/// Noise-free configuration.
fn exact() -> RangeSensorConfig {
    RangeSensorConfig {
        range_sigma_m: 0.0,
        range_sigma_per_m: 0.0,
        dropout_prob: 0.0,
        max_range_prob: 0.0,
        ..RangeSensorConfig::default()
    }
}

/// The analytic range in a corridor `y ∈ [0, 2]` with side walls over `x ∈ [−1, 20.1]`, closed
/// at `x = 20` and open at `x = −1`, from `(x0, y0)` along `angle` (world frame), capped at `max`.
fn corridor_truth(x0: f64, y0: f64, angle: f64, max: f64) -> f64 {
    let (s, c) = angle.sin_cos();
    let mut t = max;
    let on_side_wall = |t: f64| x0 + t * c >= -1.0;
    if s > 1e-12 && on_side_wall((2.0 - y0) / s) {
        t = t.min((2.0 - y0) / s);
    }
    if s < -1e-12 && on_side_wall(-y0 / s) {
        t = t.min(-y0 / s);
    }
    if c > 1e-12 {
        t = t.min((20.0 - x0) / c);
    }
    t
}

fn corridor_world() -> World {
    let mut w = World::new(
        "corridor",
        Generator {
            kind: GeneratorKind::Manual,
            version: "test".into(),
            seed: None,
            source: None,
        },
    );
    w.obstacles = vec![
        Polygon::rect([-1.0, -0.1], [20.1, 0.0]),
        Polygon::rect([-1.0, 2.0], [20.1, 2.1]),
        Polygon::rect([20.0, 0.0], [20.1, 2.0]),
    ];
    // A rug in the middle of the corridor (does not block) and a box (blocks).
    let obj = |id, category: &str, position, size, blocking| WorldObject {
        id,
        category: category.into(),
        attributes: vec![],
        position,
        yaw_rad: 0.0,
        size_m: size,
        room: String::new(),
        blocking,
    };
    w.objects = vec![obj(1, "rug", [3.0, 1.0], [1.0, 1.0], false)];
    let _ = obj;
    w
}

#[test]
fn a_corridor_scan_equals_ray_cast_ground_truth() {
    let mut boxes = BoxScene {
        walls: vec![
            Aabb {
                min: [-1.0, -0.1],
                max: [20.1, 0.0],
            },
            Aabb {
                min: [-1.0, 2.0],
                max: [20.1, 2.1],
            },
            Aabb {
                min: [20.0, 0.0],
                max: [20.1, 2.0],
            },
        ],
        objects: Vec::new(),
    };
    // A rug (non-blocking) does not stop rays.
    boxes
        .objects
        .push((1, Aabb::centred([3.0, 1.0], [1.0, 1.0]), false));
    let world = corridor_world();
    let scene = Scene::new(&world);
    let sensor = RangeSensor::new(&exact());
    assert_eq!(sensor.rays(), 91);
    for (x0, y0, th) in [
        (1.0, 1.0, 0.0),
        (12.0, 0.6, 0.3),
        (15.0, 1.5, -1.2),
        (2.0, 1.0, 3.0),
    ] {
        let pose = Pose2::new(x0, y0, th);
        let mut rng = Stream::new(0, "corridor", Purpose::RangeSensor);
        let a = sensor.scan(&boxes, &pose, &mut rng);
        let b = sensor.scan(&scene, &pose, &mut rng);
        for k in 0..sensor.rays() {
            let want = corridor_truth(x0, y0, th + a.bearing_rad(k), 10.0);
            let (ra, rb) = (a.ranges_m[k].unwrap(), b.ranges_m[k].unwrap());
            assert!(
                (ra - want).abs() < 1e-9,
                "box scene ray {k} at {pose:?}: {ra} vs {want}"
            );
            assert!(
                (rb - want).abs() < 1e-9,
                "parry scene ray {k} at {pose:?}: {rb} vs {want}"
            );
        }
    }
    // Looking down the corridor from x = 1 the end wall is 19 m away: max-range readings.
    let s = sensor.scan(
        &scene,
        &Pose2::new(1.0, 1.0, 0.0),
        &mut Stream::new(0, "c", Purpose::RangeSensor),
    );
    assert_eq!(s.ranges_m[45], Some(10.0));
    assert!(!s.is_return(10.0));
}

#[test]
fn a_blocking_object_is_seen() {
    let mut world = corridor_world();
    world.objects[0].blocking = true;
    let scene = Scene::new(&world);
    let sensor = RangeSensor::new(&exact());
    let s = sensor.scan(
        &scene,
        &Pose2::new(1.0, 1.0, 0.0),
        &mut Stream::new(0, "c", Purpose::RangeSensor),
    );
    // The box's near face is at x = 2.5.
    assert!(
        (s.ranges_m[45].unwrap() - 1.5).abs() < 1e-9,
        "{:?}",
        s.ranges_m[45]
    );
}

#[test]
fn noise_dropout_and_max_range_statistics_follow_the_config() {
    // A wall 4 m ahead filling the whole fan.
    let scene = BoxScene {
        walls: vec![Aabb {
            min: [4.0, -100.0],
            max: [4.1, 100.0],
        }],
        objects: Vec::new(),
    };
    let cfg = RangeSensorConfig {
        range_sigma_m: 0.02,
        range_sigma_per_m: 0.01,
        dropout_prob: 0.05,
        max_range_prob: 0.03,
        ..RangeSensorConfig::default()
    };
    let sensor = RangeSensor::new(&cfg);
    let pose = Pose2::new(0.0, 0.0, 0.0);
    let truth = sensor.ground_truth(&scene, &pose);
    let mut rng = Stream::new(3, "stats", Purpose::RangeSensor);
    let (mut n, mut drop, mut maxed) = (0usize, 0usize, 0usize);
    let mut errs = Vec::new();
    for _ in 0..400 {
        let s = sensor.scan(&scene, &pose, &mut rng);
        for (k, r) in s.ranges_m.iter().enumerate() {
            n += 1;
            match r {
                None => drop += 1,
                Some(r) if *r >= cfg.max_range_m => maxed += 1,
                Some(r) => errs
                    .push((r - truth[k]) / (cfg.range_sigma_m + cfg.range_sigma_per_m * truth[k])),
            }
        }
    }
    let (pd, pm) = (drop as f64 / n as f64, maxed as f64 / n as f64);
    // n = 36 400: binomial standard errors ≈ 0.0011 and 0.0009.
    assert!((pd - 0.05).abs() < 0.005, "dropout rate {pd}");
    assert!((pm - 0.03).abs() < 0.005, "max-range rate {pm}");
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    let var = errs.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (errs.len() - 1) as f64;
    assert!(mean.abs() < 0.02, "normalised mean error {mean}");
    assert!(
        (var.sqrt() - 1.0).abs() < 0.02,
        "normalised σ {}",
        var.sqrt()
    );
}

#[test]
fn lidar_sees_all_around_and_off_sees_nothing() {
    let scene = BoxScene::room(6.0, 4.0, 0.1);
    let pose = Pose2::new(2.0, 1.0, 0.4);
    let lidar = RangeSensor::new(&RangeSensorConfig {
        mode: RangeMode::Lidar,
        ..exact()
    });
    let s = lidar.scan(
        &scene,
        &pose,
        &mut Stream::new(0, "l", Purpose::RangeSensor),
    );
    assert_eq!(s.ranges_m.len(), 360);
    // Every ray hits a wall of the closed room; the nearest is the bottom wall, 1 m away.
    let min = s
        .ranges_m
        .iter()
        .map(|r| r.unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!((min - 1.0).abs() < 1e-3, "{min}");
    let off = RangeSensor::new(&RangeSensorConfig {
        mode: RangeMode::Off,
        ..exact()
    });
    assert!(
        off.scan(
            &scene,
            &pose,
            &mut Stream::new(0, "l", Purpose::RangeSensor)
        )
        .ranges_m
        .is_empty()
    );
}

#[test]
fn scans_come_from_their_own_stream() {
    let scene = BoxScene::room(6.0, 4.0, 0.1);
    let start = Isometry2::new(Vector2::new(1.0, 2.0), 0.0);
    let run = |cfg: &SimConfig| {
        let mut sim =
            Simulator::from_parts(&scene, vec![], Vocabulary::builtin(), start, cfg, 9, "ep")
                .unwrap();
        let mut out = vec![sim.observe()];
        for a in nlslam_sim::parse_actions("forward turn_left forward forward").unwrap() {
            out.push(sim.step(a));
        }
        (out, sim.trajectory().to_vec())
    };
    let base = SimConfig::default();
    let (a, path_a) = run(&base);
    assert_eq!(a, run(&base).0, "same seed, same scans");
    assert!(a.iter().all(|o| o.scan.ranges_m.len() == 91));
    // More range noise changes the scans but not the trajectory or the odometry.
    let mut noisy = base.clone();
    noisy.range.range_sigma_m = 0.2;
    let (b, path_b) = run(&noisy);
    assert_eq!(path_a, path_b);
    assert_ne!(a[1].scan, b[1].scan);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.odometry, y.odometry);
        assert_eq!(x.detections, y.detections);
    }
}
