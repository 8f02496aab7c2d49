//! The one episode loop of nlslam, below every method so that each method's own tests can run
//! episodes exactly as the benchmark does.
//!
//! The modules are private; everything public is re-exported here:
//! - worlds as the loop needs them (`world.rs`): [`EnvWorld`] (collision geometry and landmarks
//!   for the simulator, the known navigable grid, the geodesic distance for the metrics),
//!   [`FileWorld`], [`RoomWorld`], and the [`WorldSource`]s that load them by name
//!   ([`FileWorlds`], [`RoomWorlds`], [`StaticWorlds`]).
//! - methods (`method.rs`): [`Method`], one trait per `--method`, building one agent per episode
//!   from an [`EpisodeContext`]; an agent that cannot be built is the episode's [`SetupError`].
//! - the loop (`episode_loop.rs`): [`roll_out`] (observe → act → step, the only such loop),
//!   [`run_episode`] / [`run_with_agent`] (simulator, agent, loop, metrics), its stepping form
//!   [`EpisodeRunner`], and [`InvalidEpisode`] for episodes that cannot be run as written.
//! - the VLN-CE metrics as pure functions (`metrics.rs`): [`episode_metrics`], and its parts
//!   [`path_length`], [`spl`], [`dtw`], [`ndtw`].
//! - `fixture` (feature `testing`, not part of the API): synthetic `room:WxH` episodes for tests;
//!   the `room:WxH` worlds themselves ([`RoomWorlds`]) are public.
//!
//! The evaluation crate's parallel runner, `nlslam run`, and the agent's and baselines' tests
//! all run episodes through [`run_episode`], [`run_with_agent`] or [`roll_out`].
#![warn(missing_docs)]
// Every type a public item exposes is re-exported at the root (the modules are private).
#![warn(unnameable_types)]

mod episode_loop;
/// Synthetic `room:WxH` episodes for tests (feature `testing`; not part of the API).
#[cfg(any(test, feature = "testing"))]
pub mod fixture;
mod method;
mod metrics;
mod world;

pub use episode_loop::{
    EpisodeOutcome, EpisodeRunner, EpisodeSettings, InvalidEpisode, LoopState, Rollout, ate_rmse_m,
    elapsed_ns, roll_out, run_episode, run_with_agent,
};
pub use method::{
    EpisodeContext, GraphSource, LlmGraphOrigin, Method, Privileged, SetupError, inferred_graph,
    inferred_graph_llm,
};
pub use metrics::{
    EpisodeMetrics, MetricsConfig, MetricsError, Point, Trajectory, dedup_positions, dtw,
    episode_metrics, euclidean, ndtw, path_length, spl,
};
pub use world::{
    EnvWorld, FileWorld, FileWorlds, GeodesicFn, RoomWorld, RoomWorlds, StaticWorlds, WorldError,
    WorldSource, parse_room,
};
