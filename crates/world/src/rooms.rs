//! Room segmentation and labelling of occupancy rasters (imported ROS maps and HouseExpo plans),
//! which carry no room labels.
//!
//! **Segmentation (door-gap, by the distance transform).** A free cell farther than
//! `door_width_m / 2` from every obstacle cell is a *core* cell: a door gap (or any passage
//! narrower than `door_width_m`) has no core cells, so the 4-connected components of the core
//! cells are the rooms' interiors, cut apart at their doors. Cores smaller than `min_core_m2` are
//! dropped (alcoves, bulges of a corridor). Every free cell is then given to the nearest core by a
//! multi-source breadth-first growth over free cells (4-connected; ties go to the core of lower
//! index, i.e. the one whose first cell comes first in row-major order from the bottom row), so
//! the rooms partition the free space reachable from a core, and meet in the door gaps. Regions
//! under `min_room_m2` are left out. Two regions that touch share a **doorway**: the segment
//! spanning the cells on their common boundary.
//!
//! **Outline.** A room's polygon is the outer boundary of its cells (holes, i.e. furniture
//! footprints and pillars inside the room, filled), traced counter-clockwise along cell edges with
//! collinear vertices removed: a simple rectilinear polygon (it may touch itself at a vertex).
//!
//! **Labelling** (by area, shape and adjacency, applied in this order):
//! 1. *hallway*: an elongated region (bounding-box aspect ≥ `hallway_aspect` and short side
//!    ≤ `hallway_max_width_m`) or a sparse one (cells fill < `hallway_max_fill` of the bounding
//!    box) touching at least three other regions;
//! 2. *building* plans (at least `office_min_rooms` regions with median area under
//!    `office_max_median_m2`, e.g. Willow Garage): the largest room is the *lobby*, the second
//!    largest the *meeting room*, the rest *offices*;
//! 3. otherwise (houses): rooms under `bathroom_max_m2` are *bathrooms*; the largest room is the
//!    *living room*; the largest room adjacent to it (at least `kitchen_min_m2`) the *kitchen*;
//!    the next largest adjacent one the *dining room*; the rest *bedrooms*.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};

/// Parameters of [`segment_rooms`] and [`label_rooms`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmentConfig {
    /// Passages narrower than this separate rooms, metres. Default 1.0 (doors are 0.7–0.9 m).
    pub door_width_m: f64,
    /// Least area of a room's core (cells farther than `door_width_m / 2` from obstacles), m².
    /// Default 1.0.
    pub min_core_m2: f64,
    /// Least area of a room, m². Default 2.0.
    pub min_room_m2: f64,
    /// Bounding-box aspect ratio from which an elongated region is a hallway. Default 3.0.
    pub hallway_aspect: f64,
    /// Widest short side of an elongated hallway's bounding box, metres. Default 2.5.
    pub hallway_max_width_m: f64,
    /// A region filling less than this share of its bounding box, touching ≥ 3 others, is a
    /// hallway. Default 0.4.
    pub hallway_max_fill: f64,
    /// Rooms under this area are bathrooms (houses), m². Default 5.0.
    pub bathroom_max_m2: f64,
    /// Least area of the kitchen, m². Default 6.0.
    pub kitchen_min_m2: f64,
    /// A plan with at least this many regions ... Default 10.
    pub office_min_rooms: usize,
    /// ... whose median region area is under this is a building (offices), m². Default 25.
    pub office_max_median_m2: f64,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        SegmentConfig {
            door_width_m: 1.0,
            min_core_m2: 1.0,
            min_room_m2: 2.0,
            hallway_aspect: 3.0,
            hallway_max_width_m: 2.5,
            hallway_max_fill: 0.4,
            bathroom_max_m2: 5.0,
            kitchen_min_m2: 6.0,
            office_min_rooms: 10,
            office_max_median_m2: 25.0,
        }
    }
}

/// One segmented room, in cell coordinates of the raster.
#[derive(Debug, Clone, PartialEq)]
pub struct RoomRegion {
    /// Indices `y * width + x` of its cells, increasing.
    pub cells: Vec<usize>,
    /// Floor area, m².
    pub area_m2: f64,
    /// Outer boundary, counter-clockwise, in cell-corner coordinates (multiply by the
    /// resolution for metres from the raster's lower-left corner).
    pub outline: Vec<[usize; 2]>,
    /// Cell bounds `[x0, y0, x1, y1]`, `x1`/`y1` exclusive.
    pub bounds: [usize; 4],
}

/// A doorway between two regions: indices into the region list and the segment's two ends in
/// cell-centre coordinates (metres from the lower-left corner = (c + 0.5) × resolution).
#[derive(Debug, Clone, PartialEq)]
pub struct RegionDoorway {
    /// The two regions, lower index first.
    pub regions: [usize; 2],
    /// Ends of the shared boundary, cell coordinates (may be fractional: cell edges).
    pub segment: [[f64; 2]; 2],
}

/// Segment the free cells (`free[y * width + x]`, row 0 at the bottom) of a raster of
/// `resolution_m` into rooms and the doorways between them (see the module docs).
pub fn segment_rooms(
    free: &[bool],
    width: usize,
    height: usize,
    resolution_m: f64,
    cfg: &SegmentConfig,
) -> (Vec<RoomRegion>, Vec<RegionDoorway>) {
    let n = width * height;
    let cell_m2 = resolution_m * resolution_m;
    let occupied: Vec<bool> = free.iter().map(|f| !f).collect();
    let d2 = crate::grid::squared_distance_transform(&occupied, width, height);
    let r_cells = cfg.door_width_m / 2.0 / resolution_m;
    let core: Vec<bool> = (0..n)
        .map(|i| free[i] && (d2[i] as f64) > r_cells * r_cells)
        .collect();
    let neighbours = |i: usize| {
        let (x, y) = (i % width, i / width);
        let mut v = [usize::MAX; 4];
        if x > 0 {
            v[0] = i - 1;
        }
        if x + 1 < width {
            v[1] = i + 1;
        }
        if y > 0 {
            v[2] = i - width;
        }
        if y + 1 < height {
            v[3] = i + width;
        }
        v
    };
    // Cores: 4-connected components of core cells, large enough.
    const NONE: u32 = u32::MAX;
    let mut label = vec![NONE; n];
    let mut seeds: Vec<Vec<usize>> = Vec::new();
    let mut tmp = vec![NONE; n];
    for s in 0..n {
        if !core[s] || tmp[s] != NONE {
            continue;
        }
        let mut comp = vec![s];
        tmp[s] = 0;
        let mut k = 0;
        while k < comp.len() {
            for j in neighbours(comp[k]) {
                if j != usize::MAX && core[j] && tmp[j] == NONE {
                    tmp[j] = 0;
                    comp.push(j);
                }
            }
            k += 1;
        }
        if comp.len() as f64 * cell_m2 >= cfg.min_core_m2 {
            seeds.push(comp);
        }
    }
    // Multi-source growth over free cells.
    let mut queue = VecDeque::new();
    for (l, comp) in seeds.iter().enumerate() {
        for &c in comp {
            label[c] = l as u32;
            queue.push_back(c);
        }
    }
    while let Some(c) = queue.pop_front() {
        for j in neighbours(c) {
            if j != usize::MAX && free[j] && label[j] == NONE {
                label[j] = label[c];
                queue.push_back(j);
            }
        }
    }
    // Regions, dropping small ones.
    let mut cells: Vec<Vec<usize>> = vec![Vec::new(); seeds.len()];
    for (i, &l) in label.iter().enumerate() {
        if l != NONE {
            cells[l as usize].push(i);
        }
    }
    let mut keep: Vec<Option<usize>> = vec![None; seeds.len()];
    let mut regions = Vec::new();
    for (l, c) in cells.into_iter().enumerate() {
        let area = c.len() as f64 * cell_m2;
        if area < cfg.min_room_m2 {
            continue;
        }
        keep[l] = Some(regions.len());
        let mut b = [usize::MAX, usize::MAX, 0, 0];
        for &i in &c {
            let (x, y) = (i % width, i / width);
            b = [b[0].min(x), b[1].min(y), b[2].max(x + 1), b[3].max(y + 1)];
        }
        let outline = trace_outline(&label, width, height, l as u32, c[0]);
        regions.push(RoomRegion {
            cells: c,
            area_m2: area,
            outline,
            bounds: b,
        });
    }
    // Doorways: boundary edges between two kept regions, spanned by their extreme points.
    let mut shared: BTreeMap<(usize, usize), Vec<[f64; 2]>> = BTreeMap::new();
    for i in 0..n {
        let Some(a) = (label[i] != NONE)
            .then(|| keep[label[i] as usize])
            .flatten()
        else {
            continue;
        };
        let (x, y) = ((i % width) as f64, (i / width) as f64);
        for (j, mid) in [
            (neighbours(i)[1], [x + 1.0, y + 0.5]),
            (neighbours(i)[3], [x + 0.5, y + 1.0]),
        ] {
            if j == usize::MAX || label[j] == NONE {
                continue;
            }
            let Some(b) = keep[label[j] as usize] else {
                continue;
            };
            if a != b {
                shared.entry((a.min(b), a.max(b))).or_default().push(mid);
            }
        }
    }
    let doorways = shared
        .into_iter()
        .filter_map(|((a, b), pts)| {
            // The two boundary points farthest apart (O(k²) on a short list; k ≤ a few dozen
            // for a door, capped for long shared walls of open plans).
            let step = (pts.len() / 64).max(1);
            let pts: Vec<[f64; 2]> = pts.into_iter().step_by(step).collect();
            let mut best = (0.0, pts[0], pts[0]);
            for (k, p) in pts.iter().enumerate() {
                for q in &pts[k + 1..] {
                    let d = (p[0] - q[0]).hypot(p[1] - q[1]);
                    if d > best.0 {
                        best = (d, *p, *q);
                    }
                }
            }
            (best.0 > 0.0).then_some(RegionDoorway {
                regions: [a, b],
                segment: [best.1, best.2],
            })
        })
        .collect();
    (regions, doorways)
}

/// The outer boundary of the cells labelled `l` (4-connected, containing `first`, its lowest
/// row-major cell), counter-clockwise in cell-corner coordinates, collinear vertices removed.
fn trace_outline(label: &[u32], w: usize, h: usize, l: u32, first: usize) -> Vec<[usize; 2]> {
    let inside = |x: isize, y: isize| {
        x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && label[y as usize * w + x as usize] == l
    };
    // Start at the lower-left corner of `first` (the lowest, then leftmost, cell): its bottom
    // edge is on the outer boundary, heading +x.
    let (sx, sy) = ((first % w) as isize, (first / w) as isize);
    let start = (sx, sy);
    let mut p = start;
    let mut dir: (isize, isize) = (1, 0);
    let mut pts = vec![[sx as usize, sy as usize]];
    // Walk with the region on the left. At each corner, look at the two cells ahead (left and
    // right of the heading) and turn right first, then straight, then left.
    let limit = 4 * (w + 1) * (h + 1);
    for _ in 0..limit {
        p = (p.0 + dir.0, p.1 + dir.1);
        if p == start {
            break;
        }
        // Cells around corner p relative to heading: ahead-left and ahead-right.
        let cell = |dx: isize, dy: isize| -> (isize, isize) {
            // The cell whose lower-left corner is p + (dx, dy) offset in {-1, 0}.
            (p.0 + dx, p.1 + dy)
        };
        let (al, ar) = match dir {
            (1, 0) => (cell(0, 0), cell(0, -1)),
            (0, 1) => (cell(-1, 0), cell(0, 0)),
            (-1, 0) => (cell(-1, -1), cell(-1, 0)),
            _ => (cell(0, -1), cell(-1, -1)),
        };
        let right = (dir.1, -dir.0);
        let left = (-dir.1, dir.0);
        let new_dir = if inside(ar.0, ar.1) {
            right
        } else if inside(al.0, al.1) {
            dir
        } else {
            left
        };
        if new_dir != dir {
            pts.push([p.0 as usize, p.1 as usize]);
        }
        dir = new_dir;
    }
    pts
}

/// Room kinds for `regions` (doorways give the adjacency) by the rule of the module docs;
/// `resolution_m` converts the cell bounds to metres.
pub fn label_rooms(
    regions: &[RoomRegion],
    doorways: &[RegionDoorway],
    resolution_m: f64,
    cfg: &SegmentConfig,
) -> Vec<&'static str> {
    let n = regions.len();
    let mut adj = vec![Vec::new(); n];
    for d in doorways {
        adj[d.regions[0]].push(d.regions[1]);
        adj[d.regions[1]].push(d.regions[0]);
    }
    let mut kind: Vec<Option<&'static str>> = vec![None; n];
    for (i, r) in regions.iter().enumerate() {
        let [x0, y0, x1, y1] = r.bounds;
        let (a, b) = (
            (x1 - x0) as f64 * resolution_m,
            (y1 - y0) as f64 * resolution_m,
        );
        let (long, short) = (a.max(b), a.min(b));
        let fill = r.area_m2 / (a * b).max(1e-9);
        if (long / short.max(1e-9) >= cfg.hallway_aspect && short <= cfg.hallway_max_width_m)
            || (fill < cfg.hallway_max_fill && adj[i].len() >= 3)
        {
            kind[i] = Some("hallway");
        }
    }
    // Remaining rooms, largest first (ties: lower index).
    let mut order: Vec<usize> = (0..n).filter(|&i| kind[i].is_none()).collect();
    order.sort_by(|&a, &b| {
        regions[b]
            .area_m2
            .total_cmp(&regions[a].area_m2)
            .then(a.cmp(&b))
    });
    let mut areas: Vec<f64> = regions.iter().map(|r| r.area_m2).collect();
    areas.sort_by(f64::total_cmp);
    let median = areas.get(n / 2).copied().unwrap_or(0.0);
    if n >= cfg.office_min_rooms && median < cfg.office_max_median_m2 {
        for (k, &i) in order.iter().enumerate() {
            kind[i] = Some(match k {
                0 => "lobby",
                1 => "meeting room",
                _ => "office",
            });
        }
    } else {
        let mut living = None;
        for &i in &order {
            if regions[i].area_m2 < cfg.bathroom_max_m2 {
                kind[i] = Some("bathroom");
            } else if living.is_none() {
                kind[i] = Some("living room");
                living = Some(i);
            }
        }
        if let Some(lv) = living {
            let mut next: Vec<usize> = order
                .iter()
                .copied()
                .filter(|&i| kind[i].is_none() && adj[lv].contains(&i))
                .collect();
            next.retain(|&i| regions[i].area_m2 >= cfg.kitchen_min_m2);
            for (k, &i) in next.iter().take(2).enumerate() {
                kind[i] = Some(if k == 0 { "kitchen" } else { "dining room" });
            }
        }
        for k in kind.iter_mut().filter(|k| k.is_none()) {
            *k = Some("bedroom");
        }
    }
    kind.into_iter().map(|k| k.unwrap_or("bedroom")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two 3 m × 2 m rooms joined by a 0.8 m door in a 0.1 m wall, at 0.1 m cells.
    fn two_rooms() -> (Vec<bool>, usize, usize) {
        let (w, h) = (63, 22);
        let mut free = vec![false; w * h];
        for y in 1..21 {
            for x in 1..62 {
                free[y * w + x] = x != 31 || (7..15).contains(&y);
            }
        }
        (free, w, h)
    }

    #[test]
    fn a_door_gap_splits_two_rooms_with_one_doorway() {
        let (free, w, h) = two_rooms();
        let (rooms, doors) = segment_rooms(&free, w, h, 0.1, &SegmentConfig::default());
        assert_eq!(rooms.len(), 2, "{rooms:?}");
        let total: usize = rooms.iter().map(|r| r.cells.len()).sum();
        assert_eq!(total, free.iter().filter(|f| **f).count());
        for r in &rooms {
            assert!((r.area_m2 - 6.0).abs() < 0.5, "{}", r.area_m2);
            // The outline encloses exactly the region's cells (no holes here).
            let o = &r.outline;
            let twice: i64 = (0..o.len())
                .map(|k| {
                    let (a, b) = (o[k], o[(k + 1) % o.len()]);
                    a[0] as i64 * b[1] as i64 - b[0] as i64 * a[1] as i64
                })
                .sum();
            assert_eq!(twice, 2 * r.cells.len() as i64, "{o:?}");
        }
        assert_eq!(doors.len(), 1);
        let [a, b] = doors[0].segment;
        let width = (a[0] - b[0]).hypot(a[1] - b[1]) * 0.1;
        assert!((0.6..=0.9).contains(&width), "{width}");
    }

    #[test]
    fn outline_fills_holes_and_follows_an_l_shape() {
        // An L of cells with a one-cell hole.
        let (w, h) = (6, 6);
        let mut label = vec![u32::MAX; w * h];
        for y in 0..6 {
            for x in 0..6 {
                if x < 3 || y < 3 {
                    label[y * w + x] = 0;
                }
            }
        }
        label[w + 1] = u32::MAX;
        let o = trace_outline(&label, w, h, 0, 0);
        assert_eq!(
            o,
            vec![[0, 0], [6, 0], [6, 3], [3, 3], [3, 6], [0, 6]],
            "{o:?}"
        );
    }

    #[test]
    fn labels_follow_area_shape_and_adjacency() {
        let r = |x1: usize, y1: usize| RoomRegion {
            cells: vec![0; x1 * y1],
            area_m2: (x1 * y1) as f64,
            outline: vec![],
            bounds: [0, 0, x1, y1],
        };
        // living 5×5, kitchen 3×3 (adjacent), bath 2×2, hallway 8×1, bedroom 3×3 (not adjacent).
        let regions = vec![r(5, 5), r(3, 3), r(2, 2), r(8, 1), r(3, 3)];
        let d = |a, b| RegionDoorway {
            regions: [a, b],
            segment: [[0.0, 0.0], [1.0, 0.0]],
        };
        let doors = vec![d(0, 1), d(0, 3), d(2, 3), d(3, 4)];
        let k = label_rooms(&regions, &doors, 1.0, &SegmentConfig::default());
        assert_eq!(
            k,
            vec!["living room", "kitchen", "bathroom", "hallway", "bedroom"]
        );
    }
}
