//! [`RunConfig`]: one serde struct for everything a run uses, overridable with
//! `--set key=value` (dotted paths, or the short aliases of [`ALIASES`]) and config files, and
//! fingerprinted into `run.json` so that a resumed run cannot mix configurations.

use crate::summary::SummaryConfig;
use nlslam_agent::{AgentConfig, NavigatorConfig};
use nlslam_baselines::{ObjectNavConfig, OracleConfig, PlannerConfig};
use nlslam_config::{ConfigError, Override};
pub use nlslam_rollout::GraphSource;
use nlslam_rollout::MetricsConfig;
use nlslam_sim::SimConfig;
use nlslam_world::GridConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The episode loop and the metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Where the inferred graph comes from: `parsed` (default: the rule parser), `gold` (the
    /// episode's gold graph, an oracle ablation) or `llm` (cached LLM answers given with
    /// `nlslam eval --llm-answers FILE`, the rule parser for an episode without a valid one).
    /// Alias `parser` (`--set parser=llm`).
    pub inferred_graph: GraphSource,
    /// Step limit of an episode (actions, the final `Stop` included). Default 500 (VLN-CE).
    pub max_steps: usize,
    /// Metric thresholds (success distance 3.0 m, strict 1.0 m, nDTW 3.0 m).
    pub metrics: MetricsConfig,
    /// Bootstrap intervals (1000 replicates, 95%).
    pub summary: SummaryConfig,
    /// The navigable grid of world files, for the geodesic distances of the metrics
    /// (0.05 m cells; `robot_radius_m` should equal `sim.robot.radius_m`, 0.18 m).
    pub grid: GridConfig,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            inferred_graph: GraphSource::Parsed,
            max_steps: 500,
            metrics: MetricsConfig::default(),
            summary: SummaryConfig::default(),
            grid: GridConfig::default(),
        }
    }
}

/// Configuration of the baseline methods.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaselinesConfig {
    /// The `oracle` method.
    pub oracle: OracleConfig,
    /// The `objectnav` method (VLFM-like).
    pub objectnav: ObjectNavConfig,
    /// The `planner` method (InstructNav-like).
    pub planner: PlannerConfig,
}

/// Everything a run uses. Every leaf is a `--set` key (`sim.detector.fov_deg=120`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// The simulator: robot, odometry, detector.
    pub sim: SimConfig,
    /// The NL-SLAM agent (`max_steps` follows `eval.max_steps` unless set explicitly: see
    /// [`RunConfig::resolve`]).
    pub agent: AgentConfig,
    /// The navigator every method drives with: the map it plans on (`map = sensed | known`),
    /// the controller and the sensed map's parameters. Shared by `nlslam`, `objectnav` and
    /// `planner`; the `oracle` method keeps the true map whatever `map` says.
    /// `turn_step_deg` follows `sim.robot.turn_deg` unless set explicitly.
    pub navigation: NavigatorConfig,
    /// Episode loop and metrics.
    pub eval: EvalConfig,
    /// Baseline methods.
    pub baselines: BaselinesConfig,
    /// The phrase vectors every method compares text with: `text.encoder = auto` (default:
    /// the sentence encoder at `text.model` when it is there, else the compiled-in table, said
    /// in a warning and recorded in `run.json`/`metrics.json`), `model`, or `table`.
    pub text: nlslam_encoder::TextConfig,
    /// The rule parser every method reads its instruction with (`eval.inferred_graph =
    /// parsed`): `language.grounding.*` grounds landmark nouns to the detector's label set
    /// (`sim.detector.labels`) by the cosine of the run's `text` vectors.
    pub language: nlslam_language::ParserConfig,
}

/// Short names for frequently swept keys: `(alias, dotted path)`.
pub const ALIASES: &[(&str, &str)] = &[
    ("alpha", "agent.alpha"),
    ("uncertainty", "agent.uncertainty"),
    ("similarity_threshold", "agent.similarity_threshold"),
    ("association", "agent.association"),
    ("navigator", "agent.navigator"),
    ("map", "navigation.map"),
    ("range", "sim.range.mode"),
    ("pose_sensor", "sim.pose_sensor.mode"),
    ("graph", "eval.inferred_graph"),
    ("parser", "eval.inferred_graph"),
    ("detector", "sim.detector.mode"),
    ("fov", "sim.detector.fov_deg"),
    ("max_range", "sim.detector.max_range_m"),
    ("misclassification", "sim.detector.misclassification_prob"),
    ("false_positives", "sim.detector.false_positives_per_step"),
    ("range_noise", "sim.detector.range_sigma_m"),
    ("bearing_noise", "sim.detector.bearing_sigma_deg"),
    ("p_near", "sim.detector.p_near"),
    ("p_far", "sim.detector.p_far"),
    ("odometry_alpha1", "sim.odometry.alpha1"),
    ("odometry_alpha2", "sim.odometry.alpha2"),
    ("odometry_alpha3", "sim.odometry.alpha3"),
    ("odometry_alpha4", "sim.odometry.alpha4"),
    ("success_distance", "eval.metrics.success_distance_m"),
    ("max_steps", "eval.max_steps"),
    ("bootstrap", "eval.summary.bootstrap_replicates"),
];

impl RunConfig {
    /// The map the methods plan on, as tables write it: `sensed` (built from the range scans)
    /// or `known` (the world's grid, the ablation). The `oracle` method always plans on the
    /// true map whatever this says.
    pub fn map_setting(&self) -> &'static str {
        match self.navigation.map {
            nlslam_agent::MapSetting::Sensed => "sensed",
            nlslam_agent::MapSetting::Known => "known",
        }
    }

    /// Where `method` takes its pose from under this configuration, as tables write it.
    pub fn localisation(&self, method: &str) -> String {
        use nlslam_baselines::Localization as L;
        let sensor = self.sim.pose_sensor.mode != nlslam_sim::PoseSensorMode::None;
        let baseline = |l: L| match l {
            L::DeadReckoning => "dead reckoning".to_string(),
            L::TruePose => "true pose".to_string(),
            L::GpsCompass => "GPS+compass".to_string(),
        };
        match method {
            "nlslam" => match self.agent.navigator {
                nlslam_agent::NavigatorKind::Oracle => "true pose (oracle navigator)".into(),
                nlslam_agent::NavigatorKind::Planner if sensor => {
                    "SLAM with GPS+compass priors".into()
                }
                nlslam_agent::NavigatorKind::Planner => "SLAM".into(),
            },
            "objectnav" => baseline(self.baselines.objectnav.localization),
            "planner" => baseline(self.baselines.planner.localization),
            "oracle" => "true pose (true map)".into(),
            other => format!("(method `{other}`)"),
        }
    }

    /// The run's configuration, resolved once before any episode: defaults, then the config
    /// file (if any), then the overrides in order; then the derived settings
    /// ([`RunConfig::derive`]) for every key the user did not set; then every range checked
    /// ([`RunConfig::validate`]). An error names the full dotted key.
    pub fn resolve(file: Option<&Path>, overrides: &[Override]) -> Result<RunConfig, ConfigError> {
        let loaded = nlslam_config::load(file, &RunConfig::default(), overrides, ALIASES)?;
        Self::resolve_loaded(loaded)
    }

    /// [`RunConfig::resolve`] with the config file given as `(path, text)` (the path picks
    /// JSON or TOML and names the file in errors).
    pub fn resolve_text(
        file: Option<(&Path, &str)>,
        overrides: &[Override],
    ) -> Result<RunConfig, ConfigError> {
        let loaded = nlslam_config::load_text(file, &RunConfig::default(), overrides, ALIASES)?;
        Self::resolve_loaded(loaded)
    }

    fn resolve_loaded(loaded: nlslam_config::Loaded<RunConfig>) -> Result<RunConfig, ConfigError> {
        let mut c = loaded.config.clone();
        c.derive(|key| loaded.is_explicit(key));
        c.validate()?;
        Ok(c)
    }

    /// Settings that follow others unless set explicitly (`explicit(key)` says which were):
    /// the navigator turns by the simulator's step (`navigation.turn_step_deg` and
    /// `baselines.oracle.turn_deg` ← `sim.robot.turn_deg`), the agent gives up with the runner
    /// (`agent.max_steps` ← `eval.max_steps`), the metrics' grid and the sensed map inflate by
    /// the robot radius (`eval.grid.robot_radius_m` and `navigation.sensed.robot_radius_m` ←
    /// `sim.robot.radius_m`). An explicit value is kept as given,
    /// even when it disagrees (an ablation may want a mismatched controller).
    pub fn derive(&mut self, explicit: impl Fn(&str) -> bool) {
        if !explicit("navigation.turn_step_deg") {
            self.navigation.turn_step_deg = self.sim.robot.turn_deg;
        }
        if !explicit("navigation.sensed.robot_radius_m") {
            self.navigation.sensed.robot_radius_m = self.sim.robot.radius_m;
        }
        if !explicit("baselines.oracle.turn_deg") {
            self.baselines.oracle.turn_deg = self.sim.robot.turn_deg;
        }
        if !explicit("agent.max_steps") {
            self.agent.max_steps = self.eval.max_steps;
        }
        if !explicit("eval.grid.robot_radius_m") {
            self.eval.grid.robot_radius_m = self.sim.robot.radius_m;
        }
    }

    /// Check every value of every section is finite and in range; the error names the full
    /// dotted key (`agent.alpha`, `sim.detector.p_far`, `baselines.objectnav.reach_m`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let range = |key: String, value: String, problem: String| ConfigError::OutOfRange {
            key,
            value,
            problem,
        };
        self.sim.validate().map_err(|e| match e {
            nlslam_sim::SimError::Config { key, problem } => {
                let value = leaf_value(self, &key);
                range(key, value, problem)
            }
            other => range("sim".into(), String::new(), other.to_string()),
        })?;
        self.navigation
            .validate("navigation")
            .map_err(|e| range(e.key, e.value, e.problem))?;
        let mut agent = self.agent.clone();
        agent.navigation = self.navigation.clone();
        agent
            .validate()
            .map_err(|e| range(format!("agent.{}", e.key), e.value, e.problem))?;
        let baseline = |e: nlslam_baselines::BaselineError| match e {
            nlslam_baselines::BaselineError::BadConfig { key, reason } => {
                let key = format!("baselines.{key}");
                let value = leaf_value(self, &key);
                range(key, value, reason)
            }
            other => range("baselines".into(), String::new(), other.to_string()),
        };
        let no_sensor = self.sim.pose_sensor.mode == nlslam_sim::PoseSensorMode::None;
        for (key, loc) in [
            (
                "baselines.objectnav.localization",
                self.baselines.objectnav.localization,
            ),
            (
                "baselines.planner.localization",
                self.baselines.planner.localization,
            ),
        ] {
            if no_sensor && loc == nlslam_baselines::Localization::GpsCompass {
                return Err(range(
                    key.into(),
                    "gps_compass".into(),
                    "needs a pose sensor: set sim.pose_sensor.mode=gps_compass".into(),
                ));
            }
        }
        self.baselines.objectnav.validate().map_err(baseline)?;
        self.baselines.planner.validate().map_err(baseline)?;
        self.baselines.oracle.validate().map_err(baseline)?;
        self.text.validate().map_err(|e| match e {
            nlslam_encoder::EncoderError::Config { key, problem } => {
                let value = leaf_value(self, &key);
                range(key, value, problem)
            }
            other => range("text".into(), String::new(), other.to_string()),
        })?;
        self.language.validate().map_err(|(key, problem)| {
            let key = format!("language.{key}");
            let value = leaf_value(self, &key);
            range(key, value, problem)
        })?;
        let e = &self.eval;
        if e.max_steps == 0 {
            return Err(range(
                "eval.max_steps".into(),
                "0".into(),
                "must be at least 1".into(),
            ));
        }
        let positive = [
            (
                "eval.metrics.success_distance_m",
                e.metrics.success_distance_m,
            ),
            (
                "eval.metrics.strict_success_distance_m",
                e.metrics.strict_success_distance_m,
            ),
            ("eval.metrics.ndtw_threshold_m", e.metrics.ndtw_threshold_m),
            ("eval.grid.resolution_m", e.grid.resolution_m),
            ("eval.grid.robot_radius_m", e.grid.robot_radius_m),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(range(
                    key.into(),
                    v.to_string(),
                    "must be finite and positive".into(),
                ));
            }
        }
        if !(e.grid.margin_m.is_finite() && e.grid.margin_m >= 0.0) {
            return Err(range(
                "eval.grid.margin_m".into(),
                e.grid.margin_m.to_string(),
                "must be finite and non-negative".into(),
            ));
        }
        let c = e.summary.confidence;
        if !(c.is_finite() && c > 0.0 && c < 1.0) {
            return Err(range(
                "eval.summary.confidence".into(),
                c.to_string(),
                "must lie in (0, 1)".into(),
            ));
        }
        Ok(())
    }

    /// The config's stable fingerprint (16 hex digits), recorded in `run.json`.
    pub fn fingerprint(&self) -> String {
        nlslam_config::fingerprint(self)
    }

    /// The settings of one episode of this run.
    pub fn episode_settings(&self) -> nlslam_rollout::EpisodeSettings<'_> {
        nlslam_rollout::EpisodeSettings {
            sim: &self.sim,
            max_steps: self.eval.max_steps,
            metrics: &self.eval.metrics,
        }
    }
}

/// The value of a dotted leaf of `config`, formatted (empty when there is no such leaf).
fn leaf_value(config: &RunConfig, key: &str) -> String {
    nlslam_config::leaves(config)
        .into_iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.to_string())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aliases_resolve_to_existing_keys() {
        let keys: Vec<String> = nlslam_config::leaves(&RunConfig::default())
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        for (alias, path) in ALIASES {
            assert!(keys.iter().any(|k| k == path), "alias {alias} → {path}");
        }
        let c = RunConfig::resolve(
            None,
            &[
                Override::parse("detector=oracle").unwrap(),
                Override::parse("success_distance=1.5").unwrap(),
            ],
        )
        .unwrap();
        assert_eq!(c.eval.metrics.success_distance_m, 1.5);
        assert_eq!(c.sim.detector.mode, nlslam_sim::DetectorMode::Oracle);
        assert_ne!(c.fingerprint(), RunConfig::default().fingerprint());
        assert!(RunConfig::resolve(None, &[Override::parse("eval.max_step=3").unwrap()]).is_err());
    }

    fn resolve(sets: &[&str]) -> Result<RunConfig, ConfigError> {
        let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
        RunConfig::resolve(None, &o)
    }

    #[test]
    fn out_of_range_values_are_refused_naming_the_full_key() {
        for (set, key) in [
            ("alpha=-1", "agent.alpha"),
            ("similarity_threshold=2", "agent.similarity_threshold"),
            ("sim.detector.p_far=1.5", "sim.detector.p_far"),
            ("max_steps=0", "eval.max_steps"),
            ("eval.summary.confidence=1", "eval.summary.confidence"),
            (
                "baselines.objectnav.reach_m=-2",
                "baselines.objectnav.reach_m",
            ),
            (
                "baselines.oracle.stop_radius_m=0",
                "baselines.oracle.stop_radius_m",
            ),
        ] {
            let e = resolve(&[set]).unwrap_err().to_string();
            assert!(e.contains(&format!("`{key}`")), "{set}: {e}");
        }
        assert!(resolve(&["alpha=0", "similarity_threshold=0.9"]).is_ok());
    }

    #[test]
    fn derived_settings_never_overwrite_an_explicit_choice() {
        // Derived: the navigator follows the simulator's turn step and radius.
        let c = resolve(&["sim.robot.turn_deg=30", "sim.robot.radius_m=0.2"]).unwrap();
        assert_eq!(c.navigation.turn_step_deg, 30.0);
        assert_eq!(c.baselines.oracle.turn_deg, 30.0);
        assert_eq!(c.eval.grid.robot_radius_m, 0.2);
        let c = resolve(&["max_steps=200"]).unwrap();
        assert_eq!(c.agent.max_steps, 200);
        // Explicit: kept as given, whatever the order of the overrides.
        let c = resolve(&["navigation.turn_step_deg=10", "sim.robot.turn_deg=30"]).unwrap();
        assert_eq!(c.navigation.turn_step_deg, 10.0);
        assert_eq!(c.baselines.oracle.turn_deg, 30.0);
        let c = resolve(&["agent.max_steps=100", "max_steps=300"]).unwrap();
        assert_eq!((c.agent.max_steps, c.eval.max_steps), (100, 300));
    }

    #[test]
    fn gps_compass_localization_needs_the_pose_sensor() {
        let e = resolve(&["baselines.planner.localization=gps_compass"]).unwrap_err();
        assert!(
            e.to_string().contains("baselines.planner.localization"),
            "{e}"
        );
        let c = resolve(&[
            "pose_sensor=gps_compass",
            "baselines.planner.localization=gps_compass",
        ])
        .unwrap();
        assert_eq!(
            c.sim.pose_sensor.mode,
            nlslam_sim::PoseSensorMode::GpsCompass
        );
    }
}
