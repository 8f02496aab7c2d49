//! Geometry: ray casts, collisions, line of sight, inflation, components, geodesics.

use nalgebra::{Point2, Vector2};
use nlslam_world::*;

fn manual() -> Generator {
    Generator {
        kind: GeneratorKind::Manual,
        version: "test".into(),
        seed: None,
        source: None,
    }
}

/// Outer walls of a `w`×`h` box (inner faces at 0 and w/h), 0.1 m thick.
fn walls(w: f64, h: f64) -> Vec<Polygon> {
    let t = 0.1;
    vec![
        Polygon::rect([-t, -t], [w + t, 0.0]),
        Polygon::rect([-t, h], [w + t, h + t]),
        Polygon::rect([-t, 0.0], [0.0, h]),
        Polygon::rect([w, 0.0], [w + t, h]),
    ]
}

/// 10×6 m box split by a wall at x = 5 (4.95..5.05) with a doorway for y in [2, 3].
fn two_rooms() -> World {
    let mut w = World::new("two_rooms", manual());
    w.obstacles = walls(10.0, 6.0);
    w.obstacles.push(Polygon::rect([4.95, 0.0], [5.05, 2.0]));
    w.obstacles.push(Polygon::rect([4.95, 3.0], [5.05, 6.0]));
    w.rooms = vec![
        Room {
            name: "west".into(),
            kind: "living room".into(),
            polygon: Polygon::rect([0.0, 0.0], [5.0, 6.0]),
        },
        Room {
            name: "east".into(),
            kind: "kitchen".into(),
            polygon: Polygon::rect([5.0, 0.0], [10.0, 6.0]),
        },
    ];
    w.doorways = vec![Doorway {
        segment: [[5.0, 2.0], [5.0, 3.0]],
        rooms: ["west".into(), "east".into()],
    }];
    w.objects = vec![
        obj(0, "sofa", [2.0, 5.0], [2.0, 0.8], true, "west"),
        obj(1, "rug", [2.0, 3.0], [1.5, 1.0], false, "west"),
        obj(2, "television", [8.0, 5.5], [1.2, 0.3], true, "east"),
        obj(3, "chair", [8.0, 3.0], [0.5, 0.5], true, "east"),
    ];
    w.validate().unwrap();
    w
}

fn obj(
    id: u32,
    cat: &str,
    p: [f64; 2],
    size_m: [f64; 2],
    blocking: bool,
    room: &str,
) -> WorldObject {
    WorldObject {
        id,
        category: cat.into(),
        attributes: vec![],
        position: p,
        yaw_rad: 0.0,
        size_m,
        room: room.into(),
        blocking,
    }
}

#[test]
fn ray_hits_wall_at_known_distance() {
    let s = Scene::new(&two_rooms());
    let h = s
        .cast_ray(Point2::new(1.0, 1.0), Vector2::new(-1.0, 0.0), 10.0)
        .unwrap();
    assert!((h.distance_m - 1.0).abs() < 1e-9, "{h:?}");
    assert_eq!(h.hit, Hit::Obstacle);
    // Towards the inner wall: 3.95 m.
    let h = s
        .cast_ray(Point2::new(1.0, 1.0), Vector2::new(1.0, 0.0), 10.0)
        .unwrap();
    assert!((h.distance_m - 3.95).abs() < 1e-9, "{h:?}");
    assert!((h.point.x - 4.95).abs() < 1e-9);
    // Too short a ray hits nothing.
    assert!(
        s.cast_ray(Point2::new(1.0, 1.0), Vector2::new(1.0, 0.0), 3.0)
            .is_none()
    );
}

#[test]
fn ray_through_doorway_hits_object_not_rug() {
    let s = Scene::new(&two_rooms());
    // Along y = 3.0 from the west room: passes the rug (non-blocking) and the doorway's top
    // jamb edge at y=3... use y = 2.9 instead, inside the opening, to reach the chair at x=7.75.
    let h = s
        .cast_ray(Point2::new(1.0, 2.9), Vector2::new(1.0, 0.0), 20.0)
        .unwrap();
    assert_eq!(h.hit, Hit::Object(3));
    assert!((h.distance_m - 6.75).abs() < 1e-9, "{h:?}");
    // Diagonal ray: distance = |Δ| along the direction.
    let d = Vector2::new(1.0, 1.0).normalize();
    let h = s.cast_ray(Point2::new(9.0, 0.5), d, 20.0).unwrap();
    let expected = std::f64::consts::SQRT_2; // hits the east wall at x = 10, y = 1.5
    assert!((h.distance_m - expected).abs() < 1e-9, "{h:?}");
}

#[test]
fn disc_collision_near_walls_and_objects() {
    let s = Scene::new(&two_rooms());
    assert!(!s.disc_collides(Point2::new(1.0, 1.0), 0.18));
    assert!(s.disc_collides(Point2::new(0.1, 1.0), 0.18));
    assert!(!s.disc_collides(Point2::new(0.19, 1.0), 0.18));
    assert_eq!(
        s.disc_collision(Point2::new(8.0, 2.6), 0.18),
        Some(Hit::Object(3))
    );
    // Rugs do not block.
    assert!(!s.disc_collides(Point2::new(2.0, 3.0), 0.18));
    // Through the doorway centre the robot fits.
    assert!(!s.disc_collides(Point2::new(5.0, 2.5), 0.18));
    assert!(s.disc_collides(Point2::new(5.0, 2.1), 0.18));
}

#[test]
fn line_of_sight() {
    let s = Scene::new(&two_rooms());
    // Television seen from the east room, not from behind the wall.
    assert!(
        !s.visible(Point2::new(8.0, 1.0), 2),
        "chair at (8,3) is in the way"
    );
    assert!(s.visible(Point2::new(7.0, 1.0), 2));
    assert!(!s.visible(Point2::new(2.0, 1.0), 2));
    // The chair itself is visible; the rug (non-blocking) too, and it does not occlude.
    assert!(s.visible(Point2::new(8.0, 1.0), 3));
    assert!(s.visible(Point2::new(2.0, 1.0), 1));
    assert!(
        s.visible(Point2::new(2.0, 1.0), 0),
        "sofa seen across the rug"
    );
    assert!(!s.visible(Point2::new(2.0, 1.0), 99));
}

#[test]
fn inflation_keeps_robot_radius_clearance() {
    let w = two_rooms();
    let nav = NavigableGrid::from_world(&w, &GridConfig::default()).unwrap();
    assert!(nav.is_navigable(Point2::new(1.0, 1.0)));
    assert!(nav.is_navigable(Point2::new(0.3, 1.0)));
    assert!(!nav.is_navigable(Point2::new(0.1, 1.0)));
    assert!(!nav.is_navigable(Point2::new(0.17, 1.0)));
    // Every navigable cell centre is collision-free for the robot disc.
    let s = Scene::new(&w);
    let g = nav.geometry;
    let mut checked = 0;
    for iy in (0..g.height).step_by(3) {
        for ix in (0..g.width).step_by(3) {
            if nav.is_navigable_cell(ix, iy) {
                assert!(!s.disc_collides(g.center(ix, iy), 0.18), "cell {ix},{iy}");
                checked += 1;
            }
        }
    }
    assert!(checked > 500);
    // Non-blocking rug stays navigable; blocking chair does not.
    assert!(nav.is_navigable(Point2::new(2.0, 3.0)));
    assert!(!nav.is_navigable(Point2::new(8.0, 3.0)));
    let nn = nav.nearest_navigable(Point2::new(8.0, 3.0)).unwrap();
    assert!(nav.is_navigable(nn));
    let d = (nn - Point2::new(8.0, 3.0)).norm();
    assert!(d > 0.25 + 0.18 - 0.05 && d < 0.25 + 0.18 + 0.08, "{d}");
}

#[test]
fn components_of_open_and_sealed_rooms() {
    let w = two_rooms();
    let nav = NavigableGrid::from_world(&w, &GridConfig::default()).unwrap();
    assert_eq!(nav.num_components(), 1, "{:?}", nav.component_sizes());
    // Seal the doorway: two components.
    let mut sealed = w.clone();
    sealed
        .obstacles
        .push(Polygon::rect([4.95, 1.9], [5.05, 3.1]));
    let nav2 = NavigableGrid::from_world(&sealed, &GridConfig::default()).unwrap();
    assert_eq!(nav2.num_components(), 2);
    assert_ne!(
        nav2.component_of(Point2::new(1.0, 1.0)),
        nav2.component_of(Point2::new(9.0, 1.0))
    );
    // Area: about 5×6 − borders, minus furniture; check the open-room case roughly.
    let a = nav.navigable_area_m2();
    assert!(a > 40.0 && a < 56.0, "{a}");
}

#[test]
fn geodesic_matches_hand_computed_lengths() {
    let w = two_rooms();
    let nav = NavigableGrid::from_world(&w, &GridConfig::default()).unwrap();
    let goal = Point2::new(1.025, 1.025);
    let f = GeodesicField::new(&nav, goal).unwrap();
    // Straight along x and at 45°: exact on an 8-connected grid (cell centres).
    let d = f.distance_m(Point2::new(3.025, 1.025)).unwrap();
    assert!((d - 2.0).abs() < 1e-9, "{d}");
    let d = f.distance_m(Point2::new(3.025, 3.025)).unwrap();
    assert!((d - 2.0 * std::f64::consts::SQRT_2).abs() < 1e-9, "{d}");
    // Other angles: between Euclid and 1.0824 × Euclid (the 8-connected metric's worst case).
    let p = Point2::new(4.025, 2.025);
    let e = (p - goal).norm();
    let d = f.distance_m(p).unwrap();
    assert!(d >= e - 1e-9 && d <= e * 1.0824 + 1e-9, "{d} vs {e}");
    // Through the doorway: at least the taut string around the inflated jamb.
    let start = Point2::new(8.025, 1.025);
    let lower =
        (Point2::new(4.95, 2.2) - goal).norm() + 0.1 + (start - Point2::new(5.05, 2.2)).norm();
    let d = f.distance_m(start).unwrap();
    assert!(d >= lower * 0.98 && d <= lower * 1.09, "{d} vs {lower}");
    // The path's length agrees with the field, every point navigable, ends at the goal.
    let path = f.path_from(start).unwrap();
    assert_eq!(*path.last().unwrap(), goal);
    assert!(path.iter().all(|&q| nav.is_navigable(q)));
    let len = path_length_m(&path);
    assert!((len - d).abs() < 0.06, "{len} vs {d}");
    // Unreachable / invalid.
    assert!(f.distance_m(Point2::new(0.05, 0.05)).is_none());
    assert!(GeodesicField::new(&nav, Point2::new(0.05, 0.05)).is_err());
}

#[test]
fn geodesic_multi_source_radius() {
    let w = two_rooms();
    let nav = NavigableGrid::from_world(&w, &GridConfig::default()).unwrap();
    let f = GeodesicField::within_radius(&nav, Point2::new(2.0, 1.0), 1.0).unwrap();
    assert_eq!(
        f.distance_m(Point2::new(2.025, 1.025)),
        Some((Point2::new(2.025, 1.025) - Point2::new(2.025, 1.025)).norm())
    );
    let d = f.distance_m(Point2::new(4.025, 1.025)).unwrap();
    assert!((d - 1.05).abs() < 0.06, "{d}");
}

#[test]
fn empty_world_and_bad_config_are_errors() {
    let w = World::new("empty", manual());
    assert_eq!(
        NavigableGrid::from_world(&w, &GridConfig::default()).unwrap_err(),
        GridError::EmptyWorld
    );
    let c = GridConfig {
        resolution_m: 0.0,
        ..Default::default()
    };
    let e = NavigableGrid::from_world(&two_rooms(), &c)
        .unwrap_err()
        .to_string();
    assert!(e.contains("resolution_m"), "{e}");
}

/// `Scene::ray_distance_m` (the ray grid, walls cut analytically) must give `cast_ray`'s distance
/// (the compound's BVH, parry's GJK cast on walls): origins on a grid over and beyond every
/// committed world's bounds (inside obstacles too), 64 directions (axis-aligned ones included),
/// ranges 0, 0.3, 4 and 10 m. The same rays hit, and the distances agree to GJK's precision
/// (parry's GJK stops within ~1e-10 of the exact boundary; the half-plane clip is exact to
/// rounding); the objects' boxes take parry's own cast on both sides, so those are bit for bit.
#[test]
fn ray_grid_distance_equals_bvh_cast() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("worlds/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    let mut worlds: Vec<World> = files
        .iter()
        .map(|f| World::load(f).expect("world"))
        .collect();
    worlds.push(two_rooms());
    let (mut rays, mut hits, mut inexact, mut worst) = (0usize, 0usize, 0usize, 0.0_f64);
    for world in &worlds {
        let s = Scene::new(world);
        let (lo, hi) = world.bounds().expect("bounds");
        for a in 0..=14 {
            for b in 0..=14 {
                let o = Point2::new(
                    lo.x - 1.0 + (hi.x - lo.x + 2.0) * a as f64 / 14.0,
                    lo.y - 1.0 + (hi.y - lo.y + 2.0) * b as f64 / 14.0,
                );
                for k in 0..64 {
                    let (sn, cs) = (std::f64::consts::TAU * k as f64 / 64.0).sin_cos();
                    let d = if k % 16 == 0 {
                        Vector2::new(cs.round(), sn.round())
                    } else {
                        Vector2::new(cs, sn)
                    };
                    for max in [0.0, 0.3, 4.0, 10.0] {
                        let bvh = s.cast_ray(o, d, max).map(|h| h.distance_m);
                        let grid = s.ray_distance_m(o, d, max);
                        let at = || format!("{}: from {o:?} along {d:?} max {max}", world.name);
                        assert_eq!(grid.is_some(), bvh.is_some(), "{}", at());
                        if let (Some(g), Some(b)) = (grid, bvh) {
                            assert!((g - b).abs() <= 1e-9, "{}: {g} vs {b}", at());
                            inexact += usize::from(g.to_bits() != b.to_bits());
                            worst = worst.max((g - b).abs());
                        }
                        rays += 1;
                        hits += usize::from(bvh.is_some());
                    }
                }
            }
        }
    }
    // Enough of both outcomes to mean something; the two casts really differ in the last bits
    // on many wall hits (else this test compares a cast with itself).
    assert!(hits > rays / 4 && hits < rays, "{hits} hits of {rays}");
    println!("{inexact} of {hits} hits not bit for bit, worst {worst:e} m");
    assert!(inexact > 0 && worst <= 1e-10, "{inexact} {worst:e}");
}
