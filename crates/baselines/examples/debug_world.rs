//! Diagnostics of the baselines on a real world file, printed step by step:
//!
//! ```text
//! cargo run -p nlslam-baselines --example debug_world -- objectnav FILE:ID   [ORACLE_DET=1]
//! cargo run -p nlslam-baselines --example debug_world -- planner FILE:ID     [LOC=true] [OBJ=label]
//! cargo run -p nlslam-baselines --example debug_world -- planner-stats FILE:N [LOC=true] [MINRUN=k]
//! ```
//!
//! `FILE` is an episode file (JSONL), `ID` an episode id in it, `N` a number of its first
//! episodes; worlds are read from `worlds/` of the repository. The optional environment
//! variables switch what each diagnostic does (see its doc comment).

use nlslam_baselines::objectnav::{ObjectNavAgent, ObjectNavConfig};
use nlslam_baselines::{EmbeddingSimilarity, Localization, ViewConfig};
use nlslam_episodes::Episode;
use nlslam_nav::{Navigator, NavigatorConfig, PlanningGrid};
use nlslam_sim::{Action, Agent, DetectorMode, SimConfig, Simulator};
use nlslam_world::{GridConfig, NavigableGrid, Scene, World};
use std::sync::Arc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: debug_world objectnav|planner FILE:ID | planner-stats FILE:N";
    let (Some(which), Some(spec)) = (args.first(), args.get(1)) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    match which.as_str() {
        "objectnav" => debug_objectnav_on_a_world_episode(spec),
        "planner" => debug_planner_on_a_world_episode(spec),
        "planner-stats" => planner_goal_statistics(spec),
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    }
}

/// ObjectNav (true pose) on episode `FILE:ID`; `ORACLE_DET` set: the oracle detector.
fn debug_objectnav_on_a_world_episode(spec: &str) {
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
    let grid = Arc::new(PlanningGrid::from_navigable(&nav).unwrap());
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
    let s = ep.start.to_array();
    let start = nalgebra::Isometry2::new(nalgebra::Vector2::new(s[0], s[1]), s[2]);
    let mut sim = Simulator::new(&world, &scene, start, &sim_cfg, 1, &ep.id).unwrap();
    let mut obs = sim.observe();
    eprintln!("targets {:?} goal {:?}", agent.targets(), ep.goal);
    for step in 0..500 {
        // This diagnostic runs with `localization = true_pose`: the truth is handed over.
        agent.observe_truth(sim.truth());
        let a = agent.act(&obs);
        if step % 10 == 0 || a == Action::Stop {
            let p = sim.truth().pose.to_array();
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

/// Step-by-step trace of the planner baseline on one world episode, as the runner builds it
/// (seed 0, default config, sensed map): `PLANNER_DEBUG=FILE:ID [LOC=true] cargo test -p
/// nlslam-baselines --test debug_world debug_planner -- --ignored --nocapture`. `LOC=true`
/// drives on the true pose, otherwise on dead reckoning. One line per step: true pose, the
/// pose used, the action, the bump sensor, the plan step and phase, and whether the cell under
/// the pose used is navigable on the planning grid.
fn debug_planner_on_a_world_episode(spec: &str) {
    use nlslam_baselines::{PlannerAgent, PlannerConfig};
    use nlslam_rollout::{EpisodeSettings, FileWorld, MetricsConfig, run_with_agent};
    use nlslam_sim::Observation;
    let (file, id) = spec.split_once(':').unwrap();
    let text = std::fs::read_to_string(file).unwrap();
    let ep: Episode = text
        .lines()
        .map(|l| serde_json::from_str::<Episode>(l).unwrap())
        .find(|e| e.id == id)
        .unwrap();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds/");
    let world = FileWorld::load(
        &ep.world,
        std::path::Path::new(&format!("{root}{}", ep.world)),
        &GridConfig::default(),
    )
    .unwrap();
    let grid = nlslam_rollout::EnvWorld::nav_grid(&world).clone();
    let sim_cfg = SimConfig::default();
    let cfg = PlannerConfig {
        localization: if std::env::var("LOC").is_ok_and(|v| v == "true") {
            Localization::TruePose
        } else {
            Localization::DeadReckoning
        },
        ..Default::default()
    };
    let graph = nlslam_language::parse(&ep.instruction).unwrap().graph;
    let navigator = Navigator::planner(&grid, NavigatorConfig::default());
    let mut agent = PlannerAgent::new(
        cfg,
        &ep.id,
        ep.start,
        &graph,
        grid,
        navigator,
        Arc::new(EmbeddingSimilarity),
    )
    .unwrap();
    eprintln!("plan {:?}\ngoal {:?}", agent.plan(), ep.goal);
    struct Tracing<'a>(&'a mut PlannerAgent, [f64; 3]);
    impl Agent for Tracing<'_> {
        fn observe_truth(&mut self, t: &nlslam_sim::Truth) {
            self.1 = t.pose.to_array();
            self.0.observe_truth(t);
        }
        fn act(&mut self, o: &Observation) -> Action {
            let a = self.0.act(o);
            let p = self.1;
            let e = self.0.estimated_pose().to_array();
            let nav = self.0.navigator();
            let used = if std::env::var("LOC").is_ok_and(|v| v == "true") {
                p
            } else {
                e
            };
            let g = nav.grid();
            let own = g.is_navigable_point([used[0], used[1]]);
            let (k, phase) = self.0.progress();
            let goal = self.0.last_nav_goal().unwrap_or([f64::NAN; 2]);
            if let Ok(label) = std::env::var("OBJ") {
                for o in self.0.memory().objects() {
                    if o.label == label {
                        let st = nav
                            .grid()
                            .cell_of(goal)
                            .and_then(|c| nav.sensed_map().map(|m| m.state(c)));
                        eprintln!(
                            "    {label} at ({:.2},{:.2}) n {}; goal cell {:?}",
                            o.position_m[0], o.position_m[1], o.count, st
                        );
                    }
                }
            }
            let aim = nav
                .clone()
                .lookahead_point([used[0], used[1]], goal)
                .unwrap_or([f64::NAN; 2]);
            eprintln!(
                "{:3} true ({:.3},{:.3},{:6.1}) est ({:.3},{:.3},{:6.1}) {:?} col {} own_nav {} step {} {} goal ({:.2},{:.2}) aim ({:.2},{:.2})",
                o.step,
                p[0],
                p[1],
                p[2].to_degrees(),
                e[0],
                e[1],
                e[2].to_degrees(),
                a,
                o.collided,
                own,
                k,
                phase,
                goal[0],
                goal[1],
                aim[0],
                aim[1]
            );
            a
        }
    }
    let metrics = MetricsConfig::default();
    let settings = EpisodeSettings {
        sim: &sim_cfg,
        max_steps: 500,
        metrics: &metrics,
    };
    let out = run_with_agent(
        &ep,
        &world,
        &mut Tracing(&mut agent, [0.0; 3]),
        settings,
        0,
        true,
    )
    .unwrap();
    eprintln!(
        "steps {} stop {} final {:?} ne {:.2} success {}",
        out.rollout.steps(),
        out.rollout.called_stop,
        out.rollout.path.last(),
        out.metrics.ne_m,
        out.metrics.success
    );
}

/// Over the first `N` episodes of a file (`PLANNER_STATS=FILE:N [LOC=true] [MINRUN=k]`), how
/// often the planner baseline's navigation goal lies off the world's navigable cells (inside
/// furniture or a wall's inflated margin), with the sensed map's `max_range_min_run = k`.
fn planner_goal_statistics(spec: &str) {
    use nlslam_baselines::{PlannerAgent, PlannerConfig};
    use nlslam_rollout::{EnvWorld, EpisodeSettings, FileWorld, MetricsConfig, run_with_agent};
    use nlslam_sim::Observation;
    let (file, n) = spec.split_once(':').unwrap();
    let n: usize = n.parse().unwrap();
    let truth = std::env::var("LOC").is_ok_and(|v| v == "true");
    let min_run: usize = std::env::var("MINRUN").map_or(2, |v| v.parse().unwrap());
    let text = std::fs::read_to_string(file).unwrap();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds/");
    let mut worlds: std::collections::BTreeMap<String, FileWorld> = Default::default();
    struct Counting<'a> {
        agent: &'a mut PlannerAgent,
        world: &'a PlanningGrid,
        steps: usize,
        goal_steps: usize,
        goal_blocked: usize,
        goal_blocked_free: usize,
    }
    impl Agent for Counting<'_> {
        fn observe_truth(&mut self, t: &nlslam_sim::Truth) {
            self.agent.observe_truth(t);
        }
        fn act(&mut self, o: &Observation) -> Action {
            let a = self.agent.act(o);
            self.steps += 1;
            if let Some(g) = self.agent.last_nav_goal() {
                self.goal_steps += 1;
                if !self.world.is_navigable_point(g) {
                    self.goal_blocked += 1;
                    let nav = self.agent.navigator();
                    let seen_free = nav
                        .grid()
                        .cell_of(g)
                        .and_then(|c| nav.sensed_map().map(|m| m.state(c)))
                        == Some(nlslam_nav::CellState::Free);
                    self.goal_blocked_free += usize::from(seen_free);
                }
            }
            a
        }
    }
    let (mut steps, mut goal_steps, mut blocked, mut blocked_free, mut success) = (0, 0, 0, 0, 0);
    for line in text.lines().take(n) {
        let ep: Episode = serde_json::from_str(line).unwrap();
        let world = worlds.entry(ep.world.clone()).or_insert_with(|| {
            FileWorld::load(
                &ep.world,
                std::path::Path::new(&format!("{root}{}", ep.world)),
                &GridConfig::default(),
            )
            .unwrap()
        });
        let grid = world.nav_grid().clone();
        let cfg = PlannerConfig {
            localization: if truth {
                Localization::TruePose
            } else {
                Localization::DeadReckoning
            },
            ..Default::default()
        };
        let Ok(parsed) = nlslam_language::parse(&ep.instruction) else {
            continue;
        };
        let mut nav_cfg = NavigatorConfig::default();
        nav_cfg.sensed.max_range_min_run = min_run;
        let navigator = Navigator::planner(&grid, nav_cfg);
        let Ok(mut agent) = PlannerAgent::new(
            cfg,
            &ep.id,
            ep.start,
            &parsed.graph,
            grid.clone(),
            navigator,
            Arc::new(EmbeddingSimilarity),
        ) else {
            continue;
        };
        let mut c = Counting {
            agent: &mut agent,
            world: &grid,
            steps: 0,
            goal_steps: 0,
            goal_blocked: 0,
            goal_blocked_free: 0,
        };
        let sim_cfg = SimConfig::default();
        let metrics = MetricsConfig::default();
        let settings = EpisodeSettings {
            sim: &sim_cfg,
            max_steps: 500,
            metrics: &metrics,
        };
        let Ok(out) = run_with_agent(&ep, &*world, &mut c, settings, 0, true) else {
            continue;
        };
        steps += c.steps;
        goal_steps += c.goal_steps;
        blocked += c.goal_blocked;
        blocked_free += c.goal_blocked_free;
        success += usize::from(out.metrics.success);
    }
    eprintln!(
        "truth {truth} min_run {min_run}: success {success}, steps {steps}, steps with a \
         navigation goal {goal_steps}, goal off the world's navigable cells {blocked} (of which \
         seen free on the sensed map {blocked_free})"
    );
}
