//! A small grid world implementing [`NavWorld`], for tests and examples that must not depend on
//! the world files: axis-aligned wall rectangles and objects (blocking ones as discs), an
//! inflated navigability grid, ray-marched line of sight and an 8-connected Dijkstra field.

use crate::nav::{DistanceToSource, NavWorld};
use crate::route::Point;
use nlslam_world::WorldObject;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// A grid world. Cells are `cell_m` wide; the origin is at `(0, 0)`.
#[derive(Debug, Clone)]
pub struct SyntheticWorld {
    name: String,
    cell_m: f64,
    nx: usize,
    ny: usize,
    /// Walls, not inflated (blocks sight).
    wall: Vec<bool>,
    /// Walls and blocking objects inflated by the robot radius (blocks motion).
    blocked: Vec<bool>,
    objects: Vec<WorldObject>,
}

impl SyntheticWorld {
    /// An empty `width_m × height_m` world with a border wall, cells of `cell_m`.
    pub fn new(name: &str, width_m: f64, height_m: f64, cell_m: f64) -> Self {
        let nx = (width_m / cell_m).round() as usize;
        let ny = (height_m / cell_m).round() as usize;
        let mut w = SyntheticWorld {
            name: name.into(),
            cell_m,
            nx,
            ny,
            wall: vec![false; nx * ny],
            blocked: vec![false; nx * ny],
            objects: Vec::new(),
        };
        w.add_wall([0.0, 0.0], [width_m, cell_m]);
        w.add_wall([0.0, height_m - cell_m], [width_m, height_m]);
        w.add_wall([0.0, 0.0], [cell_m, height_m]);
        w.add_wall([width_m - cell_m, 0.0], [width_m, height_m]);
        w
    }

    /// Add a wall rectangle `[min, max]`, metres.
    pub fn add_wall(&mut self, min: Point, max: Point) {
        for j in 0..self.ny {
            for i in 0..self.nx {
                let c = self.centre(i, j);
                if c[0] >= min[0] && c[0] <= max[0] && c[1] >= min[1] && c[1] <= max[1] {
                    self.wall[j * self.nx + i] = true;
                }
            }
        }
    }

    /// Add an object (blocking ones block motion and sight as a disc of half their smaller
    /// extent; its `room` is not read).
    pub fn add_object(&mut self, o: WorldObject) {
        self.objects.push(o);
    }

    /// Recompute the motion grid: walls and blocking objects inflated by `robot_radius_m`.
    pub fn inflate(&mut self, robot_radius_m: f64) {
        for j in 0..self.ny {
            for i in 0..self.nx {
                let c = self.centre(i, j);
                let r = (robot_radius_m / self.cell_m).ceil() as isize;
                let mut b = false;
                'outer: for dj in -r..=r {
                    for di in -r..=r {
                        let (ii, jj) = (i as isize + di, j as isize + dj);
                        if ii < 0 || jj < 0 || ii >= self.nx as isize || jj >= self.ny as isize {
                            continue;
                        }
                        let q = self.centre(ii as usize, jj as usize);
                        if self.wall[jj as usize * self.nx + ii as usize]
                            && (q[0] - c[0]).hypot(q[1] - c[1])
                                <= robot_radius_m + 0.5 * self.cell_m
                        {
                            b = true;
                            break 'outer;
                        }
                    }
                }
                for o in &self.objects {
                    if o.blocking {
                        let r = 0.5 * o.size_m[0].min(o.size_m[1]) + robot_radius_m;
                        if (o.position[0] - c[0]).hypot(o.position[1] - c[1]) <= r {
                            b = true;
                        }
                    }
                }
                self.blocked[j * self.nx + i] = b;
            }
        }
    }

    fn centre(&self, i: usize, j: usize) -> Point {
        [
            (i as f64 + 0.5) * self.cell_m,
            (j as f64 + 0.5) * self.cell_m,
        ]
    }

    fn cell(&self, p: Point) -> Option<usize> {
        let (i, j) = ((p[0] / self.cell_m).floor(), (p[1] / self.cell_m).floor());
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .then(|| j as usize * self.nx + i as usize)
    }

    /// Two rooms (8 × 5 m) joined by a doorway at x = 4 m, y ∈ [2, 3] m, with a door and a few
    /// pieces of furniture, including two chairs, a look-alike pair (sofa / armchair) and a rug.
    pub fn two_rooms() -> Self {
        let mut w = SyntheticWorld::new("two_rooms.json", 8.0, 5.0, 0.05);
        w.add_wall([3.95, 0.0], [4.05, 2.0]);
        w.add_wall([3.95, 3.0], [4.05, 5.0]);
        let o = |id: u32,
                 category: &str,
                 attrs: &[&str],
                 position: Point,
                 size_m: [f64; 2],
                 blocking: bool| WorldObject {
            attributes: attrs.iter().map(|s| s.to_string()).collect(),
            yaw_rad: std::f64::consts::FRAC_PI_2,
            size_m,
            blocking,
            ..WorldObject::point(id, category, position)
        };
        w.add_object(o(
            0,
            "door",
            &["white", "wooden"],
            [4.0, 2.5],
            [0.9, 0.05],
            false,
        ));
        w.add_object(o(
            1,
            "sofa",
            &["blue", "leather"],
            [1.2, 4.2],
            [1.8, 0.9],
            true,
        ));
        w.add_object(o(
            2,
            "chair",
            &["red", "wooden"],
            [3.0, 1.0],
            [0.5, 0.5],
            true,
        ));
        w.add_object(o(
            3,
            "chair",
            &["black", "metal"],
            [6.5, 4.2],
            [0.5, 0.5],
            true,
        ));
        w.add_object(o(4, "piano", &["black"], [7.2, 1.0], [1.4, 0.6], true));
        w.add_object(o(5, "lamp", &["tall"], [5.0, 0.6], [0.4, 0.4], true));
        w.add_object(o(6, "armchair", &["green"], [0.8, 0.8], [0.8, 0.8], true));
        w.add_object(o(7, "rug", &["beige"], [6.0, 2.5], [1.5, 1.0], false));
        w.add_object(o(
            8,
            "table",
            &["wooden", "large"],
            [2.2, 2.5],
            [1.2, 0.8],
            true,
        ));
        w.add_object(o(9, "plant", &["green"], [5.2, 4.4], [0.4, 0.4], true));
        w.inflate(0.18);
        w
    }
}

struct GridField<'a> {
    w: &'a SyntheticWorld,
    dist: Vec<f64>,
    parent: Vec<usize>,
}

impl DistanceToSource for GridField<'_> {
    fn distance_m(&self, p: Point) -> Option<f64> {
        let c = self.w.cell(p)?;
        self.dist[c].is_finite().then_some(self.dist[c])
    }

    fn path_to_source(&self, p: Point) -> Option<Vec<Point>> {
        let mut c = self.w.cell(p)?;
        if !self.dist[c].is_finite() {
            return None;
        }
        let mut out = vec![];
        loop {
            out.push(self.w.centre(c % self.w.nx, c / self.w.nx));
            if self.parent[c] == c {
                return Some(out);
            }
            c = self.parent[c];
        }
    }
}

impl NavWorld for SyntheticWorld {
    fn name(&self) -> &str {
        &self.name
    }

    fn bounds(&self) -> (Point, Point) {
        (
            [0.0, 0.0],
            [self.nx as f64 * self.cell_m, self.ny as f64 * self.cell_m],
        )
    }

    fn resolution_m(&self) -> f64 {
        self.cell_m
    }

    fn objects(&self) -> &[WorldObject] {
        &self.objects
    }

    fn is_navigable(&self, p: Point) -> bool {
        self.cell(p).is_some_and(|c| !self.blocked[c])
    }

    fn visible(&self, from: Point, object_id: u32) -> bool {
        let Some(target) = self.objects.iter().find(|o| o.id == object_id) else {
            return false;
        };
        let to = target.position;
        let d = (to[0] - from[0]).hypot(to[1] - from[1]);
        let reach = 0.5 * target.size_m[0].min(target.size_m[1]);
        let n = (d / (0.5 * self.cell_m)).ceil() as usize;
        for k in 0..n {
            let t = k as f64 / n.max(1) as f64;
            let p = [
                from[0] + t * (to[0] - from[0]),
                from[1] + t * (to[1] - from[1]),
            ];
            if (p[0] - to[0]).hypot(p[1] - to[1]) <= reach {
                return true;
            }
            if self.cell(p).is_none_or(|c| self.wall[c]) {
                return false;
            }
            for o in &self.objects {
                if o.blocking
                    && o.id != object_id
                    && (o.position[0] - p[0]).hypot(o.position[1] - p[1])
                        < 0.5 * o.size_m[0].min(o.size_m[1])
                {
                    return false;
                }
            }
        }
        true
    }

    fn distance_field(&self, source: Point) -> Option<Box<dyn DistanceToSource + '_>> {
        let s = self.cell(source).filter(|&c| !self.blocked[c])?;
        let n = self.nx * self.ny;
        let mut dist = vec![f64::INFINITY; n];
        let mut parent: Vec<usize> = (0..n).collect();
        let mut heap = BinaryHeap::new();
        dist[s] = 0.0;
        // Distances in micrometres as integer keys for a total order.
        heap.push(Reverse((0u64, s)));
        while let Some(Reverse((dk, c))) = heap.pop() {
            let d = dk as f64 * 1e-6;
            if d > dist[c] + 1e-9 {
                continue;
            }
            let (i, j) = ((c % self.nx) as isize, (c / self.nx) as isize);
            for (di, dj) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (ii, jj) = (i + di, j + dj);
                if ii < 0 || jj < 0 || ii >= self.nx as isize || jj >= self.ny as isize {
                    continue;
                }
                let q = jj as usize * self.nx + ii as usize;
                if self.blocked[q] {
                    continue;
                }
                // No corner cutting.
                if di != 0 && dj != 0 {
                    let a = j as usize * self.nx + ii as usize;
                    let b = jj as usize * self.nx + i as usize;
                    if self.blocked[a] || self.blocked[b] {
                        continue;
                    }
                }
                let step = if di != 0 && dj != 0 {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                };
                let nd = d + step * self.cell_m;
                if nd + 1e-9 < dist[q] {
                    dist[q] = nd;
                    parent[q] = c;
                    heap.push(Reverse(((nd * 1e6).round() as u64, q)));
                }
            }
        }
        Some(Box::new(GridField {
            w: self,
            dist,
            parent,
        }))
    }
}
