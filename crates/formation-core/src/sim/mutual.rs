//! The all-pairs pass of a flat team by Newton's third law: the interaction forces are
//! central and equal in magnitude both ways (thesis 2.2, eq. 2.13: `F_ji = −F_ij` for a
//! shared link), so each unordered pair of followers is evaluated once, its force added to
//! one robot and taken from the other. That halves the work of
//! [`super::pairs::interaction_force_fast`]'s rows (their square roots and divisions, or
//! on AVX-512 their inverse square roots), with the same kernel on the same vectors.
//!
//! Two sets of pairs: every pair of followers (the thesis' d1 = 100 m), or, with a
//! [`NeighbourGrid`], the pairs in neighbouring cells, each visited from the robot of the two
//! whose half neighbourhood (the rest of its cell, the cell to its right, the three above)
//! holds the other.
//!
//! Deterministic on any number of threads: the rows are cut into a fixed number of blocks (a
//! function of N alone); each block is one task that sums into its own buffers in row order,
//! and the blocks' buffers are added in block order.

use std::ops::Range;

use rayon::prelude::*;

use super::kernel::{FLOOR, ForProfile, Kernel, Lanes, Profile, SquaredBounds, with_profile};
use super::neighbours::NeighbourGrid;
use super::simd::{ForVector, MAX_LANES, Vector, with_vector};
use crate::potential::LinkParams;
use crate::scenario::PairKernel;

/// Blocks a pass is cut into at most: enough for two threads to balance, few enough that
/// their buffers and their final sum stay small beside the pairs.
const MAX_BLOCKS: usize = 16;
/// Rows a block has at least: a smaller team runs in fewer blocks.
const MIN_BLOCK_ROWS: usize = 128;
/// Rows an O(1)-a-row task of the final sum takes at least.
const SUM_TASK: usize = 4096;

/// Force sums and the least squared distance, one entry a row: three columns of one buffer,
/// `stride` apart.
#[derive(Debug, Clone, Default)]
struct Sums {
    data: Vec<f64>,
    n: usize,
    stride: usize,
}

impl Sums {
    /// `n` entries of nothing (no force, no neighbour), reusing the buffer.
    ///
    /// The columns start about 1 KiB apart modulo 4 KiB, so that a load from one never
    /// looks to the CPU's store-to-load check (the address's low 12 bits) like a store to
    /// another ("4K aliasing"); on the Xeon of `benches/README.md` the spacing measured
    /// within noise. Blocks under 512 entries are packed instead: zeroing the spacing
    /// (15 KiB a step) was most of a five-robot team's step. The layout changes no sum.
    fn reset(&mut self, n: usize) {
        self.n = n;
        self.stride = if n < 512 { n.next_multiple_of(8) } else { n.next_multiple_of(512) + 136 };
        self.data.clear();
        self.data.resize(2 * self.stride, 0.0);
        self.data.resize(3 * self.stride, f64::INFINITY);
    }

    /// The columns (fx, fy, least r²).
    fn columns(&self) -> [&[f64]; 3] {
        let (n, s) = (self.n, self.stride);
        [&self.data[..n], &self.data[s..s + n], &self.data[2 * s..2 * s + n]]
    }

    /// The columns (fx, fy, least r²), to write.
    fn columns_mut(&mut self) -> [&mut [f64]; 3] {
        let (n, s) = (self.n, self.stride);
        let (fx, rest) = self.data.split_at_mut(s);
        let (fy, near2) = rest.split_at_mut(s);
        [&mut fx[..n], &mut fy[..n], &mut near2[..n]]
    }
}

/// Which partners a row meets.
#[derive(Clone, Copy)]
enum Partners<'a> {
    /// Every later row (all pairs).
    Later,
    /// The grid's half neighbourhood of the row's sorted position.
    Grid(&'a NeighbourGrid),
}

impl Partners<'_> {
    /// Row k's partners among `n` rows, as two runs; over all rows each pair appears once.
    #[inline]
    fn of(self, k: usize, n: usize) -> [Range<usize>; 2] {
        match self {
            Partners::Later => [k + 1..n, n..n],
            Partners::Grid(g) => g.half_runs(k),
        }
    }
}

/// The vehicle sums of every follower of a flat team, computed pair by pair; buffers that
/// only grow, reused every step.
#[derive(Debug, Clone, Default)]
pub(crate) struct MutualPass {
    /// Rows the blocks were cut for, and whether over all pairs.
    cut_for: Option<(usize, bool)>,
    /// The blocks' first rows, then N: block b is the rows `starts[b]..starts[b + 1]`.
    starts: Vec<usize>,
    /// Block b's sums over the rows `starts[b]..ends[b]` (its rows and their partners).
    blocks: Vec<Sums>,
    ends: Vec<usize>,
    /// The team's sums, by row: follower k (robot k + 1) at k over all pairs, sorted
    /// position k over the grid.
    total: Sums,
    /// Whether the last pass used the grid (rows are sorted positions).
    gridded: bool,
}

impl MutualPass {
    /// Sums the vehicle link `link` over the pairs of followers at `xs[1..]`, `ys[1..]` (the
    /// leader, at 0, is not in the pass): every pair, or with `grid` (rebuilt over the same
    /// positions) those in neighbouring cells, on the vectors `kernel` picks. False, with
    /// nothing computed, when `link` has no SIMD profile.
    pub fn run(
        &mut self,
        xs: &[f64],
        ys: &[f64],
        grid: Option<&NeighbourGrid>,
        link: &LinkParams,
        kernel: PairKernel,
    ) -> bool {
        let (xs, ys, partners) = match grid {
            Some(g) => (&g.xs[..], &g.ys[..], Partners::Grid(g)),
            None => (&xs[1..], &ys[1..], Partners::Later),
        };
        let n = xs.len();
        self.split(n, grid.is_none());
        // A block's partners reach no further than its last row's: the runs' ends grow with
        // the row (cells in row-major order).
        for b in 0..self.blocks.len() {
            let last = self.starts[b + 1].saturating_sub(1).max(self.starts[b]);
            let reach = if n == 0 { 0 } else { partners.of(last, n).iter().map(|r| r.end).max().unwrap_or(0) };
            self.ends[b] = reach.max(self.starts[b + 1]);
        }
        let (starts, ends) = (&self.starts, &self.ends);
        let bounds = SquaredBounds::new(link);
        let pass = Pass { xs, ys, link, bounds, partners, kernel, starts, ends, blocks: &mut self.blocks };
        if with_profile(link, &bounds, pass).is_none() {
            return false;
        }
        self.gridded = grid.is_some();
        self.total.reset(n);
        let (starts, ends, blocks) = (&self.starts, &self.ends, &self.blocks);
        let [fx, fy, near2] = self.total.columns_mut();
        (fx, fy, near2).into_par_iter().enumerate().with_min_len(SUM_TASK).for_each(|(k, (fx, fy, near2))| {
            // Blocks in order; block b holds rows from its first row to its partners' end.
            let held = blocks.iter().zip(starts.iter().zip(ends)).take_while(|&(_, (&start, _))| start <= k);
            for (sums, (&start, _)) in held.filter(|&(_, (_, &end))| k < end) {
                let [bx, by, bn] = sums.columns();
                *fx += bx[k - start];
                *fy += by[k - start];
                *near2 = near2.min(bn[k - start]);
            }
        });
        true
    }

    /// Robot i's vehicle sums `(fx, fy, nearest, nearest of another group)` from the last
    /// [`MutualPass::run`] (`grid` the same as there); `None` when it has a neighbour closer
    /// than 1e-9 m, which the scalar path takes instead (coincident robots, the cubic-log
    /// floor).
    #[inline]
    pub fn row(&self, i: usize, grid: Option<&NeighbourGrid>) -> Option<(f64, f64, f64, f64)> {
        let k = match grid {
            Some(g) if self.gridded => g.slot[i] as usize,
            _ => i - 1,
        };
        // √ of the least r² is the least r: √ is monotonic and correctly rounded.
        let [fx, fy, near2] = self.total.columns();
        let near = near2[k].sqrt();
        (near >= FLOOR).then(|| (fx[k], fy[k], near, f64::INFINITY))
    }

    /// Cuts `n` rows into blocks: over all pairs of about equal pair counts (row k has the
    /// `n − 1 − k` pairs k < j), over the grid of equal row counts (a roughly uniform team
    /// has as many pairs a row); kept while neither changes.
    fn split(&mut self, n: usize, all_pairs: bool) {
        if self.cut_for == Some((n, all_pairs)) {
            return;
        }
        self.cut_for = Some((n, all_pairs));
        let blocks = (n / MIN_BLOCK_ROWS).clamp(1, MAX_BLOCKS);
        self.starts.clear();
        self.starts.push(0);
        if all_pairs {
            let total = n * n.saturating_sub(1) / 2;
            let mut before = 0;
            for k in 0..n {
                if self.starts.len() < blocks && before * blocks >= total * self.starts.len() && k > 0 {
                    self.starts.push(k);
                }
                before += n - 1 - k;
            }
        } else {
            self.starts.extend((1..blocks).map(|b| b * n / blocks));
        }
        self.starts.push(n);
        self.blocks.resize_with(self.starts.len() - 1, Sums::default);
        self.ends.resize(self.blocks.len(), 0);
    }
}

/// The blocks of one pass, as a [`ForProfile`].
struct Pass<'a> {
    xs: &'a [f64],
    ys: &'a [f64],
    link: &'a LinkParams,
    bounds: SquaredBounds,
    partners: Partners<'a>,
    kernel: PairKernel,
    starts: &'a [usize],
    ends: &'a [usize],
    blocks: &'a mut [Sums],
}

impl ForProfile for Pass<'_> {
    type Output = ();
    fn run<P: Profile, const BUMP: bool>(self, profile: P) {
        let Self { xs, ys, link, bounds, partners, kernel, starts, ends, blocks } = self;
        blocks.par_iter_mut().enumerate().for_each(|(b, sums)| {
            sums.reset(ends[b] - starts[b]);
            // Inside the task: a rayon closure is compiled as a function of its own.
            let rows = starts[b]..starts[b + 1];
            with_vector(kernel, Block::<P, BUMP> { xs, ys, link, bounds, partners, rows, sums, profile });
        });
    }
}

/// One block's rows, as a [`ForVector`].
struct Block<'a, P, const BUMP: bool> {
    xs: &'a [f64],
    ys: &'a [f64],
    link: &'a LinkParams,
    bounds: SquaredBounds,
    partners: Partners<'a>,
    rows: Range<usize>,
    sums: &'a mut Sums,
    profile: P,
}

impl<P: Profile, const BUMP: bool> ForVector for Block<'_, P, BUMP> {
    type Output = ();
    #[inline(always)]
    fn run<V: Vector>(self) {
        let Self { xs, ys, link, bounds, partners, rows, sums, profile } = self;
        let (n, base) = (xs.len(), rows.start);
        let kernel = Kernel::<P, V>::new(profile, link, &bounds, 0.0, 0.0);
        for k in rows {
            // A function, not a closure: a closure would not be compiled with the wider vectors.
            row::<P, V, BUMP>(&kernel, k, partners.of(k, n), [xs, ys], sums, base);
        }
    }
}

/// Row k (at `kernel` moved to its position) against the partners `runs`, its sums added
/// to its own entry in `sums` (indexed from row `base`).
#[inline(always)]
fn row<P: Profile, V: Vector, const BUMP: bool>(
    kernel: &Kernel<P, V>,
    k: usize,
    runs: [Range<usize>; 2],
    [xs, ys]: [&[f64]; 2],
    sums: &mut Sums,
    base: usize,
) {
    let kernel = kernel.at(xs[k], ys[k]);
    let mut acc = Lanes::empty();
    for run in runs.into_iter().filter(|r| !r.is_empty()) {
        partner_run::<P, V, BUMP>(&kernel, &mut acc, [xs, ys], run, sums, base);
    }
    let own = k - base;
    let [fx, fy, near2] = sums.columns_mut();
    fx[own] += acc.fx.sum();
    fy[own] += acc.fy.sum();
    near2[own] = near2[own].min(acc.near2.least());
}

/// Vectors of partners taken at once: see [`Kernel::weights`].
const BATCH: usize = 2;

/// Row k (its kernel, its running sums `acc`) against the partners `run`, whose reactions go
/// to `out` (indexed from row `base`): [`BATCH`] vectors at a time, then the vectors left
/// one at a time, the last partial one padded with row k's own position and masked.
#[inline(always)]
fn partner_run<P: Profile, V: Vector, const BUMP: bool>(
    kernel: &Kernel<P, V>,
    acc: &mut Lanes<V>,
    [xs, ys]: [&[f64]; 2],
    run: Range<usize>,
    out: &mut Sums,
    base: usize,
) {
    let w = V::LANES;
    let at = run.start - base..run.end - base;
    let [fx, fy, near2] = out.columns_mut().map(|c| &mut c[at.clone()]);
    let (xs, ys) = (&xs[run.clone()], &ys[run]);
    let batched = xs.len() / (w * BATCH) * (w * BATCH);
    let full = xs.len() / w * w;
    let cut = |r: Range<usize>| [&xs[r.clone()], &ys[r]];
    let (many, one) = (0..batched, batched..full);
    let react = [&mut fx[many.clone()], &mut fy[many.clone()], &mut near2[many.clone()]];
    vectors::<P, V, BUMP, BATCH>(kernel, acc, cut(many), react);
    let react = [&mut fx[one.clone()], &mut fy[one.clone()], &mut near2[one.clone()]];
    vectors::<P, V, BUMP, 1>(kernel, acc, cut(one), react);
    let rest = xs.len() - full;
    if rest > 0 {
        let (x0, y0) = (kernel.x0.least(), kernel.y0.least());
        let (mut x, mut y) = ([x0; MAX_LANES], [y0; MAX_LANES]);
        let (mut rx, mut ry, mut rn) = ([0.0; MAX_LANES], [0.0; MAX_LANES], [f64::INFINITY; MAX_LANES]);
        for (pad, v) in [(&mut x, &xs[full..]), (&mut y, &ys[full..]), (&mut rx, &fx[full..]), (&mut ry, &fy[full..])] {
            pad[..rest].copy_from_slice(v);
        }
        rn[..rest].copy_from_slice(&near2[full..]);
        let react = [&mut rx[..w], &mut ry[..w], &mut rn[..w]];
        pairs::<P, V, BUMP, 1>(kernel, acc, [&x[..w], &y[..w]], react, [V::from_lane(rest)]);
        for (v, pad) in [(&mut fx[full..], &rx), (&mut fy[full..], &ry), (&mut near2[full..], &rn)] {
            v.copy_from_slice(&pad[..rest]);
        }
    }
}

/// Row k against the partners at `x`, `y` (a multiple of `B` vectors), `B` vectors at a time;
/// their sums `react`.
#[inline(always)]
fn vectors<P: Profile, V: Vector, const BUMP: bool, const B: usize>(
    kernel: &Kernel<P, V>,
    acc: &mut Lanes<V>,
    [x, y]: [&[f64]; 2],
    react: [&mut [f64]; 3],
) {
    let step = B * V::LANES;
    // `chunks_exact` so that the loads and stores carry no bounds checks.
    let [rx, ry, rn] = react.map(|v| v.chunks_exact_mut(step));
    let positions = x.chunks_exact(step).zip(y.chunks_exact(step));
    for ((x, y), ((rx, ry), rn)) in positions.zip(rx.zip(ry).zip(rn)) {
        pairs::<P, V, BUMP, B>(kernel, acc, [x, y], [rx, ry, rn], [V::none(); B]);
    }
}

/// `B` vectors of partners j of robot k (positions `x`, `y`, their sums `react`, `B·LANES`
/// entries each): their pair forces added to k's running sums `acc` and taken from theirs,
/// the least `r²` to both; `skip` masks lanes to leave out.
#[inline(always)]
fn pairs<P: Profile, V: Vector, const BUMP: bool, const B: usize>(
    kernel: &Kernel<P, V>,
    acc: &mut Lanes<V>,
    [x, y]: [&[f64]; 2],
    [rx, ry, rn]: [&mut [f64]; 3],
    skip: [V::Mask; B],
) {
    let w = V::LANES;
    let (mut dx, mut dy) = ([V::splat(0.0); B], [V::splat(0.0); B]);
    for b in 0..B {
        (dx[b], dy[b]) = (V::load(&x[b * w..]) - kernel.x0, V::load(&y[b * w..]) - kernel.y0);
    }
    let (ws, r2) = kernel.weights::<BUMP, B>(dx, dy, skip);
    for b in 0..B {
        let (w_b, at) = (ws[b], b * w..(b + 1) * w);
        let r2 = V::select(skip[b], V::splat(f64::INFINITY), r2[b]);
        acc.fx = w_b.mul_add(dx[b], acc.fx);
        acc.fy = w_b.mul_add(dy[b], acc.fy);
        acc.near2 = r2.min(acc.near2);
        w_b.neg_mul_add(dx[b], V::load(&rx[at.clone()])).store(&mut rx[at.clone()]);
        w_b.neg_mul_add(dy[b], V::load(&ry[at.clone()])).store(&mut ry[at.clone()]);
        r2.min(V::load(&rn[at.clone()])).store(&mut rn[at]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::potential::{Bump, PotentialKind};
    use rand::{RngExt, SeedableRng};

    /// Every kernel this CPU can run (the ones it lacks are reported by
    /// `simd::tests::vector_operations_match_scalar_arithmetic`).
    fn kernels() -> Vec<PairKernel> {
        PairKernel::available()
    }

    /// A pass over `xs`, `ys` (and `grid`) on a pool of `threads` threads.
    fn pass_on(
        threads: usize,
        [xs, ys]: [&[f64]; 2],
        grid: Option<&NeighbourGrid>,
        link: &LinkParams,
        kernel: PairKernel,
    ) -> MutualPass {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        let mut m = MutualPass::default();
        pool.install(|| assert!(m.run(xs, ys, grid, link, kernel)));
        m
    }

    /// `n` positions drawn uniformly in ±`spread` on both axes.
    fn scattered(rng: &mut rand_pcg::Pcg64, n: usize, spread: f64) -> (Vec<f64>, Vec<f64>) {
        let mut draw = || (0..n).map(|_| rng.random_range(-spread..spread)).collect::<Vec<f64>>();
        let xs = draw();
        (xs, draw())
    }

    #[test]
    fn blocks_cover_every_row_once_with_balanced_pairs() {
        let mut m = MutualPass::default();
        for n in [0, 1, 2, 5, 127, 128, 300, 1000, 4096, 10_001] {
            m.split(n, true);
            let s = &m.starts;
            assert_eq!((s[0], *s.last().unwrap()), (0, n), "n={n}");
            assert!(s.windows(2).all(|w| w[0] < w[1] || n == 0), "n={n}: {s:?}");
            assert_eq!(s.len() - 1, (n / MIN_BLOCK_ROWS).clamp(1, MAX_BLOCKS), "n={n}");
            let pairs = |r: Range<usize>| r.map(|k| n - 1 - k).sum::<usize>() as f64;
            let even = pairs(0..n) / (s.len() - 1) as f64;
            for w in s.windows(2) {
                assert!((pairs(w[0]..w[1]) - even).abs() <= n as f64, "n={n}: {s:?}");
            }
        }
    }

    #[test]
    fn pair_by_pair_sums_are_the_rows_sums() {
        // Against the direct sum over j ≠ i of every term, scalar: forces to 1e-12 of the
        // terms' magnitudes, nearest distances exactly; every remainder mod 4, blocks of
        // every size, pairs beyond the cutoff and in the bump's band, a coincident pair.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut m = MutualPass::default();
        for kind in [PotentialKind::Quadratic, PotentialKind::Conic, PotentialKind::CubicLog] {
            for bump in [None, Some(Bump { a: 9.0, b: 12.0 })] {
                let sizes = [2, 3, 4, 5, 6, 7, 8, 9, 17, 130, 259, 700];
                for (n, kernel) in sizes.into_iter().flat_map(|n| kernels().into_iter().map(move |k| (n, k))) {
                    let link = LinkParams { kind, xi: 0.8, d0: 3.0, d1: 12.0, bump };
                    let spread = (n as f64).sqrt() * 2.0;
                    let (mut xs, mut ys) = scattered(&mut rng, n, spread);
                    if n > 6 {
                        (xs[5], ys[5]) = (xs[2], ys[2]);
                    }
                    assert!(m.run(&xs, &ys, None, &link, kernel));
                    for i in 1..n {
                        let (mut fx, mut fy, mut near, mut scale) = (0.0, 0.0, f64::INFINITY, 0.0);
                        for j in (1..n).filter(|&j| j != i) {
                            let (dx, dy) = (xs[j] - xs[i], ys[j] - ys[i]);
                            let r = (dx * dx + dy * dy).sqrt(); // as the kernel: the nearest is exact
                            near = near.min(r);
                            if r > 0.0 {
                                let f = link.magnitude(r);
                                (fx, fy, scale) = (fx + f * dx / r, fy + f * dy / r, scale + f.abs());
                            }
                        }
                        let what = format!("{kind:?} {bump:?} {kernel:?} n={n} i={i}");
                        match m.row(i, None) {
                            Some((gx, gy, g_near, other)) => {
                                let tol = 1e-12 * scale;
                                assert!(
                                    (gx - fx).abs() <= tol && (gy - fy).abs() <= tol,
                                    "{what}: {gx} {gy} vs {fx} {fy}"
                                );
                                assert_eq!((g_near, other), (near, f64::INFINITY), "{what}");
                            }
                            None => assert!(near < FLOOR, "{what}: fallback without a close pair"),
                        }
                    }
                    if n > 6 {
                        assert!(m.row(2, None).is_none() && m.row(5, None).is_none(), "the coincident pair falls back");
                    }
                }
            }
        }
    }

    #[test]
    fn pair_by_pair_forces_sum_to_zero() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        let n = 333;
        let (xs, ys) = scattered(&mut rng, n, 20.0);
        let link = LinkParams { kind: PotentialKind::CubicLog, xi: 0.8, d0: 3.0, d1: 30.0, bump: None };
        let mut m = MutualPass::default();
        for kernel in kernels() {
            assert!(m.run(&xs, &ys, None, &link, kernel));
            let (mut sx, mut sy, mut scale) = (0.0, 0.0, 0.0);
            for i in 1..n {
                let (fx, fy, _, _) = m.row(i, None).expect("no close pair");
                (sx, sy, scale) = (sx + fx, sy + fy, scale + fx.abs() + fy.abs());
            }
            let net = sx.abs().max(sy.abs());
            assert!(scale > 1.0 && net <= 1e-12 * scale, "{kernel:?}: ({sx}, {sy}) of {scale}");
        }
    }

    #[test]
    fn pair_by_pair_sums_do_not_depend_on_the_thread_count() {
        // 1 000 followers: 7 blocks, split across 1, 2 and 3 threads.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(6);
        let n = 1001;
        let (xs, ys) = scattered(&mut rng, n, 30.0);
        let link = LinkParams { kind: PotentialKind::CubicLog, xi: 0.8, d0: 3.0, d1: 40.0, bump: None };
        let sums = |threads: usize, kernel: PairKernel| {
            let m = pass_on(threads, [&xs, &ys], None, &link, kernel);
            assert!(m.blocks.len() > 2);
            (1..n).map(|i| m.row(i, None).map(|(fx, fy, near, _)| [fx, fy, near].map(f64::to_bits))).collect::<Vec<_>>()
        };
        for kernel in kernels() {
            let one = sums(1, kernel);
            assert_eq!(one, sums(2, kernel), "{kernel:?}");
            assert_eq!(one, sums(3, kernel), "{kernel:?}");
            if kernel == PairKernel::Avx2 {
                assert_eq!(one, sums(1, PairKernel::Portable), "avx2 is the portable arithmetic, bit for bit");
            }
        }
    }

    #[test]
    fn navigation_has_no_pair_profile() {
        let link = LinkParams { kind: PotentialKind::Navigation, xi: 1.0, d0: 1.0, d1: 10.0, bump: None };
        assert!(!MutualPass::default().run(&[0.0, 1.0, 2.0], &[0.0; 3], None, &link, PairKernel::Auto));
    }

    #[test]
    fn over_the_grid_each_neighbouring_pair_counts_once() {
        // Against the direct sum over every j within the cutoff: forces to 1e-12 of the
        // terms' magnitudes; the nearest distance exact whenever it is within the cutoff (the
        // grid sees every robot within its cells); on 1 and 2 threads alike; a sparse and a
        // dense team, with and without the bump, and a coincident pair.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(8);
        let mut grid = NeighbourGrid::default();
        for bump in [None, Some(Bump { a: 2.0, b: 3.0 })] {
            for (n, spread) in [(300, 40.0), (2000, 30.0), (5, 2.0)] {
                let link = LinkParams { kind: PotentialKind::CubicLog, xi: 0.8, d0: 1.0, d1: 3.0, bump };
                let (mut xs, mut ys) = scattered(&mut rng, n, spread);
                (xs[3], ys[3]) = (xs[1], ys[1]);
                assert!(grid.rebuild(&xs, &ys, &[], link.cutoff()));
                let sums = |threads: usize, kernel: PairKernel| {
                    let m = pass_on(threads, [&xs, &ys], Some(&grid), &link, kernel);
                    (1..n).map(|i| m.row(i, Some(&grid))).collect::<Vec<_>>()
                };
                let by_kernel: Vec<_> = kernels().into_iter().map(|k| (k, sums(1, k))).collect();
                for (kernel, one) in &by_kernel {
                    assert_eq!(*one, sums(2, *kernel), "{kernel:?} n={n}");
                }
                for i in 1..n {
                    let (mut fx, mut fy, mut near, mut scale) = (0.0, 0.0, f64::INFINITY, 0.0);
                    for j in (1..n).filter(|&j| j != i) {
                        let (dx, dy) = (xs[j] - xs[i], ys[j] - ys[i]);
                        let r = (dx * dx + dy * dy).sqrt();
                        near = near.min(r);
                        if r > 0.0 && r <= link.cutoff() {
                            let f = link.magnitude(r);
                            (fx, fy, scale) = (fx + f * dx / r, fy + f * dy / r, scale + f.abs());
                        }
                    }
                    for (kernel, sums) in &by_kernel {
                        let what = format!("{bump:?} {kernel:?} n={n} i={i}");
                        match sums[i - 1] {
                            Some((gx, gy, g_near, _)) => {
                                let tol = 1e-12 * scale;
                                let err = (gx - fx).abs().max((gy - fy).abs());
                                assert!(err <= tol, "{what}: {gx} {gy} vs {fx} {fy}");
                                if near <= link.cutoff() {
                                    assert_eq!(g_near, near, "{what}");
                                }
                            }
                            None => {
                                assert!(near < FLOOR && (i == 1 || i == 3), "{what}: fallback without a close pair")
                            }
                        }
                    }
                }
            }
        }
    }
}
