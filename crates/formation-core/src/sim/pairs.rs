//! The O(N²) interaction pass (thesis 2.2, eq. 2.13): for each follower the sum of the
//! central forces from every other follower and from the leader.
//!
//! Each robot's sum runs over j in increasing order whatever the thread that computes it,
//! so results are bit-identical on any number of threads.

use crate::potential::LinkParams;

/// What the pass reads: positions at time t and the two link types.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairInputs<'a> {
    /// x of every body, leader at index 0.
    pub xs: &'a [f64],
    /// y of every body.
    pub ys: &'a [f64],
    /// Vehicle–vehicle link.
    pub vehicle: LinkParams,
    /// Vehicle–leader link.
    pub leader: LinkParams,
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

/// The interaction force on follower `i` (≥ 1) and its distance to the nearest other body.
pub(crate) fn interaction_force(p: &PairInputs<'_>, i: usize) -> ([f64; 2], f64) {
    let (xi, yi) = (p.xs[i], p.ys[i]);
    let (mut fx, mut fy) = (0.0, 0.0);
    let mut nearest = f64::INFINITY;
    let n = p.xs.len();
    for j in (1..i).chain(i + 1..n) {
        let (gx, gy, r) = central(&p.vehicle, p.xs[j] - xi, p.ys[j] - yi, i, j);
        fx += gx;
        fy += gy;
        nearest = nearest.min(r);
    }
    let (gx, gy, r) = central(&p.leader, p.xs[0] - xi, p.ys[0] - yi, i, 0);
    if p.leader_is_body {
        nearest = nearest.min(r);
    }
    ([fx + gx, fy + gy], nearest)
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
            let p = PairInputs { xs: &xs, ys: &ys, vehicle: link, leader: zero, leader_is_body: false };
            let (mut sx, mut sy, mut scale) = (0.0, 0.0, 0.0);
            for i in 1..n {
                let ([fx, fy], _) = interaction_force(&p, i);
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
