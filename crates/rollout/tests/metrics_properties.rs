//! Property tests of the VLN-CE metrics on random trajectories in a world-sized frame:
//! 0 ≤ SPL ≤ SR per episode and over a set, nDTW ∈ (0, 1], SDTW ≤ nDTW, OSR ≥ SR.
//!
//! nDTW = exp(−DTW / (|R|·d)) is positive in exact arithmetic but underflows to 0.0 in f64
//! once DTW / (|R|·d) exceeds about 745 (the first run of this test found one: a 60-step path
//! tens of metres from a one-point reference with d = 0.1 m), so positivity is checked where
//! the exponent is representable.

use nlslam_rollout::{
    MetricsConfig, Point, Trajectory, dedup_positions, dtw, episode_metrics, euclidean,
};
use proptest::prelude::*;

fn point() -> impl Strategy<Value = Point> {
    (-20.0..20.0f64, -20.0..20.0f64).prop_map(|(x, y)| [x, y])
}

/// An agent path of 1–60 positions (with repeats, as a robot that collides or turns makes).
fn path() -> impl Strategy<Value = Vec<Point>> {
    prop::collection::vec((point(), any::<bool>()), 1..60).prop_map(|v| {
        let mut out: Vec<Point> = Vec::new();
        for (p, repeat) in v {
            match out.last() {
                Some(&last) if repeat => out.push(last),
                _ => out.push(p),
            }
        }
        out
    })
}

fn config() -> impl Strategy<Value = MetricsConfig> {
    (0.1..5.0f64, 0.1..5.0f64, 0.1..5.0f64).prop_map(|(s, strict, n)| MetricsConfig {
        success_distance_m: s,
        strict_success_distance_m: strict,
        ndtw_threshold_m: n,
    })
}

proptest! {
    #[test]
    fn spl_is_between_zero_and_success_and_ndtw_in_unit_interval(
        episodes in prop::collection::vec(
            (path(), prop::collection::vec(point(), 1..30), point(), any::<bool>()),
            1..8,
        ),
        cfg in config(),
    ) {
        let (mut sr, mut spl) = (0.0, 0.0);
        for (p, reference, goal, called_stop) in &episodes {
            let geodesic = |q: Point| euclidean(q, *goal);
            let traj = Trajectory { path: p, called_stop: *called_stop, steps: p.len() };
            let m = episode_metrics(traj, reference, &geodesic, &cfg).unwrap();
            let s = if m.success { 1.0 } else { 0.0 };
            prop_assert!((0.0..=s).contains(&m.spl), "SPL {} with success {}", m.spl, m.success);
            prop_assert!(m.spl_strict <= m.spl + 1e-15 || cfg.strict_success_distance_m > cfg.success_distance_m);
            prop_assert!((0.0..=1.0).contains(&m.ndtw), "nDTW {}", m.ndtw);
            let exponent = dtw(&dedup_positions(p), reference) / (reference.len() as f64 * cfg.ndtw_threshold_m);
            prop_assert!(m.ndtw > 0.0 || exponent > 700.0, "nDTW 0 at exponent {exponent}");
            prop_assert!(m.sdtw <= m.ndtw && m.sdtw >= 0.0);
            prop_assert!(!m.success || m.oracle_success, "success without oracle success");
            sr += s;
            spl += m.spl;
        }
        let n = episodes.len() as f64;
        prop_assert!(0.0 <= spl / n && spl / n <= sr / n);
    }

    #[test]
    fn following_the_reference_exactly_gives_ndtw_one(reference in prop::collection::vec(point(), 1..30)) {
        let goal = *reference.last().unwrap();
        let geodesic = |q: Point| euclidean(q, goal);
        let traj = Trajectory { path: &reference, called_stop: true, steps: reference.len() };
        let m = episode_metrics(traj, &reference, &geodesic, &MetricsConfig::default()).unwrap();
        // Consecutive repeats in the reference are kept there but dropped from the path, and
        // DTW of a sequence against itself with repeats is still 0.
        prop_assert!((m.ndtw - 1.0).abs() < 1e-12, "nDTW {}", m.ndtw);
        prop_assert!(m.success);
    }
}
