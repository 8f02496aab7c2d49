//! Closed-loop episodes in small hand-built worlds with fixed seeds.

use nlslam_agent::{AgentConfig, AssociationMode, NavGrid, NlSlamAgent, run_episode};
use nlslam_sim::{Aabb, BoxScene, DetectorMode, Landmark, SimConfig, Simulator};
use nlslam_world::Vocabulary;

struct World {
    scene: BoxScene,
    landmarks: Vec<Landmark>,
}

fn object(
    scene: &mut BoxScene,
    lms: &mut Vec<Landmark>,
    id: u32,
    cat: &str,
    attrs: &[&str],
    c: [f64; 2],
    blocking: bool,
) {
    scene
        .objects
        .push((id, Aabb::centred(c, [0.5, 0.5]), blocking));
    lms.push(Landmark {
        id,
        category: cat.into(),
        attributes: attrs.iter().map(|s| s.to_string()).collect(),
        position: c,
    });
}

fn sim_config(mode: DetectorMode) -> SimConfig {
    let mut c = SimConfig::default();
    c.detector.mode = mode;
    c
}

/// Runs one episode; returns (final true position, stopped, steps).
fn run(
    w: &World,
    instruction: &str,
    start: [f64; 3],
    config: AgentConfig,
    mode: DetectorMode,
    seed: u64,
) -> ([f64; 2], bool, usize, NlSlamAgent) {
    let sc = sim_config(mode);
    let grid =
        NavGrid::from_geometry(&w.scene, [0.0, 0.0], [10.0, 8.0], 0.05, sc.robot.radius_m).unwrap();
    let spec = nlslam_language::parse(instruction).unwrap().graph;
    let mut agent = NlSlamAgent::new(config, spec, start, &grid, seed, "ep").unwrap();
    let iso = nalgebra::Isometry2::new(nalgebra::Vector2::new(start[0], start[1]), start[2]);
    let mut sim = Simulator::from_parts(
        &w.scene,
        w.landmarks.clone(),
        Vocabulary::builtin(),
        iso,
        &sc,
        seed,
        "ep",
    )
    .unwrap();
    let out = run_episode(&mut sim, &mut agent, 500);
    (
        *out.path.last().unwrap(),
        out.stopped,
        out.actions.len(),
        agent,
    )
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn distinct_world() -> World {
    let mut scene = BoxScene::room(10.0, 8.0, 0.2);
    let mut lms = Vec::new();
    object(&mut scene, &mut lms, 1, "chair", &["red"], [6.0, 2.0], true);
    object(&mut scene, &mut lms, 2, "sofa", &["blue"], [6.0, 6.5], true);
    object(&mut scene, &mut lms, 3, "plant", &[], [1.0, 7.0], true);
    World {
        scene,
        landmarks: lms,
    }
}

#[test]
fn oracle_detector_reaches_the_goal_on_hand_checked_episodes() {
    let w = distinct_world();
    let cases: [(&str, [f64; 3], [f64; 2]); 2] = [
        (
            "go forward to the red chair and stop.",
            [1.0, 2.0, 0.0],
            [6.0, 2.0],
        ),
        (
            "go forward to the red chair. turn left. stop at the blue sofa.",
            [1.0, 2.0, 0.0],
            [6.0, 6.5],
        ),
    ];
    for (text, start, goal) in cases {
        for seed in 0..3 {
            let (end, stopped, steps, agent) = run(
                &w,
                text,
                start,
                AgentConfig::default(),
                DetectorMode::Oracle,
                seed,
            );
            eprintln!(
                "{text} seed {seed}: end {end:?} stopped {stopped} steps {steps} stats {:?} err {:?}",
                agent.stats(),
                agent.last_error()
            );
            assert!(stopped, "{text}: did not stop");
            assert!(
                dist(end, goal) < 1.5,
                "{text} seed {seed}: ended at {end:?}, goal {goal:?}"
            );
        }
    }
}
