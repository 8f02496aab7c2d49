//! VLN-CE episode metrics: SR, OSR, SPL, nDTW, SDTW, NE, TL and steps.
//!
//! Definitions follow VLN-CE (Krantz et al., 2020), `habitat_extensions/measures.py` and
//! `vlnce_task.yaml`, with the habitat `SPL`/`Success` measures they build on. With
//! `path = [p_0, …, p_T]` the agent's true positions (world frame, metres; `p_0` the start),
//! `r = [r_1, …, r_M]` the reference path, `g(p)` the geodesic distance from `p` to the goal
//! and `d` the success distance ([`MetricsConfig::success_distance_m`], 3.0 m in VLN-CE):
//!
//! | metric | formula | notes |
//! |---|---|---|
//! | success `S` | `stop called ∧ g(p_T) < d` | the episode ends by the agent's `Stop`, not by the step limit |
//! | oracle success (OSR) | `∃ t: g(p_t) < d` | every visited position, the start included |
//! | SPL | `S · d0 / max(d0, p)` | `d0 = g(p_0)` (geodesic shortest-path length), `p = Σ‖p_t − p_{t−1}‖` (Euclidean); `S` when `max(d0, p) = 0` |
//! | nDTW | `exp(−DTW(path′, r) / (M · d_ndtw))` | exact DTW with Euclidean point costs, `path′` = `path` with consecutive repeated positions dropped (as VLN-CE does); `d_ndtw` = [`MetricsConfig::ndtw_threshold_m`], 3.0 m in VLN-CE |
//! | SDTW | `S · nDTW` | |
//! | NE | `g(p_T)` | navigation error, geodesic, metres |
//! | TL | `Σ‖p_t − p_{t−1}‖` | trajectory length, Euclidean, metres |
//! | steps | number of actions the agent issued, the final `Stop` included | |
//!
//! The strict variants `SR@1m`/`SPL@1m` use [`MetricsConfig::strict_success_distance_m`]
//! (1.0 m), which an object-centric task deserves (the goal point is next to the object).
//!
//! Everything here is a pure function of paths and a geodesic-distance callback, so it is tested
//! without a world.

use serde::{Deserialize, Serialize};

/// A 2D position in the world frame, metres.
pub type Point = [f64; 2];

/// Thresholds of the metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// Success distance `d`, metres: success when the agent stops with geodesic distance to the
    /// goal strictly below it. Default 3.0 m (VLN-CE `SUCCESS_DISTANCE`).
    pub success_distance_m: f64,
    /// Strict success distance for `SR@1m`/`SPL@1m`, metres. Default 1.0 m.
    pub strict_success_distance_m: f64,
    /// nDTW normalising distance `d_ndtw`, metres. Default 3.0 m (VLN-CE `NDTW.SUCCESS_DISTANCE`).
    pub ndtw_threshold_m: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            success_distance_m: 3.0,
            strict_success_distance_m: 1.0,
            ndtw_threshold_m: 3.0,
        }
    }
}

/// Why metrics could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// The agent path has no position (it must hold at least the start).
    #[error("empty agent path")]
    EmptyPath,
    /// The reference path is empty (nDTW is undefined).
    #[error("empty reference path")]
    EmptyReference,
    /// A position is NaN or infinite.
    #[error("{which} position {index} is not finite: {point:?}")]
    NonFinitePoint {
        /// `"agent path"` or `"reference path"`.
        which: &'static str,
        /// Index in that path.
        index: usize,
        /// The offending point.
        point: Point,
    },
    /// The geodesic callback returned a NaN, infinite or negative distance.
    #[error("geodesic distance to the goal at {point:?} is {value} (unreachable or off the map)")]
    BadGeodesic {
        /// Where it was queried.
        point: Point,
        /// What it returned.
        value: f64,
    },
    /// A threshold is not a positive finite number.
    #[error("metrics config `{key}` = {value} must be positive and finite")]
    BadThreshold {
        /// The config key.
        key: &'static str,
        /// Its value.
        value: f64,
    },
}

/// The metrics of one episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// `S`: stop called and `NE < d`.
    pub success: bool,
    /// Oracle success: some visited position within `d` of the goal.
    pub oracle_success: bool,
    /// Success weighted by (normalised inverse) path length, in [0, 1].
    pub spl: f64,
    /// Normalised dynamic time warping, in (0, 1].
    pub ndtw: f64,
    /// Success weighted by nDTW.
    pub sdtw: f64,
    /// Navigation error: geodesic distance from the final position to the goal, metres.
    pub ne_m: f64,
    /// Trajectory length (Euclidean, summed over steps), metres.
    pub tl_m: f64,
    /// Actions issued, the final `Stop` included.
    pub steps: usize,
    /// Geodesic distance from the start to the goal (`d0`), metres.
    pub shortest_path_length_m: f64,
    /// Success at the strict distance (1.0 m by default).
    pub success_strict: bool,
    /// SPL at the strict distance.
    pub spl_strict: f64,
}

/// The outcome of an episode as the metrics see it.
#[derive(Debug, Clone, Copy)]
pub struct Trajectory<'a> {
    /// The agent's true positions: the start, then one per executed action (world frame, m).
    pub path: &'a [Point],
    /// Whether the agent ended the episode with `Stop` (rather than hitting the step limit).
    pub called_stop: bool,
    /// Actions issued, the final `Stop` included.
    pub steps: usize,
}

fn check_points(which: &'static str, pts: &[Point]) -> Result<(), MetricsError> {
    for (index, p) in pts.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(MetricsError::NonFinitePoint {
                which,
                index,
                point: *p,
            });
        }
    }
    Ok(())
}

fn check_threshold(key: &'static str, value: f64) -> Result<(), MetricsError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MetricsError::BadThreshold { key, value })
    }
}

/// Euclidean distance between two points, metres.
#[inline]
pub fn euclidean(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Trajectory length `Σ‖p_t − p_{t−1}‖`, metres (0 for fewer than two points).
pub fn path_length(path: &[Point]) -> f64 {
    path.windows(2).map(|w| euclidean(w[0], w[1])).sum()
}

/// SPL of one episode: `S · d0 / max(d0, p)`; `S` when `max(d0, p) = 0` (start at the goal and
/// no motion), where habitat would divide by zero.
pub fn spl(success: bool, shortest_path_length_m: f64, path_length_m: f64) -> f64 {
    if !success {
        return 0.0;
    }
    let m = shortest_path_length_m.max(path_length_m);
    if m > 0.0 {
        shortest_path_length_m / m
    } else {
        1.0
    }
}

/// The path with consecutive repeated positions dropped (exact equality, as VLN-CE's `NDTW`
/// measure skips an update whose position equals the last recorded one).
pub fn dedup_positions(path: &[Point]) -> Vec<Point> {
    let mut out: Vec<Point> = Vec::with_capacity(path.len());
    for p in path {
        if out.last() != Some(p) {
            out.push(*p);
        }
    }
    out
}

/// Exact dynamic time warping distance between two point sequences with Euclidean point costs:
/// `D(i, j) = ‖a_i − b_j‖ + min(D(i−1, j), D(i, j−1), D(i−1, j−1))`, `D(0, 0) = 0`,
/// returning `D(|a|, |b|)` (metres). `O(|a|·|b|)` time, `O(|b|)` memory. Infinite when either
/// sequence is empty.
pub fn dtw(a: &[Point], b: &[Point]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    let m = b.len();
    // prev[j] = D(i-1, j), cur[j] = D(i, j), with index 0 the empty prefix.
    let mut prev = vec![f64::INFINITY; m + 1];
    let mut cur = vec![f64::INFINITY; m + 1];
    prev[0] = 0.0;
    for ai in a {
        cur[0] = f64::INFINITY;
        for j in 1..=m {
            let c = euclidean(*ai, b[j - 1]);
            let best = prev[j].min(cur[j - 1]).min(prev[j - 1]);
            cur[j] = c + best;
        }
        std::mem::swap(&mut prev, &mut cur);
        prev[0] = f64::INFINITY;
    }
    prev[m]
}

/// nDTW = `exp(−DTW(dedup(path), reference) / (|reference| · threshold_m))`.
pub fn ndtw(path: &[Point], reference: &[Point], threshold_m: f64) -> f64 {
    let p = dedup_positions(path);
    let d = dtw(&p, reference);
    (-d / (reference.len() as f64 * threshold_m)).exp()
}

/// All metrics of one episode. `geodesic_to_goal(p)` is the geodesic distance from `p` to the
/// goal in metres (it must be finite and non-negative at every visited position).
pub fn episode_metrics(
    trajectory: Trajectory<'_>,
    reference: &[Point],
    geodesic_to_goal: &dyn Fn(Point) -> f64,
    cfg: &MetricsConfig,
) -> Result<EpisodeMetrics, MetricsError> {
    check_threshold("success_distance_m", cfg.success_distance_m)?;
    check_threshold("strict_success_distance_m", cfg.strict_success_distance_m)?;
    check_threshold("ndtw_threshold_m", cfg.ndtw_threshold_m)?;
    let path = trajectory.path;
    if path.is_empty() {
        return Err(MetricsError::EmptyPath);
    }
    if reference.is_empty() {
        return Err(MetricsError::EmptyReference);
    }
    check_points("agent path", path)?;
    check_points("reference path", reference)?;
    let geo = |p: Point| -> Result<f64, MetricsError> {
        let value = geodesic_to_goal(p);
        if value.is_finite() && value >= 0.0 {
            Ok(value)
        } else {
            Err(MetricsError::BadGeodesic { point: p, value })
        }
    };
    let d0 = geo(path[0])?;
    let ne = geo(path[path.len() - 1])?;
    let mut min_d = d0.min(ne);
    // Interior points (none when the path is a single position: an immediate stop).
    for p in path.iter().skip(1).take(path.len().saturating_sub(2)) {
        min_d = min_d.min(geo(*p)?);
    }
    let tl = path_length(path);
    let success = trajectory.called_stop && ne < cfg.success_distance_m;
    let success_strict = trajectory.called_stop && ne < cfg.strict_success_distance_m;
    let ndtw = ndtw(path, reference, cfg.ndtw_threshold_m);
    Ok(EpisodeMetrics {
        success,
        oracle_success: min_d < cfg.success_distance_m,
        spl: spl(success, d0, tl),
        ndtw,
        sdtw: if success { ndtw } else { 0.0 },
        ne_m: ne,
        tl_m: tl,
        steps: trajectory.steps,
        shortest_path_length_m: d0,
        success_strict,
        spl_strict: spl(success_strict, d0, tl),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    /// Brute-force DTW by recursion over all warping paths, for small inputs.
    fn dtw_brute(a: &[Point], b: &[Point]) -> f64 {
        fn rec(a: &[Point], b: &[Point], i: usize, j: usize) -> f64 {
            let c = euclidean(a[i], b[j]);
            if i == 0 && j == 0 {
                return c;
            }
            let mut best = f64::INFINITY;
            if i > 0 {
                best = best.min(rec(a, b, i - 1, j));
            }
            if j > 0 {
                best = best.min(rec(a, b, i, j - 1));
            }
            if i > 0 && j > 0 {
                best = best.min(rec(a, b, i - 1, j - 1));
            }
            c + best
        }
        rec(a, b, a.len() - 1, b.len() - 1)
    }

    #[test]
    fn dtw_hand_computed() {
        // Identical sequences: 0.
        let r = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert_eq!(dtw(&r, &r), 0.0);
        // Shifted by 1 m sideways: each of the 3 aligned pairs costs 1.
        let s = [[0.0, 1.0], [1.0, 1.0], [2.0, 1.0]];
        assert!(close(dtw(&s, &r), 3.0));
        // One point against three: sum of its distances to all of them: 1 + 0 + 1.
        assert!(close(dtw(&[[1.0, 0.0]], &r), 2.0));
        // Stuttering path aligns with no extra cost.
        let st = [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 0.0]];
        assert_eq!(dtw(&st, &r), 0.0);
        assert_eq!(dtw(&[], &r), f64::INFINITY);
    }

    #[test]
    fn dtw_matches_brute_force() {
        let a = [[0.0, 0.0], [0.3, 1.2], [2.0, 0.5], [2.5, 2.5], [1.0, 3.0]];
        let b = [[0.1, 0.0], [1.0, 1.0], [2.2, 1.7], [1.5, 3.1]];
        assert!(close(dtw(&a, &b), dtw_brute(&a, &b)));
        assert!(close(dtw(&b, &a), dtw_brute(&b, &a)));
        assert!(close(dtw(&a, &b), dtw(&b, &a)), "DTW is symmetric");
    }

    #[test]
    fn ndtw_hand_computed_and_skips_repeats() {
        let r = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        let s = [[0.0, 1.0], [1.0, 1.0], [2.0, 1.0]];
        // exp(-3 / (3 * 3)) = exp(-1/3).
        assert!(close(ndtw(&s, &r, 3.0), (-1.0f64 / 3.0).exp()));
        // Repeated positions (turning in place) change nothing, even when they would cost.
        let s_rep = [[0.0, 1.0], [0.0, 1.0], [0.0, 1.0], [1.0, 1.0], [2.0, 1.0]];
        assert!(close(ndtw(&s_rep, &r, 3.0), (-1.0f64 / 3.0).exp()));
        assert_eq!(ndtw(&r, &r, 3.0), 1.0);
        assert_eq!(dedup_positions(&s_rep), s.to_vec());
        // Non-consecutive repeats are kept.
        let back = [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]];
        assert_eq!(dedup_positions(&back).len(), 3);
    }

    #[test]
    fn spl_cases() {
        assert_eq!(spl(false, 5.0, 5.0), 0.0);
        assert_eq!(spl(true, 5.0, 10.0), 0.5);
        // Shorter than the geodesic (cut a corner the grid did not): capped at 1.
        assert_eq!(spl(true, 5.0, 4.0), 1.0);
        assert_eq!(spl(true, 0.0, 0.0), 1.0);
        assert!(close(
            path_length(&[[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [3.0, 5.0]]),
            6.0
        ));
    }

    /// Straight corridor along x; goal at x = 10; geodesic = |10 − x| + |y|.
    fn corridor(p: Point) -> f64 {
        (10.0 - p[0]).abs() + p[1].abs()
    }

    fn line(from: f64, to: f64, step: f64) -> Vec<Point> {
        let n = ((to - from) / step).round() as usize;
        (0..=n).map(|i| [from + step * i as f64, 0.0]).collect()
    }

    #[test]
    fn episode_success_on_reference() {
        let reference = line(0.0, 10.0, 0.25);
        let path = line(0.0, 9.0, 0.25); // stops 1 m short
        let m = episode_metrics(
            Trajectory {
                path: &path,
                called_stop: true,
                steps: path.len(),
            },
            &reference,
            &corridor,
            &MetricsConfig::default(),
        )
        .unwrap();
        assert!(m.success && m.oracle_success);
        assert!(!m.success_strict, "1.0 m is not < 1.0 m");
        assert_eq!(m.spl_strict, 0.0);
        assert!(close(m.ne_m, 1.0));
        assert!(close(m.tl_m, 9.0));
        assert!(close(m.shortest_path_length_m, 10.0));
        assert!(close(m.spl, 1.0), "tl 9 < d0 10: SPL = 10 / max(10, 9) = 1");
        // DTW: path points 0..9 match exactly; reference points 9.25..10 (4 of them) align with
        // the last path point 9.0 at costs 0.25, 0.5, 0.75, 1.0 = 2.5.
        let expect = (-2.5 / (41.0 * 3.0f64)).exp();
        assert!(close(m.ndtw, expect), "{} vs {}", m.ndtw, expect);
        assert_eq!(m.sdtw, m.ndtw);
        assert_eq!(m.steps, 37);
    }

    #[test]
    fn episode_failures() {
        let reference = line(0.0, 10.0, 0.25);
        let cfg = MetricsConfig::default();
        // Overshoots past the goal and comes back to 4 m: oracle success but no success.
        let mut path = line(0.0, 12.0, 0.5);
        path.push([6.0, 0.0]);
        let m = episode_metrics(
            Trajectory {
                path: &path,
                called_stop: true,
                steps: path.len(),
            },
            &reference,
            &corridor,
            &cfg,
        )
        .unwrap();
        assert!(!m.success && m.oracle_success);
        assert_eq!((m.spl, m.sdtw), (0.0, 0.0));
        assert!(close(m.ne_m, 4.0));
        assert!(close(m.tl_m, 18.0));
        // Reaches the goal but never calls stop: no success.
        let path = line(0.0, 10.0, 0.25);
        let m = episode_metrics(
            Trajectory {
                path: &path,
                called_stop: false,
                steps: 500,
            },
            &reference,
            &corridor,
            &cfg,
        )
        .unwrap();
        assert!(!m.success && m.oracle_success && m.ne_m == 0.0 && m.ndtw == 1.0);
        // Success boundary: strictly less than d.
        let path = [[0.0, 0.0], [7.0, 0.0]];
        let m = episode_metrics(
            Trajectory {
                path: &path,
                called_stop: true,
                steps: 2,
            },
            &reference,
            &corridor,
            &cfg,
        )
        .unwrap();
        assert!(!m.success && !m.oracle_success);
        // The start already within d counts for OSR (VLN-CE updates at reset).
        let path = [[8.0, 0.0], [0.0, 0.0]];
        let m = episode_metrics(
            Trajectory {
                path: &path,
                called_stop: true,
                steps: 2,
            },
            &reference,
            &corridor,
            &cfg,
        )
        .unwrap();
        assert!(m.oracle_success && !m.success);
    }

    /// Regression: an agent that stops at once has a one-point path (no interior points).
    #[test]
    fn immediate_stop_single_point_path() {
        let reference = line(0.0, 10.0, 0.25);
        let m = episode_metrics(
            Trajectory {
                path: &[[0.0, 0.0]],
                called_stop: true,
                steps: 1,
            },
            &reference,
            &corridor,
            &MetricsConfig::default(),
        )
        .unwrap();
        assert!(!m.success && !m.oracle_success);
        assert_eq!((m.tl_m, m.ne_m, m.steps), (0.0, 10.0, 1));
        let m = episode_metrics(
            Trajectory {
                path: &[[9.0, 0.0]],
                called_stop: true,
                steps: 1,
            },
            &reference,
            &corridor,
            &MetricsConfig::default(),
        )
        .unwrap();
        assert!(
            m.success && m.spl == 1.0,
            "starting at the goal and stopping succeeds"
        );
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let r = [[0.0, 0.0]];
        let cfg = MetricsConfig::default();
        let t = |path| Trajectory {
            path,
            called_stop: true,
            steps: 1,
        };
        assert_eq!(
            episode_metrics(t(&[]), &r, &corridor, &cfg),
            Err(MetricsError::EmptyPath)
        );
        assert_eq!(
            episode_metrics(t(&[[0.0, 0.0]]), &[], &corridor, &cfg),
            Err(MetricsError::EmptyReference)
        );
        assert!(matches!(
            episode_metrics(t(&[[f64::NAN, 0.0]]), &r, &corridor, &cfg),
            Err(MetricsError::NonFinitePoint { index: 0, .. })
        ));
        assert!(matches!(
            episode_metrics(t(&[[0.0, 0.0]]), &r, &|_| f64::INFINITY, &cfg),
            Err(MetricsError::BadGeodesic { .. })
        ));
        let bad = MetricsConfig {
            ndtw_threshold_m: 0.0,
            ..cfg
        };
        assert!(matches!(
            episode_metrics(t(&[[0.0, 0.0]]), &r, &corridor, &bad),
            Err(MetricsError::BadThreshold { .. })
        ));
    }
}
