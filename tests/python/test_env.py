"""VecSimulation (shapes, auto-reset, seeds, errors), the PettingZoo and Gymnasium wrappers of
formation.env (their API checkers, episode ends, clipping, seeds) and the learning example."""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import formation
from formation.env import UNSATURATED_BOUND, GymEnv, ParallelEnv

from conftest import REPO, TEST08

SHORT = {"sim.steps": 200}
ACTION = {"control.mode": "action"}
#: Random forces and sonar noise: trajectories that depend on the seed.
NOISY = {"control.mode": "apf+action", "random.min": -3.0, "random.max": 3.0, "sonar.noise_std": 0.05}


def vec(n_envs: int, seed: int = 0, overrides: dict[str, object] | None = None) -> formation.VecSimulation:
    """Test 8 in action mode, 200 steps an episode, unless ``overrides`` say otherwise."""
    return formation.VecSimulation(str(TEST08), n_envs, seed=seed, overrides={**ACTION, **SHORT, **(overrides or {})})


def rollout(v: formation.VecSimulation, actions: list[np.ndarray], seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Observations and rewards of the steps of ``actions`` after ``reset(seed)``."""
    obs, rewards = [v.reset(seed=seed)], []
    for a in actions:
        o, r, *_ = v.step(a)
        obs.append(o)
        rewards.append(r)
    return np.stack(obs), np.stack(rewards)


# ---- VecSimulation ------------------------------------------------------------------------


def test_vec_shapes_and_dtypes():
    v = vec(3, seed=1)
    n, d = v.n_followers, v.observation_dim
    assert (v.n_envs, n, v.max_steps) == (3, 4, 200) and d > 0
    assert v.action_limit == 40.0  # test08's sim.f_max
    assert len(v.observation_names) == d and len(set(v.observation_names)) == d
    assert all(isinstance(name, str) for name in v.observation_names)
    obs = v.reset(seed=1)
    assert obs.shape == (3, n, d) and obs.dtype == np.float64 and np.isfinite(obs).all()
    obs, reward, terminated, truncated, info = v.step(np.zeros((3, n, 2)))
    assert obs.shape == (3, n, d) and obs.dtype == np.float64 and np.isfinite(obs).all()
    assert reward.shape == (3, n) and reward.dtype == np.float64 and np.isfinite(reward).all()
    assert terminated.shape == truncated.shape == (3,)
    assert terminated.dtype == truncated.dtype == np.bool_
    assert info["final_observation"].shape == (3, n, d) and info["final_observation"].dtype == np.float64
    assert info["episode_steps"].dtype == np.int64 and info["episode_steps"].tolist() == [1, 1, 1]
    # Every call returns new arrays, which a caller may keep.
    obs2, reward2, *_ = v.step(np.zeros((3, n, 2)))
    assert not np.shares_memory(obs, obs2) and not np.shares_memory(reward, reward2)


def test_vec_unsaturated_action_limit():
    assert vec(1, overrides={"sim.f_max": 0.0}).action_limit == math.inf


def test_vec_auto_reset():
    v = vec(2, overrides={"sim.steps": 5})
    first = v.reset(seed=0)
    zeros = np.zeros((2, v.n_followers, 2))
    push = np.full_like(zeros, 10.0)
    for t in range(1, 5):
        obs, _, terminated, truncated, info = v.step(push)
        assert (terminated | truncated).tolist() == [False, False]
        assert info["episode_steps"].tolist() == [t, t]
    obs, _, terminated, truncated, info = v.step(push)
    assert (terminated | truncated).tolist() == [True, True]
    assert info["episode_steps"].tolist() == [5, 5]
    final = info["final_observation"]
    for k in range(2):
        assert not np.array_equal(final[k], obs[k])
    # Test 8 has no noise: the new episode starts where the first one did.
    np.testing.assert_array_equal(obs, first)
    _, _, _, _, info = v.step(zeros)
    assert info["episode_steps"].tolist() == [1, 1]


def test_vec_errors():
    with pytest.raises(ValueError, match="n_envs"):
        formation.VecSimulation(str(TEST08), 0, overrides=ACTION)
    # Sizes no machine holds are refused before anything is allocated.
    with pytest.raises(ValueError, match="n_envs: expected 1 to 65536, got 1000000000000"):
        formation.VecSimulation(str(TEST08), 10**12, overrides=ACTION)
    for threads in (0, 10**5):
        with pytest.raises(ValueError, match="threads: expected 1 to 1024"):
            formation.VecSimulation(str(TEST08), 2, overrides=ACTION, threads=threads)
    v = vec(2)
    n = v.n_followers
    for bad in (np.zeros((2, n)), np.zeros((1, n, 2)), np.zeros((2, n + 1, 2)), np.zeros((2, n, 3))):
        with pytest.raises(ValueError, match="actions"):
            v.step(bad)
    for value in (np.nan, np.inf, -np.inf):
        a = np.zeros((2, n, 2))
        a[1, 0, 1] = value
        with pytest.raises(ValueError, match="actions"):
            v.step(a)


def test_actions_are_refused_under_the_plain_law_and_nothing_moves():
    v = formation.VecSimulation(str(TEST08), 2, overrides={"sim.steps": 50})
    with pytest.raises(ValueError, match="control.mode"):
        v.step(np.zeros((2, v.n_followers, 2)))
    sim = formation.Simulation.from_file(TEST08)
    with pytest.raises(ValueError, match="control.mode"):
        sim.set_actions(np.zeros((sim.n_followers, 2)))
    assert sim.steps_taken == 0


def test_simulation_actions_observations_and_rewards():
    sim = formation.Simulation.from_file(TEST08, overrides={"control.mode": "action", "sim.f_max": 0.0, "sim.v_max": 0.0})
    n = sim.n_followers
    with pytest.raises(ValueError, match=r"actions.*\(4, 2\)"):
        sim.set_actions(np.zeros((n + 1, 2)))
    bad = np.zeros((n, 2))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"\[2, 1\]"):
        sim.set_actions(bad)
    a = np.tile([0.5, -0.25], (n, 1))
    sim.set_actions(a)
    sim.step(10)
    # q̈ = a exactly for holonomic followers under mode "action": v = n a dt.
    np.testing.assert_allclose(sim.velocities[1:], 10 * 0.01 * a, rtol=0, atol=1e-12)
    obs = sim.observation()
    assert obs.shape == (n, len(sim.observation_names)) and np.isfinite(obs).all()
    col = sim.observation_names.index("leader_dx")
    np.testing.assert_array_equal(obs[:, col], sim.leader_position[0] - sim.hp_positions[1:, 0])
    r = sim.rewards()
    assert r.shape == (n,) and np.isfinite(r).all()


def test_vec_seeds():
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-5, 5, (2, 4, 2)) for _ in range(30)]
    a = formation.VecSimulation(str(TEST08), 2, seed=7, overrides={**NOISY, **SHORT})
    b = formation.VecSimulation(str(TEST08), 2, seed=7, overrides={**NOISY, **SHORT}, threads=1)
    obs_a, rew_a = rollout(a, actions, seed=7)
    obs_b, rew_b = rollout(b, actions, seed=7)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    # reset(seed) replays; environment k's seed depends on (seed, k), not on n_envs.
    np.testing.assert_array_equal(rollout(a, actions, seed=7)[0], obs_a)
    one = formation.VecSimulation(str(TEST08), 1, seed=7, overrides={**NOISY, **SHORT})
    np.testing.assert_array_equal(rollout(one, [x[:1] for x in actions], seed=7)[0], obs_a[:, :1])
    assert not np.array_equal(obs_a[:, 0], obs_a[:, 1])
    assert not np.array_equal(rollout(a, actions, seed=8)[0], obs_a)


# ---- ParallelEnv --------------------------------------------------------------------------


def test_parallel_api():
    parallel_api_test(ParallelEnv(TEST08, seed=0, overrides=SHORT), num_cycles=300)


def test_parallel_spaces():
    env = ParallelEnv(TEST08, overrides=SHORT)
    v = vec(1)
    assert env.possible_agents == ["follower_0", "follower_1", "follower_2", "follower_3"]
    assert env.agents == []
    assert env.observation_names == v.observation_names
    for agent in env.possible_agents:
        assert env.action_space(agent) is env.action_space(agent)
        assert env.observation_space(agent).shape == (v.observation_dim,)
        assert env.observation_space(agent).dtype == np.float64
        assert env.action_space(agent).shape == (2,)
        assert env.action_space(agent).high.tolist() == [40.0, 40.0]
        assert env.action_space(agent).low.tolist() == [-40.0, -40.0]
    unsaturated = ParallelEnv(TEST08, overrides={**SHORT, "sim.f_max": 0.0})
    assert unsaturated.action_space("follower_0").high.tolist() == [UNSATURATED_BOUND] * 2


def test_parallel_agents_leave_at_episode_end():
    steps = 20
    env = ParallelEnv(TEST08, seed=3, overrides={"sim.steps": steps})
    observations, infos = env.reset()
    assert env.agents == env.possible_agents and len(env.agents) == 4
    assert set(observations) == set(infos) == set(env.agents)
    force = {a: np.array([5.0, -2.0]) for a in env.agents}
    for _ in range(steps - 1):
        observations, rewards, terminations, truncations, _ = env.step(force)
        assert env.agents == env.possible_agents
        assert set(terminations) == set(truncations) == set(env.agents)
        assert not any(terminations.values()) and not any(truncations.values())
    observations, rewards, terminations, truncations, infos = env.step(force)
    assert env.agents == []
    assert all(truncations.values()) and set(truncations) == set(env.possible_agents)
    assert set(observations) == set(rewards) == set(terminations) == set(infos) == set(env.possible_agents)
    # The final observation, not the auto-reset one of the next episode.
    v = formation.VecSimulation(str(TEST08), 1, overrides={**ACTION, "sim.steps": steps})
    v.reset(seed=3)
    for _ in range(steps):
        *_, info = v.step(np.tile([5.0, -2.0], (1, 4, 1)))
    for i, agent in enumerate(env.possible_agents):
        np.testing.assert_array_equal(observations[agent], info["final_observation"][0, i])
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset()
    assert env.agents == env.possible_agents


def test_parallel_clips_actions():
    # Without saturation in the engine (f_max = 0) only the wrapper's clipping bounds the force.
    overrides = {**SHORT, "sim.f_max": 0.0}
    huge, edge = np.array([1e6, -1e6]), np.array([UNSATURATED_BOUND, -UNSATURATED_BOUND])
    big, bound = ParallelEnv(TEST08, seed=1, overrides=overrides), ParallelEnv(TEST08, seed=1, overrides=overrides)
    big.reset()
    bound.reset()
    for _ in range(10):
        obs_big, rew_big, *_ = big.step(dict.fromkeys(big.agents, huge))
        obs_bound, rew_bound, *_ = bound.step(dict.fromkeys(bound.agents, edge))
    for agent in big.possible_agents:
        np.testing.assert_array_equal(obs_big[agent], obs_bound[agent])
    assert rew_big == rew_bound
    # The test means something: unclipped, the engine moves the followers differently.
    v = vec(1, overrides={"sim.f_max": 0.0})
    n = v.n_followers
    unclipped = rollout(v, [np.tile(huge, (1, n, 1))] * 10, seed=1)[0]
    clipped = rollout(v, [np.tile(edge, (1, n, 1))] * 10, seed=1)[0]
    assert not np.array_equal(unclipped, clipped)


def test_parallel_seeds():
    def trajectory(env: ParallelEnv, seed: int | None) -> np.ndarray:
        """Every agent's observation and reward (appended as a column) after each step."""
        observations, _ = env.reset(seed=seed)
        rewards = dict.fromkeys(observations, 0.0)
        rng = np.random.default_rng(11)
        out = []
        for _ in range(30):
            out.append([np.append(observations[a], rewards[a]) for a in env.possible_agents])
            observations, rewards, *_ = env.step({a: rng.uniform(-5, 5, 2) for a in env.agents})
        return np.array(out)

    a = ParallelEnv(TEST08, seed=5, overrides={**NOISY, **SHORT})
    b = ParallelEnv(TEST08, seed=5, overrides={**NOISY, **SHORT})
    first = trajectory(a, None)
    np.testing.assert_array_equal(trajectory(b, None), first)
    # reset(seed=5) replays the constructor's seed 5; resets without a seed that follow
    # equal seeded resets replay too; another seed differs.
    np.testing.assert_array_equal(trajectory(a, 5), first)
    b.reset(seed=5)
    np.testing.assert_array_equal(trajectory(a, None), trajectory(b, None))
    assert not np.array_equal(trajectory(a, 6), first)


def test_parallel_bad_actions():
    env = ParallelEnv(TEST08, overrides=SHORT)
    env.reset(seed=0)
    actions = {a: np.zeros(2) for a in env.agents}
    with pytest.raises(ValueError, match="actions"):
        env.step({**actions, "follower_0": np.zeros(3)})
    with pytest.raises(ValueError, match="actions"):
        env.step({**actions, "follower_0": np.array([np.nan, 0.0])})
    with pytest.raises(ValueError, match="missing"):
        env.step({a: actions[a] for a in env.agents[1:]})
    with pytest.raises(ValueError, match="control.mode"):
        ParallelEnv(TEST08, overrides={"control.mode": "apf"})
    with pytest.raises(ValueError, match="render_mode"):
        ParallelEnv(TEST08, render_mode="human")


def test_wrappers_refuse_files_that_never_end(tmp_path: Path):
    # The wrappers read the scenario's control.mode before the engine loads it: a pipe or a
    # device must not hang that read. In a child process, so that a hang fails the test.
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    for path in (fifo, Path("/dev/zero")):
        code = f"from formation.env import GymEnv\ntry:\n    GymEnv({str(path)!r})\nexcept OSError as e:\n    print(e)\n"
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        assert "not a regular file" in run.stdout, run.stdout


# ---- GymEnv -------------------------------------------------------------------------------


# What the requested spaces imply: unbounded observations, actions in newtons rather than
# [-1, 1], and no registered spec to re-make the environment from.
@pytest.mark.filterwarnings("ignore:.*(infinity|normalized space|not having a spec).*:UserWarning")
def test_gym_check_env():
    env = GymEnv(TEST08, overrides=SHORT)
    check_env(env.unwrapped)


def test_gym_matches_vec():
    steps = 15
    env = GymEnv(TEST08, seed=2, overrides={"control.mode": "apf+action", "sim.steps": steps})
    v = formation.VecSimulation(str(TEST08), 1, overrides={"control.mode": "apf+action", "sim.steps": steps})
    n, d = v.n_followers, v.observation_dim
    assert env.observation_space.shape == (n * d,) and env.action_space.shape == (n * 2,)
    obs, info = env.reset()
    np.testing.assert_array_equal(obs, v.reset(seed=2).reshape(-1))
    rng = np.random.default_rng(0)
    for t in range(steps):
        action = rng.uniform(-3, 3, n * 2)
        obs, reward, terminated, truncated, info = env.step(action)
        vobs, vreward, _, _, vinfo = v.step(action.reshape(1, n, 2))
        assert reward == vreward[0].mean()
        np.testing.assert_array_equal(info["follower_rewards"], vreward[0])
        assert not terminated and truncated == (t == steps - 1)
        expected = vinfo["final_observation"] if truncated else vobs
        np.testing.assert_array_equal(obs, expected.reshape(-1))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(n * 2))
    env.reset()
    with pytest.raises(ValueError, match="actions"):
        env.step(np.zeros(n * 2 + 1))
    with pytest.raises(ValueError, match="actions"):
        env.step(np.full(n * 2, np.inf))


def test_gym_seeds():
    rng = np.random.default_rng(3)
    actions = [rng.uniform(-5, 5, 8) for _ in range(20)]

    def trajectory(env: GymEnv, seed: int | None) -> np.ndarray:
        out = [env.reset(seed=seed)[0]]
        out += [env.step(a)[0] for a in actions]
        return np.stack(out)

    a, b = GymEnv(TEST08, seed=4, overrides={**NOISY, **SHORT}), GymEnv(TEST08, seed=4, overrides={**NOISY, **SHORT})
    np.testing.assert_array_equal(trajectory(a, None), trajectory(b, None))
    np.testing.assert_array_equal(trajectory(a, 9), trajectory(b, 9))
    assert not np.array_equal(trajectory(a, 9), trajectory(a, 10))


# ---- The learning example -----------------------------------------------------------------


def test_learn_example_quick(tmp_path: Path):
    spec = importlib.util.spec_from_file_location("learn_formation", REPO / "examples" / "learn_formation.py")
    assert spec is not None and spec.loader is not None
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    png = tmp_path / "curve.png"
    assert example.main(["--quick", "--out", str(png)]) == 0
    assert png.stat().st_size > 0
