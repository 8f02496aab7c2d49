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
use nlslam_rollout::{EpisodeMetrics, EpisodeRunner, EpisodeSettings, FileWorld, Method};
use nlslam_sim::RangeScan;
use nlslam_sim::{Action, Agent, Detection, Observation, Odometry};
use pyo3::exceptions::{PyKeyError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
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
        d.set_item("pose_sensor", p.to_vec())?;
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
    let collided: bool = extract!(&field(d, "collided")?, bool, "collided")?;
    let ranges: Vec<f64> = extract!(&field(d, "scan")?, Vec<f64>, "scan")?;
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
        detections.push(Detection {
            label: extract!(&field(e, "label")?, String, "label")?,
            attributes: extract!(&field(e, "attributes")?, Vec<String>, "attributes")?,
            range_m: extract!(&field(e, "range")?, f64, "range")?,
            bearing_rad: extract!(&field(e, "bearing")?, f64, "bearing")?,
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
            Some([x, y, t])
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

/// One episode file under one run configuration, stepped from Python. The gymnasium
/// `nlslam.Env` wraps it.
#[pyclass(unsendable)]
struct NativeEnv {
    config: RunConfig,
    episodes: &'static [Episode],
    worlds: PathBuf,
    runner: Option<EpisodeRunner<'static>>,
    /// `(metrics, true poses, called_stop)` of the finished episode.
    finished: Option<(EpisodeMetrics, Vec<[f64; 3]>, bool)>,
    current: usize,
    seed: u64,
}

#[pymethods]
impl NativeEnv {
    /// `episodes`: an `instructions/*.jsonl` file; `overrides`: `KEY=VALUE` config settings;
    /// `worlds`: the world folder (default `worlds/` beside the episode file's folder, as
    /// `nlslam run`).
    #[new]
    #[pyo3(signature = (episodes, overrides, worlds=None))]
    fn new(episodes: PathBuf, overrides: Vec<String>, worlds: Option<PathBuf>) -> PyResult<Self> {
        let config = resolve_config(overrides)?;
        let eps = leak_episodes(&episodes)?;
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
        Ok(NativeEnv {
            config,
            episodes: eps,
            worlds,
            runner: None,
            finished: None,
            current: 0,
            seed: 0,
        })
    }

    /// Episode ids of the file, in order.
    fn episode_ids(&self) -> Vec<String> {
        self.episodes.iter().map(|e| e.id.clone()).collect()
    }

    /// Rays per scan (0 with the range sensor off).
    fn scan_rays(&self) -> usize {
        self.config.sim.range.ray_layout().2
    }

    /// `(angle_min_rad, angle_increment_rad, max_range_m)` of the scans.
    fn scan_geometry(&self) -> ScanGeometry {
        let (a, inc, _) = self.config.sim.range.ray_layout();
        (a, inc, self.config.sim.range.max_range_m)
    }

    /// The step limit (actions, the final stop included).
    fn max_steps(&self) -> usize {
        self.config.eval.max_steps
    }

    /// Whether the robot carries a pose sensor (observations then have `pose_sensor`).
    fn has_pose_sensor(&self) -> bool {
        self.config.sim.pose_sensor.mode != nlslam_sim::PoseSensorMode::None
    }

    /// The full resolved configuration, as JSON.
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.config).map_err(|e| PyRuntimeError::new_err(e.to_string()))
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
            self.current = self
                .episodes
                .iter()
                .position(|e| e.id == id)
                .ok_or_else(|| PyKeyError::new_err(format!("episode `{id}`: not in the file")))?;
        }
        if let Some(s) = seed {
            self.seed = s;
        }
        let ep: &'static Episode = &self.episodes[self.current];
        let world = leak_world(&self.worlds, &ep.world, &self.config)?;
        self.runner = None;
        self.finished = None;
        let settings = EpisodeSettings {
            sim: &self.config.sim,
            max_steps: self.config.eval.max_steps,
            metrics: &self.config.eval.metrics,
        };
        let runner = EpisodeRunner::start(ep, world, settings, self.seed)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let obs = obs_dict(py, runner.observation(), &ep.instruction)?;
        self.runner = Some(runner);
        Ok((obs, ep.id.clone()))
    }

    /// Execute action `action`: `(observation, done, called_stop)`. After the last step the
    /// episode's metrics are in [`NativeEnv::metrics`].
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: i64,
    ) -> PyResult<(Bound<'py, PyDict>, bool, bool)> {
        let a = action_of(action)?;
        let runner = self
            .runner
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("step: the episode is over; call reset()"))?;
        runner.step(a, 0, None);
        let ep = runner.episode();
        let obs = obs_dict(py, runner.observation(), &ep.instruction)?;
        let done = runner.state().is_done();
        let stop = runner.state().called_stop();
        if done {
            let poses = runner.true_poses();
            let runner = self.runner.take().expect("checked above");
            let (_, m, _) = runner
                .finish()
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            self.finished = Some((m, poses, stop));
        }
        Ok((obs, done, stop))
    }

    /// The finished episode's VLN-CE metrics (`distance_to_goal`, `success`, `spl`, `ndtw`,
    /// `sdtw`, `path_length`, `oracle_success`, `steps_taken`), `None` before its end.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.finished
            .as_ref()
            .map(|(m, _, _)| metrics_dict(py, m))
            .transpose()
    }

    /// The true poses `[x_m, y_m, theta_rad]` of the finished episode (the start, then one per
    /// motion), `None` before its end: for evaluation, never part of an observation.
    fn true_poses(&self) -> Option<Vec<[f64; 3]>> {
        self.finished.as_ref().map(|(_, p, _)| p.clone())
    }

    /// Id of the current episode.
    fn episode_id(&self) -> String {
        self.episodes[self.current].id.clone()
    }
}

/// The NL-SLAM agent (our estimator, policy and navigator) as a policy over the environment's
/// observation dicts.
#[pyclass(unsendable)]
struct NativeAgent {
    method: NlSlam,
    privileged: bool,
    agent: Option<NlSlamAgent>,
    scan: ScanGeometry,
}

#[pymethods]
impl NativeAgent {
    /// The agent with the run configuration of `overrides` (`KEY=VALUE`, as `nlslam run`).
    #[new]
    fn new(overrides: Vec<String>) -> PyResult<Self> {
        let config = resolve_config(overrides)?;
        let text = load_text(&config)?;
        let method = NlSlam::new(&config, text);
        let (a, inc, _) = config.sim.range.ray_layout();
        Ok(NativeAgent {
            privileged: method.privileges(),
            method,
            agent: None,
            scan: (a, inc, config.sim.range.max_range_m),
        })
    }

    /// A fresh agent for `env`'s current episode (after `env.reset`), built as `nlslam run`
    /// builds it: from what a robot has (instruction, start pose, the map frame).
    fn reset(&mut self, env: &NativeEnv) -> PyResult<()> {
        if self.privileged {
            return Err(PyValueError::new_err(
                "config: agent.navigator = oracle reads the true pose, which a Python policy is never given",
            ));
        }
        let runner = env
            .runner
            .as_ref()
            .ok_or_else(|| PyRuntimeError::new_err("reset: call env.reset() first"))?;
        let ctx = runner.context(false);
        let agent = self
            .method
            .build(&ctx)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        self.agent = Some(agent);
        Ok(())
    }

    /// The action (0 stop, 1 forward, 2 left, 3 right) for observation `obs`.
    fn act(&mut self, obs: &Bound<'_, PyDict>) -> PyResult<i64> {
        let o = observation_of(obs, self.scan)?;
        let agent = self
            .agent
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("act: call reset(env) first"))?;
        Ok(index_of(agent.act(&o)))
    }

    /// The agent's SLAM estimate of its current pose `[x_m, y_m, theta_rad]`.
    fn estimated_pose(&self) -> Option<[f64; 3]> {
        self.agent.as_ref().and_then(|a| a.estimated_pose())
    }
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
    m.add_function(wrap_pyfunction!(parse, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    Ok(())
}
