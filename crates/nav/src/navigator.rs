//! The navigator: from a pose (estimated, or true for the oracle) and a target point to one
//! VLN-CE discrete action. Our analog of the paper's PointNav policy.
//!
//! It plans on a [`PlanningGrid`]: the sensed map's planning grid (default), or the world's occupancy
//! grid inflated by the robot radius, possibly coarsened to
//! [`NavigatorConfig::planning_resolution_m`] (the known-map ablation). Shortest paths come from
//! a [`Replanner`] (D* Lite, [`crate::search`]) per target cell, a few kept (least recently
//! used evicted): a step moves the search's start to the robot's cell and repairs the cells
//! whose navigability changed since (walls the scans revealed, bump marks), so replanning on
//! a map that changes every step costs the changed part, not a new search. The controller then
//! turns toward the first path point at least [`NavigatorConfig::lookahead_m`] away when the
//! heading error exceeds half a turn step, and goes forward otherwise. After a collision it
//! turns toward the path for [`NavigatorConfig::collision_recovery_turns`] steps before going
//! forward again, and (bump memory) marks the planning cell it ran into as blocked, so that the
//! next plan goes around it: with an *estimated* pose the map and the robot disagree where the
//! robot actually is, and without this a localisation error of a few decimetres can pin the
//! robot against a wall for good.
//!
//! Frames: poses are `[x_m, y_m, theta_rad]` in the world frame; targets `[x_m, y_m]`.

pub(crate) use crate::grid::{Cell, PlanningGrid};
use crate::search::Replanner;
use crate::sensed_map::{MapChange, SensedMap, SensedMapConfig};
use nlslam_geometry::{Pose2, wrap_angle};
use nlslam_sim::{Action, RangeScan};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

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
    /// How many searches (one per target cell) to keep. Default 4.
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

/// A navigator parameter out of range: the full dotted key, its value and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} = {value}: {problem}")]
pub struct NavConfigError {
    /// The key, under the prefix given to [`NavigatorConfig::validate`].
    pub key: String,
    /// The value as written.
    pub value: String,
    /// What is wrong with it.
    pub problem: String,
}

impl NavigatorConfig {
    /// Checks every number is finite and in range; keys are reported under `prefix` (the
    /// config section, e.g. `navigation`).
    pub fn validate(&self, prefix: &str) -> Result<(), NavConfigError> {
        let err = |key: &str, v: f64, problem: &str| NavConfigError {
            key: format!("{prefix}.{key}"),
            value: v.to_string(),
            problem: problem.into(),
        };
        let positive = [
            ("lookahead_m", self.lookahead_m),
            ("turn_step_deg", self.turn_step_deg),
            ("arrive_m", self.arrive_m),
            ("planning_resolution_m", self.planning_resolution_m),
            ("bump_mark_distance_m", self.bump_mark_distance_m),
            ("bump_mark_radius_m", self.bump_mark_radius_m),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(err(key, v, "must be finite and positive"));
            }
        }
        if !(self.snap_radius_m.is_finite() && self.snap_radius_m >= 0.0) {
            return Err(err(
                "snap_radius_m",
                self.snap_radius_m,
                "must be finite and non-negative",
            ));
        }
        self.sensed
            .validate(&format!("{prefix}.sensed"))
            .map_err(|problem| NavConfigError {
                key: format!("{prefix}.sensed"),
                value: String::new(),
                problem,
            })
    }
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

/// A search kept for one target cell, with how many of the navigator's change records it has
/// repaired.
#[derive(Debug, Clone)]
struct CachedSearch {
    target: Cell,
    search: Replanner,
    repaired: usize,
}

/// The geodesic planner + discrete-action controller (see the module docs).
#[derive(Debug, Clone)]
pub struct Navigator {
    /// The planning grid with bump-blocked cells.
    grid: Arc<PlanningGrid>,
    /// The planning grid as built (bump marks are undone from it).
    base: Arc<PlanningGrid>,
    /// Bump-blocked cells and the step at which each expires.
    bumps: Vec<(Cell, u64)>,
    /// Calls to [`Navigator::step`] so far.
    steps: u64,
    config: NavigatorConfig,
    /// One search per recent target cell, most recently used last.
    cache: Vec<CachedSearch>,
    recovery_left: usize,
    fields_computed: usize,
    /// The sensed map (when planning on it); `grid` is its planning grid.
    sensed: Option<SensedMap>,
    /// Cells whose navigability flipped, in order; each cached search has repaired a prefix.
    changes: Vec<Cell>,
    /// The anchor (id, pose) of the last scan, which bump marks are stored relative to.
    bump_anchor: (u64, Pose2),
}

impl Navigator {
    /// A planner navigator at `config.planning_resolution_m`: on the sensed map over
    /// `world_grid`'s extent (origin and size only; `config.map = sensed`, the default), or on
    /// `world_grid` itself coarsened (conservatively) to that resolution (`known`).
    pub fn planner(world_grid: &PlanningGrid, config: NavigatorConfig) -> Navigator {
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
                    PlanningGrid::new(origin, res, w, h, vec![false; w * h]).expect("valid extent");
                Navigator::sensed(&extent, config)
            }
        }
    }
    /// A navigator on a sensed map over `extent`'s cells (its geometry only), empty until
    /// [`Navigator::observe`] feeds it scans.
    pub fn sensed(extent: &PlanningGrid, config: NavigatorConfig) -> Navigator {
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
        t_world_anchor: Pose2,
        t_anchor_robot: Pose2,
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
    pub fn observe_at(&mut self, pose: Pose2, scan: &RangeScan) {
        self.observe(0, Pose2::IDENTITY, pose, scan);
    }
    /// Loop closure: passes the anchors' current estimates to [`SensedMap::relocalise`];
    /// returns whether the map was rebuilt. No-op on the known map.
    pub fn relocalise(&mut self, anchor_pose: impl Fn(u64) -> Option<Pose2>) -> bool {
        let Some(map) = self.sensed.as_mut() else {
            return false;
        };
        let grid = Arc::make_mut(&mut self.grid);
        match map.relocalise(grid, anchor_pose) {
            Some(change) => {
                self.note(change);
                true
            }
            None => false,
        }
    }
    /// Records the cells a map update flipped, for the searches to repair.
    fn note(&mut self, change: MapChange) {
        self.changes.extend(change.blocked);
        self.changes.extend(change.opened);
    }
    /// The oracle navigator's planner: the world grid at full resolution (exact shortest paths);
    /// feed it the true pose.
    pub fn oracle(world_grid: &PlanningGrid, config: NavigatorConfig) -> Navigator {
        Navigator::on_grid(Arc::new(world_grid.clone()), config)
    }
    /// A navigator on a grid used as is.
    pub fn on_grid(grid: Arc<PlanningGrid>, config: NavigatorConfig) -> Navigator {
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
            changes: Vec::new(),
            bump_anchor: (0, Pose2::IDENTITY),
        }
    }
    /// The planning grid (with the sensed map: its inflated free-or-unknown cells).
    pub fn grid(&self) -> &PlanningGrid {
        &self.grid
    }
    /// The planning grid, shared (a holder makes the next map update copy it).
    pub fn grid_arc(&self) -> Arc<PlanningGrid> {
        self.grid.clone()
    }
    /// How many searches were started so far (new target cells, and repairs too large to be
    /// worth it).
    pub fn fields_computed(&self) -> usize {
        self.fields_computed
    }
    /// Index in the cache of the (cached or new) search to the navigable cell nearest `target`
    /// (moved to the most-recently-used end), started at `start` and repaired up to the latest
    /// map change; `None` when no navigable cell lies within the snap radius.
    fn search_to(&mut self, target: [f64; 2], start: Cell) -> Option<usize> {
        let cell = match self.grid.cell_of(target) {
            Some(c) if self.grid.is_navigable(c) => c,
            _ => self
                .grid
                .nearest_navigable(target, self.config.snap_radius_m)?,
        };
        let n = self.changes.len();
        if let Some(pos) = self.cache.iter().position(|f| f.target == cell) {
            let mut f = self.cache.remove(pos);
            let pending = &self.changes[f.repaired..];
            f.search.set_start(&self.grid, start);
            // A repair touches 9 cells per change: past a fraction of the grid a fresh search
            // is cheaper.
            if pending.len() * 9 > self.grid.width * self.grid.height / 4 {
                f.search.restart(&self.grid, cell, start);
                self.fields_computed += 1;
            } else if !pending.is_empty() {
                f.search.cells_changed(&self.grid, pending);
            }
            f.repaired = n;
            self.cache.push(f);
        } else {
            let search = if self.cache.len() >= self.config.cached_fields.max(1) {
                // Reuse the least recently used search's buffers.
                let mut old = self.cache.remove(0).search;
                old.restart(&self.grid, cell, start);
                old
            } else {
                Replanner::new(&self.grid, cell, start)
            };
            self.cache.push(CachedSearch {
                target: cell,
                search,
                repaired: n,
            });
            self.fields_computed += 1;
        }
        self.trim_changes();
        Some(self.cache.len() - 1)
    }
    /// Drops the change records every cached search has repaired.
    fn trim_changes(&mut self) {
        let done = self.cache.iter().map(|f| f.repaired).min().unwrap_or(0);
        if done > 0 {
            self.changes.drain(..done);
            for f in &mut self.cache {
                f.repaired -= done;
            }
        }
    }
    /// Geodesic distance (m) from a point to a target on the planning grid (both snapped to
    /// navigable cells); `INFINITY` when unreachable.
    pub fn geodesic_m(&mut self, from: [f64; 2], target: [f64; 2]) -> f64 {
        let Some(start) = self.start_cell(from) else {
            return f64::INFINITY;
        };
        let Some(fi) = self.search_to(target, start) else {
            return f64::INFINITY;
        };
        self.cache[fi].search.distance_m(&self.grid)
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
        let mut cur = self.start_cell(p)?;
        let fi = self.search_to(target, cur)?;
        let grid = self.grid.clone();
        let search = &mut self.cache[fi].search;
        if !search.distance_m(&grid).is_finite() {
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
            match search.next(&grid, cur) {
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
    /// The reach rule of [`PlanningGrid::within_reach`] on the planning map. On the sensed map only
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
    /// [`Navigator::approach_point`] among the places the robot can reach from `from`
    /// (world frame, m; snapped as the start of a path is): the reachable navigable cell whose
    /// centre is nearest to `p` within `max_radius_m` (the same disc as `approach_point`),
    /// preferring, on the sensed map, cells seen free; `p` itself when its cell is such a cell.
    /// `None` when no cell of the disc is reachable.
    ///
    /// For when the approach point is cut off: the nearest place to an object can lie in a
    /// pocket the robot has not seen into (between a table and the wall behind it) that the
    /// planner finds enclosed, while the object's open side is reachable. One Dijkstra from the
    /// robot, stopped once every navigable cell of the disc is settled (or nothing more is
    /// reachable).
    pub fn reachable_approach_point(
        &self,
        from: [f64; 2],
        p: [f64; 2],
        max_radius_m: f64,
    ) -> Option<[f64; 2]> {
        if !(p[0].is_finite() && p[1].is_finite() && max_radius_m.is_finite()) {
            return None;
        }
        let grid = &self.grid;
        let start = self.start_cell(from)?;
        let res = grid.resolution_m();
        // The tolerance of `PlanningGrid::nearest_matching`: a cell whose centre is within the
        // radius plus one cell.
        let r = max_radius_m.max(0.0) + res;
        let d2 = |c: Cell| {
            let m = grid.center(c);
            (m[0] - p[0]).powi(2) + (m[1] - p[1]).powi(2)
        };
        let in_disc = |c: Cell| d2(c) <= r * r;
        let seen_free = |c: Cell| {
            self.sensed
                .as_ref()
                .is_none_or(|m| m.state(c) == crate::sensed_map::CellState::Free)
        };
        let (w, h) = grid.dims();
        let o = grid.origin_m();
        let lo = |v: f64, o: f64| (((v - r - o) / res).floor().max(0.0)) as usize;
        let hi = |v: f64, o: f64, n: usize| ((((v + r - o) / res).ceil()).max(0.0) as usize).min(n);
        let mut left = 0usize;
        for j in lo(p[1], o[1])..hi(p[1], o[1], h) {
            for i in lo(p[0], o[0])..hi(p[0], o[0], w) {
                if grid.is_navigable((i, j)) && in_disc((i, j)) {
                    left += 1;
                }
            }
        }
        if left == 0 {
            return None;
        }
        // Best (distance² to p, row, column) among reached cells: seen free first, then any.
        let key = |c: Cell| (d2(c), c.1, c.0);
        let better = |best: &Option<(f64, usize, usize)>, k: (f64, usize, usize)| {
            best.is_none_or(|b| k.0 < b.0 || (k.0 == b.0 && (k.1, k.2) < (b.1, b.2)))
        };
        let mut best_free: Option<(f64, usize, usize)> = None;
        let mut best_any: Option<(f64, usize, usize)> = None;
        crate::search::DistanceField::compute_until(grid, start, |c, _| {
            if in_disc(c) {
                left -= 1;
                let k = key(c);
                if seen_free(c) {
                    if better(&best_free, k) {
                        best_free = Some(k);
                    }
                } else if better(&best_any, k) {
                    best_any = Some(k);
                }
            }
            if left == 0 {
                std::ops::ControlFlow::Break(())
            } else {
                std::ops::ControlFlow::Continue(())
            }
        });
        let (_, j, i) = best_free.or(best_any)?;
        if grid.cell_of(p) == Some((i, j)) {
            return Some(p);
        }
        Some(grid.center((i, j)))
    }
    /// Cells currently blocked by bump memory.
    pub fn bumped_cells(&self) -> Vec<Cell> {
        self.bumps.iter().map(|b| b.0).collect()
    }
    /// Blocks the planning cell `bump_mark_distance_m` ahead of `pose` (never the robot's own
    /// cell); the searches repair around it.
    fn mark_bump(&mut self, pose: Pose2) {
        if self.config.bump_memory_steps == 0 {
            return;
        }
        let d = self.config.bump_mark_distance_m;
        let ahead = [
            pose.x_m + d * pose.theta_rad.cos(),
            pose.y_m + d * pose.theta_rad.sin(),
        ];
        if let Some(map) = self.sensed.as_mut() {
            let grid = Arc::make_mut(&mut self.grid);
            let change = map.mark_bump(grid, self.bump_anchor.0, self.bump_anchor.1, ahead);
            self.note(change);
            return;
        }
        let own = self.grid.cell_of(pose.position());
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
        self.changes.extend(marked);
    }
    /// Restores the cells whose bump memory ran out.
    fn expire_bumps(&mut self) {
        let now = self.steps;
        if !self.bumps.iter().any(|b| b.1 <= now) {
            return;
        }
        let base = self.base.clone();
        let grid = Arc::make_mut(&mut self.grid);
        let changes = &mut self.changes;
        self.bumps.retain(|&(c, until)| {
            if until <= now {
                if base.is_navigable(c) {
                    grid.set_navigable(c, true);
                    changes.push(c);
                }
                false
            } else {
                true
            }
        });
    }
    /// One decision from `pose` (`[x_m, y_m, theta_rad]`, world frame) toward `target`.
    /// `collided` is the bump sensor of the last action.
    pub fn step(&mut self, pose: Pose2, target: [f64; 2], collided: bool) -> NavDecision {
        let p = pose.position();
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
        let err = wrap_angle(bearing - pose.theta_rad);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{NavError, test_room as room};

    #[test]
    fn bad_grids_are_typed_errors() {
        assert!(matches!(
            PlanningGrid::new([0.0, 0.0], 0.1, 3, 3, vec![true; 8]),
            Err(NavError::Shape { .. })
        ));
        assert!(matches!(
            PlanningGrid::new([0.0, 0.0], f64::NAN, 1, 1, vec![true]),
            Err(NavError::BadGeometry { .. })
        ));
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
        let all_blocked = PlanningGrid::new([0.0, 0.0], 0.1, 2, 2, vec![false; 4]).unwrap();
        assert_eq!(all_blocked.nearest_navigable([0.1, 0.1], 1.0), None);
    }

    #[test]
    fn approach_point_cut_off_by_an_unseen_pocket_is_replaced() {
        // A 2 m × 1 m grid; an object at (1.0, 0.85) whose nearest free cells are a pocket
        // (y ≥ 0.9) closed off by a wall at y ∈ [0.7, 0.9) that leaves the object's cell row
        // blocked: the planner cannot reach the pocket, the open side below can be reached.
        let (w, h) = (20, 10);
        let mut navv = vec![true; w * h];
        for i in 0..w {
            navv[7 * w + i] = false;
            navv[8 * w + i] = false;
        }
        let g = PlanningGrid::new([0.0, 0.0], 0.1, w, h, navv).unwrap();
        let mut nav = Navigator::oracle(&g, NavigatorConfig::default());
        let (robot, object) = ([0.25, 0.25], [1.0, 0.85]);
        let near = nav.approach_point(object, 0.5).unwrap();
        assert!(
            near[1] > 0.9,
            "the nearest approach point is in the pocket: {near:?}"
        );
        assert_eq!(
            nav.step(Pose2::new(robot[0], robot[1], 0.0), near, false),
            NavDecision::Unreachable
        );
        let alt = nav.reachable_approach_point(robot, object, 0.5).unwrap();
        assert!(
            (alt[0] - 0.95).abs() < 1e-9 && (alt[1] - 0.65).abs() < 1e-9,
            "{alt:?}"
        );
        assert!(matches!(
            nav.step(Pose2::new(robot[0], robot[1], 0.0), alt, false),
            NavDecision::Act(_)
        ));
        // Nothing reachable within the radius: none.
        assert_eq!(nav.reachable_approach_point(robot, [1.0, 0.95], 0.2), None);
        assert_eq!(
            nav.reachable_approach_point(robot, [f64::NAN, 0.0], 0.5),
            None
        );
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
        let d = nav.step(Pose2::from([1.0, 1.0, 0.0]), [0.2, 1.0], false);
        assert!(matches!(
            d,
            NavDecision::Act(Action::TurnLeft | Action::TurnRight)
        ));
        // Facing the target: forward.
        assert_eq!(
            nav.step(
                Pose2::from([1.0, 1.0, std::f64::consts::PI]),
                [0.2, 1.0],
                false
            ),
            NavDecision::Act(Action::Forward)
        );
        // Target 45° left: turn left.
        assert_eq!(
            nav.step(Pose2::from([1.0, 1.0, 0.0]), [1.8, 1.8], false),
            NavDecision::Act(Action::TurnLeft)
        );
        assert_eq!(
            nav.step(Pose2::from([1.0, 1.0, 0.0]), [1.1, 1.1], false),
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
            let mut pose = Pose2::new(1.0, 0.5, 0.0);
            let target = [3.0, 0.5];
            let mut steps = 0;
            loop {
                match nav.step(pose, target, false) {
                    NavDecision::Arrived => break,
                    NavDecision::Unreachable => panic!("unreachable"),
                    NavDecision::Act(a) => match a {
                        Action::Forward => {
                            let n = [
                                pose.x_m + 0.25 * pose.theta_rad.cos(),
                                pose.y_m + 0.25 * pose.theta_rad.sin(),
                            ];
                            assert!(g.is_navigable_point(n), "drove into the wall at {n:?}");
                            pose = Pose2 {
                                x_m: n[0],
                                y_m: n[1],
                                ..pose
                            };
                        }
                        Action::TurnLeft => {
                            pose.theta_rad = wrap_angle(pose.theta_rad + 15f64.to_radians())
                        }
                        Action::TurnRight => {
                            pose.theta_rad = wrap_angle(pose.theta_rad - 15f64.to_radians())
                        }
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
        let g = PlanningGrid::new([0.0, 0.0], 0.1, w, h, navv).unwrap();
        let mut nav = Navigator::oracle(&g, NavigatorConfig::default());
        assert_eq!(
            nav.step(Pose2::from([0.5, 0.5, 0.0]), [1.5, 0.5], false),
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
        let a = nav.step(Pose2::from([1.0, 1.0, 0.0]), [1.9, 1.0], true);
        assert!(matches!(a, NavDecision::Act(Action::TurnLeft)));
        let b = nav.step(Pose2::from([1.0, 1.0, 0.0]), [1.9, 1.0], false);
        assert!(matches!(b, NavDecision::Act(Action::TurnLeft)));
        let c = nav.step(Pose2::from([1.0, 1.0, 0.0]), [1.9, 1.0], false);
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
        let pose = Pose2::new(1.0, 1.0, 0.0);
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
        nav.step(
            Pose2::from([1.0, 1.0, std::f64::consts::PI]),
            [1.6, 1.0],
            true,
        );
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
