"""formation.plot (with and without matplotlib) and the example scripts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import formation
from formation import Simulation

from conftest import REPO, TEST08


def test_plot_draws_grid_robots_links_tracks(tmp_path: Path):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    sim = Simulation.from_file(TEST08)
    tracks = []
    sim.run(200, every=20, callback=lambda s: tracks.append(s.positions))
    ax = formation.plot.plot(sim, tracks=np.stack(tracks))
    circles = [p for p in ax.patches if isinstance(p, Circle)]
    assert len(circles) == sim.n_robots
    assert [c.get_facecolor()[:3] for c in circles[:2]] == [(1.0, 0.0, 0.0), (0.0, 0.5019607843137255, 0.0)]
    assert len(ax.images) == 1
    assert ax.images[0].get_extent() == list(sim.extent)
    # Tracks (one line a robot) and links: with d1 = 100 m every follower pair (6) and every
    # follower–leader pair (4) is linked.
    sizes = sorted(len(c.get_segments()) for c in ax.collections)
    assert sizes == [sim.n_robots, 6 + 4]
    ax.figure.savefig(tmp_path / "plot.png")
    assert (tmp_path / "plot.png").stat().st_size > 0
    # No links; an axes of the caller's; a virtual leader.
    _, ax2 = plt.subplots()
    virtual = Simulation.from_file(TEST08, overrides={"leader.kind": "virtual"})
    assert formation.plot.plot(virtual, ax=ax2, links=False) is ax2
    assert len(ax2.collections) == 0
    plt.close("all")


def test_plot_without_matplotlib(monkeypatch: pytest.MonkeyPatch):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(ImportError, match="pip install matplotlib"):
        formation.plot.plot(Simulation.from_file(TEST08))


def test_sweep_example_table():
    out = subprocess.run(
        [sys.executable, str(REPO / "examples" / "sweep_xi.py"), "--xi", "0.05", "0.4", "--steps", "50", "--table"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    lines = out.strip().splitlines()
    assert lines[0].split()[:2] == ["xi", "formation_error_m"]
    assert len(lines) == 3


def test_sweep_example_plot(tmp_path: Path):
    pytest.importorskip("matplotlib")
    png = tmp_path / "sweep.png"
    subprocess.run(
        [sys.executable, str(REPO / "examples" / "sweep_xi.py"), "--xi", "0.05", "0.4", "--steps", "50", "--out", str(png)],
        check=True,
        capture_output=True,
    )
    assert png.stat().st_size > 0
