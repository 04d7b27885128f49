"""`formation.sweep` (issue 8): the same rows as `formation-cli sweep`, here, on a process
pool and on a dask cluster; bad keys before any run, bad values as error rows."""

from __future__ import annotations

import csv
import importlib.util
import multiprocessing
import subprocess
import sys
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

import formation
from formation.sweep import METRIC_NAMES

from conftest import REPO, TEST08

# The acceptance sweep of issue 8: 3 × 3 points × 2 seeds on Test 8, 300 steps a run.
GRID: dict[str, list[Any]] = {"links.vehicle.xi": [0.02, 0.05, 0.2], "sim.kappa": [1.5, 2, 3], "sim.steps": [300]}
CLI_SETS = ["--set", "links.vehicle.xi=0.02,0.05,0.2", "--set", "sim.kappa=1.5,2,3", "--set", "sim.steps=300"]
SEEDS = 2


def cli_sweep(cli: Path, out: Path, *args: str) -> tuple[list[str], list[dict[str, str]], subprocess.CompletedProcess]:
    run = subprocess.run(
        [str(cli), "sweep", str(TEST08), "--out", str(out), *args], capture_output=True, text=True, timeout=300
    )
    if not out.exists():
        return [], [], run
    with out.open(newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        return list(reader.fieldnames or []), rows, run


def same_cell(cli_text: str, value: Any) -> bool:
    """A CLI cell (ints as ints, floats in shortest round-trip form) equals a Python value
    exactly: both are the same float64 bits, or the same int, or both empty."""
    if value is None:
        return cli_text == ""
    if isinstance(value, str):
        return cli_text == value
    if isinstance(value, bool):
        return cli_text == str(value).lower()
    if isinstance(value, int):
        return cli_text == str(value)
    return cli_text != "" and float(cli_text) == float(value)


def assert_rows_match_cli(cli_rows: list[dict[str, str]], rows: list[dict[str, Any]]) -> None:
    assert len(cli_rows) == len(rows)
    for i, (c, p) in enumerate(zip(cli_rows, rows)):
        assert list(c) == list(p), f"row {i}: columns differ"
        for name in c:
            if name == "wall_time_s":
                continue
            assert same_cell(c[name], p[name]), f"row {i}, {name}: CLI {c[name]!r} vs Python {p[name]!r}"


def without_wall_time(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


@pytest.fixture(scope="module")
def local_rows() -> list[dict[str, Any]]:
    return formation.sweep(TEST08, grid=GRID, seeds=SEEDS, frame=False)


def test_local_rows_equal_the_cli_rows(cli: Path, tmp_path: Path, local_rows: list[dict[str, Any]]) -> None:
    header, cli_rows, run = cli_sweep(cli, tmp_path / "s.csv", *CLI_SETS, "--seeds", str(SEEDS))
    assert run.returncode == 0, run.stderr
    assert len(cli_rows) == 18
    assert header == ["links.vehicle.xi", "sim.kappa", "sim.steps", "seed", *METRIC_NAMES, "error"]
    assert list(local_rows[0]) == header
    assert_rows_match_cli(cli_rows, local_rows)
    # Point order × seed: the first key varies slowest, seeds base + k inside a point.
    assert [(r["links.vehicle.xi"], r["sim.kappa"], r["seed"]) for r in local_rows[:4]] == [
        (0.02, 1.5, 1),
        (0.02, 1.5, 2),
        (0.02, 2, 1),
        (0.02, 2, 2),
    ]
    assert all(r["steps"] == 300 and r["error"] == "" for r in local_rows)


def test_rows_equal_on_a_dask_local_cluster(cli: Path, tmp_path: Path, local_rows: list[dict[str, Any]]) -> None:
    """The issue's acceptance test: 18 rows identical (but for wall time) between the CLI,
    Python here, and Python on a dask LocalCluster of two worker processes."""
    if importlib.util.find_spec("distributed") is None:
        pytest.skip('dask.distributed is not installed (pip install "dask[distributed]")')
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            dask_rows = formation.sweep(TEST08, grid=GRID, seeds=SEEDS, executor=client, frame=False)
    assert len(dask_rows) == 18
    assert without_wall_time(dask_rows) == without_wall_time(local_rows)
    _, cli_rows, run = cli_sweep(cli, tmp_path / "s.csv", *CLI_SETS, "--seeds", str(SEEDS))
    assert run.returncode == 0, run.stderr
    assert_rows_match_cli(cli_rows, dask_rows)


def test_rows_equal_on_a_spawned_process_pool(local_rows: list[dict[str, Any]]) -> None:
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        rows = formation.sweep(TEST08, grid=GRID, seeds=SEEDS, executor=ex, frame=False)
    assert without_wall_time(rows) == without_wall_time(local_rows)


def test_rows_equal_on_a_thread_pool(local_rows: list[dict[str, Any]]) -> None:
    with ThreadPoolExecutor(2) as ex:
        rows = formation.sweep(TEST08, grid=GRID, seeds=SEEDS, executor=ex, frame=False)
    assert without_wall_time(rows) == without_wall_time(local_rows)


def test_random_forces_make_seeds_differ_and_runs_repeat(cli: Path, tmp_path: Path) -> None:
    grid = {"links.vehicle.xi": [0.05], "random.min": [-0.5], "random.max": [0.5]}
    a = formation.sweep(TEST08, grid=grid, seeds=3, steps=200, frame=False)
    b = formation.sweep(TEST08, grid=grid, seeds=3, steps=200, frame=False)
    assert without_wall_time(a) == without_wall_time(b)
    assert len({r["formation_error_m"] for r in a}) == 3
    sets = ["--set", "links.vehicle.xi=0.05", "--set", "random.min=-0.5", "--set", "random.max=0.5"]
    _, cli_rows, run = cli_sweep(cli, tmp_path / "r.csv", *sets, "--seeds", "3", "--steps", "200")
    assert run.returncode == 0, run.stderr
    assert_rows_match_cli(cli_rows, a)


def test_swept_seeds_are_the_base_of_their_replicates() -> None:
    rows = formation.sweep(TEST08, grid={"sim.seed": [10, 20]}, seeds=2, steps=5, frame=False)
    assert [r["seed"] for r in rows] == [10, 11, 20, 21]
    rows = formation.sweep(TEST08, seeds=3, steps=5, frame=False)
    assert [r["seed"] for r in rows] == [1, 2, 3]
    assert list(rows[0])[:2] == ["seed", "n_robots"]


def test_bad_values_are_refused_like_the_cli(cli: Path, tmp_path: Path) -> None:
    with pytest.raises(formation.ScenarioError, match=r"grid\['sim.dt'\] = -1: .*sim.dt.*must be > 0"):
        formation.sweep(TEST08, grid={"sim.dt": [0.01, -1]}, steps=20, frame=False)
    _, _, run = cli_sweep(cli, tmp_path / "e.csv", "--set", "sim.dt=0.01,-1", "--steps", "20")
    assert run.returncode == 2 and "sim.dt=-1" in run.stderr


def test_sweeps_too_big_to_hold_are_refused_before_any_run() -> None:
    with pytest.raises(ValueError, match=r"2 points x 1000000000000 seeds is more than 1000000 runs"):
        formation.sweep(TEST08, grid={"sim.kappa": [1.0, 2.0]}, seeds=10**12, frame=False)
    with pytest.raises(ValueError, match=r"1001 x 1000 points x 1 seeds"):
        formation.sweep(TEST08, grid={"sim.kappa": range(1001), "sim.dt": range(1, 1001)}, frame=False)
    with pytest.raises(ValueError, match=r"steps: expected an integer >= 1"):
        formation.sweep(TEST08, steps=0, frame=False)


def test_impossible_combinations_are_error_rows_like_the_cli(cli: Path, tmp_path: Path) -> None:
    grid = {"links.vehicle.d0": [5, 50], "links.vehicle.d1": [100, 20], "sim.steps": [20]}
    rows = formation.sweep(TEST08, grid=grid, seeds=2, frame=False)
    assert [r["error"] == "" for r in rows] == [True] * 6 + [False] * 2
    bad = rows[6]
    assert "links.vehicle.d1" in bad["error"]
    assert all(bad[m] is None for m in METRIC_NAMES)
    sets = ["--set", "links.vehicle.d0=5,50", "--set", "links.vehicle.d1=100,20", "--set", "sim.steps=20"]
    _, cli_rows, run = cli_sweep(cli, tmp_path / "e.csv", *sets, "--seeds", "2")
    assert run.returncode == 1
    # Same rows, the error messages included.
    assert_rows_match_cli(cli_rows, rows)


class CountingExecutor(Executor):
    """Runs submissions at once and counts them."""

    def __init__(self) -> None:
        self.submitted = 0

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future:
        self.submitted += 1
        f: Future = Future()
        f.set_result(fn(*args, **kwargs))
        return f


@pytest.mark.parametrize("key", ["links.vehicle.xii", "goal.radiuss", "sim.dt.x", "simm.dt"])
def test_unknown_keys_raise_before_any_run(key: str) -> None:
    ex = CountingExecutor()
    with pytest.raises(formation.ScenarioError, match=key.split(".")[-1] if key != "sim.dt.x" else "dt"):
        formation.sweep(TEST08, grid={"sim.kappa": [1.0, 2.0], key: [1.0]}, executor=ex)
    assert ex.submitted == 0


def test_optional_table_keys_are_known() -> None:
    rows = formation.sweep(TEST08, grid={"links.leader.bump": [{"a": 80.0, "b": 100.0}]}, steps=5, frame=False)
    assert rows[0]["error"] == ""


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="seeds"):
        formation.sweep(TEST08, grid={"sim.kappa": [1.0]}, seeds=0)
    with pytest.raises(ValueError, match="no values"):
        formation.sweep(TEST08, grid={"sim.kappa": []})
    with pytest.raises(ValueError, match="give one"):
        formation.sweep(TEST08, grid={"sim.steps": [10]}, steps=5)
    with pytest.raises(TypeError, match="executor"):
        formation.sweep(TEST08, grid={"sim.kappa": [1.0]}, steps=5, executor=object())
    with pytest.raises(FileNotFoundError):
        formation.sweep(TEST08.with_name("missing.toml"), grid={"sim.kappa": [1.0]})


def test_scalars_are_one_value_and_frames_are_optional() -> None:
    rows = formation.sweep(TEST08, grid={"leader.kind": "virtual", "sim.kappa": 2.0}, steps=5, frame=False)
    assert len(rows) == 1 and rows[0]["leader.kind"] == "virtual" and rows[0]["n_robots"] == 4
    if importlib.util.find_spec("pandas") is None:
        pytest.skip("pandas is not installed")
    df = formation.sweep(TEST08, grid={"sim.kappa": [1.5, 2.0]}, seeds=2, steps=5)
    assert list(df.columns) == ["sim.kappa", "seed", *METRIC_NAMES, "error"]
    assert len(df) == 4 and df["seed"].tolist() == [1, 2, 1, 2]


@pytest.mark.parametrize("plain", [False, True])
def test_study_example_writes_csv_and_heat_map(tmp_path: Path, plain: bool) -> None:
    if not plain and importlib.util.find_spec("matplotlib") is None:
        pytest.skip("matplotlib is not installed")
    out = tmp_path / "study"
    cmd = [sys.executable, str(REPO / "examples" / "sweep_study.py"), "--scenario", str(TEST08), "--out", str(out)]
    cmd += ["--xi", "0.05", "0.2", "--kappa", "2", "3", "--seeds", "2", "--steps", "100"]
    run = subprocess.run(cmd + (["--no-matplotlib"] if plain else []), capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    with out.with_suffix(".csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8 and all(r["error"] == "" and r["steps"] == "100" for r in rows)
    png = out.with_suffix(".png").read_bytes()
    assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 200
