//! Route geometry: polylines in the world frame (metres), their length, simplification
//! (string pulling), resampling at a fixed spacing, turning angles, and the VLN-CE
//! shortest-path action count.

use nlslam_geometry::wrap_angle;

/// A point in the world frame, `[x_m, y_m]`.
pub type Point = [f64; 2];

/// Euclidean distance between two points, metres.
pub fn dist(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Length of a polyline, metres (sum of Euclidean segment lengths).
pub fn polyline_length(path: &[Point]) -> f64 {
    path.windows(2).map(|w| dist(w[0], w[1])).sum()
}

/// Heading of the segment `a → b` in the world frame, radians (CCW from +x).
pub fn heading(a: Point, b: Point) -> f64 {
    (b[1] - a[1]).atan2(b[0] - a[0])
}

/// Drop consecutive duplicate points (closer than `eps_m`).
pub fn dedup(path: &[Point], eps_m: f64) -> Vec<Point> {
    let mut out: Vec<Point> = Vec::with_capacity(path.len());
    for &p in path {
        if out.last().is_none_or(|&q| dist(p, q) > eps_m) {
            out.push(p);
        }
    }
    out
}

/// Whether the straight segment `a → b` stays in free space, checked every `step_m` metres
/// with `is_free`.
pub fn segment_is_free(a: Point, b: Point, step_m: f64, is_free: &impl Fn(Point) -> bool) -> bool {
    let n = (dist(a, b) / step_m).ceil().max(1.0) as usize;
    (0..=n).all(|k| {
        let t = k as f64 / n as f64;
        is_free([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
    })
}

/// String pulling: replace a (grid-jagged) path by a shorter polyline through a subset of its
/// points, each shortcut checked free with [`segment_is_free`]. From each anchor the farthest
/// point whose shortcut is free is taken (scanning forward, giving up after `lookahead` blocked
/// points in a row). The first and last points are kept.
pub fn string_pull(
    path: &[Point],
    step_m: f64,
    lookahead: usize,
    is_free: &impl Fn(Point) -> bool,
) -> Vec<Point> {
    if path.len() <= 2 {
        return path.to_vec();
    }
    let mut out = vec![path[0]];
    let mut i = 0;
    while i + 1 < path.len() {
        let mut best = i + 1;
        let mut blocked = 0;
        let mut j = i + 2;
        while j < path.len() {
            if segment_is_free(path[i], path[j], step_m, is_free) {
                best = j;
                blocked = 0;
            } else {
                blocked += 1;
                if blocked > lookahead {
                    break;
                }
            }
            j += 1;
        }
        out.push(path[best]);
        i = best;
    }
    out
}

/// Resample a polyline at `spacing_m` along its arc length: the first point, then one point every
/// `spacing_m` metres of arc, then the last point (the final gap may be shorter). Chords are at
/// most `spacing_m` long (shorter across corners).
pub fn resample(path: &[Point], spacing_m: f64) -> Vec<Point> {
    let path = dedup(path, 1e-9);
    let Some(&first) = path.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut next_s = spacing_m;
    let mut s0 = 0.0;
    for w in path.windows(2) {
        let l = dist(w[0], w[1]);
        while next_s <= s0 + l + 1e-12 {
            let t = ((next_s - s0) / l).clamp(0.0, 1.0);
            out.push([
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ]);
            next_s += spacing_m;
        }
        s0 += l;
    }
    let last = *path.last().unwrap_or(&first);
    if out.last().is_some_and(|&q| dist(q, last) > 1e-6) {
        out.push(last);
    } else if let Some(q) = out.last_mut() {
        *q = last;
    }
    out
}

/// Signed turning angle at each interior vertex of a polyline, radians (positive = left / CCW).
/// Element `k` belongs to vertex `k + 1`.
pub fn turning_angles(path: &[Point]) -> Vec<f64> {
    path.windows(3)
        .map(|w| wrap_angle(heading(w[1], w[2]) - heading(w[0], w[1])))
        .collect()
}

/// Cumulative arc length at each vertex, metres (`0` at the first).
pub fn arc_lengths(path: &[Point]) -> Vec<f64> {
    let mut s = Vec::with_capacity(path.len());
    let mut acc = 0.0;
    for (k, &p) in path.iter().enumerate() {
        if k > 0 {
            acc += dist(path[k - 1], p);
        }
        s.push(acc);
    }
    s
}

/// The point at arc length `s_m` along a polyline (clamped to its ends).
pub fn point_at(path: &[Point], s_m: f64) -> Point {
    let mut acc = 0.0;
    for w in path.windows(2) {
        let l = dist(w[0], w[1]);
        if acc + l >= s_m && l > 0.0 {
            let t = ((s_m - acc) / l).clamp(0.0, 1.0);
            return [
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ];
        }
        acc += l;
    }
    path.last().copied().unwrap_or([0.0, 0.0])
}

/// Heading of the polyline at arc length `s_m` (of the segment containing it), radians.
pub fn heading_at(path: &[Point], s_m: f64) -> f64 {
    let mut acc = 0.0;
    let mut last = 0.0;
    for w in path.windows(2) {
        let l = dist(w[0], w[1]);
        if l > 0.0 {
            last = heading(w[0], w[1]);
            if acc + l > s_m {
                return last;
            }
        }
        acc += l;
    }
    last
}

/// The VLN-CE action space used to count shortest-path actions.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpace {
    /// Length of one `MOVE_FORWARD`, metres (VLN-CE: 0.25).
    pub forward_m: f64,
    /// Angle of one `TURN_LEFT` / `TURN_RIGHT`, degrees (VLN-CE: 15).
    pub turn_deg: f64,
}

impl Default for ActionSpace {
    fn default() -> Self {
        ActionSpace {
            forward_m: 0.25,
            turn_deg: 15.0,
        }
    }
}

/// Number of VLN-CE actions a shortest-path follower takes along `path` from heading
/// `start_theta_rad`: the path is resampled at `forward_m`; for every sample the follower first
/// turns (in `turn_deg` steps, rounding to the nearest step) towards it, then moves forward once;
/// a final `STOP` counts as one action. The heading is tracked in whole turn steps, as the
/// simulator's robot would.
pub fn vlnce_action_count(path: &[Point], start_theta_rad: f64, space: &ActionSpace) -> usize {
    let pts = resample(path, space.forward_m);
    let step = space.turn_deg.to_radians();
    let mut h = start_theta_rad;
    let mut actions = 0usize;
    for w in pts.windows(2) {
        if dist(w[0], w[1]) < 1e-9 {
            continue;
        }
        let d = wrap_angle(heading(w[0], w[1]) - h);
        let k = (d.abs() / step).round();
        h += d.signum() * k * step;
        actions += k as usize + 1;
    }
    actions + 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn resample_spacing_and_ends() {
        let path = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.1]];
        let r = resample(&path, 0.25);
        assert_eq!(r[0], [0.0, 0.0]);
        assert_eq!(*r.last().unwrap(), [1.0, 1.1]);
        // 2.1 m of arc: samples at 0, .25, ..., 2.0 (9 points) then the end.
        assert_eq!(r.len(), 10);
        for w in r.windows(2) {
            assert!(dist(w[0], w[1]) <= 0.25 + 1e-9);
        }
        assert!((r[4][0] - 1.0).abs() < 1e-12 && r[4][1].abs() < 1e-12);
        assert!((polyline_length(&r) - 2.1).abs() < 1e-9);
    }

    #[test]
    fn resample_exact_multiple_has_no_duplicate_end() {
        let r = resample(&[[0.0, 0.0], [1.0, 0.0]], 0.25);
        assert_eq!(r.len(), 5);
        assert_eq!(r[4], [1.0, 0.0]);
    }

    #[test]
    fn turning_angles_signs() {
        // Left turn (CCW) is positive.
        let a = turning_angles(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [2.0, 1.0]]);
        assert!((a[0] - PI / 2.0).abs() < 1e-12);
        assert!((a[1] + PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn vlnce_actions_hand_computed() {
        let s = ActionSpace::default();
        // 2 m straight ahead: 8 forwards + stop.
        assert_eq!(vlnce_action_count(&[[0.0, 0.0], [2.0, 0.0]], 0.0, &s), 9);
        // Facing backwards first: 12 turns of 15°.
        assert_eq!(vlnce_action_count(&[[0.0, 0.0], [2.0, 0.0]], PI, &s), 21);
        // 1 m, left 90°, 1 m: 4 + 6 + 4 + stop.
        assert_eq!(
            vlnce_action_count(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], 0.0, &s),
            15
        );
    }

    #[test]
    fn string_pull_cuts_staircase() {
        let stairs: Vec<Point> = (0..20)
            .map(|k| {
                [
                    (k / 2) as f64 * 0.1 + (k % 2) as f64 * 0.1,
                    (k / 2) as f64 * 0.1,
                ]
            })
            .collect();
        let p = string_pull(&stairs, 0.02, 5, &|_| true);
        assert_eq!(p.len(), 2);
        // With a wall at x in [0.3, 0.35] for y < 0.5 the path must bend.
        let wall = |q: Point| !(q[0] > 0.3 && q[0] < 0.35 && q[1] < 0.5);
        let l = [[0.0, 0.0], [0.0, 0.6], [0.8, 0.6], [0.8, 0.0]];
        let fine = resample(&l, 0.05);
        let p = string_pull(&fine, 0.01, 200, &wall);
        assert!(p.len() >= 3);
        for w in p.windows(2) {
            assert!(segment_is_free(w[0], w[1], 0.01, &wall));
        }
    }
}
