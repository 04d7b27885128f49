"""Drawing a simulation with matplotlib (an optional dependency: ``pip install matplotlib``).

:func:`plot` draws what the engine's own figures (the CLI's PNG and SVG) draw, in their
order and with their colours (``formation.PALETTE``, ``formation.GROUP_COLOURS``), from
``sim.scene()``. Importing this module does not import matplotlib; :func:`plot` does, and
raises an ``ImportError`` that says what to install when it is missing.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from formation._formation import GROUP_COLOURS, PALETTE

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

    from formation._formation import Simulation

__all__ = ["LAYERS", "plot"]

#: The layers :func:`plot` can draw, bottom to top (the robots are always drawn, above all
#: but the legend).
LAYERS = ("grid", "goal", "path", "tracks", "sonar", "links", "legend")

# Drawing order, bottom to top, as the engine paints: matplotlib sorts by zorder first.
_Z = {"grid": 0.0, "goal": 1.0, "path": 1.1, "tracks": 1.2, "sonar": 1.3, "links": 1.4, "robots": 2.0, "marks": 2.1}
# Link kinds with their colour key, legend name and line style, in the engine's legend order;
# it draws them in _LINK_ORDER, vehicle links first, so that the leader's links stay on top.
_LINKS = {
    "vehicle": ("link", "link", "solid"),
    "leader": ("leader_link", "leader link", "solid"),
    "tracking": ("tracking_link", "tracking link", "solid"),
    "broken": ("broken_link", "broken link", "dashed"),
}
_LINK_ORDER = ("vehicle", "broken", "leader", "tracking")
_TRACK_ALPHA = 0.55
_LINE_WIDTH = 0.8
# A heading mark reaches this many radii from the centre (the engine's figures do the same).
_HEADING_REACH = 1.5


def _pyplot() -> Any:
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "formation.plot needs matplotlib: pip install matplotlib (or pip install 'formation[plot]')"
        ) from e
    return plt


def _layers(layers: Iterable[str] | None, links: bool) -> set[str]:
    """The layer names to draw; a ValueError names any unknown one."""
    chosen = set(LAYERS) if layers is None else {layers} if isinstance(layers, str) else set(layers)
    unknown = sorted(chosen - set(LAYERS))
    if unknown:
        raise ValueError(f"plot: unknown layer(s) {', '.join(map(repr, unknown))}; the layers are {', '.join(LAYERS)}")
    if not links:
        chosen.discard("links")
    return chosen


def _tracks(tracks: npt.ArrayLike, n_rows: int) -> list[npt.NDArray[np.float64]]:
    """One (T_i, 2) array a robot, in ``sim.positions`` row order."""
    if isinstance(tracks, (list, tuple)) and tracks and np.ndim(tracks[0]) == 2:
        lines = [np.asarray(t, dtype=float) for t in tracks]
        bad = [t.shape for t in lines if t.ndim != 2 or t.shape[1] != 2]
        if bad:
            raise ValueError(f"tracks: expected (T_i, 2) arrays, got {bad[0]}")
    else:
        arr = np.asarray(tracks, dtype=float)
        if arr.ndim != 3 or arr.shape[2] != 2:
            raise ValueError(f"tracks: expected shape (T, N, 2), got {arr.shape}")
        lines = [arr[:, i, :] for i in range(arr.shape[1])]
    if len(lines) != n_rows:
        raise ValueError(f"tracks: expected {n_rows} tracks (one a row of sim.positions), got {len(lines)}")
    return lines


def _limits(
    sim: Simulation,
    scene: dict[str, Any],
    lines: list[npt.NDArray[np.float64]],
    view: tuple[float, float, float, float] | None,
    fit: str,
) -> tuple[float, float, float, float]:
    """The axes' (x0, x1, y0, y1): `view`, else the world or the team's bounding box."""
    if fit not in ("world", "team"):
        raise ValueError(f"plot: fit must be 'world' or 'team', got {fit!r}")
    if view is not None:
        v = tuple(float(x) for x in view)
        if len(v) != 4 or not all(np.isfinite(v)) or v[1] <= v[0] or v[3] <= v[2]:
            raise ValueError(f"plot: view must be finite (x0, x1, y0, y1) with x1 > x0 and y1 > y0, got {view!r}")
        return v[0], v[1], v[2], v[3]
    world = sim.extent
    if fit == "world":
        return world
    leader = scene["leader"]
    centres = np.vstack([np.asarray(scene["centers"], dtype=float).reshape(-1, 2), [leader["center"]]])
    radii = np.append(np.asarray(scene["radii"], dtype=float), float(leader["radius"]))[:, None]
    points = np.vstack([centres - radii, centres + radii, np.asarray(scene["leader_path"]).reshape(-1, 2), *lines])
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) == 0:
        return world
    lo, hi = points.min(axis=0), points.max(axis=0)
    margin = max(0.1 * float((hi - lo).max()), 1.0)
    x0, y0 = lo - margin
    x1, y1 = hi + margin
    # Never beyond the world's edge (nothing is drawn there), unless the team left it.
    clipped = (max(x0, world[0]), min(x1, world[1]), max(y0, world[2]), min(y1, world[3]))
    if clipped[1] > clipped[0] and clipped[3] > clipped[2]:
        return clipped
    return float(x0), float(x1), float(y0), float(y1)


def plot(
    sim: Simulation,
    ax: Axes | None = None,
    links: bool = True,
    tracks: npt.ArrayLike | None = None,
    layers: Iterable[str] | None = None,
    view: tuple[float, float, float, float] | None = None,
    fit: Literal["world", "team"] = "world",
    title: str | None = None,
) -> Axes:
    """Draws the simulation's current instant as the engine's figures do; returns the axes.

    Bottom to top, the layers (``layers``: names of :data:`LAYERS`, default all; an unknown
    name raises ``ValueError``; ``links=False`` leaves out ``"links"``):

    * ``"grid"``: the occupancy grid, free and obstacle cells, placed with ``sim.extent``.
    * ``"goal"``: the goal disc's outline. ``"path"``: the leader's remaining path, dashed.
    * ``"tracks"``: ``tracks``, past positions in ``sim.positions`` row order (the leader
      first when it is a body): an array-like of shape (T, N, 2) (e.g. ``np.stack`` of
      ``sim.positions`` collected in a ``sim.run`` callback), or a list of (T_i, 2) arrays,
      one a robot; each in its robot's colour, translucent.
    * ``"sonar"``: the sonar rays, from each robot's boundary to its echo.
    * ``"links"``: vehicle links, broken links (dashed), leader links, tracking links.
    * The robots, always: followers as discs in their colour group's colours, then the
      leader, a disc, or a cross when it is virtual; a differential robot also gets a
      heading mark (from the centre out to 1.5 radii, gid ``"headings"``) and a dot at its holonomic
      point (gid ``"hp"``).
    * ``"legend"``: one entry for each thing drawn.

    The limits are ``view`` (x0, x1, y0, y1) if given, else the world (``fit="world"``) or
    the robots, tracks and leader path with a 10 % margin, at least 1 m, inside the world
    (``fit="team"``). ``title`` becomes the axes' title; the time goes top right inside.
    """
    chosen = _layers(layers, links)
    plt = _pyplot()
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Ellipse

    scene = sim.scene()
    leader = scene["leader"]
    centres = np.asarray(scene["centers"], dtype=float).reshape(-1, 2)
    radii = np.asarray(scene["radii"], dtype=float)
    groups = np.asarray(scene["groups"], dtype=np.int64)
    fills = [GROUP_COLOURS[g % len(GROUP_COLOURS)][0] for g in groups]
    edges = [GROUP_COLOURS[g % len(GROUP_COLOURS)][1] for g in groups]
    body = bool(leader["body"])
    lines = _tracks(tracks, sim.n_robots) if tracks is not None and "tracks" in chosen else []
    x0, x1, y0, y1 = _limits(sim, scene, lines, view, fit)
    if ax is None:
        _, ax = plt.subplots()
    handles: list[Artist | tuple[Artist, ...]] = []
    labels: list[str] = []

    def entry(label: str, colour: str, **style: Any) -> None:
        handles.append(Line2D([], [], color=colour, **style))
        labels.append(label)

    if "grid" in chosen:
        ax.imshow(
            np.asarray(sim.occupancy(), dtype=np.uint8),
            extent=sim.extent,
            origin="upper",
            cmap=ListedColormap([PALETTE["free"], PALETTE["obstacle"]]),
            vmin=0,
            vmax=1,
            interpolation="nearest",
            zorder=_Z["grid"],
        )

    goal = scene["goal"] if "goal" in chosen else None
    if goal is not None:
        cx, cy, r = goal
        # An Ellipse, not a Circle: the Circle patches are the robots.
        ax.add_patch(Ellipse((cx, cy), 2 * r, 2 * r, fill=False, edgecolor=PALETTE["goal"], zorder=_Z["goal"]))

    path = np.asarray(scene["leader_path"], dtype=float).reshape(-1, 2)
    drew_path = "path" in chosen and len(path) >= 2
    if drew_path:
        ax.plot(path[:, 0], path[:, 1], linestyle="--", linewidth=_LINE_WIDTH, color=PALETTE["path"], zorder=_Z["path"])

    if lines:
        colours = ([PALETTE["leader"]] if body else []) + fills
        ax.add_collection(
            LineCollection(lines, colors=colours, linewidths=_LINE_WIDTH, alpha=_TRACK_ALPHA, zorder=_Z["tracks"])
        )

    sonar = np.asarray(scene["sonar"], dtype=float).reshape(-1, 2, 2)
    drew_sonar = "sonar" in chosen and len(sonar) > 0
    if drew_sonar:
        ax.add_collection(LineCollection(list(sonar), colors=PALETTE["sonar"], linewidths=0.5, zorder=_Z["sonar"]))

    drawn_links: set[str] = set()
    if "links" in chosen:
        for kind in _LINK_ORDER:
            colour, _, style = _LINKS[kind]
            segments = np.asarray(scene["links"][kind], dtype=float).reshape(-1, 2, 2)
            if len(segments):
                drawn_links.add(kind)
                ax.add_collection(
                    LineCollection(
                        list(segments), colors=PALETTE[colour], linewidths=_LINE_WIDTH, linestyles=style, zorder=_Z["links"]
                    )
                )

    for c, r, fill, edge in zip(centres, radii, fills, edges):
        ax.add_patch(Circle((c[0], c[1]), r, facecolor=fill, edgecolor=edge, linewidth=_LINE_WIDTH, zorder=_Z["robots"]))
    if body:
        ax.add_patch(
            Circle(
                tuple(leader["center"]),
                float(leader["radius"]),
                facecolor=PALETTE["leader"],
                edgecolor=PALETTE["leader_edge"],
                linewidth=_LINE_WIDTH,
                zorder=_Z["robots"],
            )
        )
    else:
        ax.plot([leader["center"][0]], [leader["center"][1]], marker="x", linestyle="none", color=PALETTE["leader"], zorder=_Z["robots"])

    # Differential robots: (centre, radius, heading, holonomic point, edge colour).
    diff = [
        (centres[i], radii[i], scene["headings"][i], scene["hp"][i], edges[i])
        for i in np.flatnonzero(np.asarray(scene["differential"], dtype=bool))
    ]
    if body and leader["differential"]:
        diff.append((leader["center"], leader["radius"], leader["heading"], leader["hp"], PALETTE["leader_edge"]))
    if diff:
        # As the engine: from the centre out to 1.5 radii, past the rim.
        marks = [
            [(c[0], c[1]), (c[0] + _HEADING_REACH * r * np.cos(h), c[1] + _HEADING_REACH * r * np.sin(h))]
            for c, r, h, _, _ in diff
        ]
        headings = LineCollection(marks, colors=[d[4] for d in diff], linewidths=_LINE_WIDTH, zorder=_Z["marks"])
        headings.set_gid("headings")
        ax.add_collection(headings)
        hp = np.array([d[3] for d in diff], dtype=float)
        ax.scatter(hp[:, 0], hp[:, 1], s=4, c=[d[4] for d in diff], zorder=_Z["marks"]).set_gid("hp")

    if "legend" in chosen:
        # The engine's entries, in its order.
        if body:
            entry("leader", PALETTE["leader_edge"], marker="o", linestyle="none", markerfacecolor=PALETTE["leader"])
        else:
            entry("virtual leader", PALETTE["leader"], marker="x", linestyle="none")
        # As the engine: one entry a group; when there are more groups than colours, one a
        # colour, naming the groups that share it.
        n_groups, n_colours = int(groups.max()) + 1 if len(groups) else 1, len(GROUP_COLOURS)
        for g in range(min(n_groups, n_colours)):
            fill, edge = GROUP_COLOURS[g]
            if n_groups == 1:
                label = "follower"
            elif n_groups <= n_colours:
                label = f"group {g + 1}"
            else:
                label = f"groups {g + 1}, {g + 1 + n_colours}, …"
            entry(label, edge, marker="o", linestyle="none", markerfacecolor=fill)
        if diff:
            # A disc with its holonomic point: two markers drawn over each other.
            fill, edge = GROUP_COLOURS[0]
            disc = Line2D([], [], color=edge, marker="o", linestyle="none", markerfacecolor=fill)
            handles.append((disc, Line2D([], [], color=edge, marker=".", markersize=4, linestyle="none")))
            labels.append("heading, HP")
        if "links" in chosen:
            for kind, (colour, label, style) in _LINKS.items():
                if kind in ("vehicle", "leader") or kind in drawn_links:
                    entry(label, PALETTE[colour], linestyle=style)
        if lines:
            if len(lines) > int(body):
                entry("track", GROUP_COLOURS[0][0], alpha=_TRACK_ALPHA)
            if body:
                entry("leader track", PALETTE["leader"], alpha=_TRACK_ALPHA)
        if drew_path:
            entry("leader path", PALETTE["path"], linestyle="--")
        if goal is not None:
            entry("goal", PALETTE["goal"], marker="o", linestyle="none", markerfacecolor="none")
        if drew_sonar:
            entry("sonar", PALETTE["sonar"], linewidth=0.5)
        # Below the axes, as the engine's figures have it: it never hides the team.
        ax.legend(
            handles,
            labels,
            fontsize="small",
            loc="upper center",
            bbox_to_anchor=(0.5, -0.12),
            ncol=min(len(labels), 5),
            frameon=False,
        )

    ax.text(
        0.98,
        0.98,
        f"t = {scene['time']:.1f} s",
        transform=ax.transAxes,
        ha="right",
        va="top",
        color=PALETTE["text"],
        bbox={"facecolor": PALETTE["panel"], "edgecolor": PALETTE["rule"], "linewidth": 0.5},
    )
    if title is not None:
        ax.set_title(title)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax
