//! The map an exploring robot builds: which cells it has seen (from its estimated pose, with the
//! known free space for line of sight), a VLFM-style value map, frontiers and geodesic distances.
//!
//! **Value map** (VLFM, Yokoyama et al. 2023, §IV-B): each step the robot scores what it sees
//! against the current target (here: the best text similarity between the target phrase and the
//! detections in view, in place of BLIP-2's image–text cosine) and writes that score into every
//! cell of its view cone, weighted by a confidence `c = cos²(φ / (fov/2) · π/2)` that is 1 on the
//! optical axis and 0 at the edge of the view (φ = angle off axis). Cells fuse old and new values
//! as VLFM does: `v ← (c_old v_old + c v)/(c_old + c)`, `c_old ← (c_old² + c²)/(c_old + c)`.

use crate::common::ViewConfig;
use nlslam_nav::{Cell, CellState, DistanceField, NavGrid, SensedMap};
use std::f64::consts::PI;
use std::sync::Arc;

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

/// Seen cells and the value map over a [`NavGrid`].
#[derive(Debug, Clone)]
pub struct ExplorationMap {
    space: Arc<NavGrid>,
    seen: Vec<bool>,
    value: Vec<f64>,
    confidence: Vec<f64>,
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
    /// Nothing seen yet.
    pub fn new(space: Arc<NavGrid>) -> Self {
        let (w, h) = space.dims();
        let n = w * h;
        ExplorationMap {
            space,
            seen: vec![false; n],
            value: vec![0.0; n],
            confidence: vec![0.0; n],
        }
    }

    /// Moves the map onto a new free space (the navigator's sensed planning grid, refreshed each
    /// step). The value map and seen cells are kept when the grid keeps its shape, else reset.
    pub fn set_space(&mut self, space: Arc<NavGrid>) {
        if space.dims() != self.space.dims() || space.origin_m() != self.space.origin_m() {
            *self = ExplorationMap::new(space);
        } else {
            self.space = space;
        }
    }

    /// Takes "seen" from a sensed map: a cell is seen when the map holds evidence about it
    /// (free or occupied), so frontiers are the sensed map's own (free cells next to unknown
    /// ones). The map must share this map's grid.
    pub fn seen_from(&mut self, map: &SensedMap) {
        let (w, h) = self.space.dims();
        for j in 0..h {
            for i in 0..w {
                self.seen[j * w + i] = map.state((i, j)) != CellState::Unknown;
            }
        }
    }

    /// The free space this map is built over.
    pub fn space(&self) -> &NavGrid {
        &self.space
    }

    /// Whether a cell has been seen.
    pub fn is_seen(&self, cell: (usize, usize)) -> bool {
        self.seen[self.index(cell)]
    }

    /// Number of seen cells.
    pub fn seen_count(&self) -> usize {
        self.seen.iter().filter(|&&s| s).count()
    }

    /// The value-map score of a cell (0 where nothing was written).
    pub fn value(&self, cell: (usize, usize)) -> f64 {
        self.value[self.index(cell)]
    }

    /// Forget the value map (a new target is searched for); seen cells are kept.
    pub fn reset_values(&mut self) {
        self.value.iter_mut().for_each(|v| *v = 0.0);
        self.confidence.iter_mut().for_each(|c| *c = 0.0);
    }

    /// Mark what the robot sees from `pose` = `[x_m, y_m, theta_rad]` (rays over the field of
    /// view, stopped by occupied cells, which are marked seen too) and write `score` into the
    /// value map over the view cone. Returns the number of newly seen cells.
    pub fn observe(&mut self, pose: [f64; 3], view: &ViewConfig, score: f64) -> usize {
        let res = self.space.resolution_m();
        let half = view.fov_deg.to_radians() / 2.0;
        // Rays spaced so that neighbouring rays are at most half a cell apart at full range.
        let n_rays = ((2.0 * half * view.range_m) / (0.5 * res)).ceil().max(1.0) as usize + 1;
        let step = 0.5 * res;
        let n_steps = (view.range_m / step).ceil() as usize;
        let mut newly = 0;
        let mut last = usize::MAX;
        if let Some(c) = self.space.cell_of([pose[0], pose[1]]) {
            let k = self.index(c);
            newly += usize::from(!self.seen[k]);
            self.seen[k] = true;
        }
        for r in 0..n_rays {
            let phi = if n_rays == 1 {
                0.0
            } else {
                -half + 2.0 * half * r as f64 / (n_rays - 1) as f64
            };
            let conf = (phi / half * PI / 2.0).cos().powi(2);
            let (s, c) = (pose[2] + phi).sin_cos();
            for k in 1..=n_steps {
                let d = k as f64 * step;
                let Some(cell) = self.space.cell_of([pose[0] + d * c, pose[1] + d * s]) else {
                    break;
                };
                let idx = self.index(cell);
                if !self.seen[idx] {
                    self.seen[idx] = true;
                    newly += 1;
                }
                if !self.space.is_navigable(cell) {
                    break;
                }
                if idx == last {
                    continue;
                }
                last = idx;
                let c_old = self.confidence[idx];
                if c_old + conf > 0.0 {
                    self.value[idx] = (c_old * self.value[idx] + conf * score) / (c_old + conf);
                    self.confidence[idx] = (c_old * c_old + conf * conf) / (c_old + conf);
                }
            }
        }
        newly
    }

    fn index(&self, cell: Cell) -> usize {
        cell.1 * self.space.dims().0 + cell.0
    }

    fn neighbour(&self, cell: (usize, usize), di: i64, dj: i64) -> Option<(usize, usize)> {
        let i = cell.0 as i64 + di;
        let j = cell.1 as i64 + dj;
        let (w, h) = self.space.dims();
        (i >= 0 && j >= 0 && (i as usize) < w && (j as usize) < h)
            .then_some((i as usize, j as usize))
    }

    fn is_frontier_cell(&self, cell: (usize, usize)) -> bool {
        if !self.is_seen(cell) || !self.space.is_navigable(cell) {
            return false;
        }
        NEIGHBOURS_8[..4].iter().any(|&(di, dj)| {
            self.neighbour(cell, di, dj)
                .is_some_and(|n| self.space.is_navigable(n) && !self.is_seen(n))
        })
    }

    /// Frontier groups (8-connected) of at least `min_cells` cells, in row-major order of their
    /// first cell (deterministic).
    pub fn frontiers(&self, min_cells: usize) -> Vec<Frontier> {
        let (w, h) = self.space.dims();
        let mut visited = vec![false; w * h];
        let mut out = Vec::new();
        for j in 0..h {
            for i in 0..w {
                let start = (i, j);
                let si = self.index(start);
                if visited[si] || !self.is_frontier_cell(start) {
                    continue;
                }
                visited[si] = true;
                let mut group = vec![start];
                let mut head = 0;
                while head < group.len() {
                    let c = group[head];
                    head += 1;
                    for &(di, dj) in &NEIGHBOURS_8 {
                        if let Some(n) = self.neighbour(c, di, dj) {
                            let ni = self.index(n);
                            if !visited[ni] && self.is_frontier_cell(n) {
                                visited[ni] = true;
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
                    goal_m: self.space.center(best),
                    cell: best,
                    size: group.len(),
                    value,
                });
            }
        }
        out
    }

    /// Geodesic distances (metres, 8-connected moves over navigable cells, the agent crate's
    /// [`DistanceField`]) from the cell of `from_m` (snapped to the nearest navigable cell within
    /// `snap_radius_m` when it is not navigable, as an estimated pose near a wall may be) to each
    /// of `targets`; `None` where unreachable.
    pub fn geodesic_distances(
        &self,
        from_m: [f64; 2],
        snap_radius_m: f64,
        targets: &[Cell],
    ) -> Vec<Option<f64>> {
        let start = match self.space.cell_of(from_m) {
            Some(c) if self.space.is_navigable(c) => Some(c),
            _ => self.space.nearest_navigable(from_m, snap_radius_m),
        };
        let Some(start) = start else {
            return vec![None; targets.len()];
        };
        let field = DistanceField::compute(&self.space, start);
        targets
            .iter()
            .map(|&c| Some(field.distance_m(c)).filter(|d| d.is_finite()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 m × 4 m corridor at 0.1 m, walls on the border, a wall across x = 5 m with a door.
    fn corridor() -> Arc<NavGrid> {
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
        Arc::new(NavGrid::new([0.0, 0.0], 0.1, w, h, free).unwrap())
    }

    #[test]
    fn observation_stops_at_walls_and_frontiers_appear() {
        let mut m = ExplorationMap::new(corridor());
        let view = ViewConfig {
            range_m: 8.0,
            fov_deg: 60.0,
        };
        let newly = m.observe([2.0, 2.0, 0.0], &view, 0.5);
        assert!(newly > 100);
        // Behind the robot: unseen. Ahead before the wall: seen. Behind the wall off the door: unseen.
        assert!(!m.is_seen((5, 20)));
        assert!(m.is_seen((40, 20)));
        assert!(!m.is_seen((60, 5)));
        assert!(m.value((40, 20)) > 0.49);
        let f = m.frontiers(3);
        assert!(!f.is_empty());
        for fr in &f {
            assert!(m.space().is_navigable(fr.cell) && m.is_seen(fr.cell));
        }
        // A second observation with a different score fuses towards it.
        m.observe([2.0, 2.0, 0.0], &view, 1.0);
        let v = m.value((40, 20));
        assert!(v > 0.7 && v < 1.0, "{v}");
    }

    #[test]
    fn geodesic_goes_around_the_wall() {
        let m = ExplorationMap::new(corridor());
        let d = m.geodesic_distances([2.05, 0.55], 1.0, &[(80, 5), (50, 5)]);
        // Straight line is 6 m; through the door at y≈2 it is longer.
        let d0 = d[0].unwrap();
        assert!(d0 > 7.0 && d0 < 9.5, "{d0}");
        assert_eq!(d[1], None, "a wall cell is unreachable");
    }
}
