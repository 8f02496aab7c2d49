//! The simulator on real worlds: [`Geometry`] for the world crate's parry2d [`Scene`],
//! the detector's landmarks as the [`World`]'s objects, and a deterministic default start pose.

use crate::config::SimConfig;
use crate::error::SimError;
use crate::geometry::Geometry;
use crate::simulator::Simulator;
use nalgebra::{Isometry2, Point2, Vector2};
use nlslam_world::{Scene, Vocabulary, World};

impl Geometry for Scene {
    fn disc_collides(&self, centre: [f64; 2], radius_m: f64) -> bool {
        Scene::disc_collides(self, Point2::new(centre[0], centre[1]), radius_m)
    }

    fn line_of_sight(&self, from: [f64; 2], object_id: u32, _target: [f64; 2]) -> bool {
        self.visible(Point2::new(from[0], from[1]), object_id)
    }

    fn ray_distance(&self, origin: [f64; 2], unit_dir: [f64; 2], max_m: f64) -> Option<f64> {
        // `cast_ray(..).map(|h| h.distance_m)` (bit for bit but at ties), via the ray grid.
        self.ray_distance_m(
            Point2::new(origin[0], origin[1]),
            Vector2::new(unit_dir[0], unit_dir[1]),
            max_m,
        )
    }
}

impl<'g> Simulator<'g, Scene> {
    /// A simulation of `world` (collision geometry `scene`, built from the same world) with the
    /// built-in vocabulary, starting at `start` (`T_world_robot`). See
    /// [`Simulator::from_parts`] for the errors.
    pub fn new(
        world: &World,
        scene: &'g Scene,
        start: Isometry2<f64>,
        config: &SimConfig,
        run_seed: u64,
        episode_id: &str,
    ) -> Result<Self, SimError> {
        Simulator::from_parts(
            scene,
            world.objects.clone(),
            Vocabulary::builtin(),
            start,
            config,
            run_seed,
            episode_id,
        )
    }
}

/// Spacing of the fallback grid search of [`default_start`], in robot radii.
const GRID_STEP_RADII: f64 = 1.0;

/// A deterministic collision-free start pose, heading 0 (facing world +x):
///
/// 1. the centroid of the first room (in file order) that contains its own centroid and where
///    the robot disc is free;
/// 2. otherwise the centre of the first doorway where the disc is free;
/// 3. otherwise the free point nearest to the centre of the world's bounds on a grid of
///    spacing one robot radius (inside some room if the world has rooms), ties broken by grid
///    order.
///
/// Errors with [`SimError::NoFreeStart`] when no such point exists.
pub fn default_start<G: Geometry + ?Sized>(
    world: &World,
    geometry: &G,
    radius_m: f64,
) -> Result<Isometry2<f64>, SimError> {
    let free = |p: Point2<f64>| !geometry.disc_collides([p.x, p.y], radius_m);
    let pose = |p: Point2<f64>| Isometry2::new(Vector2::new(p.x, p.y), 0.0);
    for room in &world.rooms {
        let c = room.polygon.centroid();
        if room.polygon.contains(c) && free(c) {
            return Ok(pose(c));
        }
    }
    for d in &world.doorways {
        if free(d.center()) {
            return Ok(pose(d.center()));
        }
    }
    let no_start = SimError::NoFreeStart { radius_m };
    let (lo, hi) = world.bounds().ok_or(no_start.clone())?;
    let step = radius_m * GRID_STEP_RADII;
    let nx = ((hi.x - lo.x) / step).floor() as usize + 1;
    let ny = ((hi.y - lo.y) / step).floor() as usize + 1;
    let centre = Point2::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0);
    let mut best: Option<(f64, Point2<f64>)> = None;
    for j in 0..ny {
        for i in 0..nx {
            let p = Point2::new(lo.x + i as f64 * step, lo.y + j as f64 * step);
            let inside = world.rooms.is_empty() || world.room_at(p).is_some();
            if !inside || !free(p) {
                continue;
            }
            let d = (p - centre).norm_squared();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, p));
            }
        }
    }
    best.map(|(_, p)| pose(p)).ok_or(no_start)
}
