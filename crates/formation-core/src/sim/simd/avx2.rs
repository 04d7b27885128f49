//! `F64x4Avx`: four f64 lanes in one ymm register (AVX2, detected at run time), private to
//! this module and built only inside [`run`], which its caller enters after checking the CPU.
//!
//! The same operations as the portable [`wide::f64x4`] (which a default x86-64 build keeps
//! to SSE2, two registers a vector): a correctly rounded square root and division for `1/r`,
//! and multiplies and adds unfused, so the two give the same bits, in half the instructions.
//!
//! Measured on the AVX2-only AMD EPYC (benches/README.md), one thread, all pairs at
//! N = 4 096: `vsqrtpd`/`vdivpd` 12.0–12.8 ms a step; an f32 estimate (`vsqrtps`, `vdivps`,
//! correctly rounded) refined by the binomial series 17–19 ms (the extra arithmetic costs
//! more than the divider it spares); fused multiply-adds within the noise of unfused ones
//! (12.0–12.8 against 12.6–13.4 ms), so they are left out and the bits kept.

use std::arch::x86_64::*;
use std::ops::{BitAnd, BitOr, Not};

use super::{ForVector, Vector};

/// Runs `f` on four lanes; everything `f` inlines is compiled with AVX2.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn run<F: ForVector>(f: F) -> F::Output {
    f.run::<F64x4Avx>()
}

/// Four f64 lanes in a ymm register.
#[derive(Clone, Copy)]
pub(super) struct F64x4Avx(__m256d);

register_arithmetic!(F64x4Avx, _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd);

/// Four lane masks: all ones where set, zero where not.
#[derive(Clone, Copy)]
pub(super) struct Mask4(__m256d);

// SAFETY (every `unsafe` block below): `F64x4Avx` and `Mask4` values exist only inside
// `run`, so the CPU has AVX2; the loads and stores stay inside their slices
// (asserted, or through a copy of the slice's length).

impl BitOr for Mask4 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        Self(unsafe { _mm256_or_pd(self.0, o.0) })
    }
}

impl BitAnd for Mask4 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Self(unsafe { _mm256_and_pd(self.0, o.0) })
    }
}

impl Not for Mask4 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Self(unsafe { _mm256_xor_pd(self.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) })
    }
}

/// The lanes' indices, 0 to 3.
#[inline(always)]
fn indices() -> __m256d {
    unsafe { _mm256_set_pd(3.0, 2.0, 1.0, 0.0) }
}

impl Vector for F64x4Avx {
    type Mask = Mask4;
    const LANES: usize = 4;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Self(unsafe { _mm256_set1_pd(v) })
    }
    #[inline(always)]
    fn load(v: &[f64]) -> Self {
        assert!(v.len() >= 4);
        Self(unsafe { _mm256_loadu_pd(v.as_ptr()) })
    }
    #[inline(always)]
    fn load_partial(v: &[f64], fill: f64) -> Self {
        let mut a = [fill; 4];
        let n = v.len().min(4);
        a[..n].copy_from_slice(&v[..n]);
        Self(unsafe { _mm256_loadu_pd(a.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        if out.len() >= 4 {
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) }
        } else {
            let n = out.len();
            out.copy_from_slice(&self.lanes()[..n]);
        }
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Mask4 {
        self.compare::<_CMP_GT_OQ>(o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Mask4 {
        self.compare::<_CMP_LT_OQ>(o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Mask4 {
        self.compare::<_CMP_LE_OQ>(o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Mask4 {
        self.compare::<_CMP_EQ_OQ>(o)
    }
    #[inline(always)]
    fn none() -> Mask4 {
        Mask4(unsafe { _mm256_setzero_pd() })
    }
    #[inline(always)]
    fn lane(k: usize) -> Mask4 {
        Mask4(unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>(indices(), _mm256_set1_pd(k as f64)) })
    }
    #[inline(always)]
    fn from_lane(k: usize) -> Mask4 {
        Mask4(unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(indices(), _mm256_set1_pd(k as f64)) })
    }
    #[inline(always)]
    fn any(m: Mask4) -> bool {
        unsafe { _mm256_movemask_pd(m.0) != 0 }
    }
    #[inline(always)]
    fn select(m: Mask4, yes: Self, no: Self) -> Self {
        Self(unsafe { _mm256_blendv_pd(no.0, yes.0, m.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Self(unsafe { _mm256_min_pd(self.0, o.0) })
    }
    /// `1/√x`, the square root and the division each correctly rounded, as [`wide::f64x4`].
    #[inline(always)]
    fn inverse_root(x: Self) -> Self {
        unsafe { Self(_mm256_div_pd(_mm256_set1_pd(1.0), _mm256_sqrt_pd(x.0))) }
    }
}

impl F64x4Avx {
    /// The lanes where `self` and `o` satisfy predicate `P` (`_CMP_GT_OQ`, …).
    #[inline(always)]
    fn compare<const P: i32>(self, o: Self) -> Mask4 {
        Mask4(unsafe { _mm256_cmp_pd::<P>(self.0, o.0) })
    }

    #[inline(always)]
    fn lanes(self) -> [f64; 4] {
        let mut l = [0.0; 4];
        unsafe { _mm256_storeu_pd(l.as_mut_ptr(), self.0) };
        l
    }
}
