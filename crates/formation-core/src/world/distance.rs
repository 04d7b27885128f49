//! Euclidean distance transform of the occupancy grid (Felzenszwalb & Huttenlocher), used
//! to skip exact clearance queries for robots that are far from every obstacle.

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
        let (w, h) = (grid.width(), grid.height());
        let inf = 1e20_f64;
        let mut sq: Vec<f64> = grid.cells().iter().map(|&o| if o { 0.0 } else { inf }).collect();
        let mut buf = vec![0.0; w.max(h)];
        let mut out = vec![0.0; w.max(h)];
        let mut v = vec![0usize; w.max(h)];
        let mut z = vec![0.0; w.max(h) + 1];
        for y in 0..h {
            buf[..w].copy_from_slice(&sq[y * w..(y + 1) * w]);
            edt_1d(&buf[..w], &mut out[..w], &mut v, &mut z);
            sq[y * w..(y + 1) * w].copy_from_slice(&out[..w]);
        }
        for x in 0..w {
            for y in 0..h {
                buf[y] = sq[y * w + x];
            }
            edt_1d(&buf[..h], &mut out[..h], &mut v, &mut z);
            for y in 0..h {
                sq[y * w + x] = out[y];
            }
        }
        let res = grid.resolution();
        let dist = sq.iter().map(|&d| if d >= inf { f32::INFINITY } else { (d.sqrt() * res) as f32 }).collect();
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

/// 1-D squared distance transform of sampled function `f` (lower envelope of parabolas).
fn edt_1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let key = |q: usize| f[q] + (q * q) as f64;
    for q in 1..n {
        let mut s = (key(q) - key(v[k])) / (2.0 * (q - v[k]) as f64);
        // z[0] = −∞, so k never goes below 0.
        while s <= z[k] {
            k -= 1;
            s = (key(q) - key(v[k])) / (2.0 * (q - v[k]) as f64);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        *dq = (q as f64 - p as f64).powi(2) + f[p];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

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
