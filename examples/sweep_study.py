#!/usr/bin/env python3
"""The study the thesis could not do: how often the team gets through a trap, and how often
robots collide, over the vehicle–vehicle gain ξ × the damping κ, several seeds a cell.

    python3 examples/sweep_study.py                          # worlds/traps/cup.toml, 5 × 5 × 2
    python3 examples/sweep_study.py --scenario worlds/thesis/test08.toml --steps 3000
    python3 examples/sweep_study.py --set tracking.mode=off  # the trap without its escape
    python3 examples/sweep_study.py --workers 2              # a spawned process pool
    python3 examples/sweep_study.py --dask tcp://scheduler:8786   # a dask cluster

Writes the rows of `formation.sweep` (the columns of `formation-cli sweep`) to a CSV and two
heat maps (mean `arrived_fraction`, mean `collisions` over the seeds of each cell) to a PNG:
with matplotlib when it is installed, else a plain image drawn with NumPy and `formation.png`
(cells as blocks, low = dark blue, high = yellow; the axes are printed instead of drawn).

The same sweep from the shell:

    formation-cli sweep worlds/traps/cup.toml --set links.vehicle.xi=0.02,0.05,0.1,0.2,0.4 \\
        --set sim.kappa=1,1.5,2,3,4 --seeds 2 --out study.csv
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any

import numpy as np

import formation
from formation.png import write_png

REPO = Path(__file__).resolve().parents[1]
TRAP = REPO / "worlds" / "traps" / "cup.toml"
DEFAULT = TRAP if TRAP.exists() else REPO / "worlds" / "thesis" / "test08.toml"
SHOWN = ("arrived_fraction", "collisions")


def parse_set(kv: str) -> tuple[str, Any]:
    """`KEY=VALUE` with VALUE read as an int, a float or else a string."""
    key, sep, text = kv.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"{kv}: expected KEY=VALUE")
    for kind in (int, float):
        try:
            return key, kind(text)
        except ValueError:
            pass
    return key, text


def cell_means(rows: list[dict[str, Any]], xis: list[float], kappas: list[float], metric: str) -> np.ndarray:
    """(len(kappas), len(xis)) means over the seeds; NaN where every run failed or the
    metric is absent (no [goal] for arrived_fraction)."""
    out = np.full((len(kappas), len(xis)), np.nan)
    for i, kappa in enumerate(kappas):
        for j, xi in enumerate(xis):
            vals = [
                r[metric]
                for r in rows
                if r["links.vehicle.xi"] == xi and r["sim.kappa"] == kappa and r[metric] is not None
            ]
            if vals:
                out[i, j] = float(np.mean(vals))
    return out


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)


def plot_matplotlib(path: Path, maps: dict[str, np.ndarray], xis: list[float], kappas: list[float], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(maps), figsize=(5.5 * len(maps), 4.5), constrained_layout=True)
    for ax, (name, m) in zip(np.atleast_1d(axes), maps.items()):
        im = ax.imshow(m, origin="lower", cmap="viridis", aspect="auto")
        ax.set_xticks(range(len(xis)), [f"{x:g}" for x in xis])
        ax.set_yticks(range(len(kappas)), [f"{k:g}" for k in kappas])
        ax.set_xlabel("vehicle–vehicle ξ")
        ax.set_ylabel("damping κ")
        ax.set_title(name)
        for (i, j), v in np.ndenumerate(m):
            ax.text(j, i, "–" if np.isnan(v) else f"{v:.2g}", ha="center", va="center", color="w", fontsize=8)
        fig.colorbar(im, ax=ax)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def colour(t: np.ndarray) -> np.ndarray:
    """A small viridis-like ramp: t in [0, 1] (NaN = grey) to uint8 RGB."""
    stops = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], float)
    x = np.clip(np.nan_to_num(t, nan=0.0), 0, 1) * (len(stops) - 1)
    lo = np.floor(x).astype(int).clip(0, len(stops) - 2)
    f = (x - lo)[..., None]
    rgb = stops[lo] * (1 - f) + stops[lo + 1] * f
    rgb[np.isnan(t)] = 128
    return rgb.astype(np.uint8)


def plot_plain(path: Path, maps: dict[str, np.ndarray], xis: list[float], kappas: list[float], cell: int = 40) -> None:
    """The heat maps side by side, each scaled to its own range, κ growing upward."""
    panels = []
    for m in maps.values():
        lo, hi = np.nanmin(m) if np.isfinite(m).any() else 0.0, np.nanmax(m) if np.isfinite(m).any() else 1.0
        t = (m - lo) / (hi - lo) if hi > lo else np.where(np.isnan(m), np.nan, 0.5)
        img = np.kron(colour(t[::-1]), np.ones((cell, cell, 1), np.uint8))
        panels.append(np.pad(img, ((4, 4), (4, 4), (0, 0)), constant_values=255))
    write_png(path, np.concatenate(panels, axis=1).tolist())
    for name, m in maps.items():
        print(f"{name} (rows κ = {', '.join(f'{k:g}' for k in kappas)} bottom to top; columns ξ = "
              f"{', '.join(f'{x:g}' for x in xis)}):")
        for i in reversed(range(len(kappas))):
            print("  " + "  ".join("   –  " if np.isnan(v) else f"{v:6.3f}" for v in m[i]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=DEFAULT)
    ap.add_argument("--xi", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.2, 0.4])
    ap.add_argument("--kappa", type=float, nargs="+", default=[1.0, 1.5, 2.0, 3.0, 4.0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--steps", type=int, help="steps a run (default: the scenario's sim.steps)")
    ap.add_argument("--set", dest="fixed", type=parse_set, action="append", default=[], metavar="KEY=VALUE",
                    help="a further scenario value for every run (a one-value grid key; repeatable)")
    ap.add_argument("--workers", type=int, default=0, help="run on a spawned process pool of this size")
    ap.add_argument("--dask", metavar="ADDRESS", help="run on the dask scheduler at ADDRESS")
    ap.add_argument("--out", type=Path, default=Path("sweep_study"), help="writes OUT.csv and OUT.png")
    ap.add_argument("--no-matplotlib", action="store_true", help="draw the plain PNG even with matplotlib")
    args = ap.parse_args(argv)

    grid: dict[str, Any] = {"links.vehicle.xi": args.xi, "sim.kappa": args.kappa}
    grid.update({k: [v] for k, v in args.fixed})
    executor: Any = None
    if args.dask:
        from dask.distributed import Client

        executor = Client(args.dask)
    elif args.workers:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        executor = ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn"))
    try:
        rows = formation.sweep(args.scenario, grid=grid, seeds=args.seeds, executor=executor, steps=args.steps, frame=False)
    finally:
        if executor is not None:
            executor.close() if args.dask else executor.shutdown()

    csv_path, png_path = args.out.with_suffix(".csv"), args.out.with_suffix(".png")
    write_csv(csv_path, rows)
    failed = [r for r in rows if r["error"]]
    for r in failed[:3]:
        print(f"error: ξ={r['links.vehicle.xi']} κ={r['sim.kappa']} seed {r['seed']}: {r['error']}", file=sys.stderr)
    maps = {name: cell_means(rows, args.xi, args.kappa, name) for name in SHOWN}
    title = f"{args.scenario.name}: mean over {args.seeds} seeds"
    try:
        if args.no_matplotlib:
            raise ImportError
        plot_matplotlib(png_path, maps, args.xi, args.kappa, title)
    except ImportError:
        plot_plain(png_path, maps, args.xi, args.kappa)
    print(f"wrote {csv_path} ({len(rows)} runs, {len(failed)} failed) and {png_path}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
