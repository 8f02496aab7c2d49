//! The sensed map: what a scan marks, that an unseen wall is absent (and the planner walks into
//! the unknown toward it), that incremental inflation equals a rebuild, the map after a loop
//! closure, and a closed loop in the simulator that reaches a goal behind a wall it discovers.

use nalgebra::{Isometry2, Vector2};
use nlslam_nav::{
    CellState, MapSetting, NavDecision, Navigator, NavigatorConfig, PlanningGrid, SensedMap,
    SensedMapConfig,
};
use nlslam_seed::{Purpose, Stream};
use nlslam_sim::{
    Aabb, BoxScene, Pose2, RangeScan, RangeSensor, RangeSensorConfig, SimConfig, Simulator,
};
use nlslam_world::Vocabulary;

/// A 6 m × 4 m room with a wall across x ∈ [3.0, 3.1] from y = 0 to 3 (gap above).
fn scene() -> BoxScene {
    let mut s = BoxScene::room(6.0, 4.0, 0.1);
    s.walls.push(Aabb {
        min: [3.0, 0.0],
        max: [3.1, 3.0],
    });
    s
}

fn extent() -> PlanningGrid {
    PlanningGrid::new([-0.2, -0.2], 0.1, 64, 44, vec![false; 64 * 44]).unwrap()
}

fn exact_sensor() -> RangeSensor {
    RangeSensor::new(&RangeSensorConfig {
        range_sigma_m: 0.0,
        range_sigma_per_m: 0.0,
        dropout_prob: 0.0,
        max_range_prob: 0.0,
        ..RangeSensorConfig::default()
    })
}

fn scan(pose: Pose2) -> RangeScan {
    exact_sensor().scan(
        &scene(),
        &pose,
        &mut Stream::new(0, "t", Purpose::RangeSensor),
    )
}

fn known() -> NavigatorConfig {
    NavigatorConfig {
        map: MapSetting::Known,
        ..NavigatorConfig::default()
    }
}

#[test]
fn a_scan_marks_the_wall_it_sees_and_frees_the_space_before_it() {
    let (mut map, mut grid) = SensedMap::new(&extent(), SensedMapConfig::default());
    // At (1.5, 1.5) facing +x: the partition wall's face at x = 3.0 is 1.5 m ahead.
    map.integrate_at(
        &mut grid,
        Pose2::new(1.5, 1.5, 0.0),
        &scan(Pose2::new(1.5, 1.5, 0.0)),
    );
    let cell = |x: f64, y: f64| grid.cell_of([x, y]).unwrap();
    assert_eq!(map.state(cell(3.05, 1.5)), CellState::Occupied);
    assert_eq!(map.state(cell(2.5, 1.5)), CellState::Free);
    assert_eq!(
        map.state(cell(1.0, 1.5)),
        CellState::Unknown,
        "behind the robot"
    );
    // Inflated: the cells within the robot radius of the wall are not navigable.
    assert!(!grid.is_navigable(cell(2.85, 1.5)));
    assert!(grid.is_navigable(cell(2.65, 1.5)));
    // Unknown space is navigable (optimistic), unless configured otherwise.
    assert!(grid.is_navigable(cell(1.0, 1.5)));
    let strict = SensedMapConfig {
        unknown_traversable: false,
        ..SensedMapConfig::default()
    };
    let (mut m2, mut g2) = SensedMap::new(&extent(), strict);
    m2.integrate_at(
        &mut g2,
        Pose2::new(1.5, 1.5, 0.0),
        &scan(Pose2::new(1.5, 1.5, 0.0)),
    );
    assert!(!g2.is_navigable(cell(1.0, 1.5)));
    assert!(g2.is_navigable(cell(2.5, 1.5)));
    assert!(
        g2.is_navigable(cell(1.5, 1.5)),
        "the robot's own footprint is free"
    );
}

#[test]
fn a_wall_never_seen_is_absent_and_the_planner_walks_into_the_unknown_toward_it() {
    let mut nav = Navigator::sensed(&extent(), NavigatorConfig::default());
    // Facing away from the partition wall (−x): the scan sees only the left wall.
    let pose = Pose2::new(2.0, 1.0, std::f64::consts::PI);
    nav.observe_at(pose, &scan(pose));
    let map = nav.sensed_map().unwrap();
    let g = nav.grid();
    for y in [0.5, 1.0, 1.5, 2.5] {
        let c = g.cell_of([3.05, y]).unwrap();
        assert_eq!(map.state(c), CellState::Unknown, "wall cell at y = {y}");
        assert!(g.is_navigable(c));
    }
    assert_eq!(
        map.state(g.cell_of([0.0 - 0.05, 1.0]).unwrap()),
        CellState::Occupied,
        "the wall it faces is mapped"
    );
    // The target behind the partition: the planner heads straight at it through the unknown
    // (on the known map it would go around the top of the wall, y > 3).
    let target = [4.0, 1.0];
    let aim = nav.lookahead_point([2.0, 1.0], target).unwrap();
    assert!(aim[1] < 1.3 && aim[0] > 2.2, "aim {aim:?}");
    let mut known_nav = Navigator::oracle(
        &PlanningGrid::from_geometry(&scene(), [-0.2, -0.2], [6.2, 4.2], 0.1, 0.18).unwrap(),
        known(),
    );
    let known_aim = known_nav.lookahead_point([2.0, 1.0], target).unwrap();
    assert!(
        known_aim[1] > aim[1] + 0.2,
        "known map goes around: {known_aim:?}"
    );
    // Turned toward it, the robot sees the wall and replans around it.
    let facing = Pose2::new(2.0, 1.0, 0.0);
    nav.observe_at(facing, &scan(facing));
    assert_eq!(
        nav.sensed_map()
            .unwrap()
            .state(nav.grid().cell_of([3.05, 1.0]).unwrap()),
        CellState::Occupied
    );
    let aim = nav.lookahead_point([2.0, 1.0], target).unwrap();
    assert!(aim[1] > 1.3 || aim[0] < 2.4, "replanned aim {aim:?}");
}

#[test]
fn incremental_inflation_equals_a_fresh_map_of_the_same_evidence() {
    let config = SensedMapConfig::default();
    let (mut map, mut grid) = SensedMap::new(&extent(), config.clone());
    let poses = [
        [1.0, 1.0, 0.0],
        [1.0, 1.0, 1.2],
        [2.5, 3.5, -0.3],
        [4.5, 1.0, 2.8],
        [4.5, 3.5, -2.0],
        [2.0, 2.0, 0.7],
    ]
    .map(Pose2::from);
    // Noisy scans so that cells flip both ways.
    let sensor = RangeSensor::new(&RangeSensorConfig {
        range_sigma_m: 0.08,
        ..RangeSensorConfig::default()
    });
    let mut rng = Stream::new(1, "flip", Purpose::RangeSensor);
    for round in 0..4 {
        for p in poses {
            let s = sensor.scan(
                &scene(),
                &Pose2::new(p.x_m, p.y_m, p.theta_rad + 0.1 * round as f64),
                &mut rng,
            );
            map.integrate_at(&mut grid, p, &s);
        }
    }
    // Recompute every cell's navigability from the log-odds alone.
    let (w, h) = grid.dims();
    let limit = config.robot_radius_m / 0.1 + std::f64::consts::FRAC_1_SQRT_2;
    for j in 0..h {
        for i in 0..w {
            let mut near = false;
            for dj in -3i64..=3 {
                for di in -3i64..=3 {
                    let (a, b) = (i as i64 + di, j as i64 + dj);
                    if a < 0 || b < 0 || a as usize >= w || b as usize >= h {
                        continue;
                    }
                    if ((di * di + dj * dj) as f64) <= limit * limit
                        && map.state((a as usize, b as usize)) == CellState::Occupied
                    {
                        near = true;
                    }
                }
            }
            assert_eq!(grid.is_navigable((i, j)), !near, "cell {i},{j}");
        }
    }
    assert!(map.counts().2 > 50, "{:?}", map.counts());
}

#[test]
fn after_a_loop_closure_the_map_is_rebuilt_at_the_corrected_poses() {
    let mut nav = Navigator::sensed(&extent(), NavigatorConfig::default());
    // Truth: the robot stands at (1.5, 1.5) facing the partition. Its estimate of the keyframe
    // it scans from is 0.4 m too low in y … and 0.5 m short in x.
    let truth = Pose2::new(1.5, 1.5, 0.0);
    let wrong = Pose2::new(1.0, 1.1, 0.0);
    nav.observe(7, wrong, Pose2::IDENTITY, &scan(truth));
    let cell = |n: &Navigator, x: f64, y: f64| n.grid().cell_of([x, y]).unwrap();
    let state = |n: &Navigator, x: f64, y: f64| n.sensed_map().unwrap().state(cell(n, x, y));
    // The wall is mapped 0.5 m too near, at x ≈ 2.5.
    assert_eq!(state(&nav, 2.55, 1.0), CellState::Occupied);
    assert_ne!(state(&nav, 3.05, 1.5), CellState::Occupied);
    // A correction below the threshold leaves the map alone.
    assert!(!nav.relocalise(|_| Some(Pose2::new(1.1, 1.1, 0.0))));
    assert_eq!(state(&nav, 2.55, 1.0), CellState::Occupied);
    // The loop closure moves keyframe 7 to the truth: the map is rebuilt there.
    assert!(nav.relocalise(|k| (k == 7).then_some(truth)));
    assert_eq!(state(&nav, 3.05, 1.5), CellState::Occupied);
    assert_ne!(state(&nav, 2.55, 1.0), CellState::Occupied);
    assert!(nav.grid().is_navigable(cell(&nav, 2.55, 1.0)));
    let stats = nav.sensed_map().unwrap().stats();
    assert_eq!(
        (stats.rebuilds, nav.sensed_map().unwrap().stored_scans()),
        (1, 1)
    );
    // Unknown anchors keep their pose: no rebuild.
    assert!(!nav.relocalise(|_| None));
}

/// The navigator on the sensed map, fed the simulator's scans at the true pose, reaches a goal
/// behind the partition wall it has to discover, and never plans on the known map.
#[test]
fn closed_loop_reaches_a_goal_behind_a_wall_it_discovers() {
    let s = scene();
    let cfg = SimConfig::default();
    let start = Isometry2::new(Vector2::new(1.0, 1.0), 0.0);
    let mut sim =
        Simulator::from_parts(&s, vec![], Vocabulary::builtin(), start, &cfg, 3, "loop").unwrap();
    let mut nav = Navigator::sensed(&extent(), NavigatorConfig::default());
    let goal = [4.5, 1.0];
    let mut obs = sim.observe();
    let mut steps = 0;
    loop {
        let p = sim.truth().pose;
        nav.observe_at(p, &obs.scan);
        match nav.step(p, goal, obs.collided) {
            NavDecision::Arrived => break,
            NavDecision::Unreachable => panic!("unreachable at step {steps}"),
            NavDecision::Act(a) => obs = sim.step(a),
        }
        steps += 1;
        assert!(steps < 300, "did not arrive: {:?}", sim.truth().pose);
    }
    let end = sim.true_pose();
    assert!((end.x_m - goal[0]).hypot(end.y_m - goal[1]) <= 0.3);
    // It went over the top of the partition (y > 3 somewhere).
    assert!(sim.trajectory().iter().any(|q| q.y_m > 3.0));
    let map = nav.sensed_map().unwrap();
    assert_eq!(
        map.state(nav.grid().cell_of([3.05, 1.0]).unwrap()),
        CellState::Occupied
    );
}

/// The spurious max-range bug: the range sensor sometimes reads max range where a surface is
/// (`sim.range.max_range_prob`); taken as free space, that one ray cleared a 10 m line through
/// furniture, whose never-seen inside (farther than the inflation radius from the seen face)
/// then counted as seen free space, a place to stand: approach points and waypoints landed
/// inside furniture, and the robot walked the house looking for a way in. A lone max-range
/// reading between returns is now ignored; a run of them (open space) still frees its rays.
#[test]
fn spurious_max_range_reading_does_not_free_the_inside_of_furniture() {
    // A 1 m × 1 m table at x ∈ [3, 4], y ∈ [1, 2]; the robot at (1.5, 1.55) faces it.
    let mut table = BoxScene::room(6.0, 4.0, 0.1);
    table.walls.push(Aabb {
        min: [3.0, 1.0],
        max: [4.0, 2.0],
    });
    let pose = Pose2::new(1.5, 1.55, 0.0);
    let mut s = exact_sensor().scan(
        &table,
        &pose,
        &mut Stream::new(0, "t", Purpose::RangeSensor),
    );
    let ahead = s.ranges_m.len() / 2;
    assert!((s.ranges_m[ahead].unwrap() - 1.5).abs() < 1e-9);
    s.ranges_m[ahead] = Some(s.max_range_m);
    let inside = [3.55, 1.55];
    let run = |min_run: usize, scan: &RangeScan| {
        let config = NavigatorConfig {
            sensed: SensedMapConfig {
                max_range_min_run: min_run,
                ..SensedMapConfig::default()
            },
            ..NavigatorConfig::default()
        };
        let mut nav = Navigator::sensed(&extent(), config);
        nav.observe_at(pose, scan);
        nav
    };
    // Before (every max-range reading frees its ray): the table's inside is seen free and
    // navigable, and the place to stand when approaching the table is inside it.
    let old = run(1, &s);
    let c = old.grid().cell_of(inside).unwrap();
    assert_eq!(old.sensed_map().unwrap().state(c), CellState::Free);
    assert!(old.grid().is_navigable(c));
    let stand = old.approach_point([3.5, 1.5], 1.5).unwrap();
    assert!(
        (3.0..=4.0).contains(&stand[0]) && (1.0..=2.0).contains(&stand[1]),
        "{stand:?}"
    );
    // Now: the lone max-range reading is ignored; the inside stays unknown and the place to
    // stand is outside the table (beside it, on space the fan saw past its corner).
    let nav = run(2, &s);
    let map = nav.sensed_map().unwrap();
    assert_eq!(map.state(c), CellState::Unknown);
    assert_eq!(
        map.state(nav.grid().cell_of([5.0, 1.55]).unwrap()),
        CellState::Unknown
    );
    assert_eq!(
        map.state(nav.grid().cell_of([3.05, 1.4]).unwrap()),
        CellState::Occupied
    );
    let stand = nav.approach_point([3.5, 1.5], 1.5).unwrap();
    let in_table = |p: [f64; 2]| (3.0..=4.0).contains(&p[0]) && (1.0..=2.0).contains(&p[1]);
    assert!(!in_table(stand), "{stand:?}");
    // Two neighbouring max-range readings are a run: open space, freed as before.
    s.ranges_m[ahead + 1] = Some(s.max_range_m);
    let nav = run(2, &s);
    assert_eq!(nav.sensed_map().unwrap().state(c), CellState::Free);
}

/// A 360° scan wraps around: its first and last rays are neighbours.
#[test]
fn max_range_runs_wrap_around_a_full_circle_scan() {
    let n = 360;
    let scan = |max_rays: &[usize]| RangeScan {
        angle_min_rad: -std::f64::consts::PI,
        angle_increment_rad: std::f64::consts::TAU / n as f64,
        max_range_m: 10.0,
        ranges_m: (0..n)
            .map(|k| Some(if max_rays.contains(&k) { 10.0 } else { 0.3 }))
            .collect(),
    };
    // Ray 0 points along −x from (1.5, 1.55): the cell 0.8 m behind is crossed by rays 0, 1
    // and n − 1 only (the others return at 0.3 m).
    let probe = [0.7, 1.55];
    let state = |max_rays: &[usize]| {
        let (mut map, mut grid) = SensedMap::new(&extent(), SensedMapConfig::default());
        map.integrate_at(&mut grid, Pose2::new(1.5, 1.55, 0.0), &scan(max_rays));
        map.state(grid.cell_of(probe).unwrap())
    };
    assert_eq!(state(&[0]), CellState::Unknown);
    assert_eq!(state(&[n - 1]), CellState::Unknown);
    assert_eq!(state(&[0, n - 1]), CellState::Free);
    assert_eq!(state(&[0, 1]), CellState::Free);
}
