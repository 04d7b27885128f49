#!/usr/bin/env python3
"""Sweeps the vehicle–vehicle gain ξ on the thesis' Test 8 and plots a metric against it.

    python3 examples/sweep_xi.py                       # ξ = 0.01 … 0.8, 2000 steps each
    python3 examples/sweep_xi.py --xi 0.05 0.4 --steps 500 --metric min_pair_distance_m
    python3 examples/sweep_xi.py --out sweep.png        # save the plot instead of showing it

Each ξ value is one run of `formation.Simulation` (the CLI's `sweep` does the same in
parallel from the shell). With matplotlib the chosen metric is plotted against ξ; without
it, or with --table, a table of every metric is printed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import formation

HERE = Path(__file__).resolve().parent
TEST08 = HERE.parent / "worlds" / "thesis" / "test08.toml"
SHOWN = ["formation_error_m", "min_pair_distance_m", "min_obstacle_clearance_m", "collisions", "arrived", "trapped"]


def sweep(scenario: Path, xis: list[float], steps: int, seed: int) -> list[dict[str, float]]:
    rows = []
    for xi in xis:
        sim = formation.Simulation.from_file(scenario, seed=seed, overrides={"links.vehicle.xi": xi})
        sim.run(steps)
        rows.append({"xi": xi, **sim.metrics()})
    return rows


def print_table(rows: list[dict[str, float]]) -> None:
    cols = ["xi"] + [c for c in SHOWN if c in rows[0]]
    print("  ".join(f"{c:>24}" for c in cols))
    for r in rows:
        print("  ".join(f"{r[c]:>24.4f}" if isinstance(r[c], float) else f"{r[c]:>24}" for c in cols))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=TEST08)
    ap.add_argument("--xi", type=float, nargs="+", default=[0.01, 0.02, 0.05, 0.1, 0.2, 0.4, 0.8])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--metric", default="formation_error_m")
    ap.add_argument("--out", type=Path, help="save the plot to this file (PNG, PDF, …)")
    ap.add_argument("--table", action="store_true", help="print a table, do not plot")
    args = ap.parse_args(argv)

    rows = sweep(args.scenario, args.xi, args.steps, args.seed)
    if args.metric not in rows[0]:
        print(f"unknown metric {args.metric!r}; choose from {', '.join(k for k in rows[0] if k != 'xi')}", file=sys.stderr)
        return 2
    try:
        if args.table:
            raise ImportError
        import matplotlib

        if args.out:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print_table(rows)
        return 0

    fig, ax = plt.subplots()
    ax.plot([r["xi"] for r in rows], [r[args.metric] for r in rows], marker="o")
    ax.set_xscale("log")
    ax.set_xlabel("vehicle–vehicle ξ")
    ax.set_ylabel(args.metric)
    ax.set_title(f"{args.scenario.name}, {args.steps} steps, seed {args.seed}")
    ax.grid(True, which="both", alpha=0.3)
    if args.out:
        fig.savefig(args.out, dpi=120, bbox_inches="tight")
        print(f"wrote {args.out}")
    else:
        plt.show()
    return 0


if __name__ == "__main__":
    sys.exit(main())
