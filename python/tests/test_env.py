"""The gymnasium environment: gymnasium's own checker, determinism against `nlslam run`, and
bad input as Python exceptions."""

import pathlib

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import nlslam
from conftest import CONFIG, EPISODES, run

EPISODE = "oc2d-00001"


def make_env():
    return nlslam.Env(episodes=str(EPISODES), config=CONFIG)


def test_check_env_passes():
    env = make_env()
    check_env(env, skip_render_check=True)


def test_observations_are_the_robots_only():
    env = make_env()
    obs, info = env.reset(seed=0, options={"episode": EPISODE})
    assert info == {"episode": EPISODE, "privileged": False}
    assert set(obs) == {"odometry", "collided", "scan", "scan_valid", "detections", "instruction"}
    assert obs in env.observation_space
    assert isinstance(env.action_space, gymnasium.spaces.Discrete) and env.action_space.n == 4


def test_step_limit_truncates_and_info_has_vlnce_metrics():
    env = nlslam.Env(episodes=str(EPISODES), config={**CONFIG, "eval": {"max_steps": 5}})
    env.reset(seed=0, options={"episode": EPISODE})
    for k in range(5):
        obs, reward, terminated, truncated, info = env.step(1)
    assert truncated and not terminated and reward == 0.0
    m = info["metrics"]
    assert set(m) == {
        "distance_to_goal", "success", "spl", "ndtw", "sdtw", "path_length",
        "oracle_success", "steps_taken",
    }
    assert m["steps_taken"] == 5
    assert info["true_poses"].shape[1] == 3
    with pytest.raises(RuntimeError, match="reset"):
        env.step(1)


def test_agent_in_python_reproduces_nlslam_run(tmp_path: pathlib.Path):
    env = make_env()
    agent = nlslam.NlSlamAgent(CONFIG)
    obs, _ = env.reset(seed=0, options={"episode": EPISODE})
    agent.reset(env)
    done = False
    steps = 0
    while not done:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs))
        done = terminated or truncated
        steps += 1
    poses = info["true_poses"]
    run("run", "--episode", f"{EPISODES}:{EPISODE}", "--seed", "0", "--set", "text.encoder=table",
        "--tum", str(tmp_path))
    truth = np.loadtxt(tmp_path / f"{EPISODE}.true.tum", ndmin=2)
    # `--tum` writes the steps the agent estimated: one per action, the start included.
    # One estimated pose per action: the whole path when the agent stopped, all but the
    # last pose at the step limit.
    n = len(truth)
    assert n == steps
    assert len(poses) == (steps if terminated else steps + 1)
    k = truth[:, 0].astype(int)
    np.testing.assert_array_equal(truth[:, 1], poses[k, 0])
    np.testing.assert_array_equal(truth[:, 2], poses[k, 1])
    assert info["metrics"]["steps_taken"] == steps


def test_bad_input_is_a_python_exception():
    with pytest.raises(KeyError, match="sim.detector.nope"):
        nlslam.Env(episodes=str(EPISODES), config={"sim": {"detector": {"nope": 1}}})
    env = make_env()
    with pytest.raises(KeyError, match="no-such-episode"):
        env.reset(seed=0, options={"episode": "no-such-episode"})
    env.reset(seed=0, options={"episode": EPISODE})
    with pytest.raises(ValueError, match="action 7"):
        env.step(7)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(OSError, match="missing.jsonl"):
        nlslam.Env(episodes="missing.jsonl", config=CONFIG)


def test_nan_from_python_is_a_python_exception():
    env = make_env()
    agent = nlslam.NlSlamAgent(CONFIG)
    obs, _ = env.reset(seed=0, options={"episode": EPISODE})
    agent.reset(env)
    bad = dict(obs, odometry=np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="odometry"):
        agent.act(bad)
    bad = dict(obs, scan=np.where(np.arange(len(obs["scan"])) == 2, np.inf, obs["scan"]))
    with pytest.raises(ValueError, match="scan"):
        agent.act(bad)
    with pytest.raises(ValueError, match="estimate"):
        env.record_estimate([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="estimate"):
        env.record_estimate([0.0, 0.0])
    with pytest.raises(ValueError, match="action"):
        env.step(1.5)
