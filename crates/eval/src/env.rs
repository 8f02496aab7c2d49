//! What the runner needs from a world: collision geometry and landmarks for the simulator, and
//! the geodesic distance to a goal for the metrics. A world is loaded once and shared by every
//! episode in it across threads (`Arc<dyn EnvWorld>`).
//!
//! [`RoomWorld`] is a tiny hand-built world (an empty rectangular room with box objects, whose
//! geodesic distance is the Euclidean one) for tests, fixtures and benchmarks.

use crate::error::EvalError;
use crate::metrics::Point;
use nlslam_sim::{Aabb, BoxScene, Geometry, Landmark};
use nlslam_world::Vocabulary;
use std::sync::Arc;

/// The geodesic distance to one goal, metres, as a function of position (world frame).
pub type GeodesicFn<'a> = Box<dyn Fn(Point) -> f64 + Send + Sync + 'a>;

/// A world as the runner sees it.
pub trait EnvWorld: Send + Sync {
    /// The world's name (the episode's `world` field).
    fn name(&self) -> &str;
    /// Collision and line-of-sight geometry for the simulator.
    fn geometry(&self) -> &dyn Geometry;
    /// The objects the detector can see.
    fn landmarks(&self) -> &[Landmark];
    /// The object vocabulary (look-alikes, false-positive categories).
    fn vocabulary(&self) -> &Vocabulary;
    /// The geodesic distance to `goal` (metres, world frame), finite at every point the robot
    /// can reach. Errors when the goal is not reachable.
    fn geodesic_to(&self, goal: Point) -> Result<GeodesicFn<'_>, EvalError>;
}

/// Where worlds come from, by name.
pub trait WorldSource: Sync {
    /// Load (and build the grids of) the world `name`.
    fn load(&self, name: &str) -> Result<Arc<dyn EnvWorld>, EvalError>;
}

/// An empty rectangular room `[0, w] × [0, h]` with box objects: geodesic = Euclidean.
pub struct RoomWorld {
    name: String,
    scene: BoxScene,
    landmarks: Vec<Landmark>,
}

impl RoomWorld {
    /// A room named `name`, `width_m × height_m`, walls 0.1 m thick outside it.
    pub fn new(name: &str, width_m: f64, height_m: f64) -> Self {
        RoomWorld {
            name: name.to_string(),
            scene: BoxScene::room(width_m, height_m, 0.1),
            landmarks: Vec::new(),
        }
    }

    /// Add a non-blocking object (a detectable landmark with a footprint `size_m`).
    pub fn with_object(
        mut self,
        id: u32,
        category: &str,
        attributes: &[&str],
        centre: Point,
        size_m: [f64; 2],
    ) -> Self {
        self.scene
            .objects
            .push((id, Aabb::centred(centre, size_m), false));
        self.landmarks.push(Landmark {
            id,
            category: category.to_string(),
            attributes: attributes.iter().map(|s| s.to_string()).collect(),
            position: centre,
        });
        self
    }
}

impl EnvWorld for RoomWorld {
    fn name(&self) -> &str {
        &self.name
    }
    fn geometry(&self) -> &dyn Geometry {
        &self.scene
    }
    fn landmarks(&self) -> &[Landmark] {
        &self.landmarks
    }
    fn vocabulary(&self) -> &Vocabulary {
        Vocabulary::builtin()
    }
    fn geodesic_to(&self, goal: Point) -> Result<GeodesicFn<'_>, EvalError> {
        Ok(Box::new(move |p: Point| {
            (p[0] - goal[0]).hypot(p[1] - goal[1])
        }))
    }
}

/// A [`WorldSource`] over a fixed list of in-memory worlds.
pub struct StaticWorlds(pub Vec<Arc<dyn EnvWorld>>);

impl WorldSource for StaticWorlds {
    fn load(&self, name: &str) -> Result<Arc<dyn EnvWorld>, EvalError> {
        self.0
            .iter()
            .find(|w| w.name() == name)
            .cloned()
            .ok_or_else(|| EvalError::World {
                world: name.to_string(),
                message: "no such world".into(),
            })
    }
}
