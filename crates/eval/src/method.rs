//! Methods: what `--method NAME` runs. A [`Method`] builds one [`Agent`] per episode from the
//! episode, its (shared) world, the run config and the run seed; the runner owns the loop.

use crate::config::RunConfig;
use crate::env::EnvWorld;
use crate::error::EvalError;
use nlslam_baselines::OracleAgent;
use nlslam_episodes::Episode;
use nlslam_sim::Agent;

/// What a method sees when it builds the agent of one episode.
pub struct EpisodeContext<'a> {
    /// The episode (instruction, start, gold graph, reference path).
    pub episode: &'a Episode,
    /// Its world, shared by every episode in it.
    pub world: &'a dyn EnvWorld,
    /// The run configuration.
    pub config: &'a RunConfig,
    /// The run seed: agents draw from `Stream::new(run_seed, &episode.id, Purpose::Policy)`.
    pub run_seed: u64,
}

/// A navigation method evaluated by the runner.
pub trait Method: Send + Sync {
    /// Its `--method` name.
    fn name(&self) -> &str;
    /// The agent for one episode.
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, EvalError>;
}

/// The ground-truth upper bound: follows the reference path with the true pose
/// ([`nlslam_baselines::OracleAgent`]).
pub struct Oracle;

impl Method for Oracle {
    fn name(&self) -> &str {
        "oracle"
    }
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, EvalError> {
        let mut cfg = ctx.config.baselines.oracle.clone();
        cfg.turn_deg = ctx.config.sim.robot.turn_deg;
        Ok(Box::new(OracleAgent::new(
            &ctx.episode.reference_path,
            ctx.episode.goal,
            cfg,
        )))
    }
}

/// The names `--method` accepts, in the order reports list them.
pub const METHODS: &[&str] = &["oracle"];

/// The method called `name`.
pub fn method_by_name(name: &str) -> Result<Box<dyn Method>, EvalError> {
    match name {
        "oracle" => Ok(Box::new(Oracle)),
        _ => Err(EvalError::UnknownMethod {
            name: name.to_string(),
            known: METHODS.join(", "),
        }),
    }
}
