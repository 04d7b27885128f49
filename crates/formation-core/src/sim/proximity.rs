//! Pairs of bodies near each other among a few candidates, measured on body centres: the
//! search behind the contact metrics and the contact model.
//!
//! Candidates are binned in square cells one search reach wide and the pairs of neighbouring
//! cells checked exactly. The binned list is sorted and cut into pieces of a fixed size, so
//! the pieces, and the order their pairs are joined in, do not depend on the thread count;
//! the pairs found are then sorted by index. The result is the same on any number of threads.

use rayon::prelude::*;

/// Entries of the binned candidates a rayon task takes (fixed: see the module doc). Small
/// enough that a crowded team of a thousand, every robot a candidate, splits across threads.
const CHUNK: usize = 256;

/// Keys a list must have before it is sorted on the rayon pool: a parallel sort hands its
/// work to the pool as soon as it splits, which for a short list costs more than it saves.
const PARALLEL_SORT: usize = 8192;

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
    binned: Vec<((i64, i64), usize)>,
    pieces: Vec<Vec<Near>>,
    /// The pairs of the last search, sorted by `(a, b)`.
    pub found: Vec<Near>,
}

/// Sorts a list of distinct keys, on the rayon pool when it is long: distinct keys have one
/// sorted order however it is reached.
pub(crate) fn sort_distinct<T: Send, K: Ord>(v: &mut [T], key: impl Fn(&T) -> K + Sync) {
    if v.len() < PARALLEL_SORT {
        v.sort_unstable_by_key(&key);
    } else {
        v.par_sort_unstable_by_key(&key);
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
        let cell = |i: usize| ((x[i] / reach).floor() as i64, (y[i] / reach).floor() as i64);
        self.binned.clear();
        self.binned.par_extend(candidates.par_iter().with_min_len(CHUNK).map(|&i| (cell(i), i)));
        sort_distinct(&mut self.binned, |&e| e);
        let pieces = self.binned.len().div_ceil(CHUNK);
        if self.pieces.len() < pieces {
            self.pieces.resize(pieces, Vec::new());
        }
        let binned = &self.binned;
        self.pieces[..pieces].par_iter_mut().enumerate().for_each(|(piece, out)| {
            out.clear();
            let range = piece * CHUNK..((piece + 1) * CHUNK).min(binned.len());
            // In sorted order the cells (nx, cy − 1…cy + 1) are one run, and its ends only
            // move forward as (cx, cy) grows: one cursor pair a column.
            let mut ends: Option<[(usize, usize); 3]> = None;
            // The first index from `k` on whose cell is not below `key` (`above`: not at or
            // below it).
            let forward = |mut k: usize, key: (i64, i64), above: bool| {
                while k < binned.len() && (binned[k].0 < key || (above && binned[k].0 == key)) {
                    k += 1;
                }
                k
            };
            for &((cx, cy), a) in &binned[range] {
                let prev = ends.unwrap_or_else(|| {
                    [cx - 1, cx, cx + 1].map(|nx| {
                        let lo = binned.partition_point(|&(c, _)| c < (nx, cy - 1));
                        (lo, lo)
                    })
                });
                let mut now = prev;
                for (k, nx) in (cx - 1..=cx + 1).enumerate() {
                    let lo = forward(prev[k].0, (nx, cy - 1), false);
                    let hi = forward(prev[k].1.max(lo), (nx, cy + 1), true);
                    now[k] = (lo, hi);
                    for &(_, b) in &binned[lo..hi] {
                        if b <= a {
                            continue;
                        }
                        let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
                        let d = (dx * dx + dy * dy).sqrt();
                        if d <= reach {
                            out.push(Near { a: a as u32, b: b as u32, d });
                        }
                    }
                }
                ends = Some(now);
            }
        });
        for out in &self.pieces[..pieces] {
            self.found.extend_from_slice(out);
        }
        sort_distinct(&mut self.found, |n| (n.a, n.b));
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
        assert!(expected.len() > 100);
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let found = pool.install(|| PairSearch::default().search(&candidates, &x, &y, reach).to_vec());
            assert_eq!(found, expected, "{threads} threads");
        }
    }
}
