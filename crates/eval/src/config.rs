//! [`RunConfig`]: one serde struct for everything a run uses, overridable with
//! `--set key=value` (dotted paths, or the short aliases of [`ALIASES`]) and config files, and
//! fingerprinted into `run.json` so that a resumed run cannot mix configurations.

use crate::metrics::MetricsConfig;
use crate::summary::SummaryConfig;
use nlslam_agent::AgentConfig;
use nlslam_baselines::{ObjectNavConfig, OracleConfig, PlannerConfig};
use nlslam_config::{ConfigError, Override};
use nlslam_sim::SimConfig;
use nlslam_world::GridConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Where methods take the instruction's language-inferred graph from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraphSource {
    /// Parsed from the instruction text by the language crate's parser (the real task).
    Parsed,
    /// The episode's gold graph (an oracle parser, for ablations).
    Gold,
}

/// The episode loop and the metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Where the inferred graph comes from: `parsed` (default) or `gold`.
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
    /// The NL-SLAM agent (its `navigation` section also drives the baselines' navigator;
    /// `navigation.turn_step_deg` and `max_steps` are synchronised with `sim.robot.turn_deg` and
    /// `eval.max_steps` at run time).
    pub agent: AgentConfig,
    /// Episode loop and metrics.
    pub eval: EvalConfig,
    /// Baseline methods.
    pub baselines: BaselinesConfig,
}

/// Short names for frequently swept keys: `(alias, dotted path)`.
pub const ALIASES: &[(&str, &str)] = &[
    ("alpha", "agent.alpha"),
    ("uncertainty", "agent.uncertainty"),
    ("similarity_threshold", "agent.similarity_threshold"),
    ("association", "agent.association"),
    ("navigator", "agent.navigator"),
    ("graph", "eval.inferred_graph"),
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
    /// Defaults, then the config file (if any), then the overrides in order.
    pub fn load(file: Option<&Path>, overrides: &[Override]) -> Result<RunConfig, ConfigError> {
        let base = match file {
            Some(p) => nlslam_config::load_file(p, &RunConfig::default())?,
            None => RunConfig::default(),
        };
        let mut c: RunConfig = nlslam_config::apply(&base, overrides, ALIASES)?;
        c.synchronise();
        Ok(c)
    }

    /// Keep dependent keys consistent: the navigator turns by the simulator's step, the agent
    /// gives up with the runner, the grid inflates by the robot radius.
    pub fn synchronise(&mut self) {
        self.agent.navigation.turn_step_deg = self.sim.robot.turn_deg;
        self.agent.max_steps = self.agent.max_steps.min(self.eval.max_steps);
        self.eval.grid.robot_radius_m = self.sim.robot.radius_m;
        self.baselines.oracle.turn_deg = self.sim.robot.turn_deg;
    }

    /// The config's stable fingerprint (16 hex digits), recorded in `run.json`.
    pub fn fingerprint(&self) -> String {
        nlslam_config::fingerprint(self)
    }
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
        let c = RunConfig::load(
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
        assert!(RunConfig::load(None, &[Override::parse("eval.max_step=3").unwrap()]).is_err());
    }
}
