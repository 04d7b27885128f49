//! The vector types the pair kernels run on, chosen at run time.
//!
//! * [`f64x4`] (the `wide` crate): four lanes on any target; one square root and one
//!   division a pair, both correctly rounded, so every target gives the same bits
//!   (`sim.kernel = "portable"`).
//! * `F64x4Avx` (x86-64 with AVX2, detected at run time; [`avx2`]): the same arithmetic in
//!   one ymm register instead of two xmm ones, so the same bits as [`f64x4`] (`"avx2"`).
//! * `F64x8` (x86-64 with AVX-512F; [`avx512`]): eight lanes, and no square root or division
//!   at all: `1/r` from `vrsqrt14pd` (relative error < 2⁻¹⁴, its results fixed by the
//!   instruction's definition) refined by the binomial series, and fused multiply-adds
//!   (`"avx512"`).
//!
//! The kernels keep what must be exact (the distances compared with cutoffs and d0, and the
//! nearest distances) on `r²`, which every type computes with the same unfused operations
//! as the scalar path. [`with_vector`] runs the kernel `sim.kernel` names, `"auto"` the
//! widest the machine has (but `"portable"` where the CPU splits 256-bit operations, see
//! [`PairKernel::Auto`]), the same way for every entry point (CLI, Python, benches), so a
//! machine gives the same bits whoever asks. `"portable"` and `"avx2"` give the same bits on
//! every machine; `"avx512"` gives its own on every machine that has it, differing from
//! theirs in the last bits of forces.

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
    /// `self·b + c`: unfused, unless the type fuses it (`F64x8`).
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        self * b + c
    }
    /// `c − self·b`: unfused, unless the type fuses it (`F64x8`).
    #[inline(always)]
    fn neg_mul_add(self, b: Self, c: Self) -> Self {
        c - self * b
    }
    /// The sum of the lanes in a fixed order: pairs of neighbours, then pairs of those.
    #[inline(always)]
    fn sum(self) -> f64 {
        let mut l = [0.0; MAX_LANES];
        self.store(&mut l[..Self::LANES]);
        let mut width = Self::LANES;
        while width > 1 {
            width /= 2;
            for k in 0..width {
                l[k] = l[2 * k] + l[2 * k + 1];
            }
        }
        l[0]
    }
    /// The least lane.
    #[inline(always)]
    fn least(self) -> f64 {
        let mut l = [0.0; MAX_LANES];
        self.store(&mut l[..Self::LANES]);
        l[..Self::LANES].iter().fold(f64::INFINITY, |m, &r| if r < m { r } else { m })
    }
    /// `f` of every lane.
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut l = [0.0; MAX_LANES];
        self.store(&mut l[..Self::LANES]);
        for v in &mut l[..Self::LANES] {
            *v = f(*v);
        }
        Self::load(&l)
    }
}

/// The most lanes of any vector type.
pub(super) const MAX_LANES: usize = 8;

/// `Add`, `Sub`, `Mul` and `AddAssign` for a vector type that wraps one register, from its
/// intrinsics. `unsafe` inside: the type exists only where the CPU has them.
macro_rules! register_arithmetic {
    ($t:ty, $add:path, $sub:path, $mul:path) => {
        impl std::ops::Add for $t {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                Self(unsafe { $add(self.0, o.0) })
            }
        }
        impl std::ops::Sub for $t {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                Self(unsafe { $sub(self.0, o.0) })
            }
        }
        impl std::ops::Mul for $t {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                Self(unsafe { $mul(self.0, o.0) })
            }
        }
        impl std::ops::AddAssign for $t {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                *self = *self + o;
            }
        }
    };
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
}

/// A computation generic over the vector type, which [`with_vector`] runs with the widest
/// one the machine has.
pub(super) trait ForVector {
    type Output;
    fn run<V: Vector>(self) -> Self::Output;
}

/// Runs `f` with the vector type of `kernel` ([`PairKernel::resolved`]), or with [`f64x4`]
/// where the CPU lacks the kernel's instructions (validation refuses such a scenario). The
/// check is a few cached loads; call it inside each parallel task (a rayon closure is a
/// function of its own, compiled without the wider instructions unless it is inside the
/// dispatch).
#[inline(always)]
pub(super) fn with_vector<F: ForVector>(kernel: PairKernel, f: F) -> F::Output {
    #[cfg(target_arch = "x86_64")]
    match kernel.resolved() {
        // SAFETY: the CPU has AVX-512F, checked by `runs_here`.
        PairKernel::Avx512 if PairKernel::Avx512.runs_here() => return unsafe { avx512::run(f) },
        // SAFETY: the CPU has AVX2, checked by `runs_here`.
        PairKernel::Avx2 if PairKernel::Avx2.runs_here() => return unsafe { avx2::run(f) },
        _ => {}
    }
    f.run::<f64x4>()
}

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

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
        for kernel in PairKernel::available() {
            let lanes = if kernel == PairKernel::Avx512 { 8 } else { 4 };
            assert_eq!(with_vector(kernel, Ops), lanes, "{kernel:?}");
        }
        let skipped: Vec<_> = [PairKernel::Avx512, PairKernel::Avx2]
            .into_iter()
            .filter(|k| !k.runs_here())
            .map(PairKernel::name)
            .collect();
        if !skipped.is_empty() {
            eprintln!("skipped the kernels this CPU lacks: {}", skipped.join(", "));
        }
        let widest = PairKernel::available()[0];
        let split = widest == PairKernel::Avx2 && crate::scenario::splits_256_bit_vectors();
        assert_eq!(PairKernel::Auto.resolved(), if split { PairKernel::Portable } else { widest });
    }

    /// The CPU's vendor, family and model as `cpuid` gives them to
    /// [`crate::scenario::splits_256_bit_vectors`] are those Linux reports (elsewhere there
    /// is nothing to compare with).
    #[test]
    fn the_split_datapath_is_told_as_proc_cpuinfo_tells_the_cpu() {
        let Ok(info) = std::fs::read_to_string("/proc/cpuinfo") else { return };
        let field = |key: &str| {
            let value = info.lines().find_map(|l| l.strip_prefix(key).filter(|v| v.trim_start().starts_with(':')));
            value.map_or("", |v| v.trim_start_matches([' ', '\t', ':']))
        };
        let (vendor, family, model) = (field("vendor_id"), field("cpu family"), field("model"));
        let number = |v: &str| v.parse::<u32>().unwrap_or_else(|e| panic!("/proc/cpuinfo: {v:?}: {e}"));
        let split = vendor == "AuthenticAMD" && number(family) == 0x17 && number(model) < 0x30;
        assert_eq!(crate::scenario::splits_256_bit_vectors(), split, "{vendor} family {family} model {model}");
    }
}
