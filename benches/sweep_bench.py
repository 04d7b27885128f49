#!/usr/bin/env python3
"""Sweep throughput (issue 8): runs of Test 8 per second through `formation-cli sweep` on
T cores against a plain Python loop over the binding (and `formation.sweep` on a spawned
process pool of T workers).

    cargo build --release -p formation-cli && pip install --no-build-isolation .
    python3 benches/sweep_bench.py                     # 200 runs of 5 000 steps, 2 cores
    python3 benches/sweep_bench.py --runs 1000         # the issue's full 1 000 runs
    python3 benches/sweep_bench.py --runs 100 --threads 4 --skip-pool

Every run is Test 8 (worlds/thesis/test08.toml: leader + 4 followers, sonar, goal) for
`--steps` steps with seed 1 + k, k = 0 … runs − 1. The figures are wall-clock times of the
whole thing (process start, world loads, CSV) and the time 1 000 runs would take at that
rate, so a shorter measurement is extrapolated linearly. Not a CI test: no thresholds.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
TEST08 = REPO / "worlds" / "thesis" / "test08.toml"


def cpu_seconds() -> float:
    """CPU time (user + system) of this process and its reaped children so far."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def report(name: str, runs: int, timed: tuple[float, float]) -> None:
    seconds, cpu = timed
    rate = runs / seconds
    print(
        f"{name:<42} {runs:>5} runs in {seconds:7.2f} s wall, {cpu:7.2f} s CPU  "
        f"{rate:7.2f} runs/s  (1 000 runs: {1000 / rate:6.1f} s)"
    )


def timed(f: Any, *args: Any) -> tuple[float, float]:
    """(wall, CPU) seconds of f(*args)."""
    wall, cpu = time.perf_counter(), cpu_seconds()
    f(*args)
    return time.perf_counter() - wall, cpu_seconds() - cpu


def bench_cli(cli: Path, runs: int, steps: int, threads: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "sweep.csv"
        cmd = [str(cli), "sweep", str(TEST08), "--seeds", str(runs), "--steps", str(steps)]
        cmd += ["--threads", str(threads), "--out", str(out)]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        rows = out.read_text().count("\n") - 1
        if rows != runs:
            sys.exit(f"the CLI wrote {rows} rows, not {runs}")


def bench_loop(runs: int, steps: int) -> None:
    import formation

    for k in range(runs):
        sim = formation.Simulation.from_file(TEST08, seed=1 + k, overrides={"sim.steps": steps})
        sim.run(steps)
        sim.metrics()


def bench_pool(runs: int, steps: int, workers: int) -> None:
    import formation

    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as ex:
        rows = formation.sweep(TEST08, seeds=runs, steps=steps, executor=ex, frame=False)
    if len(rows) != runs or any(r["error"] for r in rows):
        sys.exit("formation.sweep on the pool failed")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="runs to time (default 200; the issue asks about 1000)")
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--threads", type=int, default=2, help="CLI pool size and process-pool workers")
    ap.add_argument("--cli", type=Path, default=REPO / "target" / "release" / "formation-cli")
    ap.add_argument("--skip-pool", action="store_true", help="leave out formation.sweep on a process pool")
    args = ap.parse_args()
    if not args.cli.exists():
        found = shutil.which("formation-cli")
        if not found:
            sys.exit(f"{args.cli}: not built (cargo build --release -p formation-cli)")
        args.cli = Path(found)

    print(
        f"# Test 8, {args.steps} steps a run; {platform.machine()}, {os.cpu_count()} cores seen, "
        f"load average {os.getloadavg()[0]:.2f}"
    )
    n, steps, t = args.runs, args.steps, args.threads
    report(f"formation-cli sweep --threads {t}", n, timed(bench_cli, args.cli, n, steps, t))
    report("Python loop over formation.Simulation", n, timed(bench_loop, n, steps))
    if not args.skip_pool:
        report(f"formation.sweep, spawn ProcessPool({t})", n, timed(bench_pool, n, steps, t))
    return 0


if __name__ == "__main__":
    sys.exit(main())
