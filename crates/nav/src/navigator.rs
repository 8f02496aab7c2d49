//! The navigator: from a pose (estimated, or true for the oracle) and a target point to one
//! VLN-CE discrete action. Our analog of the paper's PointNav policy.
//!
//! It plans on a [`NavGrid`] (the world's occupancy grid inflated by the robot radius, possibly
//! coarsened to [`NavigatorConfig::planning_resolution_m`]): a [`DistanceField`] (8-connected
//! Dijkstra, geodesic metres to the target cell, no corner cutting) is computed once per target
//! cell and cached (a few fields, least recently used evicted), so a step costs a walk of a few
//! cells down the field, not a new search. The controller then turns toward the first path point
//! at least [`NavigatorConfig::lookahead_m`] away when the heading error exceeds half a turn step,
//! and goes forward otherwise. After a collision it turns toward the path for
//! [`NavigatorConfig::collision_recovery_turns`] steps before going forward again, and (bump
//! memory) marks the planning cell it ran into as blocked for
//! [`NavigatorConfig::bump_memory_steps`] steps, so that the next plan goes around it: with an
//! *estimated* pose the known map and the robot disagree where the robot actually is, and without
//! this a localisation error of a few decimetres can pin the robot against a wall for good.
//!
//! Frames: poses are `[x_m, y_m, theta_rad]` in the world frame; targets `[x_m, y_m]`.

use crate::sensed_map::{MapChange, SensedMap, SensedMapConfig};
use nlslam_sim::{Action, RangeScan};
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::sync::Arc;

/// Errors building a navigation grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NavError {
    /// Width × height does not match the cell count, or the grid is empty.
    #[error("navigation grid: {width}×{height} cells but {cells} values")]
    Shape {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
        /// Values given.
        cells: usize,
    },
    /// Resolution or origin is not finite and positive.
    #[error("navigation grid: bad {field} ({value})")]
    BadGeometry {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

/// A navigable-cell grid: row-major, row 0 at `origin_m.y`, cell `(i, j)` covers
/// `[origin + (i, j)·res, origin + (i+1, j+1)·res)` in the world frame (metres).
#[derive(Debug, Clone, PartialEq)]
pub struct NavGrid {
    origin_m: [f64; 2],
    resolution_m: f64,
    width: usize,
    height: usize,
    navigable: Vec<bool>,
}

/// A cell index `(column, row)`.
pub type Cell = (usize, usize);

impl NavGrid {
    /// A grid from its geometry and row-major navigability (`navigable[row * width + col]`).
    pub fn new(
        origin_m: [f64; 2],
        resolution_m: f64,
        width: usize,
        height: usize,
        navigable: Vec<bool>,
    ) -> Result<NavGrid, NavError> {
        if width == 0 || height == 0 || navigable.len() != width * height {
            return Err(NavError::Shape {
                width,
                height,
                cells: navigable.len(),
            });
        }
        if !(resolution_m.is_finite() && resolution_m > 0.0) {
            return Err(NavError::BadGeometry {
                field: "resolution_m",
                value: resolution_m,
            });
        }
        for (field, v) in [("origin_m.x", origin_m[0]), ("origin_m.y", origin_m[1])] {
            if !v.is_finite() {
                return Err(NavError::BadGeometry { field, value: v });
            }
        }
        Ok(NavGrid {
            origin_m,
            resolution_m,
            width,
            height,
            navigable,
        })
    }
    /// The world crate's navigable grid (occupancy inflated by the robot radius) as is.
    pub fn from_navigable(grid: &nlslam_world::NavigableGrid) -> Result<NavGrid, NavError> {
        let g = &grid.geometry;
        NavGrid::new(
            g.origin,
            g.resolution_m,
            g.width,
            g.height,
            grid.mask().to_vec(),
        )
    }
    /// Rasterises any simulator geometry over `[min, max]` (world frame, m): a cell is
    /// navigable when a disc of `radius_m` at its centre collides with nothing (the occupancy
    /// grid inflated by the robot radius). Meant for tests and small scenes; worlds come with
    /// their own inflated grid.
    pub fn from_geometry<G: nlslam_sim::Geometry + ?Sized>(
        geometry: &G,
        min: [f64; 2],
        max: [f64; 2],
        resolution_m: f64,
        radius_m: f64,
    ) -> Result<NavGrid, NavError> {
        if !(resolution_m.is_finite() && resolution_m > 0.0) {
            return Err(NavError::BadGeometry {
                field: "resolution_m",
                value: resolution_m,
            });
        }
        let w = ((max[0] - min[0]) / resolution_m).ceil().max(0.0) as usize;
        let h = ((max[1] - min[1]) / resolution_m).ceil().max(0.0) as usize;
        let mut nav = Vec::with_capacity(w * h);
        for j in 0..h {
            for i in 0..w {
                let c = [
                    min[0] + (i as f64 + 0.5) * resolution_m,
                    min[1] + (j as f64 + 0.5) * resolution_m,
                ];
                nav.push(!geometry.disc_collides(c, radius_m));
            }
        }
        NavGrid::new(min, resolution_m, w, h, nav)
    }
    /// Cell size (m).
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }
    /// Columns and rows.
    pub fn dims(&self) -> (usize, usize) {
        (self.width, self.height)
    }
    /// World-frame origin of cell (0, 0)'s corner (m).
    pub fn origin_m(&self) -> [f64; 2] {
        self.origin_m
    }
    fn idx(&self, c: Cell) -> usize {
        c.1 * self.width + c.0
    }
    /// Whether every point of the segment `a`–`b` lies in a navigable cell (sampled every half
    /// cell; the end points included).
    pub fn segment_is_navigable(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let n = (2.0 * len / self.resolution_m).ceil().max(1.0) as usize;
        (0..=n).all(|k| {
            let t = k as f64 / n as f64;
            self.is_navigable_point([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
        })
    }
    /// Whether `p` is within `r_m` of `w`, or, when `w` lies off the navigable cells (inside
    /// furniture or the inflated margin of a wall), within `r_m` of the centre of the navigable
    /// cell nearest to `w` (searched up to `search_m`): "reaching" a point the robot cannot
    /// stand on.
    pub fn within_reach(&self, p: [f64; 2], w: [f64; 2], r_m: f64, search_m: f64) -> bool {
        let d = (w[0] - p[0]).hypot(w[1] - p[1]);
        if d <= r_m {
            return true;
        }
        if self.is_navigable_point(w) {
            return false;
        }
        // Cheap reject before the ring search: the nearest navigable cell centre lies within
        // `search_m` plus a cell diagonal of `w`.
        if d > r_m + search_m + 2.0 * self.resolution_m {
            return false;
        }
        match self.nearest_navigable(w, search_m) {
            Some(c) => {
                let n = self.center(c);
                (n[0] - p[0]).hypot(n[1] - p[1]) <= r_m
            }
            None => false,
        }
    }
    /// Sets a cell's navigability (no-op outside the grid).
    pub(crate) fn set_navigable(&mut self, c: Cell, navigable: bool) {
        if c.0 < self.width && c.1 < self.height {
            let k = self.idx(c);
            self.navigable[k] = navigable;
        }
    }
    /// Whether a cell is navigable (false outside the grid).
    pub fn is_navigable(&self, c: Cell) -> bool {
        c.0 < self.width && c.1 < self.height && self.navigable[self.idx(c)]
    }
    /// The cell holding a world point, if inside the grid.
    pub fn cell_of(&self, p: [f64; 2]) -> Option<Cell> {
        let i = ((p[0] - self.origin_m[0]) / self.resolution_m).floor();
        let j = ((p[1] - self.origin_m[1]) / self.resolution_m).floor();
        if i.is_finite() && j.is_finite() && i >= 0.0 && j >= 0.0 {
            let (i, j) = (i as usize, j as usize);
            if i < self.width && j < self.height {
                return Some((i, j));
            }
        }
        None
    }
    /// The centre of a cell in the world frame (m).
    pub fn center(&self, c: Cell) -> [f64; 2] {
        [
            self.origin_m[0] + (c.0 as f64 + 0.5) * self.resolution_m,
            self.origin_m[1] + (c.1 as f64 + 0.5) * self.resolution_m,
        ]
    }
    /// Whether a world point lies in a navigable cell.
    pub fn is_navigable_point(&self, p: [f64; 2]) -> bool {
        self.cell_of(p).is_some_and(|c| self.is_navigable(c))
    }
    /// The navigable cell whose centre is nearest to `p` (Euclidean), searched in growing square
    /// rings up to `max_radius_m`; `None` when there is none. Points outside the grid are
    /// clamped to its border first. Ties go to the lowest (row, column).
    pub fn nearest_navigable(&self, p: [f64; 2], max_radius_m: f64) -> Option<Cell> {
        self.nearest_matching(p, max_radius_m, |c| self.is_navigable(c))
    }
    /// [`NavGrid::nearest_navigable`] over the cells where `keep` holds (same search, same ties).
    pub fn nearest_matching(
        &self,
        p: [f64; 2],
        max_radius_m: f64,
        keep: impl Fn(Cell) -> bool,
    ) -> Option<Cell> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let clamp = |v: f64, n: usize| v.max(0.0).min(n as f64 - 1.0) as usize;
        let ci = clamp(
            ((p[0] - self.origin_m[0]) / self.resolution_m).floor(),
            self.width,
        );
        let cj = clamp(
            ((p[1] - self.origin_m[1]) / self.resolution_m).floor(),
            self.height,
        );
        let max_r = (max_radius_m / self.resolution_m).ceil().max(0.0) as usize + 1;
        let max_r = max_r.min(self.width.max(self.height));
        let mut best: Option<(f64, Cell)> = None;
        for r in 0..=max_r {
            // Once a hit is found, a ring r is only worth scanning while r·res can beat it.
            if let Some((d, _)) = best {
                if (r as f64 - 1.0) * self.resolution_m > d {
                    break;
                }
            }
            let (i0, i1) = (ci.saturating_sub(r), (ci + r).min(self.width - 1));
            let (j0, j1) = (cj.saturating_sub(r), (cj + r).min(self.height - 1));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let on_ring = i.abs_diff(ci) == r || j.abs_diff(cj) == r;
                    if !on_ring || !keep((i, j)) {
                        continue;
                    }
                    let c = self.center((i, j));
                    let d = ((c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2)).sqrt();
                    if best.is_none_or(|(bd, bc)| d < bd || (d == bd && (j, i) < (bc.1, bc.0))) {
                        best = Some((d, (i, j)));
                    }
                }
            }
        }
        best.filter(|(d, _)| *d <= max_radius_m + self.resolution_m)
            .map(|(_, c)| c)
    }
    /// A coarser grid with cells `factor` times larger: a coarse cell is navigable when every
    /// fine cell it covers is (conservative: no path squeezes through a gap the fine grid lacks).
    pub fn coarsen(&self, factor: usize) -> NavGrid {
        if factor <= 1 {
            return self.clone();
        }
        let w = self.width.div_ceil(factor);
        let h = self.height.div_ceil(factor);
        let mut nav = vec![true; w * h];
        for j in 0..self.height {
            for i in 0..self.width {
                if !self.navigable[j * self.width + i] {
                    nav[(j / factor) * w + i / factor] = false;
                }
            }
        }
        NavGrid {
            origin_m: self.origin_m,
            resolution_m: self.resolution_m * factor as f64,
            width: w,
            height: h,
            navigable: nav,
        }
    }
}

/// Geodesic distance (m) from every cell to one target cell, over navigable cells.
#[derive(Debug, Clone)]
pub struct DistanceField {
    target: Cell,
    width: usize,
    dist_m: Vec<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry(f64, usize);
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on distance, ties by index for determinism.
        o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
    }
}

const NEIGHBOURS: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

impl DistanceField {
    /// Dijkstra from `target` over the navigable cells of `grid` (8-connected; a diagonal move
    /// needs both side cells navigable). Unreachable cells hold `f64::INFINITY`.
    pub fn compute(grid: &NavGrid, target: Cell) -> DistanceField {
        let (w, h) = (grid.width, grid.height);
        let mut dist = vec![f64::INFINITY; w * h];
        if !grid.is_navigable(target) {
            return DistanceField {
                target,
                width: w,
                dist_m: dist,
            };
        }
        let res = grid.resolution_m;
        let diag = res * std::f64::consts::SQRT_2;
        let mut heap = BinaryHeap::new();
        let t = grid.idx(target);
        dist[t] = 0.0;
        heap.push(Entry(0.0, t));
        while let Some(Entry(d, u)) = heap.pop() {
            if d > dist[u] {
                continue;
            }
            let (ui, uj) = ((u % w) as isize, (u / w) as isize);
            for (di, dj) in NEIGHBOURS {
                let (vi, vj) = (ui + di, uj + dj);
                if vi < 0 || vj < 0 || vi >= w as isize || vj >= h as isize {
                    continue;
                }
                let v = vj as usize * w + vi as usize;
                if !grid.navigable[v] {
                    continue;
                }
                let step = if di != 0 && dj != 0 {
                    let a = uj as usize * w + vi as usize;
                    let b = vj as usize * w + ui as usize;
                    if !grid.navigable[a] || !grid.navigable[b] {
                        continue;
                    }
                    diag
                } else {
                    res
                };
                let nd = d + step;
                if nd < dist[v] {
                    dist[v] = nd;
                    heap.push(Entry(nd, v));
                }
            }
        }
        DistanceField {
            target,
            width: w,
            dist_m: dist,
        }
    }
    /// The target cell.
    pub fn target(&self) -> Cell {
        self.target
    }
    /// Geodesic distance (m) from a cell to the target (`INFINITY` if unreachable).
    pub fn distance_m(&self, c: Cell) -> f64 {
        self.dist_m
            .get(c.1 * self.width + c.0)
            .copied()
            .unwrap_or(f64::INFINITY)
    }
    /// The neighbour of `c` with the smallest distance, if it is smaller than `c`'s own.
    pub fn descend(&self, c: Cell) -> Option<Cell> {
        let h = self.dist_m.len() / self.width;
        let mut best = (self.distance_m(c), None);
        for (di, dj) in NEIGHBOURS {
            let (vi, vj) = (c.0 as isize + di, c.1 as isize + dj);
            if vi < 0 || vj < 0 || vi >= self.width as isize || vj >= h as isize {
                continue;
            }
            let v = (vi as usize, vj as usize);
            let d = self.distance_m(v);
            if d < best.0 {
                best = (d, Some(v));
            }
        }
        best.1
    }
    /// The shortest path from `c` to the target as cells (`c` first, the target last); empty
    /// when unreachable.
    pub fn path_from(&self, c: Cell) -> Vec<Cell> {
        if !self.distance_m(c).is_finite() {
            return Vec::new();
        }
        let mut path = vec![c];
        let mut cur = c;
        while let Some(n) = self.descend(cur) {
            path.push(n);
            cur = n;
        }
        path
    }
}

/// A Dijkstra search from the target that is run only as far as needed: a query settles cells
/// in order of distance until the queried cell is settled, and later queries resume the same
/// search. A robot walking down the field only ever asks for cells nearer than where it
/// started, so a field costs the area within the robot's geodesic distance, not the whole map.
#[derive(Debug, Clone)]
struct LazyField {
    target: Cell,
    /// The map version the field was last checked against (sensed map).
    version: u64,
    dist_m: Vec<f64>,
    done: Vec<bool>,
    heap: BinaryHeap<Entry>,
}

impl LazyField {
    fn new(grid: &NavGrid, target: Cell) -> LazyField {
        let n = grid.width * grid.height;
        let mut f = LazyField {
            target,
            version: 0,
            dist_m: vec![f64::INFINITY; n],
            done: vec![false; n],
            heap: BinaryHeap::new(),
        };
        if grid.is_navigable(target) {
            let t = grid.idx(target);
            f.dist_m[t] = 0.0;
            f.heap.push(Entry(0.0, t));
        }
        f
    }

    /// Settles cells until `c` is settled (or the search is exhausted); its distance (m).
    fn distance_m(&mut self, grid: &NavGrid, c: Cell) -> f64 {
        if c.0 >= grid.width || c.1 >= grid.height {
            return f64::INFINITY;
        }
        let ci = grid.idx(c);
        let (w, h) = (grid.width, grid.height);
        let res = grid.resolution_m;
        let diag = res * std::f64::consts::SQRT_2;
        while !self.done[ci] {
            let Some(Entry(d, u)) = self.heap.pop() else {
                break;
            };
            // A cell queued before the map blocked it is never settled.
            if self.done[u] || d > self.dist_m[u] || !grid.navigable[u] {
                continue;
            }
            self.done[u] = true;
            let (ui, uj) = ((u % w) as isize, (u / w) as isize);
            for (di, dj) in NEIGHBOURS {
                let (vi, vj) = (ui + di, uj + dj);
                if vi < 0 || vj < 0 || vi >= w as isize || vj >= h as isize {
                    continue;
                }
                let v = vj as usize * w + vi as usize;
                if !grid.navigable[v] || self.done[v] {
                    continue;
                }
                let step = if di != 0 && dj != 0 {
                    let a = uj as usize * w + vi as usize;
                    let b = vj as usize * w + ui as usize;
                    if !grid.navigable[a] || !grid.navigable[b] {
                        continue;
                    }
                    diag
                } else {
                    res
                };
                let nd = d + step;
                if nd < self.dist_m[v] {
                    self.dist_m[v] = nd;
                    self.heap.push(Entry(nd, v));
                }
            }
        }
        if self.done[ci] {
            self.dist_m[ci]
        } else {
            f64::INFINITY
        }
    }

    /// The settled neighbour of (settled) `c` with the smallest distance below `c`'s. Every
    /// cell nearer than a settled cell is settled, so this is exact.
    fn descend(&self, grid: &NavGrid, c: Cell) -> Option<Cell> {
        let mut best = (self.dist_m[grid.idx(c)], None);
        for (di, dj) in NEIGHBOURS {
            let (vi, vj) = (c.0 as isize + di, c.1 as isize + dj);
            if vi < 0 || vj < 0 || vi >= grid.width as isize || vj >= grid.height as isize {
                continue;
            }
            let v = (vi as usize, vj as usize);
            let k = grid.idx(v);
            if self.done[k] && self.dist_m[k] < best.0 {
                best = (self.dist_m[k], Some(v));
            }
        }
        best.1
    }
}

/// Navigator parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavigatorConfig {
    /// Look-ahead distance along the path (m): the controller steers toward the first path point
    /// at least this far from the robot. Default 0.5 m (two forward steps).
    pub lookahead_m: f64,
    /// The simulator's turn step (degrees); the controller turns when the heading error exceeds
    /// half of it. Must match `sim`'s turn angle. Default 15°.
    pub turn_step_deg: f64,
    /// Distance to the target (m, Euclidean from the pose used) under which the navigator
    /// reports [`NavDecision::Arrived`]. Default 0.25 m (one forward step).
    pub arrive_m: f64,
    /// Cell size of the planning grid (m). The world's navigable grid is coarsened by the
    /// nearest integer factor (conservatively). Default 0.1 m. The oracle navigator always plans
    /// at the world grid's own resolution.
    pub planning_resolution_m: f64,
    /// How many distance fields (one per target cell) to keep. Default 4.
    pub cached_fields: usize,
    /// Turns toward the path after a collision before the next forward move. Default 2.
    pub collision_recovery_turns: usize,
    /// How far (m) to look for a navigable cell when the robot or the target lies in an obstacle
    /// cell. Default 3 m.
    pub snap_radius_m: f64,
    /// The map the planner uses: `sensed` (default: built online from the range scans at the
    /// pose the method uses, see [`crate::SensedMap`]) or `known` (the world's occupancy grid,
    /// the ablation). The oracle navigator always plans on the known map.
    pub map: MapSetting,
    /// The sensed map's parameters.
    pub sensed: SensedMapConfig,
    /// Bump memory: after a collision the planning cell this far ahead of the pose (m; the
    /// forward step that failed) is taken as blocked (with the sensed map: marked occupied).
    /// Default 0.25 m (VLN-CE's forward step).
    pub bump_mark_distance_m: f64,
    /// Bump memory: cells whose centres lie within this radius (m) of that point are blocked
    /// (the robot's own cell never). Default 0.15 m.
    pub bump_mark_radius_m: f64,
    /// How many navigator steps a bump-blocked cell stays blocked on the known map (0 disables
    /// bump memory; with the sensed map a bump is occupancy evidence that later scans may clear,
    /// and 0 disables it too). Default 200.
    pub bump_memory_steps: usize,
}

/// Margin (m) added around the world grid's extent for the sensed map.
const SENSED_MARGIN_M: f64 = 1.0;

/// Which map a method plans on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapSetting {
    /// Built online from the robot's range scans (unknown space traversable by default).
    Sensed,
    /// The world's occupancy grid, known in advance (ablation; the oracle navigator's map).
    Known,
}

impl Default for NavigatorConfig {
    fn default() -> Self {
        NavigatorConfig {
            lookahead_m: 0.5,
            turn_step_deg: 15.0,
            arrive_m: 0.25,
            planning_resolution_m: 0.1,
            cached_fields: 4,
            collision_recovery_turns: 2,
            snap_radius_m: 3.0,
            bump_mark_distance_m: 0.25,
            bump_mark_radius_m: 0.15,
            bump_memory_steps: 200,
            map: MapSetting::Sensed,
            sensed: SensedMapConfig::default(),
        }
    }
}

/// What the navigator decided.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NavDecision {
    /// Take this action (never `Stop`: stopping is the agent's decision).
    Act(Action),
    /// Within [`NavigatorConfig::arrive_m`] of the target.
    Arrived,
    /// No navigable path from the pose to the target.
    Unreachable,
}

/// The geodesic planner + discrete-action controller (see the module docs).
#[derive(Debug, Clone)]
pub struct Navigator {
    /// The planning grid with bump-blocked cells.
    grid: Arc<NavGrid>,
    /// The planning grid as built (bump marks are undone from it).
    base: Arc<NavGrid>,
    /// Bump-blocked cells and the step at which each expires.
    bumps: Vec<(Cell, u64)>,
    /// Calls to [`Navigator::step`] so far.
    steps: u64,
    config: NavigatorConfig,
    /// Most recently used last.
    cache: Vec<LazyField>,
    recovery_left: usize,
    fields_computed: usize,
    /// The sensed map (when planning on it); `grid` is its planning grid.
    sensed: Option<SensedMap>,
    /// Bumped once per map change that flips a cell.
    map_version: u64,
    /// Cells the sensed map opened, with the version at which they opened.
    opened: Vec<(u64, Cell)>,
    /// Whether a cell was blocked since the last path check.
    blocked_since_check: bool,
    /// The anchor (id, pose) of the last scan, which bump marks are stored relative to.
    bump_anchor: (u64, [f64; 3]),
}

impl Navigator {
    /// A planner navigator at `config.planning_resolution_m`: on the sensed map over
    /// `world_grid`'s extent (origin and size only; `config.map = sensed`, the default), or on
    /// `world_grid` itself coarsened (conservatively) to that resolution (`known`).
    pub fn planner(world_grid: &NavGrid, config: NavigatorConfig) -> Navigator {
        let factor = (config.planning_resolution_m / world_grid.resolution_m())
            .round()
            .max(1.0) as usize;
        match config.map {
            MapSetting::Known => Navigator::on_grid(Arc::new(world_grid.coarsen(factor)), config),
            MapSetting::Sensed => {
                // The world grid's extent padded by SENSED_MARGIN_M on every side, so that walls
                // on (or just past) its border are mapped too.
                let (w, h) = world_grid.dims();
                let res = world_grid.resolution_m() * factor as f64;
                let pad = (SENSED_MARGIN_M / res).ceil() as usize;
                let (w, h) = (w.div_ceil(factor) + 2 * pad, h.div_ceil(factor) + 2 * pad);
                let o = world_grid.origin_m();
                let origin = [o[0] - pad as f64 * res, o[1] - pad as f64 * res];
                let extent =
                    NavGrid::new(origin, res, w, h, vec![false; w * h]).expect("valid extent");
                Navigator::sensed(&extent, config)
            }
        }
    }
    /// A navigator on a sensed map over `extent`'s cells (its geometry only), empty until
    /// [`Navigator::observe`] feeds it scans.
    pub fn sensed(extent: &NavGrid, config: NavigatorConfig) -> Navigator {
        let (map, grid) = SensedMap::new(extent, config.sensed.clone());
        let mut nav = Navigator::on_grid(Arc::new(grid), config);
        nav.sensed = Some(map);
        nav
    }
    /// The sensed map, when planning on one.
    pub fn sensed_map(&self) -> Option<&SensedMap> {
        self.sensed.as_ref()
    }
    /// Integrates a range scan taken at `t_world_anchor ⊕ t_anchor_robot` (see
    /// [`SensedMap::integrate`]; `anchor` is a keyframe id). No-op on the known map.
    pub fn observe(
        &mut self,
        anchor: u64,
        t_world_anchor: [f64; 3],
        t_anchor_robot: [f64; 3],
        scan: &RangeScan,
    ) {
        let Some(map) = self.sensed.as_mut() else {
            return;
        };
        self.bump_anchor = (anchor, t_world_anchor);
        let grid = Arc::make_mut(&mut self.grid);
        let change = map.integrate(grid, anchor, t_world_anchor, t_anchor_robot, scan);
        self.note(change);
    }
    /// [`Navigator::observe`] at a pose without keyframes (dead reckoning, or the true pose).
    pub fn observe_at(&mut self, pose: [f64; 3], scan: &RangeScan) {
        self.observe(0, [0.0; 3], pose, scan);
    }
    /// Loop closure: passes the anchors' current estimates to [`SensedMap::relocalise`];
    /// returns whether the map was rebuilt. No-op on the known map.
    pub fn relocalise(&mut self, anchor_pose: impl Fn(u64) -> Option<[f64; 3]>) -> bool {
        let Some(map) = self.sensed.as_mut() else {
            return false;
        };
        let grid = Arc::make_mut(&mut self.grid);
        match map.relocalise(grid, anchor_pose) {
            Some(change) => {
                self.note(change);
                // Everything may have moved: no cached field holds.
                self.cache.clear();
                true
            }
            None => false,
        }
    }
    fn note(&mut self, change: MapChange) {
        if change.is_empty() {
            return;
        }
        self.map_version += 1;
        if !change.blocked.is_empty() {
            self.blocked_since_check = true;
        }
        let v = self.map_version;
        self.opened
            .extend(change.opened.into_iter().map(|c| (v, c)));
    }
    /// Whether cached field `fi` still holds after the map opened cells: an opened cell next to
    /// a settled one may shorten settled distances.
    fn field_is_current(&self, fi: usize) -> bool {
        let f = &self.cache[fi];
        if f.version == self.map_version {
            return true;
        }
        let (w, h) = self.grid.dims();
        let start = self.opened.partition_point(|&(v, _)| v <= f.version);
        self.opened[start..].iter().all(|&(_, c)| {
            NEIGHBOURS.iter().chain(&[(0, 0)]).all(|&(di, dj)| {
                let (i, j) = (c.0 as isize + di, c.1 as isize + dj);
                i < 0
                    || j < 0
                    || i >= w as isize
                    || j >= h as isize
                    || !f.done[j as usize * w + i as usize]
            })
        })
    }
    /// The oracle navigator's planner: the world grid at full resolution (exact shortest paths);
    /// feed it the true pose.
    pub fn oracle(world_grid: &NavGrid, config: NavigatorConfig) -> Navigator {
        Navigator::on_grid(Arc::new(world_grid.clone()), config)
    }
    /// A navigator on a grid used as is.
    pub fn on_grid(grid: Arc<NavGrid>, config: NavigatorConfig) -> Navigator {
        Navigator {
            base: grid.clone(),
            grid,
            bumps: Vec::new(),
            steps: 0,
            config,
            cache: Vec::new(),
            recovery_left: 0,
            fields_computed: 0,
            sensed: None,
            map_version: 0,
            opened: Vec::new(),
            blocked_since_check: false,
            bump_anchor: (0, [0.0; 3]),
        }
    }
    /// The planning grid (with the sensed map: its inflated free-or-unknown cells).
    pub fn grid(&self) -> &NavGrid {
        &self.grid
    }
    /// The planning grid, shared (a holder makes the next map update copy it).
    pub fn grid_arc(&self) -> Arc<NavGrid> {
        self.grid.clone()
    }
    /// How many distance fields were started so far (cache misses).
    pub fn fields_computed(&self) -> usize {
        self.fields_computed
    }
    /// Index in the cache of the (cached or new) field to the navigable cell nearest `target`
    /// (moved to the most-recently-used end); `None` when no navigable cell lies within the
    /// snap radius.
    fn field_to(&mut self, target: [f64; 2]) -> Option<usize> {
        let cell = match self.grid.cell_of(target) {
            Some(c) if self.grid.is_navigable(c) => c,
            _ => self
                .grid
                .nearest_navigable(target, self.config.snap_radius_m)?,
        };
        if let Some(pos) = self.cache.iter().position(|f| f.target == cell) {
            let f = self.cache.remove(pos);
            self.cache.push(f);
            let last = self.cache.len() - 1;
            if self.field_is_current(last) {
                self.cache[last].version = self.map_version;
                return Some(last);
            }
            self.cache.pop();
        }
        if self.cache.len() >= self.config.cached_fields.max(1) {
            self.cache.remove(0);
        }
        let mut field = LazyField::new(&self.grid, cell);
        field.version = self.map_version;
        self.cache.push(field);
        self.fields_computed += 1;
        Some(self.cache.len() - 1)
    }
    /// Geodesic distance (m) from a point to a target on the planning grid (both snapped to
    /// navigable cells); `INFINITY` when unreachable.
    pub fn geodesic_m(&mut self, from: [f64; 2], target: [f64; 2]) -> f64 {
        let Some(fi) = self.field_to(target) else {
            return f64::INFINITY;
        };
        match self.start_cell(from) {
            Some(c) => self.cache[fi].distance_m(&self.grid, c),
            None => f64::INFINITY,
        }
    }
    fn start_cell(&self, p: [f64; 2]) -> Option<Cell> {
        match self.grid.cell_of(p) {
            Some(c) if self.grid.is_navigable(c) => Some(c),
            _ => self.grid.nearest_navigable(p, self.config.snap_radius_m),
        }
    }
    /// The point the controller steers toward: the first cell centre along the shortest path at
    /// least `lookahead_m` from `p` (the target cell's centre when the path is shorter), or the
    /// last path cell before it that `p` sees along a straight navigable segment, so the robot
    /// does not cut a corner into an obstacle (a bump-blocked cell, or a wall corner).
    pub fn lookahead_point(&mut self, p: [f64; 2], target: [f64; 2]) -> Option<[f64; 2]> {
        let mut fi = self.field_to(target)?;
        let mut cur = self.start_cell(p)?;
        if self.blocked_since_check {
            // The map blocked cells since the last check: replan if one lies on the path.
            self.blocked_since_check = false;
            if self.path_is_blocked(fi, cur) {
                self.cache.remove(fi);
                fi = self.field_to(target)?;
                cur = self.start_cell(p)?;
            }
        }
        let grid = self.grid.clone();
        let field = &mut self.cache[fi];
        if !field.distance_m(&grid, cur).is_finite() {
            return None;
        }
        let l2 = self.config.lookahead_m.powi(2);
        let mut last_seen: Option<[f64; 2]> = None;
        loop {
            let c = grid.center(cur);
            if last_seen.is_some() && !grid.segment_is_navigable(p, c) {
                return last_seen;
            }
            if (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2) >= l2 {
                return Some(c);
            }
            last_seen = Some(c);
            match field.descend(&grid, cur) {
                Some(n) => cur = n,
                // At the target cell: steer to the exact target if it is navigable.
                None => {
                    return Some(if grid.is_navigable_point(target) {
                        target
                    } else {
                        c
                    });
                }
            }
        }
    }
    /// Whether the path of cached field `fi` from `c` crosses a cell that is no longer navigable
    /// (settled distances are kept; the walk follows them).
    fn path_is_blocked(&mut self, fi: usize, c: Cell) -> bool {
        let grid = self.grid.clone();
        let field = &mut self.cache[fi];
        if !field.distance_m(&grid, c).is_finite() {
            return false;
        }
        let mut cur = c;
        while let Some(n) = field.descend(&grid, cur) {
            if !grid.is_navigable(n) {
                return true;
            }
            cur = n;
        }
        false
    }
    /// The reach rule of [`NavGrid::within_reach`] on the planning map. On the sensed map only
    /// cells the robot has *seen* free count as places to stand: the unknown inside of a table
    /// is traversable for planning, but a waypoint there is reached beside the table.
    pub fn within_reach(&self, p: [f64; 2], w: [f64; 2], r_m: f64, search_m: f64) -> bool {
        let Some(map) = self.sensed.as_ref() else {
            return self.grid.within_reach(p, w, r_m, search_m);
        };
        let d = (w[0] - p[0]).hypot(w[1] - p[1]);
        if d <= r_m {
            return true;
        }
        let grid = &self.grid;
        let standable =
            |c: Cell| grid.is_navigable(c) && map.state(c) == crate::sensed_map::CellState::Free;
        if grid.cell_of(w).is_some_and(standable) {
            return false;
        }
        if d > r_m + search_m + 2.0 * grid.resolution_m() {
            return false;
        }
        match grid.nearest_matching(w, search_m, standable) {
            Some(c) => {
                let n = grid.center(c);
                (n[0] - p[0]).hypot(n[1] - p[1]) <= r_m
            }
            None => false,
        }
    }
    /// A place to stand when approaching `p` (an object's estimate), searched up to
    /// `max_radius_m`: `p` itself when its cell is navigable, else the nearest navigable cell
    /// centre. On the sensed map only cells seen free count (an object's unseen inside is not a
    /// place to stand), falling back to any navigable cell when none is seen yet.
    pub fn approach_point(&self, p: [f64; 2], max_radius_m: f64) -> Option<[f64; 2]> {
        let grid = &self.grid;
        let Some(map) = self.sensed.as_ref() else {
            if grid.is_navigable_point(p) {
                return Some(p);
            }
            return grid
                .nearest_navigable(p, max_radius_m)
                .map(|c| grid.center(c));
        };
        let standable =
            |c: Cell| grid.is_navigable(c) && map.state(c) == crate::sensed_map::CellState::Free;
        if grid.cell_of(p).is_some_and(standable) {
            return Some(p);
        }
        grid.nearest_matching(p, max_radius_m, standable)
            .or_else(|| grid.nearest_navigable(p, max_radius_m))
            .map(|c| grid.center(c))
    }
    /// Cells currently blocked by bump memory.
    pub fn bumped_cells(&self) -> Vec<Cell> {
        self.bumps.iter().map(|b| b.0).collect()
    }
    /// Blocks the planning cell `bump_mark_distance_m` ahead of `pose` (never the robot's own
    /// cell) and drops the cached fields, which no longer hold.
    fn mark_bump(&mut self, pose: [f64; 3]) {
        if self.config.bump_memory_steps == 0 {
            return;
        }
        let d = self.config.bump_mark_distance_m;
        let ahead = [pose[0] + d * pose[2].cos(), pose[1] + d * pose[2].sin()];
        if let Some(map) = self.sensed.as_mut() {
            let grid = Arc::make_mut(&mut self.grid);
            let change = map.mark_bump(grid, self.bump_anchor.0, self.bump_anchor.1, ahead);
            self.note(change);
            return;
        }
        let own = self.grid.cell_of([pose[0], pose[1]]);
        let res = self.grid.resolution_m;
        let r = self.config.bump_mark_radius_m;
        let reach = (r / res).ceil() as i64 + 1;
        let Some(centre) = self.grid.cell_of(ahead) else {
            return;
        };
        let until = self.steps + self.config.bump_memory_steps as u64;
        let mut marked = Vec::new();
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let (i, j) = (centre.0 as i64 + di, centre.1 as i64 + dj);
                if i < 0 || j < 0 {
                    continue;
                }
                let c = (i as usize, j as usize);
                let m = self.grid.center(c);
                if Some(c) == own
                    || !self.grid.is_navigable(c)
                    || (m[0] - ahead[0]).hypot(m[1] - ahead[1]) > r.max(0.5 * res)
                {
                    continue;
                }
                marked.push(c);
            }
        }
        if marked.is_empty() {
            return;
        }
        let grid = Arc::make_mut(&mut self.grid);
        for &c in &marked {
            grid.set_navigable(c, false);
            self.bumps.push((c, until));
        }
        self.cache.clear();
    }
    /// Restores the cells whose bump memory ran out.
    fn expire_bumps(&mut self) {
        let now = self.steps;
        if !self.bumps.iter().any(|b| b.1 <= now) {
            return;
        }
        let base = self.base.clone();
        let grid = Arc::make_mut(&mut self.grid);
        self.bumps.retain(|&(c, until)| {
            if until <= now {
                grid.set_navigable(c, base.is_navigable(c));
                false
            } else {
                true
            }
        });
        self.cache.clear();
    }
    /// One decision from `pose` (`[x_m, y_m, theta_rad]`, world frame) toward `target`.
    /// `collided` is the bump sensor of the last action.
    pub fn step(&mut self, pose: [f64; 3], target: [f64; 2], collided: bool) -> NavDecision {
        let p = [pose[0], pose[1]];
        self.steps += 1;
        self.expire_bumps();
        if collided {
            self.mark_bump(pose);
        }
        if (target[0] - p[0]).hypot(target[1] - p[1]) <= self.config.arrive_m {
            self.recovery_left = 0;
            return NavDecision::Arrived;
        }
        if collided {
            self.recovery_left = self.config.collision_recovery_turns;
        }
        let Some(aim) = self.lookahead_point(p, target) else {
            return NavDecision::Unreachable;
        };
        let bearing = (aim[1] - p[1]).atan2(aim[0] - p[0]);
        let err = wrap(bearing - pose[2]);
        let half_turn = self.config.turn_step_deg.to_radians() * 0.5;
        let turn = if err > 0.0 {
            Action::TurnLeft
        } else {
            Action::TurnRight
        };
        if self.recovery_left > 0 {
            self.recovery_left -= 1;
            // Turn toward the path; if already aligned, turn left (the blocked direction is
            // ahead, so any turn changes the outcome of the next forward move).
            return NavDecision::Act(if err.abs() > half_turn {
                turn
            } else {
                Action::TurnLeft
            });
        }
        if err.abs() > half_turn {
            NavDecision::Act(turn)
        } else {
            NavDecision::Act(Action::Forward)
        }
    }
}

/// Wraps an angle (rad) to (−π, π].
pub(crate) fn wrap(a: f64) -> f64 {
    use std::f64::consts::PI;
    let mut r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r -= 2.0 * PI;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 4 m × 3 m room at 0.1 m with a wall at x ∈ [2.0, 2.2) from y = 0 to 2.2 m (gap above).
    fn room() -> NavGrid {
        let (w, h) = (40, 30);
        let mut nav = vec![true; w * h];
        for j in 0..22 {
            for i in 20..22 {
                nav[j * w + i] = false;
            }
        }
        NavGrid::new([0.0, 0.0], 0.1, w, h, nav).unwrap()
    }

    #[test]
    fn bad_grids_are_typed_errors() {
        assert!(matches!(
            NavGrid::new([0.0, 0.0], 0.1, 3, 3, vec![true; 8]),
            Err(NavError::Shape { .. })
        ));
        assert!(matches!(
            NavGrid::new([0.0, 0.0], f64::NAN, 1, 1, vec![true]),
            Err(NavError::BadGeometry { .. })
        ));
    }

    #[test]
    fn distance_goes_around_the_wall() {
        let g = room();
        let f = DistanceField::compute(&g, g.cell_of([3.0, 0.5]).unwrap());
        let d = f.distance_m(g.cell_of([1.0, 0.5]).unwrap());
        // Straight line is 2 m; around the wall top (y ≈ 2.25) it is ≈ 2·hypot(1.1,1.75) ≈ 4.1.
        assert!(d > 3.9 && d < 4.8, "{d}");
        let path = f.path_from(g.cell_of([1.0, 0.5]).unwrap());
        assert!(path.iter().all(|c| g.is_navigable(*c)));
        assert_eq!(*path.last().unwrap(), f.target());
        assert!(path.iter().any(|c| g.center(*c)[1] > 2.2));
    }

    #[test]
    fn lazy_field_matches_the_full_dijkstra() {
        let g = room();
        let target = g.cell_of([3.0, 0.5]).unwrap();
        let full = DistanceField::compute(&g, target);
        let mut lazy = LazyField::new(&g, target);
        // Query near cells first (partial search), then far ones (resumed search).
        for p in [[2.9, 0.6], [3.5, 2.0], [1.0, 0.5], [0.2, 2.9], [2.1, 1.0]] {
            let c = g.cell_of(p).unwrap();
            let (a, b) = (lazy.distance_m(&g, c), full.distance_m(c));
            assert!(
                a == b || (a.is_infinite() && b.is_infinite()),
                "{p:?}: {a} vs {b}"
            );
        }
        let c = g.cell_of([1.0, 0.5]).unwrap();
        assert_eq!(lazy.descend(&g, c), full.descend(c));
    }

    #[test]
    fn nearest_navigable_snaps_out_of_the_wall() {
        let g = room();
        let c = g.nearest_navigable([2.06, 1.03], 1.0).unwrap();
        let p = g.center(c);
        assert!(
            (p[0] - 1.95).abs() < 1e-9 && (p[1] - 1.05).abs() < 1e-9,
            "{p:?}"
        );
        let all_blocked = NavGrid::new([0.0, 0.0], 0.1, 2, 2, vec![false; 4]).unwrap();
        assert_eq!(all_blocked.nearest_navigable([0.1, 0.1], 1.0), None);
    }

    #[test]
    fn coarsening_is_conservative() {
        let g = room().coarsen(3);
        assert_eq!(g.dims(), (14, 10));
        assert!(!g.is_navigable_point([2.05, 1.0]));
        assert!(g.is_navigable_point([1.0, 1.0]));
    }

    #[test]
    fn controller_turns_then_goes_forward() {
        let g = room();
        let mut nav = Navigator::oracle(&g, NavigatorConfig::default());
        // Facing +x, target straight behind: turn.
        let d = nav.step([1.0, 1.0, 0.0], [0.2, 1.0], false);
        assert!(matches!(
            d,
            NavDecision::Act(Action::TurnLeft | Action::TurnRight)
        ));
        // Facing the target: forward.
        assert_eq!(
            nav.step([1.0, 1.0, std::f64::consts::PI], [0.2, 1.0], false),
            NavDecision::Act(Action::Forward)
        );
        // Target 45° left: turn left.
        assert_eq!(
            nav.step([1.0, 1.0, 0.0], [1.8, 1.8], false),
            NavDecision::Act(Action::TurnLeft)
        );
        assert_eq!(
            nav.step([1.0, 1.0, 0.0], [1.1, 1.1], false),
            NavDecision::Arrived
        );
        // One field per target cell, reused.
        assert_eq!(nav.fields_computed(), 2);
    }

    /// Closed-loop with exact kinematics: the controller reaches a target behind the wall.
    #[test]
    fn closed_loop_reaches_target_behind_wall() {
        let g = room();
        for mut nav in [
            Navigator::oracle(&g, NavigatorConfig::default()),
            Navigator::planner(
                &g,
                NavigatorConfig {
                    planning_resolution_m: 0.2,
                    map: MapSetting::Known,
                    ..Default::default()
                },
            ),
        ] {
            let mut pose = [1.0, 0.5, 0.0];
            let target = [3.0, 0.5];
            let mut steps = 0;
            loop {
                match nav.step(pose, target, false) {
                    NavDecision::Arrived => break,
                    NavDecision::Unreachable => panic!("unreachable"),
                    NavDecision::Act(a) => match a {
                        Action::Forward => {
                            let n = [
                                pose[0] + 0.25 * pose[2].cos(),
                                pose[1] + 0.25 * pose[2].sin(),
                            ];
                            assert!(g.is_navigable_point(n), "drove into the wall at {n:?}");
                            pose = [n[0], n[1], pose[2]];
                        }
                        Action::TurnLeft => pose[2] = wrap(pose[2] + 15f64.to_radians()),
                        Action::TurnRight => pose[2] = wrap(pose[2] - 15f64.to_radians()),
                        Action::Stop => unreachable!(),
                    },
                }
                steps += 1;
                assert!(steps < 200, "too many steps");
            }
            assert!(nav.fields_computed() == 1);
        }
    }

    #[test]
    fn unreachable_target_is_reported() {
        // Two rooms split by a full wall.
        let (w, h) = (20, 10);
        let mut navv = vec![true; w * h];
        for j in 0..h {
            navv[j * w + 10] = false;
        }
        let g = NavGrid::new([0.0, 0.0], 0.1, w, h, navv).unwrap();
        let mut nav = Navigator::oracle(&g, NavigatorConfig::default());
        assert_eq!(
            nav.step([0.5, 0.5, 0.0], [1.5, 0.5], false),
            NavDecision::Unreachable
        );
        assert!(nav.geodesic_m([0.5, 0.5], [1.5, 0.5]).is_infinite());
    }

    #[test]
    fn collision_triggers_recovery_turns() {
        let g = room();
        // Recovery turns alone (bump memory would also re-plan around the spot).
        let cfg = NavigatorConfig {
            bump_memory_steps: 0,
            ..NavigatorConfig::default()
        };
        let mut nav = Navigator::oracle(&g, cfg.clone());
        let a = nav.step([1.0, 1.0, 0.0], [1.9, 1.0], true);
        assert!(matches!(a, NavDecision::Act(Action::TurnLeft)));
        let b = nav.step([1.0, 1.0, 0.0], [1.9, 1.0], false);
        assert!(matches!(b, NavDecision::Act(Action::TurnLeft)));
        let c = nav.step([1.0, 1.0, 0.0], [1.9, 1.0], false);
        assert_eq!(c, NavDecision::Act(Action::Forward));
    }

    #[test]
    fn bump_memory_blocks_the_cell_ahead_then_forgets_it() {
        let g = room();
        let cfg = NavigatorConfig {
            collision_recovery_turns: 0,
            bump_memory_steps: 5,
            ..NavigatorConfig::default()
        };
        let mut nav = Navigator::oracle(&g, cfg);
        let pose = [1.0, 1.0, 0.0];
        assert_eq!(
            nav.step(pose, [1.6, 1.0], false),
            NavDecision::Act(Action::Forward)
        );
        // Bumped going forward: the cell 0.25 m ahead is blocked, the plan goes around it.
        let blocked = g.cell_of([1.25, 1.0]).unwrap();
        let a = nav.step(pose, [1.6, 1.0], true);
        assert!(nav.bumped_cells().contains(&blocked));
        assert!(!nav.grid().is_navigable(blocked));
        assert!(
            matches!(a, NavDecision::Act(Action::TurnLeft | Action::TurnRight)),
            "{a:?} {:?} {:?}",
            nav.bumped_cells(),
            nav.lookahead_point([1.0, 1.0], [1.6, 1.0])
        );
        // The robot's own cell is never blocked.
        nav.step([1.0, 1.0, std::f64::consts::PI], [1.6, 1.0], true);
        assert!(nav.grid().is_navigable(g.cell_of([1.0, 1.0]).unwrap()));
        for _ in 0..5 {
            nav.step(pose, [1.6, 1.0], false);
        }
        assert!(nav.bumped_cells().is_empty());
        assert_eq!(nav.grid(), &g);
        // Disabled: nothing is marked.
        let mut off = Navigator::oracle(
            &g,
            NavigatorConfig {
                bump_memory_steps: 0,
                ..NavigatorConfig::default()
            },
        );
        off.step(pose, [1.6, 1.0], true);
        assert!(off.bumped_cells().is_empty());
    }
}
