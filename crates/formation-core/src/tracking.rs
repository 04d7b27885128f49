//! Following the leader's track (thesis 3.3): the track log Q_LOG, the clearance
//! condition (3.5), the current-attraction-point (CAP) searches of Algorithms 1 and 4,
//! and our line-of-sight variant.
//!
//! Positions in the log are addressed by `k`: `k = 0` is the leader's current position
//! (the log's head, `Q_LOG(headPosition)`), `k = 1 … len` the logged samples from the
//! newest to the oldest. A robot's CAP is kept as the absolute id of its sample so that it
//! stays on the same point while newer samples arrive.

use crate::potential::repulsion_magnitude;
use crate::scenario::{TrackingConfig, TrackingFallback, TrackingMode};
use crate::sonar::Repulsion;
use crate::world::distance::DistanceField;
use crate::world::grid::OccupancyGrid;
use crate::world::raycast::traverse;

/// A ring buffer of the last `capacity` leader positions, shared by the team.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackLog {
    buf: Vec<[f64; 2]>,
    capacity: usize,
    /// Samples pushed so far; sample `id` is the `pushed − id`-th newest.
    pushed: u64,
    spacing: f64,
}

impl TrackLog {
    /// A log of `capacity` samples, one each push or one every `spacing` metres.
    pub fn new(capacity: usize, spacing: f64) -> Self {
        Self { buf: Vec::with_capacity(capacity), capacity, pushed: 0, spacing }
    }

    /// Logged samples (not counting the head).
    pub fn len(&self) -> usize {
        self.buf.len()
    }

    /// Whether nothing has been logged yet.
    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    /// Records the leader at `p` (when it has moved `spacing` since the last sample).
    pub fn push(&mut self, p: [f64; 2]) {
        if self.spacing > 0.0 && !self.buf.is_empty() {
            let last = self.sample(1);
            if (p[0] - last[0]).hypot(p[1] - last[1]) < self.spacing {
                return;
            }
        }
        let slot = (self.pushed % self.capacity as u64) as usize;
        if self.buf.len() < self.capacity {
            self.buf.push(p);
        } else {
            self.buf[slot] = p;
        }
        self.pushed += 1;
    }

    /// The `k`-th newest sample, `1 ≤ k ≤ len`.
    #[inline]
    pub fn sample(&self, k: usize) -> [f64; 2] {
        let id = self.pushed - k as u64;
        self.buf[(id % self.capacity as u64) as usize]
    }

    /// The point at position `k` with the leader's current position as `k = 0`.
    #[inline]
    pub fn point(&self, head: [f64; 2], k: usize) -> [f64; 2] {
        if k == 0 { head } else { self.sample(k) }
    }

    /// Position `k` of sample `id`, clamped to the oldest sample kept.
    #[inline]
    pub fn position_of(&self, id: u64) -> usize {
        (self.pushed.saturating_sub(id) as usize).clamp(1, self.buf.len().max(1))
    }

    /// Absolute id of position `k ≥ 1`.
    #[inline]
    pub fn id_of(&self, k: usize) -> u64 {
        self.pushed - k as u64
    }
}

/// The clearance condition (3.5): robot i at `q` with repulsion `f_rep` has clearance to
/// `p` unless `F̂_rep · p̂ ∈ [−1, ξ_max]`, p̂ the unit vector from the robot to p. It holds
/// when the repulsion is zero (docs/ARCHITECTURE.md) or p is at the robot.
#[inline]
pub fn clearance(f_rep: [f64; 2], q: [f64; 2], p: [f64; 2], xi_max: f64) -> bool {
    let fr = f_rep[0].hypot(f_rep[1]);
    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
    let d = dx.hypot(dy);
    if fr == 0.0 || d == 0.0 {
        return true;
    }
    (f_rep[0] * dx + f_rep[1] * dy) / (fr * d) > xi_max
}

/// Line of sight: the segment from `a` to `b` keeps at least `radius` from every obstacle.
///
/// Conservative: every grid cell the segment crosses must have its centre at least
/// `radius + h√2` from the nearest occupied cell centre (the distance field), which
/// bounds the true distance of every point of the cell from below.
pub fn line_of_sight(grid: &OccupancyGrid, field: &DistanceField, a: [f64; 2], b: [f64; 2], radius: f64) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    let need = radius + grid.resolution() * std::f64::consts::SQRT_2;
    let blocked = |cx: i64, cy: i64| field.at(cx, cy) < need;
    if len == 0.0 {
        let (cx, cy) = grid.cell_of(a);
        return !blocked(cx, cy);
    }
    traverse(grid.resolution(), grid.origin(), a, [dx / len, dy / len], len, blocked).is_none()
}

/// What the searches read about one robot.
#[derive(Debug, Clone, Copy)]
pub struct Probe<'a> {
    /// The robot's HP.
    pub q: [f64; 2],
    /// Its repulsion this step.
    pub f_rep: [f64; 2],
    /// Its radius.
    pub radius: f64,
    /// The grid and its distance field, for line of sight.
    pub grid: &'a OccupancyGrid,
    /// The distance field.
    pub field: &'a DistanceField,
}

/// Per-robot tracking state: the CAP's sample id, `None` when following the leader.
pub type Cap = Option<u64>;

/// A follower's attraction for this step (3.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attraction {
    /// The point it is drawn to: the leader's position or a logged one.
    pub point: [f64; 2],
    /// Whether the leader link's parameters are rearranged for tracking (d0 = 0, ξ × gain):
    /// a logged point with clearance, or the oldest one under `TrackingFallback::TrackOldest`.
    pub rearranged: bool,
}

/// Updates robot's `cap` for this step and returns its attraction.
///
/// When no point has clearance, v1 and v2 end their search at the oldest point (Algorithm
/// 1's loop runs to `endOf(Q_LOG)`); `cfg.fallback` says whether that point is tracked with
/// the rearranged parameters. `los` always tracks it.
pub fn attraction_point(
    cfg: &TrackingConfig,
    log: &TrackLog,
    head: [f64; 2],
    probe: &Probe<'_>,
    cap: &mut Cap,
) -> Attraction {
    let n = log.len();
    let clear = |k: usize, xi_max: f64| clearance(probe.f_rep, probe.q, log.point(head, k), xi_max);
    let found = match cfg.mode {
        TrackingMode::Off => Some(0),
        // Algorithm 1: from the leader's current position back, the first point with clearance.
        TrackingMode::V1 => (0..=n).find(|&k| clear(k, cfg.xi_max)),
        // Algorithm 4: from the CAP, roll up toward the leader while clearance holds
        // (ξ_max1), then back down to the first point with clearance (ξ_max2).
        TrackingMode::V2 => {
            let mut k = cap.map_or(0, |id| log.position_of(id));
            while k != 0 && clear(k, cfg.xi_max1) {
                k -= 1;
            }
            (k..=n).find(|&k| clear(k, cfg.xi_max2))
        }
        // Line of sight: the newest point the robot can see, in strides of about one cell
        // so that the search costs O(path length / cell), not O(samples).
        TrackingMode::Los => {
            let visible = |k: usize| line_of_sight(probe.grid, probe.field, probe.q, log.point(head, k), probe.radius);
            if visible(0) {
                Some(0)
            } else {
                let stride = los_stride(log, probe.grid.resolution());
                Some((1..n).step_by(stride).find(|&k| visible(k)).unwrap_or(n))
            }
        }
    };
    let k = found.unwrap_or(n);
    *cap = (k > 0).then(|| log.id_of(k));
    let rearranged = k > 0 && (found.is_some() || cfg.fallback == TrackingFallback::TrackOldest);
    Attraction { point: log.point(head, k), rearranged }
}

/// Samples to skip between line-of-sight tests: about one grid cell of leader travel.
fn los_stride(log: &TrackLog, h: f64) -> usize {
    if log.len() < 2 {
        return 1;
    }
    let (a, b) = (log.sample(1), log.sample(2));
    let step = (a[0] - b[0]).hypot(a[1] - b[1]);
    if step <= 0.0 { 1 } else { ((h / step).floor() as usize).clamp(1, 64) }
}

/// The state of robot i's link to a teammate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkState {
    /// The full interaction force.
    Kept,
    /// No force at all (3.3.2, as the thesis states it: v1 and v2).
    Dropped,
    /// Only the repulsive part, so that robots that lost sight of each other still keep
    /// apart (los).
    RepulsiveOnly,
}

/// Robot i's link to teammate j (3.3.2): dropped while the repulsion and the direction to
/// j fail the clearance condition (v1, v2); reduced to its repulsive part while j is out
/// of sight (los).
#[inline]
pub fn link_state(cfg: &TrackingConfig, probe: &Probe<'_>, j: [f64; 2], j_radius: f64) -> LinkState {
    match cfg.mode {
        TrackingMode::Off => LinkState::Kept,
        TrackingMode::V1 | TrackingMode::V2 if !clearance(probe.f_rep, probe.q, j, cfg.xi_max) => LinkState::Dropped,
        TrackingMode::Los if !line_of_sight(probe.grid, probe.field, probe.q, j, probe.radius.min(j_radius)) => {
            LinkState::RepulsiveOnly
        }
        _ => LinkState::Kept,
    }
}

/// Robot i's repulsion from its teammates' bodies in los mode: the obstacle repulsion of
/// 3.3 as a sonar that sees teammates would give it (`tracking.teammate_repulsion`).
///
/// Every body j from `first` on (the leader robot included, a virtual leader not) whose gap
/// to robot i, `d = |c_i − c_j| − R_i − R_j` between the body centres `(xs, ys)`, is below
/// d_l pushes i away from j with `η (1/d − 1/d_l)/d²` (3.3). The vehicle link (2.20) repels
/// only with `ξ d0³/q` at contact, which the leader link, the walls of a door and a
/// teammate's momentum outweigh; this term grows without bound as the gap closes and is zero
/// beyond d_l, so the formation's equilibrium (gaps of d0 − 2R) is untouched. Coincident
/// bodies separate along `(sign(i − j), 0)` as in the pair pass. Zero in the other modes,
/// which keep the thesis' law.
pub fn teammate_repulsion(
    cfg: &TrackingConfig,
    rep: Repulsion,
    xs: &[f64],
    ys: &[f64],
    radius: &[f64],
    first: usize,
    i: usize,
) -> [f64; 2] {
    let mut f = [0.0, 0.0];
    if cfg.mode != TrackingMode::Los || !cfg.teammate_repulsion {
        return f;
    }
    for j in (first..i).chain(i + 1..xs.len()) {
        let (dx, dy) = (xs[i] - xs[j], ys[i] - ys[j]);
        let reach = radius[i] + radius[j] + rep.dl;
        let r2 = dx * dx + dy * dy;
        if r2 >= reach * reach {
            continue;
        }
        let r = r2.sqrt();
        let m = repulsion_magnitude(rep.eta, rep.dl, r - radius[i] - radius[j]);
        let (ux, uy) = if r > 0.0 { (dx / r, dy / r) } else { (if i > j { 1.0 } else { -1.0 }, 0.0) };
        f[0] += m * ux;
        f[1] += m * uy;
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_buffer_keeps_the_newest() {
        let mut log = TrackLog::new(3, 0.0);
        for i in 0..5 {
            log.push([i as f64, 0.0]);
        }
        assert_eq!(log.len(), 3);
        assert_eq!((log.sample(1), log.sample(2), log.sample(3)), ([4.0, 0.0], [3.0, 0.0], [2.0, 0.0]));
        assert_eq!(log.point([9.0, 9.0], 0), [9.0, 9.0]);
        // Ids stay on their sample as newer ones arrive; fallen-off ones clamp to the oldest.
        let id = log.id_of(1);
        log.push([5.0, 0.0]);
        assert_eq!(log.sample(log.position_of(id)), [4.0, 0.0]);
        assert_eq!(log.position_of(0), 3);
        // Spacing: samples closer than 1 m to the last are skipped.
        let mut log = TrackLog::new(10, 1.0);
        for x in [0.0, 0.3, 0.9, 1.0, 1.5, 2.2] {
            log.push([x, 0.0]);
        }
        assert_eq!(log.len(), 3);
        assert_eq!(log.sample(1), [2.2, 0.0]);
    }

    #[test]
    fn clearance_condition_on_hand_built_geometry() {
        let q = [0.0, 0.0];
        // An obstacle to the east pushes west: a point to the east is behind it.
        let f = [-3.0, 0.0];
        assert!(!clearance(f, q, [5.0, 0.0], -0.8));
        assert!(!clearance(f, q, [5.0, 1.0], -0.8)); // cos = −0.98: inside the cone
        assert!(clearance(f, q, [5.0, 5.0], -0.8)); // cos = −0.71: outside
        assert!(clearance(f, q, [-5.0, 0.0], -0.8));
        assert!(clearance([0.0, 0.0], q, [5.0, 0.0], -0.8)); // no repulsion: clearance
    }

    #[test]
    fn teammate_repulsion_is_the_obstacle_law_on_body_gaps() {
        let rep = Repulsion { eta: 10.0, dl: 1.2 };
        let los = TrackingConfig { mode: TrackingMode::Los, ..TrackingConfig::default() };
        // Body 0 a leader robot, 1 and 2 followers; 1 and 2 are 0.8 m apart (gap 0.3 m).
        let (xs, ys, radius) = ([0.0, 5.0, 5.8], [0.0, 0.0, 0.0], [0.25; 3]);
        let f = teammate_repulsion(&los, rep, &xs, &ys, &radius, 0, 1);
        let want = repulsion_magnitude(10.0, 1.2, 0.3);
        assert!((f[0] + want).abs() < 1e-12 && f[1] == 0.0, "pushed west by 2: {f:?}");
        // The leader, 5 m away (gap 4.5 m > d_l), adds nothing; a virtual one is skipped.
        assert_eq!(teammate_repulsion(&los, rep, &xs, &ys, &radius, 1, 1), f);
        // The formation's spacing (gap 2.5 m) feels nothing; coincident bodies separate.
        assert_eq!(teammate_repulsion(&los, rep, &[0.0, 0.0, 3.0], &ys, &radius, 1, 2), [0.0, 0.0]);
        let (a, b) = (
            teammate_repulsion(&los, rep, &[0.0, 1.0, 1.0], &ys, &radius, 1, 1),
            teammate_repulsion(&los, rep, &[0.0, 1.0, 1.0], &ys, &radius, 1, 2),
        );
        assert!(a[0] < 0.0 && b[0] > 0.0 && a[0] == -b[0], "{a:?} {b:?}");
        // Off in v1, v2 and when switched off.
        for cfg in [
            TrackingConfig { mode: TrackingMode::V2, ..los },
            TrackingConfig { mode: TrackingMode::V1, ..los },
            TrackingConfig { teammate_repulsion: false, ..los },
        ] {
            assert_eq!(teammate_repulsion(&cfg, rep, &xs, &ys, &radius, 0, 1), [0.0, 0.0]);
        }
    }

    #[test]
    fn line_of_sight_on_the_grid() {
        // 10 m x 10 m, a wall at x in [5, 5.5] from y = 0 to 8.
        let mut g = OccupancyGrid::empty(100, 100, 0.1, [0.0, 0.0]);
        for cx in 50..55 {
            for cy in 0..80 {
                g.set_occupied(cx, cy, true);
            }
        }
        let f = DistanceField::new(&g);
        assert!(!line_of_sight(&g, &f, [2.0, 4.0], [8.0, 4.0], 0.25)); // through the wall
        assert!(line_of_sight(&g, &f, [2.0, 9.0], [8.0, 9.0], 0.25)); // above its end
        assert!(!line_of_sight(&g, &f, [2.0, 8.15], [8.0, 8.15], 0.25)); // grazes it: 0.15 m < radius
        assert!(line_of_sight(&g, &f, [2.0, 8.45], [8.0, 8.45], 0.25)); // 0.45 m clear
        assert!(line_of_sight(&g, &f, [2.0, 4.0], [2.0, 6.0], 0.25));
    }
}

#[cfg(test)]
mod thesis_failures {
    //! The failures the thesis documents, reproduced on hand-built geometry.
    use super::*;

    /// A wall at x ∈ [3, 3.5] from y = −5 to y = 8, in a 30 m × 30 m grid from (−10, −10).
    fn walled() -> (OccupancyGrid, DistanceField) {
        let mut g = OccupancyGrid::empty(300, 300, 0.1, [-10.0, -10.0]);
        for cx in 130..135 {
            for cy in 50..180 {
                g.set_occupied(cx, cy, true);
            }
        }
        let f = DistanceField::new(&g);
        (g, f)
    }

    /// The leader came over the top of the wall and is now moving sideways on its far side.
    fn log() -> TrackLog {
        let mut log = TrackLog::new(100, 0.0);
        for p in [[0.0, 10.0], [2.0, 10.0], [6.0, 10.0], [10.0, 10.0]] {
            log.push(p);
        }
        log
    }

    fn cfg(mode: TrackingMode) -> TrackingConfig {
        TrackingConfig { mode, ..TrackingConfig::default() }
    }

    /// Figure 5.17: the robot behind the wall is pushed west (F_rep = (−3, 0)); the leader,
    /// at (10, 10) beyond the wall, is 45° off the repulsion's axis, outside the cone of
    /// ξ_max = −0.8, so v1 sees a false clearance and pulls the robot into the wall. Line of
    /// sight sees the wall and picks the newest visible logged point, (2, 10).
    #[test]
    fn sideways_leader_fools_v1_not_los() {
        let (grid, field) = walled();
        let log = log();
        let head = [10.0, 10.0];
        let probe = Probe { q: [0.0, 0.0], f_rep: [-3.0, 0.0], radius: 0.25, grid: &grid, field: &field };
        let mut cap = None;
        let a = attraction_point(&cfg(TrackingMode::V1), &log, head, &probe, &mut cap);
        assert_eq!((a.point, a.rearranged), (head, false), "v1 should be fooled into following the leader");
        assert!(!line_of_sight(&grid, &field, probe.q, head, 0.25), "the wall does block the leader");
        let a = attraction_point(&cfg(TrackingMode::Los), &log, head, &probe, &mut cap);
        assert_eq!((a.point, a.rearranged), ([2.0, 10.0], true));
    }

    /// Section 5.2.2, step 4–6: once the CAP has pulled the robot off the wall the repulsion
    /// vanishes, the clearance condition holds everywhere, and v2 rolls its CAP all the way
    /// up to the leader — back into the trap. Line of sight keeps the robot on the log.
    #[test]
    fn vanished_repulsion_sends_v2_back_not_los() {
        let (grid, field) = walled();
        let log = log();
        let head = [10.0, 14.0];
        // The robot is tracking sample (2, 10) and has moved off the wall: no repulsion.
        let probe = Probe { q: [0.5, 2.0], f_rep: [0.0, 0.0], radius: 0.25, grid: &grid, field: &field };
        let mut cap = Some(log.id_of(3));
        let a = attraction_point(&cfg(TrackingMode::V2), &log, head, &probe, &mut cap);
        assert_eq!((a.point, a.rearranged, cap), (head, false, None), "v2 should give up the log");
        let mut cap = Some(log.id_of(3));
        let a = attraction_point(&cfg(TrackingMode::Los), &log, head, &probe, &mut cap);
        assert!(a.rearranged && a.point[0] <= 2.0, "los should stay on a visible logged point, got {a:?}");
    }

    /// Algorithm 4 rolls up toward the leader while clearance holds (ξ_max1) and stops at
    /// the first point that fails, then rolls back down to the first with ξ_max2.
    #[test]
    fn v2_rolls_up_then_down() {
        let (grid, field) = walled();
        let log = log();
        let head = [10.0, 10.0];
        // Pushed west by the wall: points east are behind it.
        let probe = Probe { q: [0.0, 4.0], f_rep: [-3.0, 0.0], radius: 0.25, grid: &grid, field: &field };
        let mut cap = Some(log.id_of(4)); // (0, 10), straight up: clear
        let a = attraction_point(&cfg(TrackingMode::V2), &log, head, &probe, &mut cap);
        // (2, 10): cos = −0.32 > −0.4 passes ξ_max2; (6, 10): cos = −0.71 fails it.
        assert_eq!((a.point, a.rearranged), ([2.0, 10.0], true));
    }

    /// Algorithm 1 with no point in clearance: every logged point lies behind the wall from
    /// a robot pushed straight west, so the loop runs to the oldest point and, as written,
    /// never calls `modifySimulationParameters`; `TrackOldest` tracks that point instead.
    #[test]
    fn no_clearance_anywhere_falls_back_to_the_oldest_point() {
        let mut log = TrackLog::new(100, 0.0);
        for p in [[6.0, 0.0], [8.0, 1.0], [10.0, 2.0]] {
            log.push(p);
        }
        let (grid, field) = walled();
        let probe = Probe { q: [0.0, 0.0], f_rep: [-3.0, 0.0], radius: 0.25, grid: &grid, field: &field };
        for mode in [TrackingMode::V1, TrackingMode::V2] {
            let (mut cap, oldest) = (None, [6.0, 0.0]);
            let a = attraction_point(&cfg(mode), &log, [12.0, 2.0], &probe, &mut cap);
            assert_eq!((a.point, a.rearranged, cap), (oldest, false, Some(log.id_of(3))), "{mode:?}");
            let track = TrackingConfig { fallback: TrackingFallback::TrackOldest, ..cfg(mode) };
            let a = attraction_point(&track, &log, [12.0, 2.0], &probe, &mut None);
            assert_eq!((a.point, a.rearranged), (oldest, true), "{mode:?}");
        }
    }
}
