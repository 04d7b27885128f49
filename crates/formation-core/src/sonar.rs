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
}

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
        Self { dirs, bearings, range, noise_std, caster: Caster::default() }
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
    /// repulsion `Σ η (1/d − 1/d_l)/d² ê` (3.1, 3.3), ê pointing away from each echo.
    ///
    /// `heading` rotates the ring (differential robots); `None` keeps it world-fixed.
    #[allow(clippy::too_many_arguments)]
    pub fn sense(
        &self,
        world: &World,
        p: [f64; 2],
        heading: Option<f64>,
        radius: f64,
        rep: Repulsion,
        rng: &mut Pcg64,
        out: &mut [f64],
    ) -> [f64; 2] {
        let mut f = [0.0, 0.0];
        for (k, slot) in out.iter_mut().enumerate() {
            let dir = match heading {
                None => self.dirs[k],
                Some(h) => {
                    let a = self.bearings[k] + h;
                    [a.cos(), a.sin()]
                }
            };
            let origin = [p[0] + radius * dir[0], p[1] + radius * dir[1]];
            let hit = raycast::cast(self.caster, &world.grid, &world.shapes, origin, dir, self.range);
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
        let f = sonar.sense(&world, [5.5, 5.0], None, 0.25, rep, &mut rng, &mut out);
        assert!((out[0] - 1.25).abs() < 1e-9, "{out:?}");
        assert_eq!(out[1], f64::INFINITY); // 4.75 m to the top edge: beyond range
        assert_eq!(out[2], f64::INFINITY); // 5.25 m to the left edge
        let expect = 40.0 * (1.0 / 1.25 - 0.5) / (1.25 * 1.25);
        assert!((f[0] + expect).abs() < 1e-9 && f[1].abs() < 1e-12, "{f:?}");
        // Turned by 90°, the first sensor looks up at the top edge, 0.75 m from the boundary.
        let f = sonar.sense(&world, [5.5, 9.0], Some(std::f64::consts::FRAC_PI_2), 0.25, rep, &mut rng, &mut out);
        assert!((out[0] - 0.75).abs() < 1e-9 && f[1] < 0.0, "{out:?} {f:?}");
    }
}
