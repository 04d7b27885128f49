"""Reinforcement-learning environments: PettingZoo and Gymnasium wrappers of ``VecSimulation``.

The followers of one simulation (a ``formation.VecSimulation`` of one environment) act with
a control force each; the leader is not an agent. This module needs ``pip install
pettingzoo gymnasium``; ``import formation`` does not import it::

    from formation.env import GymEnv, ParallelEnv

    env = ParallelEnv("worlds/thesis/test08.toml", seed=1, overrides={"sim.steps": 500})
    observations, infos = env.reset()
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

    env = GymEnv("worlds/thesis/test08.toml", seed=1)   # one policy drives every follower
    obs, info = env.reset()
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

* ``ParallelEnv``: a PettingZoo ``ParallelEnv``, one agent a follower, ``"follower_0"``,
  ``"follower_1"``, … in the engine's follower order. An agent observes float64
  ``(observation_dim,)`` (``env.observation_names`` names the columns) and acts with a
  force ``(2,)`` (N); its reward is the engine's reward for that follower.
* ``GymEnv``: a ``gymnasium.Env``: the followers' observations one after the other, float64
  ``(n_followers * observation_dim,)``, and their forces, ``(n_followers * 2,)``; the reward
  is the mean of the followers' rewards, each follower's is in ``info["follower_rewards"]``.

Actions. With ``control.mode = "action"`` (the wrappers' default) the force is the whole
control law; with ``"apf+action"`` it is added to the potential-field law, so that a zero
action is the plain APF law. Give ``control.mode`` in ``overrides``, or in the scenario's
``[control]`` table; any other mode is a ``ValueError``. Actions are clipped to the action
space, ``[-L, L]`` a component, L being the engine's saturation ``sim.f_max``, or
:data:`UNSATURATED_BOUND` when ``sim.f_max = 0`` (no saturation). Actions of the wrong shape,
NaN or infinite ones raise ``ValueError``.

Episodes. Every follower ends at once: truncated after ``sim.steps`` steps, or terminated by
the engine. The last step returns the episode's final observation, ``ParallelEnv.agents``
becomes empty, and ``step`` raises ``RuntimeError`` until the next ``reset``.

Seeds, as in Gymnasium: ``reset(seed=s)`` starts the episode of seed s (the one that
``VecSimulation(path, 1).reset(seed=s)`` starts); a ``reset()`` without a seed draws its
episode's seed from a generator seeded by the last seed given (fresh entropy if none was),
so a seeded reset replays everything after it. The constructor's ``seed`` is that of the
first reset, unless that reset gives its own.
"""

from __future__ import annotations

import math
import os
import stat
import tomllib
from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv as _PettingZooParallelEnv

from formation._formation import VecSimulation

__all__ = ["ACTION_MODES", "UNSATURATED_BOUND", "GymEnv", "ParallelEnv"]

#: The ``control.mode`` values that take actions.
ACTION_MODES = ("action", "apf+action")
#: The action bound (N) when the engine does not saturate (``sim.f_max = 0``): the default f_max.
UNSATURATED_BOUND = 40.0

# The most bytes a scenario file may have (the engine's own bound on input files).
_MAX_INPUT_BYTES = 1 << 30

_Float64Array = npt.NDArray[np.float64]
_NOT_RUNNING = "step() before reset() or after the episode ended: call reset()"


def _scenario_mode(path: str) -> Any:
    """``control.mode`` of the scenario file, ``None`` when absent or the file does not read
    (then ``VecSimulation`` says what is wrong with it)."""
    try:
        # A regular file of a readable size only: a pipe or a device would never end.
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_size > _MAX_INPUT_BYTES:
            return None
        with open(path, "rb") as f:
            control = tomllib.load(f).get("control")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None
    return control.get("mode") if isinstance(control, dict) else None


def _action_overrides(path: str, overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    """``overrides`` with an action-taking ``control.mode``: theirs, else the scenario's,
    else ``"action"``."""
    out = dict(overrides or {})
    if "control.mode" not in out:
        mode = _scenario_mode(path)
        out["control.mode"] = mode if mode in ACTION_MODES else "action"
    elif out["control.mode"] not in ACTION_MODES:
        raise ValueError(f"overrides['control.mode']: expected one of {ACTION_MODES}, got {out['control.mode']!r}")
    return out


def _check_render_mode(render_mode: str | None) -> None:
    if render_mode is not None:
        raise ValueError(f"render_mode: no render modes are supported, got {render_mode!r}")


class _Episode:
    """The one-environment ``VecSimulation`` under both wrappers: seeds, clipping, the end of
    an episode."""

    def __init__(self, scenario: str | os.PathLike[str], seed: int | None, overrides: Mapping[str, Any] | None):
        path = os.fspath(scenario)
        self.vec = VecSimulation(path, 1, overrides=_action_overrides(path, overrides))
        limit = float(self.vec.action_limit)
        self.bound = limit if math.isfinite(limit) else UNSATURATED_BOUND
        self._first_seed = seed
        self._running = False

    def seed_of_reset(self, seed: int | None) -> int | None:
        """The seed a reset was given, or the constructor's on the first reset."""
        seed = self._first_seed if seed is None else seed
        self._first_seed = None
        return seed

    def reset(self, seed: int | None, rng: np.random.Generator) -> _Float64Array:
        """Starts an episode of ``seed``, or of one drawn from ``rng``: ``(n_followers, dim)``."""
        episode_seed = int(rng.integers(2**63)) if seed is None else seed
        self._running = True
        return self.vec.reset(seed=episode_seed)[0]

    def step(self, forces: _Float64Array) -> tuple[_Float64Array, _Float64Array, bool, bool]:
        """One step with ``(n_followers, 2)`` forces: observations (the final ones when the
        episode ends here), rewards, terminated, truncated."""
        if not self._running:
            raise RuntimeError(_NOT_RUNNING)
        if not np.all(np.isfinite(forces)):
            raise ValueError("actions: NaN or infinite values")
        clipped = np.clip(forces, -self.bound, self.bound)[np.newaxis]
        obs, reward, terminated, truncated, info = self.vec.step(clipped)
        if terminated[0] or truncated[0]:
            self._running = False
            obs = info["final_observation"]  # obs is already the next episode's start
        return obs[0], reward[0], bool(terminated[0]), bool(truncated[0])


class ParallelEnv(_PettingZooParallelEnv[str, _Float64Array, _Float64Array]):
    """A PettingZoo ``ParallelEnv`` of ``scenario``, one agent a follower (see the module doc).

    ``seed`` seeds the first reset; ``overrides`` maps dotted scenario keys to values, as
    for ``Simulation.from_file``; ``render_mode`` must be ``None``.
    """

    metadata = {"name": "formation_v0", "render_modes": []}

    def __init__(
        self,
        scenario: str | os.PathLike[str],
        *,
        seed: int | None = None,
        overrides: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ):
        _check_render_mode(render_mode)
        self.render_mode = render_mode
        self._episode = _Episode(scenario, seed, overrides)
        vec = self._episode.vec
        self.observation_names: list[str] = list(vec.observation_names)
        self.possible_agents = [f"follower_{i}" for i in range(vec.n_followers)]
        self.agents: list[str] = []
        bound = self._episode.bound
        self.observation_spaces = {
            a: spaces.Box(-np.inf, np.inf, (vec.observation_dim,), np.float64) for a in self.possible_agents
        }
        self.action_spaces = {a: spaces.Box(-bound, bound, (2,), np.float64) for a in self.possible_agents}
        self._rng: np.random.Generator | None = None

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, _Float64Array], dict[str, dict[str, Any]]]:
        """Starts an episode: every follower is an agent again. ``options`` is unused."""
        seed = self._episode.seed_of_reset(seed)
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        obs = self._episode.reset(seed, self._rng)
        self.agents = list(self.possible_agents)
        return dict(zip(self.agents, obs, strict=True)), {a: {} for a in self.agents}

    def step(self, actions: Mapping[str, npt.ArrayLike]) -> tuple[
        dict[str, _Float64Array],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Steps every follower with its force in ``actions`` (one entry per agent)."""
        if not self.agents:
            raise RuntimeError(_NOT_RUNNING)
        if set(actions) != set(self.agents):
            missing, unknown = sorted(set(self.agents) - set(actions)), sorted(set(actions) - set(self.agents))
            raise ValueError(f"actions: one per agent; missing {missing}, not agents {unknown}")
        forces = [np.asarray(actions[agent], dtype=np.float64) for agent in self.agents]
        for agent, force in zip(self.agents, forces, strict=True):
            if force.shape != (2,):
                raise ValueError(f"actions[{agent!r}]: expected shape (2,), got {force.shape}")
        obs, reward, terminated, truncated = self._episode.step(np.stack(forces))
        agents = self.agents
        if terminated or truncated:
            self.agents = []
        return (
            dict(zip(agents, obs, strict=True)),
            {a: float(r) for a, r in zip(agents, reward, strict=True)},
            dict.fromkeys(agents, terminated),
            dict.fromkeys(agents, truncated),
            {a: {} for a in agents},
        )


class GymEnv(gymnasium.Env[_Float64Array, _Float64Array]):
    """A ``gymnasium.Env`` of ``scenario`` where one policy drives every follower (see the
    module doc). Arguments as for :class:`ParallelEnv`."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: str | os.PathLike[str],
        *,
        seed: int | None = None,
        overrides: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ):
        _check_render_mode(render_mode)
        self.render_mode = render_mode
        self._episode = _Episode(scenario, seed, overrides)
        vec = self._episode.vec
        self.n_followers: int = vec.n_followers
        self.observation_names: list[str] = list(vec.observation_names)
        bound = self._episode.bound
        self.observation_space = spaces.Box(-np.inf, np.inf, (vec.n_followers * vec.observation_dim,), np.float64)
        self.action_space = spaces.Box(-bound, bound, (vec.n_followers * 2,), np.float64)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[_Float64Array, dict[str, Any]]:
        """Starts an episode. ``options`` is unused."""
        seed = self._episode.seed_of_reset(seed)
        super().reset(seed=seed)
        return self._episode.reset(seed, self.np_random).reshape(-1), {}

    def step(self, action: npt.ArrayLike) -> tuple[_Float64Array, float, bool, bool, dict[str, Any]]:
        """One step with the followers' forces, ``(n_followers * 2,)``: follower i's is
        ``action[2 i : 2 i + 2]``."""
        forces = np.asarray(action, dtype=np.float64)
        if forces.shape != self.action_space.shape:
            raise ValueError(f"actions: expected shape {self.action_space.shape}, got {forces.shape}")
        obs, reward, terminated, truncated = self._episode.step(forces.reshape(self.n_followers, 2))
        return obs.reshape(-1), float(reward.mean()), terminated, truncated, {"follower_rewards": reward}
