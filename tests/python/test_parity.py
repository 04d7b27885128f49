"""Determinism: the CLI and Python give the same bits for the same scenario, seed and steps,
whatever the thread count."""

from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import numpy as np
import pytest

from formation import Simulation

from conftest import TEST08, WORLDS


def cli_final_rows(cli: Path, scenario: Path, steps: int, out: Path, *extra: str) -> tuple[float, np.ndarray]:
    """Runs the CLI and returns the time and the (N, 2) positions of its last trajectory rows."""
    subprocess.run(
        [str(cli), "run", str(scenario), "--steps", str(steps), "--trajectory", str(out),
         "--record-every", str(steps), *extra],
        check=True,
        capture_output=True,
    )
    with out.open() as f:
        rows = list(csv.DictReader(f))
    t = rows[-1]["time"]
    last = [r for r in rows if r["time"] == t]
    assert [int(r["robot"]) for r in last] == list(range(len(last)))
    # Rust prints the shortest representation that round-trips, so float() is exact.
    return float(t), np.array([[float(r["x"]), float(r["y"])] for r in last])


@pytest.mark.parametrize("threads", [None, "1", "2"])
def test_test08_matches_cli(cli: Path, tmp_path: Path, threads: str | None):
    extra = ("--threads", threads) if threads else ()
    t, expected = cli_final_rows(cli, TEST08, 500, tmp_path / "out.csv", *extra)
    sim = Simulation.from_file(TEST08)
    sim.step(500)
    assert t == sim.time
    assert expected.shape == sim.positions.shape
    assert np.array_equal(expected, sim.positions)  # exact, not approx
    assert (expected == sim.positions).all()


def test_seeded_noise_matches_cli(cli: Path, tmp_path: Path):
    """Random forces and sonar noise come from seeded per-robot streams: same bits."""
    sets = {"random.min": "-2.0", "random.max": "2.0", "sonar.noise_std": "0.05"}
    args = [a for k, v in sets.items() for a in ("--set", f"{k}={v}")]
    _, expected = cli_final_rows(cli, TEST08, 300, tmp_path / "out.csv", "--seed", "42", "--threads", "1", *args)
    sim = Simulation.from_file(TEST08, seed=42, overrides={k: float(v) for k, v in sets.items()})
    sim.step(300)
    assert np.array_equal(expected, sim.positions)


def test_bigger_team_matches_cli(cli: Path, tmp_path: Path):
    scenario = WORLDS / "thesis" / "test01_cubic_log.toml"
    _, expected = cli_final_rows(cli, scenario, 400, tmp_path / "out.csv", "--threads", "1")
    sim = Simulation.from_file(scenario)
    sim.run(400, every=100, callback=lambda s: None)  # chunked stepping changes nothing
    assert np.array_equal(expected, sim.positions)
