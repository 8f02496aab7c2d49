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
use nlslam_nav::{MapSetting, PlanningGrid};
use nlslam_sim::{Agent, Pose2};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// What a method is given to build the agent of one episode: what a robot has (the
/// instruction, its start pose, the frame of its map) and nothing else. The ground truth
/// (goal, gold graph, reference path, the world's objects and true map) is in
/// [`Privileged`], present only for methods that declare [`Method::privileges`]: oracles and
/// the oracle ablations.
pub struct EpisodeContext<'a> {
    /// The episode id (names the agent's seeded streams).
    pub id: &'a str,
    /// The instruction text.
    pub instruction: &'a str,
    /// The start pose `T_world_robot`, as VLN-CE gives it.
    pub start: Pose2,
    /// The frame the robot lays its occupancy map on: origin, resolution and size of the
    /// world's grid, every cell blocked (no occupancy is given). It bounds the map buffer to the
    /// world's bounding box: the one piece of the world a non-privileged method receives.
    pub map_frame: &'a Arc<PlanningGrid>,
    /// The run seed: agents draw from `Stream::new(run_seed, id, Purpose::Policy)`.
    pub run_seed: u64,
    privileged: Option<Privileged<'a>>,
}

/// The ground truth of an episode, for privileged methods only.
#[derive(Clone, Copy)]
pub struct Privileged<'a> {
    /// The whole episode record (goal, gold graph, reference path).
    pub episode: &'a Episode,
    /// The world (true map, objects, geometry).
    pub world: &'a dyn EnvWorld,
}

impl<'a> EpisodeContext<'a> {
    /// The context of `episode` in `world`: the ground truth is kept only when `privileged`.
    pub fn new(
        episode: &'a Episode,
        world: &'a dyn EnvWorld,
        run_seed: u64,
        privileged: bool,
    ) -> Self {
        EpisodeContext {
            id: &episode.id,
            instruction: &episode.instruction,
            start: episode.start,
            map_frame: world.map_frame(),
            run_seed,
            privileged: privileged.then_some(Privileged { episode, world }),
        }
    }

    /// The ground truth, when the method declared [`Method::privileges`].
    pub fn privileged(&self) -> Option<&Privileged<'a>> {
        self.privileged.as_ref()
    }

    /// The ground truth, or the episode's [`SetupError`] naming `what` needed it (a method
    /// that reads it must declare [`Method::privileges`]).
    pub fn require_privileged(&self, what: &str) -> Result<&Privileged<'a>, SetupError> {
        self.privileged.as_ref().ok_or_else(|| {
            SetupError::new(
                self,
                format!("{what} needs the ground truth, which this method did not declare"),
            )
        })
    }

    /// The grid a navigator plans on under `map`: the world's true grid for the known-map
    /// ablation (privileged), else the empty map frame the sensed map is laid on.
    pub fn planning_grid(&self, map: MapSetting) -> Result<Arc<PlanningGrid>, SetupError> {
        match map {
            MapSetting::Known => Ok(self
                .require_privileged("navigation.map = known")?
                .world
                .nav_grid()
                .clone()),
            MapSetting::Sensed => Ok(self.map_frame.clone()),
        }
    }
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
            episode: ctx.id.to_string(),
            message: message.to_string(),
        }
    }
}

/// A navigation method evaluated by the episode loop.
pub trait Method: Send + Sync {
    /// Its `--method` name.
    fn name(&self) -> &str;
    /// Whether it reads the ground truth (under its configuration): then its context carries
    /// [`Privileged`] and its agent receives [`nlslam_sim::Truth`] before every step
    /// ([`Agent::observe_truth`]). Default: no, a robot's view only.
    fn privileges(&self) -> bool {
        false
    }
    /// The agent for one episode.
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, SetupError>;
    /// The phrase vectors its agents compare instruction phrases and detections with, when it
    /// compares text: the runner encodes a run's phrases with them up front and records what
    /// made them ([`nlslam_language::EncoderInfo`]). Default: none (the method reads no text).
    fn text_embeddings(&self) -> Option<&nlslam_language::TextEmbeddings> {
        None
    }
}

/// Where methods take the instruction's language-inferred graph from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraphSource {
    /// Parsed from the instruction text by the language crate's parser (the real task).
    Parsed,
    /// The episode's gold graph (an oracle parser, for ablations).
    Gold,
    /// Cached answers of an LLM (`eval.llm_answers`, written by `nlslam parse --llm`), per
    /// episode; an episode without a valid answer falls back to the rule parser
    /// ([`inferred_graph_llm`]).
    Llm,
}

/// Where an episode's graph came from under [`GraphSource::Llm`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LlmGraphOrigin {
    /// The cached LLM answer.
    Llm,
    /// No answer for the episode: the rule parser.
    RulesMissing,
    /// The answer is not a valid graph (why): the rule parser.
    RulesInvalid(String),
}

/// The graph of `ctx`'s episode from cached LLM answers, falling back to the rule parser when
/// the answer is missing or invalid; says which it used.
pub fn inferred_graph_llm(
    ctx: &EpisodeContext<'_>,
    answers: &nlslam_language::LlmAnswers,
    parser: &nlslam_language::Parser,
) -> Result<(InferredGraph, LlmGraphOrigin), SetupError> {
    let origin = match answers.lookup(ctx.id) {
        nlslam_language::LlmLookup::Answer(g) => return Ok((g.clone(), LlmGraphOrigin::Llm)),
        nlslam_language::LlmLookup::Invalid(e) => LlmGraphOrigin::RulesInvalid(e.to_string()),
        nlslam_language::LlmLookup::Missing => LlmGraphOrigin::RulesMissing,
    };
    Ok((inferred_graph(ctx, GraphSource::Parsed, parser)?, origin))
}

/// The instruction's inferred graph, per `source`; `parser` reads the instruction under
/// [`GraphSource::Parsed`] (the run's settings, detector label set and sentence encoder). A
/// parse failure is the episode's [`SetupError`].
pub fn inferred_graph(
    ctx: &EpisodeContext<'_>,
    source: GraphSource,
    parser: &nlslam_language::Parser,
) -> Result<InferredGraph, SetupError> {
    match source {
        GraphSource::Gold => Ok(ctx
            .require_privileged("eval.inferred_graph = gold")?
            .episode
            .gold
            .clone()),
        GraphSource::Parsed => parser
            .parse(ctx.instruction)
            .map(|p| p.graph)
            .map_err(|e| SetupError::new(ctx, format!("instruction does not parse: {e}"))),
        GraphSource::Llm => Err(SetupError::new(
            ctx,
            "eval.inferred_graph = llm needs the cached answers (eval.llm_answers)",
        )),
    }
}
