//! Import of ROS `map_server` maps (YAML + PGM/PNG) as worlds.
//!
//! Semantics follow nav2's `map_io` (and ROS 1 `map_server`):
//! * `occ = (255 − v)/255`, or `v/255` with `negate`; RGB pixels are the mean of R, G, B; with
//!   alpha, trinary mode averages `255 − alpha` in as a fourth channel and scale mode makes any
//!   non-opaque pixel unknown.
//! * `trinary` (the default when `mode` is absent) and `scale`: `occ > occupied_thresh` ⇒
//!   occupied, `occ < free_thresh` ⇒ free, otherwise unknown (scale's intermediate costs count
//!   as occupied here: the robot treats them as lethal). `raw`: `v` itself, 0 free, 1–100 occupied
//!   from 50 up, anything else unknown. Thresholds compared in f64, never rounded.
//! * Image row 0 is the top (max y): grid cell `(x, y)` = pixel `(col x, row H−1−y)`.
//! * `origin [x, y, yaw]` is the pose of the lower-left pixel's corner; yaw is applied.
//!
//! **Geometry.** Unknown cells are obstacles. Occupied + unknown cells are merged into
//! axis-aligned rectangles (row runs merged downwards when they have the same extent), stored as
//! ordinary convex obstacle polygons: one representation for every world, so `Scene`,
//! `OccupancyGrid` and the renderer need no raster special case, and a re-rasterised import at
//! the map's resolution reproduces the map cell for cell. Maps finer than
//! [`ImportConfig::target_resolution_m`] (HouseExpo's 0.01 m) are first downsampled by an integer
//! factor (a block is occupied if any pixel is, else free if free pixels are at least as many as
//! unknown ones), so imports stay small and fast.
//!
//! **Rooms and objects.** Rooms come from door-gap segmentation of the free cells and are
//! labelled by area, shape and adjacency ([`crate::rooms`]; at most `max_rooms`, the largest);
//! touching rooms share a doorway, with a door object when the gap is door-sized. (The older
//! method, `rooms = tiles`, tiles the map into `area_tile_m` squares of random kinds.)
//! [`place_furniture`] fills the rooms by kind, seeded by `(seed, "ros-import/<name>", WorldGen)`.
//! The world records its source map by file name ([`source_relative_to`] for a path relative to
//! the world file), never by an absolute path.

use crate::generate::{FurnitureConfig, place_furniture, round_geometry_mm};
use crate::grid::{GridGeometry, NavigableGrid};
use crate::model::{Generator, GeneratorKind, Polygon, Room, World};
use crate::rooms::SegmentConfig;
use crate::vocabulary::Vocabulary;
use nalgebra::Point2;
use nlslam_seed::{Purpose, Stream};
use rand::RngExt;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version tag of the importer, written into `generator.version`.
pub const IMPORTER_VERSION: &str = "nlslam-ros-import/1";

/// How pixel values become cell states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapMode {
    /// Free / occupied / unknown by the two thresholds.
    Trinary,
    /// Like trinary, intermediate values are costs (treated as occupied).
    Scale,
    /// Pixel values are occupancy values 0–100 directly.
    Raw,
}

/// State of one map cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellState {
    /// Known free.
    Free,
    /// Known occupied.
    Occupied,
    /// Unknown (treated as an obstacle).
    Unknown,
}

/// The parsed YAML of a `map_server` map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapYaml {
    /// Image path, resolved against the YAML's folder.
    pub image: PathBuf,
    /// Metres per pixel.
    pub resolution: f64,
    /// Pose `[x, y, yaw]` of the lower-left pixel (metres, radians).
    pub origin: [f64; 3],
    /// Whether black means free.
    pub negate: bool,
    /// Occupancy above this is occupied.
    pub occupied_thresh: f64,
    /// Occupancy below this is free.
    pub free_thresh: f64,
    /// Interpretation of pixel values.
    pub mode: MapMode,
}

/// A loaded map: cells in the map frame (row 0 at the bottom).
#[derive(Debug, Clone)]
pub struct RosMap {
    /// The YAML it came from.
    pub yaml: MapYaml,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Metres per cell (after downsampling).
    pub resolution_m: f64,
    /// Cell states, row-major from the bottom row.
    pub cells: Vec<CellState>,
}

/// How the importer makes rooms of a raster that has none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomMethod {
    /// Door-gap segmentation by the distance transform, labelled by area, shape and adjacency
    /// ([`crate::rooms`]).
    Segment,
    /// Square tiles of `area_tile_m` with seeded random kinds.
    Tiles,
}

/// Import parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImportConfig {
    /// Maps finer than this are downsampled by an integer factor to about this, metres.
    /// Default 0.05.
    pub target_resolution_m: f64,
    /// How rooms are made: door-gap `segment`ation (default) or square `tiles`.
    pub rooms: RoomMethod,
    /// Segmentation and labelling parameters ([`crate::rooms`]).
    pub segment: SegmentConfig,
    /// Side of the square tiles that become rooms (`rooms = tiles`), metres. Default 5.
    pub area_tile_m: f64,
    /// Least reachable free area for a tile to become a room, m². Default 2.
    pub min_tile_free_m2: f64,
    /// Most rooms (tiles) furnished; when more qualify, a seeded subset is kept, so large maps
    /// stay quick to import. Default 16.
    pub max_rooms: usize,
    /// Furniture placement (its `grid` is also the grid of the reachability check). Default:
    /// the generator's, except `max_per_room` 20.
    pub furniture: FurnitureConfig,
    /// Keep only this part of the map: `[u_min, v_min, u_max, v_max]`, metres from the image's
    /// lower-left corner along its columns (u) and rows (v), before `origin` is applied; the
    /// crop's outer ring of cells becomes unknown (an obstacle), so the world stays closed.
    /// For one floor or wing of a large plan (`[18, 20, 38, 38]`). Default: none, the whole map.
    pub crop_m: Option<[f64; 4]>,
}

impl Default for ImportConfig {
    fn default() -> Self {
        ImportConfig {
            target_resolution_m: 0.05,
            rooms: RoomMethod::Segment,
            segment: SegmentConfig::default(),
            area_tile_m: 5.0,
            min_tile_free_m2: 2.0,
            max_rooms: 16,
            // Segmented real rooms can be large open-plan spaces: the density rule
            // (`objects_per_m2`) decides, up to 20 objects per room instead of 9.
            furniture: FurnitureConfig {
                max_per_room: 20,
                ..FurnitureConfig::default()
            },
            crop_m: None,
        }
    }
}

/// A problem importing a map; always names the file and, where it applies, the field.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// The YAML could not be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
    /// A YAML field is missing or invalid.
    #[error("{}: {field}: {problem}", path.display())]
    Field {
        /// The YAML file.
        path: PathBuf,
        /// The field.
        field: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// The image could not be decoded.
    #[error("{}: image {}: {problem}", yaml.display(), image.display())]
    Image {
        /// The YAML file.
        yaml: PathBuf,
        /// The image file.
        image: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// Building the world failed.
    #[error("{}: {problem}", path.display())]
    World {
        /// The YAML file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
}

fn num(v: &serde_yaml_ng::Value) -> Option<f64> {
    match v {
        serde_yaml_ng::Value::Number(n) => n.as_f64(),
        serde_yaml_ng::Value::String(s) => s.trim().parse().ok(),
        _ => None,
    }
}

/// Parse a `map_server` YAML (the image is not read).
pub fn parse_yaml(path: &Path, text: &str) -> Result<MapYaml, RosError> {
    let field = |field: &'static str, problem: String| RosError::Field {
        path: path.to_path_buf(),
        field,
        problem,
    };
    let doc: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(text).map_err(|e| field("yaml", format!("malformed YAML: {e}")))?;
    let map = doc
        .as_mapping()
        .ok_or_else(|| field("yaml", "not a mapping".into()))?;
    let get = |k: &str| map.get(serde_yaml_ng::Value::String(k.into()));
    let image = match get("image") {
        Some(serde_yaml_ng::Value::String(s)) if !s.trim().is_empty() => s.trim().to_string(),
        Some(_) => return Err(field("image", "must be a file name".into())),
        None => return Err(field("image", "missing".into())),
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let image = if image.starts_with('/') {
        PathBuf::from(image)
    } else {
        dir.join(image)
    };
    let resolution = get("resolution")
        .and_then(num)
        .ok_or_else(|| field("resolution", "missing or not a number".into()))?;
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(field(
            "resolution",
            format!("must be > 0, got {resolution}"),
        ));
    }
    let origin = match get("origin") {
        Some(serde_yaml_ng::Value::Sequence(s)) if s.len() == 3 => {
            let v: Vec<Option<f64>> = s.iter().map(num).collect();
            match v[..] {
                [Some(x), Some(y), Some(t)] if x.is_finite() && y.is_finite() && t.is_finite() => {
                    [x, y, t]
                }
                _ => {
                    return Err(field(
                        "origin",
                        "must be 3 finite numbers [x, y, yaw]".into(),
                    ));
                }
            }
        }
        Some(_) => return Err(field("origin", "must be 3 numbers [x, y, yaw]".into())),
        None => return Err(field("origin", "missing".into())),
    };
    let negate = match get("negate") {
        None => false,
        Some(serde_yaml_ng::Value::Bool(b)) => *b,
        Some(v) => match num(v) {
            Some(0.0) => false,
            Some(1.0) => true,
            _ => return Err(field("negate", "must be 0, 1, true or false".into())),
        },
    };
    let thresh = |k: &'static str| -> Result<f64, RosError> {
        let v = get(k)
            .and_then(num)
            .ok_or_else(|| field(k, "missing or not a number".into()))?;
        if !(0.0..=1.0).contains(&v) {
            return Err(field(k, format!("must be in [0, 1], got {v}")));
        }
        Ok(v)
    };
    let occupied_thresh = thresh("occupied_thresh")?;
    let free_thresh = thresh("free_thresh")?;
    if free_thresh > occupied_thresh {
        return Err(field(
            "free_thresh",
            format!("{free_thresh} exceeds occupied_thresh {occupied_thresh}"),
        ));
    }
    let mode = match get("mode") {
        None => MapMode::Trinary,
        Some(serde_yaml_ng::Value::String(s)) => match s.trim() {
            "trinary" => MapMode::Trinary,
            "scale" => MapMode::Scale,
            "raw" => MapMode::Raw,
            other => {
                return Err(field(
                    "mode",
                    format!("unknown mode {other:?} (trinary, scale, raw)"),
                ));
            }
        },
        Some(_) => return Err(field("mode", "must be trinary, scale or raw".into())),
    };
    Ok(MapYaml {
        image,
        resolution,
        origin,
        negate,
        occupied_thresh,
        free_thresh,
        mode,
    })
}

/// Load a map (YAML + image), downsampled to about `target_resolution_m` when finer.
pub fn load_map(yaml_path: &Path, target_resolution_m: f64) -> Result<RosMap, RosError> {
    let text = std::fs::read_to_string(yaml_path).map_err(|error| RosError::Io {
        path: yaml_path.to_path_buf(),
        error,
    })?;
    let yaml = parse_yaml(yaml_path, &text)?;
    if !yaml.image.is_file() {
        return Err(RosError::Field {
            path: yaml_path.to_path_buf(),
            field: "image",
            problem: format!("{} does not exist", yaml.image.display()),
        });
    }
    let bytes = std::fs::read(&yaml.image).map_err(|e| RosError::Image {
        yaml: yaml_path.to_path_buf(),
        image: yaml.image.clone(),
        problem: e.to_string(),
    })?;
    decode_map(yaml_path, yaml, &bytes, target_resolution_m)
}

/// Decode a map image (PGM or PNG bytes, the format guessed from the content, else from
/// `yaml.image`'s extension) under the parsed `yaml`, downsampled to about
/// `target_resolution_m` when finer. `yaml_path` names the map in errors.
pub fn decode_map(
    yaml_path: &Path,
    yaml: MapYaml,
    image_bytes: &[u8],
    target_resolution_m: f64,
) -> Result<RosMap, RosError> {
    let img_err = |problem: String| RosError::Image {
        yaml: yaml_path.to_path_buf(),
        image: yaml.image.clone(),
        problem,
    };
    let mut reader = image::ImageReader::new(std::io::Cursor::new(image_bytes));
    if let Ok(format) = image::ImageFormat::from_path(&yaml.image) {
        reader.set_format(format);
    }
    let reader = reader
        .with_guessed_format()
        .map_err(|e| img_err(e.to_string()))?;
    let img = reader.decode().map_err(|e| img_err(e.to_string()))?;
    let colour = img.color();
    let (has_colour, has_alpha) = (colour.has_color(), colour.has_alpha());
    let rgba = img.to_rgba8();
    let (w, h) = (rgba.width() as usize, rgba.height() as usize);
    if w == 0 || h == 0 {
        return Err(img_err("empty image".into()));
    }
    let mut cells = vec![CellState::Unknown; w * h];
    for (col, row, px) in rgba.enumerate_pixels() {
        let [r, g, b, a] = px.0;
        let state = classify(&yaml, [r, g, b, a], has_colour, has_alpha);
        let (x, y) = (col as usize, h - 1 - row as usize);
        cells[y * w + x] = state;
    }
    let mut map = RosMap {
        resolution_m: yaml.resolution,
        yaml,
        width: w,
        height: h,
        cells,
    };
    let factor = (target_resolution_m / map.yaml.resolution).round() as usize;
    if factor >= 2 {
        map = downsample(&map, factor);
    }
    Ok(map)
}

fn classify(y: &MapYaml, [r, g, b, a]: [u8; 4], has_colour: bool, has_alpha: bool) -> CellState {
    if y.mode == MapMode::Raw {
        return match r {
            0..=49 => CellState::Free,
            50..=100 => CellState::Occupied,
            _ => CellState::Unknown,
        };
    }
    if y.mode == MapMode::Scale && has_alpha && a != 255 {
        return CellState::Unknown;
    }
    let mut sum = if has_colour {
        r as f64 + g as f64 + b as f64
    } else {
        r as f64
    };
    let mut n = if has_colour { 3.0 } else { 1.0 };
    if has_alpha && y.mode == MapMode::Trinary {
        sum += 255.0 - a as f64;
        n += 1.0;
    }
    let shade = sum / n / 255.0;
    let occ = if y.negate { shade } else { 1.0 - shade };
    if occ > y.occupied_thresh {
        CellState::Occupied
    } else if occ < y.free_thresh {
        CellState::Free
    } else if y.mode == MapMode::Scale {
        CellState::Occupied
    } else {
        CellState::Unknown
    }
}

fn downsample(m: &RosMap, k: usize) -> RosMap {
    let (w, h) = (m.width.div_ceil(k), m.height.div_ceil(k));
    let mut cells = vec![CellState::Unknown; w * h];
    for y in 0..h {
        for x in 0..w {
            let (mut occ, mut free, mut unk) = (0, 0, 0);
            for yy in y * k..((y + 1) * k).min(m.height) {
                for xx in x * k..((x + 1) * k).min(m.width) {
                    match m.cells[yy * m.width + xx] {
                        CellState::Occupied => occ += 1,
                        CellState::Free => free += 1,
                        CellState::Unknown => unk += 1,
                    }
                }
            }
            cells[y * w + x] = if occ > 0 {
                CellState::Occupied
            } else if free >= unk {
                CellState::Free
            } else {
                CellState::Unknown
            };
        }
    }
    RosMap {
        yaml: m.yaml.clone(),
        width: w,
        height: h,
        resolution_m: m.resolution_m * k as f64,
        cells,
    }
}

impl RosMap {
    /// The part `[u_min, v_min, u_max, v_max]` (metres from the lower-left corner, map frame) of
    /// the map, whole cells, with its outer ring of cells unknown; `origin` moves so every kept
    /// cell stays where it was in the world. An error names what is wrong with the box.
    pub fn crop(&self, [u0, v0, u1, v1]: [f64; 4]) -> Result<RosMap, String> {
        let r = self.resolution_m;
        let (w, h) = (self.width as f64 * r, self.height as f64 * r);
        if !([u0, v0, u1, v1].iter().all(|x| x.is_finite()) && u0 < u1 && v0 < v1) {
            return Err(format!(
                "crop_m: need u_min < u_max and v_min < v_max, got [{u0}, {v0}, {u1}, {v1}]"
            ));
        }
        if u0 < 0.0 || v0 < 0.0 || u1 > w + 1e-9 || v1 > h + 1e-9 {
            return Err(format!(
                "crop_m: [{u0}, {v0}, {u1}, {v1}] is not inside the map (0..{w} x 0..{h} m)"
            ));
        }
        // Whole cells; the 1e-9 keeps 5.0 / 0.05 from landing one cell off.
        let cell = |x: f64, up: bool| {
            let c = x / r;
            (if up {
                (c - 1e-9).ceil()
            } else {
                (c + 1e-9).floor()
            })
            .max(0.0) as usize
        };
        let (x0, y0) = (cell(u0, false), cell(v0, false));
        let x1 = cell(u1, true).min(self.width);
        let y1 = cell(v1, true).min(self.height);
        let (cw, ch) = (x1 - x0, y1 - y0);
        if cw < 3 || ch < 3 {
            return Err(format!(
                "crop_m: [{u0}, {v0}, {u1}, {v1}] keeps fewer than 3x3 cells"
            ));
        }
        let mut cells = Vec::with_capacity(cw * ch);
        for y in 0..ch {
            for x in 0..cw {
                let border = x == 0 || y == 0 || x + 1 == cw || y + 1 == ch;
                cells.push(if border {
                    CellState::Unknown
                } else {
                    self.cells[(y0 + y) * self.width + x0 + x]
                });
            }
        }
        let [ox, oy] = self.to_world(x0 as f64 * r, y0 as f64 * r);
        let mut yaml = self.yaml.clone();
        yaml.origin = [ox, oy, yaml.origin[2]];
        Ok(RosMap {
            yaml,
            width: cw,
            height: ch,
            resolution_m: r,
            cells,
        })
    }

    /// World position of the map-frame point `(u, v)` metres from the lower-left corner.
    pub fn to_world(&self, u: f64, v: f64) -> [f64; 2] {
        let [ox, oy, yaw] = self.yaml.origin;
        let (s, c) = yaw.sin_cos();
        [ox + c * u - s * v, oy + s * u + c * v]
    }

    /// Obstacle (occupied or unknown) cells merged into rectangles `(x0, y0, x1, y1)` of cell
    /// indices, `x1`/`y1` exclusive.
    pub fn obstacle_rectangles(&self) -> Vec<(usize, usize, usize, usize)> {
        let blocked = |x: usize, y: usize| self.cells[y * self.width + x] != CellState::Free;
        let mut done = Vec::new();
        // Open rectangles keyed by their run (x0, x1), extended row by row.
        let mut open: std::collections::BTreeMap<(usize, usize), usize> =
            std::collections::BTreeMap::new();
        for y in 0..self.height {
            let mut runs = Vec::new();
            let mut x = 0;
            while x < self.width {
                if blocked(x, y) {
                    let x0 = x;
                    while x < self.width && blocked(x, y) {
                        x += 1;
                    }
                    runs.push((x0, x));
                } else {
                    x += 1;
                }
            }
            let mut next = std::collections::BTreeMap::new();
            for r in runs {
                let y0 = open.remove(&r).unwrap_or(y);
                next.insert(r, y0);
            }
            for ((x0, x1), y0) in std::mem::replace(&mut open, next) {
                done.push((x0, y0, x1, y));
            }
        }
        for ((x0, x1), y0) in open {
            done.push((x0, y0, x1, self.height));
        }
        done.sort_unstable();
        done
    }

    /// Counts of (free, occupied, unknown) cells.
    pub fn counts(&self) -> (usize, usize, usize) {
        self.cells.iter().fold((0, 0, 0), |(f, o, u), c| match c {
            CellState::Free => (f + 1, o, u),
            CellState::Occupied => (f, o + 1, u),
            CellState::Unknown => (f, o, u + 1),
        })
    }

    /// The geometry-only world (obstacles from cells, no rooms or objects).
    pub fn to_world_geometry(&self, name: &str, source: &str, seed: u64) -> World {
        let mut world = World::new(
            name,
            Generator {
                kind: GeneratorKind::RosImport,
                version: IMPORTER_VERSION.into(),
                seed: Some(seed),
                source: Some(source.into()),
            },
        );
        let r = self.resolution_m;
        for (x0, y0, x1, y1) in self.obstacle_rectangles() {
            let (u0, v0, u1, v1) = (x0 as f64 * r, y0 as f64 * r, x1 as f64 * r, y1 as f64 * r);
            world.obstacles.push(Polygon(vec![
                self.to_world(u0, v0),
                self.to_world(u1, v0),
                self.to_world(u1, v1),
                self.to_world(u0, v1),
            ]));
        }
        world
    }
}

/// Rooms as `area_tile_m` squares of the map frame with enough reachable free space, of seeded
/// random kinds ([`RoomMethod::Tiles`], the importer's first method).
fn tiled_rooms(
    map: &RosMap,
    world: &mut World,
    rng: &mut nlslam_seed::Rng,
    config: &ImportConfig,
    voc: &Vocabulary,
) -> Result<(), crate::grid::GridError> {
    // Rooms: tiles of the map frame with enough reachable free space.
    let nav = NavigableGrid::from_world(world, &config.furniture.grid)?;
    let largest = nav.largest_component();
    let (mw, mh) = (
        map.width as f64 * map.resolution_m,
        map.height as f64 * map.resolution_m,
    );
    let tile = config.area_tile_m;
    let (nx, ny) = ((mw / tile).ceil() as usize, (mh / tile).ceil() as usize);
    let g: GridGeometry = nav.geometry;
    let cell_area = g.resolution_m * g.resolution_m;
    for ty in 0..ny {
        for tx in 0..nx {
            let (u0, v0) = (tx as f64 * tile, ty as f64 * tile);
            let (u1, v1) = ((u0 + tile).min(mw), (v0 + tile).min(mh));
            let poly = Polygon(vec![
                map.to_world(u0, v0),
                map.to_world(u1, v0),
                map.to_world(u1, v1),
                map.to_world(u0, v1),
            ]);
            // Reachable free area: sample the nav grid at its own resolution over the tile.
            let (lo, hi) = poly.bounds().unwrap();
            let mut free = 0usize;
            let step = g.resolution_m;
            let mut y = lo[1] + step / 2.0;
            while y < hi[1] {
                let mut x = lo[0] + step / 2.0;
                while x < hi[0] {
                    let p = Point2::new(x, y);
                    if largest.is_some() && nav.component_of(p) == largest && poly.contains(p) {
                        free += 1;
                    }
                    x += step;
                }
                y += step;
            }
            if (free as f64) * cell_area < config.min_tile_free_m2 {
                continue;
            }
            let kind = voc.room_kinds[rng.random_range(0..voc.room_kinds.len())].clone();
            world.rooms.push(Room {
                name: format!("area_{tx}_{ty}"),
                kind,
                polygon: poly,
            });
        }
    }
    if world.rooms.is_empty() && largest.is_some() {
        // A small map: one room over the whole map.
        let poly = Polygon(vec![
            map.to_world(0.0, 0.0),
            map.to_world(mw, 0.0),
            map.to_world(mw, mh),
            map.to_world(0.0, mh),
        ]);
        let kind = voc.room_kinds[rng.random_range(0..voc.room_kinds.len())].clone();
        world.rooms.push(Room {
            name: "area_0_0".into(),
            kind,
            polygon: poly,
        });
    }
    while world.rooms.len() > config.max_rooms {
        let k = rng.random_range(0..world.rooms.len());
        world.rooms.remove(k);
    }
    Ok(())
}

/// Rooms by door-gap segmentation of the map's free cells, labelled by area, shape and
/// adjacency ([`crate::rooms`]); touching rooms get a doorway, and a door object when the gap
/// is at most `segment.door_width_m` wide. At most `max_rooms` rooms, the largest.
fn segmented_rooms(
    map: &RosMap,
    world: &mut World,
    rng: &mut nlslam_seed::Rng,
    config: &ImportConfig,
) {
    let free: Vec<bool> = map.cells.iter().map(|c| *c == CellState::Free).collect();
    let r = map.resolution_m;
    let (regions, doorways) =
        crate::rooms::segment_rooms(&free, map.width, map.height, r, &config.segment);
    let kinds = crate::rooms::label_rooms(&regions, &doorways, r, &config.segment);
    let mut order: Vec<usize> = (0..regions.len()).collect();
    order.sort_by(|&a, &b| {
        regions[b]
            .area_m2
            .total_cmp(&regions[a].area_m2)
            .then(a.cmp(&b))
    });
    order.truncate(config.max_rooms);
    order.sort_unstable();
    let mut names: Vec<Option<String>> = vec![None; regions.len()];
    let mut count: std::collections::BTreeMap<&str, usize> = Default::default();
    for &i in &order {
        let k = count.entry(kinds[i]).or_default();
        *k += 1;
        let name = format!("{}_{}", kinds[i].replace(' ', "_"), *k);
        let polygon = Polygon(
            regions[i]
                .outline
                .iter()
                .map(|c| map.to_world(c[0] as f64 * r, c[1] as f64 * r))
                .collect(),
        );
        names[i] = Some(name.clone());
        world.rooms.push(Room {
            name,
            kind: kinds[i].to_string(),
            polygon,
        });
    }
    let voc = Vocabulary::builtin();
    let door_cat = voc.category("door").expect("vocabulary has doors");
    for d in &doorways {
        let (Some(a), Some(b)) = (&names[d.regions[0]], &names[d.regions[1]]) else {
            continue;
        };
        let [p, q] = d.segment.map(|c| map.to_world(c[0] * r, c[1] * r));
        let doorway = crate::model::Doorway {
            rooms: [a.clone(), b.clone()],
            segment: [p, q],
        };
        let width = doorway.width_m();
        if width <= config.segment.door_width_m {
            let id = world.objects.len() as u32;
            let c = doorway.center();
            world.objects.push(crate::model::WorldObject {
                id,
                category: "door".into(),
                attributes: crate::generate::draw_attributes(door_cat, rng, &config.furniture),
                position: [c.x, c.y],
                yaw_rad: (q[1] - p[1]).atan2(q[0] - p[0]),
                size_m: [width, 0.05],
                room: a.clone(),
                blocking: false,
            });
        }
        world.doorways.push(doorway);
    }
    if world.rooms.is_empty() {
        // No room-sized core (a tiny or very cluttered map): one room over the whole map.
        let (mw, mh) = (map.width as f64 * r, map.height as f64 * r);
        world.rooms.push(Room {
            name: "living_room_1".into(),
            kind: "living room".into(),
            polygon: Polygon(vec![
                map.to_world(0.0, 0.0),
                map.to_world(mw, 0.0),
                map.to_world(mw, mh),
                map.to_world(0.0, mh),
            ]),
        });
    }
}

/// Import the map at `yaml_path` as a world named after the YAML file, with objects placed by
/// the generator's furniture placer from `seed`.
pub fn import(yaml_path: &Path, seed: u64, config: &ImportConfig) -> Result<World, RosError> {
    let mut map = load_map(yaml_path, config.target_resolution_m)?;
    let werr = |problem: String| RosError::World {
        path: yaml_path.to_path_buf(),
        problem,
    };
    if let Some(b) = config.crop_m {
        map = map.crop(b).map_err(werr)?;
    }
    let stem = yaml_path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "map".into());
    let parent = yaml_path
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| s.to_string_lossy().to_string());
    let name = match parent {
        Some(p) if !p.is_empty() => format!("{p}_{stem}"),
        _ => stem.clone(),
    };
    // The source by file name only: a world file never records an absolute path (issue 11);
    // [`source_relative_to`] gives the path relative to the world file once it is known.
    let source = yaml_path
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "map.yaml".into());
    let mut world = map.to_world_geometry(&name, &source, seed);
    let voc = Vocabulary::builtin();
    let mut rng = Stream::new(seed, &format!("ros-import/{name}"), Purpose::WorldGen);
    match config.rooms {
        RoomMethod::Segment => segmented_rooms(&map, &mut world, &mut rng, config),
        RoomMethod::Tiles => {
            tiled_rooms(&map, &mut world, &mut rng, config, voc).map_err(|e| werr(e.to_string()))?
        }
    }
    place_furniture(&mut world, &mut rng, &config.furniture).map_err(|e| werr(e.to_string()))?;
    round_geometry_mm(&mut world);
    world
        .validate()
        .map_err(|e| werr(format!("imported world is invalid: {e}")))?;
    Ok(world)
}

/// How a world file at `world_file` records its source map `source`: the path of `source`
/// relative to the world file's folder (`../../shared/data/maps/aws_small_house/map.yaml`), with
/// `/` separators, or the file name alone when no relative path exists (another drive, an
/// unreadable folder). Never an absolute path.
pub fn source_relative_to(world_file: &Path, source: &Path) -> String {
    let file_name = || {
        source
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    let dir = world_file.parent().filter(|p| !p.as_os_str().is_empty());
    let dir = dir.unwrap_or(Path::new("."));
    let (Ok(dir), Ok(src)) = (dir.canonicalize(), source.canonicalize()) else {
        return file_name();
    };
    let (a, b): (Vec<_>, Vec<_>) = (dir.components().collect(), src.components().collect());
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return file_name();
    }
    let mut parts: Vec<String> = vec!["..".to_string(); a.len() - common];
    parts.extend(
        b[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().to_string()),
    );
    parts.join("/")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_is_relative_to_the_world_file_never_absolute() {
        let d = tempfile::tempdir().unwrap();
        let maps = d.path().join("data/maps/house");
        let worlds = d.path().join("repo/worlds/test");
        std::fs::create_dir_all(&maps).unwrap();
        std::fs::create_dir_all(&worlds).unwrap();
        let yaml = maps.join("map.yaml");
        std::fs::write(&yaml, "image: m.pgm\n").unwrap();
        let rel = source_relative_to(&worlds.join("w.json"), &yaml);
        assert_eq!(rel, "../../../data/maps/house/map.yaml");
        assert_eq!(
            worlds.join(&rel).canonicalize().unwrap(),
            yaml.canonicalize().unwrap()
        );
        // A missing source falls back to its file name.
        let rel = source_relative_to(&worlds.join("w.json"), &maps.join("gone.yaml"));
        assert_eq!(rel, "gone.yaml");
    }
}
