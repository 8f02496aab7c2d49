//! One range scan + sensed-map update per step, as the navigator does it: the default 91-ray
//! fan cast in a real world (first `worlds/*.json`, its known grid coarsened ×2 as the map's
//! extent, as the runner does) and integrated into the sensed map at the pose, along a fixed
//! walk of 256 poses, against the scan alone and the map update alone (same run). Two more
//! groups: a 360-ray lidar scan + update (`navigation`'s other sensor mode), and a loop-closure
//! rebuild of the map from 256 stored scans (what [`SensedMap::relocalise`] does when a keyframe
//! moved; the runner times it as the agent's "map_rebuild" stage).
//!
//! `cargo bench -p nlslam-nav --bench sensed_map`

use criterion::{Criterion, criterion_group, criterion_main};
use nlslam_nav::{PlanningGrid, SensedMap, SensedMapConfig};
use nlslam_seed::{Purpose, Stream};
use nlslam_sim::{
    Geometry, Pose2, RangeMode, RangeScan, RangeSensor, RangeSensorConfig, default_start,
};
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
    let known = PlanningGrid::from_navigable(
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
    let at = |q: &Pose2| *q;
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
    let scans: Vec<RangeScan> = poses
        .iter()
        .map(|q| sensor.scan(&scene, q, &mut rng))
        .collect();
    let (mut map, mut grid) = SensedMap::new(&extent, SensedMapConfig::default());
    let mut k = 0;
    group.bench_function("map_update_only", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            black_box(map.integrate_at(&mut grid, at(&poses[k]), &scans[k]))
        })
    });
    let (mut map, mut grid) = SensedMap::new(&extent, SensedMapConfig::default());
    let mut k = 0;
    group.bench_function("scan_and_map_update", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            let s = sensor.scan(&scene, &poses[k], &mut rng);
            black_box(map.integrate_at(&mut grid, at(&poses[k]), &s))
        })
    });
    let lidar = RangeSensor::new(&RangeSensorConfig {
        mode: RangeMode::Lidar,
        ..RangeSensorConfig::default()
    });
    let (mut map, mut grid) = SensedMap::new(&extent, SensedMapConfig::default());
    let mut k = 0;
    group.bench_function("lidar_360_rays_scan_and_map_update", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            let s = lidar.scan(&scene, &poses[k], &mut rng);
            black_box(map.integrate_at(&mut grid, at(&poses[k]), &s))
        })
    });
    // Rebuild: 256 scans stored under one anchor, which every iteration moves by ±0.3 m (past
    // `rebuild_shift_m`), so every call replays all 256 scans.
    let (mut map, mut grid) = SensedMap::new(&extent, SensedMapConfig::default());
    for (q, s) in poses.iter().zip(&scans) {
        map.integrate(&mut grid, 0, Pose2::IDENTITY, at(q), s);
    }
    let mut shifted = false;
    group.bench_function("rebuild_from_256_scans", |b| {
        b.iter(|| {
            shifted = !shifted;
            let x = if shifted { 0.3 } else { 0.0 };
            black_box(map.relocalise(&mut grid, |_| Some(Pose2::new(x, 0.0, 0.0))))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
