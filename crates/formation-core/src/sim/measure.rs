//! Metric bookkeeping during a run: pair distances, contacts, clearance, speeds.

use rayon::prelude::*;

use super::neighbours::NeighbourGrid;
use super::proximity::PairSearch;
use super::{Model, Run, Simulation, State};
use crate::metrics::{CONTACT_HYSTERESIS, CONTACT_SLACK, Metrics, OscillationMeter};
use crate::vehicle;

/// Running extrema and contact sets.
#[derive(Debug, Clone)]
pub(crate) struct Measurements {
    min_pair: f64,
    contacts: Vec<(u32, u32)>,
    next_contacts: Vec<(u32, u32)>,
    candidates: Vec<usize>,
    search: PairSearch,
    /// The largest HP offset L of the team (0 for holonomic teams): the most a centre
    /// distance and an HP distance can differ by, per robot.
    hp_offset_max: f64,
    collisions: u64,
    min_clearance: f64,
    obstacle_contact: Vec<bool>,
    obstacle_contacts: u64,
    max_speed: f64,
    /// The differential robots (rows in index order), whose turn rates the metrics sum.
    differential: Vec<u32>,
    turn_rate_sq: f64,
    turn_rate_samples: u64,
    /// Each body's HP track (the leader's row unused).
    oscillation: Vec<OscillationMeter>,
    /// The low-pass gain of `oscillation` a step.
    oscillation_gain: f64,
    was_tracking: Vec<bool>,
    tracking_steps: u64,
    cap_switches: u64,
    broken_max: u64,
    min_intergroup: f64,
    wall_time: f64,
}

impl Measurements {
    /// Measurements for `n` bodies whose start has the given clearance (so that the first
    /// step needs exact queries only near obstacles).
    pub fn new(n: usize, initial_clearance: f64) -> Self {
        Self {
            min_pair: f64::INFINITY,
            contacts: Vec::new(),
            next_contacts: Vec::new(),
            candidates: Vec::new(),
            search: PairSearch::default(),
            hp_offset_max: 0.0,
            collisions: 0,
            min_clearance: initial_clearance,
            obstacle_contact: vec![false; n],
            obstacle_contacts: 0,
            max_speed: 0.0,
            differential: Vec::new(),
            turn_rate_sq: 0.0,
            turn_rate_samples: 0,
            oscillation: Vec::new(),
            oscillation_gain: 0.0,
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

    pub fn report(&self, model: &Model, run: &Run) -> Metrics {
        let s = &run.state;
        let n = s.x.len();
        let first = model.first_body();
        let (lx, ly) = (s.x[0], s.y[0]);
        let nf = n - 1;
        let (err, links) = formation_error(model, &run.state);
        let goal = model.scenario.goal;
        let arrived = goal
            .filter(|_| nf > 0)
            .map(|g| (1..n).filter(|&i| (s.x[i] - g.center[0]).hypot(s.y[i] - g.center[1]) <= g.radius).count() as u64);
        let trap = model.scenario.metrics.trap_distance;
        Metrics {
            n_robots: (n - first) as u64,
            n_followers: nf as u64,
            steps: run.steps,
            sim_time_s: run.time,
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
            tracking_time_s: if nf > 0 { self.tracking_steps as f64 * model.params.dt / nf as f64 } else { 0.0 },
            cap_switches: self.cap_switches,
            broken_links_max: self.broken_max,
            min_intergroup_distance_m: (model.topology.is_grouped() && self.min_intergroup.is_finite())
                .then_some(self.min_intergroup),
            heading_rate_rms_radps: (self.turn_rate_samples > 0)
                .then(|| (self.turn_rate_sq / self.turn_rate_samples as f64).sqrt()),
            // The steps fold the state at t before it moves: the tracks end with the current one.
            oscillation_index: {
                let ends = self.oscillation.iter().zip(run.state.hp_rows(&model.bodies)).skip(1);
                let (l, ls) = ends.fold((0.0, 0.0), |(l, ls), (m, p)| {
                    let mut m = *m;
                    m.observe(p, self.oscillation_gain);
                    (l + m.length, ls + m.smooth_length)
                });
                OscillationMeter::index(l, ls)
            },
        }
    }
}

impl Simulation {
    /// Measurements for the current state, as the run starts.
    pub(super) fn new_measurements(&self) -> Measurements {
        let n = self.run.state.x.len();
        let mut t = Measurements::new(n, self.current_clearance());
        let is_diff = |&i: &usize| self.model.bodies[i].kind == crate::scenario::RobotKind::Differential;
        t.differential = (self.first_body()..n).filter(is_diff).map(|i| i as u32).collect();
        t.hp_offset_max = self.model.bodies.iter().map(|b| b.l).fold(0.0, f64::max);
        t.oscillation = self.hp_rows().map(OscillationMeter::new).collect();
        t.oscillation_gain = OscillationMeter::gain(self.model.params.dt, self.model.scenario.metrics.oscillation_tau);
        t
    }

    /// The smallest clearance (obstacle distance minus radius) of the current state.
    pub(super) fn current_clearance(&self) -> f64 {
        (self.first_body()..self.run.state.x.len())
            .map(|i| self.model.world.clearance([self.run.state.x[i], self.run.state.y[i]]) - self.model.radius[i])
            .fold(f64::INFINITY, f64::min)
    }

    /// Folds the state at t (and the distances the passes measured on it, exact up to
    /// `seen`, the pair pass's reach) into the metrics.
    ///
    /// The per-robot terms are counts, minima and maxima, which any grouping of the robots
    /// gives to the bit, so they are folded in parallel; the one sum of floats (the turn
    /// rates) runs over the differential robots in index order.
    pub(super) fn observe(&mut self, seen: f64) {
        let n = self.run.state.x.len();
        let first = self.first_body();
        let t = &mut self.measurements;
        let s = &self.run.state;
        let r_max = self.model.radius.iter().copied().fold(0.0, f64::max);
        let (caps, dropped, clearance, bodies) =
            (&self.run.caps, &self.scratch.dropped, &self.scratch.clearance, &self.model.bodies);
        let l_max = t.hp_offset_max;
        let (nearest, other) = (&self.scratch.nearest, &self.scratch.nearest_other_group);
        let gain = t.oscillation_gain;
        let tally = (first..n)
            .into_par_iter()
            .zip(t.obstacle_contact[first..].par_iter_mut())
            .zip(t.was_tracking[first..].par_iter_mut())
            .zip(t.oscillation[first..].par_iter_mut())
            .with_min_len(OBSERVE_TASK)
            .fold(Tally::default, |mut a, (((i, contact), was_tracking), track)| {
                if i >= 1 {
                    track.observe(vehicle::hp_position([s.x[i], s.y[i]], s.heading[i], bodies[i].l), gain);
                    let tracking = caps[i].is_some();
                    a.tracking += u64::from(tracking);
                    a.switches += u64::from(tracking != *was_tracking);
                    *was_tracking = tracking;
                    a.dropped += u64::from(dropped[i]);
                    // An upper bound on the least centre distance: i's centre is at most
                    // L_i + L_max farther from its HP-nearest body's centre than the HPs are.
                    a.upper = a.upper.min(nearest[i] + bodies[i].l + l_max);
                    a.min_intergroup = a.min_intergroup.min(other[i]);
                }
                a.max_speed = a.max_speed.max((s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i]).sqrt());
                let c = clearance[i];
                a.min_clearance = a.min_clearance.min(c);
                if !*contact && c < CONTACT_SLACK {
                    *contact = true;
                    a.obstacle_contacts += 1;
                } else if *contact && c > CONTACT_HYSTERESIS {
                    *contact = false;
                }
                a
            })
            .reduce(Tally::default, Tally::merge);
        t.tracking_steps += tally.tracking;
        t.cap_switches += tally.switches;
        t.broken_max = t.broken_max.max(tally.dropped);
        t.max_speed = t.max_speed.max(tally.max_speed);
        t.min_clearance = t.min_clearance.min(tally.min_clearance);
        t.obstacle_contacts += tally.obstacle_contacts;
        t.min_intergroup = t.min_intergroup.min(tally.min_intergroup);
        t.turn_rate_samples += t.differential.len() as u64;
        for &i in &t.differential {
            t.turn_rate_sq += s.omega[i as usize] * s.omega[i as usize];
        }
        // Contacts and the least pair distance, on body centres. A pair closer than `wanted`
        // may lower the metric, and one within `touch` may be in contact; both are among the
        // robots whose HP-nearest distance, less the HP offsets, is within the larger reach
        // (for a holonomic team the offsets are 0 and the bounds exact).
        let touch = 2.0 * r_max + CONTACT_HYSTERESIS;
        // Where every HP is its body's centre (no offsets) and the least nearest distance is
        // within the pass's reach, that least is the least centre distance itself, √ of the
        // same r² the search would take: the search is left the pairs that may touch.
        let exact = l_max == 0.0 && tally.upper <= seen;
        if exact {
            t.min_pair = t.min_pair.min(tally.upper);
        }
        let wanted = if exact { touch } else { t.min_pair.min(tally.upper) };
        let reach = if wanted.is_finite() { touch.max(wanted) } else { touch };
        t.candidates.clear();
        t.candidates.extend((1..n).filter(|&i| nearest[i] - bodies[i].l - l_max <= reach));
        // The pair search sorts its candidates, so where the leader joins does not matter.
        if !t.candidates.is_empty() && self.model.leader_is_body {
            t.candidates.push(0);
        }
        t.search.search(&t.candidates, &s.x, &s.y, reach);
        t.update_contacts(&self.model.radius);
    }
}

/// Robots a rayon task of the metric passes takes at least (below twice this they run on the
/// calling thread).
const OBSERVE_TASK: usize = 4096;

/// One step's per-robot metric terms over a group of robots.
#[derive(Clone, Copy)]
struct Tally {
    tracking: u64,
    switches: u64,
    dropped: u64,
    obstacle_contacts: u64,
    max_speed: f64,
    min_clearance: f64,
    upper: f64,
    min_intergroup: f64,
}

impl Default for Tally {
    fn default() -> Self {
        Self {
            tracking: 0,
            switches: 0,
            dropped: 0,
            obstacle_contacts: 0,
            max_speed: 0.0,
            min_clearance: f64::INFINITY,
            upper: f64::INFINITY,
            min_intergroup: f64::INFINITY,
        }
    }
}

impl Tally {
    fn merge(self, o: Self) -> Self {
        Self {
            tracking: self.tracking + o.tracking,
            switches: self.switches + o.switches,
            dropped: self.dropped + o.dropped,
            obstacle_contacts: self.obstacle_contacts + o.obstacle_contacts,
            max_speed: self.max_speed.max(o.max_speed),
            min_clearance: self.min_clearance.min(o.min_clearance),
            upper: self.upper.min(o.upper),
            min_intergroup: self.min_intergroup.min(o.min_intergroup),
        }
    }
}

impl Measurements {
    /// Folds the pair search's result into the metrics: the least distance found, and the
    /// contacts against the previous step's. A pair touches when its centres are closer than
    /// its radii (within [`CONTACT_SLACK`]), and stays in contact until it parts by [`CONTACT_HYSTERESIS`]; each new
    /// contact is a collision.
    ///
    /// The search's pairs and the previous contacts are both sorted by `(a, b)`, so one walk
    /// along both finds each pair's previous state (a binary search a pair was 40 % of a
    /// collapsed 1 024-robot team's step, with tens of thousands of pairs in reach).
    fn update_contacts(&mut self, radius: &[f64]) {
        self.next_contacts.clear();
        let mut before = self.contacts.iter().copied().peekable();
        for p in &self.search.found {
            self.min_pair = self.min_pair.min(p.d);
            let (a, b) = (p.a as usize, p.b as usize);
            let touch = radius[a] + radius[b];
            let key = (p.a, p.b);
            while before.next_if(|&k| k < key).is_some() {}
            let was = before.next_if_eq(&key).is_some();
            if p.d < touch + CONTACT_SLACK || (was && p.d <= touch + CONTACT_HYSTERESIS) {
                self.collisions += u64::from(!was);
                // The search's pairs come sorted, so these do too.
                self.next_contacts.push(key);
            }
        }
        std::mem::swap(&mut self.contacts, &mut self.next_contacts);
    }
}

/// The formation error's sum and count over active links (each link's nominal d0, r within
/// its cutoff), measured on the body centres. Candidates come from a neighbour grid when the
/// links are short against the team's spread. Rows in parallel, each whole on one thread,
/// then summed in index order: the same bits on any number of threads.
fn formation_error(model: &Model, state: &State) -> (f64, u64) {
    let (xs, ys) = (&state.x, &state.y);
    let t = &*model.topology;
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
