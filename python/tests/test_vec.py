"""The vectorised environment and the batch rollout (Rust, rayon): gymnasium's vector
conventions, and every sub-episode byte-identical to the single `Env` and to `nlslam run`
whatever the thread count; TUM files byte-identical to `nlslam run --tum`."""

import pathlib

import gymnasium
import numpy as np
import pytest

import nlslam
from conftest import CONFIG, EPISODES, run

# Five episodes over three sub-environments: two of them autoreset once.
IDS = ["oc2d-00001", "oc2d-00002", "oc2d-00003", "oc2d-00004", "oc2d-00005"]
MAX_STEPS = 12
SHORT = {**CONFIG, "eval": {"max_steps": MAX_STEPS}}


def scripted(eid: str, k: int) -> int:
    """A fixed policy of (episode, step): odd episodes stop at step 7, the others run into
    the step limit."""
    if int(eid[-1]) % 2 == 1 and k == 7:
        return 0
    return (1, 1, 2, 1, 3, 1)[(k + int(eid[-1])) % 6]


def fingerprint(obs: dict) -> tuple:
    """Everything in one observation, exactly."""
    dets = tuple(
        (d["label"], tuple(d["attributes"]), float(d["range"]), float(d["bearing"]))
        for d in obs["detections"]
    )
    return (
        np.asarray(obs["odometry"]).tobytes(),
        int(np.asarray(obs["collided"]).reshape(-1)[0]),
        np.asarray(obs["scan"]).tobytes(),
        np.asarray(obs["scan_valid"]).tobytes(),
        dets,
        obs["instruction"],
    )


def single_env_episodes(seed: int) -> dict:
    env = nlslam.Env(episodes=str(EPISODES), config=SHORT)
    out = {}
    for eid in IDS:
        obs, _ = env.reset(seed=seed, options={"episode": eid})
        seen = [fingerprint(obs)]
        k = 0
        while True:
            obs, _, term, trunc, info = env.step(scripted(eid, k))
            seen.append(fingerprint(obs))
            k += 1
            if term or trunc:
                break
        out[eid] = (seen, info["true_poses"], info["metrics"], term)
    return out


def vec_env_episodes(seed: int, num_envs: int, num_threads: int) -> dict:
    envs = nlslam.VecEnv(
        episodes=str(EPISODES), config=SHORT, num_envs=num_envs, episode_ids=IDS,
        num_threads=num_threads,
    )
    assert envs.num_threads == num_threads
    obs, infos = envs.reset(seed=seed)
    assert obs in envs.observation_space
    ids = list(infos["episode"])
    steps = [0] * num_envs
    seen = {i: [] for i in range(num_envs)}
    for i in range(num_envs):
        seen[i].append(fingerprint({k: v[i] for k, v in obs.items()}))
    out = {}
    finished_last_step = [False] * num_envs
    for _ in range(3 * MAX_STEPS):
        actions = np.array([scripted(ids[i], steps[i]) for i in range(num_envs)])
        obs, rewards, term, trunc, infos = envs.step(actions)
        for i in range(num_envs):
            o = fingerprint({k: v[i] for k, v in obs.items()})
            if finished_last_step[i]:
                # NextStep autoreset: this is the next episode's first observation.
                assert not term[i] and not trunc[i] and rewards[i] == 0.0
                ids[i] = infos["episode"][i]
                steps[i] = 0
                seen[i] = [o]
                finished_last_step[i] = False
                continue
            steps[i] += 1
            seen[i].append(o)
            if term[i] or trunc[i]:
                assert infos["_metrics"][i]
                m = {k: infos["metrics"][k][i] for k in infos["metrics"] if not k.startswith("_")}
                out.setdefault(ids[i], (seen[i], infos["true_poses"][i], m, bool(term[i])))
                finished_last_step[i] = True
    return out


def test_vec_env_follows_gymnasium_vector_conventions():
    envs = nlslam.VecEnv(episodes=str(EPISODES), config=SHORT, num_envs=3, episode_ids=IDS)
    assert isinstance(envs, gymnasium.vector.VectorEnv)
    assert envs.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    assert isinstance(envs.action_space, gymnasium.spaces.MultiDiscrete)
    assert list(envs.action_space.nvec) == [4, 4, 4]
    obs, infos = envs.reset(seed=0)
    assert obs in envs.observation_space
    assert obs["scan"].shape == (3, envs.single_observation_space["scan"].shape[0])
    assert list(infos["episode"]) == IDS[:3] and not infos["privileged"].any()
    obs, rewards, term, trunc, infos = envs.step(envs.action_space.sample())
    assert obs in envs.observation_space
    assert rewards.shape == term.shape == trunc.shape == (3,)


def test_vec_env_is_the_single_env_whatever_the_thread_count():
    single = single_env_episodes(seed=5)
    one = vec_env_episodes(seed=5, num_envs=3, num_threads=1)
    two = vec_env_episodes(seed=5, num_envs=3, num_threads=2)
    assert set(single) == set(one) == set(two) == set(IDS)
    # Both endings are exercised.
    assert {single[e][3] for e in IDS} == {True, False}
    for eid in IDS:
        s_obs, s_poses, s_m, s_term = single[eid]
        for v in (one, two):
            v_obs, v_poses, v_m, v_term = v[eid]
            assert v_obs == s_obs, eid
            assert v_poses.tobytes() == s_poses.tobytes(), eid
            assert v_m == s_m and v_term == s_term, eid


def test_rollout_is_nlslam_run_byte_for_byte(tmp_path: pathlib.Path):
    ids = IDS[:3]
    a = nlslam.rollout(str(EPISODES), CONFIG, ids, seed=4, num_threads=1, tum=tmp_path / "t1")
    b = nlslam.rollout(str(EPISODES), CONFIG, ids, seed=4, num_threads=2, tum=tmp_path / "t2")
    assert [r["episode"] for r in a] == ids
    for ra, rb in zip(a, b):
        assert ra["true_poses"].tobytes() == rb["true_poses"].tobytes()
        assert ra["estimated_poses"].tobytes() == rb["estimated_poses"].tobytes()
        assert ra["metrics"] == rb["metrics"] and ra["setup_error"] is None
    cli = tmp_path / "cli"
    for eid in ids:
        run("run", "--episode", f"{EPISODES}:{eid}", "--seed", "4", "--set",
            "text.encoder=table", "--tum", str(cli))
        for kind in ("true", "est"):
            want = (cli / f"{eid}.{kind}.tum").read_bytes()
            assert want, eid
            assert (tmp_path / "t1" / f"{eid}.{kind}.tum").read_bytes() == want, (eid, kind)
            assert (tmp_path / "t2" / f"{eid}.{kind}.tum").read_bytes() == want, (eid, kind)


def test_python_agent_estimates_and_tum_files_match_nlslam_run(tmp_path: pathlib.Path):
    """The single env with the agent stepping from Python: the same estimates and TUM bytes
    as the batch rollout and as `nlslam run --tum`."""
    eid = IDS[1]
    env = nlslam.Env(episodes=str(EPISODES), config=CONFIG)
    agent = nlslam.NlSlamAgent(CONFIG)
    obs, _ = env.reset(seed=4, options={"episode": eid})
    agent.reset(env)
    estimates = []
    while True:
        obs, _, term, trunc, info = env.step(agent.act(obs))
        estimates.append(agent.estimated_pose())
        if term or trunc:
            break
    (batch,) = nlslam.rollout(str(EPISODES), CONFIG, [eid], seed=4)
    assert info["true_poses"].tobytes() == batch["true_poses"].tobytes()
    assert info["estimated_poses"].tobytes() == batch["estimated_poses"].tobytes()
    assert list(info["estimated_steps"]) == list(batch["estimated_steps"])
    assert np.array_equal(np.asarray(estimates), info["estimated_poses"])
    env.write_tum(tmp_path / "py")
    run("run", "--episode", f"{EPISODES}:{eid}", "--seed", "4", "--set", "text.encoder=table",
        "--tum", str(tmp_path / "cli"))
    for kind in ("true", "est"):
        name = f"{eid}.{kind}.tum"
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()


def test_vec_env_bad_input_is_a_python_exception():
    with pytest.raises(ValueError, match="num_envs"):
        nlslam.VecEnv(episodes=str(EPISODES), config=CONFIG, num_envs=0)
    with pytest.raises(ValueError, match="num_threads"):
        nlslam.VecEnv(episodes=str(EPISODES), config=CONFIG, num_envs=2, num_threads=0)
    with pytest.raises(KeyError, match="no-such-episode"):
        nlslam.VecEnv(episodes=str(EPISODES), config=CONFIG, episode_ids=["no-such-episode"])
    with pytest.raises(KeyError, match="eval.nope"):
        nlslam.VecEnv(episodes=str(EPISODES), config={"eval": {"nope": 1}})
    envs = nlslam.VecEnv(episodes=str(EPISODES), config=CONFIG, num_envs=2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions\[1\]: action 7"):
        envs.step(np.array([1, 7]))
    with pytest.raises(ValueError, match="actions"):
        envs.step(np.array([1, 1, 1]))
    with pytest.raises(ValueError, match="actions"):
        envs.step(np.array([1.5, 1.0]))
    with pytest.raises(ValueError, match="seed"):
        envs.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match=r"seed\[1\] -2"):
        envs.reset(seed=[1, -2])
    with pytest.raises(ValueError, match="seed"):
        nlslam.rollout(str(EPISODES), CONFIG, ["oc2d-00001"], seed=-1)
    with pytest.raises(KeyError, match="options"):
        envs.reset(seed=0, options={"episode": "oc2d-00001"})
    with pytest.raises(KeyError, match="no-such-episode"):
        envs.reset(seed=0, options={"episode_ids": ["no-such-episode"]})
    _, infos = envs.reset(seed=0, options={"episode_ids": ["oc2d-00007"]})
    assert list(infos["episode"]) == ["oc2d-00007", "oc2d-00007"]
    with pytest.raises(ValueError, match="estimate"):
        envs.record_estimates([[0.0, float("nan"), 0.0], None])
    with pytest.raises(KeyError, match="no-such-episode"):
        nlslam.rollout(str(EPISODES), CONFIG, ["no-such-episode"])


def test_the_gil_is_released_while_rust_steps():
    """A Python thread keeps running while `rollout` and `VecEnv.step` run in Rust: with the GIL
    held it could not tick at all during the calls."""
    import threading

    ticks = [0]
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks[0] += 1

    t = threading.Thread(target=ticker, daemon=True)
    t.start()
    try:
        before = ticks[0]
        nlslam.rollout(str(EPISODES), CONFIG, IDS, seed=1, num_threads=1)
        during = ticks[0] - before
    finally:
        stop.set()
        t.join()
    assert during > 1000, during


def vec_agent_episodes(num_threads: int, tmp_path: pathlib.Path) -> dict:
    envs = nlslam.VecEnv(
        episodes=str(EPISODES), config=CONFIG, num_envs=3, episode_ids=IDS,
        num_threads=num_threads,
    )
    agents = nlslam.VecNlSlamAgent(envs, CONFIG)
    obs, infos = envs.reset(seed=6)
    out = {}
    while len(out) < len(IDS):
        obs, _, term, trunc, infos = envs.step(agents.act(obs))
        for i in np.flatnonzero(term | trunc):
            eid = infos["episode"][i]
            if eid not in out:
                out[eid] = (infos["true_poses"][i], infos["estimated_poses"][i])
                envs.write_tum(i, tmp_path / f"vec{num_threads}")
    return out


def test_vec_agent_is_the_rollout_whatever_the_thread_count(tmp_path: pathlib.Path):
    batch = {r["episode"]: r for r in nlslam.rollout(str(EPISODES), CONFIG, IDS, seed=6,
                                                     tum=tmp_path / "batch")}
    for threads in (1, 2):
        got = vec_agent_episodes(threads, tmp_path)
        assert set(got) == set(IDS)
        for eid, (poses, est) in got.items():
            assert poses.tobytes() == batch[eid]["true_poses"].tobytes(), (threads, eid)
            assert est.tobytes() == batch[eid]["estimated_poses"].tobytes(), (threads, eid)
            for kind in ("true", "est"):
                name = f"{eid}.{kind}.tum"
                want = (tmp_path / "batch" / name).read_bytes()
                assert (tmp_path / f"vec{threads}" / name).read_bytes() == want
