#!/usr/bin/env python3
"""Learns a correction to the potential-field law on Test 8 with the cross-entropy method (numpy only).

    python3 examples/learn_formation.py                     # 40 iterations of 64 episodes, 500 steps each
    python3 examples/learn_formation.py --iterations 80 --population 32 --envs 128
    python3 examples/learn_formation.py --quick --out /tmp/curve.png    # a 2-iteration smoke test

The policy is linear and shared by every follower: force = W z + b, z being the follower's
observation standardised by the mean and spread it has under the plain law. The scenario
runs in `control.mode = "apf+action"`, where that force is added to the potential-field
law, so W = 0, b = 0 is exactly the APF law: its mean episode return is the baseline,
printed first and drawn as a horizontal line.

An iteration samples `--population` parameter vectors around the current mean (candidate 0
is the mean itself, so each iteration also measures the policy being learned), runs every
candidate for one episode on `--envs / --population` environments of one
`formation.VecSimulation`, and moves the mean and spread to those of the best quarter. A
return is the sum over an episode of the followers' mean reward. Every evaluation resets
with the same `--seed`, so environment k replays the same episode at every iteration (on
Test 8, which has no noise, every environment runs the same one).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import formation

HERE = Path(__file__).resolve().parent
TEST08 = HERE.parent / "worlds" / "thesis" / "test08.toml"
CURVE = HERE.parent / "docs" / "learning_curve.png"
ELITE_FRACTION = 0.25
#: Added to the elites' spread, as a fraction of --sigma, so that the search never stops.
SIGMA_FLOOR = 0.05


class LinearPolicy:
    """force = W z + b for every follower, z = (observation − mean) / std; one parameter
    vector θ = (W row by row, b) a candidate."""

    def __init__(self, mean: np.ndarray, std: np.ndarray, bound: float):
        self.mean, self.std, self.bound = mean, std, bound
        self.size = 2 * len(mean) + 2

    def forces(self, thetas: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Forces (n_envs, n_followers, 2) for observations (n_envs, n_followers, dim), env k
        driven by parameters thetas[k]."""
        d = len(self.mean)
        w, b = thetas[:, : 2 * d].reshape(-1, 2, d), thetas[:, 2 * d :]
        z = (obs - self.mean) / self.std
        return np.clip(np.einsum("kij,knj->kni", w, z) + b[:, np.newaxis, :], -self.bound, self.bound)


def episode_returns(
    vec: formation.VecSimulation,
    forces: Callable[[np.ndarray], np.ndarray],
    seed: int,
    seen: list[np.ndarray] | None = None,
) -> np.ndarray:
    """Each environment's return over its first episode after ``reset(seed)`` under
    ``forces(obs)``; with ``seen``, each step's observations of the environments still in
    their first episode (k, n_followers, dim) are appended to it."""
    obs = vec.reset(seed=seed)
    returns = np.zeros(vec.n_envs)
    running = np.ones(vec.n_envs, dtype=bool)
    while running.any():
        if seen is not None:
            seen.append(obs[running])
        obs, reward, terminated, truncated, _ = vec.step(forces(obs))
        returns += np.where(running, reward.mean(axis=1), 0.0)
        running &= ~(terminated | truncated)
    return returns


def cross_entropy(
    vec: formation.VecSimulation, policy: LinearPolicy, args: argparse.Namespace, rng: np.random.Generator
) -> tuple[list[float], list[float]]:
    """Runs the iterations; returns the mean policy's and the population's mean return of each."""
    per = vec.n_envs // args.population
    n_elite = max(2, round(ELITE_FRACTION * args.population))
    mu, sigma = np.zeros(policy.size), np.full(policy.size, args.sigma)
    learned, population = [], []
    for it in range(1, args.iterations + 1):
        start = time.perf_counter()
        thetas = mu + sigma * rng.standard_normal((args.population, policy.size))
        thetas[0] = mu
        envs = np.repeat(thetas, per, axis=0)
        returns = episode_returns(vec, lambda obs: policy.forces(envs, obs), args.seed)
        scores = returns.reshape(args.population, per).mean(axis=1)
        elite = thetas[np.argsort(scores)[-n_elite:]]
        mu, sigma = elite.mean(axis=0), elite.std(axis=0) + SIGMA_FLOOR * args.sigma
        learned.append(float(scores[0]))
        population.append(float(scores.mean()))
        print(
            f"iteration {it:3d}  mean policy {scores[0]:11.4f}  population {scores.mean():11.4f}  "
            f"best {scores.max():11.4f}  sigma {sigma.mean():.3f}  ({time.perf_counter() - start:.1f} s)"
        )
    return learned, population


def plot(out: Path, learned: list[float], population: list[float], baseline: float, title: str) -> None:
    """Writes the learning curve: the returns per iteration and the APF baseline."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    its = np.arange(1, len(learned) + 1)
    ax.plot(its, learned, marker="o", label="mean policy")
    ax.plot(its, population, color="0.6", label="population mean")
    ax.axhline(baseline, color="red", linestyle="--", label="APF law (W = 0, b = 0)")
    ax.set_xlabel("iteration")
    ax.set_ylabel("mean episode return")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {out}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=TEST08)
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--population", type=int, default=16, help="candidates an iteration")
    ap.add_argument("--envs", type=int, default=64, help="environments, a multiple of --population")
    ap.add_argument("--steps", type=int, default=500, help="steps an episode (sim.steps)")
    ap.add_argument("--sigma", type=float, default=1.0, help="initial spread (N per standard deviation of z)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=CURVE, help="the learning curve (PNG)")
    ap.add_argument("--quick", action="store_true", help="2 tiny iterations: a smoke test")
    args = ap.parse_args(argv)
    if args.quick:
        args.iterations, args.population, args.envs, args.steps = 2, 4, 8, 30
    if args.population < 2 or args.envs < args.population or args.envs % args.population:
        ap.error("--envs must be a positive multiple of --population, and --population >= 2")

    vec = formation.VecSimulation(
        str(args.scenario),
        args.envs,
        seed=args.seed,
        overrides={"control.mode": "apf+action", "sim.steps": args.steps},
    )
    bound = vec.action_limit if np.isfinite(vec.action_limit) else 40.0
    seen: list[np.ndarray] = []
    baseline = float(episode_returns(vec, lambda obs: np.zeros((*obs.shape[:2], 2)), args.seed, seen).mean())
    z = np.concatenate(seen).reshape(-1, vec.observation_dim)
    std = z.std(axis=0)
    policy = LinearPolicy(z.mean(axis=0), np.where(std > 1e-9, std, 1.0), bound)
    print(
        f"{args.scenario.name}: {vec.n_envs} environments × {vec.n_followers} followers, {args.steps} steps, "
        f"{policy.size} parameters; APF baseline return {baseline:.4f}"
    )

    learned, population = cross_entropy(vec, policy, args, np.random.default_rng(args.seed))
    gain = learned[-1] - baseline
    print(f"mean policy {learned[-1]:.4f} against the APF law's {baseline:.4f} ({gain:+.4f})")
    try:
        plot(args.out, learned, population, baseline, f"{args.scenario.name}: cross-entropy, linear policy")
    except ImportError:
        print("matplotlib is not installed: no learning curve drawn (pip install matplotlib)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
