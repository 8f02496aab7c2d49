//! `nlslam._native`: the Rust half of the Python package (see this crate's README).
//!
//! Everything a Python caller can get wrong (an unknown episode id, an action outside the
//! action space, an unknown or ill-typed config key, an unreadable file) is a Python
//! exception with a one-line message naming the field, never a panic.
//!
//! Lifetimes: [`EpisodeRunner`] borrows its episode and world. A Python object cannot hold a
//! borrow, so episode files and worlds are loaded once per process and kept for its life
//! (`leak_*`, keyed by path and contents), as a long-running evaluation keeps them anyway.
#![warn(missing_docs)]

use nlslam_agent::NlSlamAgent;
use nlslam_config::Override;
use nlslam_episodes::Episode;
use nlslam_eval::NlSlam;
use nlslam_eval::RunConfig;
use nlslam_language::TextEmbeddings;
use nlslam_rollout::{
    EpisodeMetrics, EpisodeOutcome, EpisodeRunner, EpisodeSettings, FileWorld, GraphSource, Method,
    Rollout, run_episode,
};
use nlslam_sim::RangeScan;
use nlslam_sim::{Action, Agent, Detection, Observation, Odometry, Pose2};
use pyo3::exceptions::{PyKeyError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// The VLN-CE action of index `a` (Habitat's order: 0 stop, 1 forward, 2 left, 3 right).
fn action_of(a: i64) -> PyResult<Action> {
    match a {
        0 => Ok(Action::Stop),
        1 => Ok(Action::Forward),
        2 => Ok(Action::TurnLeft),
        3 => Ok(Action::TurnRight),
        _ => Err(PyValueError::new_err(format!(
            "action {a}: expected 0 (stop), 1 (move_forward), 2 (turn_left) or 3 (turn_right)"
        ))),
    }
}

/// The index of `a` in the action space.
fn index_of(a: Action) -> i64 {
    match a {
        Action::Stop => 0,
        Action::Forward => 1,
        Action::TurnLeft => 2,
        Action::TurnRight => 3,
    }
}

/// The run configuration of `overrides` (`KEY=JSON` strings, the Python layer flattens the
/// config dict into them), resolved as `nlslam run --set` does.
fn resolve_config(overrides: Vec<String>) -> PyResult<RunConfig> {
    let ovs = overrides
        .iter()
        .map(|s| Override::parse(s).map_err(|e| PyKeyError::new_err(format!("config: {e}"))))
        .collect::<PyResult<Vec<_>>>()?;
    RunConfig::resolve(None, &ovs).map_err(|e| PyKeyError::new_err(format!("config: {e}")))
}

/// The run's phrase vectors (`text` section), as `nlslam run` loads them; the warning of
/// `text.encoder = auto` without a model goes to stderr, as the CLI's does.
fn load_text(config: &RunConfig) -> PyResult<Arc<TextEmbeddings>> {
    let loaded = config
        .text
        .load()
        .map_err(|e| PyRuntimeError::new_err(format!("text: {e}")))?;
    if let Some(w) = &loaded.warning {
        eprintln!("{w}");
    }
    Ok(loaded.embeddings)
}

type EpisodeCache = Mutex<BTreeMap<(PathBuf, Vec<u8>), &'static [Episode]>>;
type WorldCache = Mutex<BTreeMap<(PathBuf, String), &'static FileWorld>>;

/// The episodes of `path`, loaded once per (path, contents) for the life of the process.
fn leak_episodes(path: &Path) -> PyResult<&'static [Episode]> {
    static CACHE: OnceLock<EpisodeCache> = OnceLock::new();
    let bytes = std::fs::read(path)
        .map_err(|e| PyOSError::new_err(format!("episodes {}: {e}", path.display())))?;
    let key = (path.to_path_buf(), bytes);
    let cache = CACHE.get_or_init(Default::default);
    let mut cache = cache.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(e) = cache.get(&key) {
        return Ok(e);
    }
    let episodes = nlslam_episodes::io::read_jsonl(path)
        .map_err(|e| PyValueError::new_err(format!("episodes {}: {e}", path.display())))?;
    let leaked: &'static [Episode] = Box::leak(episodes.into_boxed_slice());
    cache.insert(key, leaked);
    Ok(leaked)
}

/// The world `name` of `dir` with `config`'s grids, loaded once per (file, grid settings).
fn leak_world(dir: &Path, name: &str, config: &RunConfig) -> PyResult<&'static FileWorld> {
    static CACHE: OnceLock<WorldCache> = OnceLock::new();
    let path = dir.join(name);
    let grid = serde_json::to_string(&config.eval.grid)
        .map_err(|e| PyRuntimeError::new_err(format!("eval.grid: {e}")))?;
    let key = (path.clone(), grid);
    let cache = CACHE.get_or_init(Default::default);
    let mut cache = cache.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(w) = cache.get(&key) {
        return Ok(w);
    }
    let world = FileWorld::load(name, &path, &config.eval.grid)
        .map_err(|e| PyOSError::new_err(format!("world {}: {e}", path.display())))?;
    let leaked: &'static FileWorld = Box::leak(Box::new(world));
    cache.insert(key, leaked);
    Ok(leaked)
}

/// The observation as a Python dict of plain values (the Python layer makes the arrays).
fn obs_dict<'py>(
    py: Python<'py>,
    obs: &Observation,
    instruction: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", obs.step)?;
    let o = obs.odometry;
    d.set_item("odometry", vec![o.dx_m, o.dy_m, o.dtheta_rad])?;
    d.set_item("collided", obs.collided)?;
    let ranges: Vec<f64> = obs.scan.ranges_m.iter().map(|r| r.unwrap_or(0.0)).collect();
    let valid: Vec<bool> = obs.scan.ranges_m.iter().map(Option::is_some).collect();
    d.set_item("scan", ranges)?;
    d.set_item("scan_valid", valid)?;
    let dets = PyList::empty(py);
    for det in &obs.detections {
        let e = PyDict::new(py);
        e.set_item("label", &det.label)?;
        e.set_item("attributes", PyTuple::new(py, &det.attributes)?)?;
        e.set_item("range", det.range_m)?;
        e.set_item("bearing", det.bearing_rad)?;
        dets.append(e)?;
    }
    d.set_item("detections", dets)?;
    if let Some(p) = obs.pose_sensor {
        d.set_item("pose_sensor", p.to_array().to_vec())?;
    }
    d.set_item("instruction", instruction)?;
    Ok(d)
}

fn field<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| PyKeyError::new_err(format!("observation: no `{key}`")))
}

/// `$v` extracted as `$t`, or a `ValueError` naming the observation field `$what`.
macro_rules! extract {
    ($v:expr, $t:ty, $what:expr) => {
        $v.extract::<$t>().map_err(|e| {
            PyValueError::new_err(format!("observation `{}`: {}", $what, PyErr::from(e)))
        })
    };
}

/// The sensor geometry of a scan: `(angle_min_rad, angle_increment_rad, max_range_m)`.
type ScanGeometry = (f64, f64, f64);

/// A `ValueError` naming the observation field `what` unless every value is finite (a NaN or
/// an infinity would poison the estimator silently).
fn finite(what: &str, values: &[f64]) -> PyResult<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(PyValueError::new_err(format!(
            "observation `{what}`: entry {i} is {} (expected a finite number)",
            values[i]
        ))),
        None => Ok(()),
    }
}

/// A Python observation dict back to the agent's [`Observation`]; exact for dicts the
/// environment made (floats round-trip through Python unchanged).
fn observation_of(d: &Bound<'_, PyDict>, scan: ScanGeometry) -> PyResult<Observation> {
    let step: usize = extract!(&field(d, "step")?, usize, "step")?;
    let odo: Vec<f64> = extract!(&field(d, "odometry")?, Vec<f64>, "odometry")?;
    let [dx_m, dy_m, dtheta_rad] = odo[..] else {
        return Err(PyValueError::new_err(format!(
            "observation `odometry`: expected 3 numbers, got {}",
            odo.len()
        )));
    };
    finite("odometry", &odo)?;
    let collided: bool = extract!(&field(d, "collided")?, bool, "collided")?;
    let ranges: Vec<f64> = extract!(&field(d, "scan")?, Vec<f64>, "scan")?;
    finite("scan", &ranges)?;
    let valid: Vec<bool> = extract!(&field(d, "scan_valid")?, Vec<bool>, "scan_valid")?;
    if valid.len() != ranges.len() {
        return Err(PyValueError::new_err(format!(
            "observation `scan_valid`: {} entries for {} scan readings",
            valid.len(),
            ranges.len()
        )));
    }
    let mut detections = Vec::new();
    for (i, item) in field(d, "detections")?.try_iter()?.enumerate() {
        let item = item?;
        let e = item.cast::<PyDict>().map_err(|_| {
            PyValueError::new_err(format!("observation `detections[{i}]`: not a dict"))
        })?;
        let range_m: f64 = extract!(&field(e, "range")?, f64, "range")?;
        let bearing_rad: f64 = extract!(&field(e, "bearing")?, f64, "bearing")?;
        finite(&format!("detections[{i}]"), &[range_m, bearing_rad])?;
        detections.push(Detection {
            label: extract!(&field(e, "label")?, String, "label")?,
            attributes: extract!(&field(e, "attributes")?, Vec<String>, "attributes")?,
            range_m,
            bearing_rad,
        });
    }
    let pose_sensor = match d.get_item("pose_sensor")? {
        Some(v) if !v.is_none() => {
            let p: Vec<f64> = extract!(&v, Vec<f64>, "pose_sensor")?;
            let [x, y, t] = p[..] else {
                return Err(PyValueError::new_err(
                    "observation `pose_sensor`: expected 3 numbers",
                ));
            };
            finite("pose_sensor", &p)?;
            Some(Pose2::from([x, y, t]))
        }
        _ => None,
    };
    let (angle_min_rad, angle_increment_rad, max_range_m) = scan;
    Ok(Observation {
        step,
        odometry: Odometry {
            dx_m,
            dy_m,
            dtheta_rad,
        },
        detections,
        collided,
        scan: RangeScan {
            angle_min_rad,
            angle_increment_rad,
            max_range_m,
            ranges_m: ranges
                .into_iter()
                .zip(valid)
                .map(|(r, ok)| ok.then_some(r))
                .collect(),
        },
        pose_sensor,
    })
}

fn metrics_dict<'py>(py: Python<'py>, m: &EpisodeMetrics) -> PyResult<Bound<'py, PyDict>> {
    // VLN-CE's names (habitat-lab's measures).
    let d = PyDict::new(py);
    d.set_item("distance_to_goal", m.ne_m)?;
    d.set_item("success", f64::from(u8::from(m.success)))?;
    d.set_item("spl", m.spl)?;
    d.set_item("ndtw", m.ndtw)?;
    d.set_item("sdtw", m.sdtw)?;
    d.set_item("path_length", m.tl_m)?;
    d.set_item("oracle_success", f64::from(u8::from(m.oracle_success)))?;
    d.set_item("steps_taken", m.steps)?;
    Ok(d)
}

/// An episode file under one run configuration: what every environment of this module steps.
struct Source {
    config: RunConfig,
    episodes: &'static [Episode],
    worlds: PathBuf,
}

impl Source {
    /// `episodes`: an `instructions/*.jsonl` file; `overrides`: `KEY=VALUE` config settings;
    /// `worlds`: the world folder (default `worlds/` beside the episode file's folder, as
    /// `nlslam run`).
    fn new(episodes: &Path, overrides: Vec<String>, worlds: Option<PathBuf>) -> PyResult<Self> {
        let config = resolve_config(overrides)?;
        let eps = leak_episodes(episodes)?;
        if eps.is_empty() {
            return Err(PyValueError::new_err(format!(
                "episodes {}: no episodes",
                episodes.display()
            )));
        }
        let worlds = worlds.unwrap_or_else(|| {
            episodes
                .parent()
                .map(|p| p.join("..").join("worlds"))
                .unwrap_or_else(|| PathBuf::from("worlds"))
        });
        Ok(Source {
            config,
            episodes: eps,
            worlds,
        })
    }

    /// The index of episode `id` in the file, or a `KeyError` naming it.
    fn index_of(&self, id: &str) -> PyResult<usize> {
        self.episodes
            .iter()
            .position(|e| e.id == id)
            .ok_or_else(|| PyKeyError::new_err(format!("episode `{id}`: not in the file")))
    }

    /// The world of episode `i` (loaded once per process).
    fn world_of(&self, i: usize) -> PyResult<&'static FileWorld> {
        leak_world(&self.worlds, &self.episodes[i].world, &self.config)
    }

    fn settings(&self) -> EpisodeSettings<'_> {
        self.config.episode_settings()
    }

    fn scan_geometry(&self) -> ScanGeometry {
        let (a, inc, _) = self.config.sim.range.ray_layout();
        (a, inc, self.config.sim.range.max_range_m)
    }
}

/// What a finished episode left: its rollout (true poses, the policy's estimates, actions),
/// its VLN-CE metrics, and the last observation.
struct Finished {
    rollout: Rollout,
    metrics: EpisodeMetrics,
    last: Observation,
}

/// One episode of a [`Source`] in progress (or finished), with its run seed.
#[derive(Default)]
struct Slot {
    runner: Option<EpisodeRunner<'static>>,
    finished: Option<Finished>,
    /// Index of the episode in the file.
    current: usize,
    seed: u64,
    /// The deciding policy's pose estimate `[x_m, y_m, theta_rad]` (world frame) for the next
    /// action, recorded with it by the next `step` (then cleared).
    estimate: Option<Pose2>,
    /// Episodes started so far: a policy built for one episode knows when a new one began.
    epoch: u64,
}

impl Slot {
    /// Starts episode `self.current` of `src` in `world` with `self.seed`. Runs without the GIL
    /// (the goal's geodesic field is computed here).
    fn start(&mut self, src: &Source, world: &'static FileWorld) -> Result<(), String> {
        self.runner = None;
        self.finished = None;
        self.estimate = None;
        self.epoch += 1;
        let ep: &'static Episode = &src.episodes[self.current];
        let runner = EpisodeRunner::start(ep, world, src.settings(), self.seed)
            .map_err(|e| e.to_string())?;
        self.runner = Some(runner);
        Ok(())
    }

    /// Executes `a`; `Ok(true)` when that ended the episode (its rollout and metrics are then
    /// in `finished`). Runs without the GIL.
    fn step(&mut self, a: Action) -> Result<bool, String> {
        let runner = self
            .runner
            .as_mut()
            .ok_or_else(|| "step: the episode is over; call reset()".to_string())?;
        runner.step(a, 0, self.estimate.take());
        if !runner.state().is_done() {
            return Ok(false);
        }
        let runner = self.runner.take().expect("checked above");
        let last = runner.observation().clone();
        let (rollout, metrics, _) = runner.finish().map_err(|e| e.to_string())?;
        self.finished = Some(Finished {
            rollout,
            metrics,
            last,
        });
        Ok(true)
    }

    /// The observation the next action answers (the last one once the episode is over).
    fn observation(&self) -> PyResult<&Observation> {
        match (&self.runner, &self.finished) {
            (Some(r), _) => Ok(r.observation()),
            (None, Some(f)) => Ok(&f.last),
            (None, None) => Err(PyRuntimeError::new_err("no episode: call reset() first")),
        }
    }

    fn episode(&self, src: &Source) -> &'static Episode {
        &src.episodes[self.current]
    }

    fn obs<'py>(
        &self,
        py: Python<'py>,
        src: &Source,
        privileged: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = obs_dict(py, self.observation()?, &self.episode(src).instruction)?;
        if privileged {
            // The ground truth, for an explicitly privileged environment only: the true pose
            // `T_world_robot` after the last action (the final one once the episode is over).
            let pose = match (&self.runner, &self.finished) {
                (Some(r), _) => r.truth().pose,
                (None, Some(f)) => *f.rollout.poses.last().expect("the start pose"),
                (None, None) => unreachable!("observation() checked"),
            };
            d.set_item("true_pose", pose.to_array().to_vec())?;
        }
        Ok(d)
    }

    fn record_estimate(&mut self, pose: Option<[f64; 3]>) -> PyResult<()> {
        if let Some(p) = pose
            && !p.iter().all(|v| v.is_finite())
        {
            return Err(PyValueError::new_err(format!(
                "estimate: {p:?} is not finite (x_m, y_m, theta_rad)"
            )));
        }
        if self.runner.is_none() {
            return Err(PyRuntimeError::new_err(
                "record_estimate: no episode in progress; call reset()",
            ));
        }
        self.estimate = pose.map(Pose2::from);
        Ok(())
    }
}

fn finished_of(slot: &Slot) -> PyResult<&Finished> {
    slot.finished
        .as_ref()
        .ok_or_else(|| PyRuntimeError::new_err("the episode is not over yet"))
}

/// The policy's estimates of a rollout, one per action: `None` where it had none.
fn estimates_of(f: &Finished) -> Vec<Option<[f64; 3]>> {
    f.rollout
        .estimated
        .iter()
        .map(|e| e.map(Pose2::to_array))
        .collect()
}

/// The true poses of a rollout as Python receives them, `[x_m, y_m, theta_rad]` each.
fn poses_of(poses: &[Pose2]) -> Vec<[f64; 3]> {
    poses.iter().map(|p| p.to_array()).collect()
}

/// Writes `<id>.true.tum` and `<id>.est.tum` of `f` into `dir`, as `nlslam run --tum DIR`.
fn write_tum_of(dir: &Path, id: &str, rollout: &Rollout) -> PyResult<(String, String)> {
    let (t, e) = nlslam_eval::write_tum(dir, id, rollout)
        .map_err(|e| PyOSError::new_err(format!("tum {}: {e}", dir.display())))?;
    Ok((t.display().to_string(), e.display().to_string()))
}

/// A local thread pool of `num_threads` threads (`None`: rayon's default count), never the
/// global one: a caller's setting does not leak into the rest of the process.
fn thread_pool(num_threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    if num_threads == Some(0) {
        return Err(PyValueError::new_err("num_threads: must be at least 1"));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(num_threads.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("num_threads: {e}")))
}

/// The first error of a parallel section, as a `ValueError`.
fn first_error(results: Vec<Result<(), String>>) -> PyResult<()> {
    match results.into_iter().find_map(Result::err) {
        Some(e) => Err(PyValueError::new_err(e)),
        None => Ok(()),
    }
}

/// One episode file under one run configuration, stepped from Python. The gymnasium
/// `nlslam.Env` wraps it.
#[pyclass(unsendable)]
struct NativeEnv {
    src: Source,
    slot: Slot,
    privileged: bool,
}

#[pymethods]
impl NativeEnv {
    /// `episodes`: an `instructions/*.jsonl` file; `overrides`: `KEY=VALUE` config settings;
    /// `worlds`: the world folder (default `worlds/` beside the episode file's folder, as
    /// `nlslam run`); `privileged`: observations carry the true pose (`true_pose`), for
    /// oracle policies only.
    #[new]
    #[pyo3(signature = (episodes, overrides, worlds=None, privileged=false))]
    fn new(
        episodes: PathBuf,
        overrides: Vec<String>,
        worlds: Option<PathBuf>,
        privileged: bool,
    ) -> PyResult<Self> {
        Ok(NativeEnv {
            src: Source::new(&episodes, overrides, worlds)?,
            slot: Slot::default(),
            privileged,
        })
    }

    /// Episode ids of the file, in order.
    fn episode_ids(&self) -> Vec<String> {
        self.src.episodes.iter().map(|e| e.id.clone()).collect()
    }

    /// Rays per scan (0 with the range sensor off).
    fn scan_rays(&self) -> usize {
        self.src.config.sim.range.ray_layout().2
    }

    /// `(angle_min_rad, angle_increment_rad, max_range_m)` of the scans.
    fn scan_geometry(&self) -> ScanGeometry {
        self.src.scan_geometry()
    }

    /// The step limit (actions, the final stop included).
    fn max_steps(&self) -> usize {
        self.src.config.eval.max_steps
    }

    /// Whether the robot carries a pose sensor (observations then have `pose_sensor`).
    fn has_pose_sensor(&self) -> bool {
        self.src.config.sim.pose_sensor.mode != nlslam_sim::PoseSensorMode::None
    }

    /// Whether observations carry the ground truth (`true_pose`): only when asked for.
    fn privileged(&self) -> bool {
        self.privileged
    }

    /// The full resolved configuration, as JSON.
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.src.config).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// Start episode `episode` (an id; default the current one, the file's first at first)
    /// with run seed `seed` (default the previous one, 0 at first): the first observation and
    /// the episode id.
    #[pyo3(signature = (seed=None, episode=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        episode: Option<String>,
    ) -> PyResult<(Bound<'py, PyDict>, String)> {
        if let Some(id) = episode {
            self.slot.current = self.src.index_of(&id)?;
        }
        if let Some(s) = seed {
            self.slot.seed = s;
        }
        let world = self.src.world_of(self.slot.current)?;
        self.slot
            .start(&self.src, world)
            .map_err(PyValueError::new_err)?;
        let obs = self.slot.obs(py, &self.src, self.privileged)?;
        Ok((obs, self.slot.episode(&self.src).id.clone()))
    }

    /// Execute action `action`: `(observation, done, called_stop)`. After the last step the
    /// episode's metrics are in [`NativeEnv::metrics`].
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: i64,
    ) -> PyResult<(Bound<'py, PyDict>, bool, bool)> {
        let a = action_of(action)?;
        if self.slot.runner.is_none() {
            return Err(PyRuntimeError::new_err(
                "step: the episode is over; call reset()",
            ));
        }
        let done = self.slot.step(a).map_err(PyValueError::new_err)?;
        let stop = a == Action::Stop;
        Ok((self.slot.obs(py, &self.src, self.privileged)?, done, stop))
    }

    /// Records the deciding policy's pose estimate `[x_m, y_m, theta_rad]` (world frame) for
    /// the next action (`None`: no estimate); `step` stores it with the action, as the episode
    /// loop stores an agent's `estimated_pose`. What `estimated_poses` and `write_tum` read.
    fn record_estimate(&mut self, pose: Option<[f64; 3]>) -> PyResult<()> {
        self.slot.record_estimate(pose)
    }

    /// The finished episode's VLN-CE metrics (`distance_to_goal`, `success`, `spl`, `ndtw`,
    /// `sdtw`, `path_length`, `oracle_success`, `steps_taken`), `None` before its end.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.slot
            .finished
            .as_ref()
            .map(|f| metrics_dict(py, &f.metrics))
            .transpose()
    }

    /// The true poses `[x_m, y_m, theta_rad]` of the finished episode (the start, then one per
    /// motion), `None` before its end: for evaluation, never part of an observation.
    fn true_poses(&self) -> Option<Vec<[f64; 3]>> {
        self.slot
            .finished
            .as_ref()
            .map(|f| poses_of(&f.rollout.poses))
    }

    /// The policy's recorded estimates of the finished episode, one per action (entry `k`
    /// estimates true pose `k`), `None` entries where it recorded none; `None` before its end.
    fn estimated_poses(&self) -> Option<Vec<Option<[f64; 3]>>> {
        self.slot.finished.as_ref().map(estimates_of)
    }

    /// Writes the finished episode's `<id>.true.tum` and `<id>.est.tum` into `dir` (the steps
    /// with an estimate), byte for byte as `nlslam run --tum DIR`; returns their paths.
    fn write_tum(&self, dir: PathBuf) -> PyResult<(String, String)> {
        let f = finished_of(&self.slot)?;
        write_tum_of(&dir, &self.slot.episode(&self.src).id, &f.rollout)
    }

    /// Id of the current episode.
    fn episode_id(&self) -> String {
        self.slot.episode(&self.src).id.clone()
    }
}

/// `num_envs` episodes of one file stepped together, in parallel on a local rayon pool with
/// the GIL released. The gymnasium `nlslam.VecEnv` wraps it (autoreset `NextStep`).
///
/// Sub-environment `i` runs the schedule's entries `i, i + n, i + 2n, …` (modulo its length,
/// `n = num_envs`): which episode it runs never depends on timing. Each episode draws only from
/// its own streams, keyed by (run seed, episode id, purpose), so the thread count changes
/// nothing in any trajectory.
#[pyclass(unsendable)]
struct NativeVecEnv {
    src: Source,
    slots: Vec<Slot>,
    /// Episode indices (into the file) in schedule order.
    schedule: Vec<usize>,
    /// Per sub-environment, its position in `schedule`.
    cursor: Vec<usize>,
    pool: rayon::ThreadPool,
    privileged: bool,
}

impl NativeVecEnv {
    /// Starts the slots flagged in `which` at their cursor's episode, in parallel.
    fn start_slots(&mut self, py: Python<'_>, which: &[bool]) -> PyResult<()> {
        let n = self.schedule.len();
        let mut worlds = Vec::with_capacity(self.slots.len());
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if which[i] {
                slot.current = self.schedule[self.cursor[i] % n];
                worlds.push(Some(self.src.world_of(slot.current)?));
            } else {
                worlds.push(None);
            }
        }
        let (src, slots, pool) = (&self.src, &mut self.slots, &self.pool);
        let results: Vec<Result<(), String>> = py.detach(|| {
            pool.install(|| {
                slots
                    .par_iter_mut()
                    .zip(worlds.par_iter())
                    .map(|(s, w)| w.map_or(Ok(()), |w| s.start(src, w)))
                    .collect()
            })
        });
        first_error(results)
    }

    fn slot(&self, i: usize) -> PyResult<&Slot> {
        self.slots.get(i).ok_or_else(|| {
            PyValueError::new_err(format!(
                "env index {i}: expected 0..{} (num_envs)",
                self.slots.len()
            ))
        })
    }
}

#[pymethods]
impl NativeVecEnv {
    /// `num_envs` sub-environments over `schedule` (episode ids; default the file's, in order)
    /// of `episodes`, stepped on `num_threads` threads (default rayon's count).
    #[new]
    #[pyo3(signature = (episodes, overrides, num_envs, schedule=None, worlds=None, num_threads=None, privileged=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        episodes: PathBuf,
        overrides: Vec<String>,
        num_envs: usize,
        schedule: Option<Vec<String>>,
        worlds: Option<PathBuf>,
        num_threads: Option<usize>,
        privileged: bool,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs: must be at least 1"));
        }
        let src = Source::new(&episodes, overrides, worlds)?;
        let schedule = match schedule {
            None => (0..src.episodes.len()).collect(),
            Some(ids) if ids.is_empty() => {
                return Err(PyValueError::new_err("episode_ids: empty"));
            }
            Some(ids) => ids
                .iter()
                .map(|id| src.index_of(id))
                .collect::<PyResult<Vec<_>>>()?,
        };
        Ok(NativeVecEnv {
            src,
            slots: (0..num_envs).map(|_| Slot::default()).collect(),
            schedule,
            cursor: (0..num_envs).collect(),
            pool: thread_pool(num_threads)?,
            privileged,
        })
    }

    /// Threads of the pool.
    fn num_threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Restarts the schedule (sub-environment `i` at entry `i`) with run seeds `seeds` (one per
    /// sub-environment; default the previous ones, 0 at first), first replacing it by
    /// `schedule` (episode ids) when given: the observations and the episode ids.
    #[pyo3(signature = (seeds=None, schedule=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<u64>>,
        schedule: Option<Vec<String>>,
    ) -> PyResult<(Vec<Bound<'py, PyDict>>, Vec<String>)> {
        if let Some(ids) = schedule {
            if ids.is_empty() {
                return Err(PyValueError::new_err("options episode_ids: empty"));
            }
            self.schedule = ids
                .iter()
                .map(|id| self.src.index_of(id))
                .collect::<PyResult<Vec<_>>>()?;
        }
        if let Some(s) = &seeds
            && s.len() != self.slots.len()
        {
            return Err(PyValueError::new_err(format!(
                "seed: {} seeds for {} sub-environments",
                s.len(),
                self.slots.len()
            )));
        }
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if let Some(s) = &seeds {
                slot.seed = s[i];
            }
            self.cursor[i] = i;
        }
        self.start_slots(py, &vec![true; self.slots.len()])?;
        let obs = (0..self.slots.len())
            .map(|i| self.slots[i].obs(py, &self.src, self.privileged))
            .collect::<PyResult<Vec<_>>>()?;
        Ok((obs, self.episode_ids()))
    }

    /// One step of every sub-environment, in parallel: `(observations, kinds)`, kind 0 = the
    /// action was executed, 1 = it ended the episode by `stop`, 2 = it reached the step limit,
    /// 3 = the sub-environment had finished at the previous step and was reset to its next
    /// episode instead (the action ignored: gymnasium's `NextStep` autoreset).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: Vec<i64>,
    ) -> PyResult<(Vec<Bound<'py, PyDict>>, Vec<u8>)> {
        if actions.len() != self.slots.len() {
            return Err(PyValueError::new_err(format!(
                "actions: {} actions for {} sub-environments",
                actions.len(),
                self.slots.len()
            )));
        }
        let acts = actions
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                action_of(a)
                    .map_err(|e| PyValueError::new_err(format!("actions[{i}]: {}", e.value(py))))
            })
            .collect::<PyResult<Vec<_>>>()?;
        if self
            .slots
            .iter()
            .any(|s| s.runner.is_none() && s.finished.is_none())
        {
            return Err(PyRuntimeError::new_err("step: call reset() first"));
        }
        let resetting: Vec<bool> = self.slots.iter().map(|s| s.runner.is_none()).collect();
        if resetting.iter().any(|&r| r) {
            for (i, &r) in resetting.iter().enumerate() {
                if r {
                    self.cursor[i] += self.slots.len();
                }
            }
            self.start_slots(py, &resetting)?;
        }
        let (slots, pool) = (&mut self.slots, &self.pool);
        let results: Vec<Result<u8, String>> = py.detach(|| {
            pool.install(|| {
                slots
                    .par_iter_mut()
                    .zip(acts.par_iter().zip(resetting.par_iter()))
                    .map(|(s, (&a, &reset))| {
                        if reset {
                            return Ok(3);
                        }
                        Ok(match s.step(a)? {
                            false => 0,
                            true if a == Action::Stop => 1,
                            true => 2,
                        })
                    })
                    .collect()
            })
        });
        let kinds = results
            .into_iter()
            .collect::<Result<Vec<u8>, String>>()
            .map_err(PyValueError::new_err)?;
        let obs = (0..self.slots.len())
            .map(|i| self.slots[i].obs(py, &self.src, self.privileged))
            .collect::<PyResult<Vec<_>>>()?;
        Ok((obs, kinds))
    }

    /// Records the deciding policies' pose estimates for the next actions (one per
    /// sub-environment, `None` for none), as `NativeEnv.record_estimate`.
    fn record_estimates(&mut self, poses: Vec<Option<[f64; 3]>>) -> PyResult<()> {
        if poses.len() != self.slots.len() {
            return Err(PyValueError::new_err(format!(
                "estimates: {} for {} sub-environments",
                poses.len(),
                self.slots.len()
            )));
        }
        for (slot, p) in self.slots.iter_mut().zip(poses) {
            if slot.runner.is_some() {
                slot.record_estimate(p)?;
            }
        }
        Ok(())
    }

    /// The current episode id of every sub-environment.
    fn episode_ids(&self) -> Vec<String> {
        self.slots
            .iter()
            .map(|s| s.episode(&self.src).id.clone())
            .collect()
    }

    /// Run seed of every sub-environment.
    fn seeds(&self) -> Vec<u64> {
        self.slots.iter().map(|s| s.seed).collect()
    }

    /// Sub-environment `i`'s finished episode: its VLN-CE metrics (see `NativeEnv.metrics`).
    fn metrics<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        metrics_dict(py, &finished_of(self.slot(i)?)?.metrics)
    }

    /// Sub-environment `i`'s finished episode: its true poses (see `NativeEnv.true_poses`).
    fn true_poses(&self, i: usize) -> PyResult<Vec<[f64; 3]>> {
        Ok(poses_of(&finished_of(self.slot(i)?)?.rollout.poses))
    }

    /// Sub-environment `i`'s finished episode: the recorded estimates, one per action.
    fn estimated_poses(&self, i: usize) -> PyResult<Vec<Option<[f64; 3]>>> {
        Ok(estimates_of(finished_of(self.slot(i)?)?))
    }

    /// Writes sub-environment `i`'s finished episode's TUM files into `dir` (as
    /// `NativeEnv.write_tum`).
    fn write_tum(&self, i: usize, dir: PathBuf) -> PyResult<(String, String)> {
        let slot = self.slot(i)?;
        write_tum_of(
            &dir,
            &slot.episode(&self.src).id,
            &finished_of(slot)?.rollout,
        )
    }

    /// Rays per scan.
    fn scan_rays(&self) -> usize {
        self.src.config.sim.range.ray_layout().2
    }

    /// See `NativeEnv.scan_geometry`.
    fn scan_geometry(&self) -> ScanGeometry {
        self.src.scan_geometry()
    }

    /// See `NativeEnv.has_pose_sensor`.
    fn has_pose_sensor(&self) -> bool {
        self.src.config.sim.pose_sensor.mode != nlslam_sim::PoseSensorMode::None
    }
}

/// The config keys that make the NL-SLAM method read the ground truth, as `KEY = VALUE`.
fn privileged_keys(config: &RunConfig) -> Vec<&'static str> {
    let mut keys = Vec::new();
    if config.agent.navigator == nlslam_agent::NavigatorKind::Oracle {
        keys.push("agent.navigator = oracle");
    }
    if config.navigation.map == nlslam_agent::MapSetting::Known {
        keys.push("navigation.map = known");
    }
    if config.eval.inferred_graph == GraphSource::Gold {
        keys.push("eval.inferred_graph = gold");
    }
    keys
}

/// Refuses a privileged configuration unless `privileged` was asked for.
fn check_privileges(method: &NlSlam, config: &RunConfig, privileged: bool) -> PyResult<()> {
    if method.privileges() && !privileged {
        return Err(PyValueError::new_err(format!(
            "config: {} reads the ground truth; pass privileged=True to ask for an oracle",
            privileged_keys(config).join(", ")
        )));
    }
    Ok(())
}

/// The NL-SLAM method of the run configuration of `overrides` (`KEY=VALUE`, as `nlslam run`)
/// and the range-scan geometry its observations are read with; a configuration that reads the
/// ground truth is refused unless `privileged`. Shared by [`NativeAgent`] and
/// [`NativeVecAgent`].
fn nlslam_policy(overrides: Vec<String>, privileged: bool) -> PyResult<(NlSlam, ScanGeometry)> {
    let config = resolve_config(overrides)?;
    let text = load_text(&config)?;
    let method = NlSlam::new(&config, text);
    check_privileges(&method, &config, privileged)?;
    let (a, inc, _) = config.sim.range.ray_layout();
    Ok((method, (a, inc, config.sim.range.max_range_m)))
}

/// The NL-SLAM agent (our estimator, policy and navigator) as a policy over the environment's
/// observation dicts.
#[pyclass(unsendable)]
struct NativeAgent {
    method: NlSlam,
    /// Whether the method reads the ground truth (an oracle configuration, asked for).
    privileged: bool,
    agent: Option<NlSlamAgent>,
    env: Option<Py<NativeEnv>>,
    scan: ScanGeometry,
}

#[pymethods]
impl NativeAgent {
    /// The agent with the run configuration of `overrides` (`KEY=VALUE`, as `nlslam run`). A
    /// configuration that reads the ground truth (oracle navigator, known map, gold graph) is
    /// refused unless `privileged`.
    #[new]
    #[pyo3(signature = (overrides, privileged=false))]
    fn new(overrides: Vec<String>, privileged: bool) -> PyResult<Self> {
        let (method, scan) = nlslam_policy(overrides, privileged)?;
        Ok(NativeAgent {
            privileged: method.privileges(),
            method,
            agent: None,
            env: None,
            scan,
        })
    }

    /// Whether this agent reads the ground truth.
    fn privileged(&self) -> bool {
        self.privileged
    }

    /// A fresh agent for `env`'s current episode (after `env.reset`), built as `nlslam run`
    /// builds it: from what a robot has (instruction, start pose, the map frame), and the
    /// ground truth only for a privileged agent in a privileged environment.
    fn reset(&mut self, env: Bound<'_, NativeEnv>) -> PyResult<()> {
        let e = env.borrow();
        if self.privileged && !e.privileged {
            return Err(PyValueError::new_err(
                "privileged: this agent reads the ground truth; make the env with privileged=True",
            ));
        }
        let runner = e
            .slot
            .runner
            .as_ref()
            .ok_or_else(|| PyRuntimeError::new_err("reset: call env.reset() first"))?;
        let ctx = runner.context(self.privileged);
        let agent = self
            .method
            .build(&ctx)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        drop(e);
        self.agent = Some(agent);
        self.env = Some(env.unbind());
        Ok(())
    }

    /// The action (0 stop, 1 forward, 2 left, 3 right) for observation `obs`; the agent's pose
    /// estimate after deciding is recorded with the action in the env it was reset with (as
    /// the episode loop records it).
    fn act(&mut self, py: Python<'_>, obs: &Bound<'_, PyDict>) -> PyResult<i64> {
        let o = observation_of(obs, self.scan)?;
        let (agent, env) = match (self.agent.as_mut(), self.env.as_ref()) {
            (Some(a), Some(e)) => (a, e.bind(py)),
            _ => return Err(PyRuntimeError::new_err("act: call reset(env) first")),
        };
        if self.privileged {
            let e = env.borrow();
            let runner =
                e.slot.runner.as_ref().ok_or_else(|| {
                    PyRuntimeError::new_err("act: the episode is over; call reset()")
                })?;
            agent.observe_truth(runner.truth());
        }
        let action = agent.act(&o);
        let mut e = env.borrow_mut();
        if e.slot.runner.is_some() {
            e.slot
                .record_estimate(agent.estimated_pose().map(Pose2::to_array))?;
        }
        Ok(index_of(action))
    }

    /// The agent's SLAM estimate of its current pose `[x_m, y_m, theta_rad]`.
    fn estimated_pose(&self) -> Option<[f64; 3]> {
        self.agent
            .as_ref()
            .and_then(|a| a.estimated_pose())
            .map(Pose2::to_array)
    }
}

/// The NL-SLAM agent of every sub-environment of a [`NativeVecEnv`]: the agents act in parallel
/// on the environment's pool with the GIL released; each is built, as `nlslam run` builds it,
/// when its sub-environment starts an episode.
#[pyclass(unsendable)]
struct NativeVecAgent {
    method: NlSlam,
    privileged: bool,
    scan: ScanGeometry,
    /// Per sub-environment: the episode (`Slot::epoch`) its agent was built for, and the agent.
    agents: Vec<Option<(u64, NlSlamAgent)>>,
}

#[pymethods]
impl NativeVecAgent {
    /// As `NativeAgent.new`.
    #[new]
    #[pyo3(signature = (overrides, privileged=false))]
    fn new(overrides: Vec<String>, privileged: bool) -> PyResult<Self> {
        let (method, scan) = nlslam_policy(overrides, privileged)?;
        Ok(NativeVecAgent {
            privileged: method.privileges(),
            method,
            scan,
            agents: Vec::new(),
        })
    }

    /// The actions for `obs` (one observation dict per sub-environment of `envs`); a finished
    /// sub-environment (reset at the next step, its action ignored) gets 0. Each agent's pose
    /// estimate is recorded with its action in `envs`.
    fn act(
        &mut self,
        py: Python<'_>,
        envs: Bound<'_, NativeVecEnv>,
        obs: Vec<Bound<'_, PyDict>>,
    ) -> PyResult<Vec<i64>> {
        let mut v = envs.borrow_mut();
        if self.privileged && !v.privileged {
            return Err(PyValueError::new_err(
                "privileged: this agent reads the ground truth; make the VecEnv with privileged=True",
            ));
        }
        let n = v.slots.len();
        if obs.len() != n {
            return Err(PyValueError::new_err(format!(
                "obs: {} observations for {n} sub-environments",
                obs.len()
            )));
        }
        let mut observations = Vec::with_capacity(n);
        for (i, d) in obs.iter().enumerate() {
            let mut o = observation_of(d, self.scan)
                .map_err(|e| PyValueError::new_err(format!("obs[{i}]: {}", e.value(py))))?;
            // The step counter is the environment's (the batched observation has none).
            if let Some(r) = &v.slots[i].runner {
                o.step = r.observation().step;
            }
            observations.push(o);
        }
        self.agents.resize_with(n, || None);
        let mut truths: Vec<Option<nlslam_sim::Truth>> = vec![None; n];
        for (i, slot) in v.slots.iter().enumerate() {
            let Some(runner) = &slot.runner else { continue };
            if self.agents[i].as_ref().map(|(e, _)| *e) != Some(slot.epoch) {
                let ctx = runner.context(self.privileged);
                let agent = self
                    .method
                    .build(&ctx)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
                self.agents[i] = Some((slot.epoch, agent));
            }
            if self.privileged {
                truths[i] = Some(runner.truth().clone());
            }
        }
        let active: Vec<bool> = v.slots.iter().map(|s| s.runner.is_some()).collect();
        let (agents, pool) = (&mut self.agents, &v.pool);
        let decided: Vec<(i64, Option<[f64; 3]>)> = py.detach(|| {
            pool.install(|| {
                agents
                    .par_iter_mut()
                    .zip(observations.par_iter())
                    .zip(truths.par_iter().zip(active.par_iter()))
                    .map(|((a, o), (t, &on))| match a {
                        Some((_, agent)) if on => {
                            if let Some(t) = t {
                                agent.observe_truth(t);
                            }
                            let action = agent.act(o);
                            (
                                index_of(action),
                                agent.estimated_pose().map(Pose2::to_array),
                            )
                        }
                        _ => (0, None),
                    })
                    .collect()
            })
        });
        let mut actions = Vec::with_capacity(n);
        for (slot, (a, est)) in v.slots.iter_mut().zip(decided) {
            if slot.runner.is_some() {
                slot.record_estimate(est)?;
            }
            actions.push(a);
        }
        Ok(actions)
    }
}

/// One NL-SLAM episode of a batch rollout, as Python receives it.
type RolloutRow = (
    String,
    Vec<i64>,
    Vec<[f64; 3]>,
    Vec<Option<[f64; 3]>>,
    bool,
    Option<String>,
);

/// Runs the NL-SLAM agent over episodes `ids` of `episodes` (default all, in file order) with
/// run seed `seed`, in parallel on `num_threads` threads (default rayon's count) with the GIL
/// released, each episode exactly as `nlslam run` / `nlslam eval` runs it. Per episode:
/// `(id, actions, true poses, estimated poses, called_stop, setup error)` and its metrics.
/// `tum`: also write each episode's TUM files there (as `nlslam run --tum`).
#[pyfunction]
#[pyo3(signature = (episodes, overrides, ids=None, seed=0, worlds=None, num_threads=None, tum=None, privileged=false))]
#[allow(clippy::too_many_arguments)]
fn rollout_nlslam<'py>(
    py: Python<'py>,
    episodes: PathBuf,
    overrides: Vec<String>,
    ids: Option<Vec<String>>,
    seed: u64,
    worlds: Option<PathBuf>,
    num_threads: Option<usize>,
    tum: Option<PathBuf>,
    privileged: bool,
) -> PyResult<Vec<(RolloutRow, Bound<'py, PyDict>)>> {
    let src = Source::new(&episodes, overrides, worlds)?;
    let text = load_text(&src.config)?;
    let method = NlSlam::new(&src.config, text.clone());
    check_privileges(&method, &src.config, privileged)?;
    let which: Vec<usize> = match ids {
        None => (0..src.episodes.len()).collect(),
        Some(ids) => ids
            .iter()
            .map(|id| src.index_of(id))
            .collect::<PyResult<_>>()?,
    };
    let worlds = which
        .iter()
        .map(|&i| src.world_of(i))
        .collect::<PyResult<Vec<_>>>()?;
    let pool = thread_pool(num_threads)?;
    let (src_ref, method_ref) = (&src, &method);
    let outcomes: Vec<Result<EpisodeOutcome, String>> = py.detach(|| {
        pool.install(|| {
            which
                .par_iter()
                .zip(worlds.par_iter())
                .map(|(&i, &w)| {
                    let ep = &src_ref.episodes[i];
                    run_episode(ep, w, method_ref, src_ref.settings(), seed)
                        .map_err(|e| e.to_string())
                })
                .collect()
        })
    });
    if let Some(line) = text.flush_encoder() {
        eprintln!("text encoder: {line}");
    }
    let mut out = Vec::with_capacity(outcomes.len());
    for (&i, o) in which.iter().zip(outcomes) {
        let o = o.map_err(PyValueError::new_err)?;
        let id = src.episodes[i].id.clone();
        if let Some(dir) = &tum {
            write_tum_of(dir, &id, &o.rollout)?;
        }
        let r = &o.rollout;
        out.push((
            (
                id,
                r.actions.iter().map(|&a| index_of(a)).collect(),
                poses_of(&r.poses),
                r.estimated.iter().map(|e| e.map(Pose2::to_array)).collect(),
                r.called_stop,
                o.setup_failure.as_ref().map(|e| e.to_string()),
            ),
            metrics_dict(py, &o.metrics)?,
        ));
    }
    Ok(out)
}

/// The language-inferred graph of `text` (the rule parser), as JSON with `warnings`.
#[pyfunction]
fn parse(text: &str) -> PyResult<String> {
    let out = nlslam_language::parse(text).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut v =
        serde_json::to_value(&out.graph).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    if let Some(o) = v.as_object_mut() {
        o.insert("warnings".into(), out.warnings.into());
    }
    Ok(v.to_string())
}

/// Solve a pose-graph / landmark-SLAM file as `nlslam solve FILE --method M` does (first
/// pose anchored with the default prior sigmas): `(pose ids, poses [x, y, θ], landmark ids,
/// landmarks [x, y], initial error, final error, iterations)`.
#[pyfunction]
#[pyo3(signature = (path, method="lm", format=None))]
#[allow(clippy::type_complexity)]
fn solve(
    path: PathBuf,
    method: &str,
    format: Option<&str>,
) -> PyResult<(
    Vec<u64>,
    Vec<[f64; 3]>,
    Vec<u64>,
    Vec<[f64; 2]>,
    f64,
    f64,
    usize,
)> {
    use nlslam_solver::io::{self, Format};
    use nlslam_solver::{
        GaussNewton, GaussNewtonParams, LevenbergMarquardt, LevenbergMarquardtParams, Variable,
    };
    let fmt = match format {
        None => None,
        Some(f) => Some(
            serde_json::from_value::<Format>(serde_json::Value::String(f.to_string())).map_err(
                |_| {
                    PyValueError::new_err(format!(
                        "format `{f}`: expected g2o, toro, gtsam or isam"
                    ))
                },
            )?,
        ),
    };
    let mut ds =
        io::read(&path, fmt).map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?;
    ds.anchor_first_pose([1e-3, 1e-3, 1e-4])
        .map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
    nlslam_solver::set_sequential();
    let r = match method {
        "lm" => LevenbergMarquardt::new(LevenbergMarquardtParams::default())
            .optimize(&ds.graph, &ds.initial),
        "gn" => GaussNewton::new(GaussNewtonParams::default()).optimize(&ds.graph, &ds.initial),
        m => {
            return Err(PyValueError::new_err(format!(
                "method `{m}`: expected lm or gn"
            )));
        }
    }
    .map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", path.display())))?;
    let (mut pid, mut poses, mut lid, mut lms) = (vec![], vec![], vec![], vec![]);
    for (k, v) in r.values.iter() {
        match v {
            Variable::Pose2(p) => {
                pid.push(k.index());
                poses.push([p.x, p.y, p.theta]);
            }
            Variable::Point2 { x, y } => {
                lid.push(k.index());
                lms.push([*x, *y]);
            }
        }
    }
    Ok((
        pid,
        poses,
        lid,
        lms,
        r.initial_error,
        r.final_error,
        r.iterations,
    ))
}

/// The module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnv>()?;
    m.add_class::<NativeAgent>()?;
    m.add_class::<NativeVecEnv>()?;
    m.add_class::<NativeVecAgent>()?;
    m.add_function(wrap_pyfunction!(rollout_nlslam, m)?)?;
    // faer sequential process-wide, as `nlslam run` and `nlslam eval` set it.
    nlslam_solver::set_sequential();
    m.add_function(wrap_pyfunction!(parse, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    Ok(())
}
