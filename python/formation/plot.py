"""Drawing a simulation with matplotlib (an optional dependency: ``pip install matplotlib``).

Importing this module does not import matplotlib; :func:`plot` does, and raises an
``ImportError`` that says what to install when it is missing.
"""

from __future__ import annotations

import tomllib
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from formation._formation import Simulation

__all__ = ["plot"]

LEADER_COLOUR = "red"
FOLLOWER_COLOUR = "green"
LINK_COLOUR = "0.5"


def _pyplot() -> Any:
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "formation.plot needs matplotlib: pip install matplotlib (or pip install 'formation[plot]')"
        ) from e
    return plt


def _link_cutoffs(sim: Simulation) -> tuple[float, float]:
    """The (vehicle, leader) link cutoffs d1 (m) of the effective scenario."""
    links = tomllib.loads(sim.scenario_toml()).get("links", {})
    return (
        float(links.get("vehicle", {}).get("d1", np.inf)),
        float(links.get("leader", {}).get("d1", np.inf)),
    )


def plot(
    sim: Simulation,
    ax: Axes | None = None,
    links: bool = True,
    tracks: Any = None,
) -> Axes:
    """Draws the world grid, the robots and their links; returns the axes.

    * The occupancy grid in grey, placed in metres with ``sim.extent``.
    * Robots as circles of their radius: the leader red, followers green. A virtual leader
      (no body) is a red cross.
    * With ``links``, a thin line for every pair of robots closer than their link's cutoff
      ``d1`` (vehicle–vehicle and vehicle–leader).
    * ``tracks``: past positions to draw as lines, an array-like of shape (T, N, 2) (e.g.
      ``np.stack`` of ``sim.positions`` collected in a ``sim.run`` callback), or a list of
      (T_i, 2) arrays, one per robot.
    """
    plt = _pyplot()
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    if ax is None:
        _, ax = plt.subplots()
    x0, x1, y0, y1 = sim.extent
    ax.imshow(
        sim.occupancy(),
        extent=(x0, x1, y0, y1),
        origin="upper",
        cmap="Greys",
        vmin=0,
        vmax=1,
        interpolation="nearest",
    )

    positions = sim.positions
    radii = sim.radii
    n = len(positions)
    leader_row = 0 if sim.leader_is_body else None
    leader = sim.leader_position

    if tracks is not None:
        if isinstance(tracks, (list, tuple)) and tracks and np.ndim(tracks[0]) == 2:
            lines = [np.asarray(t, dtype=float) for t in tracks]
        else:
            arr = np.asarray(tracks, dtype=float)
            if arr.ndim != 3 or arr.shape[2] != 2:
                raise ValueError(f"tracks: expected shape (T, N, 2), got {arr.shape}")
            lines = [arr[:, i, :] for i in range(arr.shape[1])]
        colours = [
            LEADER_COLOUR if i == leader_row else FOLLOWER_COLOUR for i in range(len(lines))
        ]
        ax.add_collection(LineCollection(lines, colors=colours, linewidths=0.8, alpha=0.6))

    if links and n + (leader_row is None) > 1:
        d1_vehicle, d1_leader = _link_cutoffs(sim)
        first = 0 if leader_row is None else 1
        followers = positions[first:]
        ii, jj = np.triu_indices(len(followers), k=1)
        near = np.hypot(*(followers[ii] - followers[jj]).T) < d1_vehicle
        segments = [np.stack([a, b]) for a, b in zip(followers[ii[near]], followers[jj[near]])]
        to_leader = np.hypot(*(followers - leader).T) < d1_leader
        segments += [np.stack([leader, p]) for p in followers[to_leader]]
        if segments:
            ax.add_collection(LineCollection(segments, colors=LINK_COLOUR, linewidths=0.6, zorder=2))

    for i in range(n):
        colour = LEADER_COLOUR if i == leader_row else FOLLOWER_COLOUR
        ax.add_patch(Circle(tuple(positions[i]), float(radii[i]), color=colour, zorder=3))
    if leader_row is None:
        ax.plot([leader[0]], [leader[1]], marker="x", color=LEADER_COLOUR, zorder=3)

    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"t = {sim.time:.2f} s")
    return ax
