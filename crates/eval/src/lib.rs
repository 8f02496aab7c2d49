//! Evaluation for nlslam: the VLN-CE metrics, the parallel seeded episode runner, results files,
//! reports and pictures.
//!
//! Data flow: episodes (`instructions/*.jsonl`) → [`runner::evaluate`] (one seeded simulator
//! and agent per episode, on a rayon pool) → [`record::EpisodeRecord`] lines of
//! `episodes.jsonl` → [`summary`] (means and seeded bootstrap intervals) → `metrics.json`.
//!
//! - [`config::RunConfig`]: everything a run uses, `--set`-overridable, resolved and checked
//!   once ([`RunConfig::resolve`]), fingerprinted.
//! - [`method`]: the methods `--method` runs, each behind `nlslam-rollout`'s `Method` trait;
//!   the episode loop, the worlds and the VLN-CE metrics live in `nlslam-rollout` (re-exported
//!   here as [`env`], [`metrics`]; its test fixtures as `fixture` under the `testing` feature).
//! - [`rundir`]: the run directory files, resumable appends, atomic rewrites.
//! - [`runner`]: [`runner::evaluate`], [`runner::merge`].
#![warn(missing_docs)]

pub mod config;
pub mod error;
pub mod method;
pub mod picture;
mod plot;
pub mod record;
pub mod report;
pub mod rundir;
pub mod runner;
pub mod summary;
pub mod sweep;
pub mod text;
pub mod tum;

pub use config::{ALIASES, EvalConfig, RunConfig};
pub use error::EvalError;
pub use method::{
    GraphChoice, METHODS, llm_graph_sources, method_by_name, method_with_answers, method_with_text,
};
pub use nlslam_encoder::{LoadedText, TextConfig};
/// `nlslam-rollout`'s synthetic `room:WxH` episodes (feature `testing`; not part of the API).
#[cfg(feature = "testing")]
pub use nlslam_rollout::fixture;
/// Worlds as the episode loop sees them (`nlslam-rollout`'s `world` module).
pub use nlslam_rollout::world as env;
/// The episode loop's world, method and metric vocabulary, re-exported from `nlslam-rollout`.
pub use nlslam_rollout::{
    EnvWorld, EpisodeContext, EpisodeMetrics, Method, MetricsConfig, MetricsError, RoomWorld,
    RoomWorlds, Trajectory, WorldSource, episode_metrics, metrics,
};
pub use record::{EpisodeRecord, Failure, TimingRecord};
pub use rundir::{RunIdentity, Shard};
pub use runner::{
    MetricsFile, Run, RunReport, RunRequest, evaluate, evaluate_together, merge, run_episode,
};

/// Re-exported for the CLI's progress bars.
pub use indicatif;
