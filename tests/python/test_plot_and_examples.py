"""formation.plot (with and without matplotlib) and the example scripts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import formation
from formation import Simulation

from conftest import REPO, TEST08, WORLDS


@pytest.fixture
def plt():
    """matplotlib.pyplot on the Agg backend; closes every figure afterwards."""
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot

    yield matplotlib.pyplot
    matplotlib.pyplot.close("all")


def _circles(ax):
    from matplotlib.patches import Circle

    return [p for p in ax.patches if isinstance(p, Circle)]


def _rgb(colour) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    return to_rgb(colour)


def _link_segments(ax, kind: str) -> int:
    """Segments drawn in the colour of link `kind` (single-colour line collections)."""
    from matplotlib.collections import LineCollection

    key = {"vehicle": "link", "leader": "leader_link", "tracking": "tracking_link", "broken": "broken_link"}[kind]
    return sum(
        len(c.get_segments())
        for c in ax.collections
        if isinstance(c, LineCollection)
        and len(c.get_colors()) == 1
        and np.allclose(c.get_colors()[0][:3], _rgb(formation.PALETTE[key]))
    )


def _legend(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _headings(ax):
    marks = [c for c in ax.collections if c.get_gid() == "headings"]
    assert len(marks) <= 1
    return marks[0] if marks else None


def test_plot_draws_the_engines_layers_and_colours(plt, tmp_path: Path):
    sim = Simulation.from_file(TEST08)
    tracks = []
    sim.run(200, every=20, callback=lambda s: tracks.append(s.positions))
    ax = formation.plot.plot(sim, tracks=np.stack(tracks))
    scene = sim.scene()
    circles = _circles(ax)
    assert len(circles) == sim.n_robots
    # Followers first, the leader last (drawn on top), each in the engine's colours.
    assert _rgb(circles[-1].get_facecolor()) == _rgb(formation.PALETTE["leader"])
    assert _rgb(circles[-1].get_edgecolor()) == _rgb(formation.PALETTE["leader_edge"])
    fill, edge = formation.GROUP_COLOURS[0]
    assert {_rgb(c.get_facecolor()) for c in circles[:-1]} == {_rgb(fill)}
    assert {_rgb(c.get_edgecolor()) for c in circles[:-1]} == {_rgb(edge)}
    assert [c.center for c in circles[:-1]] == [tuple(p) for p in scene["centers"]]
    assert len(ax.images) == 1
    assert ax.images[0].get_extent() == list(sim.extent)
    # The links are the scene's, kind by kind, not every pair within a cutoff.
    for kind in ("vehicle", "leader", "tracking", "broken"):
        assert _link_segments(ax, kind) == len(scene["links"][kind]), kind
    assert len(scene["links"]["vehicle"]) + len(scene["links"]["leader"]) > 0
    # One track a robot, in one collection, each in its robot's colour (the leader's first).
    (track,) = [c for c in ax.collections if len(c.get_colors()) > 1]
    assert [len(t) for t in track.get_segments()] == [len(tracks)] * sim.n_robots
    assert [_rgb(tuple(c[:3])) for c in track.get_colors()] == [_rgb(formation.PALETTE["leader"])] + [_rgb(fill)] * (
        sim.n_robots - 1
    )
    assert _headings(ax) is None  # a holonomic team has no heading marks
    legend = _legend(ax)
    assert {"leader", "follower", "link", "leader link", "track", "leader track", "goal"} <= set(legend)
    assert "group 1" not in legend
    for kind in ("tracking", "broken"):
        assert (f"{kind} link" in legend) == (len(scene["links"][kind]) > 0)
    assert [t.get_text() for t in ax.texts] == [f"t = {sim.time:.1f} s"]
    ax.figure.savefig(tmp_path / "plot.png")
    assert (tmp_path / "plot.png").stat().st_size > 0
    # An axes of the caller's; no links.
    _, ax2 = plt.subplots()
    assert formation.plot.plot(sim, ax=ax2, links=False) is ax2
    assert all(_link_segments(ax2, kind) == 0 for kind in ("vehicle", "leader"))
    assert "link" not in _legend(ax2)


def test_plot_groups_take_their_colours(plt):
    sim = Simulation.from_file(WORLDS / "thesis" / "test06.toml")
    groups = sim.scene()["groups"]
    assert len(set(groups.tolist())) >= 2
    ax = formation.plot.plot(sim)
    followers = _circles(ax)[:-1]
    assert len(followers) == len(groups)
    n = len(formation.GROUP_COLOURS)
    assert [_rgb(c.get_facecolor()) for c in followers] == [_rgb(formation.GROUP_COLOURS[g % n][0]) for g in groups]
    assert len({_rgb(c.get_facecolor()) for c in followers}) >= 2
    legend = _legend(ax)
    assert {"group 1", "group 2"} <= set(legend)
    assert "follower" not in legend


def test_plot_marks_differential_headings(plt):
    sim = Simulation.from_file(TEST08, overrides={"robots.kind": "differential"})
    sim.step(100)
    scene = sim.scene()
    assert scene["differential"].all() and scene["leader"]["body"] and scene["leader"]["differential"]
    ax = formation.plot.plot(sim)
    marks = _headings(ax)
    assert marks is not None
    segments = marks.get_segments()
    assert len(segments) == sim.n_robots
    leader = scene["leader"]
    centres = np.vstack([scene["centers"], [leader["center"]]])
    radii = np.append(scene["radii"], leader["radius"])
    headings = np.append(scene["headings"], leader["heading"])
    for seg, c, r, h in zip(segments, centres, radii, headings):
        assert np.allclose(seg[0], c)
        assert np.isclose(np.hypot(*(seg[1] - seg[0])), 1.5 * r)
        assert np.allclose(seg[1] - seg[0], 1.5 * r * np.array([np.cos(h), np.sin(h)]))
    hp = [c for c in ax.collections if c.get_gid() == "hp"]
    assert len(hp) == 1
    assert np.allclose(hp[0].get_offsets(), np.vstack([scene["hp"], [leader["hp"]]]))


def test_plot_layers_fit_and_view(plt):
    sim = Simulation.from_file(TEST08)
    sim.step(200)
    ax = formation.plot.plot(sim, layers=["grid"])
    assert len(ax.images) == 1 and len(ax.collections) == 0 and ax.get_legend() is None
    assert len(_circles(ax)) == sim.n_robots  # the robots are always drawn
    with pytest.raises(ValueError, match=r"'contours'.*grid, goal, path, tracks, sonar, links, legend"):
        formation.plot.plot(sim, layers=["grid", "contours"])
    _, ax = plt.subplots()
    formation.plot.plot(sim, ax=ax, layers=[])
    assert len(ax.images) == 0 and ax.get_legend() is None
    x0, x1, _, _ = sim.extent
    _, ax = plt.subplots()
    lo, hi = formation.plot.plot(sim, ax=ax, fit="team").get_xlim()
    assert x0 <= lo < hi <= x1 and hi - lo < x1 - x0
    _, ax = plt.subplots()
    formation.plot.plot(sim, ax=ax, view=(0, 5, 0, 5))
    assert ax.get_xlim() == (0, 5) and ax.get_ylim() == (0, 5)
    for view in [(5, 0, 0, 5), (0, 5, 3, 3), (0, np.inf, 0, 5), (0, np.nan, 0, 5)]:
        with pytest.raises(ValueError, match="view"):
            formation.plot.plot(sim, view=view)
    with pytest.raises(ValueError, match="fit"):
        formation.plot.plot(sim, fit="robots")


def test_plot_virtual_leader_is_a_cross(plt):
    sim = Simulation.from_file(TEST08, overrides={"leader.kind": "virtual"})
    assert not sim.scene()["leader"]["body"]
    ax = formation.plot.plot(sim)
    circles = _circles(ax)
    assert len(circles) == sim.n_robots == sim.n_followers
    assert {_rgb(c.get_facecolor()) for c in circles} == {_rgb(formation.GROUP_COLOURS[0][0])}
    crosses = [line for line in ax.lines if line.get_marker() == "x"]
    assert len(crosses) == 1
    assert _rgb(crosses[0].get_color()) == _rgb(formation.PALETTE["leader"])
    assert np.allclose(crosses[0].get_xydata(), [sim.leader_position])


def test_plot_title(plt):
    ax = formation.plot.plot(Simulation.from_file(TEST08), title="ξ = 0.4")
    assert ax.get_title() == "ξ = 0.4"
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert formation.plot.plot(Simulation.from_file(TEST08)).get_title() == ""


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
