//! Methods: what `--method NAME` runs. A [`Method`] holds its own configuration, checked once
//! before any episode runs, and builds one [`Agent`] per episode from an [`EpisodeContext`].
//!
//! Two kinds of error stay apart on purpose: a bad *configuration* is the run's fault and is
//! refused before the first episode (the caller validates when it builds the method); an
//! episode whose agent cannot be built (its instruction parses to nothing) is that *episode's*
//! failure, a [`SetupError`], recorded and counted like any other failure while the run goes on.

use crate::world::EnvWorld;
use nlslam_episodes::Episode;
use nlslam_language::InferredGraph;
use nlslam_sim::Agent;
use serde::{Deserialize, Serialize};

/// What a method sees when it builds the agent of one episode.
pub struct EpisodeContext<'a> {
    /// The episode (instruction, start, and the ground truth that only oracles may read: goal,
    /// gold graph, reference path).
    pub episode: &'a Episode,
    /// Its world, shared by every episode in it.
    pub world: &'a dyn EnvWorld,
    /// The run seed: agents draw from `Stream::new(run_seed, &episode.id, Purpose::Policy)`.
    pub run_seed: u64,
}

/// An episode whose agent cannot be built (for example an instruction that parses to
/// nothing): the episode fails with `failure: agent_setup` and the run goes on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("episode `{episode}`: agent set-up: {message}")]
pub struct SetupError {
    /// Episode id.
    pub episode: String,
    /// What went wrong.
    pub message: String,
}

impl SetupError {
    /// The set-up error of `ctx`'s episode.
    pub fn new(ctx: &EpisodeContext<'_>, message: impl std::fmt::Display) -> Self {
        SetupError {
            episode: ctx.episode.id.clone(),
            message: message.to_string(),
        }
    }
}

/// A navigation method evaluated by the episode loop.
pub trait Method: Send + Sync {
    /// Its `--method` name.
    fn name(&self) -> &str;
    /// The agent for one episode.
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, SetupError>;
}

/// Where methods take the instruction's language-inferred graph from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraphSource {
    /// Parsed from the instruction text by the language crate's parser (the real task).
    Parsed,
    /// The episode's gold graph (an oracle parser, for ablations).
    Gold,
}

/// The instruction's inferred graph, per `source`. A parse failure is the episode's
/// [`SetupError`].
pub fn inferred_graph(
    ctx: &EpisodeContext<'_>,
    source: GraphSource,
) -> Result<InferredGraph, SetupError> {
    match source {
        GraphSource::Gold => Ok(ctx.episode.gold.clone()),
        GraphSource::Parsed => nlslam_language::parse(&ctx.episode.instruction)
            .map(|p| p.graph)
            .map_err(|e| SetupError::new(ctx, format!("instruction does not parse: {e}"))),
    }
}
