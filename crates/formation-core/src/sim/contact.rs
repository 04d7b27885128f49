//! The contact model (`[physics] contacts = "resolve"`): bodies that cannot pass through
//! obstacles or through each other, as in Stage, ARGoS or Gazebo. The thesis' robots are
//! points that the potentials keep apart; `"none"` keeps that idealisation.
//!
//! After each integration step:
//!
//! 1. **Positions.** Overlaps are projected out, in sweeps (until none is deeper than 1 µm,
//!    at most [`SWEEPS`]) of: every overlapping pair of discs, in the pair list's order,
//!    pushed apart along the line of centres from where the pairs before it left them
//!    (Gauss–Seidel), each body by the other's share of the pair's mass (`m_b / (m_a + m_b)`
//!    of the depth; holonomic robots are unit masses), then every body overlapping an
//!    obstacle pushed out along the direction from the nearest obstacle point (the cell
//!    squares of the occupancy grid, the same geometry as the clearance metric). A body that
//!    still overlaps an obstacle by more than [`TOLERANCE`] afterwards (pressed in by
//!    others, or its centre already inside a wall) goes back along its step, from where it
//!    was at t (clear of the walls), to the last point clear of them, and stops. Overlaps between bodies that the sweeps leave (a jam, a team
//!    placed overlapping) carry over to the next step's sweeps.
//! 2. **Velocities** (inelastic). Each pair in contact or within [`NEAR`] of it gets an
//!    equal and opposite impulse that removes the approaching part of its relative normal
//!    velocity (`Δv_a = −m_b/(m_a+m_b) λ n̂`, `Δv_b = m_a/(m_a+m_b) λ n̂`, `λ ≥ 0`) beyond
//!    what closes its gap in a step, and a body at an obstacle loses its velocity into it
//!    the same way. The impulses are found together, by sequential impulses in sweeps
//!    (projected Gauss–Seidel, each pair's from the last step's), so that in a jam the
//!    pair that gives way does not pass the approach on to the next. A differential robot
//!    keeps its non-holonomic constraint: a velocity a contact changes is projected back
//!    on its heading (the wheels take the lateral part), so it never slides sideways; its
//!    turn rate is kept. A body's speed stays within `sim.v_max`.
//!
//! Only bodies that can touch are visited: pairs among the robots whose nearest distance
//! (measured by the pair pass at t) less this step's motion is within contact reach, and
//! obstacle checks for the bodies whose distance field bound is within their radius, so a
//! step without contact costs two passes over the robots. The pairs are searched once a
//! step, out to the contact reach and a skin beyond it, and every sweep and the velocity pass
//! measure those pairs again; a search is redone only once a candidate has moved half the
//! skin since (a Verlet list, its skin doubled when a step's own sweeps outgrow it, halved
//! when it holds a few steps), so every pair within reach is always among them and the passes
//! see exactly the pairs a search of their own would give, in the same order. Every sum runs
//! in an order that depends only on the state: the same bits on any number of threads.

use rayon::prelude::*;

use super::State;
use super::proximity::PairSearch;
use super::step::{SAFETY_LIMIT, saturate};
use crate::scenario::RobotKind;
use crate::vehicle::Body;
use crate::world::grid::OccupancyGrid;

/// The largest overlap (m) a body may keep after the projection; beyond it, it goes back.
pub const TOLERANCE: f64 = 1e-3;

/// Sweeps of the position projection at most. A step's overlaps are a step's motion deep,
/// so one or two sweeps usually leave nothing; a crowd its links press together needs many
/// more, a correction crossing about one body a sweep: in `worlds/scale/collapse1024.toml`
/// (1 024 bodies, 30 across) 256 hold the deepest overlap at 1.3 mm, where 128 left 7 mm, 64
/// left 2.3 cm, the 8 simultaneous (Jacobi) sweeps this model had before 40 cm, and 256
/// alternating forward and backward 3 mm (all but the 1.3 mm with the one-sweep velocity
/// pass this model had before, which left 6.2 mm). The velocity pass's sweeps have the same
/// bound.
const SWEEPS: usize = 256;

/// An overlap below this (m) is left as it is.
const DONE: f64 = 1e-9;

/// The sweeps stop once no overlap is deeper than this (m): a micrometre, the gap within
/// which the metrics count bodies as touching ([`crate::metrics::CONTACT_SLACK`]). A jam's
/// last sweeps took its deepest overlap from 1 µm to 1 nm, half of all its sweeps, for
/// nothing any metric sees; a contact of a few bodies is resolved exactly before.
const SETTLED: f64 = 1e-6;

/// The velocity sweeps stop once no contact approaches faster than its allowance by more
/// than this (m/s): a centimetre a second, which a step of up to 0.1 s closes by at most
/// [`TOLERANCE`], and which the next step's projection takes out. A jam's sequential
/// impulses come within it in a few sweeps from the last step's, and within a millimetre a
/// second only after hundreds (a crowd's over-constrained contacts converge slowly).
const STILL: f64 = 1e-2;

/// Two bodies, or a body and an obstacle, this close beyond touching (m) are in contact for
/// the velocity pass, speculatively: they may close by their gap in the next step, no
/// faster. The projection leaves a jam's touching bodies up to [`SETTLED`] apart, apart
/// one step and overlapping the next: a pair that left the contacts at each such gap lost
/// its impulse (tens of m/s in a crowd's chains of contacts), rebuilt from nothing the next
/// step.
const NEAR: f64 = TOLERANCE;

/// Robots a rayon task of the per-robot passes takes at least.
const TASK: usize = 4096;

/// The pair list's skin, as a share of the contact reach, at least: pairs up to
/// `(1 + skin)·reach` apart are kept, good while no candidate has moved `skin·reach / 2`.
const SKIN: f64 = 0.25;

/// The skin at most. A list that the step which searched it already outgrew (its motion
/// more than half the skin) has its skin doubled at the next search, up to this.
const MAX_SKIN: f64 = 1.0;
/// Steps after which a list that held has its skin halved at the next search, down to
/// [`SKIN`].
const SHRINK_AFTER: u32 = 4;

/// What the contact pass reads besides the state.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scene<'a> {
    pub bodies: &'a [Body],
    pub radius: &'a [f64],
    pub grid: &'a OccupancyGrid,
    /// Each body's distance field bound at t, before its motion (rows ≥ `first`; see
    /// [`crate::world::distance::DistanceField::lower_bound`]), from the sensing pass.
    pub bounds: &'a [f64],
    /// Each robot's nearest other body at t, HP to HP, from the pair pass (rows ≥ 1).
    pub nearest: &'a [f64],
    /// The distance up to which the pair pass saw every body (∞ over all pairs).
    pub seen: f64,
    /// The first row with a body (1 under a virtual leader).
    pub first: usize,
    /// The speed limit (m/s; 0 = none): a body pushed by another keeps to it.
    pub v_max: f64,
    /// The step (s): a contact's gap closes in it at most.
    pub dt: f64,
}

/// The contact pass's buffers, reused from step to step.
#[derive(Debug, Clone, Default)]
pub(crate) struct Contacts {
    prev_x: Vec<f64>,
    prev_y: Vec<f64>,
    moved: Vec<f64>,
    slack: Vec<f64>,
    pair_candidates: Vec<usize>,
    /// The bodies a search takes: the candidates and those within the skin of being one, so
    /// that the next steps' candidates are among them while the list holds.
    near_candidates: Vec<usize>,
    /// Whether each body is a pair candidate this step: the list may hold pairs of earlier
    /// candidates, which its uses leave out.
    is_candidate: Vec<bool>,
    /// The list's pairs of this step's candidates, as the sweeps read them; rebuilt at each
    /// search and each step (`pairs_fresh` false: not yet this step).
    pairs: Vec<Listed>,
    pairs_fresh: bool,
    wall_candidates: Vec<usize>,
    /// The velocity pass's contacts (pairs, and bodies with an obstacle's normal), and the
    /// bodies it changed (each once, marked in `is_touched`).
    pair_contacts: Vec<PairContact>,
    wall_contacts: Vec<(usize, [f64; 2], f64)>,
    touched: Vec<usize>,
    is_touched: Vec<bool>,
    /// Each touched differential robot's heading (cos, sin), found when it is first touched:
    /// the heading stays put while the velocity sweeps move its velocity.
    heading: Vec<[f64; 2]>,
    /// The last velocity pass's impulses, by pair (`a << 32 | b`, sorted): where the next
    /// step's pass starts from.
    impulses: Vec<(u64, f64)>,
    search: PairSearch,
    /// Each body's centre at the last search, NaN for a body the search did not take
    /// (empty: no search yet). The list holds from step to step while it can.
    searched_at: Vec<[f64; 2]>,
    /// The last search's skin (0: none yet), and the steps begun since it.
    skin: f64,
    held_steps: u32,
    /// Searches every sweep, as without the list (for the tests).
    #[cfg(test)]
    search_every_sweep: bool,
    /// Keeps the skin at [`SKIN`] (for the tests).
    #[cfg(test)]
    fixed_skin: bool,
    /// Searches made, and steps with pair candidates (for the tests).
    #[cfg(test)]
    searches: u64,
    #[cfg(test)]
    steps_with_pairs: u64,
    /// The team's largest radius and HP offset, fixed for a simulation.
    extent: Option<(f64, f64)>,
}

impl Contacts {
    /// Remembers the centres at t (before integration moves them).
    pub fn remember(&mut self, s: &State) {
        self.prev_x.clone_from(&s.x);
        self.prev_y.clone_from(&s.y);
    }

    /// Resolves the contacts of the state just integrated (see the module doc).
    pub fn resolve(&mut self, s: &mut State, scene: &Scene<'_>) {
        let n = s.x.len();
        let (first, bodies, radius) = (scene.first, scene.bodies, scene.radius);
        self.held_steps = self.held_steps.saturating_add(1);
        if n <= first {
            return;
        }
        self.moved.resize(n, 0.0);
        self.slack.resize(n, 0.0);
        let (px, py) = (&self.prev_x, &self.prev_y);
        // One pass: each body's motion, and how far its body is from any obstacle at least:
        // its bound at t less its motion (the same cache lines the sensing pass just read,
        // not a second lookup in a field that may not fit in cache).
        // √(dx² + dy²) rather than hypot: no overflow at a step's motion, several times faster.
        let moved_max = self.moved[first..]
            .par_iter_mut()
            .zip(self.slack[first..].par_iter_mut())
            .enumerate()
            .with_min_len(TASK)
            .map(|(k, (m, slack))| {
                let i = first + k;
                let (dx, dy) = (s.x[i] - px[i], s.y[i] - py[i]);
                *m = (dx * dx + dy * dy).sqrt();
                *slack = scene.bounds[i] - *m - radius[i];
                *m
            })
            .reduce(|| 0.0, f64::max);
        let (r_max, l_max) = *self.extent.get_or_insert_with(|| {
            let r = radius[first..].iter().copied().fold(0.0, f64::max);
            (r, bodies[first..].iter().map(|b| b.l).fold(0.0, f64::max))
        });
        // A robot can touch another after the step only if its centre distance at t (at
        // least the HP distance less both offsets) less both motions is within reach, and an
        // obstacle only if its slack less its motion is; the projection itself moves bodies by
        // at most a step's motion, hence the margins. A body within the skin of being one (the
        // most that two bodies' motions close while the list holds) is searched with them.
        let near = self.skin.max(SKIN) * 2.0 * r_max;
        self.pair_candidates.clear();
        self.near_candidates.clear();
        self.wall_candidates.clear();
        self.is_candidate.clear();
        self.is_candidate.resize(n, false);
        self.pairs_fresh = false;
        for i in first..n {
            if self.slack[i] - 2.0 * moved_max <= TOLERANCE {
                self.wall_candidates.push(i);
            }
            if i > 0 {
                let centre = scene.nearest[i].min(scene.seen) - bodies[i].l - l_max;
                let (ahead, touch) = (centre - self.moved[i] - 3.0 * moved_max, radius[i] + r_max + TOLERANCE);
                if ahead <= touch {
                    self.pair_candidates.push(i);
                    self.is_candidate[i] = true;
                }
                if ahead <= touch + near {
                    self.near_candidates.push(i);
                }
            }
        }
        if first == 0 && !self.pair_candidates.is_empty() {
            self.pair_candidates.push(0);
            self.is_candidate[0] = true;
        }
        if first == 0 && !self.near_candidates.is_empty() {
            self.near_candidates.push(0);
        }
        if self.pair_candidates.is_empty() && self.wall_candidates.is_empty() {
            self.impulses.clear();
            return;
        }
        #[cfg(test)]
        {
            self.steps_with_pairs += u64::from(!self.pair_candidates.is_empty());
        }
        // The pairs that can be in contact: two of the largest bodies up to NEAR apart
        // (without the allowance the velocity pass missed the touching pairs of equal bodies
        // that the projection left a rounding error apart rather than within).
        let reach = 2.0 * r_max + NEAR;
        for _ in 0..SWEEPS {
            let deepest = self.push_apart(s, scene, reach).max(self.push_out(s, scene));
            if deepest <= SETTLED {
                break;
            }
        }
        self.revert_overlapping(s, scene);
        self.stop_approaching(s, scene, reach);
    }

    /// Searches the pairs of the candidates and of the bodies near being one out to `reach`
    /// and the skin, unless the last search (of this step or an earlier one, at the same
    /// reach) holds them still: every candidate was searched then and none has moved half
    /// the skin since, so each pair of them within `reach` now was within `(1 + skin)·reach`
    /// then. The pairs of bodies that are not candidates now it also holds cannot touch
    /// (that is what a candidate is), and every use of the list measures its pairs again, so
    /// they change nothing.
    fn refresh_pairs(&mut self, s: &State, scene: &Scene<'_>, reach: f64) {
        let half_skin2 = (0.5 * self.skin * reach).powi(2);
        let at = &self.searched_at;
        let moved = |&i: &usize| {
            let d2 = (s.x[i] - at[i][0]).powi(2) + (s.y[i] - at[i][1]).powi(2);
            d2.is_nan() || d2 > half_skin2 // NaN: not searched
        };
        let held = at.len() == s.x.len() && !self.pair_candidates.iter().any(moved);
        #[cfg(test)]
        let held = held && !self.search_every_sweep;
        if !held {
            #[cfg(test)]
            {
                self.searches += 1;
            }
            self.skin = match self.held_steps {
                0 => (2.0 * self.skin).min(MAX_SKIN),
                held if held >= SHRINK_AFTER => 0.5 * self.skin,
                _ => self.skin,
            }
            .max(SKIN);
            #[cfg(test)]
            if self.fixed_skin {
                self.skin = SKIN;
            }
            self.held_steps = 0;
            self.search.search(&self.near_candidates, &s.x, &s.y, (1.0 + self.skin) * reach);
            self.searched_at.clear();
            self.searched_at.resize(s.x.len(), [f64::NAN; 2]);
            for &i in &self.near_candidates {
                self.searched_at[i] = [s.x[i], s.y[i]];
            }
            self.pairs_fresh = false;
        }
        if !self.pairs_fresh {
            let (found, is_candidate) = (&self.search.found, &self.is_candidate);
            let listed = found.iter().filter(|p| is_candidate[p.a as usize] && is_candidate[p.b as usize]);
            self.pairs.clear();
            self.pairs.extend(listed.map(|p| Listed::new(p.a as usize, p.b as usize, scene)));
            self.pairs_fresh = true;
        }
    }

    /// One sweep over the overlapping pairs in the list's order, each pair pushed apart from
    /// where the pairs before it left its bodies (Gauss–Seidel); returns the deepest overlap
    /// found.
    fn push_apart(&mut self, s: &mut State, scene: &Scene<'_>, reach: f64) -> f64 {
        let mut deepest: f64 = 0.0;
        self.refresh_pairs(s, scene, reach);
        for p in &self.pairs {
            let (a, b) = (p.a as usize, p.b as usize);
            let (dx, dy) = (s.x[b] - s.x[a], s.y[b] - s.y[a]);
            let d2 = dx * dx + dy * dy;
            // Apart or touching: √d2 is within an ulp of `touch` or beyond, its depth below
            // DONE (the pairs the test below leaves, without the root; most in a jam). A pair
            // nearer is within the reach (`touch` ≤ 2·r_max).
            if d2 >= p.touch2 {
                continue;
            }
            let d = d2.sqrt();
            let depth = p.touch - d;
            if depth <= DONE {
                continue;
            }
            deepest = deepest.max(depth);
            let nrm = normal(s, a, b, d);
            let [wa, wb] = p.share;
            s.x[a] -= wa * depth * nrm[0];
            s.y[a] -= wa * depth * nrm[1];
            s.x[b] += wb * depth * nrm[0];
            s.y[b] += wb * depth * nrm[1];
        }
        deepest
    }

    /// One sweep over the bodies near obstacles, each pushed out along the direction from
    /// its nearest obstacle point; returns the deepest overlap found. A centre inside an
    /// obstacle has no such direction: it is left to [`Self::revert_overlapping`].
    fn push_out(&mut self, s: &mut State, scene: &Scene<'_>) -> f64 {
        let radius = scene.radius;
        let pushes: Vec<(usize, [f64; 2], f64)> = self
            .wall_candidates
            .par_iter()
            .with_min_len(64)
            .filter_map(|&i| {
                let q = [s.x[i], s.y[i]];
                let (p, d) = scene.grid.nearest_within(q, radius[i])?;
                let depth = radius[i] - d;
                (depth > DONE && d > 0.0).then(|| (i, [(q[0] - p[0]) / d * depth, (q[1] - p[1]) / d * depth], depth))
            })
            .collect();
        let mut deepest: f64 = 0.0;
        for (i, v, depth) in pushes {
            s.x[i] += v[0];
            s.y[i] += v[1];
            deepest = deepest.max(depth);
        }
        deepest
    }

    /// Moves every body that still overlaps an obstacle by more than [`TOLERANCE`] (its
    /// centre inside one, or pressed in by others) back along its step's displacement, from
    /// its centre at t (clear of the walls) to the last point clear of them, and stops it.
    /// Overlaps between bodies that the sweeps left (a jam, a team placed overlapping) are
    /// not undone: the next steps' sweeps go on with them.
    fn revert_overlapping(&mut self, s: &mut State, scene: &Scene<'_>) {
        /// Samples of the way back: at most half a radius apart, up to this many.
        const SAMPLES: usize = 64;
        let (grid, radius) = (scene.grid, scene.radius);
        let clear = |q: [f64; 2], r: f64| grid.nearest_within(q, r).is_none_or(|(_, d)| r - d <= TOLERANCE);
        for &i in &self.wall_candidates {
            let (now, r) = ([s.x[i], s.y[i]], radius[i]);
            if clear(now, r) {
                continue;
            }
            let from = [self.prev_x[i], self.prev_y[i]];
            let at = |t: f64| [from[0] + t * (now[0] - from[0]), from[1] + t * (now[1] - from[1])];
            let length = (now[0] - from[0]).hypot(now[1] - from[1]);
            let samples = ((2.0 * length / r).ceil() as usize).clamp(1, SAMPLES);
            // The last clear sample before the first blocked one, then bisection between them.
            let (mut lo, mut hi) = (0.0, 1.0);
            for k in 1..=samples {
                let t = k as f64 / samples as f64;
                if !clear(at(t), r) {
                    hi = t;
                    break;
                }
                lo = t;
            }
            for _ in 0..24 {
                let mid = 0.5 * (lo + hi);
                if clear(at(mid), r) { lo = mid } else { hi = mid }
            }
            [s.x[i], s.y[i]] = at(lo);
            (s.vx[i], s.vy[i], s.speed[i]) = (0.0, 0.0, 0.0);
        }
    }

    /// The inelastic velocity pass: each contact pair's impulse (a relative normal velocity
    /// `λ ≥ 0` given to the pair, `Δv_a = −m_b/(m_a+m_b) λ n̂`, `Δv_b = m_a/(m_a+m_b) λ n̂`),
    /// found by sequential impulses (projected Gauss–Seidel) in sweeps, until no contact
    /// approaches faster than its allowance by more than [`STILL`], at most [`SWEEPS`]. A
    /// pair `g ≥ 0` apart may close at `g/dt` (`w = (v_b − v_a)·n̂ ≥ −g/dt`; touching, not
    /// at all): each pair in the list's order takes the impulse that stops the rest of its
    /// approach from where the pairs before it left its bodies (`λ ← max(λ − w − g/dt, 0)`:
    /// it may give back what it gave, never pull); then each body at an obstacle loses its
    /// velocity into it beyond the same allowance. Each body a contact changes is made
    /// admissible again ([`admit`]: a differential robot on its heading, within
    /// `sim.v_max`). A pair starts from its impulse of the last step (warm start): in a jam
    /// the impulses one step needs are close to the last step's, where sweeps from nothing
    /// cross the jam about one body a sweep. One sweep from nothing, as this model once had,
    /// left a jam's touching bodies closing at metres a second.
    fn stop_approaching(&mut self, s: &mut State, scene: &Scene<'_>, reach: f64) {
        let (bodies, radius) = (scene.bodies, scene.radius);
        self.refresh_pairs(s, scene, reach);
        // The contacts and their normals (the positions stay put while the velocities move),
        // each with its last impulse.
        self.pair_contacts.clear();
        for p in &self.pairs {
            let (a, b) = (p.a as usize, p.b as usize);
            let (dx, dy) = (s.x[b] - s.x[a], s.y[b] - s.y[a]);
            let d = (dx * dx + dy * dy).sqrt();
            let gap = d - radius[a] - radius[b];
            if d <= reach && gap <= NEAR {
                let key = pair_key(a, b);
                let impulse = self.impulses.binary_search_by_key(&key, |&(k, _)| k).map_or(0.0, |k| self.impulses[k].1);
                let (share, closing) = (p.share, gap.max(0.0) / scene.dt);
                let mut contact = PairContact { a, b, normal: normal(s, a, b, d), share, closing, impulse: 0.0 };
                contact.apply(s, impulse);
                self.pair_contacts.push(contact);
            }
        }
        self.wall_contacts.clear();
        for &i in &self.wall_candidates {
            let q = [s.x[i], s.y[i]];
            let Some((p, d)) = scene.grid.nearest_within(q, radius[i] + NEAR) else { continue };
            if d > 0.0 {
                let closing = (d - radius[i]).max(0.0) / scene.dt;
                self.wall_contacts.push((i, [(q[0] - p[0]) / d, (q[1] - p[1]) / d], closing));
            }
        }
        self.is_touched.resize(s.x.len(), false);
        self.heading.resize(s.x.len(), [1.0, 0.0]);
        let limit = if scene.v_max > 0.0 { scene.v_max } else { SAFETY_LIMIT };
        let mut touched = Touched {
            bodies,
            v_max: scene.v_max,
            limit2: limit * limit,
            list: &mut self.touched,
            is: &mut self.is_touched,
            heading: &mut self.heading,
        };
        for c in &self.pair_contacts {
            if c.impulse > 0.0 {
                touched.changed(s, c.a);
                touched.changed(s, c.b);
            }
        }
        for _ in 0..SWEEPS {
            let mut most: f64 = 0.0;
            for c in &mut self.pair_contacts {
                let w = (s.vx[c.b] - s.vx[c.a]) * c.normal[0] + (s.vy[c.b] - s.vy[c.a]) * c.normal[1];
                let impulse = (c.impulse - w - c.closing).max(0.0);
                if impulse != c.impulse {
                    most = most.max(-w - c.closing);
                    c.apply(s, impulse);
                    touched.changed(s, c.a);
                    touched.changed(s, c.b);
                }
            }
            for &(i, nrm, closing) in &self.wall_contacts {
                let into = s.vx[i] * nrm[0] + s.vy[i] * nrm[1] + closing;
                if into < 0.0 {
                    s.vx[i] -= into * nrm[0];
                    s.vy[i] -= into * nrm[1];
                    touched.changed(s, i);
                    most = most.max(-into);
                }
            }
            if most <= STILL {
                break;
            }
        }
        // A differential robot's speed is its velocity along its heading, where it now is.
        for i in self.touched.drain(..) {
            self.is_touched[i] = false;
            if bodies[i].kind == RobotKind::Differential {
                let [cs, sn] = self.heading[i];
                s.speed[i] = s.vx[i] * cs + s.vy[i] * sn;
            }
        }
        self.impulses.clear();
        self.impulses
            .extend(self.pair_contacts.iter().filter(|c| c.impulse > 0.0).map(|c| (pair_key(c.a, c.b), c.impulse)));
        self.impulses.sort_unstable_by_key(|&(k, _)| k);
    }
}

/// The bodies the velocity pass changed, each made admissible again when it changes.
struct Touched<'a> {
    bodies: &'a [Body],
    /// `sim.v_max` (0: none), and the square of the speed [`saturate`] keeps to.
    v_max: f64,
    limit2: f64,
    list: &'a mut Vec<usize>,
    is: &'a mut [bool],
    /// Each differential robot's heading (cos, sin), set when it is first touched.
    heading: &'a mut [[f64; 2]],
}

impl Touched<'_> {
    /// Body i's velocity changed: makes it admissible, and remembers the body.
    #[inline(always)]
    fn changed(&mut self, s: &mut State, i: usize) {
        let body = &self.bodies[i];
        if !self.is[i] {
            self.is[i] = true;
            self.list.push(i);
            if body.kind == RobotKind::Differential {
                let (sn, cs) = s.heading[i].sin_cos();
                self.heading[i] = [cs, sn];
            }
        }
        admit(s, i, body, self.heading[i], self.v_max, self.limit2);
    }
}

/// Makes body i's velocity admissible after a contact changed it: a differential robot's
/// (heading `[cos, sin]`) projected back on its heading (its wheels take the lateral part: it
/// never slides sideways; its turn rate is kept), then any body's scaled back within `v_max`
/// (0: none), when its squared speed is over `limit2`, the square of what [`saturate`] keeps
/// to.
#[inline]
fn admit(s: &mut State, i: usize, body: &Body, [cs, sn]: [f64; 2], v_max: f64, limit2: f64) {
    if body.kind == RobotKind::Differential {
        let v = s.vx[i] * cs + s.vy[i] * sn;
        (s.vx[i], s.vy[i]) = (v * cs, v * sn);
    }
    if s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] > limit2 {
        [s.vx[i], s.vy[i]] = saturate([s.vx[i], s.vy[i]], v_max);
    }
}

/// A pair in contact, for the velocity pass: rows a < b, the unit normal from a to b, each
/// body's share of an impulse (`m_b / (m_a + m_b)`, `m_a / (m_a + m_b)`), the speed at which
/// its gap lets it close (`g/dt`, m/s), and the impulse given so far (m/s of relative normal
/// velocity, ≥ 0).
#[derive(Debug, Clone, Copy)]
struct PairContact {
    a: usize,
    b: usize,
    normal: [f64; 2],
    share: [f64; 2],
    closing: f64,
    impulse: f64,
}

impl PairContact {
    /// Changes the pair's impulse to `impulse`, its bodies' velocities with it.
    #[inline]
    fn apply(&mut self, s: &mut State, impulse: f64) {
        let (dv, n) = (impulse - self.impulse, self.normal);
        let (da, db) = (self.share[0] * dv, self.share[1] * dv);
        s.vx[self.a] -= da * n[0];
        s.vy[self.a] -= da * n[1];
        s.vx[self.b] += db * n[0];
        s.vy[self.b] += db * n[1];
        self.impulse = impulse;
    }
}

/// A pair's key among the last step's impulses, ordered by its rows.
#[inline]
fn pair_key(a: usize, b: usize) -> u64 {
    (a as u64) << 32 | b as u64
}

/// A listed pair of candidates (rows a < b), with what its sweeps read: the distance at
/// which its bodies touch (`r_a + r_b`) and its square, and each body's share of a push or
/// an impulse (`m_b / (m_a + m_b)`, `m_a / (m_a + m_b)`).
#[derive(Debug, Clone, Copy)]
struct Listed {
    a: u32,
    b: u32,
    touch: f64,
    touch2: f64,
    share: [f64; 2],
}

impl Listed {
    fn new(a: usize, b: usize, scene: &Scene<'_>) -> Self {
        let touch = scene.radius[a] + scene.radius[b];
        let (ma, mb) = (scene.bodies[a].inertial_mass(), scene.bodies[b].inertial_mass());
        Listed { a: a as u32, b: b as u32, touch, touch2: touch * touch, share: [mb / (ma + mb), ma / (ma + mb)] }
    }
}

/// The unit normal from body a's centre to body b's, `d` apart; coincident centres use the
/// fixed direction (1, 0), so that they still part.
#[inline]
fn normal(s: &State, a: usize, b: usize, d: f64) -> [f64; 2] {
    if d > 0.0 { [(s.x[b] - s.x[a]) / d, (s.y[b] - s.y[a]) / d] } else { [1.0, 0.0] }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// Test 7a's differential crowd packed tighter than its bodies (d0 below the diameter);
    /// and its robots made holonomic and fast (24 m/s and 400 N: a step's motion, up to 24 cm,
    /// is more than half the least skin), packed tighter still.
    const SLOW: &[(&str, &str)] = &[("links.vehicle.d0", "0.45")];
    const FAST: &[(&str, &str)] = &[
        ("robots.kind", "\"holonomic\""),
        ("sim.v_max", "24.0"),
        ("sim.f_max", "400.0"),
        ("links.vehicle.d0", "0.3"),
        ("robots.radius", "0.3"),
    ];

    /// Test 7a with `set` and contacts resolved, run 300 steps: its final positions,
    /// velocities and headings, and the searches made and steps with candidates.
    fn jammed(set: &[(&str, &str)], every_sweep: bool, fixed_skin: bool) -> (Vec<f64>, [u64; 2]) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test07a.toml");
        let mut over: Vec<(String, String)> = set.iter().map(|&(k, v)| (k.into(), v.into())).collect();
        over.push(("physics.contacts".into(), "\"resolve\"".into()));
        let mut sim = crate::load(&path, &over).expect("test07a loads");
        sim.scratch.contacts.search_every_sweep = every_sweep;
        sim.scratch.contacts.fixed_skin = fixed_skin;
        sim.run(300);
        assert!(sim.metrics().collisions > 0, "the crowd touches");
        let c = &sim.scratch.contacts;
        let state = sim.positions().into_iter().chain(sim.velocities()).flatten().chain(sim.headings()).collect();
        (state, [c.searches, c.steps_with_pairs])
    }

    /// The pair list gives the bits a search every sweep gives, on crowds whose sweeps push
    /// and whose candidates move; and it searches less: fewer times than there are steps with
    /// candidates, as it holds from step to step.
    #[test]
    fn the_pair_list_resolves_as_a_search_every_sweep() {
        for set in [SLOW, FAST] {
            let (state, [searches, steps]) = jammed(set, false, false);
            let (every_sweep, [every, _]) = jammed(set, true, false);
            assert_eq!(state, every_sweep, "{set:?}");
            assert!(searches < steps, "{set:?}: {searches} searches with the list in {steps} steps with candidates");
            assert!(searches < every, "{set:?}: {searches} searches with the list, {every} without");
        }
    }

    /// Two unit-mass bodies (radius 0.25 m, no force on them) drive head-on at ±u and end a
    /// step `g` apart, 0 < g < [`NEAR`]: the velocity pass lets them close the gap in the
    /// next step and no faster, so each leaves at `g/(2 dt)` toward the other (momentum
    /// kept), and the next step they touch exactly and stop (touching: no closing at all).
    #[test]
    fn a_near_pair_closes_its_gap_in_a_step_and_stops() {
        let text = "[world]\nboundary = { center = [0.0, 0.0], radius = 20.0 }\nresolution = 0.1\n\
                    [leader]\nkind = \"virtual\"\n[team]\nleader = [-15.0, 0.0]\nfollowers = [[-1.0, 0.0], [1.0, 0.0]]\n\
                    [robots]\nkind = \"holonomic\"\nradius = 0.25\n\
                    [links.leader]\nxi = 1.0\nd0 = 0.5\nd1 = 1.0\n[links.vehicle]\nxi = 1.0\nd0 = 0.1\nd1 = 0.2\n\
                    [obstacles]\neta = 0.0\nleader_eta = 0.0\n[sonar]\nbearings_deg = []\n\
                    [sim]\ndt = 0.01\nkappa = 0.0\nf_max = 0.0\nv_max = 0.0\n[physics]\ncontacts = \"resolve\"\n";
        let scenario = crate::Scenario::from_toml(text, "near.toml", Path::new("/"), &[]).expect("the scenario loads");
        let mut sim = crate::Simulation::new(&scenario).expect("the simulation builds");
        let (dt, u, g) = (0.01, 2.0, 4e-4);
        // Rows 1 and 2: centres 0.5 + g + 2u·dt apart, closing at 2u.
        let x0 = 0.5 * (0.5 + g) + u * dt;
        let st = &mut sim.run.state;
        (st.x[1], st.x[2], st.y[1], st.y[2]) = (-x0, x0, 0.0, 0.0);
        (st.vx[1], st.vx[2], st.vy[1], st.vy[2]) = (u, -u, 0.0, 0.0);
        sim.step();
        let (p, v) = (sim.positions(), sim.velocities());
        assert!(((p[1][0] - p[0][0]) - (0.5 + g)).abs() < 1e-12, "{p:?}");
        let leave = g / (2.0 * dt);
        assert!((v[0][0] - leave).abs() < 1e-9 && (v[1][0] + leave).abs() < 1e-9, "{v:?}, not ±{leave}");
        sim.step();
        let (p, v) = (sim.positions(), sim.velocities());
        assert!(((p[1][0] - p[0][0]) - 0.5).abs() < 1e-12, "{p:?}");
        assert!(v[0][0].abs() < 1e-9 && v[1][0].abs() < 1e-9, "{v:?}");
    }

    /// In the fast crowd a step moves bodies more than half the least skin, so that a list
    /// of that skin is searched more often than once a step: the skin that grows holds it
    /// through, with the same bits.
    #[test]
    fn the_skin_grows_to_hold_through_a_steps_motion() {
        let (state, [grown, steps]) = jammed(FAST, false, false);
        let (least, [fixed, _]) = jammed(FAST, false, true);
        assert_eq!(state, least);
        assert!(fixed > steps, "the least skin holds: {fixed} searches in {steps} steps with candidates");
        assert!(3 * grown < 2 * fixed, "{grown} searches with the skin that grows, {fixed} with the least");
    }
}
