//! Collision and ray casting against a [`World`], through parry2d-f64.
//!
//! Static obstacles and **blocking** objects form one parry `Compound` (with its BVH); every
//! object (blocking or not) also keeps its own box so that line-of-sight tests can target it.
//! Range-sensor rays ([`Scene::ray_distance_m`]) walk a uniform grid of the parts' boxes
//! instead of the BVH (see [`RayGrid`]), and cut the walls' convex polygons analytically
//! (half-plane clipping) instead of by parry's GJK: fewer candidates, cheaper casts, the same
//! hits, distances within 1e-11 m of the BVH cast (tested on every committed world).
//! The API speaks nalgebra (`Point2`, `Vector2`); parry 0.31 uses glam inside.

use crate::model::World;
use nalgebra::{Point2, Vector2};
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::{Ray, RayCast};
use parry2d_f64::shape::{Ball, CompositeShapeRef, Compound, SharedShape};

/// What a ray hit.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Hit {
    /// A wall or other static obstacle.
    Obstacle,
    /// The (blocking) object with this id.
    Object(u32),
}

/// The first thing a ray hits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance from the ray origin to the hit point, metres.
    pub distance_m: f64,
    /// What was hit.
    pub hit: Hit,
    /// The hit point, world frame, metres.
    pub point: Point2<f64>,
}

/// Collision geometry of a world.
pub struct Scene {
    /// Obstacles + blocking objects; `None` when the world has neither.
    compound: Option<Compound>,
    /// What each part of `compound` is.
    parts: Vec<Hit>,
    /// Every object's box: (id, pose, shape, blocking), in world order.
    objects: Vec<(u32, Pose, SharedShape, bool)>,
    /// The parts of `compound` bucketed by cell, for range rays; `None` without a compound.
    ray_grid: Option<RayGrid>,
    /// Each part of `compound` as the range rays cast on it (parallel to `parts`).
    ray_parts: Vec<RayPart>,
}

/// A part of the compound as [`Scene::ray_distance_m`] casts on it.
#[derive(Debug, Clone)]
enum RayPart {
    /// A convex polygon as its edges' half-planes `n·x ≤ c` (outward unit normal `n`), cast
    /// on analytically (Cyrus–Beck clipping) instead of by parry's GJK.
    HalfPlanes(Vec<([f64; 2], f64)>),
    /// Anything else (the objects' boxes): parry's own cast.
    Parry,
}

impl RayPart {
    fn of(shape: &SharedShape) -> RayPart {
        match shape.as_convex_polygon() {
            Some(poly) => RayPart::HalfPlanes(
                poly.points()
                    .iter()
                    .zip(poly.normals())
                    .map(|(p, n)| ([n.x, n.y], n.x * p.x + n.y * p.y))
                    .collect(),
            ),
            None => RayPart::Parry,
        }
    }
}

/// Entry distance of the ray `o + t·d` (`0 ≤ t ≤ max_m`) into the convex region `n·x ≤ c` of
/// every half-plane: 0 when `o` is inside (a solid cast), `None` when the ray misses it.
fn clip_ray(planes: &[([f64; 2], f64)], o: [f64; 2], d: [f64; 2], max_m: f64) -> Option<f64> {
    let (mut enter, mut exit) = (0.0_f64, max_m);
    for &(n, c) in planes {
        let num = c - (n[0] * o[0] + n[1] * o[1]);
        let den = n[0] * d[0] + n[1] * d[1];
        if den == 0.0 {
            if num < 0.0 {
                return None; // Parallel to this edge and outside it.
            }
        } else if den < 0.0 {
            enter = enter.max(num / den);
        } else {
            exit = exit.min(num / den);
        }
        if enter > exit {
            return None;
        }
    }
    Some(enter)
}

fn v(p: [f64; 2]) -> Vector {
    Vector::new(p[0], p[1])
}

/// Distances below this are treated as contact when checking line of sight (metres).
const LOS_EPS_M: f64 = 1e-9;

impl Scene {
    /// Build the collision geometry of `world` (which should be validated: obstacle polygons
    /// convex). Degenerate polygons are skipped rather than panicking.
    pub fn new(world: &World) -> Scene {
        let mut shapes = Vec::new();
        let mut parts = Vec::new();
        for poly in &world.obstacles {
            let pts: Vec<Vector> = poly.0.iter().map(|&p| v(p)).collect();
            if let Some(s) = SharedShape::convex_hull(&pts) {
                shapes.push((Pose::IDENTITY, s));
                parts.push(Hit::Obstacle);
            }
        }
        let mut objects = Vec::new();
        for o in &world.objects {
            let pose = Pose::new(v(o.position), o.yaw_rad);
            let shape = SharedShape::cuboid(o.size_m[0] / 2.0, o.size_m[1] / 2.0);
            if o.blocking {
                shapes.push((pose, shape.clone()));
                parts.push(Hit::Object(o.id));
            }
            objects.push((o.id, pose, shape, o.blocking));
        }
        let ray_parts = shapes.iter().map(|(_, s)| RayPart::of(s)).collect();
        let compound = (!shapes.is_empty()).then(|| Compound::new(shapes));
        let ray_grid = compound.as_ref().map(|c| RayGrid::new(c.aabbs()));
        Scene {
            compound,
            parts,
            objects,
            ray_grid,
            ray_parts,
        }
    }

    /// Whether a disc of radius `radius_m` centred at `p` overlaps an obstacle or a blocking
    /// object.
    pub fn disc_collides(&self, p: Point2<f64>, radius_m: f64) -> bool {
        self.disc_collision(p, radius_m).is_some()
    }

    /// What a disc of radius `radius_m` centred at `p` overlaps (one of the parts, if several).
    pub fn disc_collision(&self, p: Point2<f64>, radius_m: f64) -> Option<Hit> {
        let c = self.compound.as_ref()?;
        let ball = Ball::new(radius_m.max(0.0));
        parry2d_f64::query::intersection_test(
            &Pose::translation(p.x, p.y),
            &ball,
            &Pose::IDENTITY,
            c,
        )
        .ok()
        .filter(|i| i.intersecting)
        .map(|i| self.parts[i.subshape2 as usize])
    }

    /// First obstacle or blocking object hit by the ray `origin + t·unit_dir`, `0 ≤ t ≤ max_m`.
    /// A ray starting inside a shape hits it at distance 0.
    pub fn cast_ray(
        &self,
        origin: Point2<f64>,
        unit_dir: Vector2<f64>,
        max_m: f64,
    ) -> Option<RayHit> {
        let c = self.compound.as_ref()?;
        if !(max_m.is_finite() && max_m >= 0.0) {
            return None;
        }
        let ray = Ray::new(
            Vector::new(origin.x, origin.y),
            Vector::new(unit_dir.x, unit_dir.y),
        );
        let (part, toi) = CompositeShapeRef(c).cast_local_ray(&ray, max_m, true)?;
        Some(RayHit {
            distance_m: toi,
            hit: self.parts[part as usize],
            point: origin + unit_dir * toi,
        })
    }

    /// Distance (m) to the first obstacle or blocking object along the ray `origin + t·unit_dir`,
    /// `0 ≤ t < max_m` (0 when `origin` is inside one); `None` when there is none. The same
    /// value as [`Scene::cast_ray`]'s `distance_m` (each candidate part gets the same parry ray
    /// cast; bit for bit except at ties between two parts, see [`RayGrid`]), found by walking
    /// [`RayGrid`] cells from the origin instead of the BVH: cheaper for the short,
    /// mostly-blocked rays of a range scan.
    pub fn ray_distance_m(
        &self,
        origin: Point2<f64>,
        unit_dir: Vector2<f64>,
        max_m: f64,
    ) -> Option<f64> {
        let (c, g) = (self.compound.as_ref()?, self.ray_grid.as_ref()?);
        if !(max_m.is_finite() && max_m >= 0.0) {
            return None;
        }
        let ray = Ray::new(
            Vector::new(origin.x, origin.y),
            Vector::new(unit_dir.x, unit_dir.y),
        );
        g.cast(
            [origin.x, origin.y],
            [unit_dir.x, unit_dir.y],
            max_m,
            |part, best| {
                // The BVH's leaf test first: parry's own ray-box cast on the part's exact box,
                // entry strictly before the best hit (a ray grazing a box corner by 1e-15 m can
                // still "touch" the polygon within GJK's tolerance: the BVH never asks).
                let entry = c.aabbs()[part as usize].cast_local_ray(&ray, best, true)?;
                #[expect(clippy::neg_cmp_op_on_partial_ord, reason = "a NaN entry is no hit")]
                if !(entry < best) {
                    return None;
                }
                match &self.ray_parts[part as usize] {
                    // Obstacle polygons sit at the identity pose.
                    RayPart::HalfPlanes(planes) => {
                        clip_ray(planes, [origin.x, origin.y], [unit_dir.x, unit_dir.y], best)
                    }
                    RayPart::Parry => {
                        let (pose, shape) = &c.shapes()[part as usize];
                        shape.cast_ray(pose, &ray, best, true)
                    }
                }
            },
        )
    }

    /// Whether object `object_id` is in line of sight from `from`: the segment from `from` to
    /// the object's centre reaches the object's box before any wall or *other* blocking object.
    /// `false` for unknown ids.
    pub fn visible(&self, from: Point2<f64>, object_id: u32) -> bool {
        let Some((_, pose, shape, _)) = self.objects.iter().find(|o| o.0 == object_id) else {
            return false;
        };
        let to = Point2::new(pose.translation.x, pose.translation.y);
        let d = to - from;
        let len = d.norm();
        if len < LOS_EPS_M {
            return true;
        }
        let dir = d / len;
        let ray = Ray::new(Vector::new(from.x, from.y), Vector::new(dir.x, dir.y));
        // Distance at which the ray enters the target's own box (0 if `from` is inside it).
        let t_target = shape.cast_ray(pose, &ray, len, true).unwrap_or(len);
        let Some(c) = &self.compound else {
            return true;
        };
        // The nearest part hit before the target's box, if it is not the target, blocks it.
        match CompositeShapeRef(c).cast_local_ray(&ray, t_target, true) {
            None => true,
            Some((part, toi)) => {
                self.parts[part as usize] == Hit::Object(object_id) || toi >= t_target - LOS_EPS_M
            }
        }
    }

    /// Number of objects in the scene.
    pub fn num_objects(&self) -> usize {
        self.objects.len()
    }
}

/// Side of a [`RayGrid`] cell, metres (grown when the grid would exceed [`RAY_GRID_MAX_CELLS`]).
const RAY_GRID_CELL_M: f64 = 0.5;
/// Upper bound on the number of [`RayGrid`] cells.
const RAY_GRID_MAX_CELLS: f64 = 262_144.0;
/// Each part's box is grown by this before bucketing and box tests, metres: far more than the
/// rounding of a hit point or of the cell walk (~1e-12 m), so no part that a ray hits inside a
/// walked cell is missed.
const RAY_GRID_MARGIN_M: f64 = 1e-6;

/// A uniform grid over the parts of the scene's compound: each cell lists the parts whose
/// (grown) bounding box overlaps it. A ray visits the cells it crosses in order (Amanatides &
/// Woo), hands each listed part to the caller's cast (which applies the BVH's own leaf test),
/// and stops after the first cell whose exit lies beyond the nearest hit so far: every part hit
/// nearer has its hit point in a visited cell, so it was cast on. The distance is the minimum
/// over the same per-part casts the BVH would make, hence identical, except when two parts are
/// hit at the same point (a ray into a corner where walls meet): their GJK values may differ in
/// the last bits, and which one is kept depends on the order the parts are tried in (the BVH's
/// pruning by box entry is order-dependent there too). Then the two distances differ by ulps.
#[derive(Debug, Clone)]
struct RayGrid {
    /// Lower-left corner of cell (0, 0), world frame, metres.
    min: [f64; 2],
    cell_m: f64,
    nx: usize,
    ny: usize,
    /// Cell `k`'s parts are `parts[start[k]..start[k + 1]]` (row-major `k = j·nx + i`).
    start: Vec<u32>,
    parts: Vec<u32>,
}

impl RayGrid {
    fn new(aabbs: &[parry2d_f64::bounding_volume::Aabb]) -> RayGrid {
        let m = RAY_GRID_MARGIN_M;
        let boxes: Vec<[f64; 4]> = aabbs
            .iter()
            .map(|b| [b.mins.x - m, b.mins.y - m, b.maxs.x + m, b.maxs.y + m])
            .collect();
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for b in &boxes {
            lo = [lo[0].min(b[0]), lo[1].min(b[1])];
            hi = [hi[0].max(b[2]), hi[1].max(b[3])];
        }
        if !(lo[0].is_finite() && lo[1].is_finite() && hi[0].is_finite() && hi[1].is_finite()) {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let cell_m = RAY_GRID_CELL_M.max((w * h / RAY_GRID_MAX_CELLS).sqrt());
        let nx = ((w / cell_m).ceil() as usize).max(1);
        let ny = ((h / cell_m).ceil() as usize).max(1);
        let cell_range = |a: f64, b: f64, lo: f64, n: usize| {
            let i0 = (((a - lo) / cell_m).floor().max(0.0) as usize).min(n - 1);
            let i1 = (((b - lo) / cell_m).floor().max(0.0) as usize).min(n - 1);
            i0..=i1
        };
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (p, b) in boxes.iter().enumerate() {
            for j in cell_range(b[1], b[3], lo[1], ny) {
                for i in cell_range(b[0], b[2], lo[0], nx) {
                    lists[j * nx + i].push(p as u32);
                }
            }
        }
        let mut start = Vec::with_capacity(nx * ny + 1);
        let mut parts = Vec::new();
        for l in &lists {
            start.push(parts.len() as u32);
            parts.extend_from_slice(l);
        }
        start.push(parts.len() as u32);
        RayGrid {
            min: lo,
            cell_m,
            nx,
            ny,
            start,
            parts,
        }
    }

    /// The smallest `cast(part, best)` (a part's hit distance below `best`, metres) over the
    /// parts the ray `o + t·d`, `0 ≤ t < max_m`, can reach, when below `max_m`.
    fn cast(
        &self,
        o: [f64; 2],
        d: [f64; 2],
        max_m: f64,
        cast: impl Fn(u32, f64) -> Option<f64>,
    ) -> Option<f64> {
        let grid_box = [
            self.min[0],
            self.min[1],
            self.min[0] + self.nx as f64 * self.cell_m,
            self.min[1] + self.ny as f64 * self.cell_m,
        ];
        let t0 = slab_entry(&grid_box, o, d, max_m)?;
        // The cell holding the entry point (clamped: the entry lies on the grid's border).
        let cell_of = |x: f64, lo: f64, n: usize| {
            (((x - lo) / self.cell_m).floor().max(0.0) as usize).min(n - 1)
        };
        let (mut i, mut j) = (
            cell_of(o[0] + t0 * d[0], self.min[0], self.nx),
            cell_of(o[1] + t0 * d[1], self.min[1], self.ny),
        );
        // Ray parameter at the next vertical / horizontal cell boundary, and per cell.
        let axis = |c: usize, o: f64, d: f64, lo: f64| {
            if d > 0.0 {
                ((lo + (c + 1) as f64 * self.cell_m - o) / d, self.cell_m / d)
            } else if d < 0.0 {
                ((lo + c as f64 * self.cell_m - o) / d, -self.cell_m / d)
            } else {
                (f64::INFINITY, f64::INFINITY)
            }
        };
        let (mut t_i, dt_i) = axis(i, o[0], d[0], self.min[0]);
        let (mut t_j, dt_j) = axis(j, o[1], d[1], self.min[1]);
        let mut best = max_m;
        let mut found = false;
        // Parts already cast on (the first 256; later ones may be cast on twice, harmlessly).
        let mut seen = [0u64; 4];
        loop {
            let k = j * self.nx + i;
            for &p in &self.parts[self.start[k] as usize..self.start[k + 1] as usize] {
                if let Some(word) = seen.get_mut(p as usize / 64) {
                    let bit = 1u64 << (p % 64);
                    if *word & bit != 0 {
                        continue;
                    }
                    *word |= bit;
                }
                if let Some(t) = cast(p, best).filter(|&t| t < best) {
                    best = t;
                    found = true;
                }
            }
            let t_exit = t_i.min(t_j);
            if best <= t_exit {
                break;
            }
            if t_i < t_j {
                if (d[0] > 0.0 && i + 1 >= self.nx) || (d[0] < 0.0 && i == 0) {
                    break;
                }
                i = if d[0] > 0.0 { i + 1 } else { i - 1 };
                t_i += dt_i;
            } else {
                if (d[1] > 0.0 && j + 1 >= self.ny) || (d[1] < 0.0 && j == 0) {
                    break;
                }
                j = if d[1] > 0.0 { j + 1 } else { j - 1 };
                t_j += dt_j;
            }
        }
        found.then_some(best)
    }
}

/// Entry parameter of the ray `o + t·d`, `0 ≤ t ≤ max_m`, into the box `[min_x, min_y, max_x,
/// max_y]` (slab method; 0 when `o` is inside), `None` when it misses.
#[inline]
fn slab_entry(b: &[f64; 4], o: [f64; 2], d: [f64; 2], max_m: f64) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, max_m);
    for k in 0..2 {
        let (lo, hi) = (b[k], b[k + 2]);
        if d[k] == 0.0 {
            if o[k] < lo || o[k] > hi {
                return None;
            }
        } else {
            let inv = 1.0 / d[k];
            let (a, c) = ((lo - o[k]) * inv, (hi - o[k]) * inv);
            t0 = t0.max(a.min(c));
            t1 = t1.min(a.max(c));
            if t0 > t1 {
                return None;
            }
        }
    }
    Some(t0)
}
