//! Shortest paths over a [`PlanningGrid`]: the one search of the workspace's navigation layer.
//!
//! **Graph.** Cells are 8-connected. A move between two navigable cells costs one cell size
//! (straight) or √2 cell sizes (diagonal); a diagonal move also needs both cells it passes
//! between navigable (no corner cutting). Costs are integers ([`STRAIGHT`], [`DIAGONAL`]: √2 to
//! 2·10⁻⁸ relative), so every comparison is exact and every tie is broken the same way on every
//! machine: heap ties go to the lowest cell index; a path's next cell is the neighbour with the
//! least move cost plus distance, ties to the one nearer the target (so diagonal moves come
//! first, as the straight line to the target would), then to the first in `NEIGHBOURS` order.
//!
//! **Two searches, one graph.**
//! - [`DistanceField`]: a complete Dijkstra from one target cell (every reachable cell's
//!   distance), for callers that need many distances at once (frontier ranking).
//! - [`Replanner`]: D* Lite (Koenig & Likhachev 2002, the optimised version of their Fig. 4),
//!   rooted at the target and focused on the robot's cell by the octile heuristic. The first
//!   query costs an A* search; later queries repair only what changed: the robot moving (the
//!   `k_m` key offset) and cells whose navigability flipped (the sensed map seeing a wall,
//!   a bump mark), so a robot that walks into the unknown and meets walls replans without
//!   searching again from scratch.
//!
//! Distances are reported in metres (`units × resolution / STRAIGHT`).

use crate::grid::{Cell, PlanningGrid};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::ops::ControlFlow;

/// Cost of a straight move, in search units (one cell size).
pub const STRAIGHT: u32 = 5741;
/// Cost of a diagonal move, in search units (8119 / 5741 = √2 · (1 + 1.6·10⁻⁸)).
pub const DIAGONAL: u32 = 8119;
/// An infinite cost (no edge, or not reached).
const INF: u32 = u32::MAX;

/// Neighbour offsets `(di, dj)`, in the fixed order that breaks ties.
pub(crate) const NEIGHBOURS: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// Search units to metres on `grid`.
fn to_m(units: u32, grid: &PlanningGrid) -> f64 {
    if units == INF {
        f64::INFINITY
    } else {
        f64::from(units) * grid.resolution_m / f64::from(STRAIGHT)
    }
}

impl PlanningGrid {
    /// The moves out of cell index `u`: `(neighbour index, cost)` in [`NEIGHBOURS`] order, the
    /// first `n` entries of the array (none when `u` is blocked). A move needs both ends
    /// navigable, and a diagonal one also both cells it passes between (no corner cutting).
    #[inline]
    pub(crate) fn edges(&self, u: usize) -> ([(usize, u32); 8], usize) {
        let mut out = [(0usize, 0u32); 8];
        let nav = &self.navigable;
        if !nav[u] {
            return (out, 0);
        }
        let w = self.width;
        let (ui, uj) = (u % w, u / w);
        let east = ui + 1 < w && nav[u + 1];
        let west = ui > 0 && nav[u - 1];
        let north = uj + 1 < self.height && nav[u + w];
        let south = uj > 0 && nav[u - w];
        let mut n = 0;
        let mut push = |ok: bool, v: usize, c: u32| {
            if ok {
                out[n] = (v, c);
                n += 1;
            }
        };
        // The order of NEIGHBOURS: (1,0), (-1,0), (0,1), (0,-1), (1,1), (1,-1), (-1,1), (-1,-1).
        push(east, u + 1, STRAIGHT);
        push(west, u.wrapping_sub(1), STRAIGHT);
        push(north, u + w, STRAIGHT);
        push(south, u.wrapping_sub(w), STRAIGHT);
        push(east && north && nav[u + w + 1], u + w + 1, DIAGONAL);
        push(
            east && south && nav[u + 1 - w],
            (u + 1).wrapping_sub(w),
            DIAGONAL,
        );
        push(
            west && north && nav[u + w - 1],
            (u + w).wrapping_sub(1),
            DIAGONAL,
        );
        push(
            west && south && nav[u - w - 1],
            u.wrapping_sub(w + 1),
            DIAGONAL,
        );
        (out, n)
    }

    /// Octile distance between two cell indices, in search units: the exact distance on an
    /// obstacle-free grid, hence an admissible and consistent heuristic.
    #[inline]
    fn octile(&self, a: usize, b: usize) -> u64 {
        let w = self.width;
        let dx = (a % w).abs_diff(b % w) as u64;
        let dy = (a / w).abs_diff(b / w) as u64;
        let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
        u64::from(DIAGONAL) * lo + u64::from(STRAIGHT) * (hi - lo)
    }
}

/// Geodesic distance (m) from every cell to one target cell, over navigable cells (a complete
/// Dijkstra; see the module docs for the graph).
#[derive(Debug, Clone)]
pub struct DistanceField {
    target: Cell,
    width: usize,
    height: usize,
    resolution_m: f64,
    dist: Vec<u32>,
}

impl DistanceField {
    /// Dijkstra from `target` over the navigable cells of `grid`. Unreachable cells (and every
    /// cell, when `target` is not navigable) are at `f64::INFINITY`.
    pub fn compute(grid: &PlanningGrid, target: Cell) -> DistanceField {
        DistanceField::compute_until(grid, target, |_, _| ControlFlow::Continue(()))
    }

    /// [`DistanceField::compute`] that reports each cell as it is settled, in order of distance
    /// (ties by cell index): `visit(cell, distance_m)`. When `visit` returns
    /// `ControlFlow::Break`, the search stops: the cells settled so far (the visited one
    /// included) keep their exact distance, every other cell is at `f64::INFINITY`. A caller
    /// that needs only the nearest cells of some kind, or can bound what farther cells could
    /// give, so pays for the area it needs instead of the whole grid.
    pub fn compute_until(
        grid: &PlanningGrid,
        target: Cell,
        mut visit: impl FnMut(Cell, f64) -> ControlFlow<()>,
    ) -> DistanceField {
        let n = grid.width * grid.height;
        let mut dist = vec![INF; n];
        if grid.is_navigable(target) {
            let mut heap = BinaryHeap::new();
            let t = grid.idx(target);
            dist[t] = 0;
            heap.push(Reverse((0u32, t as u32)));
            let mut settled = vec![false; n];
            let mut stopped = false;
            while let Some(Reverse((d, u))) = heap.pop() {
                let u = u as usize;
                if d > dist[u] || settled[u] {
                    continue;
                }
                settled[u] = true;
                if visit((u % grid.width, u / grid.width), to_m(d, grid)).is_break() {
                    stopped = true;
                    break;
                }
                let (moves, n_moves) = grid.edges(u);
                for &(v, c) in &moves[..n_moves] {
                    let nd = d + c;
                    if nd < dist[v] {
                        dist[v] = nd;
                        heap.push(Reverse((nd, v as u32)));
                    }
                }
            }
            if stopped {
                // Tentative distances are only upper bounds: not reported.
                for (d, s) in dist.iter_mut().zip(&settled) {
                    if !s {
                        *d = INF;
                    }
                }
            }
        }
        DistanceField {
            target,
            width: grid.width,
            height: grid.height,
            resolution_m: grid.resolution_m,
            dist,
        }
    }
    /// The target cell.
    pub fn target(&self) -> Cell {
        self.target
    }
    /// Geodesic distance (m) from a cell to the target (`INFINITY` if unreachable or off the
    /// grid).
    pub fn distance_m(&self, c: Cell) -> f64 {
        if c.0 >= self.width || c.1 >= self.height {
            return f64::INFINITY;
        }
        match self.dist[c.1 * self.width + c.0] {
            INF => f64::INFINITY,
            d => f64::from(d) * self.resolution_m / f64::from(STRAIGHT),
        }
    }
    /// The next cell from `c` along a shortest path (the neighbour minimising move cost plus
    /// distance; on ties the one nearer the target, then the first in [`NEIGHBOURS`] order, as
    /// [`Replanner::next`]); `None` at the target or when `c` is unreachable. `grid` is the grid
    /// the field was computed on.
    pub fn descend(&self, grid: &PlanningGrid, c: Cell) -> Option<Cell> {
        if c.0 >= self.width || c.1 >= self.height {
            return None;
        }
        let u = c.1 * self.width + c.0;
        if self.dist[u] == INF || self.dist[u] == 0 {
            return None;
        }
        let mut best: Option<(u32, u32, usize)> = None;
        let (moves, n_moves) = grid.edges(u);
        for &(v, cost) in &moves[..n_moves] {
            let d = self.dist[v];
            if d == INF {
                continue;
            }
            let total = cost + d;
            if best.is_none_or(|(b, bd, _)| total < b || (total == b && d < bd)) {
                best = Some((total, d, v));
            }
        }
        best.map(|(_, _, v)| (v % self.width, v / self.width))
    }
    /// The shortest path from `c` to the target as cells (`c` first, the target last); empty
    /// when unreachable. `grid` is the grid the field was computed on.
    pub fn path_from(&self, grid: &PlanningGrid, c: Cell) -> Vec<Cell> {
        if !self.distance_m(c).is_finite() {
            return Vec::new();
        }
        let mut path = vec![c];
        let mut cur = c;
        while let Some(n) = self.descend(grid, cur) {
            path.push(n);
            cur = n;
        }
        path
    }
}

/// A D* Lite key: `(min(g, rhs) + h(start, s) + k_m, min(g, rhs))`, then the cell index (the
/// fixed tie order), packed so that integer order is key order.
type Key = u128;

fn pack(k1: u64, k2: u32, cell: usize) -> Key {
    (u128::from(k1) << 64) | (u128::from(k2) << 32) | cell as u128
}

/// Per-cell search state. `stamp` marks the search generation the entry belongs to, so a new
/// search reuses the buffers without clearing them.
#[derive(Debug, Clone, Copy)]
struct Node {
    stamp: u32,
    g: u32,
    rhs: u32,
    /// The key the cell is queued under, or `NOT_QUEUED`.
    queued: Key,
}

const NOT_QUEUED: Key = Key::MAX;

/// D* Lite shortest paths to one target cell from a moving start, repaired incrementally as
/// cells change (see the module docs).
#[derive(Debug, Clone)]
pub struct Replanner {
    target: usize,
    /// The start the keys are computed for (`s_last` of the paper), and its `(column, row)`.
    start: usize,
    start_xy: Cell,
    km: u64,
    stamp: u32,
    nodes: Vec<Node>,
    heap: BinaryHeap<Reverse<Key>>,
    /// Reused buffer of the cells a repair touches.
    scratch: Vec<usize>,
    /// Marks of the cells already in `scratch` (all false between repairs).
    touched: Vec<bool>,
}

impl Replanner {
    /// A new search toward `target` (which must be a navigable cell of `grid` for anything to be
    /// reachable) from `start`.
    pub fn new(grid: &PlanningGrid, target: Cell, start: Cell) -> Replanner {
        let mut r = Replanner {
            target: 0,
            start: 0,
            start_xy: (0, 0),
            km: 0,
            stamp: 0,
            nodes: vec![
                Node {
                    stamp: 0,
                    g: INF,
                    rhs: INF,
                    queued: NOT_QUEUED,
                };
                grid.width * grid.height
            ],
            heap: BinaryHeap::new(),
            scratch: Vec::new(),
            touched: Vec::new(),
        };
        r.restart(grid, target, start);
        r
    }

    /// Starts over toward `target` from `start`, reusing the buffers (the grid must keep its
    /// shape).
    pub fn restart(&mut self, grid: &PlanningGrid, target: Cell, start: Cell) {
        debug_assert_eq!(self.nodes.len(), grid.width * grid.height);
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            // Generation counter wrapped: clear the stamps once.
            self.nodes.iter_mut().for_each(|n| n.stamp = 0);
            self.stamp = 1;
        }
        self.heap.clear();
        self.km = 0;
        self.target = grid.idx(target);
        self.start = grid.idx(start);
        self.start_xy = start;
        let t = self.target;
        if grid.navigable[t] {
            self.node_mut(t).rhs = 0;
            let key = self.key(grid, t);
            self.enqueue(t, key);
        }
    }

    /// The target cell.
    pub fn target(&self, grid: &PlanningGrid) -> Cell {
        (self.target % grid.width, self.target / grid.width)
    }

    #[inline]
    fn node(&self, s: usize) -> Node {
        let n = self.nodes[s];
        if n.stamp == self.stamp {
            n
        } else {
            Node {
                stamp: self.stamp,
                g: INF,
                rhs: INF,
                queued: NOT_QUEUED,
            }
        }
    }

    #[inline]
    fn node_mut(&mut self, s: usize) -> &mut Node {
        let stamp = self.stamp;
        let n = &mut self.nodes[s];
        if n.stamp != stamp {
            *n = Node {
                stamp,
                g: INF,
                rhs: INF,
                queued: NOT_QUEUED,
            };
        }
        n
    }

    fn key(&self, grid: &PlanningGrid, s: usize) -> Key {
        let n = self.node(s);
        let m = n.g.min(n.rhs);
        if m == INF {
            return pack(u64::MAX, INF, s);
        }
        // Octile distance from the start, whose coordinates are kept (one division, not two).
        let w = grid.width;
        let dx = ((s % w).abs_diff(self.start_xy.0)) as u64;
        let dy = ((s / w).abs_diff(self.start_xy.1)) as u64;
        let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
        let h = u64::from(DIAGONAL) * lo + u64::from(STRAIGHT) * (hi - lo);
        pack(u64::from(m) + h + self.km, m, s)
    }

    fn enqueue(&mut self, s: usize, key: Key) {
        self.node_mut(s).queued = key;
        self.heap.push(Reverse(key));
    }

    /// The smallest live key in the queue (stale entries are dropped on the way).
    fn top(&mut self) -> Option<Key> {
        while let Some(&Reverse(k)) = self.heap.peek() {
            let s = (k & 0xFFFF_FFFF) as usize;
            if self.node(s).queued == k {
                return Some(k);
            }
            self.heap.pop();
        }
        None
    }

    /// `min over successors s' of c(s, s') + g(s')`.
    fn best_rhs(&self, grid: &PlanningGrid, s: usize) -> u32 {
        let mut best = INF;
        let (moves, n_moves) = grid.edges(s);
        for &(v, c) in &moves[..n_moves] {
            let g = self.node(v).g;
            if g != INF {
                best = best.min(c + g);
            }
        }
        best
    }

    fn update_vertex(&mut self, grid: &PlanningGrid, s: usize) {
        let n = self.node(s);
        if n.g != n.rhs {
            let key = self.key(grid, s);
            if n.queued != key {
                self.enqueue(s, key);
            }
        } else if n.queued != NOT_QUEUED {
            self.node_mut(s).queued = NOT_QUEUED;
        }
    }

    /// Moves the start to `start` (keys stay lower bounds through `k_m`).
    pub fn set_start(&mut self, grid: &PlanningGrid, start: Cell) {
        let s = grid.idx(start);
        if s != self.start {
            self.km += grid.octile(self.start, s);
            self.start = s;
            self.start_xy = start;
        }
    }

    /// Repairs the search after `cells` changed navigability on `grid` (already applied): every
    /// edge touching them changed, so they and their neighbours get their `rhs` recomputed.
    pub fn cells_changed(&mut self, grid: &PlanningGrid, cells: &[Cell]) {
        let (w, h) = (grid.width, grid.height);
        // The changed cells and their neighbours, each once (changes come in blobs: a wall
        // line and its inflation disc).
        let mut affected = std::mem::take(&mut self.scratch);
        affected.clear();
        for &c in cells {
            if c.0 >= w || c.1 >= h {
                continue;
            }
            for (di, dj) in NEIGHBOURS.iter().chain(&[(0, 0)]) {
                let (Some(i), Some(j)) = (c.0.checked_add_signed(*di), c.1.checked_add_signed(*dj))
                else {
                    continue;
                };
                if i < w && j < h {
                    affected.push(j * w + i);
                }
            }
        }
        // Each touched cell once (marked in a bitmap). The order does not matter: a repair reads
        // only `g` values, which it does not change, and every queue key names its cell.
        if self.touched.len() != w * h {
            self.touched = vec![false; w * h];
        }
        affected.retain(|&s| !std::mem::replace(&mut self.touched[s], true));
        for &s in &affected {
            self.touched[s] = false;
        }
        for &s in &affected {
            if s == self.target {
                if !grid.navigable[s] {
                    // A blocked target reaches nothing.
                    self.node_mut(s).rhs = INF;
                } else if self.node(s).rhs != 0 {
                    self.node_mut(s).rhs = 0;
                }
            } else {
                let rhs = self.best_rhs(grid, s);
                if rhs != self.node(s).rhs {
                    self.node_mut(s).rhs = rhs;
                }
            }
            self.update_vertex(grid, s);
        }
        self.scratch = affected;
    }

    /// Runs the search until the start's distance is exact; returns it in search units
    /// (`None` when the target is unreachable from the start).
    fn compute(&mut self, grid: &PlanningGrid) -> Option<u32> {
        let start = self.start;
        while let Some(top) = self.top() {
            let sn = self.node(start);
            if top >= self.key(grid, start) && sn.rhs == sn.g {
                break;
            }
            let u = (top & 0xFFFF_FFFF) as usize;
            let k_new = self.key(grid, u);
            if top < k_new {
                self.enqueue(u, k_new);
                continue;
            }
            self.heap.pop();
            let n = self.node(u);
            if n.g > n.rhs {
                let g = n.rhs;
                let nm = self.node_mut(u);
                nm.g = g;
                nm.queued = NOT_QUEUED;
                let (moves, n_moves) = grid.edges(u);
                for &(s, c) in &moves[..n_moves] {
                    if s != self.target && c + g < self.node(s).rhs {
                        self.node_mut(s).rhs = c + g;
                        self.update_vertex(grid, s);
                    }
                }
            } else {
                let g_old = n.g;
                self.node_mut(u).g = INF;
                // Under-consistent: u's dependants re-derive their rhs, u itself is re-queued.
                let (moves, n_moves) = grid.edges(u);
                for &(s, c) in &moves[..n_moves] {
                    if s != self.target && g_old != INF && self.node(s).rhs == c + g_old {
                        let rhs = self.best_rhs(grid, s);
                        self.node_mut(s).rhs = rhs;
                    }
                    self.update_vertex(grid, s);
                }
                self.update_vertex(grid, u);
            }
        }
        let g = self.node(start).g;
        (g != INF).then_some(g)
    }

    /// Geodesic distance (m) from the start to the target, searching as far as needed.
    pub fn distance_m(&mut self, grid: &PlanningGrid) -> f64 {
        match self.compute(grid) {
            Some(g) => to_m(g, grid),
            None => f64::INFINITY,
        }
    }

    /// The next cell from `c` along a shortest path (the neighbour minimising move cost plus
    /// its distance; on ties the one nearer the target, then the first in [`NEIGHBOURS`]
    /// order); `None` at the target or when no neighbour is nearer. Exact along the path from the start after [`Replanner::distance_m`].
    pub fn next(&self, grid: &PlanningGrid, c: Cell) -> Option<Cell> {
        let u = grid.idx(c);
        if u == self.target {
            return None;
        }
        let here = self.node(u).g;
        // Ties (equal cost + distance) go to the neighbour nearest the target (the smaller
        // distance: diagonal moves first), then to the first in NEIGHBOURS order.
        let mut best: Option<(u32, u32, usize)> = None;
        let (moves, n_moves) = grid.edges(u);
        for &(v, cost) in &moves[..n_moves] {
            let g = self.node(v).g;
            if g == INF {
                continue;
            }
            let total = cost + g;
            if best.is_none_or(|(b, bg, _)| total < b || (total == b && g < bg)) {
                best = Some((total, g, v));
            }
        }
        best.filter(|&(_, g, _)| g < here)
            .map(|(_, _, v)| (v % grid.width, v / grid.width))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::test_room as room;
    use proptest::prelude::*;

    #[test]
    fn diagonal_cost_is_sqrt2() {
        let r = f64::from(DIAGONAL) / f64::from(STRAIGHT);
        assert!((r - std::f64::consts::SQRT_2).abs() < 1e-7, "{r}");
    }

    #[test]
    fn distance_goes_around_the_wall() {
        let g = room();
        let f = DistanceField::compute(&g, g.cell_of([3.0, 0.5]).unwrap());
        let d = f.distance_m(g.cell_of([1.0, 0.5]).unwrap());
        // Straight line is 2 m; around the wall top (y ≈ 2.25) it is ≈ 2·hypot(1.1,1.75) ≈ 4.1.
        assert!(d > 3.9 && d < 4.8, "{d}");
        let path = f.path_from(&g, g.cell_of([1.0, 0.5]).unwrap());
        assert!(path.iter().all(|c| g.is_navigable(*c)));
        assert_eq!(*path.last().unwrap(), f.target());
        assert!(path.iter().any(|c| g.center(*c)[1] > 2.2));
    }

    #[test]
    fn a_stopped_field_keeps_exact_distances_of_the_settled_cells_only() {
        let g = room();
        let target = g.cell_of([3.0, 0.5]).unwrap();
        let full = DistanceField::compute(&g, target);
        let mut order = Vec::new();
        let part = DistanceField::compute_until(&g, target, |c, d| {
            order.push(d);
            assert_eq!(d, full.distance_m(c));
            if d > 1.5 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        assert!(
            order.windows(2).all(|w| w[0] <= w[1]),
            "settled out of order"
        );
        let (w, h) = g.dims();
        for j in 0..h {
            for i in 0..w {
                let (a, b) = (part.distance_m((i, j)), full.distance_m((i, j)));
                assert!(
                    a == b || (a.is_infinite() && b > 1.5 - 1e-12),
                    "{i},{j}: {a} {b}"
                );
            }
        }
    }

    #[test]
    fn replanner_matches_the_complete_dijkstra_around_a_wall() {
        let g = room();
        let target = g.cell_of([3.0, 0.5]).unwrap();
        let full = DistanceField::compute(&g, target);
        let start = g.cell_of([1.0, 0.5]).unwrap();
        let mut r = Replanner::new(&g, target, start);
        for p in [[1.0, 0.5], [2.9, 0.6], [3.5, 2.0], [0.2, 2.9], [1.5, 1.0]] {
            let c = g.cell_of(p).unwrap();
            r.set_start(&g, c);
            assert_eq!(r.distance_m(&g), full.distance_m(c), "{p:?}");
        }
    }

    /// Walks `r`'s path from `start` and returns its length in metres (INFINITY when it breaks).
    fn walked_length(r: &Replanner, g: &PlanningGrid, start: Cell) -> f64 {
        let target = r.target(g);
        let mut cur = start;
        let mut len = 0u64;
        for _ in 0..g.width * g.height {
            if cur == target {
                return len as f64 * g.resolution_m / f64::from(STRAIGHT);
            }
            let Some(n) = r.next(g, cur) else {
                return f64::INFINITY;
            };
            len += if n.0 != cur.0 && n.1 != cur.1 {
                u64::from(DIAGONAL)
            } else {
                u64::from(STRAIGHT)
            };
            cur = n;
        }
        f64::INFINITY
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// D* Lite repaired after random cell flips and start moves gives the distance of a
        /// complete Dijkstra on the changed grid, and a path of that length.
        #[test]
        fn replanner_after_random_changes_matches_dijkstra(
            seed_cells in proptest::collection::vec(0usize..(24 * 18), 60..140),
            flips in proptest::collection::vec((0usize..(24 * 18), 0usize..(24 * 18)), 1..8),
        ) {
            let (w, h) = (24, 18);
            let mut nav = vec![true; w * h];
            for &k in &seed_cells {
                nav[k] = false;
            }
            let target = (20, 14);
            nav[target.1 * w + target.0] = true;
            let mut g = PlanningGrid::new([0.0, 0.0], 0.1, w, h, nav).unwrap();
            let mut start = (1usize, 1usize);
            g.set_navigable(start, true);
            let mut r = Replanner::new(&g, target, start);
            for (round, &(flip, mv)) in flips.iter().enumerate() {
                let full = DistanceField::compute(&g, target);
                r.set_start(&g, start);
                let d = r.distance_m(&g);
                prop_assert_eq!(d, full.distance_m(start), "round {}", round);
                if d.is_finite() {
                    let walked = walked_length(&r, &g, start);
                    prop_assert!((walked - d).abs() < 1e-9, "walked {} vs {}", walked, d);
                }
                // Flip one cell (never the start or the target) and move the start.
                let c = (flip % w, flip / w);
                if c != target && c != start {
                    let now = !g.is_navigable(c);
                    g.set_navigable(c, now);
                    r.cells_changed(&g, &[c]);
                }
                let m = (mv % w, mv / w);
                if g.is_navigable(m) {
                    start = m;
                }
            }
        }
    }
}
