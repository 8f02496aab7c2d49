//! Evaluation for nlslam: the VLN-CE metrics, the parallel seeded episode runner, results files,
//! reports and pictures.
//!
//! Data flow: episodes (`instructions/*.jsonl`) → [`runner::evaluate`] (one seeded simulator
//! and agent per episode, on a rayon pool) → [`record::EpisodeRecord`] lines of
//! `episodes.jsonl` → [`summary`] (means and seeded bootstrap intervals) → `metrics.json`.
//!
//! - [`metrics`]: the VLN-CE metrics as pure functions (formulas in the module docs).
//! - [`config::RunConfig`]: everything a run uses, `--set`-overridable, fingerprinted.
//! - [`method::Method`]: what `--method` runs (builds one `Agent` per episode).
//! - [`env::EnvWorld`] / [`env::WorldSource`]: worlds as the runner needs them.
//! - [`rundir`]: the run directory files, resumable appends, atomic rewrites.
//! - [`runner`]: [`runner::evaluate`], [`runner::merge`].
#![warn(missing_docs)]

pub mod config;
pub mod env;
pub mod error;
pub mod fixture;
pub mod method;
pub mod metrics;
pub mod picture;
mod plot;
pub mod record;
pub mod report;
pub mod rundir;
pub mod runner;
pub mod summary;
pub mod sweep;

pub use config::{ALIASES, EvalConfig, RunConfig};
pub use env::{EnvWorld, RoomWorld, WorldSource};
pub use error::EvalError;
pub use method::{EpisodeContext, METHODS, Method, method_by_name};
pub use metrics::{EpisodeMetrics, MetricsConfig, MetricsError, Trajectory, episode_metrics};
pub use record::{EpisodeRecord, Failure, TimingRecord};
pub use rundir::{RunIdentity, Shard};
pub use runner::{MetricsFile, RunReport, RunRequest, evaluate, merge, run_episode};

/// Re-exported for the CLI's progress bars.
pub use indicatif;
