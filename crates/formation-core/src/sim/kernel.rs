//! The vector kernel of the pair passes (thesis 2.2, eq. 2.13): a potential's force weight
//! `w(r) = f(r)/r` as a [`Profile`] over SIMD lanes ([`super::simd`]), the exact r² bounds
//! of a link's distances ([`SquaredBounds`]), one robot's row constants ([`Kernel`]) and
//! running sums ([`Lanes`]), and [`with_profile`], which monomorphises a computation over the
//! potential and the bump. [`super::pairs`] (a row per robot) and [`super::mutual`] (each
//! pair once) both run on it and on nothing of each other's.

use super::simd::Vector;
use crate::potential::{Bump, LinkParams, PotentialKind};

/// The force weight `w(r) = f(r)/r` of one potential profile, a vector of pairs at a time,
/// so that the pair force is `w·(dx, dy)`: from `r²` and `1/r`, with no square root or
/// division of its own.
pub(super) trait Profile: Copy + Send + Sync {
    /// `f(r)/r` from `r2 = r²` and `inv = 1/r`. Lanes with `r = 0` may hold anything: the
    /// caller drops them.
    fn weight<V: Vector>(self, r2: V, inv: V) -> V;
}

/// V_I3: `f/r = ξ (r − d0³/r²) = ξ (1/r) (r² − d0³ (1/r))`.
/// [`crate::potential::raw_magnitude`] floors r at 1e-9 m; [`super::pairs::interaction_force_fast`]
/// leaves rows with a neighbour that close to the scalar path.
#[derive(Clone, Copy)]
pub(super) struct CubicLog {
    xi: f64,
    d03: f64,
}

impl Profile for CubicLog {
    #[inline(always)]
    fn weight<V: Vector>(self, r2: V, inv: V) -> V {
        V::splat(self.d03).neg_mul_add(inv, r2) * (V::splat(self.xi) * inv)
    }
}

/// V_I1: `f/r = ξ (r − d0) / r = ξ − ξ d0 (1/r)`.
#[derive(Clone, Copy)]
pub(super) struct Quadratic {
    xi: f64,
    xi_d0: f64,
}

impl Profile for Quadratic {
    #[inline(always)]
    fn weight<V: Vector>(self, _r2: V, inv: V) -> V {
        V::splat(self.xi_d0).neg_mul_add(inv, V::splat(self.xi))
    }
}

/// V_I2: `f/r = ±ξ / r` (`+` beyond d0, `−` inside it, 0 at d0 exactly), the sides told by
/// `r²` as exactly as the scalar path's `r`.
#[derive(Clone, Copy)]
pub(super) struct Conic {
    xi: f64,
    beyond: f64,
    inside: f64,
}

impl Profile for Conic {
    #[inline(always)]
    fn weight<V: Vector>(self, r2: V, inv: V) -> V {
        let (xi, zero) = (V::splat(self.xi), V::splat(0.0));
        (V::select(r2.gt(V::splat(self.beyond)), xi, zero) - V::select(r2.lt(V::splat(self.inside)), xi, zero)) * inv
    }
}

/// The largest `r²` whose square root is at most `d`: `r² > squared_at_most(d)` exactly
/// when `√r² > d` (√ correctly rounded, as the scalar path takes it), whichever way a
/// kernel approximates `√r²`.
pub(super) fn squared_at_most(d: f64) -> f64 {
    if !d.is_finite() || d <= 0.0 {
        return d * d.abs();
    }
    let mut d2 = d * d;
    while d2.sqrt() > d {
        d2 = d2.next_down();
    }
    while d2.next_up().sqrt() <= d {
        d2 = d2.next_up();
    }
    d2
}

/// The least `r²` whose square root is at least `d`: `r² < squared_at_least(d)` exactly
/// when `√r² < d`.
fn squared_at_least(d: f64) -> f64 {
    if !d.is_finite() || d <= 0.0 {
        return d * d.abs();
    }
    let mut d2 = d * d;
    while d2.sqrt() < d {
        d2 = d2.next_up();
    }
    while d2.next_down().sqrt() >= d {
        d2 = d2.next_down();
    }
    d2
}

/// A link's distances as exact bounds on r² (cutoff, bump band, d0), computed once a pass:
/// each takes a few square roots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SquaredBounds {
    /// `r > cutoff` exactly when `r² > cut2`.
    cut2: f64,
    /// The bump's band `a < r ≤ b` as `band2[0] < r² ≤ band2[1]` (infinite without a bump).
    band2: [f64; 2],
    /// `r > d0` exactly when `r² > d0_2[0]`, `r < d0` when `r² < d0_2[1]`.
    d0_2: [f64; 2],
}

impl SquaredBounds {
    pub(crate) fn new(link: &LinkParams) -> Self {
        let band = link.bump.map_or([f64::INFINITY; 2], |b| [b.a, b.b]);
        Self {
            cut2: squared_at_most(link.cutoff()),
            band2: band.map(squared_at_most),
            d0_2: [squared_at_most(link.d0), squared_at_least(link.d0)],
        }
    }
}

/// The constants of one robot's SIMD row.
#[derive(Clone, Copy)]
pub(super) struct Kernel<P, V> {
    profile: P,
    bump: Bump,
    /// The bump's band `a < r ≤ b` as bounds on r².
    band2: [f64; 2],
    cut2: V,
    pub x0: V,
    pub y0: V,
    /// Robot i's class and group (GROUPS only).
    class: V,
    group: V,
    /// Whether unlinked pairs keep their repulsive part.
    repulsive: bool,
}

/// Running sums, a lane each: force, and the least `r²` of all and of another group.
#[derive(Clone, Copy)]
pub(super) struct Lanes<V> {
    pub fx: V,
    pub fy: V,
    pub near2: V,
    pub(super) other2: V,
}

impl<V: Vector> Lanes<V> {
    #[inline(always)]
    pub(super) fn empty() -> Self {
        let (zero, inf) = (V::splat(0.0), V::splat(f64::INFINITY));
        Self { fx: zero, fy: zero, near2: inf, other2: inf }
    }
}

impl<P: Profile, V: Vector> Kernel<P, V> {
    /// Robot i's row constants, at `(x0, y0)`, for the link `link` of `profile` (`bounds`
    /// its [`SquaredBounds`]).
    #[inline(always)]
    pub(super) fn new(profile: P, link: &LinkParams, bounds: &SquaredBounds, x0: f64, y0: f64) -> Self {
        Self {
            profile,
            bump: link.bump.unwrap_or(Bump { a: f64::INFINITY, b: f64::INFINITY }),
            band2: bounds.band2,
            cut2: V::splat(bounds.cut2),
            x0: V::splat(x0),
            y0: V::splat(y0),
            class: V::splat(0.0),
            group: V::splat(0.0),
            repulsive: false,
        }
    }

    /// The same constants for a robot of topology class `class` and group `group` in a
    /// team whose unlinked pairs keep their repulsive part when `repulsive`.
    #[inline(always)]
    pub(super) fn in_topology(self, class: f64, group: f64, repulsive: bool) -> Self {
        Self { class: V::splat(class), group: V::splat(group), repulsive, ..self }
    }

    /// The same constants for a robot at `(x0, y0)`.
    #[inline(always)]
    pub(super) fn at(&self, x0: f64, y0: f64) -> Self {
        Self { x0: V::splat(x0), y0: V::splat(y0), ..*self }
    }

    /// The weights `w = f(r)/r` of `B` vectors of candidates at offsets `(dx, dy)` from
    /// robot i, and their `r²`; zero beyond the cutoff and in the lanes `skip` masks.
    ///
    /// `r² = dx² + dy²` with the scalar path's operations, so the distances compared with
    /// the cutoff and the nearest distances (`√` of the least `r²`) are exact. A neighbour
    /// closer than 1e-9 m may make its weight infinite or NaN: the callers discard a row
    /// whose nearest distance is that small.
    ///
    /// In three phases over the `B` vectors (`r²`, then `1/r`, then the weights), so that the
    /// inverse roots' long dependency chains sit side by side in the instruction stream and
    /// the CPU overlaps them: one vector at a time, the chain of one vector filled the
    /// out-of-order window and left the arithmetic units idle. The results are the same bits
    /// for any `B`.
    #[inline(always)]
    pub(super) fn weights<const BUMP: bool, const B: usize>(
        &self,
        dx: [V; B],
        dy: [V; B],
        skip: [V::Mask; B],
    ) -> ([V; B], [V; B]) {
        // Loops, not `array::from_fn` or `map`: their closures would not be compiled with the
        // wider vectors.
        let (mut r2, mut inv, mut w) = ([V::splat(0.0); B], [V::splat(0.0); B], [V::splat(0.0); B]);
        for b in 0..B {
            r2[b] = dx[b] * dx[b] + dy[b] * dy[b];
        }
        for b in 0..B {
            inv[b] = V::inverse_root(r2[b]);
        }
        for b in 0..B {
            let (r2, skip) = (r2[b], skip[b]);
            let mut wb = self.profile.weight(r2, inv[b]);
            if BUMP {
                // β is 1 up to a and 0 beyond b = the cutoff: only the band between needs sin².
                let [a2, b2] = self.band2.map(V::splat);
                if V::any(r2.gt(a2) & r2.le(b2) & !skip) {
                    wb = wb * r2.map(|r2| self.bump.value(r2.sqrt()));
                }
            }
            // `r² > cut²` rather than `r² ≤ cut²`: a NaN position propagates, as in the scalar path.
            w[b] = V::select(r2.gt(self.cut2) | skip, V::splat(0.0), wb);
        }
        (w, r2)
    }

    /// One vector of candidates; `skip` masks the lanes to leave out.
    ///
    /// Branch-free: the cutoff, the unlinked pairs and the skipped lanes are selects.
    #[inline(always)]
    fn chunk<const BUMP: bool, const GROUPS: bool>(
        &self,
        acc: &mut Lanes<V>,
        x: V,
        y: V,
        [class, group]: [V; 2],
        skip: V::Mask,
    ) {
        let (zero, inf) = (V::splat(0.0), V::splat(f64::INFINITY));
        let (dx, dy) = (x - self.x0, y - self.y0);
        let ([mut w], [r2]) = self.weights::<BUMP, 1>([dx], [dy], [skip]);
        if GROUPS {
            // Unlinked robots (a group leader's own members among them) repel or are ignored.
            let unlinked = if self.repulsive { V::select(w.lt(zero), w, zero) } else { zero };
            w = V::select(class.eq(self.class), w, unlinked);
            acc.other2 = V::select(skip | group.eq(self.group), inf, r2).min(acc.other2);
        }
        acc.fx = w.mul_add(dx, acc.fx);
        acc.fy = w.mul_add(dy, acc.fy);
        acc.near2 = V::select(skip, inf, r2).min(acc.near2);
    }

    /// A run of candidates (the topology's `lanes` read only with GROUPS), leaving out the
    /// entries at positions `skips` (`usize::MAX` for none). The last partial vector is
    /// padded with robot i's own position and masked.
    #[inline(always)]
    pub(super) fn run<const BUMP: bool, const GROUPS: bool>(
        &self,
        acc: &mut Lanes<V>,
        xs: &[f64],
        ys: &[f64],
        lanes: [&[f64]; 2],
        skips: [usize; 2],
    ) {
        let w = V::LANES;
        let mask = |c: usize| {
            let one = |s: usize| if s / w == c { V::lane(s % w) } else { V::none() };
            one(skips[0]) | one(skips[1])
        };
        let full = xs.len() / w;
        let (skip0, skip1) = (skips[0] / w, skips[1] / w);
        // `chunks_exact` so that the x and y loads carry no bounds checks.
        for (c, (x, y)) in xs.chunks_exact(w).zip(ys.chunks_exact(w)).enumerate() {
            let skip = if c == skip0 || c == skip1 { mask(c) } else { V::none() };
            let cols = if GROUPS { lanes.map(|v| V::load(&v[w * c..])) } else { [V::splat(0.0); 2] };
            self.chunk::<BUMP, GROUPS>(acc, V::load(x), V::load(y), cols, skip);
        }
        let rest = xs.len() - w * full;
        if rest > 0 {
            let tail = |v: &[f64], fill: f64| V::load_partial(&v[w * full..], fill);
            let skip = V::from_lane(rest) | mask(full);
            let (x0, y0) = (self.x0.least(), self.y0.least());
            let cols = if GROUPS { lanes.map(|v| tail(v, -1.0)) } else { [V::splat(0.0); 2] };
            self.chunk::<BUMP, GROUPS>(acc, tail(xs, x0), tail(ys, y0), cols, skip);
        }
    }
}

/// Rows with a neighbour closer than this (m) are left to the scalar path.
pub(super) const FLOOR: f64 = 1e-9;

/// A computation generic over the pair profile and the bump's presence, which
/// [`with_profile`] monomorphises.
pub(super) trait ForProfile {
    type Output;
    fn run<P: Profile, const BUMP: bool>(self, profile: P) -> Self::Output;
}

/// Runs `f` with the profile of `link` (`bounds` its [`SquaredBounds`]): one `match`, six
/// monomorphised copies of `f`, none with a dispatch inside. `None` for a leader-link kind
/// (navigation), which has no profile between vehicles (validation refuses it there).
#[inline]
pub(super) fn with_profile<F: ForProfile>(link: &LinkParams, bounds: &SquaredBounds, f: F) -> Option<F::Output> {
    let (xi, d0) = (link.xi, link.d0);
    let cubic = CubicLog { xi, d03: d0 * d0 * d0 };
    let quadratic = Quadratic { xi, xi_d0: xi * d0 };
    let [beyond, inside] = bounds.d0_2;
    let conic = Conic { xi, beyond, inside };
    Some(match (link.kind, link.bump.is_some()) {
        (PotentialKind::CubicLog, false) => f.run::<_, false>(cubic),
        (PotentialKind::CubicLog, true) => f.run::<_, true>(cubic),
        (PotentialKind::Quadratic, false) => f.run::<_, false>(quadratic),
        (PotentialKind::Quadratic, true) => f.run::<_, true>(quadratic),
        (PotentialKind::Conic, false) => f.run::<_, false>(conic),
        (PotentialKind::Conic, true) => f.run::<_, true>(conic),
        (PotentialKind::Navigation, _) => return None,
    })
}

#[cfg(test)]
mod tests {
    use rand::{RngExt as _, SeedableRng};

    use super::*;

    #[test]
    fn squared_bounds_decide_as_the_square_root_does() {
        // For r² within 40 ulps of d², `r² > at_most(d)` is `√r² > d` and `r² < at_least(d)`
        // is `√r² < d`, for d of every size; and the degenerate d alike.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(21);
        let mut ds: Vec<f64> = (0..2000).map(|_| 10f64.powf(rng.random_range(-6.0..6.0))).collect();
        ds.extend([1.0, 2.0, 3.0, 0.1, 1.5, 100.0, 4.0 * 1.5]);
        for d in ds {
            let (most, least) = (squared_at_most(d), squared_at_least(d));
            let mut r2 = (d * d).next_down();
            for _ in 0..20 {
                r2 = r2.next_down();
            }
            for _ in 0..41 {
                assert_eq!(r2 > most, r2.sqrt() > d, "d = {d}, r² = {r2}");
                assert_eq!(r2 < least, r2.sqrt() < d, "d = {d}, r² = {r2}");
                r2 = r2.next_up();
            }
        }
        for d in [0.0, f64::INFINITY] {
            for r2 in [0.0, 1e-300, 1.0, 1e300, f64::INFINITY] {
                assert_eq!(r2 > squared_at_most(d), r2.sqrt() > d, "d = {d}, r² = {r2}");
                assert_eq!(r2 < squared_at_least(d), r2.sqrt() < d, "d = {d}, r² = {r2}");
            }
        }
    }
}
