"""The engine's step for holonomic followers, in NumPy (docs/ARCHITECTURE.md; crates/formation-core
src/sim/step.rs, sim/pairs.rs, potential.rs).

What it computes, for a robot leader at index 0 and followers 1..n−1, all at their centres:

    u_i = Σ_{j≥1, j≠i} F(q_j − q_i; vehicle) + F(q_0 − q_i; leader) − κ v_i
    F(d; link) = f(r) d / r,   r = |d|,   f(r) = ξ (r² − d0³ / r) for r ≤ d1, 0 beyond
    u_i ← sat(u_i, f_max);   v_i ← sat(v_i + u_i dt, v_max);   q_i ← q_i + v_i dt

(cubic-log potential V_I3, eq. 2.19/2.20, no bump; positive f attracts). The leader robot's
control is κ (v_cmd − v_0) with v_cmd = 0 (an empty path): it stays at rest.

Left out, on purpose:
* sonar. The comparison is the pair pass plus integration; the engine is timed with
  `[sonar] bearings_deg = []` for the same work (run.py also times it with the default
  ring, to show what sonar costs on an empty map).
* the nearest-neighbour distance the engine keeps for its metrics, and the metrics.
* coincident followers (r = 0 for i ≠ j): the engine pushes them apart along ±x; here
  they would give NaN. The benchmark states have none.

The pair pass is chunked by rows so that its temporaries hold about `chunk_elems` float64
each whatever N is (a handful of B × N buffers, allocated once): at N = 16 384 and the
default 2^16 elements, B = 4 rows and about 2.7 MB in all (2^16 was the fastest of
2^14..2^20 at N = 4 096 here).
"""

from __future__ import annotations

import numpy as np

from common import Params

DEFAULT_CHUNK = 1 << 16


class NumpyStep:
    """Preallocated buffers for an `n`-body state (leader + n − 1 followers)."""

    def __init__(self, params: Params, n: int, chunk_elems: int = DEFAULT_CHUNK):
        self.p = params
        self.n = n
        m = n - 1  # followers
        self.rows = max(1, min(m, chunk_elems // max(m, 1)))
        shape = (self.rows, m)
        self.dx = np.empty(shape)
        self.dy = np.empty(shape)
        self.r2 = np.empty(shape)
        self.t = np.empty(shape)
        self.mask = np.empty(shape, dtype=bool)
        self.fx = np.empty(n)
        self.fy = np.empty(n)

    def forces(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interaction + leader-link force on every follower (rows 1..n−1; row 0 is 0)."""
        p = self.p
        xs, ys = x[1:], y[1:]
        m = xs.size
        xi, d03, d1sq = p.vehicle.xi, p.vehicle.d0**3, p.vehicle.d1**2
        fx, fy = self.fx, self.fy
        fx[0] = fy[0] = 0.0
        for a in range(0, m, self.rows):
            b = min(a + self.rows, m)
            k = b - a
            dx, dy, r2, t, mask = self.dx[:k], self.dy[:k], self.r2[:k], self.t[:k], self.mask[:k]
            np.subtract(xs[None, :], xs[a:b, None], out=dx)
            np.subtract(ys[None, :], ys[a:b, None], out=dy)
            np.multiply(dx, dx, out=r2)
            np.multiply(dy, dy, out=t)
            r2 += t
            # f(r)/r = ξ (r − d0³/r²): the weight of d = q_j − q_i.
            with np.errstate(divide="ignore"):
                np.divide(d03, r2, out=t)  # +inf on the diagonal (r = 0), zeroed below
            np.subtract(np.sqrt(r2), t, out=t)
            t *= xi
            np.greater(r2, d1sq, out=mask)  # the cutoff at d1
            np.copyto(t, 0.0, where=mask)
            t[np.arange(k), np.arange(a, b)] = 0.0  # no self-interaction
            fx[1 + a : 1 + b] = np.einsum("ij,ij->i", t, dx)
            fy[1 + a : 1 + b] = np.einsum("ij,ij->i", t, dy)
        # Leader link, added last as in the engine.
        l = p.leader
        ldx, ldy = x[0] - xs, y[0] - ys
        r = np.hypot(ldx, ldy)
        rf = np.maximum(r, 1e-9)
        f = np.where(r > l.d1, 0.0, l.xi * (rf * rf - l.d0**3 / rf))
        w = np.divide(f, r, out=np.zeros_like(r), where=r > 0)
        fx[1:] += w * ldx
        fy[1:] += w * ldy
        return fx, fy

    def step(self, x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray) -> None:
        """One step of dt, in place."""
        p = self.p
        fx, fy = self.forces(x, y)
        ux = fx - p.kappa * vx  # the leader: κ (0 − v_0)
        uy = fy - p.kappa * vy
        ux, uy = saturate(ux, uy, p.f_max)
        nvx, nvy = saturate(vx + ux * p.dt, vy + uy * p.dt, p.v_max)
        vx[:] = nvx
        vy[:] = nvy
        x += nvx * p.dt
        y += nvy * p.dt


def saturate(ux: np.ndarray, uy: np.ndarray, limit: float) -> tuple[np.ndarray, np.ndarray]:
    """Scales each (ux, uy) down to length `limit` when longer (`limit = 0`: no limit)."""
    if limit <= 0.0:
        return ux, uy
    n = np.hypot(ux, uy)
    over = n > limit
    safe = np.where(over, n, 1.0)
    return np.where(over, ux * limit / safe, ux), np.where(over, uy * limit / safe, uy)
