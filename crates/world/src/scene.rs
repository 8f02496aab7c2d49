//! Collision and ray casting against a [`World`], through parry2d-f64.
//!
//! Static obstacles and **blocking** objects form one parry `Compound` (with its BVH); every
//! object (blocking or not) also keeps its own box so that line-of-sight tests can target it.
//! The API speaks nalgebra (`Point2`, `Vector2`); parry 0.31 uses glam inside.

use crate::model::World;
use nalgebra::{Point2, Vector2};
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::Ray;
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
            let shape = SharedShape::cuboid(o.size[0] / 2.0, o.size[1] / 2.0);
            if o.blocking {
                shapes.push((pose, shape.clone()));
                parts.push(Hit::Object(o.id));
            }
            objects.push((o.id, pose, shape, o.blocking));
        }
        let compound = (!shapes.is_empty()).then(|| Compound::new(shapes));
        Scene {
            compound,
            parts,
            objects,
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
