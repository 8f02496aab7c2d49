//! Occupancy grids, the navigable set, connected components and geodesic distance fields.
//!
//! Grid frame: cell `(ix, iy)` covers `[origin.x + ix·res, origin.x + (ix+1)·res) ×
//! [origin.y + iy·res, …)`; row `iy = 0` is at the bottom (minimum y). Cells are stored row by
//! row, `index = iy·width + ix`.
//!
//! * [`OccupancyGrid`]: a cell is occupied when its centre lies inside an obstacle polygon or a
//!   blocking object's footprint; cells outside the grid count as occupied.
//! * [`NavigableGrid`]: free cells whose centre is farther than `robot_radius_m + res/√2` from the
//!   centre of every occupied cell (so the robot disc clears the occupied cells' squares) (an exact Euclidean distance transform), labelled into
//!   connected components under the same 8-neighbour moves the geodesic uses (a diagonal move
//!   needs both orthogonal neighbours navigable: no corner cutting).
//! * [`GeodesicField`]: shortest-path distance to a goal over the navigable cells, 8-connected
//!   with step costs 1 and √2 cells. It is exact Dijkstra run on a *bucket queue*: with buckets
//!   one cell-length wide (the smallest step), every entry of the current bucket is final, so
//!   no heap is needed and the field costs O(cells).

use crate::model::{Polygon, World};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

/// Parameters of the occupancy grid and its inflation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridConfig {
    /// Cell side, metres. Default 0.05.
    pub resolution_m: f64,
    /// Robot radius used to inflate obstacles, metres. Default 0.18 (the VLN-CE robot).
    pub robot_radius_m: f64,
    /// Free border added around the world's bounds, metres. Default 0.25.
    pub margin_m: f64,
    /// Whether blocking objects are obstacles of the grid (true) or only walls are (false).
    /// Default true.
    pub objects_block: bool,
}

impl Default for GridConfig {
    fn default() -> Self {
        GridConfig {
            resolution_m: 0.05,
            robot_radius_m: 0.18,
            margin_m: 0.25,
            objects_block: true,
        }
    }
}

/// A problem building or querying a grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// A configuration value is out of range.
    #[error("grid config: {field}: {problem}")]
    Config {
        /// The field.
        field: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// The world has no geometry to build a grid over.
    #[error("world is empty: no obstacles, rooms or objects")]
    EmptyWorld,
    /// The grid would be unreasonably large.
    #[error("grid of {width}×{height} cells is too large (limit {limit} cells)")]
    TooLarge {
        /// Cells along x.
        width: usize,
        /// Cells along y.
        height: usize,
        /// Largest allowed cell count.
        limit: usize,
    },
    /// The goal of a geodesic field is not on a navigable cell.
    #[error("goal ({x:.3}, {y:.3}) is not navigable")]
    GoalNotNavigable {
        /// Goal x, metres.
        x: f64,
        /// Goal y, metres.
        y: f64,
    },
}

/// Largest grid built (cells); 64 M cells of 1 byte.
const MAX_CELLS: usize = 64 << 20;

/// The geometry shared by all grids: origin, resolution and size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridGeometry {
    /// World position of the lower-left corner of cell (0, 0), metres.
    pub origin: [f64; 2],
    /// Cell side, metres.
    pub resolution_m: f64,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
}

impl GridGeometry {
    /// Geometry covering `[min, max]` with cells of `resolution_m`.
    pub fn covering(
        min: Point2<f64>,
        max: Point2<f64>,
        resolution_m: f64,
    ) -> Result<GridGeometry, GridError> {
        let width = (((max.x - min.x) / resolution_m).ceil() as usize).max(1);
        let height = (((max.y - min.y) / resolution_m).ceil() as usize).max(1);
        if width.saturating_mul(height) > MAX_CELLS {
            return Err(GridError::TooLarge {
                width,
                height,
                limit: MAX_CELLS,
            });
        }
        Ok(GridGeometry {
            origin: [min.x, min.y],
            resolution_m,
            width,
            height,
        })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// Whether the grid has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Cell containing `p`, if inside the grid.
    pub fn cell_of(&self, p: Point2<f64>) -> Option<(usize, usize)> {
        let fx = (p.x - self.origin[0]) / self.resolution_m;
        let fy = (p.y - self.origin[1]) / self.resolution_m;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (ix, iy) = (fx as usize, fy as usize);
        (ix < self.width && iy < self.height).then_some((ix, iy))
    }

    /// Linear index of cell `(ix, iy)`.
    pub fn index(&self, ix: usize, iy: usize) -> usize {
        iy * self.width + ix
    }

    /// Cell of a linear index.
    pub fn cell(&self, index: usize) -> (usize, usize) {
        (index % self.width, index / self.width)
    }

    /// World position of the centre of cell `(ix, iy)`.
    pub fn center(&self, ix: usize, iy: usize) -> Point2<f64> {
        Point2::new(
            self.origin[0] + (ix as f64 + 0.5) * self.resolution_m,
            self.origin[1] + (iy as f64 + 0.5) * self.resolution_m,
        )
    }
}

/// Occupied / free cells of a world.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Origin, resolution, size.
    pub geometry: GridGeometry,
    /// `true` = occupied, row-major.
    pub occupied: Vec<bool>,
}

impl OccupancyGrid {
    /// Rasterise `world`'s obstacles (and blocking objects, if `config.objects_block`).
    pub fn from_world(world: &World, config: &GridConfig) -> Result<OccupancyGrid, GridError> {
        check_config(config)?;
        let (lo, hi) = world.bounds().ok_or(GridError::EmptyWorld)?;
        let m = config.margin_m;
        let geometry = GridGeometry::covering(
            Point2::new(lo.x - m, lo.y - m),
            Point2::new(hi.x + m, hi.y + m),
            config.resolution_m,
        )?;
        let mut grid = OccupancyGrid {
            geometry,
            occupied: vec![false; geometry.len()],
        };
        for p in &world.obstacles {
            grid.fill_polygon(p);
        }
        if config.objects_block {
            for o in world.objects.iter().filter(|o| o.blocking) {
                grid.fill_polygon(&o.footprint());
            }
        }
        Ok(grid)
    }

    /// A grid of the given geometry with every cell free.
    pub fn empty(geometry: GridGeometry) -> OccupancyGrid {
        OccupancyGrid {
            geometry,
            occupied: vec![false; geometry.len()],
        }
    }

    /// Mark occupied every cell whose centre is inside `poly` (and at least the cell holding
    /// the polygon's centroid, so thin shapes never vanish).
    pub fn fill_polygon(&mut self, poly: &Polygon) {
        let g = self.geometry;
        let Some((lo, hi)) = poly.bounds() else {
            return;
        };
        let r = g.resolution_m;
        let clamp_x = |x: f64| (((x - g.origin[0]) / r).floor().max(0.0) as usize).min(g.width - 1);
        let clamp_y =
            |y: f64| (((y - g.origin[1]) / r).floor().max(0.0) as usize).min(g.height - 1);
        let convex = poly.is_convex();
        for iy in clamp_y(lo[1])..=clamp_y(hi[1]) {
            for ix in clamp_x(lo[0])..=clamp_x(hi[0]) {
                let c = g.center(ix, iy);
                let inside = if convex {
                    convex_contains(poly, c)
                } else {
                    poly.contains(c)
                };
                if inside {
                    self.occupied[g.index(ix, iy)] = true;
                }
            }
        }
        if let Some((ix, iy)) = g.cell_of(poly.centroid()) {
            self.occupied[g.index(ix, iy)] = true;
        }
    }

    /// Whether `p` is in an occupied cell (points outside the grid are occupied).
    pub fn is_occupied(&self, p: Point2<f64>) -> bool {
        self.geometry
            .cell_of(p)
            .is_none_or(|(ix, iy)| self.occupied[self.geometry.index(ix, iy)])
    }

    /// Inflate obstacles by `robot_radius_m` into the navigable grid.
    pub fn inflate(&self, robot_radius_m: f64) -> NavigableGrid {
        let g = self.geometry;
        let d2 = squared_distance_transform(&self.occupied, g.width, g.height);
        let limit_cells = robot_radius_m / g.resolution_m + std::f64::consts::FRAC_1_SQRT_2;
        let limit2 = limit_cells * limit_cells;
        let navigable: Vec<bool> = d2.iter().map(|&d| (d as f64) > limit2).collect();
        let clearance_m = d2
            .iter()
            .map(|&d| ((d as f64).sqrt() * g.resolution_m) as f32)
            .collect();
        NavigableGrid::from_mask(g, navigable, clearance_m)
    }
}

fn check_config(c: &GridConfig) -> Result<(), GridError> {
    if !(c.resolution_m.is_finite() && c.resolution_m > 0.0) {
        return Err(GridError::Config {
            field: "resolution_m",
            problem: format!("must be > 0, got {}", c.resolution_m),
        });
    }
    if !(c.robot_radius_m.is_finite() && c.robot_radius_m >= 0.0) {
        return Err(GridError::Config {
            field: "robot_radius_m",
            problem: format!("must be >= 0, got {}", c.robot_radius_m),
        });
    }
    if !(c.margin_m.is_finite() && c.margin_m >= 0.0) {
        return Err(GridError::Config {
            field: "margin_m",
            problem: format!("must be >= 0, got {}", c.margin_m),
        });
    }
    Ok(())
}

/// Point in a convex polygon of either orientation (boundary counts as inside).
pub(crate) fn convex_contains(poly: &Polygon, p: Point2<f64>) -> bool {
    let n = poly.0.len();
    let mut sign = 0.0f64;
    for i in 0..n {
        let (a, b) = (poly.0[i], poly.0[(i + 1) % n]);
        let cross = (b[0] - a[0]) * (p.y - a[1]) - (b[1] - a[1]) * (p.x - a[0]);
        if cross != 0.0 {
            if sign != 0.0 && cross.signum() != sign {
                return false;
            }
            sign = cross.signum();
        }
    }
    true
}

/// Squared Euclidean distance (in cells², between cell centres) from every cell to the nearest
/// occupied cell; cells outside the grid count as occupied. Felzenszwalb–Huttenlocher, O(n).
pub(crate) fn squared_distance_transform(occupied: &[bool], w: usize, h: usize) -> Vec<f32> {
    const INF: f64 = 1e20;
    // Pad by one ring of occupied cells so the outside counts as an obstacle.
    let (pw, ph) = (w + 2, h + 2);
    let mut f = vec![INF; pw * ph];
    for y in 0..ph {
        for x in 0..pw {
            let border = x == 0 || y == 0 || x == pw - 1 || y == ph - 1;
            if border || occupied[(y - 1) * w + (x - 1)] {
                f[y * pw + x] = 0.0;
            }
        }
    }
    let n = pw.max(ph);
    let (mut col, mut out) = (vec![0.0; n], vec![0.0; n]);
    let (mut v, mut z) = (vec![0usize; n], vec![0.0f64; n + 1]);
    for x in 0..pw {
        for y in 0..ph {
            col[y] = f[y * pw + x];
        }
        edt_1d(&col[..ph], &mut out[..ph], &mut v, &mut z);
        for y in 0..ph {
            f[y * pw + x] = out[y];
        }
    }
    for y in 0..ph {
        col[..pw].copy_from_slice(&f[y * pw..(y + 1) * pw]);
        edt_1d(&col[..pw], &mut out[..pw], &mut v, &mut z);
        f[y * pw..(y + 1) * pw].copy_from_slice(&out[..pw]);
    }
    let mut d = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            d[y * w + x] = f[(y + 1) * pw + (x + 1)] as f32;
        }
    }
    d
}

/// 1-D squared distance transform of the sampled function `f` (lower envelope of parabolas).
fn edt_1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        loop {
            let p = v[k];
            let s =
                ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0 and the new parabola dominates from -inf.
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate().take(n) {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dx = q as f64 - p as f64;
        *dq = dx * dx + f[p];
    }
}

/// The 8 neighbour offsets: 4 orthogonal first, then 4 diagonal.
const NEIGHBOURS: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];

/// Calls `f(neighbour index, step length in cells)` for every allowed move from cell `i` of a
/// `w`-wide grid with mask `nav`. Diagonals need both orthogonal neighbours navigable.
#[inline]
pub(crate) fn for_each_move(w: usize, nav: &[bool], i: usize, mut f: impl FnMut(usize, f64)) {
    // `nav` is `w × h`: the row checks need no division (`y > 0` ⟺ `i ≥ w`, `y + 1 < h` ⟺
    // `i + w < len`).
    let x = i % w;
    let left = x > 0 && nav[i - 1];
    let right = x + 1 < w && nav[i + 1];
    let down = i >= w && nav[i - w];
    let up = i + w < nav.len() && nav[i + w];
    if left {
        f(i - 1, 1.0);
    }
    if right {
        f(i + 1, 1.0);
    }
    if down {
        f(i - w, 1.0);
    }
    if up {
        f(i + w, 1.0);
    }
    const D: f64 = std::f64::consts::SQRT_2;
    if left && down && nav[i - w - 1] {
        f(i - w - 1, D);
    }
    if right && down && nav[i - w + 1] {
        f(i - w + 1, D);
    }
    if left && up && nav[i + w - 1] {
        f(i + w - 1, D);
    }
    if right && up && nav[i + w + 1] {
        f(i + w + 1, D);
    }
}

/// Navigable cells (inflated free space) with connected components.
#[derive(Debug, Clone, PartialEq)]
pub struct NavigableGrid {
    /// Origin, resolution, size.
    pub geometry: GridGeometry,
    navigable: Vec<bool>,
    clearance_m: Vec<f32>,
    component: Vec<u32>,
    component_sizes: Vec<usize>,
}

/// Component label of cells that are not navigable.
const NO_COMPONENT: u32 = u32::MAX;

impl NavigableGrid {
    /// Rasterise and inflate `world` with `config`.
    pub fn from_world(world: &World, config: &GridConfig) -> Result<NavigableGrid, GridError> {
        Ok(OccupancyGrid::from_world(world, config)?.inflate(config.robot_radius_m))
    }

    /// Build from a navigable mask (and clearance per cell, metres), labelling components.
    pub fn from_mask(
        geometry: GridGeometry,
        navigable: Vec<bool>,
        clearance_m: Vec<f32>,
    ) -> NavigableGrid {
        let mut g = NavigableGrid {
            geometry,
            navigable,
            clearance_m,
            component: vec![NO_COMPONENT; geometry.len()],
            component_sizes: Vec::new(),
        };
        g.label_components();
        g
    }

    fn label_components(&mut self) {
        let mut stack = Vec::new();
        for start in 0..self.navigable.len() {
            if !self.navigable[start] || self.component[start] != NO_COMPONENT {
                continue;
            }
            let label = self.component_sizes.len() as u32;
            let mut size = 0;
            self.component[start] = label;
            stack.push(start);
            while let Some(i) = stack.pop() {
                size += 1;
                let comp = &mut self.component;
                for_each_move(self.geometry.width, &self.navigable, i, |j, _| {
                    if comp[j] == NO_COMPONENT {
                        comp[j] = label;
                        stack.push(j);
                    }
                });
            }
            self.component_sizes.push(size);
        }
    }

    /// Whether `p` lies in a navigable cell.
    pub fn is_navigable(&self, p: Point2<f64>) -> bool {
        self.geometry
            .cell_of(p)
            .is_some_and(|(ix, iy)| self.navigable[self.geometry.index(ix, iy)])
    }

    /// Whether cell `(ix, iy)` is navigable (false outside the grid).
    pub fn is_navigable_cell(&self, ix: usize, iy: usize) -> bool {
        ix < self.geometry.width
            && iy < self.geometry.height
            && self.navigable[self.geometry.index(ix, iy)]
    }

    /// Distance from the centre of `p`'s cell to the nearest occupied cell centre, metres
    /// (0 outside the grid).
    pub fn clearance_m(&self, p: Point2<f64>) -> f64 {
        self.geometry.cell_of(p).map_or(0.0, |(ix, iy)| {
            self.clearance_m[self.geometry.index(ix, iy)] as f64
        })
    }

    /// Centre of the navigable cell nearest to `p` (Euclidean, between cell centres), or `None`
    /// when nothing is navigable. Returns the centre of `p`'s own cell when it is navigable.
    pub fn nearest_navigable(&self, p: Point2<f64>) -> Option<Point2<f64>> {
        let g = &self.geometry;
        let r = g.resolution_m;
        // Continuous cell coordinates (may be outside the grid).
        let fx = ((p.x - g.origin[0]) / r).floor() as isize;
        let fy = ((p.y - g.origin[1]) / r).floor() as isize;
        let (w, h) = (g.width as isize, g.height as isize);
        let mut best: Option<(f64, usize)> = None;
        let max_ring = (w.max(h) + fx.abs().max(fy.abs())) as usize + 1;
        for ring in 0..=max_ring {
            // Stop once the ring is farther than the best found.
            if let Some((d2, _)) = best {
                let ring_min = (ring as f64 - 1.0).max(0.0) * r;
                if ring_min * ring_min > d2 {
                    break;
                }
            }
            let ring = ring as isize;
            for dy in -ring..=ring {
                let step = if dy.abs() == ring {
                    1
                } else {
                    (2 * ring).max(1)
                };
                let mut dx = -ring;
                while dx <= ring {
                    let (x, y) = (fx + dx, fy + dy);
                    if x >= 0 && y >= 0 && x < w && y < h {
                        let i = (y * w + x) as usize;
                        if self.navigable[i] {
                            let c = g.center(x as usize, y as usize);
                            let d2 = (c - p).norm_squared();
                            if best.is_none_or(|(b, bi)| d2 < b || (d2 == b && i < bi)) {
                                best = Some((d2, i));
                            }
                        }
                    }
                    dx += step;
                }
            }
        }
        best.map(|(_, i)| {
            let (x, y) = g.cell(i);
            g.center(x, y)
        })
    }

    /// Component label of `p`'s cell (`None` when not navigable).
    pub fn component_of(&self, p: Point2<f64>) -> Option<u32> {
        let (ix, iy) = self.geometry.cell_of(p)?;
        let c = self.component[self.geometry.index(ix, iy)];
        (c != NO_COMPONENT).then_some(c)
    }

    /// Number of connected components of the navigable set.
    pub fn num_components(&self) -> usize {
        self.component_sizes.len()
    }

    /// Cell count of each component, by label.
    pub fn component_sizes(&self) -> &[usize] {
        &self.component_sizes
    }

    /// Label of the largest component (lowest label on ties).
    pub fn largest_component(&self) -> Option<u32> {
        let mut best: Option<(usize, u32)> = None;
        for (l, &s) in self.component_sizes.iter().enumerate() {
            if best.is_none_or(|(b, _)| s > b) {
                best = Some((s, l as u32));
            }
        }
        best.map(|(_, l)| l)
    }

    /// Number of navigable cells.
    pub fn navigable_cells(&self) -> usize {
        self.component_sizes.iter().sum()
    }

    /// Navigable area, m².
    pub fn navigable_area_m2(&self) -> f64 {
        self.navigable_cells() as f64 * self.geometry.resolution_m * self.geometry.resolution_m
    }

    /// Component label of every cell, row-major (`u32::MAX` when not navigable).
    pub fn labels(&self) -> &[u32] {
        &self.component
    }

    /// Raw navigable mask, row-major.
    pub fn mask(&self) -> &[bool] {
        &self.navigable
    }
}

/// Shortest-path distances (metres) from every navigable cell to a goal.
#[derive(Debug, Clone)]
pub struct GeodesicField {
    geometry: GridGeometry,
    /// Distance in cell lengths; `f64::INFINITY` when unreachable or not navigable.
    dist_cells: Vec<f64>,
    goal: Point2<f64>,
}

impl GeodesicField {
    /// Field of distances to `goal`, which must lie in a navigable cell (use
    /// [`NavigableGrid::nearest_navigable`] first for goals on objects or walls).
    pub fn new(grid: &NavigableGrid, goal: Point2<f64>) -> Result<GeodesicField, GridError> {
        let g = grid.geometry;
        let Some((ix, iy)) = g
            .cell_of(goal)
            .filter(|&(x, y)| grid.is_navigable_cell(x, y))
        else {
            return Err(GridError::GoalNotNavigable {
                x: goal.x,
                y: goal.y,
            });
        };
        let offset = (goal - g.center(ix, iy)).norm() / g.resolution_m;
        Ok(Self::from_sources(grid, &[(g.index(ix, iy), offset)], goal))
    }

    /// Multi-source field: every navigable cell within `radius_m` of `goal` (Euclidean) is a
    /// source at distance 0 (e.g. the success region of an episode). Errors when no such cell is
    /// navigable.
    pub fn within_radius(
        grid: &NavigableGrid,
        goal: Point2<f64>,
        radius_m: f64,
    ) -> Result<GeodesicField, GridError> {
        let g = grid.geometry;
        let r = g.resolution_m;
        let mut sources = Vec::new();
        let x0 = (((goal.x - radius_m - g.origin[0]) / r).floor().max(0.0)) as usize;
        let y0 = (((goal.y - radius_m - g.origin[1]) / r).floor().max(0.0)) as usize;
        let x1 = ((((goal.x + radius_m - g.origin[0]) / r).floor().max(0.0)) as usize)
            .min(g.width.saturating_sub(1));
        let y1 = ((((goal.y + radius_m - g.origin[1]) / r).floor().max(0.0)) as usize)
            .min(g.height.saturating_sub(1));
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                if grid.is_navigable_cell(ix, iy) && (g.center(ix, iy) - goal).norm() <= radius_m {
                    sources.push((g.index(ix, iy), 0.0));
                }
            }
        }
        if sources.is_empty() {
            return Err(GridError::GoalNotNavigable {
                x: goal.x,
                y: goal.y,
            });
        }
        Ok(Self::from_sources(grid, &sources, goal))
    }

    /// Dijkstra on a bucket queue from `(cell index, initial distance in cells)` sources.
    fn from_sources(
        grid: &NavigableGrid,
        sources: &[(usize, f64)],
        goal: Point2<f64>,
    ) -> GeodesicField {
        let n = grid.geometry.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut done = vec![false; n];
        // Bucket b holds cells with distance in [b, b+1) cell lengths. Steps are 1 or √2, so a
        // relaxation lands at most 2 buckets ahead: 3 circular buckets suffice.
        const NB: usize = 3;
        let mut buckets: [Vec<usize>; NB] = Default::default();
        let mut pending = 0usize;
        for &(i, d0) in sources {
            if d0 < dist[i] {
                dist[i] = d0;
            }
        }
        let mut base = f64::INFINITY;
        for &(i, _) in sources {
            base = base.min(dist[i].floor());
        }
        let base = if base.is_finite() { base as usize } else { 0 };
        for &(i, _) in sources {
            let b = dist[i].floor() as usize;
            debug_assert!(b < base + NB);
            buckets[b % NB].push(i);
            pending += 1;
        }
        let mut current = base;
        let mut empty_run = 0;
        while pending > 0 && empty_run < NB {
            let slot = current % NB;
            if buckets[slot].is_empty() {
                empty_run += 1;
                current += 1;
                continue;
            }
            empty_run = 0;
            let mut bucket = std::mem::take(&mut buckets[slot]);
            for &i in &bucket {
                pending -= 1;
                // Distances are finite and non-negative here: `as usize` truncates, which is
                // `floor` for them, without the libm call.
                if done[i] || dist[i] as usize != current {
                    continue;
                }
                done[i] = true;
                let di = dist[i];
                for_each_move(grid.geometry.width, &grid.navigable, i, |j, w| {
                    let nd = di + w;
                    if nd < dist[j] {
                        dist[j] = nd;
                        buckets[(nd as usize) % NB].push(j);
                        pending += 1;
                    }
                });
            }
            bucket.clear();
            // Reuse the allocation unless new entries landed in this slot meanwhile.
            if buckets[slot].is_empty() {
                buckets[slot] = bucket;
            }
            current += 1;
        }
        GeodesicField {
            geometry: grid.geometry,
            dist_cells: dist,
            goal,
        }
    }

    /// The goal point.
    pub fn goal(&self) -> Point2<f64> {
        self.goal
    }

    /// Geodesic distance from `p` to the goal, metres: the field at `p`'s cell plus the
    /// straight distance from `p` to that cell's centre. `None` when `p`'s cell is not
    /// navigable or cannot reach the goal.
    pub fn distance_m(&self, p: Point2<f64>) -> Option<f64> {
        let g = &self.geometry;
        let (ix, iy) = g.cell_of(p)?;
        let d = self.dist_cells[g.index(ix, iy)];
        d.is_finite()
            .then(|| d * g.resolution_m + (p - g.center(ix, iy)).norm())
    }

    /// Field value at cell `(ix, iy)` in metres (`None` when unreachable).
    pub fn cell_distance_m(&self, ix: usize, iy: usize) -> Option<f64> {
        let g = &self.geometry;
        if ix >= g.width || iy >= g.height {
            return None;
        }
        let d = self.dist_cells[g.index(ix, iy)];
        d.is_finite().then_some(d * g.resolution_m)
    }

    /// Shortest path from `p` to the goal by steepest descent over the field: `p`, then cell
    /// centres, then the goal itself. `None` when `p` cannot reach the goal.
    pub fn path_from(&self, p: Point2<f64>) -> Option<Vec<Point2<f64>>> {
        let g = &self.geometry;
        let (ix, iy) = g.cell_of(p)?;
        let mut i = g.index(ix, iy);
        if !self.dist_cells[i].is_finite() {
            return None;
        }
        let mut path = vec![p];
        let (w, h) = (g.width as isize, g.height as isize);
        loop {
            let (x, y) = ((i % g.width) as isize, (i / g.width) as isize);
            let mut best = (self.dist_cells[i], i);
            for &(dx, dy) in &NEIGHBOURS {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w || ny >= h {
                    continue;
                }
                let j = (ny * w + nx) as usize;
                // Only moves the field was built with: a finite neighbour whose value is
                // consistent with a step from it (avoids cutting corners through walls).
                let step = if dx != 0 && dy != 0 {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                };
                let dj = self.dist_cells[j];
                if dx != 0 && dy != 0 {
                    let a = self.dist_cells[(y * w + nx) as usize];
                    let b = self.dist_cells[(ny * w + x) as usize];
                    if !(a.is_finite() && b.is_finite()) {
                        continue;
                    }
                }
                if dj.is_finite() && dj + step <= self.dist_cells[i] + 1e-9 && dj < best.0 {
                    best = (dj, j);
                }
            }
            if best.1 == i {
                break;
            }
            i = best.1;
            let (cx, cy) = g.cell(i);
            path.push(g.center(cx, cy));
        }
        path.push(self.goal);
        Some(path)
    }

    /// Grid geometry of the field.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }
}

/// Length of a polyline, metres.
pub fn path_length_m(path: &[Point2<f64>]) -> f64 {
    path.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}
