"""The engine's step for holonomic followers, in Numba: the same physics as numpy_step.py
(read its docstring for the equations and what is left out), float64 throughout.

Variants of the pair pass, each a `prange` over followers (Numba's threads, one a core):

* `simple`: a line-for-line port of `interaction_force` in sim/pairs.rs: j in increasing
  order skipping i, `sqrt`, the cutoff as a branch, `f·dx/r` (one sqrt, three divisions
  a pair), the ±x direction for coincident robots. No fastmath: the same IEEE operations
  in the same order as the engine, so it gives the engine's bits.
* `best`: fastmath, branch-free: the weight `f/r = ξ (r − d0³/r²)` (one sqrt and one
  division a pair), the cutoff and i = j by a select, j over every follower so the loop is
  a plain reduction that LLVM vectorises (AVX2 here). No special case for coincident
  robots. fastmath reorders the sums: agreement is to rounding, not bit for bit.
* `sym` (extra, not asked for): `best` over the pairs j > i only, using Newton's third law;
  each of a fixed number of row blocks accumulates the reactions in its own force array,
  summed in block order afterwards, so half the pair evaluations and a result that does
  not depend on the thread count.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from common import Params


@njit(parallel=True, cache=True)
def _forces_simple(x, y, fx, fy, xi, d0, d1, lxi, ld0, ld1):
    n = x.size
    fx[0] = 0.0
    fy[0] = 0.0
    for i in prange(1, n):
        xi_, yi_ = x[i], y[i]
        sx = 0.0
        sy = 0.0
        for j in range(1, n):
            if j == i:
                continue
            dx = x[j] - xi_
            dy = y[j] - yi_
            r = math.sqrt(dx * dx + dy * dy)
            if r > d1:
                f = 0.0
            else:
                rr = max(r, 1e-9)
                f = xi * (rr * rr - d0 * d0 * d0 / rr)
            if r > 0.0:
                sx += f * dx / r
                sy += f * dy / r
            else:
                sx += f if i < j else -f
        # Leader link last, as in the engine.
        dx = x[0] - xi_
        dy = y[0] - yi_
        r = math.sqrt(dx * dx + dy * dy)
        if r > ld1:
            f = 0.0
        else:
            rr = max(r, 1e-9)
            f = lxi * (rr * rr - ld0 * ld0 * ld0 / rr)
        if r > 0.0:
            fx[i] = sx + f * dx / r
            fy[i] = sy + f * dy / r
        else:
            fx[i] = sx - f
            fy[i] = sy


@njit(inline="always", fastmath=True)
def _leader_link(dx, dy, lxi, ld03, ld1sq):
    r2 = dx * dx + dy * dy
    w = lxi * (math.sqrt(r2) - ld03 / max(r2, 1e-18))
    return w if (r2 <= ld1sq and r2 > 0.0) else 0.0


@njit(parallel=True, fastmath=True, cache=True)
def _forces_best(x, y, fx, fy, xi, d0, d1, lxi, ld0, ld1):
    n = x.size
    d03, d1sq = d0 * d0 * d0, d1 * d1
    ld03, ld1sq = ld0 * ld0 * ld0, ld1 * ld1
    fx[0] = 0.0
    fy[0] = 0.0
    for i in prange(1, n):
        xi_, yi_ = x[i], y[i]
        sx = 0.0
        sy = 0.0
        for j in range(1, n):
            dx = x[j] - xi_
            dy = y[j] - yi_
            r2 = dx * dx + dy * dy
            w = xi * (math.sqrt(r2) - d03 / max(r2, 1e-18))
            w = w if (r2 <= d1sq and r2 > 0.0) else 0.0
            sx += w * dx
            sy += w * dy
        dx = x[0] - xi_
        dy = y[0] - yi_
        w = _leader_link(dx, dy, lxi, ld03, ld1sq)
        fx[i] = sx + w * dx
        fy[i] = sy + w * dy


SYM_BLOCKS = 16  # fixed: the result does not depend on the number of threads


@njit(parallel=True, fastmath=True, cache=True)
def _forces_sym(x, y, fx, fy, acc_x, acc_y, bounds, xi, d0, d1, lxi, ld0, ld1):
    n = x.size
    d03, d1sq = d0 * d0 * d0, d1 * d1
    ld03, ld1sq = ld0 * ld0 * ld0, ld1 * ld1
    nb = bounds.size - 1
    for b in prange(nb):
        ax = acc_x[b]
        ay = acc_y[b]
        ax[:] = 0.0
        ay[:] = 0.0
        for i in range(bounds[b], bounds[b + 1]):
            xi_, yi_ = x[i], y[i]
            sx = 0.0
            sy = 0.0
            for j in range(i + 1, n):
                dx = x[j] - xi_
                dy = y[j] - yi_
                r2 = dx * dx + dy * dy
                w = xi * (math.sqrt(r2) - d03 / max(r2, 1e-18))
                w = w if (r2 <= d1sq and r2 > 0.0) else 0.0
                gx = w * dx
                gy = w * dy
                sx += gx
                sy += gy
                ax[j] -= gx
                ay[j] -= gy
            ax[i] += sx
            ay[i] += sy
    for i in prange(1, n):
        sx = 0.0
        sy = 0.0
        for b in range(nb):
            sx += acc_x[b, i]
            sy += acc_y[b, i]
        dx = x[0] - x[i]
        dy = y[0] - y[i]
        w = _leader_link(dx, dy, lxi, ld03, ld1sq)
        fx[i] = sx + w * dx
        fy[i] = sy + w * dy
    fx[0] = 0.0
    fy[0] = 0.0


@njit(parallel=True, cache=True)
def _integrate(x, y, vx, vy, fx, fy, kappa, f_max, v_max, dt):
    for i in prange(x.size):
        ux = fx[i] - kappa * vx[i]
        uy = fy[i] - kappa * vy[i]
        nu = math.hypot(ux, uy)
        if f_max > 0.0 and nu > f_max:
            ux = ux * f_max / nu
            uy = uy * f_max / nu
        wx = vx[i] + ux * dt
        wy = vy[i] + uy * dt
        nv = math.hypot(wx, wy)
        if v_max > 0.0 and nv > v_max:
            wx = wx * v_max / nv
            wy = wy * v_max / nv
        vx[i] = wx
        vy[i] = wy
        x[i] += wx * dt
        y[i] += wy * dt


def _sym_bounds(n: int, blocks: int) -> np.ndarray:
    """Row bounds over followers 1..n−1 with about equal pair counts (j > i) per block."""
    rows = np.arange(1, n)
    cum = np.cumsum(n - 1 - rows)  # pairs in rows 1..i
    targets = cum[-1] * np.arange(1, blocks) / blocks if n > 1 else np.zeros(blocks - 1)
    inner = rows[np.minimum(np.searchsorted(cum, targets), rows.size - 1)] + 1 if n > 1 else []
    return np.asarray([1, *inner, n], dtype=np.int64)


class NumbaStep:
    """One variant ("simple", "best" or "sym") for an `n`-body state."""

    VARIANTS = ("simple", "best", "sym")

    def __init__(self, params: Params, n: int, variant: str = "best"):
        if variant not in self.VARIANTS:
            raise ValueError(f"variant: expected one of {self.VARIANTS}, got {variant!r}")
        self.p = params
        self.variant = variant
        self.fx = np.zeros(n)
        self.fy = np.zeros(n)
        if variant == "sym":
            self.bounds = _sym_bounds(n, SYM_BLOCKS)
            self.acc_x = np.zeros((SYM_BLOCKS, n))
            self.acc_y = np.zeros((SYM_BLOCKS, n))

    def forces(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, v, l = self.p, self.p.vehicle, self.p.leader
        args = (v.xi, v.d0, v.d1, l.xi, l.d0, l.d1)
        if self.variant == "simple":
            _forces_simple(x, y, self.fx, self.fy, *args)
        elif self.variant == "best":
            _forces_best(x, y, self.fx, self.fy, *args)
        else:
            _forces_sym(x, y, self.fx, self.fy, self.acc_x, self.acc_y, self.bounds, *args)
        return self.fx, self.fy

    def step(self, x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray) -> None:
        p = self.p
        fx, fy = self.forces(x, y)
        _integrate(x, y, vx, vy, fx, fy, p.kappa, p.f_max, p.v_max, p.dt)


def threads() -> int:
    return numba.get_num_threads()
