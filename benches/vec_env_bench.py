#!/usr/bin/env python3
"""Environment steps per second of `formation.VecSimulation` against a Python loop over
`formation.Simulation` (and, with --vmas, VMAS's "flocking" scenario on the CPU).

    pip install --no-build-isolation .
    python3 benches/vec_env_bench.py                        # n_envs 1, 64, 256, 1024
    python3 benches/vec_env_bench.py --envs 1 64 --seconds 0.5 --repeats 3
    python3 benches/vec_env_bench.py --vmas                 # also VMAS, when `import vmas` works

Two scenarios, both in `control.mode = "action"` with uniform random forces in the action
box: Test 8 (worlds/thesis/test08.toml, 4 followers) and Test 8's world and parameters
with a 32-follower hex team placed by `[team]` (a TOML written to a temporary folder). An
env-step is one environment advancing one step with its actions in and its observations and
rewards out: for `VecSimulation`, one `step(actions)` of n_envs environments counts n_envs;
the loop does, for every `Simulation`, `set_actions`, `step`, `observation` and `rewards`.
VMAS's closest scenario is "flocking" (agents with lidar among obstacles, kept together near
a target), with as many agents as followers. Episodes are made longer than the measurement,
so no environment resets while it is timed.

Each figure is the median of --repeats timings of about --seconds each, after one warm-up
step; actions come from a bank of 16 random arrays drawn beforehand. Not a CI test: no
thresholds.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import formation

REPO = Path(__file__).resolve().parents[1]
TEST08 = REPO / "worlds" / "thesis" / "test08.toml"
#: Longer than any measurement: no episode ends while it is timed.
EPISODE = {"control.mode": "action", "sim.steps": 10**9}
BANK = 16


def cpu() -> str:
    """The CPU model and whether it has AVX-512F and AVX2 (from /proc/cpuinfo)."""
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return f"{platform.processor() or platform.machine()} (no /proc/cpuinfo)"
    fields = dict(line.split(":", 1) for line in info.splitlines() if ":" in line)
    fields = {k.strip(): v.strip() for k, v in fields.items()}
    flags = set(fields.get("flags", "").split())
    vectors = ", ".join(f"{f} {'yes' if f in flags else 'no'}" for f in ("avx512f", "avx2"))
    return f"{fields.get('model name', platform.machine())} ({vectors})"


def team_scenario(folder: Path, followers: int) -> Path:
    """Test 8's world and parameters (the scenario defaults) with a hex team of ``followers``
    around a leader at (6, 10) m, left of the obstacles."""
    path = folder / f"team{followers}.toml"
    path.write_text(
        f"[world]\nmap = {json.dumps(str(TEST08.with_name('test08.png')))}\nresolution = 0.1\n\n"
        "[leader]\npath = [[20.0, 10.0], [36.0, 10.0]]\n\n"
        f'[team]\nleader = [6.0, 10.0]\nfollowers = {followers}\nlayout = "hex"\nspacing = 1.2\n\n'
        '[physics]\ncontacts = "none"\n'
    )
    return path


def rate(step: Callable[[], object], n_envs: int, seconds: float, repeats: int) -> float:
    """Median env-steps per second of ``step`` (which advances ``n_envs`` environments)."""
    step()
    rates = []
    for _ in range(repeats):
        n, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds or n < 3:
            step()
            n += 1
        rates.append(n * n_envs / elapsed)
    return statistics.median(rates)


def action_bank(rng: np.random.Generator, shape: tuple[int, ...], bound: float) -> itertools.cycle[np.ndarray]:
    return itertools.cycle([rng.uniform(-bound, bound, shape) for _ in range(BANK)])


def vec_stepper(path: Path, n_envs: int, threads: int | None, rng: np.random.Generator) -> Callable[[], object]:
    vec = formation.VecSimulation(str(path), n_envs, seed=1, overrides=EPISODE, threads=threads)
    vec.reset(seed=1)
    bound = vec.action_limit if np.isfinite(vec.action_limit) else 40.0
    bank = action_bank(rng, (n_envs, vec.n_followers, 2), bound)
    return lambda: vec.step(next(bank))


def loop_stepper(path: Path, n_envs: int, rng: np.random.Generator) -> Callable[[], object]:
    sims = [formation.Simulation.from_file(path, seed=1 + k, overrides=EPISODE) for k in range(n_envs)]
    bank = action_bank(rng, (n_envs, sims[0].n_followers, 2), 40.0)

    def step() -> None:
        for sim, actions in zip(sims, next(bank)):
            sim.set_actions(actions)
            sim.step()
            sim.observation()
            sim.rewards()

    return step


def vmas_stepper(n_envs: int, n_agents: int) -> Callable[[], object]:
    import vmas

    env = vmas.make_env("flocking", num_envs=n_envs, device="cpu", continuous_actions=True, seed=1, n_agents=n_agents)
    env.reset()
    bank = itertools.cycle([env.get_random_actions() for _ in range(BANK)])
    return lambda: env.step(next(bank))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, nargs="+", default=[1, 64, 256, 1024], help="n_envs values")
    ap.add_argument("--followers", type=int, default=32, help="team size of the second scenario")
    ap.add_argument("--seconds", type=float, default=1.0, help="length of one timing")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, help="VecSimulation threads (default: the engine's)")
    ap.add_argument("--vmas", action="store_true", help="also time VMAS's flocking scenario on the CPU")
    args = ap.parse_args()

    with_vmas = args.vmas
    if with_vmas:
        try:
            import vmas  # noqa: F401
        except ImportError:
            print("# vmas is not importable: its column is left out (pip install vmas)")
            with_vmas = False

    print(f"# {cpu()}; {os.cpu_count()} cores seen, load average {os.getloadavg()[0]:.2f}")
    print(f"# formation {formation.__version__}, Python {platform.python_version()}, numpy {np.__version__}")
    print(f"# median env-steps/s of {args.repeats} timings of {args.seconds} s; threads: {args.threads or 'default'}")
    header = f"{'scenario':<22} {'followers':>9} {'n_envs':>7} {'VecSimulation':>14} {'Python loop':>12} {'ratio':>7}"
    print(header + (f" {'VMAS flocking':>14}" if with_vmas else ""))
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        team = team_scenario(Path(tmp), args.followers)
        for name, path in [("test08", TEST08), (f"test08 world, hex {args.followers}", team)]:
            followers = formation.Simulation.from_file(path, overrides=EPISODE).n_followers
            for n_envs in args.envs:
                vec = rate(vec_stepper(path, n_envs, args.threads, rng), n_envs, args.seconds, args.repeats)
                loop = rate(loop_stepper(path, n_envs, rng), n_envs, args.seconds, args.repeats)
                row = f"{name:<22} {followers:>9} {n_envs:>7} {vec:>14.0f} {loop:>12.0f} {vec / loop:>6.1f}×"
                if with_vmas:
                    row += f" {rate(vmas_stepper(n_envs, followers), n_envs, args.seconds, args.repeats):>14.0f}"
                print(row, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
