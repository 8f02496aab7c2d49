//! Methods: what `--method NAME` runs. A [`Method`] builds one [`Agent`] per episode from the
//! episode, its (shared) world, the run config and the run seed; the runner owns the loop.

use crate::config::GraphSource;
use crate::config::RunConfig;
use crate::env::EnvWorld;
use crate::error::EvalError;
use nlslam_agent::{Navigator, NlSlamAgent};
use nlslam_baselines::{
    EmbeddingSimilarity, ObjectNavAgent, OracleAgent, PlannerAgent, ViewConfig,
};
use nlslam_episodes::Episode;
use nlslam_language::InferredGraph;
use nlslam_sim::Agent;
use std::sync::Arc;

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
        let nav = Navigator::planner(ctx.world.nav_grid(), ctx.config.agent.navigation.clone());
        Ok(Box::new(
            OracleAgent::new(
                &ctx.episode.reference_path,
                ctx.episode.goal,
                ctx.config.baselines.oracle.clone(),
            )
            .with_navigator(nav),
        ))
    }
}

/// The instruction's inferred graph, per `eval.inferred_graph`. A parse failure is an
/// [`EvalError::AgentSetup`]: the episode is recorded as failed, the run goes on.
pub fn inferred_graph(ctx: &EpisodeContext<'_>) -> Result<InferredGraph, EvalError> {
    match ctx.config.eval.inferred_graph {
        GraphSource::Gold => Ok(ctx.episode.gold.clone()),
        GraphSource::Parsed => nlslam_language::parse(&ctx.episode.instruction)
            .map(|p| p.graph)
            .map_err(|e| EvalError::AgentSetup {
                episode: ctx.episode.id.clone(),
                message: format!("instruction does not parse: {e}"),
            }),
    }
}

fn setup_err(ctx: &EpisodeContext<'_>, e: impl std::fmt::Display) -> EvalError {
    EvalError::AgentSetup {
        episode: ctx.episode.id.clone(),
        message: e.to_string(),
    }
}

/// NL-SLAM: the language-inferred factor graph fused with landmark SLAM
/// ([`nlslam_agent::NlSlamAgent`]).
pub struct NlSlam;

impl Method for NlSlam {
    fn name(&self) -> &str {
        "nlslam"
    }
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, EvalError> {
        let graph = inferred_graph(ctx)?;
        let agent = NlSlamAgent::new(
            ctx.config.agent.clone(),
            graph,
            ctx.episode.start,
            ctx.world.nav_grid(),
            ctx.run_seed,
            &ctx.episode.id,
        )
        .map_err(|e| setup_err(ctx, e))?;
        Ok(Box::new(agent))
    }
}

/// VLFM-like sequential object search ([`nlslam_baselines::ObjectNavAgent`]).
pub struct ObjectNav;

impl Method for ObjectNav {
    fn name(&self) -> &str {
        "objectnav"
    }
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, EvalError> {
        let graph = inferred_graph(ctx)?;
        let grid = ctx.world.nav_grid().clone();
        let nav = Navigator::planner(&grid, ctx.config.agent.navigation.clone());
        let agent = ObjectNavAgent::new(
            ctx.config.baselines.objectnav.clone(),
            ctx.episode,
            &graph,
            grid,
            nav,
            ViewConfig::from_detector(&ctx.config.sim.detector),
            Arc::new(EmbeddingSimilarity),
        )
        .map_err(|e| setup_err(ctx, e))?;
        Ok(Box::new(agent))
    }
}

/// InstructNav-like step-by-step planner ([`nlslam_baselines::PlannerAgent`]).
pub struct Planner;

impl Method for Planner {
    fn name(&self) -> &str {
        "planner"
    }
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, EvalError> {
        let graph = inferred_graph(ctx)?;
        let grid = ctx.world.nav_grid().clone();
        let nav = Navigator::planner(&grid, ctx.config.agent.navigation.clone());
        let agent = PlannerAgent::new(
            ctx.config.baselines.planner.clone(),
            ctx.episode,
            &graph,
            grid,
            nav,
            Arc::new(EmbeddingSimilarity),
        )
        .map_err(|e| setup_err(ctx, e))?;
        Ok(Box::new(agent))
    }
}

/// The names `--method` accepts, in the order reports list them.
pub const METHODS: &[&str] = &["nlslam", "objectnav", "planner", "oracle"];

/// The method called `name`.
pub fn method_by_name(name: &str) -> Result<Box<dyn Method>, EvalError> {
    match name {
        "nlslam" => Ok(Box::new(NlSlam)),
        "objectnav" => Ok(Box::new(ObjectNav)),
        "planner" => Ok(Box::new(Planner)),
        "oracle" => Ok(Box::new(Oracle)),
        _ => Err(EvalError::UnknownMethod {
            name: name.to_string(),
            known: METHODS.join(", "),
        }),
    }
}
