//! The vector types the pair kernels run on, chosen at run time.
//!
//! * [`f64x4`] (the `wide` crate): four lanes on any target; one square root and one
//!   division a pair, both correctly rounded, so every target gives the same bits.
//! * `F64x8` (x86-64 with AVX-512F, detected at run time): eight lanes, and no square root
//!   or division at all: `1/r = 1/√r²` from `vrsqrt14pd` (relative error < 2⁻¹⁴, its results
//!   fixed by the instruction's definition) refined by the binomial series to within a few
//!   units in the last place, and fused multiply-adds. The kernels keep what must be exact
//!   (the distances compared with cutoffs and d0, and the nearest distances) on `r²`, which
//!   both types compute with the same unfused operations as the scalar path.
//!
//! [`with_vector`] picks the widest type the machine has (`sim.kernel = "auto"`), the same
//! way for every entry point (CLI, Python, benches), so a machine gives the same bits
//! whoever asks; machines without AVX-512 and with it differ in the last bits of forces.
//! `sim.kernel = "portable"` keeps to [`f64x4`]: the same bits everywhere.

use std::ops::{Add, AddAssign, BitAnd, BitOr, Mul, Not, Sub};

use wide::f64x4;

use crate::scenario::PairKernel;

/// Lanes of f64 and the operations the pair kernels need.
pub(super) trait Vector:
    Copy + Send + Sync + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + AddAssign
{
    /// A lane mask.
    type Mask: Copy + BitOr<Output = Self::Mask> + BitAnd<Output = Self::Mask> + Not<Output = Self::Mask>;
    /// Lanes.
    const LANES: usize;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// The first `LANES` values of `v` (`v.len() ≥ LANES`).
    fn load(v: &[f64]) -> Self;
    /// `v`'s values (fewer than `LANES`), the lanes past them `fill`.
    fn load_partial(v: &[f64], fill: f64) -> Self;
    /// Writes the first `out.len()` lanes (≤ `LANES`).
    fn store(self, out: &mut [f64]);
    /// Lanes where `self > o` (false where either is NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// Lanes where `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// Lanes where `self ≤ o`.
    fn le(self, o: Self) -> Self::Mask;
    /// Lanes where `self == o`.
    fn eq(self, o: Self) -> Self::Mask;
    /// No lane.
    fn none() -> Self::Mask;
    /// Lane `k` alone (none when `k ≥ LANES`).
    fn lane(k: usize) -> Self::Mask;
    /// The lanes from `k` on.
    fn from_lane(k: usize) -> Self::Mask;
    /// Whether any lane is set.
    fn any(m: Self::Mask) -> bool;
    /// `yes` where `m`, else `no`.
    fn select(m: Self::Mask, yes: Self, no: Self) -> Self;
    /// The lane-wise least (`o` where either is NaN, as `minpd`).
    fn min(self, o: Self) -> Self;
    /// `1/√x` for `x > 0`: `1/√x` correctly rounded twice for `f64x4`, within a few ulps for
    /// `F64x8`.
    fn inverse_root(x: Self) -> Self;
    /// `self·b + c`: fused where the type has fused multiply-adds (`F64x8`).
    fn mul_add(self, b: Self, c: Self) -> Self;
    /// `c − self·b`: fused where the type has fused multiply-adds (`F64x8`).
    fn neg_mul_add(self, b: Self, c: Self) -> Self;
    /// The sum of the lanes in a fixed order: pairs of neighbours, then pairs of those.
    fn sum(self) -> f64;
    /// The least lane.
    fn least(self) -> f64;
    /// `f` of every lane.
    fn map(self, f: impl Fn(f64) -> f64) -> Self;
}

impl Vector for f64x4 {
    type Mask = f64x4;
    const LANES: usize = 4;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        f64x4::splat(v)
    }
    #[inline(always)]
    fn load(v: &[f64]) -> Self {
        f64x4::new([v[0], v[1], v[2], v[3]])
    }
    #[inline(always)]
    fn load_partial(v: &[f64], fill: f64) -> Self {
        let mut a = [fill; 4];
        a[..v.len()].copy_from_slice(v);
        f64x4::new(a)
    }
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        let n = out.len();
        out.copy_from_slice(&self.to_array()[..n]);
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self {
        self.simd_gt(o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        self.simd_lt(o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self {
        self.simd_le(o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Self {
        self.simd_eq(o)
    }
    #[inline(always)]
    fn none() -> Self {
        f64x4::ZERO
    }
    #[inline(always)]
    fn lane(k: usize) -> Self {
        f64x4::new([0.0, 1.0, 2.0, 3.0]).simd_eq(f64x4::splat(k as f64))
    }
    #[inline(always)]
    fn from_lane(k: usize) -> Self {
        f64x4::new([0.0, 1.0, 2.0, 3.0]).simd_ge(f64x4::splat(k as f64))
    }
    #[inline(always)]
    fn any(m: Self) -> bool {
        m.any()
    }
    #[inline(always)]
    fn select(m: Self, yes: Self, no: Self) -> Self {
        m.select(yes, no)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.fast_min(o)
    }
    #[inline(always)]
    fn inverse_root(x: Self) -> Self {
        f64x4::ONE / x.sqrt()
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        self * b + c
    }
    #[inline(always)]
    fn neg_mul_add(self, b: Self, c: Self) -> Self {
        c - self * b
    }
    #[inline(always)]
    fn sum(self) -> f64 {
        let [l0, l1, l2, l3] = self.to_array();
        (l0 + l1) + (l2 + l3)
    }
    #[inline(always)]
    fn least(self) -> f64 {
        self.to_array().into_iter().fold(f64::INFINITY, |m, r| if r < m { r } else { m })
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        f64x4::new(self.to_array().map(f))
    }
}

/// A computation generic over the vector type, which [`with_vector`] runs with the widest
/// one the machine has.
pub(super) trait ForVector {
    type Output;
    fn run<V: Vector>(self) -> Self::Output;
}

/// Runs `f` with `F64x8` where `kernel` is auto and the CPU has AVX-512F, else with
/// [`f64x4`]. The check is one cached load; call it inside each parallel task (a rayon
/// closure is a function of its own, compiled without the wider instructions unless it is
/// inside the dispatch).
#[inline(always)]
pub(super) fn with_vector<F: ForVector>(kernel: PairKernel, f: F) -> F::Output {
    #[cfg(target_arch = "x86_64")]
    if kernel == PairKernel::Auto && std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F, checked on the line above.
        return unsafe { avx512::run(f) };
    }
    f.run::<f64x4>()
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    //! `F64x8`: private to this module and built only inside [`run`], which its caller
    //! enters after checking the CPU, so its intrinsics never meet a CPU without them.

    use std::arch::x86_64::*;
    use std::ops::{Add, AddAssign, BitAnd, BitOr, Mul, Not, Sub};

    use super::{ForVector, Vector};

    /// Runs `f` on eight lanes; everything `f` inlines is compiled with AVX-512F.
    ///
    /// # Safety
    /// The CPU must have AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn run<F: ForVector>(f: F) -> F::Output {
        f.run::<F64x8>()
    }

    /// Eight f64 lanes in a zmm register.
    #[derive(Clone, Copy)]
    pub(super) struct F64x8(__m512d);

    /// Eight lane bits.
    #[derive(Clone, Copy)]
    pub(super) struct Mask8(__mmask8);

    // SAFETY (every `unsafe` block below): `F64x8` values exist only inside `run`, so the
    // CPU has AVX-512F; the loads and stores stay inside their slices (asserted, or masked to
    // the slice's length).

    impl Add for F64x8 {
        type Output = Self;
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            Self(unsafe { _mm512_add_pd(self.0, o.0) })
        }
    }

    impl AddAssign for F64x8 {
        #[inline(always)]
        fn add_assign(&mut self, o: Self) {
            *self = *self + o;
        }
    }

    impl Sub for F64x8 {
        type Output = Self;
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            Self(unsafe { _mm512_sub_pd(self.0, o.0) })
        }
    }

    impl Mul for F64x8 {
        type Output = Self;
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            Self(unsafe { _mm512_mul_pd(self.0, o.0) })
        }
    }

    impl BitOr for Mask8 {
        type Output = Self;
        #[inline(always)]
        fn bitor(self, o: Self) -> Self {
            Self(self.0 | o.0)
        }
    }

    impl BitAnd for Mask8 {
        type Output = Self;
        #[inline(always)]
        fn bitand(self, o: Self) -> Self {
            Self(self.0 & o.0)
        }
    }

    impl Not for Mask8 {
        type Output = Self;
        #[inline(always)]
        fn not(self) -> Self {
            Self(!self.0)
        }
    }

    /// The mask of the first `n` lanes (`n ≤ 8`).
    #[inline(always)]
    fn first(n: usize) -> __mmask8 {
        ((1u16 << n) - 1) as __mmask8
    }

    impl Vector for F64x8 {
        type Mask = Mask8;
        const LANES: usize = 8;
        #[inline(always)]
        fn splat(v: f64) -> Self {
            Self(unsafe { _mm512_set1_pd(v) })
        }
        #[inline(always)]
        fn load(v: &[f64]) -> Self {
            assert!(v.len() >= 8);
            Self(unsafe { _mm512_loadu_pd(v.as_ptr()) })
        }
        #[inline(always)]
        fn load_partial(v: &[f64], fill: f64) -> Self {
            let n = v.len().min(8);
            Self(unsafe { _mm512_mask_loadu_pd(_mm512_set1_pd(fill), first(n), v.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, out: &mut [f64]) {
            let n = out.len().min(8);
            unsafe { _mm512_mask_storeu_pd(out.as_mut_ptr(), first(n), self.0) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Mask8 {
            self.compare::<_CMP_GT_OQ>(o)
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Mask8 {
            self.compare::<_CMP_LT_OQ>(o)
        }
        #[inline(always)]
        fn le(self, o: Self) -> Mask8 {
            self.compare::<_CMP_LE_OQ>(o)
        }
        #[inline(always)]
        fn eq(self, o: Self) -> Mask8 {
            self.compare::<_CMP_EQ_OQ>(o)
        }
        #[inline(always)]
        fn none() -> Mask8 {
            Mask8(0)
        }
        #[inline(always)]
        fn lane(k: usize) -> Mask8 {
            Mask8(if k < 8 { 1 << k } else { 0 })
        }
        #[inline(always)]
        fn from_lane(k: usize) -> Mask8 {
            Mask8(!first(k.min(8)))
        }
        #[inline(always)]
        fn any(m: Mask8) -> bool {
            m.0 != 0
        }
        #[inline(always)]
        fn select(m: Mask8, yes: Self, no: Self) -> Self {
            Self(unsafe { _mm512_mask_blend_pd(m.0, no.0, yes.0) })
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            Self(unsafe { _mm512_min_pd(self.0, o.0) })
        }
        /// `y₀ ≈ 1/√x` by `vrsqrt14pd`, then with `e = 1 − x y₀²` (|e| < 2⁻¹³)
        /// `1/√x = y₀ (1 − e)^(−1/2) = y₀ (1 + e/2 + 3e²/8 + 5e³/16 + …)`: the terms kept leave
        /// a truncation below 35e⁴/128 < 2⁻⁵³, and Estrin's scheme keeps the chain short.
        #[inline(always)]
        fn inverse_root(x: Self) -> Self {
            unsafe {
                let y0 = _mm512_rsqrt14_pd(x.0);
                let e = _mm512_fnmadd_pd(x.0, _mm512_mul_pd(y0, y0), _mm512_set1_pd(1.0));
                let e2 = _mm512_mul_pd(e, e);
                let high = _mm512_fmadd_pd(e, _mm512_set1_pd(5.0 / 16.0), _mm512_set1_pd(3.0 / 8.0));
                let series = _mm512_fmadd_pd(e2, high, _mm512_mul_pd(e, _mm512_set1_pd(0.5)));
                Self(_mm512_fmadd_pd(y0, series, y0))
            }
        }
        #[inline(always)]
        fn mul_add(self, b: Self, c: Self) -> Self {
            Self(unsafe { _mm512_fmadd_pd(self.0, b.0, c.0) })
        }
        #[inline(always)]
        fn neg_mul_add(self, b: Self, c: Self) -> Self {
            Self(unsafe { _mm512_fnmadd_pd(self.0, b.0, c.0) })
        }
        #[inline(always)]
        fn sum(self) -> f64 {
            let l = self.lanes();
            ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]))
        }
        #[inline(always)]
        fn least(self) -> f64 {
            self.lanes().into_iter().fold(f64::INFINITY, |m, r| if r < m { r } else { m })
        }
        #[inline(always)]
        fn map(self, f: impl Fn(f64) -> f64) -> Self {
            let l = self.lanes().map(f);
            Self(unsafe { _mm512_loadu_pd(l.as_ptr()) })
        }
    }

    impl F64x8 {
        /// The lanes where `self` and `o` satisfy predicate `P` (`_CMP_GT_OQ`, …).
        #[inline(always)]
        fn compare<const P: i32>(self, o: Self) -> Mask8 {
            Mask8(unsafe { _mm512_cmp_pd_mask::<P>(self.0, o.0) })
        }

        #[inline(always)]
        fn lanes(self) -> [f64; 8] {
            let mut l = [0.0; 8];
            unsafe { _mm512_storeu_pd(l.as_mut_ptr(), self.0) };
            l
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks every operation of the machine's vector type against scalar arithmetic.
    struct Ops;

    impl ForVector for Ops {
        type Output = usize;
        fn run<V: Vector>(self) -> usize {
            let n = V::LANES;
            let a: Vec<f64> = (0..n).map(|k| 1.5 + k as f64).collect();
            let b: Vec<f64> = (0..n).map(|k| 4.0 - k as f64).collect();
            let (va, vb) = (V::load(&a), V::load(&b));
            let out = |v: V| {
                let mut o = vec![0.0; n];
                v.store(&mut o);
                o
            };
            for (k, ((s, d), p)) in out(va + vb).iter().zip(out(va - vb)).zip(out(va * vb)).enumerate() {
                assert_eq!((*s, d, p), (a[k] + b[k], a[k] - b[k], a[k] * b[k]));
            }
            let m = V::gt(va, vb);
            let chosen = out(V::select(m, va, vb));
            for k in 0..n {
                assert_eq!(chosen[k], if a[k] > b[k] { a[k] } else { b[k] }, "lane {k}");
                assert_eq!(out(V::select(V::lane(k), va, vb))[k], a[k]);
                assert_eq!(out(V::select(V::from_lane(k), va, vb))[..k], b[..k]);
            }
            assert_eq!(out(va.min(vb)), a.iter().zip(&b).map(|(x, y)| x.min(*y)).collect::<Vec<_>>());
            assert!(!V::any(V::none()) && V::any(V::lane(n - 1)) && !V::any(V::lane(n)));
            assert!(V::any(V::lt(va, vb)) && V::any(V::le(va, va)) && V::any(V::eq(vb, vb)));
            let part = out(V::load_partial(&a[..n - 1], -7.0));
            assert_eq!((&part[..n - 1], part[n - 1]), (&a[..n - 1], -7.0));
            let mut short = vec![0.0; n - 2];
            va.store(&mut short);
            assert_eq!(short, a[..n - 2]);
            let pairs: f64 = a.chunks(2).map(|p| p[0] + p[1]).collect::<Vec<_>>().chunks(2).map(|q| q[0] + q[1]).sum();
            assert_eq!(va.sum(), pairs);
            assert_eq!(vb.least(), 4.0 - (n - 1) as f64);
            assert_eq!(out(va.map(|x| x * 3.0)), a.iter().map(|x| x * 3.0).collect::<Vec<_>>());
            let (fused, unfused) = (out(va.mul_add(vb, va)), out(va.neg_mul_add(vb, va)));
            for k in 0..n {
                assert_eq!((fused[k], unfused[k]), (a[k] * b[k] + a[k], a[k] - a[k] * b[k]), "exact in these lanes");
            }
            // 1/√x to a few ulps over 600 decades of x, ten values a decade.
            let mut worst = 0.0f64;
            for e in -3000..3000 {
                let xs: Vec<f64> = (0..n).map(|k| (1.0 + 0.123 * k as f64) * 10f64.powf(e as f64 / 10.0)).collect();
                for (x, inv) in xs.iter().zip(out(V::inverse_root(V::load(&xs)))) {
                    worst = worst.max((inv * x.sqrt() - 1.0).abs());
                }
            }
            assert!(worst <= 3.0 * f64::EPSILON, "1/√ off by {worst}");
            n
        }
    }

    #[test]
    fn vector_operations_match_scalar_arithmetic() {
        assert_eq!(Ops.run::<f64x4>(), 4);
        assert_eq!(with_vector(PairKernel::Portable, Ops), 4);
        let lanes = with_vector(PairKernel::Auto, Ops);
        #[cfg(target_arch = "x86_64")]
        assert_eq!(lanes, if std::arch::is_x86_feature_detected!("avx512f") { 8 } else { 4 });
    }
}
