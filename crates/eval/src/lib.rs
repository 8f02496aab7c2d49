//! Evaluation for nlslam: the VLN-CE metrics, the parallel seeded episode runner, results files,
//! reports and pictures.
//!
//! Data flow: episodes (`instructions/*.jsonl`) → [`runner`] (one seeded simulator and agent
//! per episode, in parallel) → `episodes.jsonl` records → [`summary`] (means and bootstrap
//! intervals) → `metrics.json`, reports.
#![warn(missing_docs)]

pub mod metrics;
pub mod record;
pub mod summary;

pub use metrics::{EpisodeMetrics, MetricsConfig, MetricsError, Trajectory, episode_metrics};
