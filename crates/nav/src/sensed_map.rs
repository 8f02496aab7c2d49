//! The sensed map: an online log-odds occupancy grid built from range scans at the robot's
//! **estimated** pose, and the planning grid derived from it incrementally.
//!
//! **Occupancy.** Each cell holds a log-odds `l` (0 = never observed). A scan updates every cell
//! a ray crosses, traced cell by cell with the exact grid traversal of Amanatides & Woo (1987):
//! the cell holding a return's end point gets `+log_odds_hit`, every cell crossed before it
//! `log_odds_miss` (a max-range reading frees the whole ray; a dropout touches nothing). Within
//! one scan a cell is updated once, hits first (so the many rays through the cells next to the
//! robot do not count many times, and a ray grazing a wall does not clear it in the same scan).
//! A max-range reading counts as free space only inside a run of at least `max_range_min_run`
//! consecutive max-range readings (neighbouring rays; a 360° scan wraps around): a lone one
//! among returns is the sensor's spurious max-range reading (a specular or absorbing surface),
//! and taken as free it would clear a 10 m line through walls and furniture, whose unseen
//! insides then read as seen free space (see `results/sensed_map.md`). Such a reading is treated
//! as a dropout.
//! `l` is clamped to `[log_odds_min, log_odds_max]`. A cell is *occupied* when `l >
//! occupied_above`, *free* when `l < free_below`, *unknown* otherwise.
//!
//! **Planning grid.** A cell is navigable when no occupied cell lies within the robot radius of
//! it (centre distance ≤ `robot_radius_m + res/√2`, the world grid's inflation rule) and it is
//! free, or unknown with `unknown_traversable` (optimistic planning, as PointNav-style planners
//! do). Each cell keeps the count of occupied cells in its inflation disc, so a scan changes only
//! the cells whose occupancy class flips and their discs: never a full rebuild per step.
//!
//! **Bumps.** A collision marks the cell ahead of the robot occupied at `log_odds_max` (bump
//! memory as occupancy evidence: later scans can clear it if they see through it).
//!
//! **Loop closures.** Every scan is stored with the *anchor* it was taken relative to (a SLAM
//! keyframe: its id and `T_anchor_robot`). [`SensedMap::relocalise`] compares each anchor's
//! current estimate with the one the map was built with; when one moved by more than
//! `rebuild_shift_m` (or turned by more than `rebuild_turn_deg`), the whole map is rebuilt from
//! the stored scans at the corrected poses. A rebuild replays the scans taken once the robot had
//! moved `rebuild_min_travel_m` or turned `rebuild_min_turn_deg` since the previous replayed one
//! (gmapping's update thresholds), plus the last `rebuild_recent_scans`: consecutive scans of a
//! 90° fan overlap almost entirely, and replaying every one made rebuilds the costliest part of
//! mapping.
//!
//! Frames: poses `[x_m, y_m, theta_rad]` in the world frame; scans in the robot frame.

use crate::navigator::{Cell, PlanningGrid};
use nlslam_geometry::Pose2;
use nlslam_sim::RangeScan;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Parameters of the sensed map (`navigation.sensed.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensedMapConfig {
    /// Whether never-observed cells may be planned through. Default true (optimistic).
    pub unknown_traversable: bool,
    /// Robot radius the occupied cells are inflated by, metres; must match `sim.robot.radius_m`.
    /// Default 0.18.
    pub robot_radius_m: f64,
    /// Log-odds added to the cell of a return. Default 0.85 (p = 0.7).
    pub log_odds_hit: f32,
    /// Log-odds added to each cell a ray crosses before its end. Default −0.4 (p = 0.4).
    pub log_odds_miss: f32,
    /// Lower clamp of the log-odds. Default −2.
    pub log_odds_min: f32,
    /// Upper clamp of the log-odds (and the value of a bump mark). Default 3.5.
    pub log_odds_max: f32,
    /// A cell is occupied above this log-odds. Default 0.5.
    pub occupied_above: f32,
    /// A cell is free below this log-odds. Default −0.2.
    pub free_below: f32,
    /// Rays are integrated up to this range, metres (longer readings are cut, their end not
    /// taken as a return). Default 10.
    pub max_integrate_range_m: f64,
    /// Loop closure: rebuild the map when an anchor's estimated position moved by more than this
    /// since the map used it, metres. Default 0.25.
    pub rebuild_shift_m: f64,
    /// Loop closure: … or its heading by more than this, degrees. Default 5.
    pub rebuild_turn_deg: f64,
    /// Rebuild replay: a stored scan is replayed when the robot had travelled at least this far
    /// since the last replayed scan (metres, at the pose it was integrated at), as gmapping's
    /// `linearUpdate`. Default 0.75 (three forward steps).
    pub rebuild_min_travel_m: f64,
    /// … or turned at least this much, degrees (gmapping's `angularUpdate`). Default 45 (half
    /// the depth camera's field of view: consecutive replayed views still overlap).
    pub rebuild_min_turn_deg: f64,
    /// … and the most recent scans are always replayed, this many. Default 20.
    pub rebuild_recent_scans: usize,
    /// A max-range reading frees its ray only when it lies in a run of at least this many
    /// consecutive max-range readings (neighbouring rays); shorter runs are taken as spurious
    /// and ignored, as dropouts. Default 2 (a lone max-range reading between returns is not
    /// free space); 1 frees the ray of every max-range reading (the behaviour before this key).
    pub max_range_min_run: usize,
}

impl Default for SensedMapConfig {
    fn default() -> Self {
        SensedMapConfig {
            unknown_traversable: true,
            robot_radius_m: 0.18,
            log_odds_hit: 0.85,
            log_odds_miss: -0.4,
            log_odds_min: -2.0,
            log_odds_max: 3.5,
            occupied_above: 0.5,
            free_below: -0.2,
            max_integrate_range_m: 10.0,
            rebuild_shift_m: 0.25,
            rebuild_turn_deg: 5.0,
            rebuild_min_travel_m: 0.75,
            rebuild_min_turn_deg: 45.0,
            rebuild_recent_scans: 20,
            max_range_min_run: 2,
        }
    }
}

impl SensedMapConfig {
    /// Checks ranges and orderings; the error names the key (under `prefix`, e.g.
    /// `agent.navigation.sensed`).
    pub fn validate(&self, prefix: &str) -> Result<(), String> {
        let checks: [(&str, f64, f64, f64); 12] = [
            ("rebuild_min_travel_m", self.rebuild_min_travel_m, 0.0, 1e3),
            (
                "rebuild_min_turn_deg",
                self.rebuild_min_turn_deg,
                0.0,
                360.0,
            ),
            ("robot_radius_m", self.robot_radius_m, 0.0, 10.0),
            ("log_odds_hit", f64::from(self.log_odds_hit), 1e-3, 100.0),
            (
                "log_odds_miss",
                f64::from(self.log_odds_miss),
                -100.0,
                -1e-3,
            ),
            ("log_odds_min", f64::from(self.log_odds_min), -100.0, 0.0),
            ("log_odds_max", f64::from(self.log_odds_max), 0.0, 100.0),
            ("occupied_above", f64::from(self.occupied_above), 0.0, 100.0),
            ("free_below", f64::from(self.free_below), -100.0, 0.0),
            (
                "max_integrate_range_m",
                self.max_integrate_range_m,
                0.0,
                1e3,
            ),
            ("rebuild_shift_m", self.rebuild_shift_m, 0.0, 1e3),
            ("rebuild_turn_deg", self.rebuild_turn_deg, 0.0, 360.0),
        ];
        for (key, v, lo, hi) in checks {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(format!("{prefix}.{key}: {v} is outside [{lo}, {hi}]"));
            }
        }
        if self.max_range_min_run == 0 {
            return Err(format!(
                "{prefix}.max_range_min_run: must be at least 1 (1 frees every max-range ray)"
            ));
        }
        if self.occupied_above >= self.log_odds_max || self.free_below <= self.log_odds_min {
            return Err(format!(
                "{prefix}.occupied_above / free_below must lie inside [log_odds_min, log_odds_max]"
            ));
        }
        Ok(())
    }
}

/// What the map believes about a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CellState {
    /// Never observed, or evidence balanced.
    Unknown,
    /// Observed free.
    Free,
    /// Observed occupied (or bumped into).
    Occupied,
}

/// A scan kept for rebuilding after a loop closure (ranges as `f32`; `NaN` = dropout).
#[derive(Debug, Clone)]
struct StoredScan {
    anchor: u64,
    t_anchor_robot: Pose2,
    angle_min_rad: f64,
    angle_increment_rad: f64,
    max_range_m: f64,
    ranges_m: Vec<f32>,
    /// Whether a rebuild replays it (see [`SensedMapConfig::rebuild_min_travel_m`]).
    replay: bool,
}

/// What one update changed, for the planner (cells whose navigability flipped).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MapChange {
    /// Cells that became non-navigable.
    pub blocked: Vec<Cell>,
    /// Cells that became navigable.
    pub opened: Vec<Cell>,
}

impl MapChange {
    /// Whether nothing changed.
    pub fn is_empty(&self) -> bool {
        self.blocked.is_empty() && self.opened.is_empty()
    }
}

/// Counters of the map's work (for profiles and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapStats {
    /// Scans integrated (rebuilds included).
    pub scans: u64,
    /// Cell updates (log-odds changes) made.
    pub cell_updates: u64,
    /// Full rebuilds after loop closures.
    pub rebuilds: u64,
    /// Stored scans replayed by those rebuilds.
    pub replayed: u64,
}

/// The online occupancy map and its planning grid (see the module docs).
#[derive(Debug, Clone)]
pub struct SensedMap {
    config: SensedMapConfig,
    origin_m: [f64; 2],
    resolution_m: f64,
    width: usize,
    height: usize,
    log_odds: Vec<f32>,
    /// Occupied cells within each cell's inflation disc.
    occupied_near: Vec<u16>,
    /// Scan stamp of the last update of each cell (one update per cell per scan).
    stamp: Vec<u32>,
    scan_counter: u32,
    /// Inflation disc offsets (cells).
    disc: Vec<(i32, i32)>,
    scans: Vec<StoredScan>,
    /// Each anchor's pose as the map last used it.
    anchors: BTreeMap<u64, Pose2>,
    /// Bump marks: (anchor, point in the anchor frame).
    bumps: Vec<(u64, [f64; 2])>,
    stats: MapStats,
    /// Whether the first scan (which also frees the robot's footprint) has been taken.
    started: bool,
    /// The pose of the last scan marked for replay (see [`StoredScan::replay`]).
    last_replayed: Option<Pose2>,
    /// During a rebuild: occupancy-class flips leave `occupied_near` and the planning grid alone
    /// (both are recomputed once at the end).
    deferred: bool,
    /// Scratch: each ray's world-frame unit direction in the scan being applied (kept to avoid
    /// an allocation per scan).
    dirs: Vec<[f64; 2]>,
    /// Scratch: whether each ray of the scan being applied is a max-range reading taken as
    /// free space (see [`SensedMapConfig::max_range_min_run`]).
    free_max: Vec<bool>,
}

impl SensedMap {
    /// An empty map over the cells of `extent` (its origin, resolution and size only: no
    /// occupancy is read from it), and the matching planning grid.
    pub fn new(extent: &PlanningGrid, config: SensedMapConfig) -> (SensedMap, PlanningGrid) {
        let (width, height) = extent.dims();
        let res = extent.resolution_m();
        let n = width * height;
        let limit = config.robot_radius_m / res + std::f64::consts::FRAC_1_SQRT_2;
        let reach = limit.floor() as i32;
        let mut disc = Vec::new();
        for dj in -reach..=reach {
            for di in -reach..=reach {
                if f64::from(di * di + dj * dj) <= limit * limit {
                    disc.push((di, dj));
                }
            }
        }
        let grid = PlanningGrid::new(
            extent.origin_m(),
            res,
            width,
            height,
            vec![config.unknown_traversable; n],
        )
        .expect("same shape as a valid grid");
        let map = SensedMap {
            origin_m: extent.origin_m(),
            resolution_m: res,
            width,
            height,
            log_odds: vec![0.0; n],
            occupied_near: vec![0; n],
            stamp: vec![0; n],
            scan_counter: 0,
            disc,
            scans: Vec::new(),
            anchors: BTreeMap::new(),
            bumps: Vec::new(),
            stats: MapStats::default(),
            started: false,
            last_replayed: None,
            deferred: false,
            dirs: Vec::new(),
            free_max: Vec::new(),
            config,
        };
        (map, grid)
    }

    /// The configuration.
    pub fn config(&self) -> &SensedMapConfig {
        &self.config
    }

    /// Work counters.
    pub fn stats(&self) -> MapStats {
        self.stats
    }

    /// The state of a cell (`Unknown` outside the map).
    pub fn state(&self, c: Cell) -> CellState {
        if c.0 >= self.width || c.1 >= self.height {
            return CellState::Unknown;
        }
        self.classify(self.log_odds[c.1 * self.width + c.0])
    }

    /// The log-odds of a cell (0 outside the map).
    pub fn log_odds(&self, c: Cell) -> f32 {
        if c.0 >= self.width || c.1 >= self.height {
            return 0.0;
        }
        self.log_odds[c.1 * self.width + c.0]
    }

    /// Number of cells in each state: `(unknown, free, occupied)`.
    pub fn counts(&self) -> (usize, usize, usize) {
        let mut n = (0, 0, 0);
        for &l in &self.log_odds {
            match self.classify(l) {
                CellState::Unknown => n.0 += 1,
                CellState::Free => n.1 += 1,
                CellState::Occupied => n.2 += 1,
            }
        }
        n
    }

    /// Whether each cell holds evidence (free or occupied), row-major: one pass over the map.
    pub fn known_cells(&self) -> impl Iterator<Item = bool> + '_ {
        self.log_odds
            .iter()
            .map(|&l| self.classify(l) != CellState::Unknown)
    }

    /// Whether `c` is a frontier cell: free, with an unknown 4-neighbour.
    pub fn is_frontier(&self, c: Cell) -> bool {
        if self.state(c) != CellState::Free {
            return false;
        }
        [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .any(|&(di, dj)| {
                let (i, j) = (c.0 as i64 + di, c.1 as i64 + dj);
                i >= 0
                    && j >= 0
                    && (i as usize) < self.width
                    && (j as usize) < self.height
                    && self.state((i as usize, j as usize)) == CellState::Unknown
            })
    }

    fn classify(&self, l: f32) -> CellState {
        if l > self.config.occupied_above {
            CellState::Occupied
        } else if l < self.config.free_below {
            CellState::Free
        } else {
            CellState::Unknown
        }
    }

    fn navigable_value(&self, k: usize) -> bool {
        self.occupied_near[k] == 0
            && (self.config.unknown_traversable
                || self.classify(self.log_odds[k]) == CellState::Free)
    }

    /// Sets cell `k`'s log-odds to `l`, keeping the inflation counts and `grid` in step and
    /// recording navigability flips in `change`.
    #[inline(always)]
    fn set_log_odds(&mut self, k: usize, l: f32, grid: &mut PlanningGrid, change: &mut MapChange) {
        let old = self.log_odds[k];
        if old == l {
            return;
        }
        self.stats.cell_updates += 1;
        let (was, now) = (self.classify(old), self.classify(l));
        self.log_odds[k] = l;
        if was != now && !self.deferred {
            self.class_flipped(k, was, now, grid, change);
        }
    }

    /// Cell `k` changed occupancy class from `was` to `now`: update the inflation counts of its
    /// disc (when it became or stopped being occupied) and the navigability of the cells touched.
    #[cold]
    #[inline(never)]
    fn class_flipped(
        &mut self,
        k: usize,
        was: CellState,
        now: CellState,
        grid: &mut PlanningGrid,
        change: &mut MapChange,
    ) {
        let (ci, cj) = ((k % self.width) as i32, (k / self.width) as i32);
        if (was == CellState::Occupied) != (now == CellState::Occupied) {
            let up = now == CellState::Occupied;
            for &(di, dj) in &self.disc {
                let (i, j) = (ci + di, cj + dj);
                if i < 0 || j < 0 || i as usize >= self.width || j as usize >= self.height {
                    continue;
                }
                let m = j as usize * self.width + i as usize;
                if up {
                    self.occupied_near[m] += 1;
                } else {
                    self.occupied_near[m] -= 1;
                }
                self.refresh(m, grid, change);
            }
        }
        self.refresh(k, grid, change);
    }

    fn refresh(&self, m: usize, grid: &mut PlanningGrid, change: &mut MapChange) {
        let c = (m % self.width, m / self.width);
        let nav = self.navigable_value(m);
        if grid.is_navigable(c) != nav {
            grid.set_navigable(c, nav);
            if nav {
                change.opened.push(c);
            } else {
                change.blocked.push(c);
            }
        }
    }

    #[inline(always)]
    fn update(&mut self, k: usize, delta: f32, grid: &mut PlanningGrid, change: &mut MapChange) {
        let c = &self.config;
        let l = (self.log_odds[k] + delta).clamp(c.log_odds_min, c.log_odds_max);
        self.set_log_odds(k, l, grid, change);
    }

    /// A miss on cell `k` in the scan stamped `stamp`: `log_odds_miss` unless the cell was
    /// already updated in this scan. A cell at `log_odds_min` is left alone without stamping
    /// it: the miss would change nothing, and so would any later miss in the same scan (hits
    /// come first, so no hit can follow).
    #[inline(always)]
    fn miss(
        &mut self,
        k: usize,
        miss: f32,
        stamp: u32,
        grid: &mut PlanningGrid,
        change: &mut MapChange,
    ) {
        if self.log_odds[k] <= self.config.log_odds_min || self.stamp[k] == stamp {
            return;
        }
        self.stamp[k] = stamp;
        self.update(k, miss, grid, change);
    }

    fn index_of(&self, p: [f64; 2]) -> Option<usize> {
        let i = ((p[0] - self.origin_m[0]) / self.resolution_m).floor();
        let j = ((p[1] - self.origin_m[1]) / self.resolution_m).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.width && (j as usize) < self.height)
            .then(|| j as usize * self.width + i as usize)
    }

    /// Integrates `scan` taken at `T_world_robot` = `t_world_anchor ⊕ t_anchor_robot` and stores
    /// it under `anchor` for rebuilds. The first anchor pose given for an id is the one the map
    /// is built with until [`SensedMap::relocalise`] moves it.
    pub fn integrate(
        &mut self,
        grid: &mut PlanningGrid,
        anchor: u64,
        t_world_anchor: Pose2,
        t_anchor_robot: Pose2,
        scan: &RangeScan,
    ) -> MapChange {
        let built_with = *self.anchors.entry(anchor).or_insert(t_world_anchor);
        let at = built_with.compose(&t_anchor_robot);
        let replay = self.last_replayed.is_none_or(|q| {
            (at.x_m - q.x_m).hypot(at.y_m - q.y_m) >= self.config.rebuild_min_travel_m
                || nlslam_geometry::wrap_angle(at.theta_rad - q.theta_rad).abs()
                    >= self.config.rebuild_min_turn_deg.to_radians()
        });
        if replay {
            self.last_replayed = Some(at);
        }
        let stored = StoredScan {
            replay,
            anchor,
            t_anchor_robot,
            angle_min_rad: scan.angle_min_rad,
            angle_increment_rad: scan.angle_increment_rad,
            max_range_m: scan.max_range_m,
            ranges_m: scan
                .ranges_m
                .iter()
                .map(|r| r.map_or(f32::NAN, |r| r as f32))
                .collect(),
        };
        let mut change = MapChange::default();
        self.apply(grid, &stored, at, &mut change);
        self.scans.push(stored);
        change
    }

    /// [`SensedMap::integrate`] for a robot without keyframes: the pose is its own anchor (id 0
    /// at the origin), so a rebuild never moves it.
    pub fn integrate_at(
        &mut self,
        grid: &mut PlanningGrid,
        pose: Pose2,
        scan: &RangeScan,
    ) -> MapChange {
        self.integrate(grid, 0, Pose2::IDENTITY, pose, scan)
    }

    fn apply(
        &mut self,
        grid: &mut PlanningGrid,
        s: &StoredScan,
        pose: Pose2,
        change: &mut MapChange,
    ) {
        self.stats.scans += 1;
        self.scan_counter = self.scan_counter.wrapping_add(1).max(1);
        let stamp = self.scan_counter;
        if !self.started {
            self.started = true;
            self.free_footprint(grid, pose, change);
        }
        let max_m = s.max_range_m.min(self.config.max_integrate_range_m);
        let (hit, miss) = (self.config.log_odds_hit, self.config.log_odds_miss);
        // Each ray's direction, once (dropouts get a placeholder they never use).
        let mut dirs = std::mem::take(&mut self.dirs);
        dirs.clear();
        dirs.extend(s.ranges_m.iter().enumerate().map(|(k, r)| {
            if r.is_nan() {
                return [0.0; 2];
            }
            let a = pose.theta_rad + s.angle_min_rad + k as f64 * s.angle_increment_rad;
            let (sn, cs) = a.sin_cos();
            [cs, sn]
        }));
        // Pass 1: returns.
        for (&r, &d) in s.ranges_m.iter().zip(&dirs) {
            let r = f64::from(r);
            if r.is_nan() || r >= s.max_range_m || r > max_m {
                continue;
            }
            if let Some(m) = self.index_of([pose.x_m + r * d[0], pose.y_m + r * d[1]])
                && self.stamp[m] != stamp
            {
                self.stamp[m] = stamp;
                self.update(m, hit, grid, change);
            }
        }
        // Pass 2: the cells each ray crosses before its end (max-range readings only in runs
        // long enough to be free space).
        let mut free_max = std::mem::take(&mut self.free_max);
        max_range_runs(s, self.config.max_range_min_run, &mut free_max);
        for ((&r, &d), &free) in s.ranges_m.iter().zip(&dirs).zip(&free_max) {
            let r = f64::from(r);
            if r.is_nan() || (r >= s.max_range_m && !free) {
                continue;
            }
            let is_return = r < s.max_range_m && r <= max_m;
            let len = r.min(max_m);
            self.trace(
                grid,
                pose.position(),
                d,
                len,
                is_return,
                stamp,
                miss,
                change,
            );
        }
        self.dirs = dirs;
        self.free_max = free_max;
    }

    /// Amanatides–Woo traversal from `p` along unit `d` for `len` metres: every cell crossed
    /// (the end cell too unless `is_return`) gets `miss`, once per scan.
    #[allow(clippy::too_many_arguments)]
    fn trace(
        &mut self,
        grid: &mut PlanningGrid,
        p: [f64; 2],
        d: [f64; 2],
        len: f64,
        is_return: bool,
        stamp: u32,
        miss: f32,
        change: &mut MapChange,
    ) {
        let res = self.resolution_m;
        let gx = (p[0] - self.origin_m[0]) / res;
        let gy = (p[1] - self.origin_m[1]) / res;
        if !(gx >= 0.0 && gy >= 0.0 && gx < self.width as f64 && gy < self.height as f64) {
            return;
        }
        let (mut i, mut j) = (gx.floor() as i64, gy.floor() as i64);
        let step_i: i64 = if d[0] > 0.0 { 1 } else { -1 };
        let step_j: i64 = if d[1] > 0.0 { 1 } else { -1 };
        // Ray parameter (m) at the next vertical / horizontal cell boundary, and per cell.
        let inf = f64::INFINITY;
        let (mut t_i, dt_i) = if d[0].abs() < 1e-12 {
            (inf, inf)
        } else {
            let next = if d[0] > 0.0 { i as f64 + 1.0 } else { i as f64 };
            ((next - gx) * res / d[0], res / d[0].abs())
        };
        let (mut t_j, dt_j) = if d[1].abs() < 1e-12 {
            (inf, inf)
        } else {
            let next = if d[1] > 0.0 { j as f64 + 1.0 } else { j as f64 };
            ((next - gy) * res / d[1], res / d[1].abs())
        };
        // The cell index `k = j·width + i` moves with (i, j); only the coordinate that stepped
        // is bounds-checked (a negative one wraps to a huge u64).
        let (w, h) = (self.width as u64, self.height as u64);
        let mut k = j as usize * self.width + i as usize;
        let step_k_j = if step_j > 0 {
            self.width as isize
        } else {
            -(self.width as isize)
        };
        loop {
            let t_exit = t_i.min(t_j);
            let last = t_exit >= len;
            if last && is_return {
                return; // The end cell took the hit in pass 1.
            }
            self.miss(k, miss, stamp, grid, change);
            if last {
                return;
            }
            if t_i < t_j {
                i += step_i;
                if i as u64 >= w {
                    return;
                }
                k = k.wrapping_add_signed(step_i as isize);
                t_i += dt_i;
            } else {
                j += step_j;
                if j as u64 >= h {
                    return;
                }
                k = k.wrapping_add_signed(step_k_j);
                t_j += dt_j;
            }
        }
    }

    /// The robot stands where it starts: its footprint is free.
    fn free_footprint(&mut self, grid: &mut PlanningGrid, pose: Pose2, change: &mut MapChange) {
        let r = self.config.robot_radius_m;
        let res = self.resolution_m;
        let reach = (r / res).ceil() as i64 + 1;
        let Some(c) = self.index_of(pose.position()) else {
            return;
        };
        let (ci, cj) = ((c % self.width) as i64, (c / self.width) as i64);
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let (i, j) = (ci + di, cj + dj);
                if i < 0 || j < 0 || i as usize >= self.width || j as usize >= self.height {
                    continue;
                }
                let x = self.origin_m[0] + (i as f64 + 0.5) * res;
                let y = self.origin_m[1] + (j as f64 + 0.5) * res;
                if (x - pose.x_m).hypot(y - pose.y_m) <= r {
                    let k = j as usize * self.width + i as usize;
                    self.update(k, self.config.log_odds_miss, grid, change);
                }
            }
        }
    }

    /// Bump memory: marks the cell holding `point` (world frame, taken relative to `anchor` at
    /// `t_world_anchor`) occupied at `log_odds_max`.
    pub fn mark_bump(
        &mut self,
        grid: &mut PlanningGrid,
        anchor: u64,
        t_world_anchor: Pose2,
        point: [f64; 2],
    ) -> MapChange {
        let built_with = *self.anchors.entry(anchor).or_insert(t_world_anchor);
        let local = built_with.inverse_transform_point(point);
        self.bumps.push((anchor, local));
        let mut change = MapChange::default();
        if let Some(k) = self.index_of(point) {
            let l = self.config.log_odds_max;
            self.set_log_odds(k, l, grid, &mut change);
        }
        change
    }

    /// Loop closure: `anchor_pose` gives each anchor's current estimate (`None` keeps the one the
    /// map used). When some anchor moved by more than the rebuild thresholds, the map is rebuilt
    /// from every stored scan and bump at the corrected poses; returns whether it was.
    pub fn relocalise(
        &mut self,
        grid: &mut PlanningGrid,
        anchor_pose: impl Fn(u64) -> Option<Pose2>,
    ) -> Option<MapChange> {
        let turn = self.config.rebuild_turn_deg.to_radians();
        let mut moved = false;
        let mut updated = self.anchors.clone();
        for (id, used) in updated.iter_mut() {
            if let Some(now) = anchor_pose(*id) {
                let shift = (now.x_m - used.x_m).hypot(now.y_m - used.y_m);
                let dth = nlslam_geometry::wrap_angle(now.theta_rad - used.theta_rad).abs();
                if shift > self.config.rebuild_shift_m || dth > turn {
                    moved = true;
                }
                *used = now;
            }
        }
        if !moved {
            return None;
        }
        self.anchors = updated;
        Some(self.rebuild(grid))
    }

    /// Clears the map and integrates the stored scans and every bump again at the anchors'
    /// current poses (in the order they were taken): the replayed scans are those taken after
    /// the robot travelled or turned enough since the previous replayed one, and the most recent
    /// ones (see [`SensedMapConfig::rebuild_min_travel_m`]).
    fn rebuild(&mut self, grid: &mut PlanningGrid) -> MapChange {
        self.stats.rebuilds += 1;
        let mut change = MapChange::default();
        let before: Vec<bool> = (0..self.width * self.height)
            .map(|k| grid.is_navigable((k % self.width, k / self.width)))
            .collect();
        self.log_odds.iter_mut().for_each(|l| *l = 0.0);
        // Replay with the inflation counts and the planning grid deferred: occupancy classes
        // flip back and forth while the scans are replayed, and only the end state matters.
        self.deferred = true;
        self.started = false;
        let scans = std::mem::take(&mut self.scans);
        let mut scratch = MapChange::default();
        let recent = scans.len().saturating_sub(self.config.rebuild_recent_scans);
        for (k, s) in scans.iter().enumerate() {
            if !s.replay && k < recent {
                continue;
            }
            self.stats.replayed += 1;
            let at = self
                .anchors
                .get(&s.anchor)
                .copied()
                .unwrap_or(Pose2::IDENTITY);
            self.apply(grid, s, at.compose(&s.t_anchor_robot), &mut scratch);
        }
        self.scans = scans;
        for &(a, local) in &self.bumps.clone() {
            let at = self.anchors.get(&a).copied().unwrap_or(Pose2::IDENTITY);
            let p = at.transform_point(local);
            if let Some(k) = self.index_of(p) {
                let l = self.config.log_odds_max;
                self.set_log_odds(k, l, grid, &mut scratch);
            }
        }
        self.deferred = false;
        self.recount(grid);
        for (k, was) in before.into_iter().enumerate() {
            let c = (k % self.width, k / self.width);
            match (was, grid.is_navigable(c)) {
                (true, false) => change.blocked.push(c),
                (false, true) => change.opened.push(c),
                _ => {}
            }
        }
        change
    }

    /// Recomputes every cell's inflation count from the occupancy and sets every cell of `grid`
    /// to its navigability (what the incremental updates maintain, from scratch).
    fn recount(&mut self, grid: &mut PlanningGrid) {
        self.occupied_near.iter_mut().for_each(|c| *c = 0);
        let (w, h) = (self.width as i32, self.height as i32);
        for k in 0..self.log_odds.len() {
            if self.classify(self.log_odds[k]) != CellState::Occupied {
                continue;
            }
            let (ci, cj) = ((k % self.width) as i32, (k / self.width) as i32);
            for &(di, dj) in &self.disc {
                let (i, j) = (ci + di, cj + dj);
                if i >= 0 && j >= 0 && i < w && j < h {
                    self.occupied_near[j as usize * self.width + i as usize] += 1;
                }
            }
        }
        for k in 0..self.log_odds.len() {
            grid.set_navigable((k % self.width, k / self.width), self.navigable_value(k));
        }
    }

    /// Number of stored scans.
    pub fn stored_scans(&self) -> usize {
        self.scans.len()
    }
}

/// Fills `out` with, for each ray of `s`, whether it is a max-range reading inside a run of at
/// least `min_run` consecutive max-range readings (a scan covering the full circle wraps
/// around; dropouts end a run).
fn max_range_runs(s: &StoredScan, min_run: usize, out: &mut Vec<bool>) {
    let n = s.ranges_m.len();
    out.clear();
    out.extend(
        s.ranges_m
            .iter()
            .map(|&r| !r.is_nan() && f64::from(r) >= s.max_range_m),
    );
    if min_run <= 1 || n == 0 {
        return;
    }
    let inc = s.angle_increment_rad.abs();
    let full_circle = (n as f64 * inc - std::f64::consts::TAU).abs() < 0.5 * inc;
    let lead = out.iter().take_while(|&&m| m).count();
    let tail = out.iter().rev().take_while(|&&m| m).count();
    let mut k = 0;
    while k < n {
        if !out[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < n && out[k] {
            k += 1;
        }
        // A full-circle scan's first and last runs are one run (unless the run is the scan).
        let len = if full_circle && lead < n && (start == 0 || k == n) {
            lead + tail
        } else {
            k - start
        };
        if len < min_run {
            out[start..k].iter_mut().for_each(|m| *m = false);
        }
    }
}
