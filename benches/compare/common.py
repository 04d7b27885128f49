"""Shared set-up of the side-by-side comparison: the parameters, the team, the world.

One `Params` holds every number of the step (docs/ARCHITECTURE.md, the engine's `StepParams`); the
same object writes the engine's scenario TOML (`scenario_toml`) and feeds the NumPy and
Numba steps, so the three are built from one source. Standard library and NumPy only.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os

import numpy as np


@dataclasses.dataclass(frozen=True)
class Link:
    """One link type of the cubic-log potential (V_I3, eq. 2.19/2.20), no bump."""

    xi: float = 0.05
    d0: float = 6.0
    d1: float = 100.0


@dataclasses.dataclass(frozen=True)
class Params:
    """The step's numbers; the defaults are the engine's (worlds/README.md) with the bench links."""

    dt: float = 0.01
    kappa: float = 2.0
    f_max: float = 40.0
    v_max: float = 6.0
    vehicle: Link = Link(xi=0.05, d0=1.5, d1=100.0)  # benches/step.rs
    leader: Link = Link(xi=0.05, d0=6.0, d1=100.0)  # Table 4.10


def lattice(n: int, pitch: float, center: tuple[float, float]) -> np.ndarray:
    """`n` followers on a square lattice of `pitch` metres centred on `center`, with the
    lattice site nearest the centre left free for the leader. Returns (n, 2) float64."""
    side = math.ceil(math.sqrt(n + 1))
    idx = np.arange(side * side)
    pts = np.stack([idx % side, idx // side], axis=1).astype(np.float64)
    pts = (pts - (side - 1) / 2.0) * pitch
    # Free the site nearest the centre (the leader stands there), then keep the n nearest.
    d = np.hypot(pts[:, 0], pts[:, 1])
    order = np.argsort(d, kind="stable")
    pts = pts[order[1 : n + 1]]
    # Row-major from the top-left, the engine's numbering has no bearing here (the list is
    # given explicitly); sort by y then x so the order is simple to read.
    pts = pts[np.lexsort((pts[:, 0], -pts[:, 1]))]
    return pts + np.asarray(center)


def bench_team(n: int) -> tuple[np.ndarray, np.ndarray, float]:
    """The comparison state for N = n followers: a lattice whose diameter stays below
    d1 = 100 m (every pair in range), pitch 0.55 m (radius 0.25 m: no contacts) up to
    N = 16 384. Returns (leader (2,), followers (n, 2), map side in metres)."""
    pitch = 0.55
    side_m = 100.0
    c = (side_m / 2.0, side_m / 2.0)
    followers = lattice(n, pitch, c)
    span = np.ptp(followers, axis=0)
    assert math.hypot(*span) < 100.0, f"N = {n}: the lattice spans {span} m, not every pair in range"
    return np.asarray(c, dtype=np.float64), followers, side_m


def check_team(n: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray, float]:
    """A small irregular state for the correctness check: `n` followers jittered on a
    lattice 1.3 m apart in a 40 m world, so a d1 of a few metres cuts many pairs."""
    rng = np.random.default_rng(seed)
    c = (20.0, 20.0)
    followers = lattice(n, 1.3, c) + rng.uniform(-0.3, 0.3, size=(n, 2))
    return np.asarray(c, dtype=np.float64), followers, 40.0


def scenario_toml(
    params: Params,
    leader: np.ndarray,
    followers: np.ndarray,
    map_path: str,
    resolution: float = 0.1,
    sonar: bool = False,
    kernel: str = "auto",
) -> str:
    """The engine scenario for this state: holonomic robots, a robot leader that stays put
    (empty path), random forces off, sonar off (`bearings_deg = []`) unless `sonar`, the pair
    kernel `kernel` (`sim.kernel`)."""
    fl = ", ".join(f"[{x!r}, {y!r}]" for x, y in followers.tolist())
    v, l = params.vehicle, params.leader
    sonar_line = "" if sonar else "[sonar]\nbearings_deg = []\n"
    return (
        f"[world]\nmap = {json.dumps(os.path.abspath(map_path))}\nresolution = {resolution!r}\n"
        f'[robots]\nkind = "holonomic"\nradius = 0.25\n'
        f'[leader]\nkind = "robot"\npath = []\n'
        f"[team]\nleader = [{float(leader[0])!r}, {float(leader[1])!r}]\nfollowers = [{fl}]\n"
        f'[links.vehicle]\npotential = "cubic-log"\nxi = {v.xi!r}\nd0 = {v.d0!r}\nd1 = {v.d1!r}\n'
        f'[links.leader]\npotential = "cubic-log"\nxi = {l.xi!r}\nd0 = {l.d0!r}\nd1 = {l.d1!r}\n'
        f"{sonar_line}"
        f"[random]\nmin = 0.0\nmax = 0.0\n"
        f"[sim]\ndt = {params.dt!r}\nkappa = {params.kappa!r}\nf_max = {params.f_max!r}\nv_max = {params.v_max!r}\n"
        f"kernel = {json.dumps(kernel)}\n"
    )


def initial_state(leader: np.ndarray, followers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, vx, vy) as contiguous float64 columns, leader at index 0, at rest."""
    q = np.vstack([leader[None, :], followers])
    x = np.ascontiguousarray(q[:, 0])
    y = np.ascontiguousarray(q[:, 1])
    return x, y, np.zeros_like(x), np.zeros_like(y)
