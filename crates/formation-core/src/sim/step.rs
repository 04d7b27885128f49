//! One time step: sense, sum the forces of the control law (3.4), integrate.

use std::time::Instant;

use rand::RngExt;
use rayon::prelude::*;

use super::Simulation;
use super::pairs::{PairInputs, interaction_force};

/// Scales `v` down to length `max` when it is longer (`max = 0`: no limit).
#[inline]
pub(crate) fn saturate(v: [f64; 2], max: f64) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    if max > 0.0 && n > max { [v[0] * max / n, v[1] * max / n] } else { v }
}

/// Robots a rayon task takes at least: below this the split costs more than it saves.
const MIN_TASK: usize = 8;

impl Simulation {
    /// Advances the simulation by one time step `dt`.
    ///
    /// The control of follower i is eq. 3.4: `u_i = Σ_j F_I(q_ij) + F_leader − κ v_i +
    /// F_rep(q_i) + τ_rand`, saturated at `f_max`; the leader robot's is
    /// `κ (v_cmd − v_L) + F_rep,L`. Semi-implicit Euler: `v ← sat(v + u dt, v_max)`, then
    /// `q ← q + v dt`. A virtual leader moves kinematically at `v_cmd`.
    pub fn step(&mut self) {
        let start = Instant::now();
        let p = self.params;
        let n = self.state.x.len();
        let first = usize::from(!self.leader_is_body);
        let v_cmd = self.driver.command([self.state.x[0], self.state.y[0]]);

        // 1. Sensing: sonar repulsion and the clearance a metric may need, per body.
        {
            let (world, field, sonar, state, radius) =
                (&*self.world, &*self.field, &self.sonar, &self.state, &self.radius);
            let threshold = self.tracker.clearance_threshold();
            let stride = sonar.len().max(1);
            let h = world.grid.resolution();
            let (lo, hi) = (world.grid.origin(), world.grid.upper());
            self.repulsion[first..]
                .par_iter_mut()
                .zip(self.readings[first * stride..].par_chunks_mut(stride))
                .zip(self.clearance[first..].par_iter_mut())
                .zip(self.sonar_rngs[first..].par_iter_mut())
                .enumerate()
                .with_min_len(MIN_TASK)
                .for_each(|(k, (((rep, out), clr), rng))| {
                    let i = first + k;
                    let q = [state.x[i], state.y[i]];
                    let r = radius[i];
                    let rp = if i == 0 { p.leader_repulsion } else { p.repulsion };
                    *rep = if sonar.is_empty() { [0.0; 2] } else { sonar.sense(world, q, None, r, rp, rng, out) };
                    // A lower bound on the obstacle distance skips the exact query for robots
                    // that cannot change the clearance metric this step.
                    let (cx, cy) = world.grid.cell_of(q);
                    let edge = (q[0] - lo[0]).min(q[1] - lo[1]).min(hi[0] - q[0]).min(hi[1] - q[1]);
                    let bound = (field.at(cx, cy) - h * std::f64::consts::SQRT_2).min(edge);
                    *clr = if bound - r >= threshold { f64::INFINITY } else { world.clearance(q) - r };
                });
        }

        // 2. The control law of every follower.
        {
            let state = &self.state;
            let inputs = PairInputs {
                xs: &state.x,
                ys: &state.y,
                vehicle: p.vehicle,
                leader: p.leader_link,
                leader_is_body: self.leader_is_body,
            };
            let repulsion = &self.repulsion;
            self.force[1..]
                .par_iter_mut()
                .zip(self.nearest[1..].par_iter_mut())
                .zip(self.random_rngs[1..].par_iter_mut())
                .enumerate()
                .with_min_len(MIN_TASK)
                .for_each(|(k, ((f, near), rng))| {
                    let i = k + 1;
                    let (fi, nn) = interaction_force(&inputs, i);
                    let mut u = [
                        fi[0] + repulsion[i][0] - p.kappa * state.vx[i],
                        fi[1] + repulsion[i][1] - p.kappa * state.vy[i],
                    ];
                    if let Some((lo, hi)) = p.random {
                        u[0] += lo + (hi - lo) * rng.random::<f64>();
                        u[1] += lo + (hi - lo) * rng.random::<f64>();
                    }
                    *f = saturate(u, p.f_max);
                    *near = nn;
                });
        }
        if self.leader_is_body {
            let rep = self.repulsion[0];
            let u =
                [p.kappa * (v_cmd[0] - self.state.vx[0]) + rep[0], p.kappa * (v_cmd[1] - self.state.vy[0]) + rep[1]];
            self.force[0] = saturate(u, p.f_max);
        }

        // 3. Metrics read the state at t, before it moves.
        self.observe();

        // 4. Integration.
        let s = &mut self.state;
        for i in 0..n {
            let v = if i == 0 && !self.leader_is_body {
                v_cmd
            } else {
                saturate([s.vx[i] + self.force[i][0] * p.dt, s.vy[i] + self.force[i][1] * p.dt], p.v_max)
            };
            s.vx[i] = v[0];
            s.vy[i] = v[1];
            s.x[i] += v[0] * p.dt;
            s.y[i] += v[1] * p.dt;
        }
        self.steps += 1;
        self.time = self.steps as f64 * p.dt;
        self.tracker.add_wall_time(start.elapsed().as_secs_f64());
    }
}
