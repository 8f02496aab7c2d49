//! Seeded procedural worlds (houses and offices) and the furniture placer shared with the ROS
//! importer.
//!
//! **Layout.** A rectangle of `side_min_m..side_max_m` per side is split recursively (binary
//! space partition: the largest room is cut across its longer side at 35–65 %) into
//! `rooms_min..=rooms_max` rooms no narrower than `min_room_side_m`. Every cut is a wall; for
//! every cut one doorway (more with `extra_door_prob`) joins a room on each side, so the room
//! graph is a connected tree with a few loops. Room kinds are assigned by area (house: the
//! largest is the living room, the smallest a bathroom; office: the largest is the lobby).
//!
//! **Furniture.** [`place_furniture`] fills rooms with categories of the
//! [`Vocabulary`](crate::Vocabulary) that belong to their kind, sizes drawn in each category's
//! range, 0–3 attributes; first the *deliberate confusers*: several copies of a few categories
//! and look-alike pairs (television/fireplace first when the rooms allow it), the paper's two
//! failure modes. Blocking objects keep `clearance_m` from walls and each other, stay out of
//! doorways, and are rejected when they would split the navigable space (checked on the
//! inflated grid, incrementally around each new object), so every world stays one connected
//! component.
//!
//! Every draw comes from `nlslam_seed::Stream::new(seed, "world-gen/<kind>/<attempt>",
//! Purpose::WorldGen)`: same seed and config ⇒ the same world, bit for bit.

use crate::grid::{GridConfig, OccupancyGrid};
use crate::model::{Doorway, Generator, GeneratorKind, Polygon, Room, World, WorldObject};
use crate::vocabulary::{Category, Mount, Vocabulary};
use nalgebra::Point2;
use nlslam_geometry::wrap_angle;
use nlslam_seed::{Purpose, Rng, Stream};
use rand::RngExt;
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// Version tag written into every generated world's `generator.version`.
pub const GENERATOR_VERSION: &str = "nlslam-world-gen/1";

/// Kind of layout to generate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LayoutKind {
    /// A house: living room, kitchen, bedrooms, bathroom, ...
    House,
    /// An office floor: lobby, offices, meeting rooms, kitchen, bathroom.
    Office,
}

impl std::str::FromStr for LayoutKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "house" => Ok(LayoutKind::House),
            "office" => Ok(LayoutKind::Office),
            _ => Err(format!("unknown layout kind {s:?} (house, office)")),
        }
    }
}

/// Parameters of the layout generator. Defaults ([`WorldGeneratorConfig::house`]) make houses of
/// 8–16 m per side with 5–8 rooms; [`WorldGeneratorConfig::office`] makes 12–16 m offices with 7–10.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorldGeneratorConfig {
    /// House or office. Default house.
    pub kind: LayoutKind,
    /// Smallest side of the outer rectangle, metres. Default 8 (office 12).
    pub side_min_m: f64,
    /// Largest side of the outer rectangle, metres. Default 16.
    pub side_max_m: f64,
    /// Fewest rooms. Default 5 (office 7).
    pub rooms_min: usize,
    /// Most rooms. Default 8 (office 10).
    pub rooms_max: usize,
    /// Narrowest room side, metres. Default 2.6.
    pub min_room_side_m: f64,
    /// Wall thickness, metres. Default 0.1.
    pub wall_thickness_m: f64,
    /// Doorway width, metres. Default 0.9.
    pub door_width_m: f64,
    /// Wall kept on each side of a doorway (jamb), metres. Default 0.3.
    pub jamb_m: f64,
    /// Probability of a second doorway across a cut. Default 0.3.
    pub extra_door_prob: f64,
    /// Layout attempts before giving up (each with a fresh stream). Default 20.
    pub max_attempts: u32,
    /// Furniture placement.
    pub furniture: FurnitureConfig,
}

impl Default for WorldGeneratorConfig {
    fn default() -> Self {
        WorldGeneratorConfig::house()
    }
}

impl WorldGeneratorConfig {
    /// Defaults for houses.
    pub fn house() -> Self {
        WorldGeneratorConfig {
            kind: LayoutKind::House,
            side_min_m: 8.0,
            side_max_m: 16.0,
            rooms_min: 5,
            rooms_max: 8,
            min_room_side_m: 2.6,
            wall_thickness_m: 0.1,
            door_width_m: 0.9,
            jamb_m: 0.3,
            extra_door_prob: 0.3,
            max_attempts: 20,
            furniture: FurnitureConfig::default(),
        }
    }

    /// Defaults for offices.
    pub fn office() -> Self {
        WorldGeneratorConfig {
            kind: LayoutKind::Office,
            side_min_m: 12.0,
            side_max_m: 16.0,
            rooms_min: 7,
            rooms_max: 10,
            ..WorldGeneratorConfig::house()
        }
    }

    /// Defaults for `kind`.
    pub fn for_kind(kind: LayoutKind) -> Self {
        match kind {
            LayoutKind::House => Self::house(),
            LayoutKind::Office => Self::office(),
        }
    }
}

/// Parameters of the furniture placer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FurnitureConfig {
    /// Objects per m² of room floor (doors not counted). Default 0.3.
    pub objects_per_m2: f64,
    /// Fewest objects per room. Default 2.
    pub min_per_room: usize,
    /// Most objects per room. Default 9.
    pub max_per_room: usize,
    /// Free gap kept around blocking objects (from walls and each other), metres. Default 0.1.
    pub clearance_m: f64,
    /// No blocking object's footprint within this distance of a doorway centre, metres.
    /// Default 0.8.
    pub door_keepout_m: f64,
    /// Probability that a floor object stands against a wall. Default 0.5.
    pub wall_snap_prob: f64,
    /// Farthest a wall is searched for when snapping, metres. Default 2.0.
    pub wall_search_m: f64,
    /// Gap between a wall and an object against it, metres. Default 0.02.
    pub wall_gap_m: f64,
    /// Categories always placed against a wall.
    pub against_wall: Vec<String>,
    /// How many categories get several copies per world. Default 2.
    pub duplicate_categories: usize,
    /// Copies of each duplicated category, inclusive range. Default 3..=4.
    pub duplicate_copies: [usize; 2],
    /// Candidate categories for duplicates.
    pub duplicate_candidates: Vec<String>,
    /// How many look-alike pairs are placed on purpose. Default 2.
    pub look_alike_pairs: usize,
    /// Look-alike pair placed first whenever the rooms allow it. Default television/fireplace.
    pub preferred_pair: [String; 2],
    /// Probability that an object has a colour attribute. Default 0.7.
    pub colour_prob: f64,
    /// Probability of a material attribute. Default 0.5.
    pub material_prob: f64,
    /// Probability of a size attribute. Default 0.25.
    pub size_prob: f64,
    /// Position attempts per object. Default 60.
    pub max_attempts: usize,
    /// Random points tried per position attempt to find a reachable cell in the room.
    /// Default 20.
    pub point_attempts: usize,
    /// Half-size of the window around a new blocking object in which the cells it makes
    /// non-navigable must leave their neighbours connected, metres. Default 3.
    pub connectivity_window_m: f64,
    /// Grid used for the connectivity check (same as the worlds' default grid).
    pub grid: GridConfig,
}

impl Default for FurnitureConfig {
    fn default() -> Self {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        FurnitureConfig {
            objects_per_m2: 0.3,
            min_per_room: 2,
            max_per_room: 9,
            clearance_m: 0.1,
            door_keepout_m: 0.8,
            wall_snap_prob: 0.5,
            wall_search_m: 2.0,
            wall_gap_m: 0.02,
            against_wall: s(&[
                "television",
                "fireplace",
                "bed",
                "wardrobe",
                "dresser",
                "shelf",
                "bookcase",
                "cabinet",
                "refrigerator",
                "oven",
                "stove",
                "dishwasher",
                "washing machine",
                "sink",
                "counter",
                "toilet",
                "bathtub",
                "piano",
                "radiator",
                "sofa",
                "desk",
                "filing cabinet",
                "nightstand",
            ]),
            duplicate_categories: 2,
            duplicate_copies: [3, 4],
            duplicate_candidates: s(&[
                "chair", "lamp", "plant", "table", "cabinet", "picture", "shelf", "armchair",
            ]),
            look_alike_pairs: 2,
            preferred_pair: ["television".into(), "fireplace".into()],
            colour_prob: 0.7,
            material_prob: 0.5,
            size_prob: 0.25,
            max_attempts: 60,
            point_attempts: 20,
            connectivity_window_m: 3.0,
            grid: GridConfig::default(),
        }
    }
}

/// Why a world could not be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldGenerateError {
    /// A configuration value is out of range.
    #[error("generator config: {field}: {problem}")]
    Config {
        /// The field.
        field: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// No valid layout within `max_attempts`.
    #[error("no valid layout after {0} attempts")]
    NoLayout(u32),
    /// The grid could not be built.
    #[error(transparent)]
    Grid(#[from] crate::grid::GridError),
}

#[derive(Debug, Clone, Copy)]
struct Rect {
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Rect {
    fn size(&self, axis: usize) -> f64 {
        self.hi[axis] - self.lo[axis]
    }
    fn area(&self) -> f64 {
        self.size(0) * self.size(1)
    }
}

struct Node {
    rect: Rect,
    /// (axis of the cut: 0 = the cut is x = c, coordinate c, children)
    split: Option<(usize, f64, usize, usize)>,
}

fn leaves_under(nodes: &[Node], i: usize, out: &mut Vec<usize>) {
    match nodes[i].split {
        None => out.push(i),
        Some((_, _, a, b)) => {
            leaves_under(nodes, a, out);
            leaves_under(nodes, b, out);
        }
    }
}

fn check_config(c: &WorldGeneratorConfig) -> Result<(), WorldGenerateError> {
    let bad =
        |field: &'static str, problem: String| Err(WorldGenerateError::Config { field, problem });
    if !(c.side_min_m > 0.0 && c.side_min_m <= c.side_max_m && c.side_max_m.is_finite()) {
        return bad(
            "side_min_m",
            format!(
                "need 0 < side_min_m <= side_max_m, got {}..{}",
                c.side_min_m, c.side_max_m
            ),
        );
    }
    if c.rooms_min == 0 || c.rooms_min > c.rooms_max {
        return bad(
            "rooms_min",
            format!(
                "need 1 <= rooms_min <= rooms_max, got {}..{}",
                c.rooms_min, c.rooms_max
            ),
        );
    }
    #[expect(
        clippy::neg_cmp_op_on_partial_ord,
        reason = "a NaN setting must be rejected"
    )]
    if !(c.min_room_side_m > c.door_width_m + 2.0 * c.jamb_m) {
        return bad(
            "min_room_side_m",
            "must exceed door_width_m + 2·jamb_m".into(),
        );
    }
    if !(c.wall_thickness_m > 0.0 && c.door_width_m > 0.0 && c.jamb_m >= 0.0) {
        return bad(
            "wall_thickness_m",
            "wall, door and jamb sizes must be positive".into(),
        );
    }
    for (f, p) in [
        ("extra_door_prob", c.extra_door_prob),
        ("furniture.wall_snap_prob", c.furniture.wall_snap_prob),
        ("furniture.colour_prob", c.furniture.colour_prob),
    ] {
        if !(0.0..=1.0).contains(&p) {
            return bad(
                if f == "extra_door_prob" {
                    "extra_door_prob"
                } else {
                    "furniture"
                },
                format!("{f} must be a probability, got {p}"),
            );
        }
    }
    Ok(())
}

/// Generate a world named `name` from `seed`.
pub fn generate(
    name: &str,
    seed: u64,
    config: &WorldGeneratorConfig,
) -> Result<World, WorldGenerateError> {
    check_config(config)?;
    let kind_name = match config.kind {
        LayoutKind::House => "house",
        LayoutKind::Office => "office",
    };
    for attempt in 0..config.max_attempts {
        let mut rng = Stream::new(
            seed,
            &format!("world-gen/{kind_name}/{attempt}"),
            Purpose::WorldGen,
        );
        let Some(mut world) = layout(name, seed, config, &mut rng) else {
            continue;
        };
        place_furniture(&mut world, &mut rng, &config.furniture)?;
        round_geometry_mm(&mut world);
        let nav = crate::grid::NavigableGrid::from_world(&world, &config.furniture.grid)?;
        if nav.num_components() == 1 && world.validate().is_ok() {
            return Ok(world);
        }
    }
    Err(WorldGenerateError::NoLayout(config.max_attempts))
}

fn layout(name: &str, seed: u64, c: &WorldGeneratorConfig, rng: &mut Rng) -> Option<World> {
    let w = rng.random_range(c.side_min_m..=c.side_max_m);
    let h = rng.random_range(c.side_min_m..=c.side_max_m);
    let (w, h) = ((w * 10.0).round() / 10.0, (h * 10.0).round() / 10.0);
    let target = rng.random_range(c.rooms_min..=c.rooms_max);
    let mut nodes = vec![Node {
        rect: Rect {
            lo: [0.0, 0.0],
            hi: [w, h],
        },
        split: None,
    }];
    let mut leaves = vec![0usize];
    while leaves.len() < target {
        // Largest splittable leaf first (ties: lowest index).
        let mut order: Vec<usize> = (0..leaves.len()).collect();
        order.sort_by(|&a, &b| {
            nodes[leaves[b]]
                .rect
                .area()
                .total_cmp(&nodes[leaves[a]].rect.area())
                .then(a.cmp(&b))
        });
        let mut done = false;
        for k in order {
            let li = leaves[k];
            let r = nodes[li].rect;
            let axis = if r.size(0) >= r.size(1) { 0 } else { 1 };
            let len = r.size(axis);
            if len < 2.0 * c.min_room_side_m {
                continue;
            }
            let lo = (0.35 * len).max(c.min_room_side_m);
            let hi = (0.65 * len).min(len - c.min_room_side_m);
            if lo > hi {
                continue;
            }
            let cut = r.lo[axis] + (rng.random_range(lo..=hi) * 10.0).round() / 10.0;
            let (mut a, mut b) = (r, r);
            a.hi[axis] = cut;
            b.lo[axis] = cut;
            let (ia, ib) = (nodes.len(), nodes.len() + 1);
            nodes.push(Node {
                rect: a,
                split: None,
            });
            nodes.push(Node {
                rect: b,
                split: None,
            });
            nodes[li].split = Some((axis, cut, ia, ib));
            leaves.swap_remove(k);
            leaves.push(ia);
            leaves.push(ib);
            done = true;
            break;
        }
        if !done {
            break;
        }
    }
    if leaves.len() < c.rooms_min {
        return None;
    }
    leaves.sort_unstable();
    // Room kinds by area.
    let mut by_area = leaves.clone();
    by_area.sort_by(|&a, &b| {
        nodes[b]
            .rect
            .area()
            .total_cmp(&nodes[a].rect.area())
            .then(a.cmp(&b))
    });
    let (first, last, rest): (&str, &str, &[&str]) = match c.kind {
        LayoutKind::House => (
            "living room",
            "bathroom",
            &[
                "kitchen",
                "bedroom",
                "dining room",
                "bedroom",
                "office",
                "bedroom",
                "hallway",
                "bathroom",
            ],
        ),
        LayoutKind::Office => (
            "lobby",
            "bathroom",
            &[
                "meeting room",
                "office",
                "kitchen",
                "office",
                "office",
                "meeting room",
                "office",
                "office",
                "hallway",
            ],
        ),
    };
    let mut kinds = vec![""; nodes.len()];
    kinds[by_area[0]] = first;
    kinds[*by_area.last().unwrap()] = last;
    for (k, &li) in by_area[1..by_area.len() - 1].iter().enumerate() {
        kinds[li] = rest[k % rest.len()];
    }
    let mut room_name = vec![String::new(); nodes.len()];
    for &li in &leaves {
        let kind = kinds[li];
        let same = leaves.iter().filter(|&&l| kinds[l] == kind).count();
        let base = kind.replace(' ', "_");
        room_name[li] = if same > 1 {
            let n = leaves
                .iter()
                .filter(|&&l| l <= li && kinds[l] == kind)
                .count();
            format!("{base}_{n}")
        } else {
            base
        };
    }

    let mut world = World::new(
        name,
        Generator {
            kind: match c.kind {
                LayoutKind::House => GeneratorKind::House,
                LayoutKind::Office => GeneratorKind::Office,
            },
            version: GENERATOR_VERSION.into(),
            seed: Some(seed),
            source: None,
        },
    );
    for &li in &leaves {
        let r = nodes[li].rect;
        world.rooms.push(Room {
            name: room_name[li].clone(),
            kind: kinds[li].into(),
            polygon: Polygon::rect(r.lo, r.hi),
        });
    }
    let t = c.wall_thickness_m / 2.0;
    // Outer walls, centred on the outline.
    world.obstacles.push(Polygon::rect([-t, -t], [w + t, t]));
    world
        .obstacles
        .push(Polygon::rect([-t, h - t], [w + t, h + t]));
    world.obstacles.push(Polygon::rect([-t, t], [t, h - t]));
    world
        .obstacles
        .push(Polygon::rect([w - t, t], [w + t, h - t]));
    // Interior walls with doorways, one cut at a time.
    for ni in 0..nodes.len() {
        let Some((axis, cut, a, b)) = nodes[ni].split else {
            continue;
        };
        let other = 1 - axis;
        let (mut la, mut lb) = (Vec::new(), Vec::new());
        leaves_under(&nodes, a, &mut la);
        leaves_under(&nodes, b, &mut lb);
        // Pairs of rooms facing each other across the cut, with their shared interval.
        let mut pairs = Vec::new();
        for &p in &la {
            if (nodes[p].rect.hi[axis] - cut).abs() > 1e-9 {
                continue;
            }
            for &q in &lb {
                if (nodes[q].rect.lo[axis] - cut).abs() > 1e-9 {
                    continue;
                }
                let lo = nodes[p].rect.lo[other].max(nodes[q].rect.lo[other]);
                let hi = nodes[p].rect.hi[other].min(nodes[q].rect.hi[other]);
                if hi - lo >= c.door_width_m + 2.0 * c.jamb_m {
                    pairs.push((p, q, lo, hi));
                }
            }
        }
        if pairs.is_empty() {
            return None;
        }
        let mut doors = Vec::new();
        let first = rng.random_range(0..pairs.len());
        doors.push(pairs[first]);
        if pairs.len() > 1 && rng.random::<f64>() < c.extra_door_prob {
            let second = (first + 1 + rng.random_range(0..pairs.len() - 1)) % pairs.len();
            doors.push(pairs[second]);
        }
        let mut gaps = Vec::new();
        for (p, q, lo, hi) in doors {
            let s = rng.random_range(lo + c.jamb_m..=hi - c.jamb_m - c.door_width_m);
            let s = (s * 20.0).round() / 20.0;
            let s = s.clamp(lo + c.jamb_m, hi - c.jamb_m - c.door_width_m);
            let e = s + c.door_width_m;
            gaps.push((s, e));
            let pt = |v: f64| if axis == 0 { [cut, v] } else { [v, cut] };
            world.doorways.push(Doorway {
                segment: [pt(s), pt(e)],
                rooms: [room_name[p].clone(), room_name[q].clone()],
            });
        }
        gaps.sort_by(|x, y| x.0.total_cmp(&y.0));
        let r = nodes[ni].rect;
        let mut start = r.lo[other];
        let mut pieces = Vec::new();
        for (s, e) in gaps {
            pieces.push((start, s));
            start = e;
        }
        pieces.push((start, r.hi[other]));
        for (s, e) in pieces {
            if e - s <= 1e-9 {
                continue;
            }
            let poly = if axis == 0 {
                Polygon::rect([cut - t, s], [cut + t, e])
            } else {
                Polygon::rect([s, cut - t], [e, cut + t])
            };
            world.obstacles.push(poly);
        }
    }
    // Doors in the doorways (non-blocking objects).
    let voc = Vocabulary::builtin();
    let door_cat = voc.category("door").expect("vocabulary has doors");
    for d in world.doorways.clone() {
        let [a, b] = d.segment;
        let yaw = (b[1] - a[1]).atan2(b[0] - a[0]);
        let id = world.objects.len() as u32;
        let attributes = draw_attributes(door_cat, rng, &c.furniture);
        world.objects.push(WorldObject {
            id,
            category: "door".into(),
            attributes,
            position: [d.center().x, d.center().y],
            yaw_rad: yaw,
            size_m: [d.width_m(), c.wall_thickness_m / 2.0],
            room: d.rooms[0].clone(),
            blocking: false,
        });
    }
    Some(world)
}

/// Attribute words for an object of `cat`: size, colour, material (in that order), each
/// present with its configured probability when the category allows any.
pub fn draw_attributes(cat: &Category, rng: &mut Rng, c: &FurnitureConfig) -> Vec<String> {
    let mut out = Vec::new();
    for (list, p) in [
        (&cat.sizes, c.size_prob),
        (&cat.colours, c.colour_prob),
        (&cat.materials, c.material_prob),
    ] {
        let u: f64 = rng.random();
        if !list.is_empty() && u < p {
            out.push(list[rng.random_range(0..list.len())].clone());
        }
    }
    out
}

/// Placement state: the occupancy grid of walls + placed blocking objects.
struct Placer<'a> {
    cfg: &'a FurnitureConfig,
    occ: OccupancyGrid,
    /// Navigable mask of `occ` inflated by the robot radius, kept up to date incrementally.
    nav: Vec<bool>,
    /// Component labels of the initial navigable grid.
    labels: Vec<u32>,
    /// Cell offsets within the inflation radius.
    disc: Vec<(isize, isize)>,
    /// Cells of the largest navigable component before placement: where objects are sampled.
    reachable: Vec<bool>,
    /// Footprint bounds of placed non-blocking objects, per mount.
    soft: Vec<(Mount, [f64; 2], [f64; 2])>,
    doors: Vec<Point2<f64>>,
}

/// Place furniture into every room of `world` (rooms with no kind in the vocabulary get none).
/// Returns the number of objects placed. Objects get ids after the existing ones.
pub fn place_furniture(
    world: &mut World,
    rng: &mut Rng,
    cfg: &FurnitureConfig,
) -> Result<usize, WorldGenerateError> {
    let voc = Vocabulary::builtin();
    let grid_cfg = GridConfig {
        objects_block: true,
        ..cfg.grid.clone()
    };
    let occ = OccupancyGrid::from_world(world, &grid_cfg)?;
    let nav = occ.inflate(cfg.grid.robot_radius_m);
    let largest = nav.largest_component();
    // Sampling mask: free cells within reach of the largest navigable component (its cells,
    // plus cells closer than the robot radius + 2 cells to it, e.g. along walls).
    let g = nav.geometry;
    let outside: Vec<bool> = (0..g.len())
        .map(|i| {
            let (x, y) = g.cell(i);
            largest.is_none() || nav.component_of(g.center(x, y)) != largest
        })
        .collect();
    let d2 = crate::grid::squared_distance_transform(&outside, g.width, g.height);
    let reach_cells = cfg.grid.robot_radius_m / g.resolution_m + 2.0;
    let reachable: Vec<bool> = d2
        .iter()
        .map(|&d| largest.is_some() && (d as f64) <= reach_cells * reach_cells)
        .collect();
    // Same threshold as `OccupancyGrid::inflate`: a cell within `limit` cells of an occupied
    // cell centre is not navigable.
    let limit = cfg.grid.robot_radius_m / g.resolution_m + std::f64::consts::FRAC_1_SQRT_2;
    let k = limit.ceil() as isize;
    let mut disc = Vec::new();
    for dy in -k..=k {
        for dx in -k..=k {
            if ((dx * dx + dy * dy) as f64) <= limit * limit {
                disc.push((dx, dy));
            }
        }
    }
    let mut placer = Placer {
        cfg,
        occ,
        nav: nav.mask().to_vec(),
        labels: nav.labels().to_vec(),
        disc,
        reachable,
        soft: Vec::new(),
        doors: world.doorways.iter().map(|d| d.center()).collect(),
    };
    // Planned (category, room index) list: confusers first, then per-room filling.
    let rooms: Vec<(usize, &Room)> = world.rooms.iter().enumerate().collect();
    let fits = |cat: &Category, kind: &str| {
        cat.rooms.iter().any(|r| r == kind) && cat.mount != Mount::Doorway
    };
    let rooms_for = |cat: &Category| -> Vec<usize> {
        rooms
            .iter()
            .filter(|(_, r)| fits(cat, &r.kind))
            .map(|&(i, _)| i)
            .collect()
    };
    let mut plan: Vec<(String, usize)> = Vec::new();
    // Look-alike pairs.
    let mut pairs: Vec<(String, String)> = Vec::new();
    for a in &voc.categories {
        for b in &a.look_alikes {
            if a.name < *b {
                pairs.push((a.name.clone(), b.clone()));
            }
        }
    }
    let usable = |p: &(String, String)| {
        let (a, b) = (voc.category(&p.0).unwrap(), voc.category(&p.1).unwrap());
        !rooms_for(a).is_empty() && !rooms_for(b).is_empty()
    };
    let mut chosen: Vec<(String, String)> = Vec::new();
    let pref = {
        let [a, b] = &cfg.preferred_pair;
        if a < b {
            (a.clone(), b.clone())
        } else {
            (b.clone(), a.clone())
        }
    };
    if cfg.look_alike_pairs > 0 && pairs.contains(&pref) && usable(&pref) {
        chosen.push(pref.clone());
    }
    let mut candidates: Vec<_> = pairs
        .iter()
        .filter(|p| usable(p) && **p != pref)
        .cloned()
        .collect();
    while chosen.len() < cfg.look_alike_pairs && !candidates.is_empty() {
        chosen.push(candidates.swap_remove(rng.random_range(0..candidates.len())));
    }
    for (a, b) in &chosen {
        let ca = voc.category(a).unwrap();
        let cb = voc.category(b).unwrap();
        let ra = rooms_for(ca);
        let rb = rooms_for(cb);
        let both: Vec<usize> = ra.iter().copied().filter(|r| rb.contains(r)).collect();
        let (xa, xb) = if !both.is_empty() {
            let r = both[rng.random_range(0..both.len())];
            (r, r)
        } else {
            (
                ra[rng.random_range(0..ra.len())],
                rb[rng.random_range(0..rb.len())],
            )
        };
        plan.push((a.clone(), xa));
        plan.push((b.clone(), xb));
    }
    // Duplicated categories.
    let mut dup: Vec<&String> = cfg
        .duplicate_candidates
        .iter()
        .filter(|n| voc.category(n).is_some_and(|c| !rooms_for(c).is_empty()))
        .collect();
    for _ in 0..cfg.duplicate_categories {
        if dup.is_empty() {
            break;
        }
        let name = dup.swap_remove(rng.random_range(0..dup.len()));
        let rs = rooms_for(voc.category(name).unwrap());
        let copies = rng.random_range(
            cfg.duplicate_copies[0]..=cfg.duplicate_copies[1].max(cfg.duplicate_copies[0]),
        );
        for _ in 0..copies {
            plan.push((name.clone(), rs[rng.random_range(0..rs.len())]));
        }
    }
    // Fill every room to its quota.
    for &(ri, room) in &rooms {
        let area = room.polygon.signed_area().abs();
        let quota = ((area * cfg.objects_per_m2).round() as usize)
            .clamp(cfg.min_per_room, cfg.max_per_room);
        let already = plan.iter().filter(|p| p.1 == ri).count();
        let cats: Vec<&Category> = voc
            .categories
            .iter()
            .filter(|c| fits(c, &room.kind))
            .collect();
        if cats.is_empty() {
            continue;
        }
        for _ in already..quota {
            plan.push((cats[rng.random_range(0..cats.len())].name.clone(), ri));
        }
    }
    // Place; blocking objects only when they keep the navigable space connected.
    let mut next_id = world.objects.iter().map(|o| o.id + 1).max().unwrap_or(0);
    let mut placed = 0;
    for (name, ri) in plan {
        let cat = voc.category(&name).unwrap();
        let room = &world.rooms[ri];
        let Some(mut obj) = placer.try_place(cat, room, rng) else {
            continue;
        };
        if obj.blocking && !placer.add_blocking(&obj) {
            continue;
        }
        obj.id = next_id;
        obj.attributes = draw_attributes(cat, rng, cfg);
        next_id += 1;
        world.objects.push(obj);
        placed += 1;
    }
    world.objects.sort_by_key(|o| o.id);
    Ok(placed)
}

impl Placer<'_> {
    /// Add a blocking object if the cells it makes non-navigable leave the navigable cells
    /// around them connected (within `connectivity_window_m`; sound: local connectivity of the
    /// boundary implies the components are unchanged). Returns whether it was added.
    fn add_blocking(&mut self, obj: &WorldObject) -> bool {
        let g = self.occ.geometry;
        let (w, h) = (g.width as isize, g.height as isize);
        let fp = obj.footprint();
        let mut probe = Vec::new();
        if let Some((lo, hi)) = fp.bounds() {
            let cx =
                |x: f64| (((x - g.origin[0]) / g.resolution_m).floor() as isize).clamp(0, w - 1);
            let cy =
                |y: f64| (((y - g.origin[1]) / g.resolution_m).floor() as isize).clamp(0, h - 1);
            for iy in cy(lo[1])..=cy(hi[1]) {
                for ix in cx(lo[0])..=cx(hi[0]) {
                    if crate::grid::convex_contains(&fp, g.center(ix as usize, iy as usize)) {
                        probe.push((ix, iy));
                    }
                }
            }
        }
        if let Some((ix, iy)) = g.cell_of(fp.centroid()) {
            probe.push((ix as isize, iy as isize));
        }
        // Navigable cells lost to the new obstacle cells.
        let mut removed = Vec::new();
        for &(x, y) in &probe {
            for &(dx, dy) in &self.disc {
                let (nx, ny) = (x + dx, y + dy);
                if nx >= 0 && ny >= 0 && nx < w && ny < h {
                    let i = (ny * w + nx) as usize;
                    if self.nav[i] {
                        self.nav[i] = false;
                        removed.push(i);
                    }
                }
            }
        }
        if !removed.is_empty() && !self.boundary_connected(&removed) {
            for &i in &removed {
                self.nav[i] = true;
            }
            return false;
        }
        self.occ.fill_polygon(&fp);
        true
    }

    /// Whether the navigable neighbours of `removed` that shared a component are still
    /// connected to each other inside a window around `removed`.
    fn boundary_connected(&self, removed: &[usize]) -> bool {
        let g = self.occ.geometry;
        let w = g.width;
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        for &i in removed {
            let (x, y) = (i % w, i / w);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        let pad = (self.cfg.connectivity_window_m / g.resolution_m).ceil() as usize;
        let (wx0, wy0) = (x0.saturating_sub(pad + 1), y0.saturating_sub(pad + 1));
        let (wx1, wy1) = (
            (x1 + pad + 1).min(g.width - 1),
            (y1 + pad + 1).min(g.height - 1),
        );
        let inside = |i: usize| {
            let (x, y) = (i % w, i / w);
            x >= wx0 && x <= wx1 && y >= wy0 && y <= wy1
        };
        // Boundary: navigable cells next to a removed cell, grouped by original component.
        let mut boundary: std::collections::BTreeMap<u32, Vec<usize>> =
            std::collections::BTreeMap::new();
        for &i in removed {
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            for dy in -1..=1isize {
                for dx in -1..=1isize {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= g.width as isize || ny >= g.height as isize {
                        continue;
                    }
                    let j = (ny as usize) * w + nx as usize;
                    if self.nav[j] {
                        boundary.entry(self.labels[j]).or_default().push(j);
                    }
                }
            }
        }
        // Visited marks over the window only.
        let ww = wx1 - wx0 + 1;
        let local = |i: usize| (i / w - wy0) * ww + (i % w - wx0);
        let mut seen = vec![false; ww * (wy1 - wy0 + 1)];
        for (_, mut cells) in boundary {
            cells.sort_unstable();
            cells.dedup();
            if cells.len() < 2 {
                continue;
            }
            seen.iter_mut().for_each(|v| *v = false);
            let mut stack = vec![cells[0]];
            seen[local(cells[0])] = true;
            while let Some(i) = stack.pop() {
                crate::grid::for_each_move(w, &self.nav, i, |j, _| {
                    if inside(j) && !seen[local(j)] {
                        seen[local(j)] = true;
                        stack.push(j);
                    }
                });
            }
            if !cells.iter().all(|&c| seen[local(c)]) {
                return false;
            }
        }
        true
    }

    fn random_free_point(&self, room: &Room, rng: &mut Rng) -> Option<Point2<f64>> {
        let (lo, hi) = room.polygon.bounds()?;
        for _ in 0..20 {
            let p = Point2::new(
                rng.random_range(lo[0]..=hi[0]),
                rng.random_range(lo[1]..=hi[1]),
            );
            let g = self.occ.geometry;
            let reachable = g
                .cell_of(p)
                .is_some_and(|(x, y)| self.reachable[g.index(x, y)]);
            if reachable && room.polygon.contains(p) && !self.occ.is_occupied(p) {
                return Some(p);
            }
        }
        None
    }

    /// Distance to the nearest occupied cell from `p` along `dir` (unit axis vector), up to
    /// `max_m`: the position of the obstacle face.
    fn wall_along(&self, p: Point2<f64>, dir: [f64; 2], max_m: f64) -> Option<f64> {
        let r = self.occ.geometry.resolution_m;
        let (ix, iy) = self.occ.geometry.cell_of(p)?;
        let c = self.occ.geometry.center(ix, iy);
        let steps = (max_m / r).ceil() as i64;
        for k in 1..=steps {
            let q = Point2::new(c.x + dir[0] * k as f64 * r, c.y + dir[1] * k as f64 * r);
            if self.occ.is_occupied(q) {
                // Face of the occupied cell towards p.
                let face = (k as f64 - 0.5) * r;
                let offset = (p - c).dot(&nalgebra::Vector2::new(dir[0], dir[1]));
                return Some(face - offset);
            }
        }
        None
    }

    fn try_place(&mut self, cat: &Category, room: &Room, rng: &mut Rng) -> Option<WorldObject> {
        let cfg = self.cfg;
        let against = cat.mount == Mount::Wall
            || cfg.against_wall.contains(&cat.name)
            || rng.random::<f64>() < cfg.wall_snap_prob;
        for _ in 0..cfg.max_attempts {
            let size = [
                rng.random_range(cat.size_min_m[0]..=cat.size_max_m[0]),
                rng.random_range(cat.size_min_m[1]..=cat.size_max_m[1]),
            ];
            let size = [
                (size[0] * 100.0).round() / 100.0,
                (size[1] * 100.0).round() / 100.0,
            ];
            let Some(p) = self.random_free_point(room, rng) else {
                continue;
            };
            // `back_shift`: how far the clearance box is pushed away from the wall (half the
            // clearance), so that objects against a wall only keep clearance on the room side.
            let (pos, yaw, toward_wall) = if against {
                let dirs = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];
                let mut best: Option<(f64, usize)> = None;
                for (k, d) in dirs.iter().enumerate() {
                    if let Some(dist) = self.wall_along(p, *d, cfg.wall_search_m)
                        && best.is_none_or(|(b, _)| dist < b)
                    {
                        best = Some((dist, k));
                    }
                }
                let Some((dist, k)) = best else { continue };
                let d = dirs[k];
                // The object's depth axis (its y) points away from the wall.
                let back = dist - cfg.wall_gap_m - size[1] / 2.0;
                let pos = Point2::new(p.x + d[0] * back, p.y + d[1] * back);
                let yaw = d[1].atan2(d[0]) + FRAC_PI_2;
                (pos, wrap_angle(yaw), Some(d))
            } else {
                (
                    p,
                    wrap_angle(rng.random_range(0..4) as f64 * FRAC_PI_2),
                    None,
                )
            };
            let obj = WorldObject {
                id: 0,
                category: cat.name.clone(),
                attributes: Vec::new(),
                position: [round_mm(pos.x), round_mm(pos.y)],
                yaw_rad: yaw,
                size_m: size,
                room: room.name.clone(),
                blocking: cat.blocking,
            };
            let c = cfg.clearance_m;
            let check = match toward_wall {
                Some(d) => Polygon::oriented_box(
                    [
                        obj.position[0] - d[0] * c / 2.0,
                        obj.position[1] - d[1] * c / 2.0,
                    ],
                    [size[0] + 2.0 * c, size[1] + c],
                    obj.yaw_rad,
                ),
                None => Polygon::oriented_box(
                    obj.position,
                    [size[0] + 2.0 * c, size[1] + 2.0 * c],
                    obj.yaw_rad,
                ),
            };
            if self.fits(&obj, cat, room, &check) {
                if !obj.blocking {
                    let (lo, hi) = obj.footprint().bounds().unwrap();
                    self.soft.push((cat.mount, lo, hi));
                }
                return Some(obj);
            }
        }
        None
    }

    fn fits(&self, obj: &WorldObject, cat: &Category, room: &Room, check: &Polygon) -> bool {
        let c = obj.center();
        if !room.polygon.contains(c) {
            return false;
        }
        let fp = obj.footprint();
        if obj.blocking {
            if self
                .doors
                .iter()
                .any(|d| distance_to_box(*d, obj) < self.cfg.door_keepout_m)
            {
                return false;
            }
            // Footprint grown by the clearance must be free of walls and other objects.
            return self.polygon_free(check);
        }
        // Non-blocking: inside free space (wall-mounted ones may touch the wall), and not
        // overlapping other non-blocking objects of the same mount.
        if cat.mount != Mount::Wall && !self.polygon_free(&fp) {
            return false;
        }
        if cat.mount == Mount::Wall && self.occ.is_occupied(c) {
            return false;
        }
        let (lo, hi) = fp.bounds().unwrap();
        !self.soft.iter().any(|(m, a, b)| {
            *m == cat.mount && lo[0] < b[0] && a[0] < hi[0] && lo[1] < b[1] && a[1] < hi[1]
        })
    }

    /// Whether no cell that `fill_polygon` would set for `poly` is occupied (and the polygon
    /// lies inside the grid).
    fn polygon_free(&self, poly: &Polygon) -> bool {
        let g = self.occ.geometry;
        let Some((lo, hi)) = poly.bounds() else {
            return false;
        };
        let Some((x0, y0)) = g.cell_of(Point2::new(lo[0], lo[1])) else {
            return false;
        };
        let Some((x1, y1)) = g.cell_of(Point2::new(hi[0], hi[1])) else {
            return false;
        };
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                if self.occ.occupied[g.index(ix, iy)]
                    && crate::grid::convex_contains(poly, g.center(ix, iy))
                {
                    return false;
                }
            }
        }
        !self.occ.is_occupied(poly.centroid())
    }
}

/// Distance from `p` to the footprint box of `o` (0 inside), metres.
fn distance_to_box(p: Point2<f64>, o: &WorldObject) -> f64 {
    let (s, c) = o.yaw_rad.sin_cos();
    let (dx, dy) = (p.x - o.position[0], p.y - o.position[1]);
    let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
    let ex = (lx.abs() - o.size_m[0] / 2.0).max(0.0);
    let ey = (ly.abs() - o.size_m[1] / 2.0).max(0.0);
    ex.hypot(ey)
}

/// Round every coordinate and size of `world` to the millimetre, so files read back exactly and
/// stay readable (`13.95`, not `13.950000000000001`).
pub fn round_geometry_mm(world: &mut World) {
    let r2 = |p: &mut [f64; 2]| {
        p[0] = round_mm(p[0]);
        p[1] = round_mm(p[1]);
    };
    world
        .obstacles
        .iter_mut()
        .flat_map(|p| p.0.iter_mut())
        .for_each(r2);
    world
        .rooms
        .iter_mut()
        .flat_map(|r| r.polygon.0.iter_mut())
        .for_each(r2);
    world
        .doorways
        .iter_mut()
        .flat_map(|d| d.segment.iter_mut())
        .for_each(r2);
    for o in &mut world.objects {
        r2(&mut o.position);
        r2(&mut o.size_m);
    }
}

fn round_mm(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}
