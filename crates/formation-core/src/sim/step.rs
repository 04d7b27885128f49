//! One time step: sense, sum the forces of the control law (3.4), integrate.

use std::time::Instant;

use rand::RngExt;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use super::kernel::SquaredBounds;
use super::pairs::{PairInputs, PairSum, interaction_force, interaction_force_fast};
use super::{Simulation, StepParams, contact};
use crate::control::ControlMode;
use crate::metrics::CONTACT_HYSTERESIS;
use crate::navigation::NavigationFunction;
use crate::potential::LinkParams;
use crate::scenario::{ContactModel, NeighbourSearch, RobotKind, TrackingConfig, TrackingMode};
use crate::tracking::{self, Cap, Probe, TrackLog};
use crate::vehicle::{self, Body, DiffState};
use crate::world::OccupancyGrid;
use crate::world::distance::DistanceField;

/// A bound on every speed (m/s) and control force (N) even with saturation off: far beyond
/// any physical robot, it only keeps an unstable run (κ·dt ≥ 2 without limits) finite.
pub(crate) const SAFETY_LIMIT: f64 = 1e9;

/// Scales `v` down to length `max` when it is longer (`max = 0`: only [`SAFETY_LIMIT`]).
#[inline]
pub(crate) fn saturate(v: [f64; 2], max: f64) -> [f64; 2] {
    // √(x² + y²) rather than hypot: no overflow below SAFETY_LIMIT², and several times faster.
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    let max = if max > 0.0 { max } else { SAFETY_LIMIT };
    if n <= max {
        return v;
    }
    let m = v[0].abs().max(v[1].abs());
    if n.is_finite() && m * max < f64::MAX {
        [v[0] * max / n, v[1] * max / n]
    } else {
        // A command near f64::MAX (the square or the product overflowed): the same
        // direction at length `max`, not inf / inf = NaN, scaled to the larger component
        // first (even hypot overflows past f64::MAX / √2).
        let u = [v[0] / m, v[1] / m];
        let s = max / u[0].hypot(u[1]);
        [u[0] * s, u[1] * s]
    }
}

/// Robots a rayon task takes at least: below this the split costs more than it saves.
const MIN_TASK: usize = 8;
/// The same for the O(1)-a-robot passes (integration, holonomic points).
const INTEGRATE_TASK: usize = 4096;

impl Simulation {
    /// Advances the simulation by one time step `dt`.
    ///
    /// Forces act on each robot's holonomic point (HP; the centre for holonomic robots).
    /// The control of follower i is eq. 3.4: `c_i = Σ_j F_I(q_ij) + F_leader − κ q̇_i +
    /// F_rep(q_i) + τ_rand`, saturated at `f_max`; the leader robot's is
    /// `κ (v_cmd − q̇_L) + F_rep,L`. Holonomic robots integrate `q̈ = c` by semi-implicit
    /// Euler (`v ← sat(v + c dt, v_max)`, `q ← q + v dt`); differential ones apply the
    /// linearising `(F, τ)` of eq. 2.28 to (2.21). A virtual leader moves at `v_cmd`.
    ///
    /// Called from outside rayon's pool (a CLI's or Python's own thread), the step moves onto
    /// the pool once, so that its parallel passes split by work stealing among the workers
    /// instead of each handing itself to the pool and putting the caller to sleep until done.
    pub fn step(&mut self) {
        if rayon::current_thread_index().is_some() {
            self.step_on_pool();
        } else {
            rayon::scope(|_| self.step_on_pool());
        }
    }

    /// [`Self::step`], on a thread of the pool.
    fn step_on_pool(&mut self) {
        let start = Instant::now();
        let p = self.model.params;
        let first = usize::from(!self.model.leader_is_body);
        let v_cmd = self.run.driver.command([self.run.state.x[0], self.run.state.y[0]]);
        self.update_holonomic_points();

        if self.model.scenario.control.mode != ControlMode::Apf {
            self.remember_for_rewards();
        }

        // 1. Sensing: sonar repulsion and the clearance a metric may need, per body.
        let sees_robots = self.model.sonar.sees_robots && !self.model.sonar.is_empty() && self.bind_bodies_for_sonar();
        {
            let (world, field, sonar, state, bodies) =
                (&*self.model.world, &*self.model.field, &self.model.sonar, &self.run.state, &self.model.bodies);
            let (radius, grid) = (&self.model.radius, sees_robots.then_some(&self.scratch.bodies_grid));
            let threshold = self.measurements.clearance_threshold();
            let stride = sonar.len().max(1);
            let leader_body = self.model.leader_is_body;
            self.scratch.repulsion[first..]
                .par_iter_mut()
                .zip(self.scratch.readings[first * stride..].par_chunks_mut(stride))
                .zip(self.scratch.clearance[first..].par_iter_mut())
                .zip(self.scratch.bounds[first..].par_iter_mut())
                .zip(self.run.sonar_rngs[first..].par_iter_mut())
                .enumerate()
                .with_min_len(MIN_TASK)
                .for_each(|(k, ((((rep, out), clr), lower), rng))| {
                    let i = first + k;
                    let q = [state.x[i], state.y[i]];
                    let body = &bodies[i];
                    let rp = if i == 0 { p.leader_repulsion } else { p.repulsion };
                    // A lower bound on the distance from q to any obstacle or the map edge.
                    let bound = field.lower_bound(&world.grid, q);
                    *lower = bound;
                    // World-fixed bearings for holonomic robots, body-fixed for differential.
                    let heading = (body.kind == RobotKind::Differential).then_some(state.heading[i]);
                    let teammates = grid.map_or_else(Vec::new, |g| {
                        let reach = body.radius + sonar.range;
                        let near = |j: usize| (state.x[j] - q[0]).hypot(state.y[j] - q[1]) <= reach + radius[j];
                        let cells = if i == 0 { g.runs_at(q) } else { g.runs(i) };
                        let rows = cells.into_iter().flatten().map(|s| g.order[s] as usize);
                        let leader = (leader_body && i != 0).then_some(0);
                        rows.chain(leader)
                            .filter(|&j| j != i && near(j))
                            .map(|j| [state.x[j], state.y[j], radius[j]])
                            .collect()
                    });
                    *rep = if sonar.is_empty() {
                        [0.0; 2]
                    } else if teammates.is_empty() && (bound - body.radius) * (1.0 - 1e-6) > sonar.range {
                        // No ray from the boundary can reach an obstacle within range: the
                        // ring reads nothing, exactly as casting it would (no echo, no noise
                        // draw), at the cost of one lookup. (The factor covers the field's
                        // f32 rounding, 6e-8 relative.)
                        out.fill(f64::INFINITY);
                        [0.0; 2]
                    } else {
                        sonar.sense(world, q, heading, body.radius, bound, &teammates, rp, rng, out)
                    };
                    // The same bound skips the exact clearance query for robots that cannot
                    // change the clearance metric this step.
                    *clr =
                        if bound - body.radius >= threshold { f64::INFINITY } else { world.clearance(q) - body.radius };
                });
        }

        // 2. The control law of every follower, at its HP, with the leader link toward the
        //    leader or, while tracking, toward the current attraction point (3.3).
        let track = self.model.scenario.tracking;
        if track.mode != TrackingMode::Off {
            self.run.track_log.push([self.scratch.hp_x[0], self.scratch.hp_y[0]]);
        }
        let use_grid = self.rebuild_neighbours();
        // A flat team with no link to break: each pair once (Newton III), over all pairs or
        // the grid's.
        let t = &*self.model.topology;
        let mutual = track.mode == TrackingMode::Off
            && t.is_flat()
            && self.scratch.mutual.run(
                &self.scratch.hp_x,
                &self.scratch.hp_y,
                use_grid.then_some(&self.scratch.neighbours),
                &t.levels[0].vehicle,
                self.model.scenario.sim.kernel,
            );
        {
            let hv = &self.scratch.hp_velocity;
            let xs: &[f64] = &self.scratch.hp_x;
            let ys: &[f64] = &self.scratch.hp_y;
            let topology = &*self.model.topology;
            let inputs = PairInputs {
                xs,
                ys,
                topology,
                leader_is_body: self.model.leader_is_body,
                grid: use_grid.then_some(&self.scratch.neighbours),
                mutual: mutual.then_some(&self.scratch.mutual),
                kernel: self.model.scenario.sim.kernel,
                bounds: SquaredBounds::new(&topology.levels[0].vehicle),
            };
            let law = FollowerLaw {
                inputs,
                track,
                params: p,
                repulsion: &self.scratch.repulsion,
                bodies: &self.model.bodies,
                heading: &self.run.state.heading,
                hv,
                grid: &self.model.world.grid,
                field: &self.model.field,
                log: &self.run.track_log,
                nav: self.model.navigation.as_deref(),
                centres: [&self.run.state.x, &self.run.state.y],
                radius: &self.model.radius,
                first,
                control: self.model.scenario.control.mode,
                actions: &self.run.actions,
            };
            self.scratch.force[1..]
                .par_iter_mut()
                .zip(self.scratch.nearest[1..].par_iter_mut())
                .zip(self.scratch.nearest_other_group[1..].par_iter_mut())
                .zip(self.run.random_rngs[1..].par_iter_mut())
                .zip(self.run.caps[1..].par_iter_mut())
                .zip(self.scratch.dropped[1..].par_iter_mut())
                .enumerate()
                .with_min_len(MIN_TASK)
                .for_each(|(k, (((((f, near), other), rng), cap), dropped))| {
                    let out = law.control(k + 1, rng, cap);
                    (*f, *near, *other, *dropped) =
                        (out.force, out.sum.nearest, out.sum.nearest_other_group, out.sum.dropped);
                });
        }
        if self.model.leader_is_body {
            let (rep, hv) = (self.scratch.repulsion[0], self.scratch.hp_velocity[0]);
            let lat = vehicle::lateral_damping(&self.model.bodies[0], self.run.state.heading[0], hv);
            let u = [p.kappa * (v_cmd[0] - hv[0]) + rep[0] + lat[0], p.kappa * (v_cmd[1] - hv[1]) + rep[1] + lat[1]];
            self.scratch.force[0] = saturate(u, p.f_max);
        }

        // 3. Metrics read the state at t, before it moves.
        self.observe(if use_grid { self.neighbour_reach() } else { f64::INFINITY });

        // 4. Integration, each robot on its own (in parallel: no robot reads another's).
        let resolve = self.model.scenario.physics.contacts == ContactModel::Resolve;
        if resolve {
            self.scratch.contacts.remember(&self.run.state);
        }
        let s = &mut self.run.state;
        let (bodies, force, virtual_leader) = (&self.model.bodies, &self.scratch.force, !self.model.leader_is_body);
        (&mut s.x, &mut s.y, &mut s.vx, &mut s.vy, &mut s.heading, &mut s.speed, &mut s.omega)
            .into_par_iter()
            .enumerate()
            .with_min_len(INTEGRATE_TASK)
            .for_each(|(i, (x, y, vx, vy, heading, speed, omega))| {
                if i == 0 && virtual_leader {
                    (*vx, *vy) = (v_cmd[0], v_cmd[1]);
                    *x += v_cmd[0] * p.dt;
                    *y += v_cmd[1] * p.dt;
                    return;
                }
                let body = &bodies[i];
                match body.kind {
                    RobotKind::Holonomic => {
                        let v = saturate([*vx + force[i][0] * p.dt, *vy + force[i][1] * p.dt], p.v_max);
                        (*vx, *vy) = (v[0], v[1]);
                        *x += v[0] * p.dt;
                        *y += v[1] * p.dt;
                    }
                    RobotKind::Differential => {
                        let mut d = DiffState { r: [*x, *y], theta: *heading, v: *speed, omega: *omega };
                        vehicle::step_differential(body, &mut d, force[i], p.v_max, p.dt);
                        let (sn, cs) = d.theta.sin_cos();
                        (*x, *y, *heading, *speed, *omega) = (d.r[0], d.r[1], d.theta, d.v, d.omega);
                        (*vx, *vy) = (d.v * cs, d.v * sn);
                    }
                }
            });
        // 5. Contacts: bodies held out of obstacles and apart.
        if resolve {
            let scene = contact::Scene {
                bodies: &self.model.bodies,
                radius: &self.model.radius,
                grid: &self.model.world.grid,
                bounds: &self.scratch.bounds,
                nearest: &self.scratch.nearest,
                seen: if use_grid { self.neighbour_reach() } else { f64::INFINITY },
                first,
                v_max: p.v_max,
                dt: p.dt,
            };
            self.scratch.contacts.resolve(&mut self.run.state, &scene);
        }
        self.run.steps += 1;
        self.run.time = self.run.steps as f64 * p.dt;
        self.measurements.add_wall_time(start.elapsed().as_secs_f64());
    }
}

/// The navigation leader link (6.1): a pull of magnitude ξ along −∇φ toward `target`,
/// ramped to zero as the robot comes within d0 of it (`ξ min(1, (r − d0)/d0)`), so that
/// followers gather around the leader instead of on it. The direction is the normalised
/// gradient: φ is free of local minima, and its magnitude spans hundreds of orders between
/// the flat and the steep regions (Appendix A).
#[inline]
fn navigation_pull(nf: &NavigationFunction, link: &LinkParams, q: [f64; 2], target: [f64; 2]) -> [f64; 2] {
    let r = (target[0] - q[0]).hypot(target[1] - q[1]);
    let ramp = ((r - link.d0) / link.d0).clamp(0.0, 1.0);
    if ramp == 0.0 {
        return [0.0, 0.0];
    }
    let g = nf.gradient(q, target);
    let n = g[0].hypot(g[1]);
    if !(n > 0.0 && n.is_finite()) {
        return [0.0, 0.0];
    }
    [-link.xi * ramp * g[0] / n, -link.xi * ramp * g[1] / n]
}

impl Simulation {
    /// Rebuilds the neighbour grid when `[sim] neighbours` asks for it or, under `"auto"`,
    /// when the grid pass is estimated cheaper than all pairs; returns whether the pass
    /// uses it. The estimate counts pair evaluations: N² for all pairs, the robots in each
    /// robot's 3 × 3 cells plus a fixed overhead a robot for the grid (its three runs, their
    /// padded last chunks, the sort). It depends on the state alone, so every entry point
    /// and thread count makes the same choice.
    fn rebuild_neighbours(&mut self) -> bool {
        /// Pair evaluations a robot's grid bookkeeping costs, measured on `benches/step.rs`.
        const GRID_OVERHEAD: u64 = 16;
        /// Below this many followers all pairs always win.
        const MIN_GRID: usize = 64;
        let mode = self.model.scenario.sim.neighbours;
        let followers = self.run.state.x.len() - 1;
        if mode == NeighbourSearch::AllPairs || (mode == NeighbourSearch::Auto && followers < MIN_GRID) {
            return false;
        }
        let t = &*self.model.topology;
        let reach = self.neighbour_reach();
        if !self.scratch.neighbours.rebuild(&self.scratch.hp_x, &self.scratch.hp_y, &t.lanes(), reach) {
            return false;
        }
        let f = followers as u64;
        mode == NeighbourSearch::Grid || self.scratch.neighbours.candidates() + GRID_OVERHEAD * f < f * f
    }

    /// The goal distances and actions of this step, for its rewards.
    fn remember_for_rewards(&mut self) {
        let goal = self.model.scenario.goal.map(|g| g.center);
        let m = &mut self.run.memory;
        for (k, d) in m.goal_distance.iter_mut().enumerate() {
            let i = k + 1;
            *d = goal.map_or(0.0, |g| (g[0] - self.scratch.hp_x[i]).hypot(g[1] - self.scratch.hp_y[i]));
        }
        m.actions.copy_from_slice(&self.run.actions[1..]);
    }

    /// Bins the followers' centres for the sonar's view of teammates, in cells one sonar
    /// reach (range, a radius each side) wide; false when it cannot (fewer than two rows).
    fn bind_bodies_for_sonar(&mut self) -> bool {
        let r_max = self.model.radius.iter().copied().fold(0.0, f64::max);
        let reach = self.model.sonar.range + 2.0 * r_max;
        self.scratch.bodies_grid.rebuild(&self.run.state.x, &self.run.state.y, &[], reach)
    }

    /// The neighbour grid's reach: the links' and the contacts' (every pair that can touch).
    fn neighbour_reach(&self) -> f64 {
        self.model.topology.vehicle_reach().max(self.model.contact_reach + CONTACT_HYSTERESIS)
    }

    /// HP positions and velocities of the state at t (2.23, 2.24); also the columns the
    /// pair pass reads.
    fn update_holonomic_points(&mut self) {
        let (s, bodies) = (&self.run.state, &self.model.bodies);
        (&mut self.scratch.hp_velocity, &mut self.scratch.hp_x, &mut self.scratch.hp_y)
            .into_par_iter()
            .enumerate()
            .with_min_len(INTEGRATE_TASK)
            .for_each(|(i, (qd, x, y))| {
                let b = &bodies[i];
                let q;
                (q, *qd) = match b.kind {
                    RobotKind::Holonomic => ([s.x[i], s.y[i]], [s.vx[i], s.vy[i]]),
                    RobotKind::Differential => (
                        vehicle::hp_position([s.x[i], s.y[i]], s.heading[i], b.l),
                        vehicle::hp_velocity(s.heading[i], s.speed[i], s.omega[i], b.l),
                    ),
                };
                (*x, *y) = (q[0], q[1]);
            });
    }
}

/// What the control law of one follower reads (eq. 3.4), shared by every follower's task.
struct FollowerLaw<'a> {
    inputs: PairInputs<'a>,
    track: TrackingConfig,
    params: StepParams,
    repulsion: &'a [[f64; 2]],
    bodies: &'a [Body],
    heading: &'a [f64],
    /// HP velocities.
    hv: &'a [[f64; 2]],
    grid: &'a OccupancyGrid,
    field: &'a DistanceField,
    log: &'a TrackLog,
    nav: Option<&'a NavigationFunction>,
    /// Body centres (x, y), for the tracking teammates' repulsion.
    centres: [&'a [f64]; 2],
    radius: &'a [f64],
    /// The first body (0 with a robot leader, 1 with a virtual one).
    first: usize,
    control: ControlMode,
    actions: &'a [[f64; 2]],
}

/// One follower's control force, and what its pair sums measured.
struct Control {
    /// The control force, saturated at `f_max`.
    force: [f64; 2],
    /// The pair sums: their nearest distances and dropped links (the force is in `force`).
    sum: PairSum,
}

impl FollowerLaw<'_> {
    /// Follower i's control (eq. 3.4): the interaction forces and the leader link, toward
    /// its formation's leader (2.5) or, while tracking, the track log's attraction point
    /// (Algorithms 1 and 4), or the navigation function's pull; then repulsion, damping
    /// `−κ q̇`, lateral damping, random forces (`rng`), the action under `[control] mode`,
    /// and saturation. `cap` is its current attraction point.
    fn control(&self, i: usize, rng: &mut Pcg64, cap: &mut Cap) -> Control {
        let Self { inputs, track, params: p, repulsion, bodies, heading, hv, .. } = self;
        let (xs, ys, topology) = (inputs.xs, inputs.ys, inputs.topology);
        // A member of a lower formation follows its formation's leader (2.5); the track log
        // is the top leader's, so only its own members track it.
        let parent = topology.parent[i];
        let leader_link = topology.links_of(i).leader;
        let (sum, target) = if track.mode == TrackingMode::Off {
            let target = [xs[parent], ys[parent]];
            (interaction_force_fast(inputs, i, target, &leader_link), target)
        } else {
            let probe = Probe {
                q: [xs[i], ys[i]],
                f_rep: repulsion[i],
                radius: bodies[i].radius,
                grid: self.grid,
                field: self.field,
            };
            let attraction = if parent == 0 {
                tracking::attraction_point(track, self.log, [xs[0], ys[0]], &probe, cap)
            } else {
                tracking::Attraction { point: [xs[parent], ys[parent]], rearranged: false }
            };
            let target = attraction.point;
            let tracking_link = LinkParams { d0: 0.0, xi: leader_link.xi * track.gain, ..leader_link };
            let link = if attraction.rearranged { &tracking_link } else { &leader_link };
            let mut sum = interaction_force(inputs, i, target, link, |j| {
                tracking::link_state(track, &probe, [xs[j], ys[j]], bodies[j].radius)
            });
            let [cx, cy] = self.centres;
            let push = tracking::teammate_repulsion(track, p.repulsion, cx, cy, self.radius, self.first, i);
            sum.force = [sum.force[0] + push[0], sum.force[1] + push[1]];
            (sum, target)
        };
        let mut fi = sum.force;
        if let Some(nf) = self.nav {
            let g = navigation_pull(nf, &leader_link, [xs[i], ys[i]], target);
            fi = [fi[0] + g[0], fi[1] + g[1]];
        }
        let lat = vehicle::lateral_damping(&bodies[i], heading[i], hv[i]);
        let mut u = [
            fi[0] + repulsion[i][0] - p.kappa * hv[i][0] + lat[0],
            fi[1] + repulsion[i][1] - p.kappa * hv[i][1] + lat[1],
        ];
        if let Some((lo, hi)) = p.random {
            u[0] += lo + (hi - lo) * rng.random::<f64>();
            u[1] += lo + (hi - lo) * rng.random::<f64>();
        }
        let a = self.actions[i];
        let u = match self.control {
            ControlMode::Apf => u,
            ControlMode::ApfAction => [u[0] + a[0], u[1] + a[1]],
            ControlMode::Action => a,
        };
        Control { force: saturate(u, p.f_max), sum }
    }
}
