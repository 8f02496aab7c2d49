//! One full NL-SLAM agent step (sense, associate, solve, marginals, select, plan), measured in
//! the middle of an episode in a 10 m × 8 m room with three objects, against a step without
//! detections (odometry composition + policy + navigator only) as the in-run baseline.

use criterion::{Criterion, criterion_group, criterion_main};
use nlslam_agent::{AgentConfig, AssociationMode, NlSlamAgent, PlanningGrid};
use nlslam_sim::{Aabb, Agent, BoxScene, DetectorMode, Observation, SimConfig, Simulator};
use nlslam_world::{Vocabulary, WorldObject};
use std::hint::black_box;
use std::time::{Duration, Instant};

fn setup(association: AssociationMode) -> (NlSlamAgent, Observation) {
    let mut scene = BoxScene::room(10.0, 8.0, 0.2);
    let mut lms = Vec::new();
    for (id, cat, attrs, c) in [
        (1, "chair", vec!["red"], [6.0, 2.0]),
        (2, "sofa", vec!["blue"], [6.0, 6.5]),
        (3, "plant", vec![], [1.0, 7.0]),
    ] {
        scene.objects.push((id, Aabb::centred(c, [0.5, 0.5]), true));
        lms.push(WorldObject {
            attributes: attrs.into_iter().map(String::from).collect(),
            ..WorldObject::point(id, cat, c)
        });
    }
    let mut sc = SimConfig::default();
    sc.detector.mode = DetectorMode::Noisy;
    let grid =
        PlanningGrid::from_geometry(&scene, [0.0, 0.0], [10.0, 8.0], 0.05, sc.robot.radius_m)
            .unwrap();
    let spec =
        nlslam_language::parse("go forward to the red chair. turn left. stop at the blue sofa.")
            .unwrap()
            .graph;
    let start = [1.0, 2.0, 0.0];
    let config = AgentConfig {
        association,
        ..Default::default()
    };
    let mut agent = NlSlamAgent::new(config, spec, start.into(), &grid, 0, "bench").unwrap();
    let iso = nalgebra::Isometry2::new(nalgebra::Vector2::new(start[0], start[1]), start[2]);
    let mut sim =
        Simulator::from_parts(&scene, lms, Vocabulary::builtin(), iso, &sc, 0, "bench").unwrap();
    let mut obs = sim.observe();
    // Advance 20 steps so the graph holds keyframes and landmarks.
    for _ in 0..20 {
        let a = agent.act(&obs);
        obs = sim.step(a);
    }
    // Make sure the benchmarked observation has detections.
    let mut tries = 0;
    while obs.detections.is_empty() && tries < 50 {
        let a = agent.act(&obs);
        obs = sim.step(a);
        tries += 1;
    }
    (agent, obs)
}

/// Time of `act` on a fresh mid-episode agent, summed over `iters` (set-up not timed: the
/// agent holds the solver's incremental state, which is not `Clone`).
fn timed(mode: AssociationMode, blind: bool, iters: u64) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        let (mut agent, mut obs) = setup(mode);
        if blind {
            obs.detections.clear();
        }
        let t = Instant::now();
        black_box(agent.act(black_box(&obs)));
        total += t.elapsed();
    }
    total
}

fn bench(c: &mut Criterion) {
    nlslam_solver::set_sequential();
    let mut g = c.benchmark_group("agent_step");
    g.sample_size(20);
    for (name, mode) in [
        ("pairwise", AssociationMode::Pairwise),
        ("joint", AssociationMode::Joint),
    ] {
        assert!(!setup(mode).1.detections.is_empty());
        g.bench_function(format!("full/{name}"), |b| {
            b.iter_custom(|iters| timed(mode, false, iters))
        });
        g.bench_function(format!("no_detections/{name}"), |b| {
            b.iter_custom(|iters| timed(mode, true, iters))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
