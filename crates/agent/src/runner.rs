//! A minimal episode loop (the evaluation crate has the parallel runner): observe, act, step,
//! until the agent stops or the step limit is reached.

use nlslam_sim::{Action, Agent, Geometry, Simulator};
use serde::{Deserialize, Serialize};

/// What happened in one episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRun {
    /// Actions taken, in order (the final `Stop` included when the agent stopped).
    pub actions: Vec<Action>,
    /// True positions `[x_m, y_m]`: the start, then after each action.
    pub path: Vec<[f64; 2]>,
    /// Whether the agent said `Stop` (false: the step limit ended the episode).
    pub stopped: bool,
}

/// Runs `agent` in `sim` for at most `max_steps` actions.
pub fn run_episode<G: Geometry + ?Sized>(
    sim: &mut Simulator<'_, G>,
    agent: &mut dyn Agent,
    max_steps: usize,
) -> EpisodeRun {
    let mut obs = sim.observe();
    let mut actions = Vec::new();
    let mut stopped = false;
    while actions.len() < max_steps {
        let a = agent.act(&obs);
        actions.push(a);
        if a == Action::Stop {
            stopped = true;
            break;
        }
        obs = sim.step(a);
    }
    let path = sim.trajectory().iter().map(|p| [p.x_m, p.y_m]).collect();
    EpisodeRun {
        actions,
        path,
        stopped,
    }
}
