//! Ground truth reaches only the methods that declare privileges, by construction (issue 13):
//! the context of any other method carries no [`Privileged`] part, and the episode loop never
//! hands its agent the [`Truth`].

use nlslam_language::Parser;
use nlslam_rollout::RoomWorlds;
use nlslam_rollout::fixture::room_episodes;
use nlslam_rollout::{
    EpisodeContext, EpisodeSettings, GraphSource, Method, MetricsConfig, SetupError, WorldSource,
    inferred_graph, run_episode,
};
use nlslam_sim::{Action, Agent, Observation, SimConfig, Truth};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Records what its agent is given.
struct Spy {
    privileged: bool,
    /// Whether the context carried the ground truth, per episode built.
    contexts: Mutex<Vec<bool>>,
    truths: Arc<AtomicUsize>,
}

struct SpyAgent {
    steps: usize,
    truths: Arc<AtomicUsize>,
}

impl Agent for SpyAgent {
    fn observe_truth(&mut self, _truth: &Truth) {
        self.truths.fetch_add(1, Ordering::Relaxed);
    }
    fn act(&mut self, _obs: &Observation) -> Action {
        self.steps += 1;
        if self.steps > 5 {
            Action::Stop
        } else {
            Action::Forward
        }
    }
}

impl Method for Spy {
    fn name(&self) -> &str {
        "spy"
    }
    fn privileges(&self) -> bool {
        self.privileged
    }
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, SetupError> {
        self.contexts
            .lock()
            .unwrap()
            .push(ctx.privileged().is_some());
        Ok(Box::new(SpyAgent {
            steps: 0,
            truths: self.truths.clone(),
        }))
    }
}

fn run(method: &dyn Method) {
    let ep = &room_episodes(10.0, 8.0, 1, 3)[0];
    let world = RoomWorlds::default().load(&ep.world).unwrap();
    let (sim, metrics) = (SimConfig::default(), MetricsConfig::default());
    let settings = EpisodeSettings {
        sim: &sim,
        max_steps: 50,
        metrics: &metrics,
    };
    run_episode(ep, world.as_ref(), method, settings, 1).unwrap();
}

fn spy(privileged: bool) -> Spy {
    Spy {
        privileged,
        contexts: Mutex::new(Vec::new()),
        truths: Arc::new(AtomicUsize::new(0)),
    }
}

#[test]
fn a_method_without_privileges_gets_no_ground_truth() {
    let spy = spy(false);
    run(&spy);
    assert_eq!(*spy.contexts.lock().unwrap(), [false]);
    assert_eq!(spy.truths.load(Ordering::Relaxed), 0);
}

#[test]
fn a_privileged_method_gets_the_truth_before_every_step() {
    let spy = spy(true);
    run(&spy);
    assert_eq!(*spy.contexts.lock().unwrap(), [true]);
    // Six `act` calls (five forwards and the stop), each after the truth.
    assert_eq!(spy.truths.load(Ordering::Relaxed), 6);
}

#[test]
fn the_gold_graph_and_the_known_map_need_privileges() {
    let ep = &room_episodes(10.0, 8.0, 1, 3)[0];
    let world = RoomWorlds::default().load(&ep.world).unwrap();
    let robot = EpisodeContext::new(ep, world.as_ref(), 1, false);
    assert!(robot.privileged().is_none());
    let e = inferred_graph(&robot, GraphSource::Gold, &Parser::default()).unwrap_err();
    assert!(e.message.contains("ground truth"), "{e}");
    let e = robot
        .planning_grid(nlslam_nav::MapSetting::Known)
        .unwrap_err();
    assert!(e.message.contains("navigation.map = known"), "{e}");
    // The sensed map's frame has the true grid's shape and none of its occupancy.
    let frame = robot.planning_grid(nlslam_nav::MapSetting::Sensed).unwrap();
    let truth = world.nav_grid();
    assert_eq!(frame.dims(), truth.dims());
    assert_eq!(frame.origin_m(), truth.origin_m());
    let (w, h) = frame.dims();
    assert!((0..w).all(|i| (0..h).all(|j| !frame.is_navigable((i, j)))));
    let oracle = EpisodeContext::new(ep, world.as_ref(), 1, true);
    assert_eq!(
        inferred_graph(&oracle, GraphSource::Gold, &Parser::default()).unwrap(),
        ep.gold
    );
}
