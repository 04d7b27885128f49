//! Pairs of bodies near each other among a few candidates, measured on body centres: the
//! search behind the contact metrics and the contact model.
//!
//! Candidates are hashed by their square cell, one search reach wide, into buckets (a
//! counting sort, each bucket in index order); each candidate, in index order, checks the
//! buckets of its cell and the eight around it exactly. Two cells may share a bucket: its
//! strangers are farther than the reach and fail the check. The candidates are cut into
//! pieces of a fixed size, each candidate's pairs sorted by partner, so the pieces joined in
//! order are sorted by `(a, b)` and the result is the same on any number of threads.

use rayon::prelude::*;

/// Candidates a rayon task takes (fixed: see the module doc). Small enough that a crowded
/// team of a thousand, every robot a candidate, splits across threads.
const CHUNK: usize = 256;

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
    /// The candidates bucket by bucket, each bucket in index order.
    members: Vec<u32>,
    pieces: Vec<Vec<Near>>,
    /// The pairs of the last search, sorted by `(a, b)`.
    pub found: Vec<Near>,
}

/// The bucket of cell `(cx, cy)` among `1 << bits` (a multiplicative hash's high bits).
#[inline]
fn bucket((cx, cy): (i64, i64), bits: u32) -> usize {
    let h = (cx as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (cy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    (h.wrapping_mul(0xFF51_AFD7_ED55_8CCD) >> (64 - bits)) as usize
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
        let bits = (2 * n).next_power_of_two().trailing_zeros().max(1);
        let cell = |i: usize| ((x[i] / reach).floor() as i64, (y[i] / reach).floor() as i64);
        self.keys.clear();
        self.keys.par_extend(self.order.par_iter().with_min_len(CHUNK).map(|&i| bucket(cell(i), bits) as u32));
        // Counting sort by bucket, stable: each bucket keeps index order.
        self.starts.clear();
        self.starts.resize((1 << bits) + 1, 0);
        for &k in &self.keys {
            self.starts[k as usize + 1] += 1;
        }
        for b in 1..self.starts.len() {
            self.starts[b] += self.starts[b - 1];
        }
        self.cursor.clone_from(&self.starts);
        self.members.resize(n, 0);
        for (&i, &k) in self.order.iter().zip(&self.keys) {
            let at = &mut self.cursor[k as usize];
            self.members[*at as usize] = i as u32;
            *at += 1;
        }
        let pieces = n.div_ceil(CHUNK);
        if self.pieces.len() < pieces {
            self.pieces.resize(pieces, Vec::new());
        }
        let (order, starts, members) = (&self.order, &self.starts, &self.members);
        self.pieces[..pieces].par_iter_mut().enumerate().for_each(|(piece, out)| {
            out.clear();
            for &a in &order[piece * CHUNK..((piece + 1) * CHUNK).min(n)] {
                let (cx, cy) = cell(a);
                let from = out.len();
                // The nine cells' buckets, each visited once.
                let (mut seen, mut k) = ([usize::MAX; 9], 0);
                for (dx, dy) in (-1i64..=1).flat_map(|dx| (-1i64..=1).map(move |dy| (dx, dy))) {
                    let b = bucket((cx.wrapping_add(dx), cy.wrapping_add(dy)), bits);
                    if seen[..k].contains(&b) {
                        continue;
                    }
                    (seen[k], k) = (b, k + 1);
                    for &j in &members[starts[b] as usize..starts[b + 1] as usize] {
                        let j = j as usize;
                        if j <= a {
                            continue;
                        }
                        let (dx, dy) = (x[j] - x[a], y[j] - y[a]);
                        let d = (dx * dx + dy * dy).sqrt();
                        if d <= reach {
                            out.push(Near { a: a as u32, b: j as u32, d });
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
