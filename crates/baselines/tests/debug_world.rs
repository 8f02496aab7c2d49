//! Diagnostics on a real world file (ignored by default): `BASELINE_DEBUG=FILE:ID cargo test
//! -p nlslam-baselines --test debug_world -- --ignored --nocapture`.

use nlslam_baselines::objectnav::{ObjectNavAgent, ObjectNavConfig};
use nlslam_baselines::{EmbeddingSimilarity, Localization, ViewConfig};
use nlslam_episodes::Episode;
use nlslam_nav::{NavGrid, Navigator, NavigatorConfig};
use nlslam_sim::{Action, Agent, DetectorMode, SimConfig, Simulator};
use nlslam_world::{GridConfig, NavigableGrid, Scene, World};
use std::sync::Arc;

#[test]
#[ignore]
fn debug_objectnav_on_a_world_episode() {
    let Ok(spec) = std::env::var("BASELINE_DEBUG") else {
        return;
    };
    let (file, id) = spec.split_once(':').unwrap();
    let text = std::fs::read_to_string(file).unwrap();
    let ep: Episode = text
        .lines()
        .map(|l| serde_json::from_str::<Episode>(l).unwrap())
        .find(|e| e.id == id)
        .unwrap();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds/");
    let world = World::load(format!("{root}{}", ep.world)).unwrap();
    let scene = Scene::new(&world);
    let nav = NavigableGrid::from_world(&world, &GridConfig::default()).unwrap();
    let grid = Arc::new(NavGrid::from_navigable(&nav).unwrap());
    let mut sim_cfg = SimConfig::default();
    if std::env::var("ORACLE_DET").is_ok() {
        sim_cfg.detector.mode = DetectorMode::Oracle;
    }
    let cfg = ObjectNavConfig {
        localization: Localization::TruePose,
        ..Default::default()
    };
    let navigator = Navigator::planner(&grid, NavigatorConfig::default());
    let mut agent = ObjectNavAgent::new(
        cfg,
        &ep.id,
        ep.start,
        &ep.gold,
        grid,
        navigator,
        ViewConfig::from_detector(&sim_cfg.detector),
        Arc::new(EmbeddingSimilarity),
    )
    .unwrap();
    let s = ep.start;
    let start = nalgebra::Isometry2::new(nalgebra::Vector2::new(s[0], s[1]), s[2]);
    let mut sim = Simulator::new(&world, &scene, start, &sim_cfg, 1, &ep.id).unwrap();
    let mut obs = sim.observe();
    eprintln!("targets {:?} goal {:?}", agent.targets(), ep.goal);
    for step in 0..500 {
        // This diagnostic runs with `localization = true_pose`: the truth is handed over.
        agent.observe_truth(sim.truth());
        let a = agent.act(&obs);
        if step % 10 == 0 || a == Action::Stop {
            let p = sim.truth().pose;
            eprintln!(
                "{step:3} target {} pose ({:.2},{:.2}) {:?} dets {:?} mem {}",
                agent.current_target(),
                p[0],
                p[1],
                a,
                obs.detections
                    .iter()
                    .map(|d| d.label.as_str())
                    .collect::<Vec<_>>(),
                agent.memory().objects().len()
            );
        }
        if a == Action::Stop {
            break;
        }
        obs = sim.step(a);
    }
}
