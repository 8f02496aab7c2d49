"""NL-SLAM from Python.

- ``nlslam.Env``: one episode file as a gymnasium environment (VLN-CE's discrete actions:
  0 stop, 1 move_forward, 2 turn_left, 3 turn_right). Observations are the robot's only:
  odometry, bump, range scan, detections (label, attributes, range, bearing) and the
  instruction text; the ground truth appears only in ``info`` at the end of an episode
  (the VLN-CE metrics and the true poses, for evaluation).
- ``nlslam.VecEnv``: many episodes as one gymnasium ``VectorEnv``, stepped in parallel in
  Rust (rayon, a local pool of ``num_threads``, the GIL released); autoreset ``NextStep``.
- ``nlslam.NlSlamAgent``: the NL-SLAM agent (language-inferred graph + landmark SLAM) as a
  policy over those observations; it records its pose estimate with the env, which writes the
  true and estimated trajectories as TUM files (``env.unwrapped.write_tum(dir)``).
- ``nlslam.VecNlSlamAgent``: the NL-SLAM agents of a ``VecEnv``'s sub-environments, acting
  in parallel in Rust on batched observations.
- ``nlslam.rollout``: the NL-SLAM agent over many episodes, each stepped in Rust, episodes in
  parallel (rayon): what ``nlslam eval`` runs, from Python.
- ``nlslam.parse(text)``: the language-inferred graph of an instruction, as a dict.
- ``nlslam.solve(path, method="lm")``: a pose-graph / landmark-SLAM file solved, as numpy arrays.

The environment is the same episode loop ``nlslam run`` and ``nlslam eval`` use (the Rust
crate ``nlslam-rollout``), so the same seed, episode and configuration give the same trajectory,
whichever of ``Env``, ``VecEnv`` (any ``num_envs``, any ``num_threads``) or ``rollout`` runs it.

Ground truth: observations never carry it, and the agent never reads it, unless asked for
with ``privileged=True`` (``Env``, ``VecEnv``, ``NlSlamAgent``, ``rollout``); every ``info``
records ``privileged``. An oracle configuration (``agent.navigator = oracle``,
``navigation.map = known``, ``eval.inferred_graph = gold``) is refused without it.
"""

from __future__ import annotations

import json
import string
from typing import Any, Mapping, Optional, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from . import _native

__all__ = [
    "Env", "VecEnv", "NlSlamAgent", "VecNlSlamAgent", "rollout", "parse", "solve", "ACTIONS"
]

#: The discrete actions, in VLN-CE / Habitat order.
ACTIONS = ("stop", "move_forward", "turn_left", "turn_right")

_CHARSET = string.printable


def _overrides(config: Optional[Mapping[str, Any]]) -> list[str]:
    """A (nested) config dict as ``KEY=JSON`` settings, the ``--set`` of the CLI."""
    out: list[str] = []

    def walk(prefix: str, d: Mapping[str, Any]) -> None:
        for k, v in d.items():
            if not isinstance(k, str):
                raise KeyError(f"config: key {k!r} is not a string")
            key = f"{prefix}.{k}" if prefix else k
            if isinstance(v, Mapping):
                walk(key, v)
            else:
                out.append(f"{key}={json.dumps(v)}")

    walk("", config or {})
    return out


def _observation_space(native, privileged: bool) -> spaces.Dict:
    """The observation space of one episode of ``native`` (a ``NativeEnv`` or ``NativeVecEnv``)."""
    n = native.scan_rays()
    max_range = float(native.scan_geometry()[2])
    text = spaces.Text(max_length=8192, min_length=0, charset=_CHARSET)
    word = spaces.Text(max_length=256, min_length=0, charset=_CHARSET)
    detection = spaces.Dict(
        {
            "label": word,
            "attributes": spaces.Sequence(word),
            "range": spaces.Box(-np.inf, np.inf, shape=(), dtype=np.float64),
            "bearing": spaces.Box(-np.inf, np.inf, shape=(), dtype=np.float64),
        }
    )
    obs = {
        # Odometry of the last action: (dx_m, dy_m, dtheta_rad) in the previous robot frame.
        "odometry": spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64),
        "collided": spaces.MultiBinary(1),
        # Readings in [min_range, max_range]; a dropout reads 0.0 with scan_valid 0.
        "scan": spaces.Box(0.0, max_range, shape=(n,), dtype=np.float64),
        "scan_valid": spaces.MultiBinary(n),
        "detections": spaces.Sequence(detection),
        "instruction": text,
    }
    if native.has_pose_sensor():
        obs["pose_sensor"] = spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64)
    if privileged:
        # Ground truth, privileged environments only: T_world_robot (x_m, y_m, theta_rad).
        obs["true_pose"] = spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64)
    return spaces.Dict(obs)


def _obs(raw: dict) -> dict:
    """A native observation dict as the observation space's values."""
    out = {
        "odometry": np.asarray(raw["odometry"], dtype=np.float64),
        "collided": np.asarray([raw["collided"]], dtype=np.int8),
        "scan": np.asarray(raw["scan"], dtype=np.float64),
        "scan_valid": np.asarray(raw["scan_valid"], dtype=np.int8),
        "detections": tuple(
            {
                "label": d["label"],
                "attributes": tuple(d["attributes"]),
                "range": np.array(d["range"], dtype=np.float64),
                "bearing": np.array(d["bearing"], dtype=np.float64),
            }
            for d in raw["detections"]
        ),
        "instruction": raw["instruction"],
    }
    if "pose_sensor" in raw:
        out["pose_sensor"] = np.asarray(raw["pose_sensor"], dtype=np.float64)
    if "true_pose" in raw:
        out["true_pose"] = np.asarray(raw["true_pose"], dtype=np.float64)
    return out


def _estimates(est: list) -> tuple[np.ndarray, np.ndarray]:
    """Recorded estimates (one per action, ``None`` for none) as ``(steps, poses)``: the step
    indices with an estimate (int64) and those estimates (M×3, x_m, y_m, theta_rad): entry
    ``j`` estimates ``true_poses[steps[j]]``, the pairs ``nlslam run --tum`` writes."""
    steps = [k for k, e in enumerate(est) if e is not None]
    poses = np.asarray([est[k] for k in steps], dtype=np.float64).reshape(-1, 3)
    return np.asarray(steps, dtype=np.int64), poses


class Env(gym.Env):
    """An episode file as a gymnasium environment.

    ``reset(seed=S, options={"episode": ID})`` starts episode ``ID`` (default: the current one,
    the file's first at first) with run seed ``S`` (default: the previous one, 0 at first): the
    simulator's noise streams are keyed by (seed, episode id), so a reset with the same seed and
    episode replays the same episode. ``step`` returns ``terminated`` when the agent stops and
    ``truncated`` at the step limit; the reward is 1.0 on a successful stop, else 0.0.

    ``info`` always has ``episode`` and ``privileged``; at the end of an episode also
    ``metrics`` (VLN-CE's), ``true_poses`` (N×3, x_m, y_m, theta_rad, world frame: the start
    then one per motion), ``estimated_poses`` (M×3, same frame: the policy's pose estimates
    recorded with ``record_estimate``, which ``NlSlamAgent.act`` calls) and ``estimated_steps``
    (their step indices: ``estimated_poses[j]`` estimates ``true_poses[estimated_steps[j]]``).
    ``write_tum(dir)`` then writes ``<id>.true.tum`` and ``<id>.est.tum`` as ``nlslam run --tum``.

    ``privileged=True`` adds the true pose (``true_pose``) to every observation, for oracle
    policies; without it observations are the robot's only.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        episodes: str = "instructions/oc2d.jsonl",
        config: Optional[Mapping[str, Any]] = None,
        worlds: Optional[str] = None,
        privileged: bool = False,
    ):
        self.privileged = bool(privileged)
        self._native = _native.NativeEnv(
            str(episodes), _overrides(config), worlds, self.privileged
        )
        self.episode_ids = tuple(self._native.episode_ids())
        self.scan_geometry = self._native.scan_geometry()
        self.observation_space = _observation_space(self._native, self.privileged)
        self.action_space = spaces.Discrete(len(ACTIONS))

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None:
            seed = _seed(seed)
        super().reset(seed=seed)
        options = dict(options or {})
        episode = options.pop("episode", None)
        if options:
            raise KeyError(f"reset options: unknown key(s) {sorted(options)}; expected 'episode'")
        raw, eid = self._native.reset(seed, episode)
        return _obs(raw), {"episode": eid, "privileged": self.privileged}

    def step(self, action):
        a = _action(action, "action")
        raw, done, stopped = self._native.step(a)
        obs = _obs(raw)
        info: dict = {"episode": self._native.episode_id(), "privileged": self.privileged}
        reward = 0.0
        if done:
            m = self._native.metrics()
            info["metrics"] = m
            info["true_poses"] = np.asarray(self._native.true_poses(), dtype=np.float64)
            info["estimated_steps"], info["estimated_poses"] = _estimates(
                self._native.estimated_poses()
            )
            reward = float(m["success"]) if stopped else 0.0
        return obs, reward, bool(done and stopped), bool(done and not stopped), info

    def record_estimate(self, pose) -> None:
        """Record the deciding policy's pose estimate ``(x_m, y_m, theta_rad)``, world frame,
        for the next action (``None``: none); ``step`` stores it with the action."""
        self._native.record_estimate(None if pose is None else _pose(pose))

    def write_tum(self, directory) -> tuple[str, str]:
        """Write the finished episode's ``<id>.true.tum`` and ``<id>.est.tum`` (``timestamp x
        y z qx qy qz qw``, the steps with an estimate) into ``directory``, byte for byte as
        ``nlslam run --tum``; returns their paths."""
        return self._native.write_tum(str(directory))


def _seed(s, what: str = "seed") -> int:
    """A run seed (an integer in 0..2**64), or a ValueError naming ``what``."""
    if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)):
        raise ValueError(f"{what} {s!r}: expected an integer in 0..2**64")
    if not 0 <= int(s) < 2**64:
        raise ValueError(f"{what} {s}: expected an integer in 0..2**64")
    return int(s)


def _action(a, what: str) -> int:
    """An action index, or a ValueError naming ``what``."""
    if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
        arr = np.asarray(a)
        if arr.shape != () or not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"{what} {a!r}: expected an integer in 0..3")
        a = arr.item()
    return int(a)


def _pose(p) -> list[float]:
    arr = np.asarray(p, dtype=np.float64).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"estimate {p!r}: expected 3 numbers (x_m, y_m, theta_rad)")
    return [float(v) for v in arr]


class VecEnv(gym.vector.VectorEnv):
    """``num_envs`` episodes of one file as a gymnasium ``VectorEnv``, stepped in parallel in
    Rust (rayon, a local pool of ``num_threads`` threads, default rayon's count; the GIL is
    released while the sub-environments step).

    Episodes: sub-environment ``i`` runs ``episode_ids[i]``, then (autoreset)
    ``episode_ids[i + num_envs]``, ``episode_ids[i + 2 num_envs]``, … wrapping around the list
    (default: the file's episodes in order). Which episode a sub-environment runs never
    depends on timing, and every trajectory is byte-identical to ``Env``'s and ``nlslam run``'s
    for the same run seed and episode, whatever ``num_envs`` and ``num_threads``.

    ``reset(seed=S)``: ``S`` is the run seed of every sub-environment (an int: the noise streams
    are keyed by (run seed, episode id), as in ``nlslam eval``, so the sub-environments need no
    distinct seeds; unlike gymnasium's ``seed + i``), or a sequence of ``num_envs`` seeds;
    default the previous ones, 0 at first. It restarts the schedule; ``options={"episode_ids":
    [...]}`` first replaces it (the constructor's ``episode_ids``).

    ``step(actions)``: ``actions`` of shape ``(num_envs,)``; returns batched observations (the
    ``batch_space`` of ``single_observation_space``), rewards, terminations, truncations and
    infos (gymnasium's dict of arrays with ``_key`` masks: ``episode``, ``privileged``, and at an
    episode's end ``metrics``, ``true_poses``, ``estimated_steps`` and ``estimated_poses`` as in
    ``Env``, object arrays for the
    variable-length ones). Autoreset is gymnasium's ``NextStep``: the step after a
    sub-environment's episode ended resets it to its next episode, ignores its action and
    returns its first observation with reward 0 and neither flag.

    ``privileged=True`` adds ``true_pose`` to the observations (for oracle policies).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        episodes: str = "instructions/oc2d.jsonl",
        config: Optional[Mapping[str, Any]] = None,
        num_envs: int = 4,
        episode_ids: Optional[Sequence[str]] = None,
        worlds: Optional[str] = None,
        num_threads: Optional[int] = None,
        privileged: bool = False,
    ):
        if isinstance(episode_ids, str):
            raise ValueError("episode_ids: expected a list of episode ids, not one string")
        self.privileged = bool(privileged)
        self._native = _native.NativeVecEnv(
            str(episodes),
            _overrides(config),
            int(num_envs),
            None if episode_ids is None else [str(e) for e in episode_ids],
            worlds,
            num_threads,
            self.privileged,
        )
        self.num_envs = int(num_envs)
        self.num_threads = self._native.num_threads()
        self.single_observation_space = _observation_space(self._native, self.privileged)
        self.single_action_space = spaces.Discrete(len(ACTIONS))
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def _batch(self, raws: list) -> dict:
        out = create_empty_array(self.single_observation_space, self.num_envs)
        return concatenate(self.single_observation_space, [_obs(r) for r in raws], out)

    def _infos(self, ids: list, ended: Optional[np.ndarray] = None) -> dict:
        ended = np.zeros(self.num_envs, dtype=bool) if ended is None else ended
        infos: dict = {}
        if ended.any():
            # Variable-length per episode: object arrays (gymnasium's `_add_info` fills them).
            for key in ("true_poses", "estimated_steps", "estimated_poses"):
                infos[key] = np.full(self.num_envs, None, dtype=object)
        for i, eid in enumerate(ids):
            info: dict = {"episode": eid, "privileged": self.privileged}
            if ended[i]:
                info["metrics"] = self._native.metrics(i)
                info["true_poses"] = np.asarray(self._native.true_poses(i), dtype=np.float64)
                info["estimated_steps"], info["estimated_poses"] = _estimates(
                    self._native.estimated_poses(i)
                )
            infos = self._add_info(infos, info, i)
        return infos

    def reset(self, *, seed=None, options: Optional[dict] = None):
        options = dict(options or {})
        schedule = options.pop("episode_ids", None)
        if options:
            raise KeyError(
                f"reset options: unknown key(s) {sorted(options)}; expected 'episode_ids'"
            )
        if isinstance(schedule, str):
            raise ValueError("options episode_ids: expected a list of episode ids, not one string")
        if schedule is not None:
            schedule = [str(e) for e in schedule]
        if seed is None:
            seeds = None
        elif isinstance(seed, (int, np.integer)):
            super().reset(seed=_seed(seed))
            seeds = [int(seed)] * self.num_envs
        else:
            seeds = [_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
        raws, ids = self._native.reset(seeds, schedule)
        return self._batch(raws), self._infos(ids)

    def step(self, actions):
        arr = np.asarray(actions)
        if arr.shape != (self.num_envs,) or not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(
                f"actions: expected {self.num_envs} integers in 0..3, got shape {arr.shape} "
                f"of {arr.dtype}"
            )
        raws, kinds = self._native.step([int(a) for a in arr])
        kinds = np.frombuffer(bytes(kinds), dtype=np.uint8)  # Rust Vec<u8> arrives as bytes
        terminated = kinds == 1
        truncated = kinds == 2
        infos = self._infos(self._native.episode_ids(), terminated | truncated)
        rewards = np.zeros(self.num_envs, dtype=np.float64)
        for i in np.flatnonzero(terminated):
            rewards[i] = float(infos["metrics"]["success"][i])
        return self._batch(raws), rewards, terminated, truncated, infos

    def record_estimates(self, poses: Sequence) -> None:
        """Record each sub-environment's policy pose estimate for its next action (as
        ``Env.record_estimate``; ``None`` entries for none)."""
        self._native.record_estimates([None if p is None else _pose(p) for p in poses])

    def write_tum(self, i: int, directory) -> tuple[str, str]:
        """Write sub-environment ``i``'s finished episode's TUM files (as ``Env.write_tum``)."""
        return self._native.write_tum(int(i), str(directory))


def _raw_obs(obs: Mapping[str, Any], step: int) -> dict:
    """An observation of ``Env`` back to the plain dict the native agent reads."""
    raw = {
        "step": step,
        "odometry": [float(v) for v in np.asarray(obs["odometry"]).tolist()],
        "collided": bool(np.asarray(obs["collided"]).reshape(-1)[0]),
        "scan": [float(v) for v in np.asarray(obs["scan"]).tolist()],
        "scan_valid": [bool(v) for v in np.asarray(obs["scan_valid"]).tolist()],
        "detections": [
            {
                "label": d["label"],
                "attributes": list(d["attributes"]),
                "range": float(d["range"]),
                "bearing": float(d["bearing"]),
            }
            for d in obs["detections"]
        ],
    }
    if "pose_sensor" in obs:
        raw["pose_sensor"] = [float(v) for v in np.asarray(obs["pose_sensor"]).tolist()]
    return raw


class NlSlamAgent:
    """The NL-SLAM agent as a policy: ``agent.reset(env)`` after each ``env.reset``, then
    ``agent.act(obs)`` per step. ``config`` takes the keys ``nlslam run --set`` takes; use the
    same config as the environment's to reproduce ``nlslam run``.

    ``act`` also records the agent's pose estimate with ``env`` (``Env.record_estimate``), so
    that the episode's ``info["estimated_poses"]`` and ``env.write_tum`` carry it, as
    ``nlslam run`` records it. An oracle configuration (``agent.navigator = oracle``,
    ``navigation.map = known`` or ``eval.inferred_graph = gold``) reads the ground truth: it is
    refused unless ``privileged=True``, and then needs an ``Env(privileged=True)``."""

    def __init__(self, config: Optional[Mapping[str, Any]] = None, privileged: bool = False):
        self._native = _native.NativeAgent(_overrides(config), bool(privileged))
        self.privileged = self._native.privileged()
        self._step = 0

    def reset(self, env: Env) -> None:
        self._native.reset(env.unwrapped._native)
        self._step = 0

    def act(self, obs: Mapping[str, Any]) -> int:
        a = self._native.act(_raw_obs(obs, self._step))
        self._step += 1
        return a

    def estimated_pose(self) -> Optional[np.ndarray]:
        """The SLAM estimate of the current pose ``(x_m, y_m, theta_rad)``, world frame."""
        p = self._native.estimated_pose()
        return None if p is None else np.asarray(p, dtype=np.float64)


class VecNlSlamAgent:
    """The NL-SLAM agent of every sub-environment of ``envs`` (a ``VecEnv``):
    ``act(obs)`` takes the batched observation and returns the ``(num_envs,)`` actions, the
    agents acting in parallel in Rust on ``envs``' pool with the GIL released. Each agent is
    built (as ``nlslam run`` builds it) when its sub-environment starts an episode, after
    ``envs.reset`` or an autoreset; a sub-environment whose episode just ended gets action 0,
    which the ``NextStep`` autoreset ignores. Each agent's pose estimate is recorded with its
    action in ``envs``. ``config`` and ``privileged`` as for ``NlSlamAgent``."""

    def __init__(
        self,
        envs: VecEnv,
        config: Optional[Mapping[str, Any]] = None,
        privileged: bool = False,
    ):
        self.envs = envs.unwrapped if hasattr(envs, "unwrapped") else envs
        self._native = _native.NativeVecAgent(_overrides(config), bool(privileged))

    def act(self, obs: Mapping[str, Any]) -> np.ndarray:
        n = self.envs.num_envs
        raws = [_raw_obs({k: v[i] for k, v in obs.items()}, 0) for i in range(n)]
        return np.asarray(self._native.act(self.envs._native, raws), dtype=np.int64)


def rollout(
    episodes: str = "instructions/oc2d.jsonl",
    config: Optional[Mapping[str, Any]] = None,
    episode_ids: Optional[Sequence[str]] = None,
    seed: int = 0,
    worlds: Optional[str] = None,
    num_threads: Optional[int] = None,
    tum: Optional[str] = None,
    privileged: bool = False,
) -> list[dict]:
    """The NL-SLAM agent over episodes ``episode_ids`` of ``episodes`` (default all, in file
    order) with run seed ``seed``: each episode stepped in Rust exactly as ``nlslam run`` and
    ``nlslam eval`` step it, the episodes in parallel on a local rayon pool of ``num_threads``
    (default rayon's count) with the GIL released; results do not depend on the thread count.

    Per episode, in order, a dict: ``episode``, ``actions`` (int64), ``true_poses`` (N×3),
    ``estimated_steps`` and ``estimated_poses`` (as in ``Env``'s info), ``called_stop``,
    ``setup_error``
    (``None``, or why the agent could not be built: it then stopped at once), ``metrics``,
    ``privileged``. ``tum``: also write each episode's TUM files into that folder, as
    ``nlslam run --tum``. ``privileged`` as for ``NlSlamAgent``."""
    if isinstance(episode_ids, str):
        raise ValueError("episode_ids: expected a list of episode ids, not one string")
    rows = _native.rollout_nlslam(
        str(episodes),
        _overrides(config),
        None if episode_ids is None else [str(e) for e in episode_ids],
        _seed(seed),
        worlds,
        num_threads,
        None if tum is None else str(tum),
        bool(privileged),
    )
    out = []
    for (eid, actions, poses, est, stopped, err), metrics in rows:
        est_steps, est_poses = _estimates(est)
        out.append(
            {
                "episode": eid,
                "actions": np.asarray(actions, dtype=np.int64),
                "true_poses": np.asarray(poses, dtype=np.float64).reshape(-1, 3),
                "estimated_steps": est_steps,
                "estimated_poses": est_poses,
                "called_stop": stopped,
                "setup_error": err,
                "metrics": metrics,
                "privileged": bool(privileged),
            }
        )
    return out


def parse(text: str) -> dict:
    """The language-inferred graph of ``text`` (waypoints, landmarks, transitions, relations,
    warnings), as ``nlslam parse`` prints it."""
    return json.loads(_native.parse(text))


def solve(path: str, method: str = "lm", format: Optional[str] = None) -> dict:
    """Optimise a 2D pose-graph / landmark-SLAM file (g2o, TORO, GTSAM, iSAM) as
    ``nlslam solve FILE --method lm|gn`` does: ``poses`` (N×3: x, y, θ), ``pose_ids``,
    ``landmarks`` (M×2), ``landmark_ids``, ``initial_error``, ``final_error``, ``iterations``."""
    pid, poses, lid, lms, e0, e1, it = _native.solve(str(path), method, format)
    return {
        "pose_ids": np.asarray(pid, dtype=np.int64),
        "poses": np.asarray(poses, dtype=np.float64).reshape(-1, 3),
        "landmark_ids": np.asarray(lid, dtype=np.int64),
        "landmarks": np.asarray(lms, dtype=np.float64).reshape(-1, 2),
        "initial_error": e0,
        "final_error": e1,
        "iterations": it,
    }
