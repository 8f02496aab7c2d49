//! One range scan + sensed-map update per step, as the navigator does it: the default 91-ray
//! fan cast in a real world (first `worlds/*.json`) and integrated into the sensed map at the
//! pose, along a fixed loop of poses, against the scan alone (same run).
//!
//! `cargo bench -p nlslam-nav --bench sensed_map`

use criterion::{Criterion, criterion_group, criterion_main};
use nlslam_nav::{NavGrid, SensedMap, SensedMapConfig};
use nlslam_seed::{Purpose, Stream};
use nlslam_sim::{Geometry, Pose2, RangeSensor, RangeSensorConfig, default_start};
use nlslam_world::{GridConfig, NavigableGrid, Scene, World};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("worlds/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    let world = World::load(&files[0]).expect("world");
    let scene = Scene::new(&world);
    let known = NavGrid::from_navigable(
        &NavigableGrid::from_world(&world, &GridConfig::default()).expect("grid"),
    )
    .expect("nav grid");
    let extent = known.coarsen(2);
    let start = default_start(&world, &scene, 0.18).expect("start");
    let p0 = Pose2::from_isometry(&start);
    // A walk of poses: straight lines from the start until a collision, turning 50° each time.
    let mut poses = Vec::new();
    let mut p = p0;
    for _ in 0..256 {
        let n = Pose2::new(
            p.x_m + 0.25 * p.theta_rad.cos(),
            p.y_m + 0.25 * p.theta_rad.sin(),
            p.theta_rad,
        );
        p = if Geometry::disc_collides(&scene, n.position(), 0.18) {
            Pose2::new(p.x_m, p.y_m, p.theta_rad + 50f64.to_radians())
        } else {
            n
        };
        poses.push(p);
    }
    let sensor = RangeSensor::new(&RangeSensorConfig::default());
    let mut group = c.benchmark_group(format!("sensed_map/{}", world.name));
    let mut rng = Stream::new(1, "bench", Purpose::RangeSensor);
    let mut k = 0;
    group.bench_function("scan_only_91_rays", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            black_box(sensor.scan(&scene, &poses[k], &mut rng))
        })
    });
    let scans: Vec<_> = poses
        .iter()
        .map(|q| sensor.scan(&scene, q, &mut rng))
        .collect();
    let (mut map, mut grid) = SensedMap::new(&extent, SensedMapConfig::default());
    let mut k = 0;
    group.bench_function("map_update_only", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            let q = poses[k];
            black_box(map.integrate_at(&mut grid, [q.x_m, q.y_m, q.theta_rad], &scans[k]))
        })
    });
    let (mut map, mut grid) = SensedMap::new(&extent, SensedMapConfig::default());
    let mut k = 0;
    group.bench_function("scan_and_map_update", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            let q = poses[k];
            let s = sensor.scan(&scene, &q, &mut rng);
            black_box(map.integrate_at(&mut grid, [q.x_m, q.y_m, q.theta_rad], &s))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
