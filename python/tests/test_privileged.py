"""Ground truth stays out of Python's observations and the agent unless an oracle is asked for
explicitly (`privileged=True`), and every info records which it was."""

import pathlib

import numpy as np
import pytest

import nlslam
from conftest import CONFIG, EPISODES, run

EPISODE = "oc2d-00003"
ORACLE = {**CONFIG, "agent": {"navigator": "oracle"}}


def test_no_ground_truth_by_default():
    env = nlslam.Env(episodes=str(EPISODES), config=CONFIG)
    obs, info = env.reset(seed=0, options={"episode": EPISODE})
    assert "true_pose" not in obs and "true_pose" not in env.observation_space.spaces
    assert info["privileged"] is False
    agent = nlslam.NlSlamAgent(CONFIG)
    assert agent.privileged is False
    agent.reset(env)
    obs, _, _, _, info = env.step(agent.act(obs))
    assert "true_pose" not in obs and info["privileged"] is False
    envs = nlslam.VecEnv(episodes=str(EPISODES), config=CONFIG, num_envs=2)
    obs, infos = envs.reset(seed=0)
    assert "true_pose" not in obs and not infos["privileged"].any()


@pytest.mark.parametrize(
    "config, key",
    [
        (ORACLE, "agent.navigator = oracle"),
        ({**CONFIG, "navigation": {"map": "known"}}, "navigation.map = known"),
        ({**CONFIG, "eval": {"inferred_graph": "gold"}}, "eval.inferred_graph = gold"),
    ],
)
def test_an_oracle_config_is_refused_unless_asked_for(config, key):
    with pytest.raises(ValueError, match=f"{key}.*privileged=True"):
        nlslam.NlSlamAgent(config)
    with pytest.raises(ValueError, match=f"{key}.*privileged=True"):
        nlslam.rollout(str(EPISODES), config, [EPISODE])


def test_a_privileged_agent_needs_a_privileged_env():
    agent = nlslam.NlSlamAgent(ORACLE, privileged=True)
    assert agent.privileged is True
    env = nlslam.Env(episodes=str(EPISODES), config=CONFIG)
    env.reset(seed=0, options={"episode": EPISODE})
    with pytest.raises(ValueError, match="privileged=True"):
        agent.reset(env)


def test_asked_for_oracle_is_recorded_and_reproduces_nlslam_run(tmp_path: pathlib.Path):
    env = nlslam.Env(episodes=str(EPISODES), config=ORACLE, privileged=True)
    agent = nlslam.NlSlamAgent(ORACLE, privileged=True)
    obs, info = env.reset(seed=2, options={"episode": EPISODE})
    assert info["privileged"] is True and obs in env.observation_space
    agent.reset(env)
    while True:
        obs, _, term, trunc, info = env.step(agent.act(obs))
        assert info["privileged"] is True
        if term or trunc:
            break
    np.testing.assert_array_equal(obs["true_pose"], info["true_poses"][-1])
    env.write_tum(tmp_path / "py")
    (batch,) = nlslam.rollout(str(EPISODES), ORACLE, [EPISODE], seed=2, privileged=True)
    assert batch["privileged"] is True
    assert batch["true_poses"].tobytes() == info["true_poses"].tobytes()
    run("run", "--episode", f"{EPISODES}:{EPISODE}", "--seed", "2", "--set",
        "text.encoder=table", "--set", "agent.navigator=oracle", "--tum", str(tmp_path / "cli"))
    for kind in ("true", "est"):
        name = f"{EPISODE}.{kind}.tum"
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()


def test_vec_agent_privileges():
    envs = nlslam.VecEnv(episodes=str(EPISODES), config=CONFIG, num_envs=2)
    with pytest.raises(ValueError, match="agent.navigator = oracle.*privileged=True"):
        nlslam.VecNlSlamAgent(envs, ORACLE)
    agents = nlslam.VecNlSlamAgent(envs, ORACLE, privileged=True)
    obs, _ = envs.reset(seed=0)
    with pytest.raises(ValueError, match="privileged=True"):
        agents.act(obs)
    penvs = nlslam.VecEnv(episodes=str(EPISODES), config=ORACLE, num_envs=2, privileged=True)
    agents = nlslam.VecNlSlamAgent(penvs, ORACLE, privileged=True)
    obs, infos = penvs.reset(seed=0)
    assert infos["privileged"].all() and "true_pose" in obs
    obs, _, _, _, infos = penvs.step(agents.act(obs))
    assert infos["privileged"].all()
