//! Segmentation of a route into manoeuvres: turns of significant angle (clusters of nearby bends
//! summed), turn-arounds and door crossings, ordered by arc length. The straight runs are what
//! lies between them.

use crate::route::{Point, arc_lengths, dist, point_at, resample, turning_angles};
use nlslam_world::WorldObject;
use serde::{Deserialize, Serialize};

/// Parameters of the segmentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentConfig {
    /// Smallest summed bend that counts as a turn, degrees (default 35).
    pub min_turn_deg: f64,
    /// Bends closer than this along the route are summed into one turn, metres (default 0.8).
    pub merge_m: f64,
    /// A turn of at least this angle is a turn-around, degrees (default 150).
    pub turn_around_deg: f64,
    /// A door counts as crossed when the route crosses its doorway line within its half width
    /// plus this margin, metres (default 0.15).
    pub door_margin_m: f64,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        SegmentConfig {
            min_turn_deg: 35.0,
            merge_m: 0.8,
            turn_around_deg: 150.0,
            door_margin_m: 0.15,
        }
    }
}

/// What happens at a route event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventKind {
    /// A turn by `angle_rad` (positive = left / CCW); a turn-around when `around`.
    Turn {
        /// Signed summed turning angle, radians.
        angle_rad: f64,
        /// Whether the turn is a turn-around.
        around: bool,
    },
    /// The route crosses the doorway of door object `object_id`.
    Door {
        /// Id of the door object.
        object_id: u32,
    },
}

/// A manoeuvre at a point of the route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteEvent {
    /// Arc length along the route where it happens, metres.
    pub s_m: f64,
    /// Where it happens, world frame, metres.
    pub position: Point,
    /// What happens.
    pub kind: EventKind,
}

/// Turns and door crossings of a (simplified) route, sorted by arc length.
pub fn segment(route: &[Point], doors: &[&WorldObject], cfg: &SegmentConfig) -> Vec<RouteEvent> {
    let mut events = Vec::new();
    let s = arc_lengths(route);
    let angles = turning_angles(route);
    // Cluster bends: vertex k+1 has angle angles[k].
    let mut k = 0;
    while k < angles.len() {
        let mut sum = angles[k];
        let (s_first, mut s_last) = (s[k + 1], s[k + 1]);
        let mut j = k + 1;
        while j < angles.len() && s[j + 1] - s_last < cfg.merge_m {
            sum += angles[j];
            s_last = s[j + 1];
            j += 1;
        }
        if sum.abs() >= cfg.min_turn_deg.to_radians() {
            let s_mid = 0.5 * (s_first + s_last);
            events.push(RouteEvent {
                s_m: s_mid,
                position: point_at(route, s_mid),
                kind: EventKind::Turn {
                    angle_rad: sum,
                    around: sum.abs() >= cfg.turn_around_deg.to_radians(),
                },
            });
        }
        k = j;
    }
    // Door crossings, on a fine resampling of the route.
    let fine = resample(route, 0.05);
    let fs = arc_lengths(&fine);
    for d in doors {
        let (c, sn) = (d.yaw_rad.cos(), d.yaw_rad.sin());
        let local = |p: Point| {
            let (dx, dy) = (p[0] - d.position[0], p[1] - d.position[1]);
            [c * dx + sn * dy, -sn * dx + c * dy]
        };
        for i in 1..fine.len() {
            let (a, b) = (local(fine[i - 1]), local(fine[i]));
            if (a[1] <= 0.0) != (b[1] <= 0.0) {
                let t = a[1] / (a[1] - b[1]);
                let x = a[0] + t * (b[0] - a[0]);
                if x.abs() <= 0.5 * d.size_m[0] + cfg.door_margin_m {
                    let s_m = fs[i - 1] + t * dist(fine[i - 1], fine[i]);
                    events.push(RouteEvent {
                        s_m,
                        position: point_at(route, s_m),
                        kind: EventKind::Door { object_id: d.id },
                    });
                    break;
                }
            }
        }
    }
    events.sort_by(|a, b| a.s_m.total_cmp(&b.s_m));
    events
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn door(id: u32, position: Point, yaw_rad: f64) -> WorldObject {
        WorldObject {
            yaw_rad,
            size_m: [0.9, 0.05],
            ..WorldObject::point(id, "door", position)
        }
    }

    #[test]
    fn corner_cut_in_two_bends_is_one_left_turn() {
        let route = [[0.0, 0.0], [2.0, 0.0], [2.3, 0.3], [2.3, 3.0]];
        let ev = segment(&route, &[], &SegmentConfig::default());
        assert_eq!(ev.len(), 1, "{ev:?}");
        match ev[0].kind {
            EventKind::Turn { angle_rad, around } => {
                assert!((angle_rad - FRAC_PI_2).abs() < 1e-9);
                assert!(!around);
            }
            _ => panic!(),
        }
        assert!(ev[0].s_m > 2.0 && ev[0].s_m < 2.5);
    }

    #[test]
    fn small_bends_are_not_turns() {
        let route = [[0.0, 0.0], [2.0, 0.0], [4.0, 0.4], [6.0, 0.4]];
        assert!(segment(&route, &[], &SegmentConfig::default()).is_empty());
    }

    #[test]
    fn right_turn_then_door() {
        // Door in a wall along y = -2 (doorway line along x), crossed going down.
        let route = [[0.0, 0.0], [3.0, 0.0], [3.0, -4.0]];
        let d = door(7, [3.1, -2.0], 0.0);
        let far = door(8, [6.0, -2.0], 0.0);
        let ev = segment(&route, &[&d, &far], &SegmentConfig::default());
        assert_eq!(ev.len(), 2, "{ev:?}");
        assert!(matches!(ev[0].kind, EventKind::Turn { angle_rad, .. } if angle_rad < 0.0));
        assert!(matches!(ev[1].kind, EventKind::Door { object_id: 7 }));
        assert!((ev[1].s_m - 5.0).abs() < 1e-6);
    }
}
