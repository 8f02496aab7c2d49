"""NL-SLAM from Python.

- ``nlslam.Env``: one episode file as a gymnasium environment (VLN-CE's discrete actions:
  0 stop, 1 move_forward, 2 turn_left, 3 turn_right). Observations are the robot's only:
  odometry, bump, range scan, detections (label, attributes, range, bearing) and the
  instruction text; the ground truth appears only in ``info`` at the end of an episode
  (the VLN-CE metrics and the true poses, for evaluation).
- ``nlslam.NlSlamAgent``: the NL-SLAM agent (language-inferred graph + landmark SLAM) as a
  policy over those observations.
- ``nlslam.parse(text)``: the language-inferred graph of an instruction, as a dict.
- ``nlslam.solve(path, method="lm")``: a pose-graph / landmark-SLAM file solved, as numpy arrays.

The environment is the same episode loop ``nlslam run`` and ``nlslam eval`` use (the Rust
crate ``nlslam-rollout``), so the same seed, episode and configuration give the same trajectory.
"""

from __future__ import annotations

import json
import string
from typing import Any, Mapping, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native

__all__ = ["Env", "NlSlamAgent", "parse", "solve", "ACTIONS"]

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


class Env(gym.Env):
    """An episode file as a gymnasium environment.

    ``reset(seed=S, options={"episode": ID})`` starts episode ``ID`` (default: the current one,
    the file's first at first) with run seed ``S`` (default: the previous one, 0 at first): the
    simulator's noise streams are keyed by (seed, episode id), so a reset with the same seed and
    episode replays the same episode. ``step`` returns ``terminated`` when the agent stops and
    ``truncated`` at the step limit; the reward is 1.0 on a successful stop, else 0.0.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        episodes: str = "instructions/oc2d.jsonl",
        config: Optional[Mapping[str, Any]] = None,
        worlds: Optional[str] = None,
    ):
        self._native = _native.NativeEnv(str(episodes), _overrides(config), worlds)
        self.episode_ids = tuple(self._native.episode_ids())
        n = self._native.scan_rays()
        self.scan_geometry = self._native.scan_geometry()
        max_range = float(self.scan_geometry[2])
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
            "odometry": spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64),
            "collided": spaces.MultiBinary(1),
            # Readings in [min_range, max_range]; a dropout reads 0.0 with scan_valid 0.
            "scan": spaces.Box(0.0, max_range, shape=(n,), dtype=np.float64),
            "scan_valid": spaces.MultiBinary(n),
            "detections": spaces.Sequence(detection),
            "instruction": text,
        }
        if self._native.has_pose_sensor():
            obs["pose_sensor"] = spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64)
        self.observation_space = spaces.Dict(obs)
        self.action_space = spaces.Discrete(len(ACTIONS))
        self._step = 0

    def _obs(self, raw: dict) -> dict:
        self._step = raw["step"]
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
        return out

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = dict(options or {})
        episode = options.pop("episode", None)
        if options:
            raise KeyError(f"reset options: unknown key(s) {sorted(options)}; expected 'episode'")
        raw, eid = self._native.reset(seed, episode)
        return self._obs(raw), {"episode": eid}

    def step(self, action):
        a = int(action)
        raw, done, stopped = self._native.step(a)
        obs = self._obs(raw)
        info: dict = {"episode": self._native.episode_id()}
        reward = 0.0
        if done:
            m = self._native.metrics()
            info["metrics"] = m
            info["true_poses"] = np.asarray(self._native.true_poses(), dtype=np.float64)
            reward = float(m["success"]) if stopped else 0.0
        return obs, reward, bool(done and stopped), bool(done and not stopped), info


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
    same config as the environment's to reproduce ``nlslam run``."""

    def __init__(self, config: Optional[Mapping[str, Any]] = None):
        self._native = _native.NativeAgent(_overrides(config))
        self._step = 0

    def reset(self, env: Env) -> None:
        self._native.reset(env.unwrapped._native)
        self._step = 0

    def act(self, obs: Mapping[str, Any]) -> int:
        a = self._native.act(_raw_obs(obs, self._step))
        self._step += 1
        return a

    def estimated_pose(self) -> Optional[np.ndarray]:
        p = self._native.estimated_pose()
        return None if p is None else np.asarray(p, dtype=np.float64)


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
