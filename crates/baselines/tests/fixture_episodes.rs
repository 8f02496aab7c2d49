//! Each baseline reaches its target on hand-built fixture episodes with the oracle detector, and
//! runs are deterministic.

mod common;

use common::{
    Fixture, Outcome, grid_and_navigator, grid_and_navigator_known, run, single_room, two_rooms,
};
use nlslam_baselines::objectnav::{ObjectNavAgent, ObjectNavConfig, ObjectNavStop};
use nlslam_baselines::planner::{PlanStep, PlannerAgent, PlannerConfig, compile_plan};
use nlslam_baselines::{EmbeddingSimilarity, Localization, ViewConfig};
use std::sync::Arc;

/// On the sensed map (the default), dead reckoning. (It once ended `LastTargetNotFound` here:
/// the table's nearest approach point lay in the unseen pocket behind it, which the planner
/// found cut off, and the table was given up; see nlslam-nav's `approach_point_cut_off_by_an_unseen_pocket_is_replaced`.)
fn objectnav(f: &Fixture, size: [f64; 2]) -> ObjectNavAgent {
    let (grid, nav) = grid_and_navigator(f, size);
    objectnav_on(f, grid, nav, ObjectNavConfig::default())
}

fn objectnav_with(f: &Fixture, size: [f64; 2], config: ObjectNavConfig) -> ObjectNavAgent {
    let (grid, nav) = grid_and_navigator(f, size);
    objectnav_on(f, grid, nav, config)
}

fn objectnav_on(
    f: &Fixture,
    grid: std::sync::Arc<nlslam_nav::PlanningGrid>,
    nav: nlslam_nav::Navigator,
    config: ObjectNavConfig,
) -> ObjectNavAgent {
    ObjectNavAgent::new(
        config,
        &f.episode.id,
        f.episode.start,
        &f.episode.gold,
        grid,
        nav,
        ViewConfig::from_detector(&f.config.detector),
        Arc::new(EmbeddingSimilarity),
    )
    .unwrap()
}

fn planner(f: &Fixture, size: [f64; 2]) -> PlannerAgent {
    let (grid, nav) = grid_and_navigator(f, size);
    planner_on(f, grid, nav)
}

/// On the known map (the ablation).
fn planner_known(f: &Fixture, size: [f64; 2]) -> PlannerAgent {
    let (grid, nav) = grid_and_navigator_known(f, size);
    planner_on(f, grid, nav)
}

fn planner_on(
    f: &Fixture,
    grid: std::sync::Arc<nlslam_nav::PlanningGrid>,
    nav: nlslam_nav::Navigator,
) -> PlannerAgent {
    PlannerAgent::new(
        PlannerConfig::default(),
        &f.episode.id,
        f.episode.start,
        &f.episode.gold,
        grid,
        nav,
        Arc::new(EmbeddingSimilarity),
    )
    .unwrap()
}

#[test]
fn objectnav_reaches_the_table_in_one_room() {
    let f = single_room();
    let mut a = objectnav(&f, [8.0, 6.0]);
    assert_eq!(a.targets(), ["blue chair", "wooden table"]);
    let out = run(&f, &mut a, 1, 500);
    assert!(
        out.called_stop,
        "did not stop in {} steps",
        out.actions.len()
    );
    assert_eq!(a.stop_reason(), Some(ObjectNavStop::ReachedLastTarget));
    let d = out.final_distance(f.episode.goal);
    assert!(d < 1.5, "ended {d:.2} m from the goal");
}

#[test]
fn objectnav_explores_through_the_door() {
    // Oracle localization: this tests the frontier search, not dead-reckoning drift.
    let f = two_rooms();
    let config = ObjectNavConfig {
        localization: Localization::TruePose,
        ..Default::default()
    };
    let mut a = objectnav_with(&f, [10.0, 6.0], config);
    let out = run(&f, &mut a, 1, 500);
    assert!(
        out.called_stop,
        "did not stop in {} steps",
        out.actions.len()
    );
    assert_eq!(a.stop_reason(), Some(ObjectNavStop::ReachedLastTarget));
    assert!(
        out.path.iter().any(|p| p[0] > 5.5),
        "never crossed the door"
    );
    let d = out.final_distance(f.episode.goal);
    assert!(d < 1.5, "ended {d:.2} m from the goal");
}

#[test]
fn objectnav_reports_its_exploration_work_and_stage_times() {
    use nlslam_sim::Agent;
    let f = two_rooms();
    let config = ObjectNavConfig {
        localization: Localization::TruePose,
        ..Default::default()
    };
    let mut a = objectnav_with(&f, [10.0, 6.0], config);
    let out = run(&f, &mut a, 1, 500);
    let stats = a.stats();
    // Frontiers are ranked every `replan_every_steps` at most (plus when a frontier is done);
    // a ranking from the same cell over the same free space reuses the last distance field.
    assert!(stats.rankings >= 1, "{stats:?}");
    assert!(stats.rankings <= out.actions.len(), "{stats:?}");
    assert!(stats.distance_fields <= stats.rankings, "{stats:?}");
    let names: Vec<&str> = a.stage_times_ns().iter().map(|s| s.0).collect();
    assert_eq!(
        names,
        ["mapping", "value_map", "frontiers", "navigation", "other"]
    );
    assert!(a.stage_times_ns().iter().any(|s| s.1 > 0));
}

#[test]
fn planner_compiles_and_follows_the_instruction() {
    let f = single_room();
    let plan = compile_plan(&f.episode.gold, &PlannerConfig::default());
    assert_eq!(
        plan,
        vec![
            PlanStep::Find {
                phrase: "blue chair".into(),
                attributes: vec!["blue".into()],
            },
            PlanStep::Turn {
                angle_rad: std::f64::consts::FRAC_PI_2
            },
            PlanStep::Find {
                phrase: "wooden table".into(),
                attributes: vec!["wooden".into()],
            },
        ]
    );
    // On the sensed map (the default; it once gave the table up, its nearest approach point
    // being cut off behind it) and on the known map.
    for mut a in [planner(&f, [8.0, 6.0]), planner_known(&f, [8.0, 6.0])] {
        let out = run(&f, &mut a, 1, 500);
        assert!(
            out.called_stop,
            "did not stop in {} steps",
            out.actions.len()
        );
        assert_eq!(a.stats().landmarks_reached, 2, "{:?}", a.stats());
        let d = out.final_distance(f.episode.goal);
        assert!(d < 1.5, "ended {d:.2} m from the goal");
    }
}

#[test]
fn planner_searches_for_an_unseen_landmark() {
    let f = two_rooms();
    let mut a = planner(&f, [10.0, 6.0]);
    let out = run(&f, &mut a, 1, 500);
    assert!(
        out.called_stop,
        "did not stop in {} steps",
        out.actions.len()
    );
    // The greedy search is allowed to fail here, but it must scan before giving up.
    let turns = out
        .actions
        .iter()
        .filter(|a| **a == nlslam_sim::Action::TurnLeft)
        .count();
    assert!(turns >= 24, "scanned only {turns} turns");
}

#[test]
fn runs_are_deterministic_with_the_noisy_detector() {
    for make in [single_room as fn() -> Fixture, two_rooms] {
        let mut f = make();
        f.config.detector.mode = nlslam_sim::DetectorMode::Noisy;
        let size = if f.episode.id == "two-rooms" {
            [10.0, 6.0]
        } else {
            [8.0, 6.0]
        };
        // Same actions and true path (the loop's wall-clock timings aside).
        let same = |a: Outcome, b: Outcome| {
            assert_eq!(
                (&a.actions, &a.path, a.called_stop),
                (&b.actions, &b.path, b.called_stop)
            );
        };
        same(
            run(&f, &mut objectnav(&f, size), 7, 300),
            run(&f, &mut objectnav(&f, size), 7, 300),
        );
        same(
            run(&f, &mut planner(&f, size), 7, 300),
            run(&f, &mut planner(&f, size), 7, 300),
        );
    }
}

#[test]
fn construction_errors_are_typed() {
    let mut f = single_room();
    f.episode.gold.landmarks.clear();
    let (grid, nav) = grid_and_navigator(&f, [8.0, 6.0]);
    let e = ObjectNavAgent::new(
        ObjectNavConfig::default(),
        &f.episode.id,
        f.episode.start,
        &f.episode.gold,
        grid.clone(),
        nav.clone(),
        ViewConfig::default(),
        Arc::new(EmbeddingSimilarity),
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("single-room"), "{e}");
    let mut f = single_room();
    f.episode.start = [f64::NAN, 0.0, 0.0].into();
    let e = PlannerAgent::new(
        PlannerConfig::default(),
        &f.episode.id,
        f.episode.start,
        &f.episode.gold,
        grid,
        nav,
        Arc::new(EmbeddingSimilarity),
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("start pose"), "{e}");
}
