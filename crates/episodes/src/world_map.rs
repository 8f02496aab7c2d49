//! [`NavWorld`] for the world crate's worlds: a [`World`] with its [`Scene`] (line of sight) and
//! inflated [`NavigableGrid`] (navigability, geodesic fields).

use crate::nav::{DistanceToSource, NavWorld};
use crate::route::Point;
use nalgebra::Point2;
use nlslam_world::WorldObject;
use nlslam_world::{GeodesicField, GridConfig, NavigableGrid, Scene, World};
use std::path::{Path, PathBuf};

/// A problem loading worlds for episode generation or validation.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// A folder could not be listed.
    #[error("{path}: {source}")]
    Io {
        /// The folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A world file is invalid.
    #[error("{path}: {message}")]
    World {
        /// The file.
        path: PathBuf,
        /// What the world crate said.
        message: String,
    },
    /// A folder holds no world files.
    #[error("{path}: no *.json world files")]
    Empty {
        /// The folder.
        path: PathBuf,
    },
}

/// A world ready for route queries.
pub struct WorldMap {
    name: String,
    world: World,
    scene: Scene,
    grid: NavigableGrid,
    bounds: (Point, Point),
    /// Radius of the robot disc of [`NavWorld::disc_free`] (the grid's), metres.
    robot_radius_m: f64,
}

impl WorldMap {
    /// Wrap `world`, naming it `name` in episodes (its file name under `worlds/`), with the
    /// navigable grid built by `grid` (robot radius, resolution).
    pub fn new(name: &str, world: World, grid: &GridConfig) -> Result<WorldMap, MapError> {
        let err = |message: String| MapError::World {
            path: PathBuf::from(name),
            message,
        };
        let nav = NavigableGrid::from_world(&world, grid).map_err(|e| err(e.to_string()))?;
        let scene = Scene::new(&world);
        let (lo, hi) = world
            .bounds()
            .ok_or_else(|| err("world has no extent".into()))?;
        Ok(WorldMap {
            name: name.to_string(),
            world,
            scene,
            grid: nav,
            bounds: ([lo.x, lo.y], [hi.x, hi.y]),
            robot_radius_m: grid.robot_radius_m,
        })
    }

    /// Load a world file; its episode name is the file name.
    pub fn load(path: &Path, grid: &GridConfig) -> Result<WorldMap, MapError> {
        let world = World::load(path).map_err(|e| MapError::World {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        WorldMap::new(&name, world, grid).map_err(|e| match e {
            MapError::World { message, .. } => MapError::World {
                path: path.to_path_buf(),
                message,
            },
            e => e,
        })
    }

    /// Load every `*.json` world of a folder, sorted by file name.
    pub fn load_dir(dir: &Path, grid: &GridConfig) -> Result<Vec<WorldMap>, MapError> {
        WorldMap::load_dir_named(dir, "", grid)
    }

    /// Load every `*.json` world of `worlds/<split>/` (sorted by file name), naming each
    /// `"<split>/<file name>"` in episodes, so that episodes resolve against the `worlds/` root
    /// as every reader of episode files does. `split = ""` is [`WorldMap::load_dir`] of `worlds`.
    pub fn load_split(
        worlds: &Path,
        split: &str,
        grid: &GridConfig,
    ) -> Result<Vec<WorldMap>, MapError> {
        if split.is_empty() {
            return WorldMap::load_dir(worlds, grid);
        }
        WorldMap::load_dir_named(&worlds.join(split), &format!("{split}/"), grid)
    }

    fn load_dir_named(
        dir: &Path,
        prefix: &str,
        grid: &GridConfig,
    ) -> Result<Vec<WorldMap>, MapError> {
        let io = |source| MapError::Io {
            path: dir.to_path_buf(),
            source,
        };
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(io)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(MapError::Empty {
                path: dir.to_path_buf(),
            });
        }
        files
            .iter()
            .map(|f| {
                let mut m = WorldMap::load(f, grid)?;
                m.name = format!("{prefix}{}", m.name);
                Ok(m)
            })
            .collect()
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The navigable grid.
    pub fn grid(&self) -> &NavigableGrid {
        &self.grid
    }
}

struct Field(GeodesicField);

impl DistanceToSource for Field {
    fn distance_m(&self, p: Point) -> Option<f64> {
        self.0.distance_m(Point2::new(p[0], p[1]))
    }

    fn path_to_source(&self, p: Point) -> Option<Vec<Point>> {
        self.0
            .path_from(Point2::new(p[0], p[1]))
            .map(|v| v.into_iter().map(|q| [q.x, q.y]).collect())
    }
}

impl NavWorld for WorldMap {
    fn name(&self) -> &str {
        &self.name
    }

    fn bounds(&self) -> (Point, Point) {
        self.bounds
    }

    fn resolution_m(&self) -> f64 {
        self.grid.geometry.resolution_m
    }

    fn objects(&self) -> &[WorldObject] {
        &self.world.objects
    }

    fn is_navigable(&self, p: Point) -> bool {
        self.grid.is_navigable(Point2::new(p[0], p[1]))
    }

    fn disc_free(&self, p: Point) -> bool {
        !self
            .scene
            .disc_collides(Point2::new(p[0], p[1]), self.robot_radius_m)
    }

    fn visible(&self, from: Point, object_id: u32) -> bool {
        self.scene.visible(Point2::new(from[0], from[1]), object_id)
    }

    fn distance_field(&self, source: Point) -> Option<Box<dyn DistanceToSource + '_>> {
        GeodesicField::new(&self.grid, Point2::new(source[0], source[1]))
            .ok()
            .map(|f| Box::new(Field(f)) as Box<dyn DistanceToSource>)
    }
}
