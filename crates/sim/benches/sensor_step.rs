//! One sensor step in a world: the noisy detector, the oracle detector, the range sensor (fan
//! and lidar), and a whole `Simulator::step(forward)` (actuation + collision + odometry +
//! detection + range scan), against the
//! baseline of the bare field-of-view/range filter without ray casts, measured in the same run.
//!
//! World: the first `worlds/*.json` (sorted by name) if there is one, else a synthetic
//! 4 × 3-room house with 8 objects per room built here.
//!
//! `cargo bench -p nlslam-sim --bench sensor_step`

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry2, Vector2};
use nlslam_seed::{Purpose, Stream};
use nlslam_sim::{
    Action, Detector, DetectorConfig, DetectorMode, Pose2, RangeMode, RangeSensor,
    RangeSensorConfig, Robot, SimConfig, Simulator, default_start,
};
use nlslam_world::{Generator, GeneratorKind, Polygon, Scene, Vocabulary, World, WorldObject};
use std::hint::black_box;
use std::path::Path;

fn synthetic_world() -> World {
    let mut w = World::new(
        "bench_house",
        Generator {
            kind: GeneratorKind::Manual,
            version: "bench".into(),
            seed: None,
            source: None,
        },
    );
    let (nx, ny, room) = (4, 3, 4.0);
    let t = 0.1;
    let (wx, wy) = (nx as f64 * room, ny as f64 * room);
    w.obstacles.push(Polygon::rect([-t, -t], [wx + t, 0.0]));
    w.obstacles.push(Polygon::rect([-t, wy], [wx + t, wy + t]));
    w.obstacles.push(Polygon::rect([-t, 0.0], [0.0, wy]));
    w.obstacles.push(Polygon::rect([wx, 0.0], [wx + t, wy]));
    // Interior walls with 1 m doorways in the middle of each room side.
    for i in 1..nx {
        let x = i as f64 * room;
        for j in 0..ny {
            let y0 = j as f64 * room;
            w.obstacles.push(Polygon::rect([x, y0], [x + t, y0 + 1.5]));
            w.obstacles
                .push(Polygon::rect([x, y0 + 2.5], [x + t, y0 + room]));
        }
    }
    for j in 1..ny {
        let y = j as f64 * room;
        for i in 0..nx {
            let x0 = i as f64 * room;
            w.obstacles.push(Polygon::rect([x0, y], [x0 + 1.5, y + t]));
            w.obstacles
                .push(Polygon::rect([x0 + 2.5, y], [x0 + room, y + t]));
        }
    }
    let cats = [
        "chair",
        "table",
        "sofa",
        "television",
        "lamp",
        "plant",
        "cabinet",
        "rug",
    ];
    let mut id = 0;
    for i in 0..nx {
        for j in 0..ny {
            for (k, c) in cats.iter().enumerate() {
                let a = k as f64 / cats.len() as f64 * std::f64::consts::TAU;
                let p = [
                    i as f64 * room + 2.0 + 1.3 * a.cos(),
                    j as f64 * room + 2.0 + 1.3 * a.sin(),
                ];
                w.objects.push(WorldObject {
                    id,
                    category: (*c).into(),
                    attributes: vec!["red".into()],
                    position: p,
                    yaw_rad: a,
                    size_m: [0.4, 0.4],
                    room: String::new(),
                    blocking: *c != "rug",
                });
                id += 1;
            }
        }
    }
    w
}

fn bench_world() -> World {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == "json"));
    files.sort();
    files
        .first()
        .and_then(|f| World::load(f).ok())
        .unwrap_or_else(synthetic_world)
}

fn sensor_step(c: &mut Criterion) {
    let world = bench_world();
    let scene = Scene::new(&world);
    let cfg = SimConfig::default();
    let start: Isometry2<f64> = default_start(&world, &scene, cfg.robot.radius_m)
        .unwrap_or_else(|_| Isometry2::new(Vector2::new(2.0, 2.0), 0.0));
    // Poses spread over the world: 64 headings at the start point.
    let p0 = Pose2::from_isometry(&start);
    let poses: Vec<Pose2> = (0..64)
        .map(|k| Pose2::new(p0.x_m, p0.y_m, k as f64 / 64.0 * std::f64::consts::TAU))
        .collect();
    let vocab = Vocabulary::builtin();
    let mut group = c.benchmark_group(format!("sensor_step/{}", world.name));

    let no_occlusion = Detector::new(
        &DetectorConfig {
            occlusion: false,
            mode: DetectorMode::Oracle,
            ..DetectorConfig::default()
        },
        vocab,
        world.objects.clone(),
    );
    let noisy = Detector::new(&cfg.detector, vocab, world.objects.clone());
    let oracle = Detector::new(
        &DetectorConfig {
            mode: DetectorMode::Oracle,
            ..DetectorConfig::default()
        },
        vocab,
        world.objects.clone(),
    );
    for (name, det) in [
        ("baseline_fov_filter_only", &no_occlusion),
        ("noisy_detector", &noisy),
        ("oracle_detector", &oracle),
    ] {
        let mut rng = Stream::new(1, "bench", Purpose::Detector);
        let mut k = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % poses.len();
                black_box(det.detect(&scene, &poses[k], &mut rng))
            })
        });
    }
    // The robot body alone: a free forward step, and one that hits a wall and slides (the
    // pose before the first bump met driving straight ahead from the start).
    let robot = Robot::new(&cfg.robot);
    let mut p = p0;
    let mut before_bump = None;
    for _ in 0..400 {
        let m = robot.move_exact(&scene, p, cfg.robot.forward_m, 0.0);
        if m.collided {
            before_bump = Some(p);
            break;
        }
        p = m.pose;
    }
    group.bench_function("robot_forward_free", |b| {
        b.iter(|| black_box(robot.move_exact(&scene, black_box(p0), cfg.robot.forward_m, 0.0)))
    });
    if let Some(q) = before_bump {
        // Tilt by 0.5 rad so that the bump slides; a double step so that it surely bumps.
        let q = Pose2::new(q.x_m, q.y_m, q.theta_rad + 0.5);
        group.bench_function("robot_forward_bump_and_slide", |b| {
            b.iter(|| {
                black_box(robot.move_exact(&scene, black_box(q), 2.0 * cfg.robot.forward_m, 0.0))
            })
        });
    }
    // The range sensor: the default 91-ray depth fan and the 360-ray lidar.
    for (name, mode) in [
        ("range_scan_fan_91", RangeMode::Fan),
        ("range_scan_lidar_360", RangeMode::Lidar),
    ] {
        let sensor = RangeSensor::new(&RangeSensorConfig {
            mode,
            ..RangeSensorConfig::default()
        });
        let mut rng = Stream::new(1, "bench", Purpose::RangeSensor);
        let mut k = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % poses.len();
                black_box(sensor.scan(&scene, &poses[k], &mut rng))
            })
        });
    }
    let mut sim = Simulator::new(&world, &scene, start, &cfg, 1, "bench").unwrap();
    let mut i = 0u32;
    group.bench_function("simulator_step", |b| {
        b.iter(|| {
            i += 1;
            // Mostly forward, with turns, so the robot keeps exploring and bumping.
            let a = if i.is_multiple_of(5) {
                Action::TurnLeft
            } else {
                Action::Forward
            };
            black_box(sim.step(a))
        })
    });
    group.finish();
}

criterion_group!(benches, sensor_step);
criterion_main!(benches);
