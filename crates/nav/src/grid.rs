//! The navigable-cell grid every planner in the workspace plans on ([`PlanningGrid`]): the world's
//! occupancy grid inflated by the robot radius, or the planning grid of the sensed map.
//!
//! Frames: cell `(i, j)` covers `[origin + (i, j)·res, origin + (i+1, j+1)·res)` in the world
//! frame (metres); row 0 at `origin_m.y`.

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
pub struct PlanningGrid {
    pub(crate) origin_m: [f64; 2],
    pub(crate) resolution_m: f64,
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) navigable: Vec<bool>,
}

/// A cell index `(column, row)`.
pub type Cell = (usize, usize);

impl PlanningGrid {
    /// A grid from its geometry and row-major navigability (`navigable[row * width + col]`).
    pub fn new(
        origin_m: [f64; 2],
        resolution_m: f64,
        width: usize,
        height: usize,
        navigable: Vec<bool>,
    ) -> Result<PlanningGrid, NavError> {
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
        Ok(PlanningGrid {
            origin_m,
            resolution_m,
            width,
            height,
            navigable,
        })
    }
    /// The world crate's navigable grid (occupancy inflated by the robot radius) as is.
    pub fn from_navigable(grid: &nlslam_world::NavigableGrid) -> Result<PlanningGrid, NavError> {
        let g = &grid.geometry;
        PlanningGrid::new(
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
    ) -> Result<PlanningGrid, NavError> {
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
        PlanningGrid::new(min, resolution_m, w, h, nav)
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
    pub(crate) fn idx(&self, c: Cell) -> usize {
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
    /// [`PlanningGrid::nearest_navigable`] over the cells where `keep` holds (same search, same ties).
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
            if let Some((d, _)) = best
                && (r as f64 - 1.0) * self.resolution_m > d
            {
                break;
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
    pub fn coarsen(&self, factor: usize) -> PlanningGrid {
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
        PlanningGrid {
            origin_m: self.origin_m,
            resolution_m: self.resolution_m * factor as f64,
            width: w,
            height: h,
            navigable: nav,
        }
    }
}

/// Test fixture shared by the module tests: a 4 m × 3 m room at 0.1 m with a wall at
/// x ∈ [2.0, 2.2) from y = 0 to 2.2 m (gap above).
#[cfg(test)]
pub(crate) fn test_room() -> PlanningGrid {
    let (w, h) = (40, 30);
    let mut nav = vec![true; w * h];
    for j in 0..22 {
        for i in 20..22 {
            nav[j * w + i] = false;
        }
    }
    PlanningGrid::new([0.0, 0.0], 0.1, w, h, nav).unwrap()
}
