//! The map an exploring robot builds: which cells it has seen, a VLFM-style value map,
//! frontiers and geodesic distances to them. The map holds no free space of its own: every call
//! that needs navigability takes the grid it is built over ([`PlanningGrid`], the known grid or the
//! navigator's sensed planning grid) by reference, so a caller that shares the navigator's grid
//! never keeps it alive across the navigator's next map update (which would copy the grid).
//!
//! **View.** Each step the robot looks along its heading: rays fanned over the field of view
//! (at most [`RAY_SPACING_CELLS`] cells apart at full range, so each cell of the cone is reached
//! by at least one ray unless it is hidden) are traced cell by cell with the exact grid traversal
//! of Amanatides & Woo (1987), up to the view range, and stopped by the first non-navigable cell
//! (which is seen, but gets no value). Every cell a ray crosses is marked seen. With the sensed
//! map, "seen" is taken from the map itself instead ([`ExplorationMap::seen_from`]).
//!
//! **Value map** (VLFM, Yokoyama et al. 2023, §IV-B): each step the robot scores what it sees
//! against the current target (here: the best text similarity between the target phrase and the
//! detections in view, in place of BLIP-2's image–text cosine) and writes that score into every
//! cell of its view cone that a ray reaches (cell centre within the range and the field of view),
//! **once per view**, weighted by a confidence `c = cos²(φ / (fov/2) · π/2)` that is 1 on the
//! optical axis and 0 at the edge of the view, φ being the angle off axis of the ray passing
//! nearest the cell's centre (within half a ray spacing of the centre's own bearing). Cells fuse
//! old and new values as VLFM does: `v ← (c_old v_old + c v)/(c_old + c)`,
//! `c_old ← (c_old² + c²)/(c_old + c)`.

use crate::common::ViewConfig;
use nlslam_geometry::Pose2;
use nlslam_nav::{Cell, DistanceField, PlanningGrid, SensedMap};
use std::f64::consts::PI;

/// A frontier: a connected group of seen free cells that border unseen free cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Frontier {
    /// The cell of the group nearest its centroid, as a goal position (world frame, metres).
    pub goal_m: [f64; 2],
    /// The goal cell's `(column, row)`.
    pub cell: (usize, usize),
    /// Number of cells in the group.
    pub size: usize,
    /// Mean value-map score over the group's cells (the value VLFM ranks frontiers by).
    pub value: f64,
}

/// Seen cells and the value map over the cells of a [`PlanningGrid`] (same origin, cell size and
/// dimensions; the grid itself is passed to the calls that need it).
#[derive(Debug, Clone)]
pub struct ExplorationMap {
    origin_m: [f64; 2],
    resolution_m: f64,
    width: usize,
    height: usize,
    seen: Vec<bool>,
    value: Vec<f64>,
    confidence: Vec<f64>,
    fan: Fan,
    scratch: ViewScratch,
}

/// The view's rays relative to the heading, kept while the view and the cell size stay the same.
#[derive(Debug, Clone, Default)]
struct Fan {
    /// What the rays were made for: `(fov_deg, range_m, resolution_m)`.
    made_for: (f64, f64, f64),
    /// Per ray, from the right edge of the view to the left: `(cos φ, sin φ, confidence)`.
    rays: Vec<(f64, f64, f64)>,
}

impl Fan {
    /// Rays over the field of view, neighbouring rays at most one cell apart at full range
    /// (so a ray passes within half a ray spacing of the bearing of any cell centre in view, and
    /// through the cell's inscribed disc, which spans at least `1/r` rad at `r` cells).
    fn update(&mut self, view: &ViewConfig, resolution_m: f64) {
        let key = (view.fov_deg, view.range_m, resolution_m);
        if key == self.made_for && !self.rays.is_empty() {
            return;
        }
        let half = view.fov_deg.to_radians() / 2.0;
        let range_cells = view.range_m / resolution_m;
        let n = (2.0 * half * range_cells).ceil().max(1.0) as usize + 1;
        self.rays = (0..n)
            .map(|r| {
                let phi = -half + 2.0 * half * r as f64 / (n - 1) as f64;
                let conf = (phi / half * PI / 2.0).cos().powi(2);
                (phi.cos(), phi.sin(), conf)
            })
            .collect();
        self.made_for = key;
    }
}

/// Per-view bookkeeping: the cells the current view's rays reached, and for each the ray that
/// passed nearest its centre.
#[derive(Debug, Clone)]
struct ViewScratch {
    /// The current view's number; a cell was reached by it when its stamp equals it.
    view: u32,
    stamp: Vec<u32>,
    /// Per cell: distance from its centre to the nearest ray so far (cells), that ray's
    /// confidence.
    nearest: Vec<(f64, f64)>,
    /// Cells reached by the current view, in the order first reached.
    reached: Vec<usize>,
}

impl ViewScratch {
    fn new(n: usize) -> Self {
        ViewScratch {
            view: 0,
            stamp: vec![0; n],
            nearest: vec![(0.0, 0.0); n],
            reached: Vec::new(),
        }
    }

    /// Starts a new view.
    fn begin(&mut self) {
        self.reached.clear();
        self.view = self.view.wrapping_add(1);
        if self.view == 0 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.view = 1;
        }
    }

    /// A ray with confidence `conf` passed `offset` cells from the centre of cell `k`.
    fn offer(&mut self, k: usize, offset: f64, conf: f64) {
        if self.stamp[k] != self.view {
            self.stamp[k] = self.view;
            self.nearest[k] = (offset, conf);
            self.reached.push(k);
        } else if offset < self.nearest[k].0 {
            self.nearest[k] = (offset, conf);
        }
    }
}

/// One axis of the grid traversal of a ray from `p` (cells, in cell `cell`) with direction
/// component `d`: the cell step, the ray length between two boundary crossings on this axis and
/// the ray length to the first one (cells; infinite when the ray runs parallel to the axis).
fn traversal_axis(p: f64, cell: f64, d: f64) -> (i64, f64, f64) {
    if d > 0.0 {
        (1, 1.0 / d, (cell + 1.0 - p) / d)
    } else if d < 0.0 {
        (-1, -1.0 / d, (cell - p) / d)
    } else {
        (0, f64::INFINITY, f64::INFINITY)
    }
}

const NEIGHBOURS_8: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

impl ExplorationMap {
    /// Nothing seen yet, over the cells of `space` (its origin, cell size and dimensions).
    pub fn new(space: &PlanningGrid) -> Self {
        let (width, height) = space.dims();
        let n = width * height;
        ExplorationMap {
            origin_m: space.origin_m(),
            resolution_m: space.resolution_m(),
            width,
            height,
            seen: vec![false; n],
            value: vec![0.0; n],
            confidence: vec![0.0; n],
            fan: Fan::default(),
            scratch: ViewScratch::new(n),
        }
    }

    /// Whether `space` has this map's cells (same origin, cell size and dimensions).
    pub fn fits(&self, space: &PlanningGrid) -> bool {
        space.dims() == (self.width, self.height)
            && space.origin_m() == self.origin_m
            && space.resolution_m() == self.resolution_m
    }

    /// Takes "seen" from a sensed map: a cell is seen when the map holds evidence about it
    /// (free or occupied), so frontiers are the sensed map's own (free cells next to unknown
    /// ones). The sensed map must have this map's cells.
    pub fn seen_from(&mut self, map: &SensedMap) {
        for (s, known) in self.seen.iter_mut().zip(map.known_cells()) {
            *s = known;
        }
    }

    /// Whether a cell has been seen (false outside the map).
    pub fn is_seen(&self, cell: Cell) -> bool {
        self.index(cell).is_some_and(|k| self.seen[k])
    }

    /// Number of seen cells.
    pub fn seen_count(&self) -> usize {
        self.seen.iter().filter(|&&s| s).count()
    }

    /// The value-map score of a cell (0 where nothing was written, and outside the map).
    pub fn value(&self, cell: Cell) -> f64 {
        self.index(cell).map_or(0.0, |k| self.value[k])
    }

    /// Forget the value map (a new target is searched for); seen cells are kept.
    pub fn reset_values(&mut self) {
        self.value.iter_mut().for_each(|v| *v = 0.0);
        self.confidence.iter_mut().for_each(|c| *c = 0.0);
    }

    /// Mark what the robot sees from `pose` = `[x_m, y_m, theta_rad]` (world frame) over the
    /// free space `space`, and write `score` into the value map over the view cone (see the
    /// module docs). When `space` does not have this map's cells the map starts over on it
    /// (nothing seen, no values). Returns the number of newly seen cells (0 from a pose that is
    /// not finite or lies outside the map).
    pub fn observe(
        &mut self,
        space: &PlanningGrid,
        pose: Pose2,
        view: &ViewConfig,
        score: f64,
    ) -> usize {
        if !self.fits(space) {
            *self = ExplorationMap::new(space);
        }
        if !pose.is_finite() {
            return 0;
        }
        let res = self.resolution_m;
        let (w, h) = (self.width as i64, self.height as i64);
        // The pose in cells from the grid origin, and its cell.
        let px = (pose.x_m - self.origin_m[0]) / res;
        let py = (pose.y_m - self.origin_m[1]) / res;
        let (ci, cj) = (px.floor(), py.floor());
        if ci < 0.0 || cj < 0.0 || ci >= w as f64 || cj >= h as f64 {
            return 0;
        }
        let range = view.range_m / res;
        self.fan.update(view, res);
        self.scratch.begin();
        let mut newly = 0;
        let own = cj as usize * self.width + ci as usize;
        newly += usize::from(!self.seen[own]);
        self.seen[own] = true;
        let (sin_h, cos_h) = pose.theta_rad.sin_cos();
        for &(cos_r, sin_r, conf) in &self.fan.rays {
            // The ray's direction in the world frame.
            let c = cos_h * cos_r - sin_h * sin_r;
            let s = sin_h * cos_r + cos_h * sin_r;
            let (di, dt_i, mut t_i) = traversal_axis(px, ci, c);
            let (dj, dt_j, mut t_j) = traversal_axis(py, cj, s);
            let (mut i, mut j) = (ci as i64, cj as i64);
            // Invariant: cell (i, j) lies in the grid and the ray enters it within range.
            loop {
                let k = (j * w + i) as usize;
                if !self.seen[k] {
                    self.seen[k] = true;
                    newly += 1;
                }
                if !space.is_navigable((i as usize, j as usize)) {
                    break;
                }
                let (dx, dy) = (i as f64 + 0.5 - px, j as f64 + 0.5 - py);
                if dx * dx + dy * dy <= range * range {
                    self.scratch.offer(k, (dx * s - dy * c).abs(), conf);
                }
                let t = if t_i < t_j {
                    i += di;
                    let t = t_i;
                    t_i += dt_i;
                    t
                } else {
                    j += dj;
                    let t = t_j;
                    t_j += dt_j;
                    t
                };
                if t > range || i < 0 || j < 0 || i >= w || j >= h {
                    break;
                }
            }
        }
        // One fusion per reached cell whose centre lies in the field of view.
        let half = view.fov_deg.to_radians() / 2.0;
        let cos_half = half.cos();
        for &k in &self.scratch.reached {
            let (i, j) = (k % self.width, k / self.width);
            let (dx, dy) = (i as f64 + 0.5 - px, j as f64 + 0.5 - py);
            let along = dx * cos_h + dy * sin_h;
            if half < PI && along < (dx * dx + dy * dy).sqrt() * cos_half {
                continue;
            }
            let conf = self.scratch.nearest[k].1;
            let c_old = self.confidence[k];
            if c_old + conf > 0.0 {
                self.value[k] = (c_old * self.value[k] + conf * score) / (c_old + conf);
                self.confidence[k] = (c_old * c_old + conf * conf) / (c_old + conf);
            }
        }
        newly
    }

    fn index(&self, cell: Cell) -> Option<usize> {
        (cell.0 < self.width && cell.1 < self.height).then(|| cell.1 * self.width + cell.0)
    }

    fn neighbour(&self, cell: Cell, di: i64, dj: i64) -> Option<Cell> {
        let i = cell.0 as i64 + di;
        let j = cell.1 as i64 + dj;
        (i >= 0 && j >= 0 && (i as usize) < self.width && (j as usize) < self.height)
            .then_some((i as usize, j as usize))
    }

    /// The frontier cells over `space`: seen navigable cells with a navigable unseen
    /// 4-neighbour (row-major mask).
    fn frontier_mask(&self, space: &PlanningGrid) -> Vec<bool> {
        let (w, h) = (self.width, self.height);
        let open = |i: usize, j: usize| space.is_navigable((i, j)) && !self.seen[j * w + i];
        let mut mask = vec![false; w * h];
        for j in 0..h {
            for i in 0..w {
                let k = j * w + i;
                if !self.seen[k] || !space.is_navigable((i, j)) {
                    continue;
                }
                mask[k] = (i + 1 < w && open(i + 1, j))
                    || (i > 0 && open(i - 1, j))
                    || (j + 1 < h && open(i, j + 1))
                    || (j > 0 && open(i, j - 1));
            }
        }
        mask
    }

    /// Frontier groups (8-connected) of at least `min_cells` cells over the free space `space`,
    /// in row-major order of their first cell (deterministic); none when `space` does not have
    /// this map's cells.
    pub fn frontiers(&self, space: &PlanningGrid, min_cells: usize) -> Vec<Frontier> {
        if !self.fits(space) {
            return Vec::new();
        }
        let (w, h) = (self.width, self.height);
        let mut frontier = self.frontier_mask(space);
        let mut out = Vec::new();
        let mut group = Vec::new();
        for si in 0..w * h {
            // A frontier cell is taken off the mask when its group reaches it.
            if !frontier[si] {
                continue;
            }
            frontier[si] = false;
            group.clear();
            group.push((si % w, si / w));
            let mut head = 0;
            while head < group.len() {
                let c = group[head];
                head += 1;
                for &(di, dj) in &NEIGHBOURS_8 {
                    if let Some(n) = self.neighbour(c, di, dj) {
                        let ni = n.1 * w + n.0;
                        if frontier[ni] {
                            frontier[ni] = false;
                            group.push(n);
                        }
                    }
                }
            }
            if group.len() < min_cells {
                continue;
            }
            let n = group.len() as f64;
            let cx = group.iter().map(|c| c.0 as f64).sum::<f64>() / n;
            let cy = group.iter().map(|c| c.1 as f64).sum::<f64>() / n;
            let mut best = group[0];
            let mut best_d = f64::INFINITY;
            for &c in &group {
                let d = (c.0 as f64 - cx).powi(2) + (c.1 as f64 - cy).powi(2);
                if d < best_d {
                    best_d = d;
                    best = c;
                }
            }
            let value = group.iter().map(|&c| self.value(c)).sum::<f64>() / n;
            out.push(Frontier {
                goal_m: space.center(best),
                cell: best,
                size: group.len(),
                value,
            });
        }
        out
    }
}

/// Geodesic distances (metres, 8-connected moves over navigable cells, the nav crate's
/// [`DistanceField`]) from the robot to the frontier cells it ranks, searched only as far as
/// the ranking needs (see [`FrontierDistances::for_ranking`]).
#[derive(Debug, Clone, Default)]
pub struct FrontierDistances {
    fields_computed: usize,
    cells_settled: u64,
}

impl FrontierDistances {
    /// Nothing computed yet.
    pub fn new() -> Self {
        FrontierDistances::default()
    }

    /// Distances (m) over the navigable cells of `space` from the cell of `from_m` (snapped to
    /// the nearest navigable cell within `snap_radius_m` when it is not navigable, as an
    /// estimated pose near a wall may be) to `targets[i]`, for a ranking that scores target `i`
    /// as `upper[i] − cost_per_m · distance` and takes the best. The search settles cells in
    /// order of distance and stops once no target left could score as high as the best one
    /// found (or every target is settled): a target not reached by then is `None`, exactly as
    /// an unreachable one, and could not have won. So the best target and its distance are
    /// those of a complete search, at the cost of the area within the winner's reach.
    pub fn for_ranking(
        &mut self,
        space: &PlanningGrid,
        from_m: [f64; 2],
        snap_radius_m: f64,
        targets: &[Cell],
        upper: &[f64],
        cost_per_m: f64,
    ) -> Vec<Option<f64>> {
        assert_eq!(targets.len(), upper.len(), "one upper bound per target");
        let mut out = vec![None; targets.len()];
        let start = match space.cell_of(from_m) {
            Some(c) if space.is_navigable(c) => Some(c),
            _ => space.nearest_navigable(from_m, snap_radius_m),
        };
        let Some(start) = start else {
            return out;
        };
        self.fields_computed += 1;
        // Targets by cell, and in decreasing order of their best possible score.
        let mut by_cell: std::collections::BTreeMap<Cell, Vec<usize>> = Default::default();
        for (i, &c) in targets.iter().enumerate() {
            by_cell.entry(c).or_default().push(i);
        }
        let mut order: Vec<usize> = (0..targets.len()).collect();
        order.sort_by(|&a, &b| upper[b].total_cmp(&upper[a]).then(a.cmp(&b)));
        let mut next = 0;
        let mut best = f64::NEG_INFINITY;
        let mut settled = 0u64;
        let cost = cost_per_m.max(0.0);
        DistanceField::compute_until(space, start, |c, d| {
            settled += 1;
            if let Some(ids) = by_cell.get(&c) {
                for &i in ids {
                    out[i] = Some(d);
                    best = best.max(upper[i] - cost * d);
                }
            }
            while next < order.len() && out[order[next]].is_some() {
                next += 1;
            }
            if next == order.len() || upper[order[next]] - cost * d < best {
                std::ops::ControlFlow::Break(())
            } else {
                std::ops::ControlFlow::Continue(())
            }
        });
        self.cells_settled += settled;
        out
    }

    /// Searches run so far (one per ranking with a start cell).
    pub fn fields_computed(&self) -> usize {
        self.fields_computed
    }

    /// Cells settled by those searches, in all.
    pub fn cells_settled(&self) -> u64 {
        self.cells_settled
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 m × 4 m corridor at 0.1 m, walls on the border, a wall across x = 5 m with a door.
    fn corridor() -> PlanningGrid {
        let (w, h) = (100, 40);
        let mut free = vec![true; w * h];
        for j in 0..h {
            for i in 0..w {
                let border = i == 0 || j == 0 || i == w - 1 || j == h - 1;
                let wall = i == 50 && !(18..22).contains(&j);
                if border || wall {
                    free[j * w + i] = false;
                }
            }
        }
        PlanningGrid::new([0.0, 0.0], 0.1, w, h, free).unwrap()
    }

    /// An open 12 m × 12 m square at 0.1 m (no obstacle).
    fn open() -> PlanningGrid {
        PlanningGrid::new([-6.0, -6.0], 0.1, 120, 120, vec![true; 120 * 120]).unwrap()
    }

    fn view(range_m: f64, fov_deg: f64) -> ViewConfig {
        ViewConfig { range_m, fov_deg }
    }

    /// Bearing (rad, off the heading) and distance (m) of a cell centre from a pose.
    fn bearing(space: &PlanningGrid, pose: Pose2, c: Cell) -> (f64, f64) {
        let m = space.center(c);
        let (dx, dy) = (m[0] - pose.x_m, m[1] - pose.y_m);
        let b = nlslam_geometry::wrap_angle(dy.atan2(dx) - pose.theta_rad);
        (b, dx.hypot(dy))
    }

    #[test]
    fn observation_stops_at_walls_and_frontiers_appear() {
        let space = corridor();
        let mut m = ExplorationMap::new(&space);
        let v = view(8.0, 60.0);
        let newly = m.observe(&space, Pose2::new(2.0, 2.0, 0.0), &v, 0.5);
        assert!(newly > 100);
        // Behind the robot: unseen. Ahead before the wall: seen. Behind the wall off the door: unseen.
        assert!(!m.is_seen((5, 20)));
        assert!(m.is_seen((40, 20)));
        assert!(!m.is_seen((60, 5)));
        assert!(m.value((40, 20)) > 0.49);
        let f = m.frontiers(&space, 3);
        assert!(!f.is_empty());
        for fr in &f {
            assert!(space.is_navigable(fr.cell) && m.is_seen(fr.cell));
        }
        // A second observation with a different score fuses towards it.
        m.observe(&space, Pose2::new(2.0, 2.0, 0.0), &v, 1.0);
        let v = m.value((40, 20));
        assert!(v > 0.7 && v < 1.0, "{v}");
    }

    #[test]
    fn every_cell_centre_in_view_gets_the_confidence_of_its_bearing() {
        let space = open();
        for (pose, fov) in [
            ([0.03, -0.02, 0.3], 90.0),
            ([0.51, 0.27, -2.0], 90.0),
            ([0.0, 0.0, 1.0], 60.0),
            ([0.12, 0.05, 0.0], 360.0),
        ] {
            let pose = Pose2::from(pose);
            let v = view(5.0, fov);
            let half = f64::to_radians(fov) / 2.0;
            let mut m = ExplorationMap::new(&space);
            m.observe(&space, pose, &v, 1.0);
            let (w, h) = space.dims();
            for j in 0..h {
                for i in 0..w {
                    let (b, d) = bearing(&space, pose, (i, j));
                    let k = j * w + i;
                    // Cells whose centre is clearly inside the view are written with the
                    // confidence of a bearing within half a ray spacing (1/range rad) of their
                    // own, cells clearly outside are not. cos²(kφ) with k = π/fov changes by
                    // at most k per radian.
                    if d < 4.95 && b.abs() < half - 1e-6 && d > 0.1 {
                        let want = (b / half * PI / 2.0).cos().powi(2);
                        let got = m.confidence[k];
                        let tolerance = (PI / (2.0 * half)) * 0.5 / 50.0 + 1e-9;
                        assert!(
                            (got - want).abs() <= tolerance,
                            "pose {pose:?} fov {fov}: cell {i},{j} conf {got}, bearing gives {want}"
                        );
                        if want > 1e-9 {
                            assert_eq!(m.value[k], 1.0, "cell {i},{j}");
                        }
                    } else if d > 5.05 || b.abs() > half + 0.01 {
                        assert_eq!(m.confidence[k], 0.0, "pose {pose:?}: cell {i},{j} outside");
                    }
                }
            }
        }
    }

    #[test]
    fn each_view_writes_a_cell_once() {
        // Two views from the same pose with scores 1 and 0 carry the same confidence per cell,
        // so every written cell lands exactly halfway; several writes per view (one per ray
        // crossing the cell, as rays crowd near the robot) would not.
        let space = open();
        let mut m = ExplorationMap::new(&space);
        let pose = Pose2::new(0.04, 0.07, 0.4);
        let v = view(5.0, 90.0);
        m.observe(&space, pose, &v, 1.0);
        m.observe(&space, pose, &v, 0.0);
        let mut written = 0;
        for (k, &c) in m.confidence.iter().enumerate() {
            if c > 1e-6 {
                written += 1;
                assert!((m.value[k] - 0.5).abs() < 1e-12, "cell {k}: {}", m.value[k]);
            }
        }
        assert!(written > 1000, "{written}");
    }

    #[test]
    fn a_grid_of_another_shape_starts_the_map_over() {
        let space = corridor();
        let mut m = ExplorationMap::new(&space);
        m.observe(&space, Pose2::new(2.0, 2.0, 0.0), &view(8.0, 60.0), 0.5);
        assert!(m.seen_count() > 100);
        let other = open();
        assert!(!m.fits(&other));
        assert!(m.frontiers(&other, 1).is_empty());
        m.observe(&other, Pose2::new(-5.0, -5.0, PI), &view(8.0, 60.0), 0.5);
        assert!(m.fits(&other));
        // (40, 20) was seen on the corridor; on the new grid it lies behind the robot.
        assert!(!m.is_seen((40, 20)));
    }

    #[test]
    fn geodesic_goes_around_the_wall() {
        let space = corridor();
        let mut g = FrontierDistances::new();
        // Equal bounds and no distance cost: every target is searched for.
        let d = g.for_ranking(
            &space,
            [2.05, 0.55],
            1.0,
            &[(80, 5), (50, 5)],
            &[0.0, 0.0],
            0.0,
        );
        // Straight line is 6 m; through the door at y≈2 it is longer.
        let d0 = d[0].unwrap();
        assert!(d0 > 7.0 && d0 < 9.5, "{d0}");
        assert_eq!(d[1], None, "a wall cell is unreachable");
    }

    /// The bounded search picks the same best target, at the same distance, as scoring every
    /// target on a complete field, and settles fewer cells when a near target wins.
    #[test]
    fn ranking_search_stops_early_and_keeps_the_winner() {
        let space = corridor();
        let targets = [(30, 5), (80, 30), (10, 35), (95, 5), (45, 20)];
        let full = DistanceField::compute(&space, space.cell_of([2.05, 0.55]).unwrap());
        for (upper, cost) in [
            ([0.5, 0.9, 0.2, 0.1, 0.3], 0.05),
            ([0.0, 0.0, 0.0, 0.0, 0.0], 0.05),
            ([0.1, 2.0, 0.1, 0.1, 0.1], 0.05),
            ([0.3, 0.3, 0.3, 0.3, 0.3], 0.0),
            ([1.0, 0.1, 0.1, 0.1, 0.1], 0.05),
        ] {
            let mut g = FrontierDistances::new();
            let d = g.for_ranking(&space, [2.05, 0.55], 1.0, &targets, &upper, cost);
            let argmax = |dist: &dyn Fn(usize) -> Option<f64>| {
                let mut best: Option<(f64, usize)> = None;
                for (i, u) in upper.iter().enumerate() {
                    if let Some(d) = dist(i) {
                        let s = u - cost * d;
                        if best.is_none_or(|(b, _)| s > b) {
                            best = Some((s, i));
                        }
                    }
                }
                best
            };
            let complete = argmax(&|i| Some(full.distance_m(targets[i])).filter(|d| d.is_finite()));
            let bounded = argmax(&|i| d[i]);
            assert_eq!(bounded, complete, "{upper:?} {cost}");
            if upper[0] == 1.0 {
                // The near target wins by far: the search stops once it is settled (about 1 m
                // away), long before the corridor's 3,600 free cells.
                assert!(g.cells_settled() < 600, "{}", g.cells_settled());
            }
        }
    }
}
