//! Metric bookkeeping during a run: pair distances, contacts, clearance, speeds.

use rayon::prelude::*;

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
    /// The contact search's output, one buffer a fixed piece of `binned`.
    pieces: Vec<Vec<(u32, u32)>>,
    collisions: u64,
    min_clearance: f64,
    obstacle_contact: Vec<bool>,
    obstacle_contacts: u64,
    max_speed: f64,
    /// The differential robots (rows in index order), whose turn rates the metrics sum.
    differential: Vec<u32>,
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
            pieces: Vec::new(),
            collisions: 0,
            min_clearance: initial_clearance,
            obstacle_contact: vec![false; n],
            obstacle_contacts: 0,
            max_speed: 0.0,
            differential: Vec::new(),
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
    /// A tracker for the current state, as the run starts.
    pub(super) fn new_tracker(&self) -> Tracker {
        let n = self.state.x.len();
        let mut t = Tracker::new(n, self.current_clearance());
        let is_diff = |&i: &usize| self.bodies[i].kind == crate::scenario::RobotKind::Differential;
        t.differential = (self.first_body()..n).filter(is_diff).map(|i| i as u32).collect();
        t
    }

    /// The smallest clearance (obstacle distance minus radius) of the current state.
    pub(super) fn current_clearance(&self) -> f64 {
        (self.first_body()..self.state.x.len())
            .map(|i| self.world.clearance([self.state.x[i], self.state.y[i]]) - self.radius[i])
            .fold(f64::INFINITY, f64::min)
    }

    /// Folds the state at t (and the distances the passes measured on it) into the metrics.
    ///
    /// The per-robot terms are counts, minima and maxima, which any grouping of the robots
    /// gives to the bit, so they are folded in parallel; the one sum of floats (the turn
    /// rates) runs over the differential robots in index order.
    pub(super) fn observe(&mut self) {
        let n = self.state.x.len();
        let first = self.first_body();
        let t = &mut self.tracker;
        let s = &self.state;
        let r_max = self.radius.iter().copied().fold(0.0, f64::max);
        let (caps, dropped, clearance) = (&self.caps, &self.dropped, &self.clearance);
        let (nearest, other) = (&self.nearest, &self.nearest_other_group);
        let tally = (first..n)
            .into_par_iter()
            .zip(t.obstacle_contact[first..].par_iter_mut())
            .zip(t.was_tracking[first..].par_iter_mut())
            .with_min_len(OBSERVE_TASK)
            .fold(Tally::default, |mut a, ((i, contact), was_tracking)| {
                if i >= 1 {
                    let tracking = caps[i].is_some();
                    a.tracking += u64::from(tracking);
                    a.switches += u64::from(tracking != *was_tracking);
                    *was_tracking = tracking;
                    a.dropped += u64::from(dropped[i]);
                    a.min_pair = a.min_pair.min(nearest[i]);
                    a.min_intergroup = a.min_intergroup.min(other[i]);
                }
                a.max_speed = a.max_speed.max((s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i]).sqrt());
                let c = clearance[i];
                a.min_clearance = a.min_clearance.min(c);
                if !*contact && c < 0.0 {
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
        t.min_pair = t.min_pair.min(tally.min_pair);
        t.min_intergroup = t.min_intergroup.min(tally.min_intergroup);
        t.turn_rate_samples += t.differential.len() as u64;
        for &i in &t.differential {
            t.turn_rate_sq += s.omega[i as usize] * s.omega[i as usize];
        }
        t.candidates.clear();
        t.candidates.extend((1..n).filter(|&i| nearest[i] < self.radius[i] + r_max + CONTACT_HYSTERESIS));
        // The binned list is sorted below, so where the leader joins does not matter.
        if !t.candidates.is_empty() && self.leader_is_body {
            t.candidates.push(0);
        }
        t.update_contacts(&s.x, &s.y, &self.radius, 2.0 * r_max + CONTACT_HYSTERESIS);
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
    min_pair: f64,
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
            min_pair: f64::INFINITY,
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
            min_pair: self.min_pair.min(o.min_pair),
            min_intergroup: self.min_intergroup.min(o.min_intergroup),
        }
    }
}

/// Sorts a list of distinct keys, on the rayon pool when it is long: distinct keys have one
/// sorted order however it is reached. (A parallel sort hands its work to the pool as soon
/// as it splits, from a few thousand keys; for a short list that hop costs more than it saves.)
fn sort_unique<T: Ord + Send>(v: &mut [T]) {
    if v.len() < 2 * OBSERVE_TASK { v.sort_unstable() } else { v.par_sort_unstable() }
}

/// Entries of the binned candidates a rayon task of the contact search takes (fixed, so the
/// pieces, and the order they are joined in, do not depend on the thread count).
const CONTACT_CHUNK: usize = 4096;

impl Tracker {
    /// The contacts among the candidates (row indices into `x`, `y`, `radius`), against the
    /// previous step's: a pair touches when closer than its radii, and stays in contact
    /// until it parts by [`CONTACT_HYSTERESIS`]; each new contact is a collision. Only
    /// robots near another can be in contact: they are binned in cells `reach` (one contact
    /// distance plus the hysteresis) wide, and the pairs of neighbouring cells checked exactly.
    fn update_contacts(&mut self, x: &[f64], y: &[f64], radius: &[f64], reach: f64) {
        let cell = |i: usize| ((x[i] / reach).floor() as i64, (y[i] / reach).floor() as i64);
        self.binned.clear();
        self.binned.par_extend(self.candidates.par_iter().with_min_len(OBSERVE_TASK).map(|&i| (cell(i), i)));
        sort_unique(&mut self.binned);
        let pieces = self.binned.len().div_ceil(CONTACT_CHUNK);
        if self.pieces.len() < pieces {
            self.pieces.resize(pieces, Vec::new());
        }
        let (binned, contacts) = (&self.binned, &self.contacts);
        let collisions: u64 = self.pieces[..pieces]
            .par_iter_mut()
            .enumerate()
            .map(|(piece, out)| {
                out.clear();
                let mut collisions = 0;
                let range = piece * CONTACT_CHUNK..((piece + 1) * CONTACT_CHUNK).min(binned.len());
                // In sorted order the cells (nx, cy − 1…cy + 1) are one run, and its ends
                // only move forward as (cx, cy) grows: one cursor pair a column.
                let mut ends: Option<[(usize, usize); 3]> = None;
                // The first index from `k` on whose cell is not below `key` (`above`: not at
                // or below it).
                let forward = |mut k: usize, key: (i64, i64), above: bool| {
                    while k < binned.len() && (binned[k].0 < key || (above && binned[k].0 == key)) {
                        k += 1;
                    }
                    k
                };
                for &((cx, cy), a) in &binned[range] {
                    let prev = ends.unwrap_or_else(|| {
                        [cx - 1, cx, cx + 1].map(|nx| {
                            let lo = binned.partition_point(|&(c, _)| c < (nx, cy - 1));
                            (lo, lo)
                        })
                    });
                    let mut now = prev;
                    for (k, nx) in (cx - 1..=cx + 1).enumerate() {
                        let lo = forward(prev[k].0, (nx, cy - 1), false);
                        let hi = forward(prev[k].1.max(lo), (nx, cy + 1), true);
                        now[k] = (lo, hi);
                        for &(_, b) in &binned[lo..hi] {
                            if b <= a {
                                continue;
                            }
                            let d = (x[a] - x[b]).hypot(y[a] - y[b]);
                            let touch = radius[a] + radius[b];
                            let key = (a as u32, b as u32);
                            let was = contacts.binary_search(&key).is_ok();
                            if d < touch || (was && d <= touch + CONTACT_HYSTERESIS) {
                                collisions += u64::from(!was);
                                out.push(key);
                            }
                        }
                    }
                    ends = Some(now);
                }
                collisions
            })
            .sum();
        self.collisions += collisions;
        self.next_contacts.clear();
        for out in &self.pieces[..pieces] {
            self.next_contacts.extend_from_slice(out);
        }
        sort_unique(&mut self.next_contacts);
        std::mem::swap(&mut self.contacts, &mut self.next_contacts);
    }
}

/// The formation error's sum and count over active links (each link's nominal d0, r within
/// its cutoff), measured on the body centres. Candidates come from a neighbour grid when the
/// links are short against the team's spread. Rows in parallel, each whole on one thread,
/// then summed in index order: the same bits on any number of threads.
fn formation_error(sim: &Simulation) -> (f64, u64) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The contacts every pair of candidates has, by brute force.
    fn all_pairs(x: &[f64], y: &[f64], radius: &[f64], candidates: &[usize], was: &[(u32, u32)]) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for (k, &a) in candidates.iter().enumerate() {
            for &b in &candidates[k + 1..] {
                let (a, b) = (a.min(b), a.max(b));
                let d = (x[a] - x[b]).hypot(y[a] - y[b]);
                let touch = radius[a] + radius[b];
                let key = (a as u32, b as u32);
                if d < touch || (d <= touch + CONTACT_HYSTERESIS && was.binary_search(&key).is_ok()) {
                    out.push(key);
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// Enough touching robots that the contact search runs in several pieces: it finds the
    /// pairs brute force finds, keeps contacts by the hysteresis, counts each new one once,
    /// and gives the same on one thread as on two.
    #[test]
    fn the_contact_search_in_pieces_matches_all_pairs_on_any_thread_count() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let n = 3 * CONTACT_CHUNK;
        let radius: Vec<f64> = (0..n).map(|_| rng.random_range(0.1..0.3)).collect();
        let mut x: Vec<f64> = (0..n).map(|_| rng.random_range(-30.0..30.0)).collect();
        let mut y: Vec<f64> = (0..n).map(|_| rng.random_range(-25.0..25.0)).collect();
        // Every other robot a candidate, in a scrambled order, as the leader may come last.
        let mut candidates: Vec<usize> = (0..n).step_by(2).collect();
        let last = candidates.len() - 1;
        candidates.swap(0, last);
        let reach = 2.0 * 0.3 + CONTACT_HYSTERESIS;
        let run = |threads: usize, x: &[f64], y: &[f64], t: &mut Tracker| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                t.candidates.clone_from(&candidates);
                t.update_contacts(x, y, &radius, reach);
            });
        };
        let (mut one, mut two) = (Tracker::new(n, 0.0), Tracker::new(n, 0.0));
        let mut expected = Vec::new();
        let mut collisions = 0;
        for step in 0..3 {
            let next = all_pairs(&x, &y, &radius, &candidates, &expected);
            collisions += next.iter().filter(|k| expected.binary_search(k).is_err()).count() as u64;
            expected = next;
            run(1, &x, &y, &mut one);
            run(2, &x, &y, &mut two);
            assert!(!expected.is_empty());
            assert_eq!(one.contacts, expected, "step {step}");
            assert_eq!(two.contacts, expected, "step {step}");
            assert_eq!((one.collisions, two.collisions), (collisions, collisions), "step {step}");
            // Jiggle by less than the hysteresis, so that some contacts persist only by it.
            for v in x.iter_mut().chain(y.iter_mut()) {
                *v += rng.random_range(-0.6..0.6) * CONTACT_HYSTERESIS;
            }
        }
    }
}
