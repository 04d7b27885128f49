//! The interaction pass (thesis 2.2, eq. 2.13): for each follower the sum of the central
//! forces from its teammates and from its leader, over the links of the team's topology
//! (hierarchies 2.5, explicit link graphs 6.1).
//!
//! Two entry points with the same result up to rounding:
//!
//! * [`interaction_force`], scalar, with a per-link closure (link breaking while tracking,
//!   thesis 3.3.2).
//! * [`interaction_force_fast`], the common case where no link is broken: one `match` on the
//!   potential kind and the bump per robot, then a branch-free SIMD loop over the candidates
//!   (robot i itself and its leader discarded by a select) on the machine's vectors
//!   ([`super::simd`]: 4 lanes with one sqrt and one division a pair, or 8 lanes with
//!   neither); the lanes are summed in a fixed order at the end.
//!
//! The candidates are every follower, or with a [`NeighbourGrid`] the followers in the 3 × 3
//! cells around robot i. A flat team with no link to break takes its vehicle sums from a
//! [`MutualPass`] instead, which evaluates each of the same pairs once (Newton's third law)
//! with the same kernel. Either way each robot's sum is computed whole by one task in an
//! order that depends only on the state, so results are bit-identical on any number of
//! threads.

use super::kernel::{FLOOR, ForProfile, Kernel, Lanes, Profile, SquaredBounds, with_profile};
use super::mutual::MutualPass;
use super::neighbours::NeighbourGrid;
use super::simd::{ForVector, Vector, with_vector};
use crate::potential::LinkParams;
use crate::scenario::{PairKernel, Unlinked};
use crate::topology::{LANE_CLASS, LANE_GROUP, Topology};
pub(crate) use crate::tracking::LinkState;

/// What the pass reads: positions at time t and the team's links.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairInputs<'a> {
    /// x of every body, leader at index 0.
    pub xs: &'a [f64],
    /// y of every body.
    pub ys: &'a [f64],
    /// Who is linked to whom, and with which parameters.
    pub topology: &'a Topology,
    /// Whether the leader has a body (counts for the nearest distance).
    pub leader_is_body: bool,
    /// The neighbour grid over `xs`, `ys`, when the pass uses one.
    pub grid: Option<&'a NeighbourGrid>,
    /// The flat team's vehicle sums, already taken pair by pair ([`MutualPass`]), when the
    /// pass uses them.
    pub mutual: Option<&'a MutualPass>,
    /// The vectors the SIMD kernel runs on.
    pub kernel: PairKernel,
    /// Level 1's vehicle link as bounds on r², the only link the SIMD rows take.
    pub bounds: SquaredBounds,
}

/// The pass's result for one follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PairSum {
    /// The interaction force (N).
    pub force: [f64; 2],
    /// Distance to the nearest other body seen (m).
    pub nearest: f64,
    /// Distance to the nearest body of another group seen (m).
    pub nearest_other_group: f64,
    /// Links dropped by link breaking (3.3.2).
    pub dropped: u32,
}

impl PairSum {
    const EMPTY: Self =
        Self { force: [0.0; 2], nearest: f64::INFINITY, nearest_other_group: f64::INFINITY, dropped: 0 };
}

/// Force on robot i from robot j at offset `(dx, dy) = q_j − q_i`: `F_i = −f(r) q̂_ij`;
/// returns the force, r and the magnitude f (negative repels).
///
/// Coincident robots use the fixed direction `q̂_ij = (sign(i − j), 0)`, which is
/// antisymmetric, so they separate and Newton's third law still holds.
#[inline(always)]
fn central(link: &LinkParams, dx: f64, dy: f64, i: usize, j: usize) -> (f64, f64, f64, f64) {
    let r2 = dx * dx + dy * dy;
    let r = r2.sqrt();
    let f = link.magnitude(r);
    if r > 0.0 {
        (f * dx / r, f * dy / r, r, f)
    } else {
        let s = if i > j { -1.0 } else { 1.0 };
        (f * s, 0.0, 0.0, f)
    }
}

/// What an unlinked pair (section 6.1), or a link kept repulsive-only (3.3.2), feels of a
/// pair force of magnitude `f`: all of it while it repels, nothing while it attracts.
#[inline(always)]
fn repulsive_part(f: f64) -> bool {
    f < 0.0
}

/// The vehicle-link term of robot j on robot i, linked or not, with the tracking closure's
/// say over a linked pair; adds to `s`.
#[inline(always)]
fn vehicle_term(p: &PairInputs<'_>, i: usize, j: usize, link: &LinkParams, state: LinkState, s: &mut PairSum) {
    let t = p.topology;
    let (dx, dy) = (p.xs[j] - p.xs[i], p.ys[j] - p.ys[i]);
    let (gx, gy, r, f) = central(link, dx, dy, i, j);
    s.nearest = s.nearest.min(r);
    if t.group[j] != t.group[i] {
        s.nearest_other_group = s.nearest_other_group.min(r);
    }
    let keep = match state {
        LinkState::Kept => true,
        LinkState::Dropped => false,
        LinkState::RepulsiveOnly => repulsive_part(f),
    };
    if keep {
        s.force[0] += gx;
        s.force[1] += gy;
    }
}

/// How an unlinked pair is treated, as a link state.
#[inline(always)]
fn unlinked_state(unlinked: Unlinked) -> LinkState {
    match unlinked {
        Unlinked::Repulsive => LinkState::RepulsiveOnly,
        Unlinked::None => LinkState::Dropped,
    }
}

/// The interaction force on follower `i` (≥ 1): its vehicle links (`broken(j)` may drop the
/// link to a linked teammate j, thesis 3.3.2), the repulsive part from unlinked robots, and
/// its leader link `leader` toward `target` (its formation's leader, or the CAP while
/// tracking).
#[inline]
pub(crate) fn interaction_force(
    p: &PairInputs<'_>,
    i: usize,
    target: [f64; 2],
    leader: &LinkParams,
    mut broken: impl FnMut(usize) -> LinkState,
) -> PairSum {
    let t = p.topology;
    let (vehicle, base) = (t.links_of(i).vehicle, t.levels[0].vehicle);
    let parent = t.parent[i];
    let mut s = PairSum::EMPTY;
    let mut visit = |j: usize, s: &mut PairSum| {
        if t.linked(i, j) {
            let state = broken(j);
            s.dropped += u32::from(state != LinkState::Kept);
            vehicle_term(p, i, j, &vehicle, state, s);
        } else {
            vehicle_term(p, i, j, &base, unlinked_state(t.unlinked), s);
        }
    };
    match p.grid {
        Some(g) => {
            // The cells hold every robot within level 1's reach; links that reach farther
            // are visited from the linked set, and skipped in the cells.
            let far = t.links_reach_far(i);
            for k in g.runs(i).into_iter().flatten() {
                let j = g.order[k] as usize;
                if j != i && j != parent && !(far && t.linked(i, j)) {
                    visit(j, &mut s);
                }
            }
            if far {
                for &j in t.linked_set(i) {
                    if j != i && j != parent && j != 0 {
                        visit(j, &mut s);
                    }
                }
            }
        }
        None => {
            for j in (1..p.xs.len()).filter(|&j| j != i && j != parent) {
                visit(j, &mut s);
            }
        }
    }
    if parent != 0 && p.leader_is_body {
        visit(0, &mut s);
    }
    leader_term(p, i, target, leader, s)
}

/// Adds robot i's leader link toward `target`, and its leader's distance to the nearest
/// ones. Under `links.pairs` an unlisted leader is an unlinked robot.
#[inline(always)]
fn leader_term(p: &PairInputs<'_>, i: usize, target: [f64; 2], leader: &LinkParams, mut s: PairSum) -> PairSum {
    let t = p.topology;
    let parent = t.parent[i];
    let (xi, yi) = (p.xs[i], p.ys[i]);
    if parent != 0 || p.leader_is_body {
        let (dx, dy) = (p.xs[parent] - xi, p.ys[parent] - yi);
        let r = (dx * dx + dy * dy).sqrt();
        s.nearest = s.nearest.min(r);
        if t.group[parent] != t.group[i] {
            s.nearest_other_group = s.nearest_other_group.min(r);
        }
    }
    let (gx, gy) = if !t.has_pairs() || t.linked(i, parent) {
        let (gx, gy, _, _) = central(leader, target[0] - xi, target[1] - yi, i, 0);
        (gx, gy)
    } else if parent == 0 && !p.leader_is_body {
        (0.0, 0.0)
    } else {
        let (dx, dy) = (p.xs[parent] - xi, p.ys[parent] - yi);
        let (gx, gy, _, f) = central(&t.levels[0].vehicle, dx, dy, i, parent);
        if t.unlinked == Unlinked::Repulsive && repulsive_part(f) { (gx, gy) } else { (0.0, 0.0) }
    };
    s.force[0] += gx;
    s.force[1] += gy;
    s
}

/// Robot i's SIMD sums over its candidates: (fx, fy, nearest, nearest of another group);
/// `None` when some candidate is closer than 1e-9 m, for the caller to redo with the scalar
/// path (coincident robots take its antisymmetric rule, and the cubic-log floor applies).
/// The lanes are summed in a fixed order ([`Vector::sum`]).
#[inline(always)]
fn simd_row<V: Vector, P: Profile, const BUMP: bool, const GROUPS: bool>(
    p: &PairInputs<'_>,
    i: usize,
    profile: P,
    link: &LinkParams,
) -> Option<(f64, f64, f64, f64)> {
    let t = p.topology;
    let k = Kernel::<P, V>::new(profile, link, &p.bounds, p.xs[i], p.ys[i]).in_topology(
        t.class[i],
        t.group[i],
        t.unlinked == Unlinked::Repulsive,
    );
    let mut acc = Lanes::empty();
    let parent = t.parent[i];
    match p.grid {
        None => {
            let skips = [i - 1, if parent == 0 { usize::MAX } else { parent - 1 }];
            k.run::<BUMP, GROUPS>(&mut acc, &p.xs[1..], &p.ys[1..], t.lanes().map(|v| &v[1..]), skips);
        }
        Some(g) => {
            let (own, lead) = (g.slot[i] as usize, if parent == 0 { usize::MAX } else { g.slot[parent] as usize });
            for run in g.runs(i) {
                let at = |s: usize| if run.contains(&s) { s - run.start } else { usize::MAX };
                let r = run.clone();
                let lanes = [&g.cols[LANE_CLASS], &g.cols[LANE_GROUP]].map(|v| &v[r.clone()]);
                k.run::<BUMP, GROUPS>(&mut acc, &g.xs[r.clone()], &g.ys[r], lanes, [at(own), at(lead)]);
            }
        }
    }
    let nearest = acc.near2.least().sqrt();
    if nearest < FLOOR {
        return None;
    }
    Some((acc.fx.sum(), acc.fy.sum(), nearest, acc.other2.least().sqrt()))
}

/// Robot i's row, as a [`ForProfile`].
#[derive(Clone, Copy)]
struct Row<'a, 'p> {
    p: &'a PairInputs<'p>,
    i: usize,
    link: &'a LinkParams,
}

impl ForProfile for Row<'_, '_> {
    type Output = Option<(f64, f64, f64, f64)>;
    #[inline(always)]
    fn run<P: Profile, const BUMP: bool>(self, profile: P) -> Self::Output {
        with_vector(self.p.kernel, ProfiledRow::<P, BUMP> { row: self, profile })
    }
}

/// Robot i's row with its profile, as a [`ForVector`]: [`simd_row`] on the machine's
/// vectors, with the topology's lanes read only when the team is not flat.
struct ProfiledRow<'a, 'p, P, const BUMP: bool> {
    row: Row<'a, 'p>,
    profile: P,
}

impl<P: Profile, const BUMP: bool> ForVector for ProfiledRow<'_, '_, P, BUMP> {
    type Output = Option<(f64, f64, f64, f64)>;
    #[inline(always)]
    fn run<V: Vector>(self) -> Self::Output {
        let Row { p, i, link } = self.row;
        if p.topology.is_flat() {
            simd_row::<V, P, BUMP, false>(p, i, self.profile, link)
        } else {
            simd_row::<V, P, BUMP, true>(p, i, self.profile, link)
        }
    }
}

/// [`interaction_force`] with no link broken (`|_| LinkState::Kept`, tracking off), by the SIMD
/// kernel: the same force up to rounding (~1e-15 relative to the sum of the terms'
/// magnitudes), the same nearest distances exactly, no link dropped.
///
/// Explicit pairs (`links.pairs`) run the kernel with every pair unlinked and add the
/// listed links back one by one. Robots above level 1 take the scalar path. A robot with a neighbour closer than 1e-9 m (coincident
/// robots, r = 0: rare, the start can have them and the dynamics separate them) takes the
/// scalar path whole, so the antisymmetric rule `q̂_ij = (sign(i − j), 0)` and the cubic-log
/// floor apply exactly as there.
#[inline]
pub(crate) fn interaction_force_fast(p: &PairInputs<'_>, i: usize, target: [f64; 2], leader: &LinkParams) -> PairSum {
    let t = p.topology;
    // Leaders of lower formations (a few robots) link with their level's vehicle link but
    // feel unlinked robots with level 1's: the scalar path, which takes both.
    if t.level[i] != 0 {
        return interaction_force(p, i, target, leader, |_| LinkState::Kept);
    }
    let v = t.links_of(i).vehicle;
    let sums = match p.mutual {
        Some(m) => m.row(i, p.grid),
        None => with_profile(&v, &p.bounds, Row { p, i, link: &v }).flatten(),
    };
    // A neighbour closer than 1e-9 m (or no fast path): the scalar path, whole.
    let Some((fx, fy, nearest, other)) = sums else {
        return interaction_force(p, i, target, leader, |_| LinkState::Kept);
    };
    let mut s = PairSum { force: [fx, fy], nearest, nearest_other_group: other, dropped: 0 };
    let parent = t.parent[i];
    // The listed links, which the kernel took for unlinked: add what it left out.
    for &j in t.listed(i).iter().filter(|&&j| j != 0 && j != parent) {
        let (gx, gy, _, f) = central(&v, p.xs[j] - p.xs[i], p.ys[j] - p.ys[i], i, j);
        // The kernel kept the repulsive part of every unlinked robot.
        if !(t.unlinked == Unlinked::Repulsive && repulsive_part(f)) {
            s.force[0] += gx;
            s.force[1] += gy;
        }
    }
    if parent != 0 && p.leader_is_body {
        let state = if t.linked(i, 0) { LinkState::Kept } else { unlinked_state(t.unlinked) };
        vehicle_term(p, i, 0, &v, state, &mut s);
    }
    leader_term(p, i, target, leader, s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::potential::{Bump, PotentialKind};
    use crate::scenario::Scenario;
    use rand::{RngExt, SeedableRng};

    /// Every kernel this CPU can run (the ones it lacks are reported by
    /// `simd::tests::vector_operations_match_scalar_arithmetic`).
    fn kernels() -> Vec<PairKernel> {
        PairKernel::available()
    }

    /// The pass over every pair of `xs`, `ys` linked by `t`, on `kernel`'s vectors.
    fn all_pairs<'a>(
        xs: &'a [f64],
        ys: &'a [f64],
        t: &'a Topology,
        leader_is_body: bool,
        kernel: PairKernel,
    ) -> PairInputs<'a> {
        let bounds = SquaredBounds::new(&t.levels[0].vehicle);
        PairInputs { xs, ys, topology: t, leader_is_body, grid: None, mutual: None, kernel, bounds }
    }

    fn flat(n: usize, link: LinkParams) -> Topology {
        Topology::flat(n, link, link)
    }

    /// A random hierarchy (four colour groups and greens) or a random link graph on `n` robots.
    fn topology(rng: &mut rand_pcg::Pcg64, n: usize, link: LinkParams, pairs: bool, unlinked: &str) -> Topology {
        let colours: Vec<Option<u8>> = (0..n)
            .map(|i| if i == 0 { None } else { [None, Some(0), Some(1), Some(2)][rng.random_range(0..4)] })
            .collect();
        let list: Vec<[usize; 2]> = if pairs {
            (0..2 * n).map(|_| [rng.random_range(0..n), rng.random_range(0..n)]).filter(|[a, b]| a != b).collect()
        } else {
            Vec::new()
        };
        with_colours(&colours, link, &list, unlinked)
    }

    /// The topology of robots with map colours `colours` and links `pairs`.
    fn with_colours(colours: &[Option<u8>], link: LinkParams, pairs: &[[usize; 2]], unlinked: &str) -> Topology {
        let potential = match link.kind {
            PotentialKind::Quadratic => "quadratic",
            PotentialKind::Conic => "conic",
            _ => "cubic-log",
        };
        let bump = link.bump.map_or(String::new(), |b| format!(", bump = {{ a = {}, b = {} }}", b.a, b.b));
        let l =
            format!("{{ potential = \"{potential}\", xi = {}, d0 = {}, d1 = {}{bump} }}", link.xi, link.d0, link.d1);
        let l2 = format!("{{ potential = \"{potential}\", xi = 0.3, d0 = 5.0, d1 = {}{bump} }}", link.d1);
        let list: Vec<String> = pairs.iter().map(|[a, b]| format!("[{a}, {b}]")).collect();
        let text = format!(
            "[world]\nmap = \"m.png\"\n[links]\nunlinked = \"{unlinked}\"\npairs = [{}]\nleader = {l}\nvehicle = {l}\n[[links.levels]]\nleader = {l2}\nvehicle = {l2}\n",
            list.join(", ")
        );
        let scenario = Scenario::from_toml(&text, "t.toml", std::path::Path::new("/"), &[]).expect("valid");
        Topology::new(&scenario, colours, 1.0).expect("valid topology")
    }

    #[test]
    fn internal_forces_sum_to_zero() {
        // Without leader link, damping and obstacles the pair forces cancel (Newton III), for
        // a team linked all-to-all and for a symmetric link graph with repulsive unlinked pairs.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        for kind in [PotentialKind::Quadratic, PotentialKind::Conic, PotentialKind::CubicLog] {
            for pairs in [false, true] {
                let n = 40;
                let mut xs: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
                let mut ys: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
                (xs[7], ys[7]) = (xs[3], ys[3]); // two coincident robots
                let link = LinkParams { kind, xi: 0.8, d0: 3.0, d1: 12.0, bump: Some(Bump { a: 9.0, b: 12.0 }) };
                let zero = LinkParams { xi: 0.0, ..link };
                let t = if pairs {
                    let mut t = topology(&mut rng, n, link, true, "repulsive");
                    t.parent.fill(0);
                    t.level.fill(0);
                    t
                } else {
                    flat(n, link)
                };
                let fast = kernels().into_iter().map(|k| (true, k));
                for (fast, kernel) in std::iter::once((false, PairKernel::Portable)).chain(fast) {
                    let p = all_pairs(&xs, &ys, &t, false, kernel);
                    let (mut sx, mut sy, mut scale) = (0.0, 0.0, 0.0);
                    for i in 1..n {
                        let s = if fast {
                            interaction_force_fast(&p, i, [xs[0], ys[0]], &zero)
                        } else {
                            interaction_force(&p, i, [xs[0], ys[0]], &zero, |_| LinkState::Kept)
                        };
                        let [fx, fy] = s.force;
                        assert!(fx.is_finite() && fy.is_finite());
                        sx += fx;
                        sy += fy;
                        scale += fx.abs() + fy.abs();
                    }
                    assert!(scale > 1.0, "{kind:?}: forces vanished");
                    assert!(
                        sx.abs() <= 1e-12 * scale && sy.abs() <= 1e-12 * scale,
                        "{kind:?} pairs={pairs} fast={fast} {kernel:?}: net ({sx}, {sy}) of {scale}"
                    );
                }
            }
        }
    }

    /// A random team for the agreement tests: spread over ±spread so that many pairs are
    /// beyond a 12 m cutoff, with coincident pairs (one of them with the leader), a pair
    /// closer than the cubic-log floor (1e-9 m), one just beyond it, and one inside the
    /// bump's band.
    fn random_team(rng: &mut rand_pcg::Pcg64, n: usize, spread: f64) -> (Vec<f64>, Vec<f64>) {
        let mut xs: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
        let mut ys: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
        if n > 8 {
            (xs[7], ys[7]) = (xs[3], ys[3]);
            (xs[8], ys[8]) = (xs[3], ys[3]);
            (xs[5], ys[5]) = (xs[0], ys[0]);
            (xs[6], ys[6]) = (xs[2] + 3e-12, ys[2] - 4e-12);
            (xs[4], ys[4]) = (xs[1] + 10.5, ys[1]);
        }
        if n > 10 {
            (xs[10], ys[10]) = (xs[9] - 1.2e-9, ys[9] + 1.6e-9);
        }
        (xs, ys)
    }

    /// The sum of the magnitudes of the terms robot i's force adds up (the tolerance's scale).
    fn scale(xs: &[f64], ys: &[f64], i: usize, t: &Topology, target: [f64; 2], leader: &LinkParams) -> f64 {
        let r = |x: f64, y: f64| (x - xs[i]).hypot(y - ys[i]);
        let v = t.links_of(i).vehicle;
        (0..xs.len()).filter(|&j| j != i).map(|j| v.magnitude(r(xs[j], ys[j])).abs()).sum::<f64>()
            + leader.magnitude(r(target[0], target[1])).abs()
    }

    #[test]
    fn simd_kernel_and_neighbour_grid_agree_with_the_scalar_all_pairs_pass() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut rows = [0usize; 2]; // [SIMD, scalar fallback]
        let mut grid = NeighbourGrid::default();
        for kind in [PotentialKind::Quadratic, PotentialKind::Conic, PotentialKind::CubicLog] {
            for bump in [None, Some(Bump { a: 9.0, b: 12.0 })] {
                let sizes = [2, 3, 4, 5, 6, 9, 10, 11, 12, 13, 17, 40, 67, 150];
                for (n, kernel) in sizes.into_iter().flat_map(|n| kernels().into_iter().map(move |k| (n, k))) {
                    for (shape, leader_is_body) in [(0, false), (0, true), (1, true), (2, false), (3, true)] {
                        let (xs, ys) = random_team(&mut rng, n, if n > 100 { 60.0 } else { 15.0 });
                        let link = LinkParams { kind, xi: 0.8, d0: 3.0, d1: 12.0, bump };
                        let t = match shape {
                            0 => flat(n, link),
                            1 => topology(&mut rng, n, link, false, "repulsive"),
                            2 => topology(&mut rng, n, link, false, "none"),
                            _ => topology(&mut rng, n, link, true, "repulsive"),
                        };
                        let all = all_pairs(&xs, &ys, &t, leader_is_body, kernel);
                        assert!(grid.rebuild(&xs, &ys, &t.lanes(), t.vehicle_reach()) || n < 2);
                        let gridded = PairInputs { grid: (n >= 2).then_some(&grid), ..all };
                        for i in 1..n {
                            let leader = LinkParams { d0: 5.0, d1: 20.0, ..t.links_of(i).leader };
                            let target = [xs[t.parent[i]] + 0.5, ys[t.parent[i]] - 0.25];
                            let scalar = interaction_force(&all, i, target, &leader, |_| LinkState::Kept);
                            let r = |x: f64, y: f64| (x - xs[i]).hypot(y - ys[i]);
                            // Coincident robots, or closer than the cubic-log floor (the
                            // leader, which the SIMD loop leaves out, aside).
                            let close = (1..n).any(|j| j != i && j != t.parent[i] && r(xs[j], ys[j]) < 1e-9);
                            rows[usize::from(close)] += 1;
                            let tol = 1e-12 * scale(&xs, &ys, i, &t, target, &leader);
                            let what = format!("{kind:?} {bump:?} {kernel:?} n={n} shape={shape} i={i}");
                            for (name, inputs) in [("all pairs", &all), ("grid", &gridded)] {
                                let fast = interaction_force_fast(inputs, i, target, &leader);
                                let slow = interaction_force(inputs, i, target, &leader, |_| LinkState::Kept);
                                for (path, s) in [("SIMD", fast), ("scalar", slow)] {
                                    let err =
                                        (s.force[0] - scalar.force[0]).abs().max((s.force[1] - scalar.force[1]).abs());
                                    assert!(
                                        err <= tol,
                                        "{what} {name} {path}: {:?} vs {:?} (tol {tol})",
                                        s.force,
                                        scalar.force
                                    );
                                    assert_eq!(s.dropped, 0);
                                    // Distances within the grid's cells are seen exactly.
                                    if name == "all pairs" || scalar.nearest <= t.vehicle_reach() {
                                        assert_eq!(s.nearest, scalar.nearest, "{what} {name} {path}: nearest");
                                    }
                                    if t.is_grouped()
                                        && (name == "all pairs" || scalar.nearest_other_group <= t.vehicle_reach())
                                    {
                                        assert_eq!(
                                            s.nearest_other_group, scalar.nearest_other_group,
                                            "{what} {name} {path}"
                                        );
                                    }
                                }
                                if close && name == "all pairs" {
                                    assert_eq!(fast, scalar, "{what}: the fallback is the scalar path");
                                }
                            }
                        }
                    }
                }
            }
        }
        assert!(rows[0] > 1000 && rows[1] > 50, "both paths exercised: {rows:?}");
    }

    #[test]
    fn unlinked_robots_only_repel() {
        // Two robots of different groups at 1 m with d0 = 3: repelled; at 6 m: nothing.
        let link = LinkParams { kind: PotentialKind::CubicLog, xi: 0.8, d0: 3.0, d1: 100.0, bump: None };
        let zero = LinkParams { xi: 0.0, ..link };
        for (gap, repels) in [(1.0, true), (6.0, false)] {
            let (xs, ys) = (vec![-50.0, 0.0, gap], vec![0.0; 3]);
            for (unlinked, kernel) in [Unlinked::Repulsive, Unlinked::None]
                .into_iter()
                .flat_map(|u| kernels().into_iter().map(move |k| (u, k)))
            {
                // Robot 1 a green, robot 2 a blue group's leader: different formations.
                let name = if unlinked == Unlinked::Repulsive { "repulsive" } else { "none" };
                let t = with_colours(&[None, None, Some(0)], link, &[], name);
                assert!(!t.linked(1, 2));
                let p = all_pairs(&xs, &ys, &t, false, kernel);
                let f = interaction_force_fast(&p, 1, [xs[0], ys[0]], &zero).force;
                let g = interaction_force(&p, 1, [xs[0], ys[0]], &zero, |_| LinkState::Kept).force;
                if repels && unlinked == Unlinked::Repulsive {
                    assert!(f[0] < 0.0 && (f[0] - g[0]).abs() < 1e-12, "{f:?} {g:?}");
                } else {
                    assert_eq!((f, g), ([0.0; 2], [0.0; 2]), "gap {gap} {unlinked:?}");
                }
            }
        }
    }
}
