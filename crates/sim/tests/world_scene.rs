//! The simulator on a real `nlslam_world::World` and its parry2d `Scene`: sliding along
//! polygon walls (including a slanted one), occlusion by walls and furniture, default start.

use nalgebra::{Isometry2, Vector2};
use nlslam_sim::{
    Action, DetectorMode, Geometry, Pose2, Robot, RobotConfig, SimConfig, SimError, Simulator,
    default_start,
};
use nlslam_world::{Generator, GeneratorKind, Polygon, Room, Scene, World, WorldObject};

/// A 6 m × 4 m room with 0.1 m walls, an interior wall stub, a sofa and a television behind
/// the stub.
fn world() -> World {
    let mut w = World::new(
        "test_room",
        Generator {
            kind: GeneratorKind::Manual,
            version: "test".into(),
            seed: None,
            source: None,
        },
    );
    w.obstacles = vec![
        Polygon::rect([-0.1, -0.1], [6.1, 0.0]),
        Polygon::rect([-0.1, 4.0], [6.1, 4.1]),
        Polygon::rect([-0.1, 0.0], [0.0, 4.0]),
        Polygon::rect([6.0, 0.0], [6.1, 4.0]),
        // Interior stub wall at x = 3, from y = 2.5 to 4.
        Polygon::rect([3.0, 2.5], [3.1, 4.0]),
    ];
    w.rooms = vec![Room {
        name: "living".into(),
        kind: "living room".into(),
        polygon: Polygon::rect([0.0, 0.0], [6.0, 4.0]),
    }];
    let obj = |id, category: &str, position, size, blocking| WorldObject {
        id,
        category: category.into(),
        attributes: vec!["black".into()],
        position,
        yaw_rad: 0.0,
        size_m: size,
        room: "living".into(),
        blocking,
    };
    w.objects = vec![
        obj(1, "television", [4.5, 3.5], [1.0, 0.2], true),
        obj(2, "sofa", [4.5, 1.0], [1.6, 0.8], true),
        obj(3, "rug", [2.0, 1.0], [1.5, 1.0], false),
        obj(4, "chair", [5.5, 1.0], [0.5, 0.5], true),
    ];
    w.validate().unwrap();
    w
}

fn oracle() -> SimConfig {
    let mut c = SimConfig::default();
    c.detector.mode = DetectorMode::Oracle;
    c
}

#[test]
fn slides_along_polygon_walls_and_never_enters_them() {
    let w = world();
    let scene = Scene::new(&w);
    let robot = Robot::new(&RobotConfig {
        forward_sigma_m: 0.0,
        forward_heading_sigma_deg: 0.0,
        turn_sigma_deg: 0.0,
        ..RobotConfig::default()
    });
    // Heading 20° below +x towards the bottom wall y = 0 from (0.5, 0.6).
    let heading = -20f64.to_radians();
    let mut p = Pose2::new(0.5, 0.6, heading);
    let mut rng = nlslam_seed::Stream::new(1, "w", nlslam_seed::Purpose::Actuation);
    let mut slid = 0;
    for _ in 0..12 {
        let m = robot.execute(&scene, p, Action::Forward, &mut rng);
        assert!(
            !Geometry::disc_collides(&scene, m.pose.position(), robot.radius_m()),
            "{m:?}"
        );
        if m.collided && m.pose.x_m < 3.5 {
            slid += 1;
            // On the wall: y ≈ r, moving +x by the tangential share of the step.
            assert!((m.pose.y_m - 0.18).abs() < 0.006, "{m:?}");
            assert!(
                m.pose.x_m - p.x_m > 0.25 * heading.cos() - 0.01,
                "{m:?} from {p:?}"
            );
        }
        p = m.pose;
    }
    assert!(slid >= 4, "{slid}");
}

#[test]
fn slanted_wall_slide_follows_the_tangent() {
    let mut w = world();
    // A 45° wall piece through the middle of the free space.
    w.obstacles.push(Polygon(vec![
        [1.0, 1.8],
        [1.1, 1.7],
        [2.1, 2.7],
        [2.0, 2.8],
    ]));
    let scene = Scene::new(&w);
    let robot = Robot::new(&RobotConfig {
        forward_sigma_m: 0.0,
        forward_heading_sigma_deg: 0.0,
        turn_sigma_deg: 0.0,
        ..RobotConfig::default()
    });
    let mut rng = nlslam_seed::Stream::new(1, "w", nlslam_seed::Purpose::Actuation);
    // Drive straight up (+y) into the slanted wall from below its middle.
    let mut p = Pose2::new(1.75, 1.2, std::f64::consts::FRAC_PI_2);
    let mut any = false;
    for _ in 0..4 {
        let m = robot.execute(&scene, p, Action::Forward, &mut rng);
        assert!(!Geometry::disc_collides(&scene, m.pose.position(), 0.18));
        if m.collided {
            any = true;
            let d = [m.pose.x_m - p.x_m, m.pose.y_m - p.y_m];
            // The wall runs along (1, 1)/√2: the slide moves right-and-up, never left.
            assert!(d[0] > 0.0 && d[1] > 0.0, "{d:?}");
        }
        p = m.pose;
    }
    assert!(any);
}

#[test]
fn walls_and_furniture_occlude_in_the_scene() {
    let w = world();
    let scene = Scene::new(&w);
    let cfg = oracle();
    // From (1, 3) facing +x: the television at (4.5, 3.5) is behind the stub wall.
    let start = Isometry2::new(Vector2::new(1.0, 3.0), 0.0);
    let mut sim = Simulator::new(&w, &scene, start, &cfg, 1, "occ").unwrap();
    let seen: Vec<u32> = {
        sim.observe();
        sim.truth().detections.iter().flatten().copied().collect()
    };
    assert!(!seen.contains(&1), "{seen:?}");
    // From (1, 1) facing +x: the chair at (5.5, 1) is behind the sofa; the rug is not a
    // blocker and the sofa is seen.
    let start = Isometry2::new(Vector2::new(0.5, 1.0), 0.0);
    let mut sim = Simulator::new(&w, &scene, start, &cfg, 1, "occ").unwrap();
    let mut seen: Vec<u32> = {
        sim.observe();
        sim.truth().detections.iter().flatten().copied().collect()
    };
    seen.sort();
    assert_eq!(seen, [2, 3]);
    // Occlusion off: the chair and the television (behind the stub wall) appear.
    let mut off = cfg.clone();
    off.detector.occlusion = false;
    let mut sim = Simulator::new(&w, &scene, start, &off, 1, "occ").unwrap();
    let mut seen: Vec<u32> = {
        sim.observe();
        sim.truth().detections.iter().flatten().copied().collect()
    };
    seen.sort();
    assert_eq!(seen, [1, 2, 3, 4]);
}

#[test]
fn start_inside_furniture_is_rejected_and_default_start_is_free() {
    let w = world();
    let scene = Scene::new(&w);
    let e = Simulator::new(
        &w,
        &scene,
        Isometry2::new(Vector2::new(4.5, 1.0), 0.0),
        &SimConfig::default(),
        1,
        "e",
    )
    .err()
    .unwrap();
    assert!(matches!(e, SimError::StartPose { .. }), "{e}");
    let s = default_start(&w, &scene, 0.18).unwrap();
    assert!(!Geometry::disc_collides(
        &scene,
        [s.translation.x, s.translation.y],
        0.18
    ));
    assert_eq!(s, default_start(&w, &scene, 0.18).unwrap());
    // The room centroid (3, 2) is free: that is the pick.
    assert!((s.translation.x - 3.0).abs() < 1e-12 && (s.translation.y - 2.0).abs() < 1e-12);
    // A world with no room and no free space has no start.
    let mut solid = World::new("solid", w.generator.clone());
    solid.obstacles = vec![Polygon::rect([0.0, 0.0], [1.0, 1.0])];
    let solid_scene = Scene::new(&solid);
    assert!(matches!(
        default_start(&solid, &solid_scene, 0.18),
        Err(SimError::NoFreeStart { .. })
    ));
}

/// A long random walk in the scene: never inside an obstacle.
#[test]
fn random_walk_never_penetrates() {
    let w = world();
    let scene = Scene::new(&w);
    let mut cfg = SimConfig::default();
    cfg.robot.forward_heading_sigma_deg = 5.0;
    let start = default_start(&w, &scene, cfg.robot.radius_m).unwrap();
    let mut sim = Simulator::new(&w, &scene, start, &cfg, 7, "walk").unwrap();
    let mut rng = nlslam_seed::Stream::new(7, "walk-plan", nlslam_seed::Purpose::Policy);
    use rand::RngExt;
    let mut collisions = 0;
    for _ in 0..3000 {
        let a = match rng.random_range(0..10) {
            0 | 1 => Action::TurnLeft,
            2 => Action::TurnRight,
            _ => Action::Forward,
        };
        let o = sim.step(a);
        collisions += usize::from(o.collided);
        assert!(!Geometry::disc_collides(
            &scene,
            sim.true_pose().position(),
            0.18
        ));
    }
    assert!(collisions > 50, "{collisions}");
}
