"""formation: multi-robot formation control with artificial potential fields.

A Rust engine (``formation._formation``) under a small Python package::

    import formation
    sim = formation.Simulation.from_file("worlds/thesis/test08.toml", seed=1)
    sim.step(1000)                 # releases the GIL while stepping
    sim.positions                  # float64 (N, 2), a copy; the leader robot is row 0
    sim.metrics()                  # dict, the names of docs/ARCHITECTURE.md

Errors: ``FormationError`` is the root; ``ScenarioError`` and ``WorldError`` are also
``ValueError``; ``UnknownKeyError`` is the ``ScenarioError`` of a key the format does not
have; a missing scenario or map file raises ``FileNotFoundError``.
``formation.plot.plot(sim)`` draws a simulation with matplotlib (optional).
``formation.sweep(path, grid={"sim.kappa": [1.5, 2.0]}, seeds=2)`` runs a parameter sweep
(the CLI's ``sweep``), here, on a process pool or on a dask cluster.
``formation.VecSimulation(path, n_envs)`` steps batches of environments in Rust for
controllers and learning; ``formation.env`` wraps it as PettingZoo and Gymnasium
environments (``pip install pettingzoo gymnasium``). ``formation.png.write_png(path, pixels)``
writes an 8-bit RGB PNG, e.g. a bitmap world, with the standard library only.
"""

from formation._formation import (
    AUTO_KERNEL,
    GROUP_COLOURS,
    METRIC_NAMES,
    METRIC_OPTIONAL,
    PAIR_KERNELS,
    PALETTE,
    FormationError,
    ScenarioError,
    Simulation,
    UnknownKeyError,
    VecSimulation,
    WorldError,
    __version__,
)
from formation import plot
from formation.sweep import sweep

__all__ = [
    "AUTO_KERNEL",
    "GROUP_COLOURS",
    "METRIC_NAMES",
    "METRIC_OPTIONAL",
    "PAIR_KERNELS",
    "PALETTE",
    "FormationError",
    "ScenarioError",
    "Simulation",
    "UnknownKeyError",
    "VecSimulation",
    "WorldError",
    "__version__",
    "plot",
    "sweep",
]
