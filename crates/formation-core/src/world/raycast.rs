//! Ray casting against the occupancy grid, for the sonar (thesis 3.1).
//!
//! Two casters give the same answer: [`cast_dda`], an Amanatides–Woo grid traversal that
//! visits only the cells the ray crosses and stops at the first occupied one (the default:
//! it is the faster, see `benches/`), and [`ObstacleShapes::cast`] through parry, the
//! geometric source of truth that tests check the traversal against.

use super::geometry::ObstacleShapes;
use super::grid::{OccupancyGrid, PaddedBits};

/// Which caster the sonar uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Caster {
    /// The grid traversal.
    #[default]
    Dda,
    /// parry's ray cast on the obstacle compound.
    Parry,
}

/// Distance along the unit direction `dir` from `origin` to the first occupied cell or the
/// grid's edge, if it is at most `max` metres; 0 when `origin` is itself inside one.
///
/// The same traversal as [`traverse`] with `stop` = [`OccupancyGrid::is_occupied`], and the
/// same bits, written for speed: the cell is an index into the grid's bordered bit array
/// ([`OccupancyGrid::padded_cells`]) that moves by ±1 or ± a row, so no cell is bounds
/// tested (the border stops the ray), and the next boundary's index is kept as an `f64`
/// that moves by ±1 (exact), so no integer is converted in the loop.
pub fn cast_dda(grid: &OccupancyGrid, origin: [f64; 2], dir: [f64; 2], max: f64) -> Option<f64> {
    cast_dda_clear(grid, origin, dir, max, 0.0)
}

/// [`cast_dda`] for a caller that knows that no occupied cell and no edge of the grid lies
/// within `clear` metres of `origin` (the distance field's bound,
/// [`DistanceField::lower_bound`](super::distance::DistanceField::lower_bound)): the cells
/// the ray enters before then are passed over unread, and the answer is the same bits.
///
/// The traversal is the merge of the x and the y boundary times, each non-decreasing, so
/// the boundaries crossed before a time `s` are a prefix of it, and its state after them
/// (the boundary indices and the cell) follows from how many of each axis there are: the
/// first index whose time, by the loop's own formula, is not below `s`.
pub fn cast_dda_clear(grid: &OccupancyGrid, origin: [f64; 2], dir: [f64; 2], max: f64, clear: f64) -> Option<f64> {
    let h = grid.resolution();
    let go = grid.origin();
    let (px, py) = (origin[0] - go[0], origin[1] - go[1]);
    let (cx, cy) = (floor_i64(px / h), floor_i64(py / h));
    // Outside the grid, or in an occupied cell (read from the bordered bits, the only
    // occupancy the ray touches: the rows it crosses are then in cache for the loop).
    if cx < 0 || cy < 0 || cx >= grid.width() as i64 || cy >= grid.height() as i64 {
        return Some(0.0);
    }
    let cells = grid.padded_cells();
    let row = grid.width() + 2;
    let mut at = (cy as usize + 1) * row + cx as usize + 1;
    if cells.get(at) {
        return Some(0.0);
    }
    let (up_x, up_y) = (dir[0] > 0.0, dir[1] > 0.0);
    let step_x: isize = if up_x { 1 } else { -1 };
    let step_y: isize = if up_y { row as isize } else { -(row as isize) };
    let (db_x, db_y) = (if up_x { 1.0 } else { -1.0 }, if up_y { 1.0 } else { -1.0 });
    // Index of the next x (y) boundary, as `traverse`'s `c + i64::from(step > 0)`.
    let mut bx = (cx + i64::from(up_x)) as f64;
    let mut by = (cy + i64::from(up_y)) as f64;
    let (inv_x, inv_y) = (1.0 / dir[0], 1.0 / dir[1]);
    // An axis the ray does not move along is never crossed: its time stays infinite, and
    // `tx < ty` never picks it, so the loop below needs no test for it.
    // (Unless neither moves, which a unit `dir` cannot do: then `traverse` answers.)
    if dir[0] == 0.0 && dir[1] == 0.0 {
        return traverse(h, go, origin, dir, max, |cx, cy| grid.is_occupied(cx, cy));
    }
    let mut tx = if dir[0] == 0.0 { f64::INFINITY } else { (bx * h - px) * inv_x };
    let mut ty = if dir[1] == 0.0 { f64::INFINITY } else { (by * h - py) * inv_y };
    // Boundaries crossed before `s`, short of `clear` by a margin for the times' rounding
    // (a relative 1e-9 of the coordinates, far above it): none enters an occupied cell.
    // Counted only where that passes over a few cells: in a cluttered map the count costs
    // more than the cells it spares.
    let s = clear - 1e-9 * (clear + px.abs() + py.abs() + h);
    let (nx, ny) = if s > SKIP_AT_LEAST * h && dir[0].is_finite() && dir[1].is_finite() {
        if s > max {
            return None; // every cell within range is free
        }
        let cells_to_s = s / h;
        let n = |b, db, p, inv, d: f64| {
            if d == 0.0 { 0 } else { crossings_before(b, db, h, p, inv, (cells_to_s * d.abs()) as usize, s) }
        };
        (n(bx, db_x, px, inv_x, dir[0]), n(by, db_y, py, inv_y, dir[1]))
    } else {
        (0, 0)
    };
    // A ray that cannot cross a boundary of the other axis within range (every ray along an
    // axis, and bearings of ±90° whose cosine is 6e-17) visits a run of one row or column:
    // scan it for the first occupied cell, then time that cell's boundary as the loop would.
    if ty > max && tx <= max && inv_x.is_finite() {
        let col = cx as usize + 1;
        let room = if up_x { row - 1 - col } else { col };
        let run = Run { at, step: step_x, room, b: bx, db: db_x, p: px, inv: inv_x, dir: dir[0], skip: nx };
        if let Some(hit) = run.scan(cells, h, max) {
            return hit;
        }
    }
    if tx > max && ty <= max && inv_y.is_finite() {
        let line = cy as usize + 1;
        let room = if up_y { grid.height() + 1 - line } else { line };
        let run = Run { at, step: step_y, room, b: by, db: db_y, p: py, inv: inv_y, dir: dir[1], skip: ny };
        if let Some(hit) = run.scan(cells, h, max) {
            return hit;
        }
    }
    if nx > 0 {
        at = at.wrapping_add_signed(step_x * nx as isize);
        bx += nx as f64 * db_x;
        tx = (bx * h - px) * inv_x;
    }
    if ny > 0 {
        at = at.wrapping_add_signed(step_y * ny as isize);
        by += ny as f64 * db_y;
        ty = (by * h - py) * inv_y;
    }
    loop {
        let t = if tx < ty {
            at = at.wrapping_add_signed(step_x);
            let t = tx;
            bx += db_x;
            tx = (bx * h - px) * inv_x;
            t
        } else {
            at = at.wrapping_add_signed(step_y);
            let t = ty;
            by += db_y;
            ty = (by * h - py) * inv_y;
            t
        };
        if t > max {
            return None;
        }
        // Off the array only if the border failed to stop the ray: occupied, as it reads.
        if cells.get(at) {
            return Some(t.max(0.0));
        }
    }
}

/// The least clearance, in cells, that [`cast_dda_clear`] passes over rather than walks.
const SKIP_AT_LEAST: f64 = 4.0;

/// How many of the boundaries `k = 0, 1, …` of one axis the ray crosses at a time below `s`,
/// boundary k's time being `((b + k·db)·h − p)·inv` as the traversal computes it (non-
/// decreasing in k): from `guess`, the count in exact arithmetic to within one (`s·|dir|/h`
/// cells, the first boundary less than a cell away), made exact by that formula.
#[inline]
fn crossings_before(b: f64, db: f64, h: f64, p: f64, inv: f64, guess: usize, s: f64) -> usize {
    let time = |k: usize| ((b + k as f64 * db) * h - p) * inv;
    let mut k = guess;
    while k > 0 && time(k - 1) >= s {
        k -= 1;
    }
    while time(k) < s {
        k += 1;
    }
    k
}

/// `x.floor() as i64` (saturating, NaN to 0) without a call to libm's `floor`.
#[inline]
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x { t.saturating_sub(1) } else { t }
}

/// A ray that crosses boundaries of one axis only, within range: from cell index `at` it
/// steps by `step` through the bordered bit grid, the k-th step (k ≥ 1) at time
/// `((b + (k − 1)·db)·h − p)·inv`, the value `cast_dda`'s loop computes for it; `room`
/// steps reach the border; the first `skip` steps enter free cells.
struct Run {
    at: usize,
    step: isize,
    room: usize,
    b: f64,
    db: f64,
    p: f64,
    inv: f64,
    dir: f64,
    skip: usize,
}

impl Run {
    /// Time of step `k` (≥ 1), non-decreasing in k (each operation rounds monotonically).
    #[inline]
    fn time(&self, k: usize, h: f64) -> f64 {
        ((self.b + (k - 1) as f64 * self.db) * h - self.p) * self.inv
    }

    /// `cast_dda`'s answer, or `None` when the scan cannot decide and the loop must: the
    /// first occupied cell within the steps that range allows (times are monotone, so the
    /// loop returns at that cell, or `None` if its time is beyond `max`).
    #[inline]
    fn scan(&self, cells: &PaddedBits, h: f64, max: f64) -> Option<Option<f64>> {
        // Enough steps to pass `max` (checked below), at most to the border.
        let reach = ((max * self.dir.abs() / h) as usize).saturating_add(2).min(self.room);
        let skip = self.skip.min(reach);
        let from = self.at.wrapping_add_signed(self.step * skip as isize);
        match first_occupied(cells, from, self.step, reach - skip).map(|k| k + skip) {
            Some(k) => {
                let t = self.time(k, h);
                Some(if t > max { None } else { Some(t.max(0.0)) })
            }
            None if reach < self.room && self.time(reach + 1, h) > max => Some(None),
            None => None,
        }
    }
}

/// Steps (1 ..= `room`) from index `at` by `step` to the first occupied cell of `cells`;
/// `None` if there is none in reach. Runs along a row read 64 cells a word.
#[inline]
fn first_occupied(cells: &PaddedBits, at: usize, step: isize, room: usize) -> Option<usize> {
    match step {
        1 => cells.first_after(at, room),
        -1 => cells.first_before(at, room),
        _ => {
            let mut i = at;
            for k in 1..=room {
                i = i.wrapping_add_signed(step);
                if i >= cells.len() {
                    return None;
                }
                if cells.get(i) {
                    return Some(k);
                }
            }
            None
        }
    }
}

/// Amanatides–Woo traversal of the cells of spacing `h` (grid corner at `grid_origin`)
/// that the ray from `origin` along unit `dir` crosses, up to `max` metres: returns the
/// distance at which the first cell with `stop(cx, cy)` is entered (0 for the start cell).
#[inline]
pub fn traverse(
    h: f64,
    grid_origin: [f64; 2],
    origin: [f64; 2],
    dir: [f64; 2],
    max: f64,
    mut stop: impl FnMut(i64, i64) -> bool,
) -> Option<f64> {
    let (px, py) = (origin[0] - grid_origin[0], origin[1] - grid_origin[1]);
    let (mut cx, mut cy) = ((px / h).floor() as i64, (py / h).floor() as i64);
    if stop(cx, cy) {
        return Some(0.0);
    }
    let step_x: i64 = if dir[0] > 0.0 { 1 } else { -1 };
    let step_y: i64 = if dir[1] > 0.0 { 1 } else { -1 };
    // Time to cross the next vertical (x) and horizontal (y) cell boundary, computed from
    // the boundary's index each time (no error accumulates along long rays), with the
    // division hoisted out of the loop.
    let inv = [1.0 / dir[0], 1.0 / dir[1]];
    let t_at = |c: i64, step: i64, p: f64, axis: usize| -> f64 {
        if dir[axis] == 0.0 { f64::INFINITY } else { ((c + i64::from(step > 0)) as f64 * h - p) * inv[axis] }
    };
    let mut tx = t_at(cx, step_x, px, 0);
    let mut ty = t_at(cy, step_y, py, 1);
    loop {
        let t = if tx < ty {
            cx += step_x;
            let t = tx;
            tx = t_at(cx, step_x, px, 0);
            t
        } else {
            cy += step_y;
            let t = ty;
            ty = t_at(cy, step_y, py, 1);
            t
        };
        if t > max {
            return None;
        }
        if stop(cx, cy) {
            return Some(t.max(0.0));
        }
    }
}

/// Casts with the chosen caster; `clear` as in [`cast_dda_clear`] (parry's cast ignores it).
#[inline]
pub fn cast(
    caster: Caster,
    grid: &OccupancyGrid,
    shapes: &ObstacleShapes,
    origin: [f64; 2],
    dir: [f64; 2],
    max: f64,
    clear: f64,
) -> Option<f64> {
    match caster {
        Caster::Dda => cast_dda_clear(grid, origin, dir, max, clear),
        Caster::Parry => shapes.cast(origin, dir, max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn room() -> OccupancyGrid {
        // 60 x 40 cells of 0.1 m: a wall at cx = 40 (x in [4.0, 4.1]), a block, random dots.
        let mut g = OccupancyGrid::empty(60, 40, 0.1, [1.0, -2.0]);
        for cy in 0..40 {
            g.set_occupied(40, cy, true);
        }
        for cx in 10..15 {
            for cy in 25..30 {
                g.set_occupied(cx, cy, true);
            }
        }
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for _ in 0..60 {
            g.set_occupied(rng.random_range(0..60), rng.random_range(0..40), true);
        }
        g
    }

    #[test]
    fn reading_against_a_known_wall() {
        let mut g = OccupancyGrid::empty(60, 40, 0.1, [1.0, -2.0]);
        for cy in 0..40 {
            g.set_occupied(40, cy, true); // wall face at x = 1.0 + 4.0 = 5.0
        }
        let d = cast_dda(&g, [2.25, 0.0], [1.0, 0.0], 10.0).unwrap();
        assert!((d - 2.75).abs() < 1e-9, "{d}");
        // At 30° the path to the face is 2.75 / cos 30°.
        let a = 30f64.to_radians();
        let d = cast_dda(&g, [2.25, -1.0], [a.cos(), a.sin()], 10.0).unwrap();
        assert!((d - 2.75 / a.cos()).abs() < 1e-9, "{d}");
        assert_eq!(cast_dda(&g, [2.25, 0.0], [1.0, 0.0], 2.0), None);
        // Away from the wall the grid's left edge (x = 1.0) is the hit.
        let d = cast_dda(&g, [2.25, 0.0], [-1.0, 0.0], 10.0).unwrap();
        assert!((d - 1.25).abs() < 1e-9);
        assert_eq!(cast_dda(&g, [5.05, 0.0], [1.0, 0.0], 10.0), Some(0.0));
    }

    /// `count` random rays against `g`: `cast_dda` gives `traverse`'s answer with
    /// `is_occupied`, bit for bit. From anywhere, also outside the grid, from cell corners
    /// and edges; along the 16 bearings of 22.5°, the axes (both zeros), the diagonals with
    /// equal components (ties between the axes' boundary times at corners), directions a
    /// hair off an axis, and any bearing; up to `reach` metres or without end.
    fn random_rays_match_the_reference(g: &OccupancyGrid, seed: u64, count: usize, reach: f64) {
        let reference = |o: [f64; 2], d: [f64; 2], max: f64| {
            traverse(g.resolution(), g.origin(), o, d, max, |cx, cy| g.is_occupied(cx, cy))
        };
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let (h, [x0, y0], [x1, y1]) = (g.resolution(), g.origin(), g.upper());
        let (w, ht) = (g.width() as u32, g.height() as u32);
        let dirs: Vec<[f64; 2]> =
            (0..16).map(|k| f64::from(k) * std::f64::consts::FRAC_PI_8).map(|a: f64| [a.cos(), a.sin()]).collect();
        let s = 0.5f64.sqrt();
        let exact =
            [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [0.0, -0.0], [-0.0, 1.0], [s, s], [-s, s], [s, -s]];
        let hair = [[1.0, 1e-17], [-1.0, 6e-17], [-6e-17, 1.0], [3e-16, -1.0], [1.0, -1e-300]];
        for i in 0..count {
            let o = match i % 4 {
                0 => [rng.random_range(x0 - 0.5..x1 + 0.5), rng.random_range(y0 - 0.5..y1 + 0.5)],
                1 => [x0 + h * f64::from(rng.random_range(0..w)), y0 + h * f64::from(rng.random_range(0..ht))],
                2 => [x0 + h * f64::from(rng.random_range(0..w)), rng.random_range(y0..y1)],
                _ => [rng.random_range(x0..x1), rng.random_range(y0..y1)],
            };
            // Five kinds against the origins' four: every kind from every kind of origin.
            let d = match i % 5 {
                0 => dirs[rng.random_range(0..dirs.len())],
                1 => exact[rng.random_range(0..exact.len())],
                2 => hair[rng.random_range(0..hair.len())],
                _ => {
                    let a: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
                    [a.cos(), a.sin()]
                }
            };
            let max = if i % 7 == 0 { f64::INFINITY } else { rng.random_range(0.0..reach) };
            let (a, b) = (cast_dda(g, o, d, max), reference(o, d, max));
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "origin {o:?} dir {d:?} max {max}: {a:?} {b:?}");
            // Told the exact clearance (to the occupied squares and the edge), or a part of
            // it, the cast passes over the cells within it: the same bits.
            let clear = g.distance_within(o, 2.0 * reach).unwrap_or(2.0 * reach) * [1.0, 0.5][i % 2];
            let a = cast_dda_clear(g, o, d, max, clear);
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "origin {o:?} dir {d:?} max {max} clear {clear}");
        }
        // Not unit directions: zero (the ray runs to the edge along y without moving), NaN.
        let inside = [x0 + 0.37 * (x1 - x0), y0 + 0.53 * (y1 - y0)];
        for d in [[0.0, 0.0], [-0.0, 0.0], [f64::NAN, 1.0], [0.0, f64::NAN], [f64::NAN, f64::NAN], [f64::NAN, 0.5]] {
            for max in [0.5, f64::INFINITY] {
                let (a, b) = (cast_dda(g, inside, d, max), reference(inside, d, max));
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "dir {d:?} max {max}");
            }
        }
    }

    /// A cluttered room: walls, a block and random dots.
    #[test]
    fn dda_is_the_reference_traversal_bit_for_bit() {
        random_rays_match_the_reference(&room(), 3, 40_000, 8.0);
    }

    /// In open space with a few posts the rays are long: the same cells and times over
    /// hundreds of cells, at 0.1 m cells and at exactly representable 0.25 m ones (where
    /// the two axes' boundary times tie exactly at corners).
    #[test]
    fn long_rays_in_open_space_are_the_reference_traversal_bit_for_bit() {
        for (h, seed) in [(0.1, 5), (0.25, 6)] {
            let mut g = OccupancyGrid::empty(203, 157, h, [-3.0, 1.5]);
            let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
            for _ in 0..40 {
                let (cx, cy) = (rng.random_range(0..200), rng.random_range(0..154));
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    g.set_occupied(cx + dx, cy + dy, true);
                }
            }
            random_rays_match_the_reference(&g, seed, 40_000, 250.0 * h);
        }
    }

    #[test]
    fn dda_agrees_with_parry_on_random_rays() {
        let g = room();
        let shapes = ObstacleShapes::new(&g);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut hits = 0;
        for _ in 0..5000 {
            let o = [rng.random_range(1.0..7.0), rng.random_range(-2.0..2.0)];
            let a: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let dir = [a.cos(), a.sin()];
            let max = rng.random_range(0.5..8.0);
            let dda = cast_dda(&g, o, dir, max);
            let parry = shapes.cast(o, dir, max);
            match (dda, parry) {
                (Some(a), Some(b)) => {
                    hits += 1;
                    assert!((a - b).abs() < 1e-9, "origin {o:?} dir {dir:?}: dda {a} parry {b}")
                }
                (None, None) => {}
                other => panic!("origin {o:?} dir {dir:?} max {max}: {other:?}"),
            }
        }
        assert!(hits > 2000, "only {hits} rays hit: the test would not discriminate");
    }
}
