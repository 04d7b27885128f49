//! The obstacle detection layer (thesis 3.1): a ring of range sensors on each robot's
//! boundary, ray-cast against the occupancy grid, and the repulsion their readings produce
//! (eqs. 3.1–3.3).

use rand::RngExt;
use rand_pcg::Pcg64;

use crate::potential::repulsion_magnitude;
use crate::world::World;
use crate::world::raycast::{self, Caster};

/// The sensor ring's numbers (`Copy` parts) and its bearings as unit vectors.
#[derive(Debug, Clone)]
pub struct SonarParams {
    /// (cos, sin) of each bearing.
    dirs: Vec<[f64; 2]>,
    /// Bearings (rad).
    bearings: Vec<f64>,
    /// Range (m) from the boundary.
    pub range: f64,
    /// Gaussian noise σ (m).
    pub noise_std: f64,
    /// Which ray caster to use.
    pub caster: Caster,
    /// Each bearing's sub-rays, as angles (rad) about the bearing: `[0]` for one ray a
    /// bearing, else evenly across the beam, edges included.
    fan: Vec<f64>,
    /// Whether the rays stop at teammates' bodies.
    pub sees_robots: bool,
}

/// Most sub-rays a beam casts.
const MAX_SUB_RAYS: usize = 64;

/// Repulsion parameters of one robot (Table 4.9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Repulsion {
    /// Scaling η.
    pub eta: f64,
    /// Influence distance d_l (m).
    pub dl: f64,
}

impl SonarParams {
    /// A ring at `bearings_deg` (degrees).
    pub fn new(bearings_deg: &[f64], range: f64, noise_std: f64) -> Self {
        let bearings: Vec<f64> = bearings_deg.iter().map(|b| b.to_radians()).collect();
        let dirs = bearings.iter().map(|b| [b.cos(), b.sin()]).collect();
        Self { dirs, bearings, range, noise_std, caster: Caster::default(), fan: vec![0.0], sees_robots: false }
    }

    /// Gives each bearing a beam `beam_deg` wide (0: one ray), cast as sub-rays spaced so
    /// that neighbours are at most one grid cell (`resolution`) apart at the end of the range
    /// from a body of radius `radius`: an obstacle one cell thick anywhere in the cone is
    /// seen (up to [`MAX_SUB_RAYS`] sub-rays, 0.9° apart at most for the widest beams).
    pub fn with_beam(mut self, beam_deg: f64, resolution: f64, radius: f64) -> Self {
        let beam = beam_deg.to_radians();
        if beam > 0.0 {
            let k = ((beam * (self.range + radius) / resolution).ceil() as usize + 1).clamp(2, MAX_SUB_RAYS);
            self.fan = (0..k).map(|j| -0.5 * beam + beam * j as f64 / (k - 1) as f64).collect();
        }
        self
    }

    /// Sub-rays a bearing casts.
    pub fn sub_rays(&self) -> usize {
        self.fan.len()
    }

    /// Number of bearings.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// Whether the ring has no sensor.
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
    }

    /// Reads every bearing of a robot at `p` with body `radius`, writing each range (m from
    /// the boundary; `f64::INFINITY` for no echo within range) to `out`, and returns the
    /// repulsion `Σ η (1/d − 1/d_l)/d² ê` (3.1, 3.3), ê pointing away from each echo along
    /// its bearing. A bearing's reading is the nearest echo among its sub-rays, from the map
    /// and from the discs `robots` (centre x, y and radius of the teammates it may see).
    ///
    /// `heading` rotates the ring (differential robots); `None` keeps it world-fixed.
    /// `bound` is a lower bound on the distance from `p` to every obstacle and the map's
    /// edge (the distance field's, or 0): the rays pass over the cells within it unread.
    #[allow(clippy::too_many_arguments)]
    pub fn sense(
        &self,
        world: &World,
        p: [f64; 2],
        heading: Option<f64>,
        radius: f64,
        bound: f64,
        robots: &[[f64; 3]],
        rep: Repulsion,
        rng: &mut Pcg64,
        out: &mut [f64],
    ) -> [f64; 2] {
        // Each ray leaves the body's boundary, within `radius` of p; the margin covers a
        // bound rounded from f32 (a relative 6e-8), with room to spare.
        let clear = bound - radius - 1e-6 * (bound.abs() + world.grid.resolution());
        let mut f = [0.0, 0.0];
        let single = self.fan.len() == 1;
        for (k, slot) in out.iter_mut().enumerate() {
            let axis = match heading {
                None => self.bearings[k],
                Some(h) => self.bearings[k] + h,
            };
            let dir = if heading.is_none() && single { self.dirs[k] } else { [axis.cos(), axis.sin()] };
            let mut hit: Option<f64> = None;
            for &off in &self.fan {
                let u = if single { dir } else { [(axis + off).cos(), (axis + off).sin()] };
                let origin = [p[0] + radius * u[0], p[1] + radius * u[1]];
                let max = hit.unwrap_or(self.range);
                // Teammates first (analytic): the map's cast then stops at the nearest of them,
                // which leaves the least of the two as it was.
                let body = robots.iter().filter_map(|c| ray_disc(origin, u, *c)).filter(|&t| t <= max).reduce(f64::min);
                let wall =
                    raycast::cast(self.caster, &world.grid, &world.shapes, origin, u, body.unwrap_or(max), clear);
                if let Some(d) = [wall, body].into_iter().flatten().reduce(f64::min) {
                    hit = Some(hit.map_or(d, |h| h.min(d)));
                }
            }
            let Some(mut d) = hit else {
                *slot = f64::INFINITY;
                continue;
            };
            if self.noise_std > 0.0 {
                d = (d + self.noise_std * gaussian(rng)).max(0.0);
            }
            *slot = d;
            let m = repulsion_magnitude(rep.eta, rep.dl, d);
            f[0] -= m * dir[0];
            f[1] -= m * dir[1];
        }
        f
    }
}

/// Distance along the unit ray `o + t u` (t ≥ 0) to the disc `(x, y, r)`: 0 from inside it,
/// `None` when the ray misses.
#[inline]
fn ray_disc(o: [f64; 2], u: [f64; 2], c: [f64; 3]) -> Option<f64> {
    let (mx, my) = (o[0] - c[0], o[1] - c[1]);
    let b = mx * u[0] + my * u[1];
    let q = mx * mx + my * my - c[2] * c[2];
    if q <= 0.0 {
        return Some(0.0);
    }
    if b >= 0.0 {
        return None; // outside and pointing away
    }
    let disc = b * b - q;
    (disc >= 0.0).then(|| -b - disc.sqrt())
}

/// A standard normal draw (Box–Muller).
fn gaussian(rng: &mut Pcg64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::world::OccupancyGrid;

    #[test]
    fn ring_reads_a_wall_and_pushes_away() {
        // 10 m x 10 m, wall face at x = 7.0.
        let mut g = OccupancyGrid::empty(100, 100, 0.1, [0.0, 0.0]);
        for cy in 0..100 {
            for cx in 70..100 {
                g.set_occupied(cx, cy, true);
            }
        }
        let world = World::from_grid(g, vec![]);
        let sonar = SonarParams::new(&[0.0, 90.0, 180.0], 4.0, 0.0);
        let mut rng = Pcg64::seed_from_u64(1);
        let mut out = [0.0; 3];
        let rep = Repulsion { eta: 40.0, dl: 2.0 };
        let f = sonar.sense(&world, [5.5, 5.0], None, 0.25, 0.0, &[], rep, &mut rng, &mut out);
        assert!((out[0] - 1.25).abs() < 1e-9, "{out:?}");
        assert_eq!(out[1], f64::INFINITY); // 4.75 m to the top edge: beyond range
        assert_eq!(out[2], f64::INFINITY); // 5.25 m to the left edge
        let expect = 40.0 * (1.0 / 1.25 - 0.5) / (1.25 * 1.25);
        assert!((f[0] + expect).abs() < 1e-9 && f[1].abs() < 1e-12, "{f:?}");
        // Turned by 90°, the first sensor looks up at the top edge, 0.75 m from the boundary.
        let f =
            sonar.sense(&world, [5.5, 9.0], Some(std::f64::consts::FRAC_PI_2), 0.25, 0.0, &[], rep, &mut rng, &mut out);
        assert!((out[0] - 0.75).abs() < 1e-9 && f[1] < 0.0, "{out:?} {f:?}");
    }

    /// A ray stops at a teammate's disc at the analytic distance, and from inside one reads 0.
    #[test]
    fn rays_stop_at_teammates_bodies() {
        let world = World::from_grid(OccupancyGrid::empty(100, 100, 0.1, [0.0, 0.0]), vec![]);
        let sonar = SonarParams::new(&[0.0, 90.0], 4.0, 0.0);
        let (mut rng, mut out, rep) = (Pcg64::seed_from_u64(1), [0.0; 2], Repulsion { eta: 1.0, dl: 2.0 });
        // A teammate of radius 0.3 at (7, 5.1): the ray y = 5 from x = 5.25 meets it at
        // x = 7 − √(0.09 − 0.01).
        sonar.sense(&world, [5.0, 5.0], None, 0.25, 0.0, &[[7.0, 5.1, 0.3]], rep, &mut rng, &mut out);
        assert!((out[0] - (1.75 - 0.08f64.sqrt())).abs() < 1e-12, "{out:?}");
        assert_eq!(out[1], f64::INFINITY);
        // Behind the ray's origin it is not seen: the ray reads the map's edge at x = 10.
        sonar.sense(&world, [8.0, 5.0], None, 0.25, 0.0, &[[7.0, 5.0, 0.3]], rep, &mut rng, &mut out);
        assert!((out[0] - 1.75).abs() < 1e-12, "{out:?}");
        sonar.sense(&world, [5.0, 5.0], None, 0.25, 0.0, &[[5.3, 5.0, 0.3]], rep, &mut rng, &mut out);
        assert_eq!(out[0], 0.0);
        // With a wall face at x = 7: a teammate before it is read, one behind it is not.
        let mut g = OccupancyGrid::empty(100, 100, 0.1, [0.0, 0.0]);
        for cy in 0..100 {
            g.set_occupied(70, cy, true);
        }
        let world = World::from_grid(g, vec![]);
        sonar.sense(&world, [5.0, 5.0], None, 0.25, 0.0, &[[6.5, 5.0, 0.3]], rep, &mut rng, &mut out);
        assert!((out[0] - 0.95).abs() < 1e-12, "{out:?}");
        sonar.sense(&world, [5.0, 5.0], None, 0.25, 0.0, &[[7.5, 5.0, 0.3]], rep, &mut rng, &mut out);
        assert!((out[0] - 1.75).abs() < 1e-12, "{out:?}");
    }

    /// A one-cell obstacle between two bearings is missed by single rays and seen by beams
    /// as wide as the gap, at its distance.
    #[test]
    fn a_beam_sees_a_one_cell_post_between_bearings() {
        let mut g = OccupancyGrid::empty(200, 200, 0.05, [0.0, 0.0]);
        // A post at 22.5° from (5, 5), 2 m away: cell of (6.848, 5.765).
        let (cx, cy) = g.cell_of([5.0 + 2.0 * 22.5f64.to_radians().cos(), 5.0 + 2.0 * 22.5f64.to_radians().sin()]);
        g.set_occupied(cx as usize, cy as usize, true);
        let world = World::from_grid(g, vec![]);
        let bearings = [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0];
        let (mut rng, rep) = (Pcg64::seed_from_u64(1), Repulsion { eta: 1.0, dl: 2.0 });
        let mut out = [0.0; 8];
        let rays = SonarParams::new(&bearings, 4.0, 0.0);
        rays.sense(&world, [5.0, 5.0], None, 0.25, 0.0, &[], rep, &mut rng, &mut out);
        assert!(out.iter().all(|d| d.is_infinite()), "{out:?}");
        let beams = SonarParams::new(&bearings, 4.0, 0.0).with_beam(45.0, 0.05, 0.25);
        assert!(beams.sub_rays() > 2);
        beams.sense(&world, [5.0, 5.0], None, 0.25, 0.0, &[], rep, &mut rng, &mut out);
        let seen: Vec<usize> = (0..8).filter(|&k| out[k].is_finite()).collect();
        assert!(!seen.is_empty() && seen.iter().all(|&k| k <= 1), "{out:?}");
        assert!(out[seen[0]] > 1.6 && out[seen[0]] < 1.8, "{out:?}");
    }
}
