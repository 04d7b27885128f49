//! The O(N²) interaction pass (thesis 2.2, eq. 2.13): for each follower the sum of the
//! central forces from every other follower and from the leader.
//!
//! Each robot's sum runs over j in increasing order whatever the thread that computes it,
//! so results are bit-identical on any number of threads.

use crate::potential::LinkParams;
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
}
