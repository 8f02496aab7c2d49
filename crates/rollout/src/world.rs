//! What the runner needs from a world: collision geometry and landmarks for the simulator, and
//! the geodesic distance to a goal for the metrics. A world is loaded once and shared by every
//! episode in it across threads (`Arc<dyn EnvWorld>`).
//!
//! [`FileWorld`] is a world file of `worlds/` (the `nlslam-world/1` format) with its parry2d
//! scene and inflated navigable grid; [`FileWorlds`] loads them by name from a folder (and
//! resolves `room:WxH` names to [`RoomWorld`]s).
//! [`RoomWorld`] is a tiny hand-built world (an empty rectangular room with box objects, whose
//! geodesic distance is the Euclidean one) for tests, fixtures and benchmarks.

use crate::metrics::Point;
use nalgebra::Point2;
use nlslam_nav::PlanningGrid;
use nlslam_sim::{Aabb, BoxScene, Geometry};
use nlslam_world::{
    GeodesicField, GridConfig, NavigableGrid, Scene, Vocabulary, World, WorldObject,
};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// A world could not be loaded, or a goal in it has no geodesic field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("world `{world}`: {message}")]
pub struct WorldError {
    /// The world's name or file.
    pub world: String,
    /// What went wrong.
    pub message: String,
}

/// The geodesic distance to one goal, metres, as a function of position (world frame).
pub type GeodesicFn<'a> = Box<dyn Fn(Point) -> f64 + Send + Sync + 'a>;

/// A world as the runner sees it.
pub trait EnvWorld: Send + Sync {
    /// The world's name (the episode's `world` field).
    fn name(&self) -> &str;
    /// Collision and line-of-sight geometry for the simulator (`Sync`, as the world is, so that
    /// an [`crate::EpisodeRunner`] can be stepped from another thread).
    fn geometry(&self) -> &(dyn Geometry + Sync);
    /// The world's objects: what the detector can see (its landmarks; ground truth, not the
    /// agent's SLAM landmarks).
    fn landmarks(&self) -> &[WorldObject];
    /// The object vocabulary (look-alikes, false-positive categories).
    fn vocabulary(&self) -> &Vocabulary;
    /// The geodesic distance to `goal` (metres, world frame), finite at every point the robot
    /// can reach. Errors when the goal is not reachable.
    fn geodesic_to(&self, goal: Point) -> Result<GeodesicFn<'_>, WorldError>;
    /// The navigable grid (occupancy inflated by the robot radius): the true map, for the
    /// known-map ablation and the oracles.
    fn nav_grid(&self) -> &Arc<PlanningGrid>;
    /// [`EnvWorld::nav_grid`]'s frame (origin, resolution, size) with every cell blocked: what
    /// a robot's map buffer is laid on, with no occupancy in it.
    fn map_frame(&self) -> &Arc<PlanningGrid>;
}

/// `grid`'s frame with every cell blocked.
fn frame_of(grid: &PlanningGrid) -> Arc<PlanningGrid> {
    let (w, h) = grid.dims();
    Arc::new(
        PlanningGrid::new(
            grid.origin_m(),
            grid.resolution_m(),
            w,
            h,
            vec![false; w * h],
        )
        .expect("the shape of a valid grid"),
    )
}

/// Where worlds come from, by name.
pub trait WorldSource: Sync {
    /// Load (and build the grids of) the world `name`.
    fn load(&self, name: &str) -> Result<Arc<dyn EnvWorld>, WorldError>;
}

/// An empty rectangular room `[0, w] × [0, h]` with box objects: geodesic = Euclidean.
pub struct RoomWorld {
    name: String,
    size_m: [f64; 2],
    scene: BoxScene,
    objects: Vec<WorldObject>,
    grid_config: GridConfig,
    nav: Arc<PlanningGrid>,
    frame: Arc<PlanningGrid>,
}

impl RoomWorld {
    /// A room named `name`, `width_m × height_m`, walls 0.1 m thick outside it, with the
    /// default grid (0.05 m cells, 0.18 m robot radius).
    pub fn new(name: &str, width_m: f64, height_m: f64) -> Self {
        Self::with_grid(name, width_m, height_m, &GridConfig::default())
    }

    /// As [`RoomWorld::new`] with the navigable grid built by `grid`.
    pub fn with_grid(name: &str, width_m: f64, height_m: f64, grid: &GridConfig) -> Self {
        let mut w = RoomWorld {
            name: name.to_string(),
            size_m: [width_m, height_m],
            scene: BoxScene::room(width_m, height_m, 0.1),
            objects: Vec::new(),
            grid_config: grid.clone(),
            nav: Arc::new(PlanningGrid::new([0.0, 0.0], 1.0, 1, 1, vec![false]).expect("1×1 grid")),
            frame: Arc::new(
                PlanningGrid::new([0.0, 0.0], 1.0, 1, 1, vec![false]).expect("1×1 grid"),
            ),
        };
        w.rebuild_grid();
        w
    }

    fn rebuild_grid(&mut self) {
        // A room of positive size with a positive resolution always rasterises.
        if let Ok(g) = PlanningGrid::from_geometry(
            &self.scene,
            [0.0, 0.0],
            self.size_m,
            self.grid_config.resolution_m,
            self.grid_config.robot_radius_m,
        ) {
            self.frame = frame_of(&g);
            self.nav = Arc::new(g);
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
        self.objects.push(WorldObject {
            attributes: attributes.iter().map(|s| s.to_string()).collect(),
            size_m,
            ..WorldObject::point(id, category, centre)
        });
        self.rebuild_grid();
        self
    }
}

impl EnvWorld for RoomWorld {
    fn name(&self) -> &str {
        &self.name
    }
    fn geometry(&self) -> &(dyn Geometry + Sync) {
        &self.scene
    }
    fn landmarks(&self) -> &[WorldObject] {
        &self.objects
    }
    fn vocabulary(&self) -> &Vocabulary {
        Vocabulary::builtin()
    }
    fn geodesic_to(&self, goal: Point) -> Result<GeodesicFn<'_>, WorldError> {
        Ok(Box::new(move |p: Point| {
            (p[0] - goal[0]).hypot(p[1] - goal[1])
        }))
    }
    fn nav_grid(&self) -> &Arc<PlanningGrid> {
        &self.nav
    }
    fn map_frame(&self) -> &Arc<PlanningGrid> {
        &self.frame
    }
}

/// A [`WorldSource`] over a fixed list of in-memory worlds.
pub struct StaticWorlds(pub Vec<Arc<dyn EnvWorld>>);

impl WorldSource for StaticWorlds {
    fn load(&self, name: &str) -> Result<Arc<dyn EnvWorld>, WorldError> {
        self.0
            .iter()
            .find(|w| w.name() == name)
            .cloned()
            .ok_or_else(|| WorldError {
                world: name.to_string(),
                message: "no such world".into(),
            })
    }
}

/// A world file with its collision scene and navigable grid, built once.
pub struct FileWorld {
    name: String,
    world: World,
    scene: Scene,
    grid: NavigableGrid,
    nav: Arc<PlanningGrid>,
    frame: Arc<PlanningGrid>,
    /// The last few goals' geodesic fields (source point bits → field), newest last: the
    /// runs of one episode by several methods share the field to its goal.
    fields: Mutex<VecDeque<([u64; 2], Arc<GeodesicField>)>>,
}

/// How many goals' geodesic fields a [`FileWorld`] keeps (a few per worker thread).
const GEODESIC_MEMO: usize = 8;

impl FileWorld {
    /// Load `path` (named `name` in episodes) and build its grid with `grid`.
    pub fn load(name: &str, path: &Path, grid: &GridConfig) -> Result<FileWorld, WorldError> {
        let err = |message: String| WorldError {
            world: path.display().to_string(),
            message,
        };
        let world = World::load(path).map_err(|e| err(e.to_string()))?;
        let nav = NavigableGrid::from_world(&world, grid).map_err(|e| err(e.to_string()))?;
        let scene = Scene::new(&world);
        let nav_grid = PlanningGrid::from_navigable(&nav).map_err(|e| err(e.to_string()))?;
        Ok(FileWorld {
            name: name.to_string(),
            world,
            scene,
            grid: nav,
            frame: frame_of(&nav_grid),
            nav: Arc::new(nav_grid),
            fields: Mutex::new(VecDeque::new()),
        })
    }

    /// The world model.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The navigable grid (occupancy inflated by the robot radius).
    pub fn grid(&self) -> &NavigableGrid {
        &self.grid
    }
}

impl FileWorld {
    /// The geodesic field to `source`, from the memo when a recent episode asked for it (the
    /// field is a pure function of grid and source, so sharing it changes no result).
    fn field_to(&self, source: Point2<f64>) -> Result<Arc<GeodesicField>, String> {
        let key = [source.x.to_bits(), source.y.to_bits()];
        let memo = |f: &mut VecDeque<([u64; 2], Arc<GeodesicField>)>| {
            f.iter()
                .find(|(k, _)| *k == key)
                .map(|(_, v)| Arc::clone(v))
        };
        if let Some(f) = memo(&mut self.fields.lock().unwrap_or_else(|p| p.into_inner())) {
            return Ok(f);
        }
        // Computed outside the lock: another thread may compute the same field meanwhile;
        // both are equal, one is kept.
        let field = Arc::new(GeodesicField::new(&self.grid, source).map_err(|e| e.to_string())?);
        let mut fields = self.fields.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(f) = memo(&mut fields) {
            return Ok(f);
        }
        if fields.len() == GEODESIC_MEMO {
            fields.pop_front();
        }
        fields.push_back((key, Arc::clone(&field)));
        Ok(field)
    }
}

impl EnvWorld for FileWorld {
    fn name(&self) -> &str {
        &self.name
    }
    fn geometry(&self) -> &(dyn Geometry + Sync) {
        &self.scene
    }
    fn landmarks(&self) -> &[WorldObject] {
        &self.world.objects
    }
    fn vocabulary(&self) -> &Vocabulary {
        Vocabulary::builtin()
    }
    /// The grid's geodesic field to the goal (snapped to the nearest navigable point when it
    /// is not navigable). A query
    /// point in a non-navigable cell (the robot disc grazing an inflated obstacle) is measured
    /// from the nearest navigable point plus the straight distance to it.
    fn geodesic_to(&self, goal: [f64; 2]) -> Result<GeodesicFn<'_>, WorldError> {
        let err = |message: String| WorldError {
            world: self.name.clone(),
            message,
        };
        let g = Point2::new(goal[0], goal[1]);
        let source = if self.grid.is_navigable(g) {
            g
        } else {
            self.grid
                .nearest_navigable(g)
                .ok_or_else(|| err(format!("goal {goal:?}: no navigable cell nearby")))?
        };
        let field = self.field_to(source).map_err(|e| err(e.to_string()))?;
        Ok(Box::new(move |p: [f64; 2]| {
            let q = Point2::new(p[0], p[1]);
            field
                .distance_m(q)
                .or_else(|| {
                    let n = self.grid.nearest_navigable(q)?;
                    field.distance_m(n).map(|d| d + (q - n).norm())
                })
                .unwrap_or(f64::INFINITY)
        }))
    }
    fn nav_grid(&self) -> &Arc<PlanningGrid> {
        &self.nav
    }
    fn map_frame(&self) -> &Arc<PlanningGrid> {
        &self.frame
    }
}

/// Loads worlds by episode name: `room:WxH` → [`RoomWorld`], anything else → the file of that
/// name in `dir` ([`FileWorld`]).
pub struct FileWorlds {
    /// The worlds folder (`worlds/`).
    pub dir: PathBuf,
    /// Grid parameters for the geodesic fields.
    pub grid: GridConfig,
}

impl WorldSource for FileWorlds {
    fn load(&self, name: &str) -> Result<Arc<dyn EnvWorld>, WorldError> {
        if name.starts_with("room:") {
            return RoomWorlds {
                grid: self.grid.clone(),
            }
            .load(name);
        }
        let path = self.dir.join(name);
        Ok(Arc::new(FileWorld::load(name, &path, &self.grid)?))
    }
}

/// Margin kept between the room walls and the points of the `room:WxH` fixture episodes,
/// metres; a room name is valid only when both sides exceed twice it.
pub(crate) const MARGIN_M: f64 = 1.0;

/// Parse `room:WxH` into `(W, H)` metres.
pub fn parse_room(name: &str) -> Option<(f64, f64)> {
    let dims = name.strip_prefix("room:")?;
    let (w, h) = dims.split_once('x')?;
    let (w, h): (f64, f64) = (w.parse().ok()?, h.parse().ok()?);
    (w.is_finite() && h.is_finite() && w > 2.0 * MARGIN_M && h > 2.0 * MARGIN_M).then_some((w, h))
}

/// Resolves `room:WxH` world names to empty [`RoomWorld`]s.
#[derive(Debug, Clone, Default)]
pub struct RoomWorlds {
    /// Grid of the rooms' navigable grids.
    pub grid: GridConfig,
}

impl WorldSource for RoomWorlds {
    fn load(&self, name: &str) -> Result<Arc<dyn EnvWorld>, WorldError> {
        let (w, h) = parse_room(name).ok_or_else(|| WorldError {
            world: name.to_string(),
            message: "not a room:WxH world".into(),
        })?;
        Ok(Arc::new(RoomWorld::with_grid(name, w, h, &self.grid)))
    }
}
