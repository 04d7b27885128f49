//! A uniform neighbour grid over the followers, for pair forces with a short cutoff (d1 or
//! the bump's b, thesis 2.14–2.15; Test 2).
//!
//! Cells are at least one cutoff wide, so every robot within the cutoff of robot i lies in
//! the 3 × 3 cells around i's; in row-major cell order the three cells of one grid row are
//! contiguous, so the candidates are three runs of a sorted copy of the positions. The grid
//! is rebuilt every step by a counting sort (stable: within a cell, robots keep their index
//! order), into buffers that only grow, so steady-state steps do not allocate. The sorted
//! order depends on the positions alone, hence so does every robot's summation order: the
//! results are the same on any number of threads.

use std::ops::Range;

use rayon::prelude::*;

/// The most cells per follower: a sparse team gets wider cells instead of an empty grid.
const CELLS_PER_ROBOT: usize = 4;

/// Followers a rayon task of the rebuild takes at least (below twice this the rebuild runs
/// on the calling thread: the passes are a few nanoseconds a robot).
const REBUILD_TASK: usize = 4096;

/// A running bounding box of positions.
#[derive(Clone, Copy)]
struct Bounds([f64; 2], [f64; 2]);

impl Bounds {
    fn empty() -> Self {
        Self([f64::INFINITY; 2], [f64::NEG_INFINITY; 2])
    }
    fn add(self, (&x, &y): (&f64, &f64)) -> Self {
        self.merge(Self([x, y], [x, y]))
    }
    fn merge(self, o: Self) -> Self {
        Self([self.0[0].min(o.0[0]), self.0[1].min(o.0[1])], [self.1[0].max(o.1[0]), self.1[1].max(o.1[1])])
    }
}

/// Followers (rows 1…n) binned by cell, with sorted copies of the columns the pair pass reads.
#[derive(Debug, Clone, Default)]
pub(crate) struct NeighbourGrid {
    cell: f64,
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    /// Where each cell's run starts in the sorted arrays (`nx·ny + 1` entries).
    start: Vec<u32>,
    /// Each follower's cell (index k for row k + 1).
    cell_of: Vec<u32>,
    /// Sorted position → row.
    pub order: Vec<u32>,
    /// Row → sorted position (entry 0, the leader, unused).
    pub slot: Vec<u32>,
    /// Sorted x and y of the followers.
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    /// Sorted copies of the per-robot columns given to [`Self::rebuild`].
    pub cols: Vec<Vec<f64>>,
    /// Σ over followers of the robots in their 3 × 3 cells: the grid pass's pair count.
    candidates: u64,
}

impl NeighbourGrid {
    /// Rebins rows 1…n of `xs`, `ys` (and of the columns `cols`, sorted alike) into cells at
    /// least `reach` wide. Returns false, leaving the grid unusable, when a position is not
    /// finite or there are no followers.
    pub fn rebuild(&mut self, xs: &[f64], ys: &[f64], cols: &[&[f64]], reach: f64) -> bool {
        let n = xs.len();
        if n < 2 || !(reach.is_finite() && reach > 0.0) {
            return false;
        }
        // NaN positions drop out of the box (f64::min/max ignore them), so any grouping of
        // the min/max gives the serial loop's bits.
        let Bounds(lo, hi) = xs[1..]
            .par_iter()
            .zip(&ys[1..])
            .with_min_len(REBUILD_TASK)
            .fold(Bounds::empty, Bounds::add)
            .reduce(Bounds::empty, Bounds::merge);
        if !(lo[0].is_finite() && lo[1].is_finite() && hi[0].is_finite() && hi[1].is_finite()) {
            return false;
        }
        let followers = n - 1;
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let max_cells = (CELLS_PER_ROBOT * followers).max(64) as f64;
        let mut cell = reach;
        // Cells along each axis; widen the cells until the grid is no larger than allowed.
        let dims = |c: f64| ((w / c).floor() + 1.0, (h / c).floor() + 1.0);
        let (mut fx, mut fy) = dims(cell);
        while fx * fy > max_cells {
            cell *= ((fx * fy) / max_cells).sqrt().max(1.01);
            (fx, fy) = dims(cell);
        }
        (self.cell, self.origin, self.nx, self.ny) = (cell, lo, fx as usize, fy as usize);
        let cells = self.nx * self.ny;
        self.start.clear();
        self.start.resize(cells + 1, 0);
        let (nx, ny) = (self.nx, self.ny);
        self.cell_of.resize(followers, 0);
        self.cell_of.par_iter_mut().zip(&xs[1..]).zip(&ys[1..]).with_min_len(REBUILD_TASK).for_each(|((c, &x), &y)| {
            let cx = (((x - lo[0]) / cell) as usize).min(nx - 1);
            let cy = (((y - lo[1]) / cell) as usize).min(ny - 1);
            *c = (cy * nx + cx) as u32;
        });
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.order.resize(followers, 0);
        self.slot.resize(n, 0);
        // Stable placement, `start[c]` serving as cell c's write cursor; after it, `start[c]`
        // holds the end of cell c, so the starts are shifted back by one cell. Only the
        // permutation is placed here; the columns are gathered through it in parallel.
        for (k, &c) in self.cell_of.iter().enumerate() {
            let s = self.start[c as usize] as usize;
            self.start[c as usize] += 1;
            self.order[s] = (k + 1) as u32;
            self.slot[k + 1] = s as u32;
        }
        self.start.copy_within(0..cells, 1);
        self.start[0] = 0;
        self.cols.resize(cols.len(), Vec::new());
        let order = &self.order;
        for (sorted, col) in [&mut self.xs, &mut self.ys]
            .into_iter()
            .chain(self.cols.iter_mut())
            .zip([xs, ys].into_iter().chain(cols.iter().copied()))
        {
            sorted.resize(followers, 0.0);
            sorted.par_iter_mut().zip(order).with_min_len(REBUILD_TASK).for_each(|(v, &row)| *v = col[row as usize]);
        }
        // Σ over robots of their runs' lengths, taken a cell at a time: every robot of a cell
        // has the same runs.
        let this = &*self;
        let candidates = (0..ny)
            .into_par_iter()
            .with_min_len((REBUILD_TASK / nx).max(1))
            .map(|cy| {
                (0..nx)
                    .map(|cx| {
                        let c = cy * nx + cx;
                        let here = u64::from(this.start[c + 1] - this.start[c]);
                        if here == 0 {
                            0
                        } else {
                            here * this.cell_runs(cx, cy).iter().map(|r| r.len() as u64).sum::<u64>()
                        }
                    })
                    .sum::<u64>()
            })
            .sum();
        self.candidates = candidates;
        true
    }

    /// The three runs of sorted positions that cover the 3 × 3 cells around row `i` (≥ 1).
    #[inline]
    pub fn runs(&self, i: usize) -> [Range<usize>; 3] {
        let c = self.cell_of[i - 1] as usize;
        self.cell_runs(c % self.nx, c / self.nx)
    }

    /// The three runs of sorted positions that cover the 3 × 3 cells around point `p`'s
    /// cell (clamped into the grid: a point outside it has no robot within reach beyond the
    /// edge cells).
    #[inline]
    pub fn runs_at(&self, p: [f64; 2]) -> [Range<usize>; 3] {
        let cx = (((p[0] - self.origin[0]) / self.cell).max(0.0) as usize).min(self.nx - 1);
        let cy = (((p[1] - self.origin[1]) / self.cell).max(0.0) as usize).min(self.ny - 1);
        self.cell_runs(cx, cy)
    }

    /// The three runs of sorted positions that cover the 3 × 3 cells around cell (cx, cy).
    #[inline]
    fn cell_runs(&self, cx: usize, cy: usize) -> [Range<usize>; 3] {
        let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(self.nx - 1));
        let run = |gy: usize| {
            let row = gy * self.nx;
            self.start[row + x0] as usize..self.start[row + x1 + 1] as usize
        };
        [if cy > 0 { run(cy - 1) } else { 0..0 }, run(cy), if cy + 1 < self.ny { run(cy + 1) } else { 0..0 }]
    }

    /// The half neighbourhood of sorted position `s`, as two runs of sorted positions after
    /// it: the rest of its cell and the cell to its right, and the three cells of the grid
    /// row above. Over all positions, each pair of robots in neighbouring cells (the same
    /// one included) appears exactly once.
    #[inline]
    pub fn half_runs(&self, s: usize) -> [Range<usize>; 2] {
        let c = self.cell_of[self.order[s] as usize - 1] as usize;
        let (cx, cy) = (c % self.nx, c / self.nx);
        let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(self.nx - 1));
        let here = s + 1..self.start[cy * self.nx + x1 + 1] as usize;
        let above = if cy + 1 < self.ny {
            let row = (cy + 1) * self.nx;
            self.start[row + x0] as usize..self.start[row + x1 + 1] as usize
        } else {
            0..0
        };
        [here, above]
    }

    /// Pairs the grid pass examines (each robot's 3 × 3 neighbourhood, itself included).
    pub fn candidates(&self) -> u64 {
        self.candidates
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn the_runs_hold_every_robot_within_reach_exactly_once() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut grid = NeighbourGrid::default();
        for (n, spread, reach) in [(2, 1.0, 0.5), (50, 10.0, 2.0), (400, 30.0, 3.0), (300, 1000.0, 1.0)] {
            let xs: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
            let ys: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
            let zeros = vec![0.0; n];
            assert!(grid.rebuild(&xs, &ys, &[&zeros], reach));
            let mut total = 0;
            for i in 1..n {
                let mut seen: Vec<usize> = grid.runs(i).into_iter().flatten().map(|s| grid.order[s] as usize).collect();
                total += seen.len();
                seen.sort_unstable();
                let len = seen.len();
                seen.dedup();
                assert_eq!(seen.len(), len, "a robot listed twice");
                assert!(seen.contains(&i));
                for j in 1..n {
                    if (xs[j] - xs[i]).hypot(ys[j] - ys[i]) <= reach {
                        assert!(seen.contains(&j), "n={n}: {j} within reach of {i} but not a candidate");
                    }
                }
                assert_eq!(grid.xs[grid.slot[i] as usize], xs[i]);
                let mut at: Vec<usize> = grid.runs_at([xs[i], ys[i]]).into_iter().flatten().collect();
                at.sort_unstable();
                let mut own: Vec<usize> = grid.runs(i).into_iter().flatten().collect();
                own.sort_unstable();
                assert_eq!(at, own);
            }
            // A point off the team's box still finds the robots within reach of it.
            let p = [spread + 0.5 * reach, -spread - 0.5 * reach];
            let near: Vec<usize> = grid.runs_at(p).into_iter().flatten().map(|s| grid.order[s] as usize).collect();
            for j in 1..n {
                if (xs[j] - p[0]).hypot(ys[j] - p[1]) <= reach {
                    assert!(near.contains(&j));
                }
            }
            assert_eq!(grid.candidates(), total as u64);
        }
        assert!(!grid.rebuild(&[0.0, f64::NAN], &[0.0, 0.0], &[], 1.0));
    }

    /// A team large enough that the rebuild splits into rayon tasks: the grid is the stable
    /// counting sort by cell, the same on one thread and on two.
    #[test]
    fn a_large_rebuild_is_the_stable_sort_by_cell_on_any_thread_count() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let n = 5 * REBUILD_TASK;
        let xs: Vec<f64> = (0..n).map(|_| rng.random_range(-60.0..60.0)).collect();
        let ys: Vec<f64> = (0..n).map(|_| rng.random_range(-40.0..40.0)).collect();
        let lane: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let build = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut grid = NeighbourGrid::default();
                assert!(grid.rebuild(&xs, &ys, &[&lane], 1.5));
                grid
            })
        };
        let grid = build(1);
        let key = |s: usize| (grid.cell_of[grid.order[s] as usize - 1], grid.order[s]);
        assert!((1..n - 1).all(|s| key(s - 1) < key(s)), "not sorted by (cell, row)");
        let mut serial = 0;
        for row in 1..n {
            let s = grid.slot[row] as usize;
            assert_eq!(grid.order[s] as usize, row);
            assert_eq!((grid.xs[s], grid.ys[s], grid.cols[0][s]), (xs[row], ys[row], lane[row]));
            serial += grid.runs(row).iter().map(|r| r.len() as u64).sum::<u64>();
        }
        assert_eq!(grid.candidates(), serial);
        let two = build(2);
        assert_eq!(
            (&two.order, &two.slot, &two.start, &two.xs, &two.ys),
            (&grid.order, &grid.slot, &grid.start, &grid.xs, &grid.ys)
        );
        assert_eq!(two.candidates(), grid.candidates());
    }

    #[test]
    fn a_sparse_team_gets_wider_cells_not_a_huge_grid() {
        let mut grid = NeighbourGrid::default();
        let xs = [0.0, 0.0, 1e7, -1e7];
        let ys = [0.0, 0.0, 1e7, 5.0];
        assert!(grid.rebuild(&xs, &ys, &[], 1.0));
        assert!(grid.nx * grid.ny <= 64, "{} × {}", grid.nx, grid.ny);
    }
}
