//! What the simulator needs to know about the world's geometry, as a trait, so that the robot
//! and the detector run on the world crate's parry2d scene in production and on a tiny
//! hand-built [`BoxScene`] in unit tests and benchmarks.

/// Collision and line-of-sight queries in the world frame (metres).
pub trait Geometry {
    /// Whether a disc of radius `radius_m` centred at `centre` overlaps an obstacle (a wall or a
    /// blocking object).
    fn disc_collides(&self, centre: [f64; 2], radius_m: f64) -> bool;

    /// Whether the segment from `from` to the centre `target` of object `object_id` crosses no
    /// wall and no blocking object other than `object_id` itself.
    fn line_of_sight(&self, from: [f64; 2], object_id: u32, target: [f64; 2]) -> bool;

    /// Distance (m) along the ray `origin + t·unit_dir`, `0 ≤ t ≤ max_m`, to the first wall or
    /// blocking object, `None` when there is none within `max_m` (what the range sensor sees).
    /// A ray starting inside an obstacle hits it at 0.
    fn ray_distance(&self, origin: [f64; 2], unit_dir: [f64; 2], max_m: f64) -> Option<f64>;

    /// Outward unit normal of the obstacle surface nearest to a disc at `centre` that touches
    /// (or nearly touches) it, if one is found within `probe_m`.
    ///
    /// The default probes 32 directions at distances `probe_m·{1, 2, 4}`: the normal points
    /// away from the mean of the directions in which a small move collides. Implementations
    /// with exact contact queries may override it.
    fn contact_normal(&self, centre: [f64; 2], radius_m: f64, probe_m: f64) -> Option<[f64; 2]> {
        const PROBE_SCALES: [f64; 3] = [1.0, 2.0, 4.0];
        for scale in PROBE_SCALES {
            let d = probe_m * scale;
            let (mut sx, mut sy) = (0.0, 0.0);
            let mut any = false;
            for &[c, s] in probe_directions() {
                if self.disc_collides([centre[0] + d * c, centre[1] + d * s], radius_m) {
                    sx += c;
                    sy += s;
                    any = true;
                }
            }
            let n = (sx * sx + sy * sy).sqrt();
            if any && n > 1e-9 {
                return Some([-sx / n, -sy / n]);
            }
        }
        None
    }

    /// Like [`Geometry::contact_normal`], knowing that a small move of the disc along
    /// `towards` (any non-zero vector) collides: the blocked directions form an arc around
    /// `towards`; its two edges are found by bisection on the angle (9 halvings each side, to
    /// ≈ 0.35°), and the normal points away from the arc's middle. About 20 collision tests
    /// instead of 32–96; falls back to [`Geometry::contact_normal`] when the move along
    /// `towards` is free or the way back is blocked too (a narrow gap).
    fn contact_normal_towards(
        &self,
        centre: [f64; 2],
        radius_m: f64,
        probe_m: f64,
        towards: [f64; 2],
    ) -> Option<[f64; 2]> {
        const HALVINGS: usize = 9;
        let len = towards[0].hypot(towards[1]);
        if !(len > 0.0 && len.is_finite()) {
            return self.contact_normal(centre, radius_m, probe_m);
        }
        let u0 = towards[0] / len;
        let u1 = towards[1] / len;
        let dir = |phi: f64| {
            let (s, c) = phi.sin_cos();
            [c * u0 - s * u1, s * u0 + c * u1]
        };
        let blocked = |phi: f64| {
            let v = dir(phi);
            self.disc_collides(
                [centre[0] + probe_m * v[0], centre[1] + probe_m * v[1]],
                radius_m,
            )
        };
        let pi = std::f64::consts::PI;
        if !blocked(0.0) || blocked(pi) {
            return self.contact_normal(centre, radius_m, probe_m);
        }
        let mut edges = [0.0; 2];
        for (k, side) in [1.0, -1.0].into_iter().enumerate() {
            let (mut lo, mut hi) = (0.0, pi);
            for _ in 0..HALVINGS {
                let mid = 0.5 * (lo + hi);
                if blocked(side * mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            edges[k] = side * 0.5 * (lo + hi);
        }
        let m = dir(0.5 * (edges[0] + edges[1]));
        Some([-m[0], -m[1]])
    }
}

/// Number of directions probed by the default [`Geometry::contact_normal`].
const PROBE_DIRECTIONS: usize = 32;

/// Unit vectors of the probe directions, evenly spaced from angle 0 (computed once).
fn probe_directions() -> &'static [[f64; 2]; PROBE_DIRECTIONS] {
    static DIRS: std::sync::OnceLock<[[f64; 2]; PROBE_DIRECTIONS]> = std::sync::OnceLock::new();
    DIRS.get_or_init(|| {
        std::array::from_fn(|k| {
            let (s, c) = (std::f64::consts::TAU * k as f64 / PROBE_DIRECTIONS as f64).sin_cos();
            [c, s]
        })
    })
}

/// An axis-aligned box, `min` and `max` corners in the world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower-left corner.
    pub min: [f64; 2],
    /// Upper-right corner.
    pub max: [f64; 2],
}

impl Aabb {
    /// The box centred at `centre` with full extents `size` (`[width, depth]`).
    pub fn centred(centre: [f64; 2], size: [f64; 2]) -> Self {
        Aabb {
            min: [centre[0] - size[0] / 2.0, centre[1] - size[1] / 2.0],
            max: [centre[0] + size[0] / 2.0, centre[1] + size[1] / 2.0],
        }
    }

    /// Whether a disc overlaps the box (touching counts).
    pub fn overlaps_disc(&self, c: [f64; 2], r: f64) -> bool {
        let qx = c[0].clamp(self.min[0], self.max[0]);
        let qy = c[1].clamp(self.min[1], self.max[1]);
        let (dx, dy) = (c[0] - qx, c[1] - qy);
        dx * dx + dy * dy <= r * r
    }

    /// Entry distance of the ray `o + t·d`, `0 ≤ t ≤ max_m`, into the box (slab method; 0 when
    /// `o` is inside), `None` when it misses.
    pub fn ray_entry(&self, o: [f64; 2], d: [f64; 2], max_m: f64) -> Option<f64> {
        let (mut t0, mut t1) = (0.0f64, max_m);
        for k in 0..2 {
            if d[k].abs() < 1e-15 {
                if o[k] < self.min[k] || o[k] > self.max[k] {
                    return None;
                }
            } else {
                let a = (self.min[k] - o[k]) / d[k];
                let b = (self.max[k] - o[k]) / d[k];
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
                if t0 > t1 {
                    return None;
                }
            }
        }
        Some(t0)
    }

    /// Whether the segment `a → b` meets the box (slab method).
    pub fn meets_segment(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for k in 0..2 {
            let d = b[k] - a[k];
            if d.abs() < 1e-15 {
                if a[k] < self.min[k] || a[k] > self.max[k] {
                    return false;
                }
            } else {
                let (mut ta, mut tb) = ((self.min[k] - a[k]) / d, (self.max[k] - a[k]) / d);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                t0 = t0.max(ta);
                t1 = t1.min(tb);
                if t0 > t1 {
                    return false;
                }
            }
        }
        true
    }
}

/// A hand-built world of axis-aligned walls and box objects, for tests and benchmarks.
#[derive(Debug, Clone, Default)]
pub struct BoxScene {
    /// Walls and other anonymous obstacles.
    pub walls: Vec<Aabb>,
    /// Objects: `(id, footprint, blocking)`.
    pub objects: Vec<(u32, Aabb, bool)>,
}

impl BoxScene {
    /// A closed rectangular room `[0, w] × [0, h]` with walls of thickness `t` outside it.
    pub fn room(w: f64, h: f64, t: f64) -> Self {
        BoxScene {
            walls: vec![
                Aabb {
                    min: [-t, -t],
                    max: [w + t, 0.0],
                },
                Aabb {
                    min: [-t, h],
                    max: [w + t, h + t],
                },
                Aabb {
                    min: [-t, 0.0],
                    max: [0.0, h],
                },
                Aabb {
                    min: [w, 0.0],
                    max: [w + t, h],
                },
            ],
            objects: Vec::new(),
        }
    }
}

impl Geometry for BoxScene {
    fn disc_collides(&self, centre: [f64; 2], radius_m: f64) -> bool {
        self.walls.iter().any(|w| w.overlaps_disc(centre, radius_m))
            || self
                .objects
                .iter()
                .any(|(_, b, blocking)| *blocking && b.overlaps_disc(centre, radius_m))
    }

    fn line_of_sight(&self, from: [f64; 2], object_id: u32, target: [f64; 2]) -> bool {
        !self.walls.iter().any(|w| w.meets_segment(from, target))
            && !self.objects.iter().any(|(id, b, blocking)| {
                *blocking && *id != object_id && b.meets_segment(from, target)
            })
    }

    fn ray_distance(&self, origin: [f64; 2], unit_dir: [f64; 2], max_m: f64) -> Option<f64> {
        self.walls
            .iter()
            .chain(self.objects.iter().filter(|o| o.2).map(|o| &o.1))
            .filter_map(|b| b.ray_entry(origin, unit_dir, max_m))
            .min_by(f64::total_cmp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_queries() {
        let b = Aabb::centred([1.0, 1.0], [1.0, 0.5]);
        assert!(b.overlaps_disc([1.0, 1.4], 0.2));
        assert!(!b.overlaps_disc([1.0, 1.5], 0.2));
        assert!(b.meets_segment([0.0, 1.0], [2.0, 1.0]));
        assert!(!b.meets_segment([0.0, 2.0], [2.0, 2.0]));
        assert!(b.meets_segment([1.0, 0.0], [1.0, 2.0]));
        assert!(!b.meets_segment([0.0, 0.0], [0.4, 0.4]));
    }

    #[test]
    fn bisected_normal_of_a_slanted_wall() {
        // A wall whose surface normal is at 30°: approximate it by a rotated box through
        // BoxScene's AABBs is not possible, so use a disc obstacle (normal = radial direction).
        struct Pillar;
        impl Geometry for Pillar {
            fn disc_collides(&self, c: [f64; 2], r: f64) -> bool {
                c[0].hypot(c[1]) <= r + 1.0
            }
            fn line_of_sight(&self, _: [f64; 2], _: u32, _: [f64; 2]) -> bool {
                true
            }
            fn ray_distance(&self, o: [f64; 2], d: [f64; 2], max_m: f64) -> Option<f64> {
                // |o + t·d| = 1 with |d| = 1: t² + 2(o·d)t + |o|² − 1 = 0, nearer root.
                let b = o[0] * d[0] + o[1] * d[1];
                let c = o[0] * o[0] + o[1] * o[1] - 1.0;
                let disc = b * b - c;
                (disc >= 0.0)
                    .then(|| (-b - disc.sqrt()).max(0.0))
                    .filter(|&t| t <= max_m && (c <= 0.0 || b < 0.0))
            }
        }
        for deg in [0.0f64, 30.0, 100.0, -150.0] {
            let a = deg.to_radians();
            let (s, c) = a.sin_cos();
            // Disc of radius 0.18 touching the unit pillar from direction `a`.
            let centre = [1.181 * c, 1.181 * s];
            // Moving towards the pillar, 40° off the radial direction.
            let t = [-(a + 0.7).cos(), -(a + 0.7).sin()];
            let n = Pillar
                .contact_normal_towards(centre, 0.18, 0.004, t)
                .unwrap();
            let err = (n[1].atan2(n[0]) - a).abs();
            assert!(err < 0.5f64.to_radians(), "{deg}: {n:?}");
            let n = Pillar.contact_normal(centre, 0.18, 0.004).unwrap();
            assert!(
                (n[1].atan2(n[0]) - a).abs() < 6f64.to_radians(),
                "{deg}: {n:?}"
            );
        }
    }

    #[test]
    fn probed_normal_of_a_wall() {
        let s = BoxScene::room(4.0, 4.0, 0.1);
        // Touching the right wall (x = 4) from the inside.
        let n = s.contact_normal([4.0 - 0.181, 2.0], 0.18, 0.005).unwrap();
        assert!((n[0] + 1.0).abs() < 1e-6 && n[1].abs() < 1e-6, "{n:?}");
        // In the middle: no contact.
        assert!(s.contact_normal([2.0, 2.0], 0.18, 0.005).is_none());
        // In the lower-left corner the normal points diagonally inwards.
        let n = s.contact_normal([0.181, 0.181], 0.18, 0.005).unwrap();
        assert!(n[0] > 0.5 && n[1] > 0.5, "{n:?}");
    }
}
