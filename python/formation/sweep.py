"""Parameter sweeps: the Cartesian product of a grid of scenario values × seeds, one row a run.

The Python side of ``formation-cli sweep`` (docs/ARCHITECTURE.md): the same runs, rows, columns and
order, so a study can move between the shell, a notebook and a cluster::

    import formation
    rows = formation.sweep(
        "worlds/thesis/test08.toml",
        grid={"links.vehicle.xi": [0.02, 0.05, 0.2], "sim.kappa": [1.5, 2.0, 3.0]},
        seeds=2,
        steps=300,
    )

Rows come in parameter-point order (the first grid key varies slowest, as
``itertools.product`` does), and within a point replicate k uses seed ``base + k``, ``base``
being the point's ``sim.seed``. Columns: each grid key, ``seed``, every metric, ``error``
(``""`` when the run succeeded). A grid key that is no scenario key, or a value the
scenario refuses when set alone, raises ``ScenarioError`` before any run, as the CLI exits 2;
a point that fails only in combination (``d0`` of one key beyond ``d1`` of another) is an
error row, not an exception.

Where the runs happen is the ``executor``'s business:

* ``None``: one after the other in this process (each ``Simulation`` still uses the engine's
  threads while it steps).
* any ``concurrent.futures.Executor``. With a ``ProcessPoolExecutor`` use the ``"spawn"``
  start method: the engine's thread pool does not survive ``fork()``, so a forked worker of
  a process that already stepped a simulation can hang::

      import multiprocessing
      from concurrent.futures import ProcessPoolExecutor
      with ProcessPoolExecutor(4, mp_context=multiprocessing.get_context("spawn")) as ex:
          rows = formation.sweep(path, grid, seeds=4, executor=ex)

* a ``dask.distributed.Client``: runs go out with ``client.map`` and come back with
  ``client.gather``. On one machine, ``Client(LocalCluster(n_workers=4,
  threads_per_worker=1))``. On a real cluster, connect to its scheduler, e.g.
  ``Client("tcp://scheduler-host:8786")`` (or the client of dask-jobqueue's
  ``SLURMCluster``, dask-kubernetes, …). Every worker needs the same ``formation`` version
  installed, and must see the scenario file and its map at the same absolute path (a shared
  file system); the path is made absolute here, before it is sent. Give each worker one
  thread (``--nthreads 1``) and as many workers as cores: one run a core.

The result is a pandas ``DataFrame`` when pandas is importable (``frame=None``), else a list
of dicts; ``frame=True`` or ``False`` forces one. Absent metrics (``arrived`` without a
goal, …) and the metrics of error rows are ``None`` (``NaN`` in a DataFrame).
"""

from __future__ import annotations

import itertools
import math
import numbers
import os
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import Executor
from typing import Any

from formation._formation import (
    METRIC_NAMES,
    METRIC_OPTIONAL,
    FormationError,
    ScenarioError,
    Simulation,
    UnknownKeyError,
)

__all__ = ["METRIC_NAMES", "RUNS_MAX", "sweep"]

#: The most runs (points × seeds) one sweep holds, as the CLI's ``sweep``.
RUNS_MAX = 1_000_000

#: What a run that the scenario refuses raises: an error row, not a failed sweep.
_RUN_ERRORS = (FormationError, ValueError, TypeError, OverflowError, OSError)


def _values(key: str, values: Any) -> list[Any]:
    """A grid entry as a list: a list, tuple, range or array as is; a scalar or a string as one value."""
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        return [values]
    out = values.tolist() if hasattr(values, "tolist") else list(values)
    if not isinstance(out, list):
        out = [out]
    if not out:
        raise ValueError(f"grid[{key!r}]: no values")
    return out


def _check_key(path: str, key: str, first: Any, fixed: dict[str, Any]) -> None:
    """Checks a key the effective scenario does not show (optional tables) by loading the
    scenario with it: unknown when the error is about one of the key's own segments."""
    try:
        Simulation.from_file(path, overrides={key: first, **fixed})
    except UnknownKeyError as e:
        # The key itself, or a table on its path, is not in the format.
        if key == e.key or key.startswith(f"{e.key}."):
            raise UnknownKeyError(f"grid key {key!r}: not a scenario key ({e})") from None
    except ScenarioError as e:
        if str(e).startswith("--set "):
            raise UnknownKeyError(f"grid key {key!r}: not a scenario key ({e})") from None
    except _RUN_ERRORS:
        pass  # a known key with a value the scenario refuses: _check_values names it


def _check_values(path: str, key: str, values: list[Any], fixed: dict[str, Any]) -> None:
    """Every value of ``key``, set alone, must load (each check loads the world too: cheap
    for the bundled maps, and only once a value)."""
    for v in values:
        try:
            Simulation.from_file(path, overrides={**fixed, key: v})
        except ScenarioError as e:
            raise ScenarioError(f"grid[{key!r}] = {v!r}: {e}") from None


def _steps_of(sim: Simulation) -> int:
    return int(tomllib.loads(sim.scenario_toml())["sim"]["steps"])


def _run(
    path: str, keys: Sequence[str], values: Sequence[Any], replicate: int, base_seed: int, fixed: dict[str, Any]
) -> tuple[int, dict[str, Any], str]:
    """One run (top level, so that executors can pickle it): ``(seed, metrics, error)``.

    As ``formation-cli sweep``: ``sim.steps`` steps, fewer once every follower has arrived
    when the scenario sets ``sim.stop_when_arrived``.
    """
    point = dict(zip(keys, values, strict=True))
    own = point.get("sim.seed")
    if isinstance(own, numbers.Integral) and not isinstance(own, bool) and int(own) >= 0:
        seed = int(own) + replicate
    else:
        seed = base_seed + replicate
    try:
        sim = Simulation.from_file(path, seed=seed, overrides={**point, **fixed})
        sim.run(_steps_of(sim))
    except _RUN_ERRORS as e:
        return seed, {}, str(e)
    return seed, sim.metrics(), ""


def _metric_columns(results: list[dict[str, Any]]) -> list[str]:
    seen = {k for m in results for k in m}
    if not seen:
        return list(METRIC_NAMES)
    cols = [n for n in METRIC_NAMES if n in seen or n in METRIC_OPTIONAL]
    for m in results:
        prev = None
        for k in m:
            if k not in cols:
                cols.insert(cols.index(prev) + 1 if prev is not None else 0, k)
            prev = k
    return cols


def _is_dask_client(executor: Any) -> bool:
    return callable(getattr(executor, "map", None)) and callable(getattr(executor, "gather", None))


def sweep(
    scenario: str | os.PathLike[str],
    grid: Mapping[str, Any] | None = None,
    seeds: int = 1,
    executor: Any = None,
    steps: int | None = None,
    *,
    frame: bool | None = None,
) -> Any:
    """Runs the Cartesian product of ``grid`` values × ``seeds`` seeds on ``scenario``.

    ``grid`` maps dotted scenario keys (as ``--set``) to lists of values; ``steps`` replaces
    ``sim.steps`` of every run; ``executor`` is ``None`` (here, one run after the other), a
    ``concurrent.futures.Executor`` or a ``dask.distributed.Client`` (see the module doc).
    Returns one row a run, with the CLI's columns and order: a pandas ``DataFrame`` when
    pandas is importable (or ``frame=True``), else (or ``frame=False``) a list of dicts.

    Raises ``ScenarioError`` (a ``ValueError``) before any run for a scenario that does not
    load, a grid key that is no scenario key or a value it refuses when set alone, ``ValueError`` for empty value lists,
    ``seeds < 1`` or more than :data:`RUNS_MAX` runs, ``TypeError`` for an executor of another kind.
    """
    path = os.path.abspath(os.fspath(scenario))
    grid = dict(grid or {})
    if isinstance(seeds, bool) or not isinstance(seeds, numbers.Integral) or seeds < 1:
        raise ValueError(f"seeds: expected an integer >= 1, got {seeds!r}")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, numbers.Integral) or steps < 1):
        raise ValueError(f"steps: expected an integer >= 1 or None, got {steps!r}")
    for key in grid:
        if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
            raise ValueError(f"grid keys must be dotted scenario keys, got {key!r}")
    if steps is not None and "sim.steps" in grid:
        raise ValueError("steps and grid['sim.steps']: give one of them")
    axes = {key: _values(key, v) for key, v in grid.items()}
    runs = math.prod(len(v) for v in axes.values()) * int(seeds)
    if runs > RUNS_MAX:
        sizes = " x ".join(str(len(v)) for v in axes.values()) or "1"
        raise ValueError(f"grid and seeds: {sizes} points x {seeds} seeds is more than {RUNS_MAX} runs in one sweep")
    fixed: dict[str, Any] = {} if steps is None else {"sim.steps": int(steps)}

    # Bad input before any run: the scenario as given must load, every key must exist.
    base = Simulation.from_file(path, overrides=fixed or None)
    for key, values in axes.items():
        if not base.has_key(key):
            _check_key(path, key, values[0], fixed)
        _check_values(path, key, values, fixed)
    base_seed = base.seed
    del base

    keys = list(axes)
    points = list(itertools.product(*axes.values()))
    jobs = [(point, k) for point in points for k in range(int(seeds))]
    args = (
        [path] * len(jobs),
        [keys] * len(jobs),
        [list(p) for p, _ in jobs],
        [k for _, k in jobs],
        [base_seed] * len(jobs),
        [fixed] * len(jobs),
    )
    if executor is None:
        results = [_run(*a) for a in zip(*args, strict=True)]
    elif isinstance(executor, Executor):
        futures = [executor.submit(_run, *a) for a in zip(*args, strict=True)]
        try:
            results = [f.result() for f in futures]
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    elif _is_dask_client(executor):
        futures = executor.map(_run, *args, pure=False)
        try:
            results = executor.gather(futures)
        except BaseException:
            executor.cancel(futures)
            raise
    else:
        raise TypeError(
            f"executor: expected None, a concurrent.futures.Executor or a dask.distributed.Client, "
            f"got {type(executor).__name__}"
        )

    metric_cols = _metric_columns([m for _, m, _ in results])
    columns = [*keys, "seed", *metric_cols, "error"]
    rows = []
    for (point, _), (seed, metrics, error) in zip(jobs, results, strict=True):
        row: dict[str, Any] = dict(zip(keys, point, strict=True))
        row["seed"] = seed
        row.update({name: metrics.get(name) for name in metric_cols})
        row["error"] = error
        rows.append(row)
    if frame is None:
        try:
            import pandas  # noqa: F401
        except ImportError:
            frame = False
        else:
            frame = True
    if frame:
        import pandas as pd

        return pd.DataFrame(rows, columns=columns)
    return rows
