"""Shared fixtures: the repository, the release CLI, tiny bitmap worlds made on the fly."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from formation.png import write_png

REPO = Path(__file__).resolve().parents[2]
WORLDS = REPO / "worlds"
TEST08 = WORLDS / "thesis" / "test08.toml"

BLACK, WHITE, RED, GREEN = (0, 0, 0), (255, 255, 255), (255, 0, 0), (0, 255, 0)


def tiny_pixels(w: int = 40, h: int = 20) -> list[list[tuple[int, int, int]]]:
    """A walled box with a 2×2 obstacle block in the top-left corner's inside, the leader
    (red) left of centre and two followers (green)."""
    px = [[WHITE] * w for _ in range(h)]
    for x in range(w):
        px[0][x] = px[h - 1][x] = BLACK
    for y in range(h):
        px[y][0] = px[y][w - 1] = BLACK
    for y in (1, 2):
        for x in (1, 2):
            px[y][x] = BLACK
    px[10][10] = RED
    px[5][20] = GREEN
    px[15][20] = GREEN
    return px


@pytest.fixture
def tiny_world(tmp_path: Path) -> Path:
    """A scenario file on a 40×20 px world at 0.5 m/px (20 m × 10 m): one leader, two
    followers."""
    write_png(tmp_path / "tiny.png", tiny_pixels())
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(
        '[world]\nmap = "tiny.png"\nresolution = 0.5\n\n'
        "[leader]\npath = [[15.0, 5.0]]\n\n"
        "[links.leader]\nd0 = 3.0\n\n[links.vehicle]\nd0 = 3.0\n"
    )
    return scenario


def target_dir() -> Path:
    """Cargo's target directory for this workspace: what `cargo metadata` says (which
    honours CARGO_TARGET_DIR and .cargo/config), else CARGO_TARGET_DIR, else ./target."""
    if shutil.which("cargo"):
        meta = subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--no-deps"], cwd=REPO, capture_output=True, text=True
        )
        if meta.returncode == 0:
            return Path(json.loads(meta.stdout)["target_directory"])
    return Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))


_SKIPPED: list[str] = []


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.skipped:
        _SKIPPED.append(f"{report.nodeid}: {report.longrepr}")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """With CI=true a skipped test fails the run: a skip there is an install step missing."""
    if os.environ.get("CI") == "true" and _SKIPPED and session.exitstatus == 0:
        print(f"\nCI=true: {len(_SKIPPED)} test(s) skipped, which CI does not allow:")
        for s in _SKIPPED:
            print(f"  {s}")
        session.exitstatus = 1


@pytest.fixture(scope="session")
def cli() -> Path:
    """The release `formation-cli`, built with cargo when cargo is here (a no-op when it is
    up to date, so it never lags behind the sources the Python module was built from);
    `FORMATION_CLI` names another binary."""
    if "FORMATION_CLI" in os.environ:
        return Path(os.environ["FORMATION_CLI"])
    exe = target_dir() / "release" / "formation-cli"
    if shutil.which("cargo"):
        build = subprocess.run(
            ["cargo", "build", "--release", "--quiet", "-p", "formation-cli"],
            cwd=REPO,
            capture_output=True,
            text=True,
        )
        if build.returncode != 0:
            pytest.fail(f"cargo build --release -p formation-cli failed:\n{build.stderr[-4000:]}")
    if not exe.exists():
        pytest.skip("no formation-cli binary and no cargo to build it")
    return exe
