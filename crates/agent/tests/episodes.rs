//! Closed-loop episodes in small hand-built worlds with fixed seeds.

use nlslam_agent::{AgentConfig, AssociationMode, Estimation, NlSlamAgent, PlanningGrid};
use nlslam_rollout::roll_out;
use nlslam_sim::{Aabb, BoxScene, DetectorMode, SimConfig, Simulator};
use nlslam_world::{Vocabulary, WorldObject};

struct World {
    scene: BoxScene,
    landmarks: Vec<WorldObject>,
}

fn object(
    scene: &mut BoxScene,
    lms: &mut Vec<WorldObject>,
    id: u32,
    cat: &str,
    attrs: &[&str],
    c: [f64; 2],
    blocking: bool,
) {
    scene
        .objects
        .push((id, Aabb::centred(c, [0.5, 0.5]), blocking));
    lms.push(WorldObject {
        attributes: attrs.iter().map(|s| s.to_string()).collect(),
        ..WorldObject::point(id, cat, c)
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
        PlanningGrid::from_geometry(&w.scene, [0.0, 0.0], [10.0, 8.0], 0.05, sc.robot.radius_m)
            .unwrap();
    let spec = nlslam_language::parse(instruction).unwrap().graph;
    let mut agent = NlSlamAgent::new(config, spec, start.into(), &grid, seed, "ep").unwrap();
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
    let out = roll_out(&mut sim, &mut agent, 500, false);
    (
        *out.path.last().unwrap(),
        out.called_stop,
        out.steps(),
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

/// Two chairs in view at once; the instruction's prior ("go forward to the chair": straight
/// ahead) fits only one of them. The joint rule matches that one; the paper's pairwise rule
/// matches both and pulls the inferred chair towards the other. In the single joint MAP
/// (`estimation = joint`) the wrong matches also drag the robot's poses, so the pairwise error
/// is larger there than in the paper's factored estimate, where only the landmark moves.
#[test]
fn joint_association_picks_the_instance_the_spatial_prior_predicts() {
    let mut scene = BoxScene::room(10.0, 8.0, 0.2);
    let mut lms = Vec::new();
    let ahead = [4.0, 4.0];
    object(&mut scene, &mut lms, 1, "chair", &[], ahead, true);
    object(&mut scene, &mut lms, 2, "chair", &[], [4.0, 6.2], true);
    let w = World {
        scene,
        landmarks: lms,
    };
    let text = "go forward to the chair and stop.";
    let start = [1.0, 4.0, 0.0];
    let l0_error = |mode, estimation| {
        let cfg = AgentConfig {
            association: mode,
            estimation,
            ..Default::default()
        };
        let (end, stopped, _, agent) = run(&w, text, start, cfg, DetectorMode::Oracle, 0);
        let p = agent
            .estimator()
            .point(nlslam_solver::Key::landmark(0))
            .unwrap();
        (dist([p.x, p.y], ahead), dist(end, ahead), stopped)
    };
    // (estimation, least margin by which pairwise must be worse, m)
    for (estimation, margin) in [(Estimation::Factored, 0.1), (Estimation::Joint, 0.3)] {
        let (joint_err, joint_end, joint_stopped) = l0_error(AssociationMode::Joint, estimation);
        let (pair_err, _, _) = l0_error(AssociationMode::Pairwise, estimation);
        eprintln!(
            "{estimation:?}: inferred chair error: joint {joint_err:.2} m, pairwise {pair_err:.2} m"
        );
        assert!(joint_stopped);
        assert!(
            joint_err < 0.3,
            "{estimation:?} joint: inferred chair {joint_err} m from the right one"
        );
        assert!(
            joint_end < 1.2,
            "{estimation:?} joint: stopped {joint_end} m from the right chair"
        );
        assert!(
            pair_err > joint_err + margin,
            "{estimation:?}: pairwise {pair_err} vs joint {joint_err}"
        );
    }
}

/// The waypoint posteriors shrink as their landmarks are observed.
#[test]
fn waypoint_covariance_traces_shrink_as_landmarks_are_observed() {
    let w = distinct_world();
    let sc = sim_config(DetectorMode::Noisy);
    let grid =
        PlanningGrid::from_geometry(&w.scene, [0.0, 0.0], [10.0, 8.0], 0.05, sc.robot.radius_m)
            .unwrap();
    let text = "go forward to the red chair. turn left. stop at the blue sofa.";
    let spec = nlslam_language::parse(text).unwrap().graph;
    let start = [1.0, 2.0, 0.0];
    let mut agent = NlSlamAgent::new(AgentConfig::default(), spec, start.into(), &grid, 4, "cov")
        .unwrap()
        .with_trace();
    let iso = nalgebra::Isometry2::new(nalgebra::Vector2::new(start[0], start[1]), start[2]);
    let mut sim = Simulator::from_parts(
        &w.scene,
        w.landmarks.clone(),
        Vocabulary::builtin(),
        iso,
        &sc,
        4,
        "cov",
    )
    .unwrap();
    let prior: Vec<f64> = (0..4)
        .map(|j| {
            let c = agent.waypoint_belief(j).unwrap().cov_xy;
            c[0][0] + c[1][1]
        })
        .collect();
    roll_out(&mut sim, &mut agent, 500, false);
    let trace = agent.take_trace().unwrap();
    let tr = |s: &nlslam_agent::StepTrace, j: usize| {
        let c = s.waypoints[j].cov_xy;
        c[0][0] + c[1][1]
    };
    let last = trace.steps.last().unwrap();
    assert_eq!(last.waypoints.len(), 4);
    for (j, &p) in prior.iter().enumerate().skip(1) {
        eprintln!("w{j}: tr Σ {p:.3} -> {:.3} m²", tr(last, j));
        assert!(tr(last, j) < 0.5 * p, "w{j} did not shrink");
    }
    // Right after the first association to the red chair, w1 is better known than its prior.
    let k = trace
        .steps
        .iter()
        .position(|s| {
            s.associations.iter().any(|a| {
                matches!(
                    a.target,
                    nlslam_agent::trace::AssociationTarget::Inferred { landmark: 0, .. }
                )
            })
        })
        .expect("the red chair is associated");
    assert!(tr(&trace.steps[k], 1) < 0.5 * prior[1]);
}

/// "stop at the table" puts the last waypoint at the table's centre (the `at` relation has
/// zero mean). A 1.6 m × 1.2 m table keeps the robot at least 0.78 m from it, so the literal
/// 0.5 m test never fires; `reach_nearest_navigable` reaches it at the navigable point nearest
/// to the centre instead.
#[test]
fn a_waypoint_inside_a_large_table_is_reached_beside_it() {
    let mut scene = BoxScene::room(10.0, 8.0, 0.2);
    let table = [6.0, 4.0];
    scene
        .objects
        .push((1, Aabb::centred(table, [1.6, 1.2]), true));
    let w = World {
        scene,
        landmarks: vec![WorldObject {
            attributes: vec!["wooden".into()],
            ..WorldObject::point(1, "table", table)
        }],
    };
    let text = "go forward to the wooden table and stop.";
    let start = [1.5, 4.0, 0.0];
    // On the known map. With the sensed map (the default) the table's inside is never seen,
    // so it stays unknown and traversable for planning: targets drawn from the stop waypoint's
    // posterior land inside the table and the robot pushes against it until the step limit
    // (an open problem of optimistic maps, noted in crates/nav/README.md).
    let with = |reach| {
        let mut c = AgentConfig {
            reach_nearest_navigable: reach,
            ..Default::default()
        };
        c.navigation.map = nlslam_agent::MapSetting::Known;
        c
    };
    for seed in 0..2 {
        let (end, stopped, steps, _) = run(&w, text, start, with(true), DetectorMode::Oracle, seed);
        assert!(stopped, "seed {seed}: did not stop ({steps} steps)");
        assert!(
            dist(end, table) < 1.5,
            "seed {seed}: stopped at {end:?}, table at {table:?}"
        );
        let (_, stopped_literal, steps_literal, _) =
            run(&w, text, start, with(false), DetectorMode::Oracle, seed);
        assert!(
            !stopped_literal && steps_literal == 500,
            "seed {seed}: the literal 0.5 m rule stopped after {steps_literal} steps"
        );
    }
}

/// Regression (val_unseen `val-00042`): a "table" in view at the start was matched to the
/// instruction's final "table" four waypoints on; the last waypoint then lay beside the robot,
/// was the nearest and best-known one, and the robot stopped after a few steps. Instance-level
/// association considers a landmark only once the robot has progressed to within
/// `instances.lookahead_waypoints` of its waypoint, re-decides as instances are seen, and
/// (`skip_matched_waypoints = false`) keeps the instruction's order through the waypoints whose
/// landmarks it has found, so the table beside the sofa is the one taken.
#[test]
fn instances_do_not_take_a_table_at_the_start_for_the_goal_four_waypoints_on() {
    let mut scene = BoxScene::room(10.0, 8.0, 0.2);
    let mut lms = Vec::new();
    object(&mut scene, &mut lms, 1, "chair", &["red"], [6.0, 1.5], true);
    object(&mut scene, &mut lms, 2, "sofa", &["blue"], [6.0, 5.0], true);
    let goal = [4.5, 6.5];
    object(&mut scene, &mut lms, 3, "table", &[], goal, true);
    // The other table: 1.7 m from the start, 28° left of the heading, in view at once.
    object(&mut scene, &mut lms, 4, "table", &[], [2.5, 2.3], true);
    let w = World {
        scene,
        landmarks: lms,
    };
    let text =
        "go forward to the red chair. turn left. go forward to the blue sofa. stop at the table.";
    let start = [1.0, 1.5, 0.0];
    for seed in 0..3 {
        let mut results = Vec::new();
        for mode in [AssociationMode::Pairwise, AssociationMode::Instances] {
            let cfg = AgentConfig {
                association: mode,
                skip_matched_waypoints: mode == AssociationMode::Pairwise,
                ..Default::default()
            };
            let (end, stopped, steps, _) =
                run(&w, text, start, cfg.clone(), DetectorMode::Oracle, seed);
            eprintln!("seed {seed} {mode:?}: end {end:?} stopped {stopped} steps {steps}");
            results.push((end, stopped, steps));
        }
        let (end, stopped, _) = results[1];
        assert!(stopped, "seed {seed}: instances did not stop");
        // The paper's rule takes the first table (the failure this test is named after).
        assert!(
            dist(results[0].0, goal) > dist(end, goal) + 1.0,
            "seed {seed}: {results:?}"
        );
        assert!(
            dist(end, goal) < 1.5,
            "seed {seed}: instances stopped at {end:?}, the goal table is at {goal:?}"
        );
    }
}
