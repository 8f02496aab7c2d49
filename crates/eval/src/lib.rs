//! Evaluation for nlslam: the parallel seeded episode runner, results files, reports and
//! pictures; the episode loop, the worlds and the VLN-CE metrics it runs are `nlslam-rollout`'s.
//!
//! Data flow: episodes (`instructions/*.jsonl`) → [`evaluate`] (one seeded simulator and agent
//! per episode, on a rayon pool) → [`EpisodeRecord`] lines of `episodes.jsonl` → means and
//! seeded bootstrap intervals (`summary.rs`) → `metrics.json` ([`MetricsFile`]).
//!
//! The modules are private; everything public is re-exported here:
//! - the run's configuration (`config.rs`): [`RunConfig`], everything a run uses,
//!   `--set`-overridable, resolved and checked once ([`RunConfig::resolve`]), fingerprinted.
//! - the methods `--method` runs (`method.rs`), each behind `nlslam-rollout`'s [`Method`] trait:
//!   [`method_by_name`], [`METHODS`], [`NlSlam`].
//! - the run directory (`rundir.rs`): files, resumable appends, atomic rewrites ([`Shard`],
//!   [`RunIdentity`], [`read_records`], [`write_atomic`]).
//! - the runner (`runner.rs`): [`evaluate`], [`evaluate_together`], [`merge`].
//! - reports (`report.rs`, `summary.rs`), pictures (`picture.rs`), sweeps (`sweep.rs`) and TUM
//!   trajectories (`tum.rs`).
//! - `fixture` (feature `testing`, not part of the API): `nlslam-rollout`'s synthetic
//!   `room:WxH` episodes.
#![warn(missing_docs)]
// Every type a public item exposes is re-exported at the root (the modules are private).
#![warn(unnameable_types)]

mod config;
mod error;
mod method;
mod picture;
mod plot;
mod record;
mod report;
mod rundir;
mod runner;
mod summary;
mod sweep;
mod text;
mod tum;

pub use config::{ALIASES, BaselinesConfig, EvalConfig, RunConfig};
pub use error::EvalError;
pub use method::{
    GraphChoice, METHODS, NlSlam, detector_vocabulary, llm_graph_sources, method_by_name,
    method_with_answers, method_with_text, run_parser,
};
pub use nlslam_encoder::{LoadedText, TextConfig};
/// `nlslam-rollout`'s synthetic `room:WxH` episodes (feature `testing`; not part of the API).
#[cfg(feature = "testing")]
pub use nlslam_rollout::fixture;
/// The episode loop's world, method and metric vocabulary, re-exported from `nlslam-rollout`.
pub use nlslam_rollout::{
    EnvWorld, EpisodeContext, EpisodeMetrics, FileWorlds, Method, MetricsConfig, MetricsError,
    RoomWorld, RoomWorlds, Trajectory, WorldSource, episode_metrics,
};
pub use picture::{EpisodePicture, render_episode, render_episode_png};
pub use record::{EpisodeRecord, Failure, TimingRecord};
pub use report::{metrics_table, world_cluster_table, write_report_with_worlds};
pub use rundir::{
    Line, RepairReport, RunIdentity, Shard, fnv1a_hex, read_identity, read_records, read_timings,
    write_atomic,
};
pub use runner::{
    EpisodeOutput, MetricsFile, Run, RunReport, RunRequest, evaluate, evaluate_together, git,
    merge, read_metrics, run_episode,
};
pub use summary::{LatencySummary, StageProfile, StageRow, SummaryConfig, profile_table};
pub use sweep::{
    CellResult, SweepAxis, SweepCell, SweepError, SweepReport, SweepRequest, run_sweep,
};
pub use tum::write_tum;

/// Re-exported for the CLI's progress bars.
pub use indicatif;
