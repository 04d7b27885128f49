//! Euclidean distance transform of the occupancy grid (Felzenszwalb & Huttenlocher), exact
//! between cell centres: the [`DistanceField`] that lets robots far from every obstacle skip
//! exact clearance queries, and the squared transform the planner's clearance map bounds
//! with ([`super::plan`]).

use super::grid::OccupancyGrid;

/// Distance (m) from each cell centre to the nearest occupied cell centre.
#[derive(Debug, Clone)]
pub struct DistanceField {
    width: usize,
    height: usize,
    dist: Vec<f32>,
}

impl DistanceField {
    /// Builds the field in O(cells).
    pub fn new(grid: &OccupancyGrid) -> Self {
        let (w, h, res) = (grid.width(), grid.height(), grid.resolution());
        let dist =
            squared_distance_transform(w, h, grid.cells()).into_iter().map(|d2| (d2.sqrt() * res) as f32).collect();
        Self { width: w, height: h, dist }
    }

    /// Distance at cell `(cx, cy)`; 0 outside the grid.
    #[inline]
    pub fn at(&self, cx: i64, cy: i64) -> f64 {
        if cx < 0 || cy < 0 || cx >= self.width as i64 || cy >= self.height as i64 {
            return 0.0;
        }
        f64::from(self.dist[cy as usize * self.width + cx as usize])
    }
}

impl DistanceField {
    /// A lower bound (m) on the distance from `q` to any occupied cell square of `grid` (the
    /// grid this field was built from) or to its edge, at the cost of one lookup: the field
    /// is to cell centres, and a point and a cell square are each within half a cell
    /// diagonal of their centres.
    #[inline]
    pub fn lower_bound(&self, grid: &OccupancyGrid, q: [f64; 2]) -> f64 {
        let (lo, hi) = (grid.origin(), grid.upper());
        let edge = (q[0] - lo[0]).min(q[1] - lo[1]).min(hi[0] - q[0]).min(hi[1] - q[1]);
        if edge.is_nan() || edge <= 0.0 {
            return edge.min(0.0); // on or past the edge (NaN too: min ignores it)
        }
        // Inside the grid the local coordinates are positive: truncation is the floor.
        let h = grid.resolution();
        let (cx, cy) = (((q[0] - lo[0]) / h) as i64, ((q[1] - lo[1]) / h) as i64);
        (self.at(cx, cy) - h * std::f64::consts::SQRT_2).min(edge)
    }
}

/// Squared distances (in cells²) from each cell centre to the nearest `occupied` cell centre,
/// infinite when no cell is occupied; exact (Felzenszwalb & Huttenlocher, 2012). In one
/// buffer of a float a cell, transformed in place (a map of 10⁸ cells takes 0.8 GB here).
pub(crate) fn squared_distance_transform(width: usize, height: usize, occupied: &[bool]) -> Vec<f64> {
    // A finite stand-in for infinity, above any real squared distance in the grid.
    let far = 2.0 * ((width * width + height * height) as f64) + 1.0;
    let n = width.max(height);
    let mut f = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0; n + 1];

    let mut cols: Vec<f64> = occupied.iter().map(|&o| if o { 0.0 } else { far }).collect();
    for x in 0..width {
        for y in 0..height {
            f[y] = cols[y * width + x];
        }
        lower_envelope(&f[..height], &mut d[..height], &mut v, &mut z);
        for y in 0..height {
            cols[y * width + x] = d[y];
        }
    }
    for y in 0..height {
        let row = &mut cols[y * width..(y + 1) * width];
        f[..width].copy_from_slice(row);
        lower_envelope(&f[..width], &mut d[..width], &mut v, &mut z);
        row.copy_from_slice(&d[..width]);
    }
    for d2 in &mut cols {
        if *d2 >= far {
            *d2 = f64::INFINITY;
        }
    }
    cols
}

/// One-dimensional squared distance transform: `d[q] = min_p (q − p)² + f[p]`.
fn lower_envelope(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let sq = |i: usize| (i * i) as f64;
    let mut k = 0;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        loop {
            let p = v[k];
            let s = ((f[q] + sq(q)) - (f[p] + sq(p))) / (2.0 * (q - p) as f64);
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0 and z[0] is −∞: unreachable for finite s, kept for safety.
                v[0] = q;
                z[1] = f64::INFINITY;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    k = 0;
    for (q, out) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let diff = q.abs_diff(p);
        *out = (diff * diff) as f64 + f[p];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The squared transform is exact in cells², and infinite everywhere without obstacles.
    #[test]
    fn squared_transform_is_exact() {
        let mut g = OccupancyGrid::empty(37, 23, 0.5, [0.0, 0.0]);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for _ in 0..12 {
            g.set_occupied(rng.random_range(0..37), rng.random_range(0..23), true);
        }
        let d = squared_distance_transform(g.width(), g.height(), g.cells());
        for y in 0..g.height() as i64 {
            for x in 0..g.width() as i64 {
                let mut best = f64::INFINITY;
                for oy in 0..g.height() as i64 {
                    for ox in 0..g.width() as i64 {
                        if g.is_occupied(ox, oy) {
                            let d2 = ((x - ox).pow(2) + (y - oy).pow(2)) as f64;
                            best = best.min(d2);
                        }
                    }
                }
                assert_eq!(d[y as usize * g.width() + x as usize], best, "({x}, {y})");
            }
        }
        let empty = OccupancyGrid::empty(5, 4, 1.0, [0.0, 0.0]);
        assert!(squared_distance_transform(5, 4, empty.cells()).iter().all(|d2| d2.is_infinite()));
    }

    #[test]
    fn matches_brute_force() {
        let mut g = OccupancyGrid::empty(37, 23, 0.2, [0.0, 0.0]);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let occ: Vec<(usize, usize)> = (0..25).map(|_| (rng.random_range(0..37), rng.random_range(0..23))).collect();
        for &(x, y) in &occ {
            g.set_occupied(x, y, true);
        }
        let f = DistanceField::new(&g);
        for y in 0..23i64 {
            for x in 0..37i64 {
                let brute = occ
                    .iter()
                    .map(|&(ox, oy)| (((ox as i64 - x).pow(2) + (oy as i64 - y).pow(2)) as f64).sqrt() * 0.2)
                    .fold(f64::INFINITY, f64::min);
                assert!((f.at(x, y) - brute).abs() < 1e-5, "({x},{y}): {} vs {brute}", f.at(x, y));
            }
        }
    }
}
