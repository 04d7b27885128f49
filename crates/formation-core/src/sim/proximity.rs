//! Pairs of bodies near each other among a few candidates, measured on body centres: the
//! search behind the contact metrics and the contact model.
//!
//! Candidates fall in square cells one search reach wide, and cells in buckets, filled by a
//! counting sort (each bucket in index order, with a copy of its members' positions beside
//! them). Each candidate, in index order, checks the buckets of its cell and the eight
//! around it exactly. The buckets are the cells of the candidates' bounding box, row by
//! row, where it has few enough cells: then a cell and its neighbours in a row are three
//! consecutive buckets, one run of the copy. A team spread wider has its cells hashed into
//! buckets; two cells may then share one, and its strangers, farther than the reach, fail
//! the check. The candidates are cut into pieces of a fixed size, each candidate's pairs
//! sorted by partner, so the pieces joined in order are sorted by `(a, b)` and the result is
//! the same on any number of threads.

use std::ops::Range;

use rayon::prelude::*;

use super::kernel::squared_at_most;

/// Candidates a rayon task takes (fixed: see the module doc). Small enough that a crowded
/// team of a thousand, every robot a candidate, splits across threads.
const CHUNK: usize = 256;

/// Cells the bounding box may have a candidate, at most, for the buckets to be its cells.
const CELLS_PER_CANDIDATE: i128 = 4;

/// Two bodies (rows `a < b`) whose centres are `d` apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Near {
    pub a: u32,
    pub b: u32,
    pub d: f64,
}

/// The search's buffers, reused from step to step.
#[derive(Debug, Clone, Default)]
pub(crate) struct PairSearch {
    /// The candidates in index order, and each one's bucket.
    order: Vec<usize>,
    keys: Vec<u32>,
    /// Where each bucket starts in `members` (one entry more than buckets), and a cursor copy.
    starts: Vec<u32>,
    cursor: Vec<u32>,
    /// The candidates bucket by bucket, each bucket in index order, and their positions.
    members: Vec<u32>,
    at: Vec<[f64; 2]>,
    pieces: Vec<Vec<Near>>,
    /// The pairs of the last search, sorted by `(a, b)`.
    pub found: Vec<Near>,
}

/// How cells map to buckets.
#[derive(Clone, Copy)]
enum Buckets {
    /// The cells of a box `w` wide from cell `(x0, y0)`, row by row; the box has a margin of
    /// one cell round every candidate's, so its neighbours are in it too.
    Box { x0: i64, y0: i64, w: i64 },
    /// `1 << bits` buckets by a multiplicative hash's high bits.
    Hash { bits: u32 },
}

impl Buckets {
    /// The buckets for `n` candidates whose cells span `lo ..= hi`, and their number.
    fn new(n: usize, [lo, hi]: [(i64, i64); 2]) -> (Self, usize) {
        let side = |lo: i64, hi: i64| i128::from(hi) - i128::from(lo) + 3;
        let (w, h) = (side(lo.0, hi.0), side(lo.1, hi.1));
        // Saturating: cells spread over most of i64's range overflow even an i128 product,
        // which wrapped to a box of absurd size (a team an unstable dt flings toward infinity).
        if w.saturating_mul(h) <= CELLS_PER_CANDIDATE * n as i128 + 16 {
            // Within the bound every quantity fits an i64, and every bucket a u32.
            (Self::Box { x0: lo.0 - 1, y0: lo.1 - 1, w: w as i64 }, (w * h) as usize)
        } else {
            let bits = (2 * n).next_power_of_two().trailing_zeros().max(1);
            (Self::Hash { bits }, 1 << bits)
        }
    }

    /// The bucket of cell `(cx, cy)`.
    #[inline]
    fn of(self, (cx, cy): (i64, i64)) -> usize {
        match self {
            Self::Box { x0, y0, w } => ((cy - y0) * w + cx - x0) as usize,
            Self::Hash { bits } => {
                let h =
                    (cx as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (cy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
                (h.wrapping_mul(0xFF51_AFD7_ED55_8CCD) >> (64 - bits)) as usize
            }
        }
    }

    /// The runs of `members` (from `starts`) that hold cell `c` and its eight neighbours,
    /// each bucket in one run only; unused runs are empty.
    #[inline]
    fn around(self, (cx, cy): (i64, i64), starts: &[u32]) -> [Range<usize>; 9] {
        let run = |from: usize, to: usize| starts[from] as usize..starts[to] as usize;
        let mut runs: [Range<usize>; 9] = Default::default();
        match self {
            Self::Box { .. } => {
                for (r, dy) in runs.iter_mut().zip(-1..=1) {
                    let b = self.of((cx, cy + dy));
                    *r = run(b - 1, b + 2);
                }
            }
            Self::Hash { .. } => {
                let (mut seen, mut k) = ([usize::MAX; 9], 0);
                for (dx, dy) in (-1i64..=1).flat_map(|dx| (-1i64..=1).map(move |dy| (dx, dy))) {
                    let b = self.of((cx.wrapping_add(dx), cy.wrapping_add(dy)));
                    if !seen[..k].contains(&b) {
                        (seen[k], runs[k], k) = (b, run(b, b + 1), k + 1);
                    }
                }
            }
        }
        runs
    }
}

impl PairSearch {
    /// Finds every pair of `candidates` (distinct rows into `x`, `y`) whose centres are at
    /// most `reach` apart, into [`Self::found`]. The distance is `√(dx² + dy²)` with
    /// unfused operations, as the pair pass computes its nearest distances.
    pub fn search(&mut self, candidates: &[usize], x: &[f64], y: &[f64], reach: f64) -> &[Near] {
        self.found.clear();
        if candidates.len() < 2 || !(reach.is_finite() && reach > 0.0) {
            return &self.found;
        }
        self.order.clear();
        self.order.extend_from_slice(candidates);
        if !self.order.is_sorted() {
            self.order.sort_unstable();
        }
        let n = self.order.len();
        let cell = |i: usize| ((x[i] / reach).floor() as i64, (y[i] / reach).floor() as i64);
        // The bounding box of the cells, as its lowest and highest corner.
        type Corners = [(i64, i64); 2];
        let widen = |[a, b]: Corners, [c, d]: Corners| -> Corners {
            [(a.0.min(c.0), a.1.min(c.1)), (b.0.max(d.0), b.1.max(d.1))]
        };
        let span = self
            .order
            .par_iter()
            .with_min_len(CHUNK)
            .map(|&i| {
                let c = cell(i);
                [c, c]
            })
            .reduce(|| [(i64::MAX, i64::MAX), (i64::MIN, i64::MIN)], widen);
        let (buckets, count) = Buckets::new(n, span);
        self.keys.clear();
        self.keys.par_extend(self.order.par_iter().with_min_len(CHUNK).map(|&i| buckets.of(cell(i)) as u32));
        // Counting sort by bucket, stable: each bucket keeps index order.
        self.starts.clear();
        self.starts.resize(count + 1, 0);
        for &k in &self.keys {
            self.starts[k as usize + 1] += 1;
        }
        for b in 1..self.starts.len() {
            self.starts[b] += self.starts[b - 1];
        }
        self.cursor.clone_from(&self.starts);
        self.members.resize(n, 0);
        self.at.resize(n, [0.0; 2]);
        for (&i, &k) in self.order.iter().zip(&self.keys) {
            let slot = &mut self.cursor[k as usize];
            self.members[*slot as usize] = i as u32;
            self.at[*slot as usize] = [x[i], y[i]];
            *slot += 1;
        }
        let pieces = n.div_ceil(CHUNK);
        if self.pieces.len() < pieces {
            self.pieces.resize(pieces, Vec::new());
        }
        let (order, starts, members, at) = (&self.order, &self.starts, &self.members, &self.at);
        // `r² ≤ reach2` exactly when `√r² ≤ reach`: the root only for the pairs kept.
        let reach2 = squared_at_most(reach);
        self.pieces[..pieces].par_iter_mut().enumerate().for_each(|(piece, out)| {
            out.clear();
            for &a in &order[piece * CHUNK..((piece + 1) * CHUNK).min(n)] {
                let from = out.len();
                for run in buckets.around(cell(a), starts) {
                    for (&j, &[xj, yj]) in members[run.clone()].iter().zip(&at[run]) {
                        let j = j as usize;
                        if j <= a {
                            continue;
                        }
                        let (dx, dy) = (xj - x[a], yj - y[a]);
                        let r2 = dx * dx + dy * dy;
                        if r2 <= reach2 {
                            out.push(Near { a: a as u32, b: j as u32, d: r2.sqrt() });
                        }
                    }
                }
                out[from..].sort_unstable_by_key(|p| p.b);
            }
        });
        for out in &self.pieces[..pieces] {
            self.found.extend_from_slice(out);
        }
        &self.found
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Enough candidates that the search runs in several pieces, scattered over negative and
    /// positive cells: it finds exactly the pairs brute force finds, on one thread as on two.
    #[test]
    fn the_search_in_pieces_matches_all_pairs_on_any_thread_count() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let n = 12_288;
        assert!(n / 2 > 3 * CHUNK, "several pieces");
        let x: Vec<f64> = (0..n).map(|_| rng.random_range(-30.0..30.0)).collect();
        let y: Vec<f64> = (0..n).map(|_| rng.random_range(-25.0..25.0)).collect();
        // Every other robot a candidate, in a scrambled order.
        let mut candidates: Vec<usize> = (0..n).step_by(2).collect();
        let last = candidates.len() - 1;
        candidates.swap(0, last);
        let reach = 0.61;
        let expected = brute_force(&candidates, &x, &y, reach);
        assert!(expected.len() > 100);
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let found = pool.install(|| PairSearch::default().search(&candidates, &x, &y, reach).to_vec());
            assert_eq!(found, expected, "{threads} threads");
        }
    }

    /// A team as dense as a crowd is bucketed by its box's cells; one spread out, or
    /// spanning cells no box could hold, by the hash.
    #[test]
    fn the_box_holds_dense_teams_and_the_hash_the_rest() {
        let boxed = |n, span| matches!(Buckets::new(n, span).0, Buckets::Box { .. });
        assert!(boxed(100, [(-5, -5), (4, 4)]));
        assert!(boxed(2, [(7, 7), (7, 7)]));
        assert!(!boxed(100, [(0, 0), (1000, 1000)]));
        assert!(!boxed(2, [(i64::MIN, i64::MIN), (i64::MAX, i64::MAX)]));
        // Sides of 2^64 + 2 and 2^63 + 2 cells: the product is past i128::MAX.
        assert!(!boxed(2, [(i64::MIN, 0), (i64::MAX, i64::MAX)]));
        // The box's buckets: every neighbour of a cell in the span is one of them.
        let (b, count) = Buckets::new(100, [(-5, -5), (4, 4)]);
        assert_eq!(count, 12 * 12);
        assert_eq!((b.of((-6, -6)), b.of((5, 5))), (0, count - 1));
    }

    /// All pairs within `reach` among `candidates`, by brute force, sorted by `(a, b)`.
    fn brute_force(candidates: &[usize], x: &[f64], y: &[f64], reach: f64) -> Vec<Near> {
        let mut expected = Vec::new();
        for (k, &a) in candidates.iter().enumerate() {
            for &b in &candidates[k + 1..] {
                let (a, b) = (a.min(b), a.max(b));
                let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
                let d = (dx * dx + dy * dy).sqrt();
                if d <= reach {
                    expected.push(Near { a: a as u32, b: b as u32, d });
                }
            }
        }
        expected.sort_unstable_by_key(|n| (n.a, n.b));
        expected
    }

    /// Few candidates hash nine cells into few buckets, and far-apart ones share buckets:
    /// each bucket is visited once a candidate and its strangers are left out, so a clump
    /// and a team spread over a thousand kilometres give brute force's pairs, no pair twice.
    #[test]
    fn shared_buckets_neither_repeat_nor_invent_pairs() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let mut search = PairSearch::default();
        for n in [2, 3, 5, 8, 17, 40, 300] {
            for spread in [0.5, 3.0, 1e6] {
                let mut x: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
                let mut y: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
                // A close pair in every team, so that each has something to find.
                (x[1], y[1]) = (x[0] + 0.3, y[0]);
                let mut candidates: Vec<usize> = (0..n).collect();
                candidates.reverse();
                let reach = 0.61;
                let expected = brute_force(&candidates, &x, &y, reach);
                assert!(!expected.is_empty());
                assert_eq!(search.search(&candidates, &x, &y, reach), &expected[..], "n = {n}, spread {spread}");
            }
        }
    }
}
