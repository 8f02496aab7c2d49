//! The methods `--method NAME` runs, each behind the episode loop's [`Method`] trait
//! (`nlslam-rollout`). A method is built once per run from the resolved [`RunConfig`] and the
//! run's phrase vectors (the `text` section, loaded once: [`nlslam_encoder::TextConfig::load`])
//! and keeps the sections it uses; [`method_with_text`] is the registry.

use crate::config::RunConfig;
use crate::error::EvalError;
use nlslam_agent::{AgentConfig, Navigator, NavigatorConfig, NlSlamAgent};
use nlslam_baselines::{
    Localization, ObjectNavAgent, ObjectNavConfig, OracleAgent, OracleConfig, PlannerAgent,
    PlannerConfig, TableSimilarity, ViewConfig,
};
use nlslam_language::{InferredGraph, LlmAnswers, Parser, TextEmbeddings};
use nlslam_rollout::{
    EpisodeContext, GraphSource, Method, SetupError, inferred_graph, inferred_graph_llm,
};
use nlslam_sim::Agent;
use std::sync::Arc;

/// Where a method takes each episode's inferred graph from: `eval.inferred_graph`, and under
/// `llm` the cached answers (an episode without a valid one falls back to the rule parser;
/// `nlslam eval` reports how many did, from [`llm_graph_sources`]).
#[derive(Clone)]
pub struct GraphChoice {
    /// `eval.inferred_graph`.
    pub source: GraphSource,
    /// The cached LLM answers (needed under [`GraphSource::Llm`]).
    pub llm: Option<Arc<LlmAnswers>>,
    /// The rule parser (the run's `language` section, detector label set and phrase vectors).
    pub parser: Arc<Parser>,
}

impl GraphChoice {
    /// `config`'s graph source, without LLM answers, parsing with the vectors `text`.
    pub fn new(config: &RunConfig, text: Arc<TextEmbeddings>) -> Self {
        GraphChoice {
            source: config.eval.inferred_graph,
            llm: None,
            parser: Arc::new(run_parser(config, text)),
        }
    }

    fn graph(&self, ctx: &EpisodeContext<'_>) -> Result<InferredGraph, SetupError> {
        match (self.source, &self.llm) {
            (GraphSource::Llm, Some(a)) => inferred_graph_llm(ctx, a, &self.parser).map(|(g, _)| g),
            (s, _) => inferred_graph(ctx, s, &self.parser),
        }
    }
}

/// The labels the run's detector reports (`sim.detector.labels` over the world vocabulary,
/// in the vocabulary's order, each once): what the parser grounds instruction nouns to.
pub fn detector_vocabulary(config: &RunConfig) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for c in nlslam_language::grounding::default_labels() {
        let l = config.sim.detector.labels.label(c);
        if !out.iter().any(|o| o == l) {
            out.push(l.to_string());
        }
    }
    out
}

/// The run's rule parser: the `language` section, grounding to [`detector_vocabulary`] by the
/// vectors `text` (the ones association compares).
pub fn run_parser(config: &RunConfig, text: Arc<TextEmbeddings>) -> Parser {
    Parser::new(config.language.clone(), detector_vocabulary(config), text)
}

/// Which graph source each episode of `episodes` gets under `eval.inferred_graph = llm`, in
/// file order: `(id, origin)`; the same rule as the methods use (no instruction is parsed).
pub fn llm_graph_sources<'e>(
    episodes: impl IntoIterator<Item = &'e str>,
    answers: &LlmAnswers,
) -> Vec<(String, nlslam_rollout::LlmGraphOrigin)> {
    use nlslam_language::LlmLookup;
    use nlslam_rollout::LlmGraphOrigin;
    episodes
        .into_iter()
        .map(|id| {
            let o = match answers.lookup(id) {
                LlmLookup::Answer(_) => LlmGraphOrigin::Llm,
                LlmLookup::Invalid(e) => LlmGraphOrigin::RulesInvalid(e.to_string()),
                LlmLookup::Missing => LlmGraphOrigin::RulesMissing,
            };
            (id.to_string(), o)
        })
        .collect()
}

/// The ground-truth upper bound: follows the reference path with the true pose
/// ([`nlslam_baselines::OracleAgent`]).
pub struct Oracle {
    config: OracleConfig,
    navigation: NavigatorConfig,
}

impl Oracle {
    /// The method with `config`'s `baselines.oracle` and `navigation` sections.
    pub fn new(config: &RunConfig) -> Self {
        Oracle {
            config: config.baselines.oracle.clone(),
            navigation: config.navigation.clone(),
        }
    }
}

impl Method for Oracle {
    fn name(&self) -> &str {
        "oracle"
    }
    fn privileges(&self) -> bool {
        true
    }
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, SetupError> {
        let truth = ctx.require_privileged("the oracle")?;
        // The oracle keeps the true map whatever `navigation.map` says.
        let config = nlslam_agent::NavigatorConfig {
            map: nlslam_agent::MapSetting::Known,
            ..self.navigation.clone()
        };
        let nav = Navigator::planner(truth.world.nav_grid(), config);
        Ok(Box::new(
            OracleAgent::new(
                &truth.episode.reference_path,
                truth.episode.goal,
                self.config.clone(),
            )
            .with_navigator(nav),
        ))
    }
}

/// NL-SLAM: the language-inferred factor graph fused with landmark SLAM
/// ([`nlslam_agent::NlSlamAgent`]).
pub struct NlSlam {
    agent: AgentConfig,
    graph: GraphChoice,
    text: Arc<TextEmbeddings>,
}

impl NlSlam {
    /// The method with `config`'s `agent` and `navigation` sections and `eval.inferred_graph`,
    /// associating with the phrase vectors `text`.
    pub fn new(config: &RunConfig, text: Arc<TextEmbeddings>) -> Self {
        NlSlam {
            agent: AgentConfig {
                navigation: config.navigation.clone(),
                ..config.agent.clone()
            },
            graph: GraphChoice::new(config, text.clone()),
            text,
        }
    }

    /// The agent of one episode, as the concrete type (`nlslam run` reads its trace).
    pub fn build(&self, ctx: &EpisodeContext<'_>) -> Result<NlSlamAgent, SetupError> {
        let graph = self.graph.graph(ctx)?;
        let grid = ctx.planning_grid(self.agent.navigation.map)?;
        NlSlamAgent::new(
            self.agent.clone(),
            graph,
            ctx.start,
            &grid,
            ctx.run_seed,
            ctx.id,
        )
        .map(|a| a.with_embeddings(self.text.clone()))
        .map_err(|e| SetupError::new(ctx, e))
    }
}

impl Method for NlSlam {
    fn name(&self) -> &str {
        "nlslam"
    }
    /// The oracle navigator (true pose), the known map and the gold graph are oracle ablations.
    fn privileges(&self) -> bool {
        self.agent.navigator == nlslam_agent::NavigatorKind::Oracle
            || self.agent.navigation.map == nlslam_agent::MapSetting::Known
            || self.graph.source == GraphSource::Gold
    }
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, SetupError> {
        Ok(Box::new(self.build(ctx)?))
    }
    fn text_embeddings(&self) -> Option<&TextEmbeddings> {
        Some(&self.text)
    }
}

/// VLFM-like sequential object search ([`nlslam_baselines::ObjectNavAgent`]).
pub struct ObjectNav {
    config: ObjectNavConfig,
    navigation: NavigatorConfig,
    view: ViewConfig,
    graph: GraphChoice,
    text: Arc<TextEmbeddings>,
}

impl ObjectNav {
    /// The method with `config`'s `baselines.objectnav`, `navigation` section and detector view,
    /// matching text with the phrase vectors `text`.
    pub fn new(config: &RunConfig, text: Arc<TextEmbeddings>) -> Self {
        ObjectNav {
            config: config.baselines.objectnav.clone(),
            navigation: config.navigation.clone(),
            view: ViewConfig::from_detector(&config.sim.detector),
            graph: GraphChoice::new(config, text.clone()),
            text,
        }
    }
}

impl Method for ObjectNav {
    fn name(&self) -> &str {
        "objectnav"
    }
    /// The true pose, the known map and the gold graph are oracle ablations.
    fn privileges(&self) -> bool {
        self.config.localization == Localization::TruePose
            || self.navigation.map == nlslam_agent::MapSetting::Known
            || self.graph.source == GraphSource::Gold
    }
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, SetupError> {
        let graph = self.graph.graph(ctx)?;
        let grid = ctx.planning_grid(self.navigation.map)?;
        let nav = Navigator::planner(&grid, self.navigation.clone());
        let agent = ObjectNavAgent::new(
            self.config.clone(),
            ctx.id,
            ctx.start,
            &graph,
            grid,
            nav,
            self.view.clone(),
            Arc::new(TableSimilarity(self.text.clone())),
        )
        .map_err(|e| SetupError::new(ctx, e))?;
        Ok(Box::new(agent))
    }
    fn text_embeddings(&self) -> Option<&TextEmbeddings> {
        Some(&self.text)
    }
}

/// InstructNav-like step-by-step planner ([`nlslam_baselines::PlannerAgent`]).
pub struct Planner {
    config: PlannerConfig,
    navigation: NavigatorConfig,
    graph: GraphChoice,
    text: Arc<TextEmbeddings>,
}

impl Planner {
    /// The method with `config`'s `baselines.planner` and `navigation` sections, matching text
    /// with the phrase vectors `text`.
    pub fn new(config: &RunConfig, text: Arc<TextEmbeddings>) -> Self {
        Planner {
            config: config.baselines.planner.clone(),
            navigation: config.navigation.clone(),
            graph: GraphChoice::new(config, text.clone()),
            text,
        }
    }
}

impl Method for Planner {
    fn name(&self) -> &str {
        "planner"
    }
    /// The true pose, the known map and the gold graph are oracle ablations.
    fn privileges(&self) -> bool {
        self.config.localization == Localization::TruePose
            || self.navigation.map == nlslam_agent::MapSetting::Known
            || self.graph.source == GraphSource::Gold
    }
    fn agent<'a>(&self, ctx: &EpisodeContext<'a>) -> Result<Box<dyn Agent + 'a>, SetupError> {
        let graph = self.graph.graph(ctx)?;
        let grid = ctx.planning_grid(self.navigation.map)?;
        let nav = Navigator::planner(&grid, self.navigation.clone());
        let agent = PlannerAgent::new(
            self.config.clone(),
            ctx.id,
            ctx.start,
            &graph,
            grid,
            nav,
            Arc::new(TableSimilarity(self.text.clone())),
        )
        .map_err(|e| SetupError::new(ctx, e))?;
        Ok(Box::new(agent))
    }
    fn text_embeddings(&self) -> Option<&TextEmbeddings> {
        Some(&self.text)
    }
}

/// The names `--method` accepts, in the order reports list them.
pub const METHODS: &[&str] = &["nlslam", "objectnav", "planner", "oracle"];

/// The method called `name`, configured from `config` (resolved and validated:
/// [`RunConfig::resolve`]), comparing text with the compiled-in table whatever `config.text`
/// says (tests and tools that need no model; the CLI loads `config.text` and calls
/// [`method_with_text`]).
pub fn method_by_name(name: &str, config: &RunConfig) -> Result<Box<dyn Method>, EvalError> {
    method_with_text(name, config, TextEmbeddings::builtin_shared())
}

/// The method called `name`, configured from `config`, comparing text with `text` (the run's
/// phrase vectors: [`nlslam_encoder::TextConfig::load`] of `config.text`).
pub fn method_with_text(
    name: &str,
    config: &RunConfig,
    text: Arc<TextEmbeddings>,
) -> Result<Box<dyn Method>, EvalError> {
    method_with_answers(name, config, text, None)
}

/// [`method_with_text`] with the cached LLM answers `eval.inferred_graph = llm` reads
/// (required then: without them the configuration is refused).
pub fn method_with_answers(
    name: &str,
    config: &RunConfig,
    text: Arc<TextEmbeddings>,
    llm: Option<Arc<LlmAnswers>>,
) -> Result<Box<dyn Method>, EvalError> {
    if config.eval.inferred_graph == GraphSource::Llm && llm.is_none() {
        return Err(EvalError::Config(nlslam_config::ConfigError::OutOfRange {
            key: "eval.inferred_graph".into(),
            value: "llm".into(),
            problem: "needs the cached LLM answers: `nlslam eval --llm-answers FILE` (written by `nlslam parse --llm`)".into(),
        }));
    }
    let graph = GraphChoice {
        llm,
        ..GraphChoice::new(config, text.clone())
    };
    match name {
        "nlslam" => Ok(Box::new(NlSlam {
            graph,
            ..NlSlam::new(config, text)
        })),
        "objectnav" => Ok(Box::new(ObjectNav {
            graph,
            ..ObjectNav::new(config, text)
        })),
        "planner" => Ok(Box::new(Planner {
            graph,
            ..Planner::new(config, text)
        })),
        "oracle" => Ok(Box::new(Oracle::new(config))),
        _ => Err(EvalError::UnknownMethod {
            name: name.to_string(),
            known: METHODS.join(", "),
        }),
    }
}
