//! Metric bookkeeping during a run: pair distances, contacts, clearance, speeds.

use super::Simulation;
use super::neighbours::NeighbourGrid;
use crate::metrics::{CONTACT_HYSTERESIS, Metrics};

/// Running extrema and contact sets.
#[derive(Debug, Clone)]
pub(crate) struct Tracker {
    min_pair: f64,
    contacts: Vec<(u32, u32)>,
    next_contacts: Vec<(u32, u32)>,
    candidates: Vec<usize>,
    binned: Vec<((i64, i64), usize)>,
    collisions: u64,
    min_clearance: f64,
    obstacle_contact: Vec<bool>,
    obstacle_contacts: u64,
    max_speed: f64,
    turn_rate_sq: f64,
    turn_rate_samples: u64,
    was_tracking: Vec<bool>,
    tracking_steps: u64,
    cap_switches: u64,
    broken_max: u64,
    min_intergroup: f64,
    wall_time: f64,
}

impl Tracker {
    /// A tracker for `n` bodies whose start has the given clearance (so that the first
    /// step needs exact queries only near obstacles).
    pub fn new(n: usize, initial_clearance: f64) -> Self {
        Self {
            min_pair: f64::INFINITY,
            contacts: Vec::new(),
            next_contacts: Vec::new(),
            candidates: Vec::new(),
            binned: Vec::new(),
            collisions: 0,
            min_clearance: initial_clearance,
            obstacle_contact: vec![false; n],
            obstacle_contacts: 0,
            max_speed: 0.0,
            turn_rate_sq: 0.0,
            turn_rate_samples: 0,
            was_tracking: vec![false; n],
            tracking_steps: 0,
            cap_switches: 0,
            broken_max: 0,
            min_intergroup: f64::INFINITY,
            wall_time: 0.0,
        }
    }

    /// Clearances above this cannot change the metrics: they need no exact query.
    pub fn clearance_threshold(&self) -> f64 {
        self.min_clearance.max(CONTACT_HYSTERESIS)
    }

    pub fn add_wall_time(&mut self, s: f64) {
        self.wall_time += s;
    }

    pub fn report(&self, sim: &Simulation) -> Metrics {
        let s = &sim.state;
        let n = s.x.len();
        let first = sim.first_body();
        let (lx, ly) = (s.x[0], s.y[0]);
        let nf = n - 1;
        let (err, links) = formation_error(sim);
        let goal = sim.scenario.goal;
        let arrived = goal
            .filter(|_| nf > 0)
            .map(|g| (1..n).filter(|&i| (s.x[i] - g.center[0]).hypot(s.y[i] - g.center[1]) <= g.radius).count() as u64);
        let trap = sim.scenario.metrics.trap_distance;
        Metrics {
            n_robots: (n - first) as u64,
            n_followers: nf as u64,
            steps: sim.steps,
            sim_time_s: sim.time,
            wall_time_s: self.wall_time,
            min_pair_distance_m: (n - first >= 2 && self.min_pair.is_finite()).then_some(self.min_pair),
            collisions: self.collisions,
            // No body (a virtual leader alone): no clearance to report.
            min_obstacle_clearance_m: (n > first).then_some(self.min_clearance),
            obstacle_contacts: self.obstacle_contacts,
            formation_error_m: if links > 0 { err / links as f64 } else { 0.0 },
            arrived,
            arrived_fraction: arrived.map(|a| a as f64 / nf as f64),
            trapped: (1..n).filter(|&i| (s.x[i] - lx).hypot(s.y[i] - ly) > trap).count() as u64,
            max_speed_mps: self.max_speed,
            tracking_time_s: if nf > 0 { self.tracking_steps as f64 * sim.params.dt / nf as f64 } else { 0.0 },
            cap_switches: self.cap_switches,
            broken_links_max: self.broken_max,
            min_intergroup_distance_m: (sim.topology.is_grouped() && self.min_intergroup.is_finite())
                .then_some(self.min_intergroup),
            heading_rate_rms_radps: (self.turn_rate_samples > 0)
                .then(|| (self.turn_rate_sq / self.turn_rate_samples as f64).sqrt()),
        }
    }
}

impl Simulation {
    /// The smallest clearance (obstacle distance minus radius) of the current state.
    pub(super) fn current_clearance(&self) -> f64 {
        (self.first_body()..self.state.x.len())
            .map(|i| self.world.clearance([self.state.x[i], self.state.y[i]]) - self.radius[i])
            .fold(f64::INFINITY, f64::min)
    }

    /// Folds the state at t (and the distances the passes measured on it) into the metrics.
    pub(super) fn observe(&mut self) {
        let n = self.state.x.len();
        let first = self.first_body();
        let t = &mut self.tracker;
        let s = &self.state;
        let r_max = self.radius.iter().copied().fold(0.0, f64::max);
        t.candidates.clear();
        let mut dropped = 0u64;
        for i in 1..n {
            let tracking = self.caps[i].is_some();
            t.tracking_steps += u64::from(tracking);
            t.cap_switches += u64::from(tracking != t.was_tracking[i]);
            t.was_tracking[i] = tracking;
            dropped += u64::from(self.dropped[i]);
        }
        t.broken_max = t.broken_max.max(dropped);
        for i in first..n {
            t.max_speed = t.max_speed.max((s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i]).sqrt());
            if self.bodies[i].kind == crate::scenario::RobotKind::Differential {
                t.turn_rate_sq += s.omega[i] * s.omega[i];
                t.turn_rate_samples += 1;
            }
            let c = self.clearance[i];
            t.min_clearance = t.min_clearance.min(c);
            if !t.obstacle_contact[i] && c < 0.0 {
                t.obstacle_contact[i] = true;
                t.obstacle_contacts += 1;
            } else if t.obstacle_contact[i] && c > CONTACT_HYSTERESIS {
                t.obstacle_contact[i] = false;
            }
            if i >= 1 {
                t.min_pair = t.min_pair.min(self.nearest[i]);
                t.min_intergroup = t.min_intergroup.min(self.nearest_other_group[i]);
                if self.nearest[i] < self.radius[i] + r_max + CONTACT_HYSTERESIS {
                    t.candidates.push(i);
                }
            }
        }
        // Only robots near another can be in contact: bin them in cells one contact
        // distance wide and check the pairs of neighbouring cells exactly.
        if !t.candidates.is_empty() && self.leader_is_body {
            t.candidates.insert(0, 0);
        }
        let reach = 2.0 * r_max + CONTACT_HYSTERESIS;
        let cell = |i: usize| ((s.x[i] / reach).floor() as i64, (s.y[i] / reach).floor() as i64);
        t.binned.clear();
        t.binned.extend(t.candidates.iter().map(|&i| (cell(i), i)));
        t.binned.sort_unstable();
        t.next_contacts.clear();
        for &((cx, cy), a) in &t.binned {
            for nx in cx - 1..=cx + 1 {
                for ny in cy - 1..=cy + 1 {
                    let start = t.binned.partition_point(|&(c, _)| c < (nx, ny));
                    for &(c, b) in &t.binned[start..] {
                        if c != (nx, ny) {
                            break;
                        }
                        if b <= a {
                            continue;
                        }
                        let d = (s.x[a] - s.x[b]).hypot(s.y[a] - s.y[b]);
                        let touch = self.radius[a] + self.radius[b];
                        let key = (a as u32, b as u32);
                        let was = t.contacts.binary_search(&key).is_ok();
                        if d < touch || (was && d <= touch + CONTACT_HYSTERESIS) {
                            if !was {
                                t.collisions += 1;
                            }
                            t.next_contacts.push(key);
                        }
                    }
                }
            }
        }
        t.next_contacts.sort_unstable();
        std::mem::swap(&mut t.contacts, &mut t.next_contacts);
    }
}

/// The formation error's sum and count over active links (each link's nominal d0, r within
/// its cutoff), measured on the body centres. Candidates come from a neighbour grid when the
/// links are short against the team's spread. Rows in parallel, each whole on one thread,
/// then summed in index order: the same bits on any number of threads.
fn formation_error(sim: &Simulation) -> (f64, u64) {
    use rayon::prelude::*;
    let (xs, ys) = (&sim.state.x, &sim.state.y);
    let t = &*sim.topology;
    let n = xs.len();
    let followers = (n - 1) as u64;
    let mut grid = NeighbourGrid::default();
    let use_grid = grid.rebuild(xs, ys, &[], t.vehicle_reach()) && grid.candidates() < followers * followers / 4;
    let term = |i: usize, j: usize, link: &crate::potential::LinkParams| {
        let (dx, dy) = (xs[i] - xs[j], ys[i] - ys[j]);
        let (r2, c) = (dx * dx + dy * dy, link.cutoff());
        if r2 <= c * c { Some((r2.sqrt() - link.d0).abs()) } else { None }
    };
    let rows: Vec<(f64, u64)> = (1..n)
        .into_par_iter()
        .with_min_len(16)
        .map(|i| {
            let (mut err, mut links) = (0.0, 0u64);
            let mut add = |e: Option<f64>| {
                if let Some(e) = e {
                    err += e;
                    links += 1;
                }
            };
            let parent = t.parent[i];
            let lv = t.links_of(i);
            if !t.has_pairs() || t.linked(i, parent) {
                add(term(i, parent, &lv.leader));
            }
            // Each vehicle link once, from its lower index; leader links are counted above.
            let vehicle = |j: usize| j > i && j != parent && t.parent[j] != i && t.linked(i, j);
            if t.links_reach_far(i) {
                for &j in t.linked_set(i).iter().filter(|&&j| vehicle(j)) {
                    add(term(i, j, &lv.vehicle));
                }
            } else if use_grid {
                for k in grid.runs(i).into_iter().flatten() {
                    let j = grid.order[k] as usize;
                    if vehicle(j) {
                        add(term(i, j, &lv.vehicle));
                    }
                }
            } else {
                for j in (i + 1..n).filter(|&j| vehicle(j)) {
                    add(term(i, j, &lv.vehicle));
                }
            }
            (err, links)
        })
        .collect();
    rows.iter().fold((0.0, 0u64), |(e, l), &(re, rl)| (e + re, l + rl))
}
