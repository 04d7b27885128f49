//! The O(N²) interaction pass (thesis 2.2, eq. 2.13): for each follower the sum of the
//! central forces from every other follower and from the leader.
//!
//! Two entry points with the same result up to rounding:
//!
//! * [`interaction_force`], scalar, with a per-link closure (link breaking while tracking,
//!   thesis 3.3.2); its sum runs over j in increasing order.
//! * [`interaction_force_kept`], the common case where every vehicle link is kept: one
//!   `match` on the potential kind and the bump per robot, then a branch-free 4-lane SIMD
//!   loop over all followers (j = i included and discarded by a select) with one sqrt and
//!   one division a pair; the lanes are summed in a fixed order at the end.
//!
//! Either way each robot's sum is computed whole by one task in an order that depends only
//! on N, so results are bit-identical on any number of threads.

use wide::f64x4;

use crate::potential::{Bump, LinkParams, PotentialKind};
pub(crate) use crate::tracking::Link;

/// What the pass reads: positions at time t and the vehicle link.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairInputs<'a> {
    /// x of every body, leader at index 0.
    pub xs: &'a [f64],
    /// y of every body.
    pub ys: &'a [f64],
    /// Vehicle–vehicle link.
    pub vehicle: LinkParams,
    /// Whether the leader has a body (counts for the nearest distance).
    pub leader_is_body: bool,
}

/// Force on robot i from robot j at offset `(dx, dy) = q_j − q_i`: `F_i = −f(r) q̂_ij`.
///
/// Coincident robots use the fixed direction `q̂_ij = (sign(i − j), 0)`, which is
/// antisymmetric, so they separate and Newton's third law still holds.
#[inline(always)]
fn central(link: &LinkParams, dx: f64, dy: f64, i: usize, j: usize) -> (f64, f64, f64) {
    let r2 = dx * dx + dy * dy;
    let r = r2.sqrt();
    let f = link.magnitude(r);
    if r > 0.0 {
        (f * dx / r, f * dy / r, r)
    } else {
        let s = if i > j { -1.0 } else { 1.0 };
        (f * s, 0.0, 0.0)
    }
}

/// The interaction force on follower `i` (≥ 1): the vehicle links it keeps (`broken(j)`
/// drops the link to j, thesis 3.3.2) and its leader link `leader` toward `target` (the
/// leader, or the CAP while tracking). Also returns the distance to the nearest other body
/// and the number of links dropped.
#[inline]
pub(crate) fn interaction_force(
    p: &PairInputs<'_>,
    i: usize,
    target: [f64; 2],
    leader: &LinkParams,
    mut broken: impl FnMut(usize) -> Link,
) -> ([f64; 2], f64, u32) {
    let (xi, yi) = (p.xs[i], p.ys[i]);
    let (mut fx, mut fy) = (0.0, 0.0);
    let mut nearest = f64::INFINITY;
    let mut dropped = 0;
    let n = p.xs.len();
    for j in (1..i).chain(i + 1..n) {
        let (gx, gy, r) = central(&p.vehicle, p.xs[j] - xi, p.ys[j] - yi, i, j);
        nearest = nearest.min(r);
        match broken(j) {
            Link::Kept => {
                fx += gx;
                fy += gy;
            }
            Link::Dropped => dropped += 1,
            Link::RepulsiveOnly => {
                dropped += 1;
                // The pair force is along q̂_ij; keep it only where it pushes i away from j.
                if gx * (p.xs[j] - xi) + gy * (p.ys[j] - yi) < 0.0 {
                    fx += gx;
                    fy += gy;
                }
            }
        }
    }
    if p.leader_is_body {
        nearest = nearest.min((p.xs[0] - xi).hypot(p.ys[0] - yi));
    }
    let (gx, gy, _) = central(leader, target[0] - xi, target[1] - yi, i, 0);
    ([fx + gx, fy + gy], nearest, dropped)
}

/// The force weight `w(r) = f(r)/r` of one potential profile, four lanes at a time, so
/// that the pair force is `w·(dx, dy)`: one division a pair and no other.
trait Profile: Copy {
    /// `f(r)/r` where `r = √r2`. Lanes with `r2 = 0` may hold anything: the caller drops them.
    fn weight(self, r: f64x4, r2: f64x4) -> f64x4;
}

/// V_I3: `f/r = ξ (r − d0³/r²)`. [`crate::potential::raw_magnitude`] floors r at 1e-9 m;
/// [`row`] leaves rows with a neighbour that close to the scalar path.
#[derive(Clone, Copy)]
struct CubicLog {
    xi: f64x4,
    d03: f64x4,
}

impl Profile for CubicLog {
    #[inline(always)]
    fn weight(self, r: f64x4, r2: f64x4) -> f64x4 {
        self.xi * (r - self.d03 / r2)
    }
}

/// V_I1: `f/r = ξ (r − d0) / r`.
#[derive(Clone, Copy)]
struct Quadratic {
    xi: f64x4,
    d0: f64x4,
}

impl Profile for Quadratic {
    #[inline(always)]
    fn weight(self, r: f64x4, _r2: f64x4) -> f64x4 {
        self.xi * (r - self.d0) / r
    }
}

/// V_I2: `f/r = ±ξ / r` (`+` beyond d0, `−` inside it, 0 at d0 exactly).
#[derive(Clone, Copy)]
struct Conic {
    xi: f64x4,
    d0: f64x4,
}

impl Profile for Conic {
    #[inline(always)]
    fn weight(self, r: f64x4, _r2: f64x4) -> f64x4 {
        let f = r.simd_gt(self.d0).select(self.xi, f64x4::ZERO) - r.simd_lt(self.d0).select(self.xi, f64x4::ZERO);
        f / r
    }
}

/// Σ_j w(r_ij)·(q_j − q_i) over the followers `xs`, `ys` (robot i itself is `xs[i − 1]`),
/// and the distance to the nearest of them other than i; `None` when some j ≠ i is closer
/// than 1e-9 m, for the caller to redo with the scalar path: coincident robots (r = 0) take
/// its antisymmetric rule, and the cubic-log floor at 1e-9 m is applied there.
///
/// Branch-free: the cutoff is a select, and so is robot i's own lane (and the padding of the
/// last chunk), in the one chunk that holds it. A neighbour closer than the floor may make
/// its term infinite or NaN, but it also makes the nearest distance < 1e-9, which discards
/// the row. The four lanes are summed as `(l0 + l1) + (l2 + l3)` whatever the target's
/// vector width.
#[inline]
#[allow(clippy::too_many_arguments)]
fn row<P: Profile, const BUMP: bool>(
    profile: P,
    bump: Bump,
    cutoff: f64,
    xs: &[f64],
    ys: &[f64],
    i: usize,
    xi: f64,
    yi: f64,
) -> Option<(f64, f64, f64)> {
    const ZERO: f64x4 = f64x4::ZERO;
    const FLOOR: f64 = 1e-9;
    let (x0, y0) = (f64x4::splat(xi), f64x4::splat(yi));
    let cut = f64x4::splat(cutoff);
    let (a, b) = (f64x4::splat(bump.a), f64x4::splat(bump.b));
    let inf = f64x4::splat(f64::INFINITY);
    let (mut fx, mut fy, mut near) = (ZERO, ZERO, inf);
    // `skip`: the lanes to leave out (a mask); ZERO outside robot i's chunk.
    let mut lanes = |x: f64x4, y: f64x4, skip: f64x4| {
        // The same operations as the scalar path up to r, so r (and the nearest) are exact.
        let (dx, dy) = (x - x0, y - y0);
        let r2 = dx * dx + dy * dy;
        let r = r2.sqrt();
        let mut w = profile.weight(r, r2);
        if BUMP {
            // β is 1 up to a and 0 beyond b = the cutoff: only the band between needs sin².
            if (r.simd_gt(a) & r.simd_le(b) & !skip).any() {
                w *= f64x4::new(r.to_array().map(|r| bump.value(r)));
            }
        }
        // `r > cutoff` rather than `r ≤ cutoff`: a NaN position propagates, as in the scalar path.
        let w = (r.simd_gt(cut) | skip).select(ZERO, w);
        fx += w * dx;
        fy += w * dy;
        near = skip.select(inf, r).fast_min(near);
    };
    let lane = f64x4::new([0.0, 1.0, 2.0, 3.0]);
    let k = i - 1;
    let own = lane.simd_eq(f64x4::splat((k % 4) as f64));
    let (xc, yc) = (xs.chunks_exact(4), ys.chunks_exact(4));
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (c, (x, y)) in xc.zip(yc).enumerate() {
        let (x, y) = (f64x4::new([x[0], x[1], x[2], x[3]]), f64x4::new([y[0], y[1], y[2], y[3]]));
        if c == k / 4 { lanes(x, y, own) } else { lanes(x, y, ZERO) }
    }
    // The last partial chunk, padded with robot i's own position.
    if !xr.is_empty() {
        let (mut x, mut y) = ([xi; 4], [yi; 4]);
        x[..xr.len()].copy_from_slice(xr);
        y[..yr.len()].copy_from_slice(yr);
        let pad = lane.simd_ge(f64x4::splat(xr.len() as f64));
        let skip = if k >= xs.len() - xr.len() { own | pad } else { pad };
        lanes(f64x4::new(x), f64x4::new(y), skip);
    }
    let nearest = near.to_array().into_iter().fold(f64::INFINITY, |m, r| if r < m { r } else { m });
    if nearest < FLOOR {
        return None;
    }
    let sum = |v: f64x4| {
        let [l0, l1, l2, l3] = v.to_array();
        (l0 + l1) + (l2 + l3)
    };
    Some((sum(fx), sum(fy), nearest))
}

/// [`interaction_force`] with every vehicle link kept (`|_| Link::Kept`, tracking off), by
/// the SIMD kernel [`row`]: the same force up to rounding (~1e-15 relative to the sum of
/// the terms' magnitudes), the same nearest distance exactly, no link dropped.
///
/// A robot with a neighbour closer than 1e-9 m (coincident robots, r = 0: rare, the start
/// can have them and the dynamics separate them) takes the scalar path whole, so the
/// antisymmetric rule `q̂_ij = (sign(i − j), 0)` and the cubic-log floor apply exactly as
/// there.
#[inline]
pub(crate) fn interaction_force_kept(
    p: &PairInputs<'_>,
    i: usize,
    target: [f64; 2],
    leader: &LinkParams,
) -> ([f64; 2], f64, u32) {
    let (xi, yi) = (p.xs[i], p.ys[i]);
    let v = &p.vehicle;
    let (xs, ys) = (&p.xs[1..], &p.ys[1..]);
    let (xi4, d0) = (f64x4::splat(v.xi), f64x4::splat(v.d0));
    let cutoff = v.cutoff();
    let no_bump = Bump { a: f64::INFINITY, b: f64::INFINITY };
    let d03 = f64x4::splat(v.d0 * v.d0 * v.d0);
    let sums = match (v.kind, v.bump) {
        (PotentialKind::CubicLog, None) => {
            row::<_, false>(CubicLog { xi: xi4, d03 }, no_bump, cutoff, xs, ys, i, xi, yi)
        }
        (PotentialKind::CubicLog, Some(b)) => row::<_, true>(CubicLog { xi: xi4, d03 }, b, cutoff, xs, ys, i, xi, yi),
        (PotentialKind::Quadratic, None) => {
            row::<_, false>(Quadratic { xi: xi4, d0 }, no_bump, cutoff, xs, ys, i, xi, yi)
        }
        (PotentialKind::Quadratic, Some(b)) => row::<_, true>(Quadratic { xi: xi4, d0 }, b, cutoff, xs, ys, i, xi, yi),
        (PotentialKind::Conic, None) => row::<_, false>(Conic { xi: xi4, d0 }, no_bump, cutoff, xs, ys, i, xi, yi),
        (PotentialKind::Conic, Some(b)) => row::<_, true>(Conic { xi: xi4, d0 }, b, cutoff, xs, ys, i, xi, yi),
        // A leader-link kind only (validation refuses it between vehicles): no fast path.
        (PotentialKind::Navigation, _) => None,
    };
    // A neighbour closer than 1e-9 m (or no fast path): the scalar path, whole.
    let Some((fx, fy, mut nearest)) = sums else {
        return interaction_force(p, i, target, leader, |_| Link::Kept);
    };
    if p.leader_is_body {
        nearest = nearest.min((p.xs[0] - xi).hypot(p.ys[0] - yi));
    }
    let (gx, gy, _) = central(leader, target[0] - xi, target[1] - yi, i, 0);
    ([fx + gx, fy + gy], nearest, 0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::potential::{Bump, PotentialKind};
    use rand::{RngExt, SeedableRng};

    #[test]
    fn internal_forces_sum_to_zero() {
        // Without leader link, damping and obstacles the pair forces cancel (Newton III).
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        for kind in [PotentialKind::Quadratic, PotentialKind::Conic, PotentialKind::CubicLog] {
            let n = 40;
            let mut xs: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
            let ys: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
            xs[7] = xs[3]; // two coincident robots
            let mut ys = ys;
            ys[7] = ys[3];
            let link = LinkParams { kind, xi: 0.8, d0: 3.0, d1: 12.0, bump: Some(Bump { a: 9.0, b: 12.0 }) };
            let zero = LinkParams { xi: 0.0, ..link };
            let p = PairInputs { xs: &xs, ys: &ys, vehicle: link, leader_is_body: false };
            let (mut sx, mut sy, mut scale) = (0.0, 0.0, 0.0);
            for i in 1..n {
                let ([fx, fy], _, _) = interaction_force(&p, i, [xs[0], ys[0]], &zero, |_| Link::Kept);
                assert!(fx.is_finite() && fy.is_finite());
                sx += fx;
                sy += fy;
                scale += fx.abs() + fy.abs();
            }
            assert!(scale > 1.0, "{kind:?}: forces vanished");
            assert!(sx.abs() <= 1e-12 * scale && sy.abs() <= 1e-12 * scale, "{kind:?}: net ({sx}, {sy}) of {scale}");
        }
    }

    /// A random team for the agreement tests: spread over ±spread so that many pairs are
    /// beyond a 12 m cutoff, with coincident pairs (one of them with the leader), a pair
    /// closer than the cubic-log floor (1e-9 m), one just beyond it, and one inside the
    /// bump's band.
    fn random_team(rng: &mut rand_pcg::Pcg64, n: usize, spread: f64) -> (Vec<f64>, Vec<f64>) {
        let mut xs: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
        let mut ys: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
        if n > 8 {
            (xs[7], ys[7]) = (xs[3], ys[3]);
            (xs[8], ys[8]) = (xs[3], ys[3]);
            (xs[5], ys[5]) = (xs[0], ys[0]);
            (xs[6], ys[6]) = (xs[2] + 3e-12, ys[2] - 4e-12);
            (xs[4], ys[4]) = (xs[1] + 10.5, ys[1]);
        }
        if n > 10 {
            (xs[10], ys[10]) = (xs[9] - 1.2e-9, ys[9] + 1.6e-9);
        }
        (xs, ys)
    }

    #[test]
    fn simd_kernel_agrees_with_the_scalar_one() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut rows = [0usize; 2]; // [SIMD, scalar fallback]
        for kind in [PotentialKind::Quadratic, PotentialKind::Conic, PotentialKind::CubicLog] {
            for bump in [None, Some(Bump { a: 9.0, b: 12.0 })] {
                for n in [2, 3, 4, 5, 6, 9, 10, 11, 12, 13, 40, 67] {
                    for leader_is_body in [false, true] {
                        let (xs, ys) = random_team(&mut rng, n, 15.0);
                        let link = LinkParams { kind, xi: 0.8, d0: 3.0, d1: 12.0, bump };
                        let leader = LinkParams { d0: 5.0, d1: 20.0, ..link };
                        let p = PairInputs { xs: &xs, ys: &ys, vehicle: link, leader_is_body };
                        let target = [xs[0] + 0.5, ys[0] - 0.25];
                        for i in 1..n {
                            let scalar = interaction_force(&p, i, target, &leader, |_| Link::Kept);
                            let fast = interaction_force_kept(&p, i, target, &leader);
                            let r = |x: f64, y: f64| (x - xs[i]).hypot(y - ys[i]);
                            // Coincident robots, or closer than the cubic-log floor.
                            let close = (1..n).any(|j| j != i && r(xs[j], ys[j]) < 1e-9);
                            rows[usize::from(close)] += 1;
                            if close {
                                assert_eq!(
                                    fast, scalar,
                                    "{kind:?} {bump:?} n={n} i={i}: the fallback is the scalar path"
                                );
                                continue;
                            }
                            // Relative to the sum of the terms' magnitudes.
                            let scale =
                                (1..n).filter(|&j| j != i).map(|j| link.magnitude(r(xs[j], ys[j])).abs()).sum::<f64>()
                                    + leader.magnitude(r(target[0], target[1])).abs();
                            let err = (fast.0[0] - scalar.0[0]).abs().max((fast.0[1] - scalar.0[1]).abs());
                            assert!(
                                err <= 1e-12 * scale,
                                "{kind:?} {bump:?} n={n} i={i}: {:?} vs {:?} (scale {scale})",
                                fast.0,
                                scalar.0
                            );
                            assert_eq!(fast.1, scalar.1, "{kind:?} {bump:?} n={n} i={i}: nearest");
                            assert_eq!((fast.2, scalar.2), (0, 0));
                        }
                    }
                }
            }
        }
        assert!(rows[0] > 1000 && rows[1] > 50, "both paths exercised: {rows:?}");
    }

    #[test]
    fn simd_kernel_forces_sum_to_zero() {
        // Newton III for the fast path too, coincident robots (the scalar fallback) included.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(6);
        for kind in [PotentialKind::Quadratic, PotentialKind::Conic, PotentialKind::CubicLog] {
            for bump in [None, Some(Bump { a: 9.0, b: 12.0 })] {
                let (xs, ys) = random_team(&mut rng, 41, 10.0);
                let link = LinkParams { kind, xi: 0.8, d0: 3.0, d1: 12.0, bump };
                let zero = LinkParams { xi: 0.0, ..link };
                let p = PairInputs { xs: &xs, ys: &ys, vehicle: link, leader_is_body: false };
                let (mut sx, mut sy, mut scale) = (0.0, 0.0, 0.0);
                for i in 1..xs.len() {
                    let ([fx, fy], _, _) = interaction_force_kept(&p, i, [xs[0], ys[0]], &zero);
                    assert!(fx.is_finite() && fy.is_finite());
                    sx += fx;
                    sy += fy;
                    scale += fx.abs() + fy.abs();
                }
                assert!(scale > 1.0, "{kind:?}: forces vanished");
                assert!(
                    sx.abs() <= 1e-12 * scale && sy.abs() <= 1e-12 * scale,
                    "{kind:?}: net ({sx}, {sy}) of {scale}"
                );
            }
        }
    }
}
