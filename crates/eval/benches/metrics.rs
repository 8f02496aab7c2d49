//! Criterion benchmarks of the metric computations on long paths (500-step agent path against a
//! 200-point reference, and 5000 × 2000 for scale). The baseline in the same run is a textbook
//! full-matrix DTW, so the figure to report is the ratio `dtw / dtw_full_matrix`.
use criterion::{Criterion, criterion_group, criterion_main};
use nlslam_rollout::{MetricsConfig, Point, Trajectory, dtw, episode_metrics};
use std::hint::black_box;

fn wiggly(n: usize, phase: f64) -> Vec<Point> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 0.05;
            [t * 2.0, (t + phase).sin() * 3.0]
        })
        .collect()
}

/// Textbook DTW over the full (n+1)×(m+1) cost matrix: the same-run baseline.
fn dtw_full_matrix(a: &[Point], b: &[Point]) -> f64 {
    let (n, m) = (a.len(), b.len());
    let mut d = vec![vec![f64::INFINITY; m + 1]; n + 1];
    d[0][0] = 0.0;
    for i in 1..=n {
        for j in 1..=m {
            let c = (a[i - 1][0] - b[j - 1][0]).hypot(a[i - 1][1] - b[j - 1][1]);
            d[i][j] = c + d[i - 1][j].min(d[i][j - 1]).min(d[i - 1][j - 1]);
        }
    }
    d[n][m]
}

fn bench(c: &mut Criterion) {
    for (n, m) in [(500usize, 200usize), (5000, 2000)] {
        let a = wiggly(n, 0.3);
        let b = wiggly(m, 0.0);
        assert!((dtw(&a, &b) - dtw_full_matrix(&a, &b)).abs() < 1e-6);
        c.bench_function(&format!("dtw_{n}x{m}"), |bn| {
            bn.iter(|| dtw(black_box(&a), black_box(&b)))
        });
        c.bench_function(&format!("dtw_full_matrix_{n}x{m}"), |bn| {
            bn.iter(|| dtw_full_matrix(black_box(&a), black_box(&b)))
        });
    }
    let path = wiggly(501, 0.3);
    let reference = wiggly(200, 0.0);
    let goal = *reference.last().unwrap();
    let geo = move |p: Point| (p[0] - goal[0]).hypot(p[1] - goal[1]);
    let cfg = MetricsConfig::default();
    c.bench_function("episode_metrics_500_steps", |bn| {
        bn.iter(|| {
            episode_metrics(
                Trajectory {
                    path: black_box(&path),
                    called_stop: true,
                    steps: 501,
                },
                black_box(&reference),
                &geo,
                &cfg,
            )
            .unwrap()
        })
    });
}

criterion_group! {
    name = benches;
    // No plots: without gnuplot criterion falls back to plotters, whose text needs a font that
    // the workspace's `ab_glyph` plotters feature does not register (it would fail), and the
    // figures to report are the ratios printed on the terminal anyway.
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
