//! Fixture worlds and an episode loop for the baselines' tests: hand-built box rooms, the real
//! simulator (oracle or noisy detector), the agent crate's navigator.
#![allow(dead_code)]

use nlslam_episodes::Episode;
use nlslam_language::InferredGraph;
use nlslam_nav::{Navigator, NavigatorConfig, PlanningGrid};
use nlslam_sim::{Aabb, Agent, BoxScene, DetectorMode, Geometry, SimConfig, Simulator};
use nlslam_world::{Vocabulary, WorldObject};
use std::sync::Arc;

/// One fixture: geometry, landmarks, the episode.
pub struct Fixture {
    pub scene: BoxScene,
    pub landmarks: Vec<WorldObject>,
    pub episode: Episode,
    pub config: SimConfig,
}

/// The navigable grid of a scene: cells whose centre keeps the robot disc clear, 0.1 m.
pub fn nav_grid(scene: &BoxScene, size: [f64; 2], radius_m: f64) -> Arc<PlanningGrid> {
    let res = 0.1;
    let (w, h) = (
        (size[0] / res).round() as usize,
        (size[1] / res).round() as usize,
    );
    let mut nav = vec![false; w * h];
    for j in 0..h {
        for i in 0..w {
            let c = [(i as f64 + 0.5) * res, (j as f64 + 0.5) * res];
            nav[j * w + i] = !scene.disc_collides(c, radius_m);
        }
    }
    Arc::new(PlanningGrid::new([0.0, 0.0], res, w, h, nav).unwrap())
}

fn object(scene: &mut BoxScene, id: u32, c: [f64; 2], size: [f64; 2]) {
    scene.objects.push((id, Aabb::centred(c, size), true));
}

fn graph(json: serde_json::Value) -> InferredGraph {
    serde_json::from_value(json).unwrap()
}

fn episode(id: &str, start: [f64; 3], goal: [f64; 2], gold: InferredGraph) -> Episode {
    Episode {
        id: id.into(),
        world: "fixture".into(),
        start: start.into(),
        goal_object: 2,
        goal,
        reference_path: vec![[start[0], start[1]], goal],
        instruction: String::new(),
        gold,
        tags: vec![],
        gold_waypoint_poses: vec![],
        gold_landmark_objects: vec![],
    }
}

fn oracle_config() -> SimConfig {
    let mut c = SimConfig::default();
    c.detector.mode = DetectorMode::Oracle;
    c
}

/// One 8 m × 6 m room: "go forward to the blue chair, turn left, stop at the wooden table".
/// Start (1, 3) facing +x; chair at (4.5, 3); table at (3.6, 5.4); goal next to the table.
pub fn single_room() -> Fixture {
    let mut scene = BoxScene::room(8.0, 6.0, 0.2);
    object(&mut scene, 1, [4.5, 3.0], [0.5, 0.5]);
    object(&mut scene, 2, [3.6, 5.4], [1.2, 0.8]);
    let landmarks = vec![
        WorldObject {
            attributes: vec!["blue".into()],
            ..WorldObject::point(1, "chair", [4.5, 3.0])
        },
        WorldObject {
            attributes: vec!["wooden".into()],
            ..WorldObject::point(2, "table", [3.6, 5.4])
        },
    ];
    let gold = graph(serde_json::json!({
        "waypoints": ["w0", "w1", "w2", "w3"],
        "landmarks": [
            {"id": "l0", "phrase": "blue chair", "category": "chair", "attributes": ["blue"]},
            {"id": "l1", "phrase": "wooden table", "category": "table", "attributes": ["wooden"]}
        ],
        "transitions": [
            {"from": "w0", "to": "w1", "action": "forward"},
            {"from": "w1", "to": "w2", "action": "turn_left"},
            {"from": "w2", "to": "w3", "action": "go_to"}
        ],
        "relations": [
            {"waypoint": "w1", "landmark": "l0", "relation": "at"},
            {"waypoint": "w3", "landmark": "l1", "relation": "at"}
        ]
    }));
    Fixture {
        scene,
        landmarks,
        episode: episode("single-room", [1.0, 3.0, 0.0], [3.6, 4.6], gold),
        config: oracle_config(),
    }
}

/// Two 5 m × 6 m rooms side by side, a wall at x = 5 m with a door at y ∈ [2.5, 3.5]:
/// "stop at the wooden table"; the table is in the right room at (8.5, 5.2), out of sight from
/// the start (1, 1) facing +x.
pub fn two_rooms() -> Fixture {
    let mut scene = BoxScene::room(10.0, 6.0, 0.2);
    scene.walls.push(Aabb {
        min: [4.9, 0.0],
        max: [5.1, 2.5],
    });
    scene.walls.push(Aabb {
        min: [4.9, 3.5],
        max: [5.1, 6.0],
    });
    object(&mut scene, 1, [2.5, 5.3], [0.5, 0.5]);
    object(&mut scene, 2, [8.5, 5.2], [1.2, 0.8]);
    let landmarks = vec![
        WorldObject {
            attributes: vec!["blue".into()],
            ..WorldObject::point(1, "chair", [2.5, 5.3])
        },
        WorldObject {
            attributes: vec!["wooden".into()],
            ..WorldObject::point(2, "table", [8.5, 5.2])
        },
    ];
    let gold = graph(serde_json::json!({
        "waypoints": ["w0", "w1"],
        "landmarks": [
            {"id": "l0", "phrase": "wooden table", "category": "table", "attributes": ["wooden"]}
        ],
        "transitions": [{"from": "w0", "to": "w1", "action": "go_to"}],
        "relations": [{"waypoint": "w1", "landmark": "l0", "relation": "at"}]
    }));
    Fixture {
        scene,
        landmarks,
        episode: episode("two-rooms", [1.0, 1.0, 0.0], [8.5, 4.5], gold),
        config: oracle_config(),
    }
}

/// The navigable grid of a fixture and a planner navigator on it.
pub fn grid_and_navigator(f: &Fixture, size: [f64; 2]) -> (Arc<PlanningGrid>, Navigator) {
    grid_and_navigator_with(f, size, NavigatorConfig::default())
}

/// [`grid_and_navigator`] with the navigator planning on the known map (the ablation).
pub fn grid_and_navigator_known(f: &Fixture, size: [f64; 2]) -> (Arc<PlanningGrid>, Navigator) {
    let config = NavigatorConfig {
        map: nlslam_nav::MapSetting::Known,
        ..NavigatorConfig::default()
    };
    grid_and_navigator_with(f, size, config)
}

fn grid_and_navigator_with(
    f: &Fixture,
    size: [f64; 2],
    config: NavigatorConfig,
) -> (Arc<PlanningGrid>, Navigator) {
    let grid = nav_grid(&f.scene, size, f.config.robot.radius_m);
    let nav = Navigator::planner(&grid, config);
    (grid, nav)
}

/// What an episode run produced: the episode loop's own record.
pub type Outcome = nlslam_rollout::Rollout;

/// Run one episode of `agent` in the fixture with `seed`, at most `max_steps` actions, through
/// the episode loop every method runs in.
pub fn run(f: &Fixture, agent: &mut dyn Agent, seed: u64, max_steps: usize) -> Outcome {
    let s = f.episode.start.to_array();
    let start = nalgebra::Isometry2::new(nalgebra::Vector2::new(s[0], s[1]), s[2]);
    let mut sim = Simulator::from_parts(
        &f.scene,
        f.landmarks.clone(),
        Vocabulary::builtin(),
        start,
        &f.config,
        seed,
        &f.episode.id,
    )
    .unwrap();
    // Every agent here gets the truth: only the oracle and `localization = true_pose` read it.
    nlslam_rollout::roll_out(&mut sim, agent, max_steps, true)
}
