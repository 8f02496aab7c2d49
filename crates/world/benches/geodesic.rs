//! Geodesic field over a whole world (the planner's per-step cost and the SPL/nDTW metrics'),
//! against a binary-heap Dijkstra baseline on the same grid measured in the same run.
//!
//! `cargo bench -p nlslam-world --bench geodesic`

use criterion::{Criterion, criterion_group, criterion_main};
use nlslam_world::*;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::hint::black_box;

/// Baseline: textbook Dijkstra with a binary heap over the same 8-connected moves.
fn heap_dijkstra(nav: &NavigableGrid, start: usize) -> Vec<f64> {
    let g = nav.geometry;
    let m = nav.mask();
    let (w, h) = (g.width as isize, g.height as isize);
    let mut dist = vec![f64::INFINITY; g.len()];
    let mut heap = BinaryHeap::new();
    dist[start] = 0.0;
    heap.push(Reverse((0u64, start)));
    while let Some(Reverse((dbits, i))) = heap.pop() {
        let d = f64::from_bits(dbits);
        if d > dist[i] {
            continue;
        }
        let (x, y) = ((i % g.width) as isize, (i / g.width) as isize);
        for (dx, dy) in [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (-1, 1),
            (1, -1),
            (-1, -1),
        ] {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                continue;
            }
            let j = (ny * w + nx) as usize;
            if !m[j] {
                continue;
            }
            let diag = dx != 0 && dy != 0;
            if diag && !(m[(y * w + nx) as usize] && m[(ny * w + x) as usize]) {
                continue;
            }
            let nd = d + if diag { std::f64::consts::SQRT_2 } else { 1.0 };
            if nd < dist[j] {
                dist[j] = nd;
                heap.push(Reverse((nd.to_bits(), j)));
            }
        }
    }
    dist
}

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/house_03.json");
    let world = World::load(&path).unwrap();
    let nav = NavigableGrid::from_world(&world, &GridConfig::default()).unwrap();
    let g = nav.geometry;
    let goal_idx = (0..g.len()).find(|&i| nav.mask()[i]).unwrap();
    let (gx, gy) = g.cell(goal_idx);
    let goal = g.center(gx, gy);
    let mut group = c.benchmark_group(format!("geodesic_{}x{}_cells", g.width, g.height));
    group.bench_function("bucket_queue (GeodesicField::new)", |b| {
        b.iter(|| black_box(GeodesicField::new(&nav, goal).unwrap()))
    });
    group.bench_function("binary_heap_baseline", |b| {
        b.iter(|| black_box(heap_dijkstra(&nav, goal_idx)))
    });
    group.bench_function("inflate_and_label (NavigableGrid::from_world)", |b| {
        b.iter(|| black_box(NavigableGrid::from_world(&world, &GridConfig::default()).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
