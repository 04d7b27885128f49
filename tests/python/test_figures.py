"""The CLI's figures as a reader of a paper gets them: the SVG parses and has axes with
numeric ticks and a legend, the PNG is anti-aliased, differential robots show their heading,
a recording redraws the same marks, and bad figure options are refused by name."""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from conftest import TEST08

SVG = "{http://www.w3.org/2000/svg}"


def run(cli: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(cli), *args], capture_output=True, text=True)


def texts(root: ET.Element, cls: str) -> list[str]:
    return [t.text or "" for t in root.iter(f"{SVG}text") if t.get("class") == cls]


def classes(root: ET.Element, cls: str) -> list[ET.Element]:
    return [e for e in root.iter() if e.get("class") == cls]


def test_the_svg_has_axes_in_metres_a_legend_and_a_title(cli: Path, tmp_path: Path) -> None:
    out = tmp_path / "t8.svg"
    r = run(cli, "run", str(TEST08), "--steps", "200", "--svg", str(out), "--title", "Test 8, ξ = 0.4")
    assert r.returncode == 0, r.stderr
    root = ET.parse(out).getroot()
    assert root.tag == f"{SVG}svg" and root.get("version") == "1.1"
    for axis in ("tick-label-x", "tick-label-y"):
        values = [float(v) for v in texts(root, axis)]
        assert len(values) >= 3, axis
        assert values == sorted(values) and len(set(values)) == len(values), values
    # Test 8's world is 40 m x 20 m: the ticks span it.
    xs = [float(v) for v in texts(root, "tick-label-x")]
    assert xs[0] == 0 and xs[-1] == 40
    assert texts(root, "title") == ["Test 8, ξ = 0.4"]
    assert texts(root, "time") == ["t = 2.0 s"]  # 200 steps of 0.01 s
    legend = texts(root, "legend")
    for name in ("leader", "follower", "link", "leader link", "track", "leader track", "goal", "sonar"):
        assert name in legend, (name, legend)
    assert [t.text for t in root.iter(f"{SVG}text") if t.get("class") == "axis-label"] == ["x (m)", "y (m)"]
    assert len(classes(root, "follower")) == 4 and len(classes(root, "leader")) == 1


def test_the_png_is_anti_aliased(cli: Path, tmp_path: Path) -> None:
    image = pytest.importorskip("PIL.Image")
    out = tmp_path / "t8.png"
    assert run(cli, "run", str(TEST08), "--steps", "1", "--png", str(out), "--png-width", "1600").returncode == 0
    pixels = np.asarray(image.open(out).convert("RGB"))
    # The round obstacle of Test 8 (centre (25, 6) m, radius 2.5 m): along its rim the pixels
    # take many grey levels, where an aliased disc has two.
    svg = tmp_path / "t8.svg"
    assert run(cli, "run", str(TEST08), "--steps", "1", "--svg", str(svg), "--png-width", "1600").returncode == 0
    root = ET.parse(svg).getroot()
    frame = next(e for e in root.iter(f"{SVG}rect") if e.get("class") == "frame")
    x0, y0, w = (float(frame.get(k, "0")) for k in ("x", "y", "width"))
    scale = w / 40.0
    col, row = int(x0 + 25.0 * scale), int(y0 + (20.0 - 6.0) * scale)
    r = int(2.5 * scale)
    ring = pixels[row - r - 4 : row + r + 4, col - r - 4 : col + r + 4, 0]
    levels = set(np.unique(ring).tolist())
    assert len(levels) > 8, sorted(levels)


def test_differential_robots_have_one_heading_mark_each_in_runs_and_recordings(cli: Path, tmp_path: Path) -> None:
    svg, mcap, again = tmp_path / "d.svg", tmp_path / "d.mcap", tmp_path / "again.svg"
    r = run(
        cli, "run", str(TEST08), "--steps", "100", "--set", "robots.kind=differential",
        "--svg", str(svg), "--record", str(mcap), "--record-every", "10",
    )
    assert r.returncode == 0, r.stderr
    root = ET.parse(svg).getroot()
    robots = len(classes(root, "follower")) + len(classes(root, "leader"))
    assert robots == 5
    assert len(classes(root, "heading")) == robots
    assert len(classes(root, "hp")) == robots
    assert "heading, HP" in texts(root, "legend")
    assert run(cli, "render", str(mcap), "--svg", str(again)).returncode == 0
    redrawn = ET.parse(again).getroot()
    assert len(classes(redrawn, "heading")) == robots
    # A holonomic run has none.
    holo = tmp_path / "h.svg"
    assert run(cli, "run", str(TEST08), "--steps", "10", "--svg", str(holo)).returncode == 0
    assert classes(ET.parse(holo).getroot(), "heading") == []


def test_views_fits_and_layers(cli: Path, tmp_path: Path) -> None:
    def ticks(*args: str) -> tuple[list[float], ET.Element]:
        out = tmp_path / "f.svg"
        r = run(cli, "run", str(TEST08), "--steps", "100", "--svg", str(out), *args)
        assert r.returncode == 0, r.stderr
        root = ET.parse(out).getroot()
        return [float(v) for v in texts(root, "tick-label-x")], root

    xs, _ = ticks("--view", "5,15,-2,8")
    assert xs[0] >= 5 and xs[-1] <= 15 and len(xs) >= 2
    team, _ = ticks("--fit", "team")
    assert team[0] >= -4 and team[-1] - team[0] < 40
    _, root = ticks("--layers", "grid,legend")
    assert classes(root, "link") == [] and classes(root, "track") == [] and classes(root, "sonar") == []
    assert len(classes(root, "map")) > 0 and len(classes(root, "follower")) == 4
    _, root = ticks("--layers", "links")
    assert classes(root, "map") == [] and texts(root, "legend") == []


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--view", "1,0,0,1"], "--view"),
        (["--view", "0,1,0"], "--view"),
        (["--view", "0,1,nan,1"], "--view"),
        (["--layers", "grid,robots"], "--layers"),
        (["--fit", "everything"], "--fit"),
    ],
)
def test_bad_figure_options_are_refused_by_name(cli: Path, tmp_path: Path, args: list[str], named: str) -> None:
    out = tmp_path / "x.svg"
    r = run(cli, "run", str(TEST08), "--steps", "1", "--svg", str(out), *args)
    assert r.returncode == 2, r.stderr
    # One line naming the flag (clap's usage errors add its suggestions below it).
    assert named in r.stderr.splitlines()[0], r.stderr
    assert not out.exists()


def test_an_svg_path_must_say_svg(cli: Path, tmp_path: Path) -> None:
    r = run(cli, "run", str(TEST08), "--steps", "1", "--svg", str(tmp_path / "x.png"))
    assert r.returncode == 2 and "--svg" in r.stderr


def test_a_gif_fitted_to_the_team_has_every_frame_at_the_final_view(cli: Path, tmp_path: Path) -> None:
    image = pytest.importorskip("PIL.Image")
    gif, svg = tmp_path / "t.gif", tmp_path / "t.svg"
    r = run(cli, "run", str(TEST08), "--steps", "100", "--gif", str(gif), "--gif-every", "10",
            "--svg", str(svg), "--fit", "team")
    assert r.returncode == 0, r.stderr
    assert f"wrote {gif}" in r.stderr and "11 frames" in r.stderr
    root = ET.parse(svg).getroot()
    with image.open(gif) as g:
        assert g.n_frames == 11
        assert g.size == (int(root.get("width", "0")), int(root.get("height", "0")))
        # The first frame shows the start: the followers' tracks have not begun, and the
        # leader is further left than at the end.
        first = np.asarray(g.convert("RGB"))
        g.seek(g.n_frames - 1)
        last = np.asarray(g.convert("RGB"))
    assert (first != last).any()
