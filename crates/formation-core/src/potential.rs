//! Interaction potentials between robots (thesis 2.2.1) and the obstacle repulsion (3.3).
//!
//! Every interaction is a central force along `q̂_ij` (2.13): the force on robot i from j is
//! `F_i = −f(q_ij) q̂_ij`, so a positive magnitude `f` attracts and a negative one repels.
//! The magnitude is optionally scaled by the sin² bump β (2.15), which makes the force
//! continuous at the cutoff; without a bump the force is cut at `d1` (2.14).

use serde::{Deserialize, Serialize};

/// The profile of an interaction potential.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PotentialKind {
    /// V_I1, the parabolic well: `f = ξ (q − d0)` (2.12, 2.14).
    Quadratic,
    /// V_I2, the conic well `ξ |q − d0|`: constant magnitude `ξ` toward d0 (2.17, 2.18, with
    /// the sign of 2.13; the printed equations drop the absolute value).
    Conic,
    /// V_I3, Leonard & Fiorelli: `f = ξ (q² − d0³ / q)` (2.19, 2.20).
    #[default]
    CubicLog,
    /// The leader link descends a Rimon–Koditschek navigation function toward the leader
    /// (Appendix A, 6.1); sphere worlds only, and no central force.
    Navigation,
}

/// The sin² bump β(r; a, b) of eq. 2.15: 1 up to `a`, 0 beyond `b`, C¹ in between.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bump {
    /// Where the bump starts to fall (m).
    pub a: f64,
    /// Where it reaches zero (m); the interaction's cutoff.
    pub b: f64,
}

impl Bump {
    /// β(r), eq. 2.15.
    #[inline]
    pub fn value(&self, r: f64) -> f64 {
        if r <= self.a {
            1.0
        } else if r <= self.b {
            let s = (std::f64::consts::FRAC_PI_2 * (r - self.b) / (self.a - self.b)).sin();
            s * s
        } else {
            0.0
        }
    }
}

/// The numeric parameters of one link type, ready for the force pass (`Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkParams {
    /// Profile.
    pub kind: PotentialKind,
    /// Scaling factor ξ (N/m, N/m², or N for the conic well).
    pub xi: f64,
    /// Desired distance d0 (m).
    pub d0: f64,
    /// Range of influence d1 (m).
    pub d1: f64,
    /// Optional bump; when present its `b` is the cutoff.
    pub bump: Option<Bump>,
}

impl LinkParams {
    /// The distance beyond which the force is zero.
    #[inline]
    pub fn cutoff(&self) -> f64 {
        self.bump.map_or(self.d1, |b| b.b)
    }

    /// The force magnitude `f(r)` of eqs. 2.14, 2.16, 2.18 and 2.20: positive attracts.
    ///
    /// Defined for every `r ≥ 0`; at `r = 0` the cubic-log force is a large finite repulsion
    /// (r is floored at 1e-9 m), so coincident robots separate without NaN.
    #[inline]
    pub fn magnitude(&self, r: f64) -> f64 {
        if r > self.cutoff() {
            return 0.0;
        }
        let f = raw_magnitude(self.kind, self.xi, self.d0, r);
        match self.bump {
            Some(b) => f * b.value(r),
            None => f,
        }
    }

    /// The pair potential V(r), up to a constant, whose derivative is [`Self::magnitude`].
    ///
    /// Closed form without a bump (2.12, 2.17, 2.19, zero at d0); with a bump it is
    /// `−∫_r^b f(s) β(s) ds` by Gauss–Legendre quadrature (zero at and beyond b).
    pub fn potential(&self, r: f64) -> f64 {
        match self.bump {
            None if r > self.d1 => 0.0,
            None => {
                let (xi, d0) = (self.xi, self.d0);
                match self.kind {
                    PotentialKind::Quadratic => 0.5 * xi * (r - d0).powi(2),
                    PotentialKind::Conic => xi * (r - d0).abs(),
                    PotentialKind::CubicLog => {
                        let d03 = d0 * d0 * d0;
                        let r = r.max(1e-9);
                        xi * (r * r * r / 3.0 - d03 * r.ln() - d03 / 3.0 + d03 * d0.ln())
                    }
                    PotentialKind::Navigation => 0.0,
                }
            }
            Some(b) if r >= b.b => 0.0,
            // Split at a, where β's second derivative jumps, so each piece is smooth.
            Some(b) if r >= b.a => -integrate(|s| self.magnitude(s), r, b.b),
            Some(b) => -integrate(|s| self.magnitude(s), r, b.a) - integrate(|s| self.magnitude(s), b.a, b.b),
        }
    }
}

/// The unscaled magnitude of the three profiles.
#[inline(always)]
pub(crate) fn raw_magnitude(kind: PotentialKind, xi: f64, d0: f64, r: f64) -> f64 {
    match kind {
        PotentialKind::Quadratic => xi * (r - d0),
        PotentialKind::Conic => {
            if r > d0 {
                xi
            } else if r < d0 {
                -xi
            } else {
                0.0
            }
        }
        PotentialKind::CubicLog => {
            let r = r.max(1e-9);
            xi * (r * r - d0 * d0 * d0 / r)
        }
        PotentialKind::Navigation => 0.0,
    }
}

/// Composite 8-point Gauss–Legendre quadrature of `f` over `[lo, hi]` (64 panels).
fn integrate(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    const X: [f64; 4] =
        [0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_3];
    const W: [f64; 4] =
        [0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];
    const PANELS: usize = 64;
    let h = (hi - lo) / PANELS as f64;
    let mut sum = 0.0;
    for p in 0..PANELS {
        let mid = lo + (p as f64 + 0.5) * h;
        for k in 0..4 {
            let dx = 0.5 * h * X[k];
            sum += W[k] * (f(mid - dx) + f(mid + dx));
        }
    }
    0.5 * h * sum
}

/// Repulsion magnitude of one sonar reading, eq. 3.3: `η (1/d − 1/d_l) / d²` for `d ≤ d_l`.
///
/// The reading is floored at 1 mm so that contact gives a large finite push, never ∞.
#[inline]
pub fn repulsion_magnitude(eta: f64, dl: f64, d: f64) -> f64 {
    if d > dl {
        return 0.0;
    }
    let d = d.max(1e-3);
    eta * (1.0 / d - 1.0 / dl) / (d * d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(kind: PotentialKind, bump: Option<Bump>) -> LinkParams {
        LinkParams { kind, xi: 0.7, d0: 3.0, d1: 5.0, bump }
    }

    #[test]
    fn magnitudes_match_the_thesis_formulas() {
        let q = link(PotentialKind::Quadratic, None);
        assert_eq!(q.magnitude(4.0), 0.7);
        assert_eq!(q.magnitude(2.0), -0.7);
        assert_eq!(q.magnitude(5.0), 0.7 * 2.0);
        assert_eq!(q.magnitude(5.0001), 0.0);
        let c = link(PotentialKind::Conic, None);
        assert_eq!((c.magnitude(4.5), c.magnitude(0.5), c.magnitude(3.0)), (0.7, -0.7, 0.0));
        let l = link(PotentialKind::CubicLog, None);
        assert!((l.magnitude(2.0) - 0.7 * (4.0 - 27.0 / 2.0)).abs() < 1e-15);
        assert_eq!(l.magnitude(3.0), 0.0);
        assert!(l.magnitude(0.0).is_finite() && l.magnitude(0.0) < -1e9);
    }

    #[test]
    fn bump_is_c1_at_a_and_b() {
        let b = Bump { a: 4.0, b: 5.0 };
        let eps = 1e-7;
        for x in [b.a, b.b] {
            // Continuity of the value.
            assert!((b.value(x - eps) - b.value(x + eps)).abs() < 1e-6, "jump at {x}");
            // Continuity of the derivative: one-sided slopes agree (both are 0 here).
            let left = (b.value(x) - b.value(x - eps)) / eps;
            let right = (b.value(x + eps) - b.value(x)) / eps;
            assert!((left - right).abs() < 1e-5, "kink at {x}: {left} vs {right}");
        }
        // In between it really falls: β(a + (b−a)/2) = sin²(π/4) = 1/2.
        assert!((b.value(4.5) - 0.5).abs() < 1e-15);
        // The bumped force is continuous at the cutoff b, and is C¹ there too.
        let l = link(PotentialKind::CubicLog, Some(b));
        assert!(l.magnitude(5.0 - eps).abs() < 1e-6 && l.magnitude(5.0 + eps) == 0.0);
    }

    #[test]
    fn potential_is_the_antiderivative_of_the_force() {
        for kind in [PotentialKind::Quadratic, PotentialKind::CubicLog] {
            for bump in [None, Some(Bump { a: 4.0, b: 5.0 })] {
                let l = link(kind, bump);
                for r in [0.5, 1.7, 2.9, 3.4, 4.2, 4.8] {
                    let h = 1e-5;
                    let dv = (l.potential(r + h) - l.potential(r - h)) / (2.0 * h);
                    assert!((dv - l.magnitude(r)).abs() < 1e-6, "{kind:?} {bump:?} r={r}: {dv}");
                }
            }
        }
        // The minimum of every profile is at d0.
        let l = link(PotentialKind::CubicLog, None);
        assert!(l.potential(3.0).abs() < 1e-12 && l.potential(2.9) > 0.0 && l.potential(3.1) > 0.0);
    }

    #[test]
    fn repulsion_follows_eq_3_3() {
        assert_eq!(repulsion_magnitude(40.0, 2.0, 2.5), 0.0);
        assert_eq!(repulsion_magnitude(40.0, 2.0, 2.0), 0.0);
        assert!((repulsion_magnitude(40.0, 2.0, 1.0) - 40.0 * 0.5).abs() < 1e-12);
        assert!(repulsion_magnitude(40.0, 2.0, 0.0).is_finite());
    }
}
