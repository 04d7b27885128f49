//! `F64x8`: private to this module and built only inside [`run`], which its caller
//! enters after checking the CPU, so its intrinsics never meet a CPU without them.

use std::arch::x86_64::*;
use std::ops::{BitAnd, BitOr, Not};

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

register_arithmetic!(F64x8, _mm512_add_pd, _mm512_sub_pd, _mm512_mul_pd);

/// Eight lane bits.
#[derive(Clone, Copy)]
pub(super) struct Mask8(__mmask8);

// SAFETY (every `unsafe` block below): `F64x8` values exist only inside `run`, so the
// CPU has AVX-512F; the loads and stores stay inside their slices (asserted, or masked to
// the slice's length).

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
}

impl F64x8 {
    /// The lanes where `self` and `o` satisfy predicate `P` (`_CMP_GT_OQ`, …).
    #[inline(always)]
    fn compare<const P: i32>(self, o: Self) -> Mask8 {
        Mask8(unsafe { _mm512_cmp_pd_mask::<P>(self.0, o.0) })
    }
}
