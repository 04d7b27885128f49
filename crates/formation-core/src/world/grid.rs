//! The occupancy grid: the static map every sensor and metric reads.
//!
//! Cells are square, `resolution` metres a side. Cell `(cx, cy)` covers
//! `[x0 + cx·h, x0 + (cx+1)·h) × [y0 + cy·h, y0 + (cy+1)·h)` where `(x0, y0)` is the
//! world position of the lower-left corner: world y points up, so row `cy = 0` is the
//! bottom row (image loaders flip their rows). Everything outside the grid counts as
//! occupied: the world is bounded (thesis 2.2).

/// What a map file says about one cell, before the `unknown` policy is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    /// Free space.
    Free,
    /// An obstacle.
    Occupied,
    /// Unknown (ROS maps, Moving AI): becomes free or occupied by `[world] unknown`.
    Unknown,
}

/// A map as a loader produces it: cells row-major from the bottom row, y up.
#[derive(Debug, Clone)]
pub struct RawGrid {
    /// Cells per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Metres per cell.
    pub resolution: f64,
    /// World position (m) of the lower-left corner of cell (0, 0).
    pub origin: [f64; 2],
    /// `width × height` cells, row-major, row 0 at the bottom.
    pub cells: Vec<Cell>,
}

/// Cell counts of a map as loaded, before the unknown policy (`validate --json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CellCounts {
    /// Cells that are obstacles in the file.
    pub occupied: usize,
    /// Cells that are free in the file.
    pub free: usize,
    /// Cells the file marks unknown.
    pub unknown: usize,
}

/// The occupancy grid with the unknown policy applied: each cell free or occupied.
#[derive(Debug, Clone)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    resolution: f64,
    origin: [f64; 2],
    occupied: Vec<bool>,
    /// The same occupancy with a one-cell occupied border, a bit a cell ([`PaddedBits`]).
    padded: PaddedBits,
    counts: CellCounts,
}

impl OccupancyGrid {
    /// Applies the unknown policy to a loaded map.
    pub fn from_raw(raw: RawGrid, unknown_is_obstacle: bool) -> Self {
        let mut counts = CellCounts::default();
        let occupied: Vec<bool> = raw
            .cells
            .iter()
            .map(|c| match c {
                Cell::Free => {
                    counts.free += 1;
                    false
                }
                Cell::Occupied => {
                    counts.occupied += 1;
                    true
                }
                Cell::Unknown => {
                    counts.unknown += 1;
                    unknown_is_obstacle
                }
            })
            .collect();
        let padded = pad(raw.width, raw.height, &occupied);
        Self {
            width: raw.width,
            height: raw.height,
            resolution: raw.resolution,
            origin: raw.origin,
            occupied,
            padded,
            counts,
        }
    }

    /// A grid of the given size with every cell free.
    pub fn empty(width: usize, height: usize, resolution: f64, origin: [f64; 2]) -> Self {
        Self::from_raw(RawGrid { width, height, resolution, origin, cells: vec![Cell::Free; width * height] }, true)
    }

    /// Cells per row.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Metres per cell.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
    /// World position (m) of the lower-left corner.
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }
    /// World position (m) of the upper-right corner.
    pub fn upper(&self) -> [f64; 2] {
        [self.origin[0] + self.width as f64 * self.resolution, self.origin[1] + self.height as f64 * self.resolution]
    }
    /// Counts as the file gave them (unknown cells counted apart).
    pub fn counts(&self) -> CellCounts {
        self.counts
    }
    /// Occupied cells after the unknown policy.
    pub fn occupied_count(&self) -> usize {
        self.occupied.iter().filter(|&&o| o).count()
    }

    /// Whether cell `(cx, cy)` is an obstacle; cells outside the grid are.
    #[inline]
    pub fn is_occupied(&self, cx: i64, cy: i64) -> bool {
        if cx < 0 || cy < 0 || cx >= self.width as i64 || cy >= self.height as i64 {
            return true;
        }
        self.occupied[cy as usize * self.width + cx as usize]
    }

    /// Marks cell `(cx, cy)` (inside the grid) occupied or free.
    pub fn set_occupied(&mut self, cx: usize, cy: usize, occupied: bool) {
        self.occupied[cy * self.width + cx] = occupied;
        self.padded.set((cy + 1) * (self.width + 2) + cx + 1, occupied);
    }

    /// The cell holding world point `p`, possibly outside the grid.
    #[inline]
    pub fn cell_of(&self, p: [f64; 2]) -> (i64, i64) {
        (
            ((p[0] - self.origin[0]) / self.resolution).floor() as i64,
            ((p[1] - self.origin[1]) / self.resolution).floor() as i64,
        )
    }

    /// World position of the centre of cell `(cx, cy)`.
    #[inline]
    pub fn cell_center(&self, cx: i64, cy: i64) -> [f64; 2] {
        [self.origin[0] + (cx as f64 + 0.5) * self.resolution, self.origin[1] + (cy as f64 + 0.5) * self.resolution]
    }

    /// Row-major occupancy, row 0 at the bottom.
    pub fn cells(&self) -> &[bool] {
        &self.occupied
    }

    /// Occupancy with a one-cell occupied border, a bit a cell.
    #[inline]
    pub fn padded_cells(&self) -> &PaddedBits {
        &self.padded
    }

    /// Exact distance (m) from `p` to the nearest occupied cell or the grid's edge,
    /// searching only up to `max` metres; `None` when nothing is that close.
    ///
    /// The distance is to the cell squares, not their centres; a point inside an
    /// occupied cell (or outside the grid) is at distance 0.
    pub fn distance_within(&self, p: [f64; 2], max: f64) -> Option<f64> {
        self.nearest_within(p, max).map(|(_, d)| d)
    }

    /// The nearest point (m) of an occupied cell square or of the grid's edge to `p`, and
    /// its distance, searching only up to `max` metres; `None` when nothing is that close.
    /// A point inside an occupied cell (or outside the grid) is its own nearest point.
    pub fn nearest_within(&self, p: [f64; 2], max: f64) -> Option<([f64; 2], f64)> {
        let h = self.resolution;
        let (ox, oy) = (p[0] - self.origin[0], p[1] - self.origin[1]);
        let (gw, gh) = (self.width as f64 * h, self.height as f64 * h);
        // The grid's edge: the nearest of its four sides, as a local point.
        let sides = [(ox, [0.0, oy]), (oy, [ox, 0.0]), (gw - ox, [gw, oy]), (gh - oy, [ox, gh])];
        let (edge, edge_point) =
            sides.into_iter().fold((f64::INFINITY, [ox, oy]), |a, s| if s.0 < a.0 { s } else { a });
        let (mut best, mut at) = if edge <= max { (edge.max(0.0), edge_point) } else { (f64::INFINITY, [ox, oy]) };
        if best == 0.0 {
            return Some((p, 0.0));
        }
        let reach = best.min(max);
        let (cx0, cy0) = (((ox - reach) / h).floor() as i64, ((oy - reach) / h).floor() as i64);
        let (cx1, cy1) = (((ox + reach) / h).floor() as i64, ((oy + reach) / h).floor() as i64);
        for cy in cy0.max(0)..=cy1.min(self.height as i64 - 1) {
            let (lo_y, dy) = (cy as f64 * h, axis_gap(oy, cy as f64 * h, h));
            if dy >= best {
                continue;
            }
            let row = cy as usize * self.width;
            for cx in cx0.max(0)..=cx1.min(self.width as i64 - 1) {
                if self.occupied[row + cx as usize] {
                    let lo_x = cx as f64 * h;
                    let dx = axis_gap(ox, lo_x, h);
                    let d = (dx * dx + dy * dy).sqrt();
                    if d < best {
                        best = d;
                        at = [ox.clamp(lo_x, lo_x + h), oy.clamp(lo_y, lo_y + h)];
                    }
                }
            }
        }
        (best <= max).then_some(([at[0] + self.origin[0], at[1] + self.origin[1]], best))
    }
}

/// The occupancy of a `width × height` grid as bits with a one-cell occupied border.
fn pad(width: usize, height: usize, occupied: &[bool]) -> PaddedBits {
    let stride = width + 2;
    let len = stride * (height + 2);
    let mut out = PaddedBits { words: vec![u64::MAX; len.div_ceil(64)], len };
    for (cy, cells) in occupied.chunks_exact(width.max(1)).take(height).enumerate() {
        let row = (cy + 1) * stride + 1;
        for (cx, &o) in cells.iter().enumerate() {
            out.set(row + cx, o);
        }
    }
    out
}

/// Occupancy with a one-cell occupied border, row-major, `(width + 2) × (height + 2)` cells,
/// a bit a cell (1 = occupied): cell `(cx, cy)` is index `(cy + 1)·(width + 2) + cx + 1`, bit
/// `index % 64` of word `index / 64`. The ray traversal steps through it by index and needs
/// no bounds test (the border stops every ray that starts inside); at a bit a cell a
/// million robots' map (10⁸ cells) takes 14 MB, which a CPU's last-level cache can hold.
#[derive(Debug, Clone)]
pub struct PaddedBits {
    words: Vec<u64>,
    len: usize,
}

impl PaddedBits {
    /// Cells held.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether there are none.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Whether cell index `i` is occupied; every index past the end is.
    #[inline]
    pub fn get(&self, i: usize) -> bool {
        i >= self.len || (self.words[i >> 6] >> (i & 63)) & 1 != 0
    }
    fn set(&mut self, i: usize, occupied: bool) {
        let (w, b) = (i >> 6, 1u64 << (i & 63));
        if occupied { self.words[w] |= b } else { self.words[w] &= !b }
    }

    /// Steps k (1 ..= `room`) from index `at` forward to the first occupied cell, if any
    /// (`None` too when the run would pass the end): 64 cells a word.
    #[inline]
    pub fn first_after(&self, at: usize, room: usize) -> Option<usize> {
        let (lo, hi) = (at.checked_add(1)?, at.checked_add(room)?.checked_add(1)?);
        if hi > self.len {
            return None;
        }
        let mut i = lo;
        while i < hi {
            let n = (64 - (i & 63)).min(hi - i);
            let w = self.words[i >> 6] >> (i & 63);
            let w = if n < 64 { w & ((1u64 << n) - 1) } else { w };
            if w != 0 {
                return Some(i + w.trailing_zeros() as usize - at);
            }
            i += n;
        }
        None
    }

    /// Steps k (1 ..= `room`) from index `at` backward to the first occupied cell, if any
    /// (`None` too when the run would pass the start): 64 cells a word.
    #[inline]
    pub fn first_before(&self, at: usize, room: usize) -> Option<usize> {
        let lo = at.checked_sub(room)?;
        if at > self.len {
            return None;
        }
        let mut hi = at;
        while hi > lo {
            let top = hi - 1;
            let base = top & !63;
            let start = base.max(lo);
            // Bits start − base ..= top − base of the word.
            let w = self.words[top >> 6] & (u64::MAX >> (63 - (top - base)));
            let w = w & (u64::MAX << (start - base));
            if w != 0 {
                return Some(at - (base + 63 - w.leading_zeros() as usize));
            }
            hi = start;
        }
        None
    }
}

/// Distance along one axis from coordinate `x` to the interval `[lo, lo + h]`.
#[inline]
fn axis_gap(x: f64, lo: f64, h: f64) -> f64 {
    (lo - x).max(x - (lo + h)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_with(cells: &[(usize, usize)]) -> OccupancyGrid {
        let mut g = OccupancyGrid::empty(20, 10, 0.5, [-1.0, 2.0]);
        for &(x, y) in cells {
            g.set_occupied(x, y, true);
        }
        g
    }

    #[test]
    fn world_cell_round_trip_with_origin() {
        let g = grid_with(&[]);
        for cx in 0..20 {
            for cy in 0..10 {
                assert_eq!(g.cell_of(g.cell_center(cx, cy)), (cx, cy));
            }
        }
        assert_eq!(g.cell_of([-1.0, 2.0]), (0, 0));
        assert_eq!(g.cell_of([-1.01, 2.0]), (-1, 0));
        assert!(g.is_occupied(-1, 0) && g.is_occupied(0, 10) && !g.is_occupied(0, 0));
    }

    #[test]
    fn padded_cells_mirror_the_grid_with_an_occupied_border() {
        let mut g = grid_with(&[(3, 4), (19, 9), (0, 0)]);
        g.set_occupied(3, 4, false);
        g.set_occupied(7, 2, true);
        let p = g.padded_cells();
        assert_eq!(p.len(), 22 * 12);
        for cy in -1..=10 {
            for cx in -1..=20 {
                assert_eq!(p.get(((cy + 1) * 22 + cx + 1) as usize), g.is_occupied(cx, cy), "({cx}, {cy})");
            }
        }
        assert!(p.get(22 * 12) && p.get(usize::MAX));
    }

    /// The word-wise scans find what a cell-by-cell walk finds, from every start, for every
    /// length, across word boundaries, up to and past both ends.
    #[test]
    fn run_scans_are_the_cell_by_cell_walk() {
        let mut g = OccupancyGrid::empty(150, 2, 1.0, [0.0, 0.0]);
        for cx in [0, 5, 62, 63, 64, 65, 127, 128, 149] {
            g.set_occupied(cx, 0, true);
        }
        let p = g.padded_cells();
        for at in 0..p.len() {
            for room in 0..=p.len() + 1 {
                let forward = (at + room < p.len()).then(|| (1..=room).find(|&k| p.get(at + k))).flatten();
                assert_eq!(p.first_after(at, room), forward, "forward from {at}, {room} steps");
                let backward = (room <= at).then(|| (1..=room).find(|&k| p.get(at - k))).flatten();
                assert_eq!(p.first_before(at, room), backward, "backward from {at}, {room} steps");
            }
        }
    }

    #[test]
    fn distance_to_cell_squares_and_edges() {
        let g = grid_with(&[(10, 5)]); // square [4, 4.5] x [4.5, 5]
        let d = g.distance_within([3.0, 4.75], 10.0).unwrap();
        assert!((d - 1.0).abs() < 1e-12, "{d}");
        let d = g.distance_within([3.5, 3.5], 10.0).unwrap();
        assert!((d - (0.5f64 * 0.5 + 1.0).sqrt()).abs() < 1e-12, "{d}");
        // The left edge of the grid is 0.2 m away.
        let d = g.distance_within([-0.8, 4.0], 10.0).unwrap();
        assert!((d - 0.2).abs() < 1e-12);
        assert_eq!(g.distance_within([4.2, 4.7], 1.0), Some(0.0));
        assert_eq!(g.distance_within([3.0, 4.75], 0.5), None);
    }

    #[test]
    fn the_nearest_point_lies_on_the_nearest_square_or_edge_at_the_distance() {
        let g = grid_with(&[(10, 5)]); // square [4, 4.5] x [4.5, 5]
        let (q, d) = g.nearest_within([3.0, 4.75], 10.0).unwrap();
        assert_eq!(q, [4.0, 4.75]);
        assert!((d - 1.0).abs() < 1e-12);
        let (q, d) = g.nearest_within([5.0, 5.5], 10.0).unwrap();
        assert_eq!(q, [4.5, 5.0]);
        assert!((d - 0.5f64.hypot(0.5)).abs() < 1e-12);
        // Nearer the grid's left edge (x = -1) than the square.
        let (q, d) = g.nearest_within([-0.8, 4.0], 10.0).unwrap();
        assert_eq!(q, [-1.0, 4.0]);
        assert!((d - 0.2).abs() < 1e-12);
        // Inside the square: its own nearest point.
        assert_eq!(g.nearest_within([4.2, 4.7], 1.0), Some(([4.2, 4.7], 0.0)));
        assert_eq!(g.nearest_within([3.0, 4.75], 0.5), None);
    }
}
