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

use super::mutual::MutualPass;
use super::neighbours::NeighbourGrid;
use super::simd::{ForVector, Vector, with_vector};
use crate::potential::{Bump, LinkParams, PotentialKind};
use crate::scenario::{PairKernel, Unlinked};
use crate::topology::{LANE_CLASS, LANE_GROUP, Topology};
pub(crate) use crate::tracking::Link;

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
fn vehicle_term(p: &PairInputs<'_>, i: usize, j: usize, link: &LinkParams, state: Link, s: &mut PairSum) {
    let t = p.topology;
    let (dx, dy) = (p.xs[j] - p.xs[i], p.ys[j] - p.ys[i]);
    let (gx, gy, r, f) = central(link, dx, dy, i, j);
    s.nearest = s.nearest.min(r);
    if t.group[j] != t.group[i] {
        s.nearest_other_group = s.nearest_other_group.min(r);
    }
    let keep = match state {
        Link::Kept => true,
        Link::Dropped => false,
        Link::RepulsiveOnly => repulsive_part(f),
    };
    if keep {
        s.force[0] += gx;
        s.force[1] += gy;
    }
}

/// How an unlinked pair is treated, as a link state.
#[inline(always)]
fn unlinked_state(unlinked: Unlinked) -> Link {
    match unlinked {
        Unlinked::Repulsive => Link::RepulsiveOnly,
        Unlinked::None => Link::Dropped,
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
    mut broken: impl FnMut(usize) -> Link,
) -> PairSum {
    let t = p.topology;
    let (vehicle, base) = (t.links_of(i).vehicle, t.levels[0].vehicle);
    let parent = t.parent[i];
    let mut s = PairSum::EMPTY;
    let mut visit = |j: usize, s: &mut PairSum| {
        if t.linked(i, j) {
            let state = broken(j);
            s.dropped += u32::from(state != Link::Kept);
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

/// The force weight `w(r) = f(r)/r` of one potential profile, a vector of pairs at a time,
/// so that the pair force is `w·(dx, dy)`: from `r²` and `1/r`, with no square root or
/// division of its own.
pub(super) trait Profile: Copy + Send + Sync {
    /// `f(r)/r` from `r2 = r²` and `inv = 1/r`. Lanes with `r = 0` may hold anything: the
    /// caller drops them.
    fn weight<V: Vector>(self, r2: V, inv: V) -> V;
}

/// V_I3: `f/r = ξ (r − d0³/r²) = ξ (1/r) (r² − d0³ (1/r))`.
/// [`crate::potential::raw_magnitude`] floors r at 1e-9 m; [`interaction_force_fast`]
/// leaves rows with a neighbour that close to the scalar path.
#[derive(Clone, Copy)]
pub(super) struct CubicLog {
    xi: f64,
    d03: f64,
}

impl Profile for CubicLog {
    #[inline(always)]
    fn weight<V: Vector>(self, r2: V, inv: V) -> V {
        V::splat(self.d03).neg_mul_add(inv, r2) * (V::splat(self.xi) * inv)
    }
}

/// V_I1: `f/r = ξ (r − d0) / r = ξ − ξ d0 (1/r)`.
#[derive(Clone, Copy)]
pub(super) struct Quadratic {
    xi: f64,
    xi_d0: f64,
}

impl Profile for Quadratic {
    #[inline(always)]
    fn weight<V: Vector>(self, _r2: V, inv: V) -> V {
        V::splat(self.xi_d0).neg_mul_add(inv, V::splat(self.xi))
    }
}

/// V_I2: `f/r = ±ξ / r` (`+` beyond d0, `−` inside it, 0 at d0 exactly), the sides told by
/// `r²` as exactly as the scalar path's `r`.
#[derive(Clone, Copy)]
pub(super) struct Conic {
    xi: f64,
    beyond: f64,
    inside: f64,
}

impl Profile for Conic {
    #[inline(always)]
    fn weight<V: Vector>(self, r2: V, inv: V) -> V {
        let (xi, zero) = (V::splat(self.xi), V::splat(0.0));
        (V::select(r2.gt(V::splat(self.beyond)), xi, zero) - V::select(r2.lt(V::splat(self.inside)), xi, zero)) * inv
    }
}

/// The largest `r²` whose square root is at most `d`: `r² > squared_at_most(d)` exactly
/// when `√r² > d` (√ correctly rounded, as the scalar path takes it), whichever way a
/// kernel approximates `√r²`.
fn squared_at_most(d: f64) -> f64 {
    if !d.is_finite() || d <= 0.0 {
        return d * d.abs();
    }
    let mut d2 = d * d;
    while d2.sqrt() > d {
        d2 = d2.next_down();
    }
    while d2.next_up().sqrt() <= d {
        d2 = d2.next_up();
    }
    d2
}

/// The least `r²` whose square root is at least `d`: `r² < squared_at_least(d)` exactly
/// when `√r² < d`.
fn squared_at_least(d: f64) -> f64 {
    if !d.is_finite() || d <= 0.0 {
        return d * d.abs();
    }
    let mut d2 = d * d;
    while d2.sqrt() < d {
        d2 = d2.next_up();
    }
    while d2.next_down().sqrt() >= d {
        d2 = d2.next_down();
    }
    d2
}

/// A link's distances as exact bounds on r² (cutoff, bump band, d0), computed once a pass:
/// each takes a few square roots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SquaredBounds {
    /// `r > cutoff` exactly when `r² > cut2`.
    cut2: f64,
    /// The bump's band `a < r ≤ b` as `band2[0] < r² ≤ band2[1]` (infinite without a bump).
    band2: [f64; 2],
    /// `r > d0` exactly when `r² > d0_2[0]`, `r < d0` when `r² < d0_2[1]`.
    d0_2: [f64; 2],
}

impl SquaredBounds {
    pub(crate) fn new(link: &LinkParams) -> Self {
        let band = link.bump.map_or([f64::INFINITY; 2], |b| [b.a, b.b]);
        Self {
            cut2: squared_at_most(link.cutoff()),
            band2: band.map(squared_at_most),
            d0_2: [squared_at_most(link.d0), squared_at_least(link.d0)],
        }
    }
}

/// The constants of one robot's SIMD row.
#[derive(Clone, Copy)]
pub(super) struct Kernel<P, V> {
    profile: P,
    bump: Bump,
    /// The bump's band `a < r ≤ b` as bounds on r².
    band2: [f64; 2],
    cut2: V,
    pub x0: V,
    pub y0: V,
    /// Robot i's class and group (GROUPS only).
    class: V,
    group: V,
    /// Whether unlinked pairs keep their repulsive part.
    repulsive: bool,
}

/// Running sums, a lane each: force, and the least `r²` of all and of another group.
#[derive(Clone, Copy)]
pub(super) struct Lanes<V> {
    pub fx: V,
    pub fy: V,
    pub near2: V,
    other2: V,
}

impl<V: Vector> Lanes<V> {
    #[inline(always)]
    pub(super) fn empty() -> Self {
        let (zero, inf) = (V::splat(0.0), V::splat(f64::INFINITY));
        Self { fx: zero, fy: zero, near2: inf, other2: inf }
    }
}

impl<P: Profile, V: Vector> Kernel<P, V> {
    /// Robot i's row constants, at `(x0, y0)`, for the link `link` of `profile` (`bounds`
    /// its [`SquaredBounds`]).
    #[inline(always)]
    pub(super) fn new(profile: P, link: &LinkParams, bounds: &SquaredBounds, x0: f64, y0: f64) -> Self {
        Self {
            profile,
            bump: link.bump.unwrap_or(Bump { a: f64::INFINITY, b: f64::INFINITY }),
            band2: bounds.band2,
            cut2: V::splat(bounds.cut2),
            x0: V::splat(x0),
            y0: V::splat(y0),
            class: V::splat(0.0),
            group: V::splat(0.0),
            repulsive: false,
        }
    }

    /// The same constants for a robot at `(x0, y0)`.
    #[inline(always)]
    pub(super) fn at(&self, x0: f64, y0: f64) -> Self {
        Self { x0: V::splat(x0), y0: V::splat(y0), ..*self }
    }

    /// The weights `w = f(r)/r` of a vector of candidates at offsets `(dx, dy)` from robot
    /// i, and their `r²`; zero beyond the cutoff and in the lanes `skip` masks.
    ///
    /// `r² = dx² + dy²` with the scalar path's operations, so the distances compared with
    /// the cutoff and the nearest distances (`√` of the least `r²`) are exact. A neighbour
    /// closer than 1e-9 m may make its weight infinite or NaN: the callers discard a row
    /// whose nearest distance is that small.
    #[inline(always)]
    pub(super) fn weight<const BUMP: bool>(&self, dx: V, dy: V, skip: V::Mask) -> (V, V) {
        let r2 = dx * dx + dy * dy;
        let mut w = self.profile.weight(r2, V::inverse_root(r2));
        if BUMP {
            // β is 1 up to a and 0 beyond b = the cutoff: only the band between needs sin².
            let [a2, b2] = self.band2.map(V::splat);
            if V::any(r2.gt(a2) & r2.le(b2) & !skip) {
                w = w * r2.map(|r2| self.bump.value(r2.sqrt()));
            }
        }
        // `r² > cut²` rather than `r² ≤ cut²`: a NaN position propagates, as in the scalar path.
        (V::select(r2.gt(self.cut2) | skip, V::splat(0.0), w), r2)
    }

    /// One vector of candidates; `skip` masks the lanes to leave out.
    ///
    /// Branch-free: the cutoff, the unlinked pairs and the skipped lanes are selects.
    #[inline(always)]
    fn chunk<const BUMP: bool, const GROUPS: bool>(
        &self,
        acc: &mut Lanes<V>,
        x: V,
        y: V,
        [class, group]: [V; 2],
        skip: V::Mask,
    ) {
        let (zero, inf) = (V::splat(0.0), V::splat(f64::INFINITY));
        let (dx, dy) = (x - self.x0, y - self.y0);
        let (mut w, r2) = self.weight::<BUMP>(dx, dy, skip);
        if GROUPS {
            // Unlinked robots (a group leader's own members among them) repel or are ignored.
            let unlinked = if self.repulsive { V::select(w.lt(zero), w, zero) } else { zero };
            w = V::select(class.eq(self.class), w, unlinked);
            acc.other2 = V::select(skip | group.eq(self.group), inf, r2).min(acc.other2);
        }
        acc.fx = w.mul_add(dx, acc.fx);
        acc.fy = w.mul_add(dy, acc.fy);
        acc.near2 = V::select(skip, inf, r2).min(acc.near2);
    }

    /// A run of candidates (the topology's `lanes` read only with GROUPS), leaving out the
    /// entries at positions `skips` (`usize::MAX` for none). The last partial vector is
    /// padded with robot i's own position and masked.
    #[inline(always)]
    fn run<const BUMP: bool, const GROUPS: bool>(
        &self,
        acc: &mut Lanes<V>,
        xs: &[f64],
        ys: &[f64],
        lanes: [&[f64]; 2],
        skips: [usize; 2],
    ) {
        let w = V::LANES;
        let mask = |c: usize| {
            let one = |s: usize| if s / w == c { V::lane(s % w) } else { V::none() };
            one(skips[0]) | one(skips[1])
        };
        let full = xs.len() / w;
        let (skip0, skip1) = (skips[0] / w, skips[1] / w);
        // `chunks_exact` so that the x and y loads carry no bounds checks.
        for (c, (x, y)) in xs.chunks_exact(w).zip(ys.chunks_exact(w)).enumerate() {
            let skip = if c == skip0 || c == skip1 { mask(c) } else { V::none() };
            let cols = if GROUPS { lanes.map(|v| V::load(&v[w * c..])) } else { [V::splat(0.0); 2] };
            self.chunk::<BUMP, GROUPS>(acc, V::load(x), V::load(y), cols, skip);
        }
        let rest = xs.len() - w * full;
        if rest > 0 {
            let tail = |v: &[f64], fill: f64| V::load_partial(&v[w * full..], fill);
            let skip = V::from_lane(rest) | mask(full);
            let (x0, y0) = (self.x0.least(), self.y0.least());
            let cols = if GROUPS { lanes.map(|v| tail(v, -1.0)) } else { [V::splat(0.0); 2] };
            self.chunk::<BUMP, GROUPS>(acc, tail(xs, x0), tail(ys, y0), cols, skip);
        }
    }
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
    let k = Kernel {
        class: V::splat(t.class[i]),
        group: V::splat(t.group[i]),
        repulsive: t.unlinked == Unlinked::Repulsive,
        ..Kernel::<P, V>::new(profile, link, &p.bounds, p.xs[i], p.ys[i])
    };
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

/// Rows with a neighbour closer than this (m) are left to the scalar path.
pub(super) const FLOOR: f64 = 1e-9;

/// A computation generic over the pair profile and the bump's presence, which
/// [`with_profile`] monomorphises.
pub(super) trait ForProfile {
    type Output;
    fn run<P: Profile, const BUMP: bool>(self, profile: P) -> Self::Output;
}

/// Runs `f` with the profile of `link` (`bounds` its [`SquaredBounds`]): one `match`, six
/// monomorphised copies of `f`, none with a dispatch inside. `None` for a leader-link kind
/// (navigation), which has no profile between vehicles (validation refuses it there).
#[inline]
pub(super) fn with_profile<F: ForProfile>(link: &LinkParams, bounds: &SquaredBounds, f: F) -> Option<F::Output> {
    let (xi, d0) = (link.xi, link.d0);
    let cubic = CubicLog { xi, d03: d0 * d0 * d0 };
    let quadratic = Quadratic { xi, xi_d0: xi * d0 };
    let [beyond, inside] = bounds.d0_2;
    let conic = Conic { xi, beyond, inside };
    Some(match (link.kind, link.bump.is_some()) {
        (PotentialKind::CubicLog, false) => f.run::<_, false>(cubic),
        (PotentialKind::CubicLog, true) => f.run::<_, true>(cubic),
        (PotentialKind::Quadratic, false) => f.run::<_, false>(quadratic),
        (PotentialKind::Quadratic, true) => f.run::<_, true>(quadratic),
        (PotentialKind::Conic, false) => f.run::<_, false>(conic),
        (PotentialKind::Conic, true) => f.run::<_, true>(conic),
        (PotentialKind::Navigation, _) => return None,
    })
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

/// [`interaction_force`] with no link broken (`|_| Link::Kept`, tracking off), by the SIMD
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
        return interaction_force(p, i, target, leader, |_| Link::Kept);
    }
    let v = t.links_of(i).vehicle;
    let sums = match p.mutual {
        Some(m) => m.row(i, p.grid),
        None => with_profile(&v, &p.bounds, Row { p, i, link: &v }).flatten(),
    };
    // A neighbour closer than 1e-9 m (or no fast path): the scalar path, whole.
    let Some((fx, fy, nearest, other)) = sums else {
        return interaction_force(p, i, target, leader, |_| Link::Kept);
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
        let state = if t.linked(i, 0) { Link::Kept } else { unlinked_state(t.unlinked) };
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

    /// Both kernels: what the machine has, and the portable one.
    const KERNELS: [PairKernel; 2] = [PairKernel::Auto, PairKernel::Portable];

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
    fn squared_bounds_decide_as_the_square_root_does() {
        // For r² within 40 ulps of d², `r² > at_most(d)` is `√r² > d` and `r² < at_least(d)`
        // is `√r² < d`, for d of every size; and the degenerate d alike.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(21);
        let mut ds: Vec<f64> = (0..2000).map(|_| 10f64.powf(rng.random_range(-6.0..6.0))).collect();
        ds.extend([1.0, 2.0, 3.0, 0.1, 1.5, 100.0, 4.0 * 1.5]);
        for d in ds {
            let (most, least) = (squared_at_most(d), squared_at_least(d));
            let mut r2 = (d * d).next_down();
            for _ in 0..20 {
                r2 = r2.next_down();
            }
            for _ in 0..41 {
                assert_eq!(r2 > most, r2.sqrt() > d, "d = {d}, r² = {r2}");
                assert_eq!(r2 < least, r2.sqrt() < d, "d = {d}, r² = {r2}");
                r2 = r2.next_up();
            }
        }
        for d in [0.0, f64::INFINITY] {
            for r2 in [0.0, 1e-300, 1.0, 1e300, f64::INFINITY] {
                assert_eq!(r2 > squared_at_most(d), r2.sqrt() > d, "d = {d}, r² = {r2}");
                assert_eq!(r2 < squared_at_least(d), r2.sqrt() < d, "d = {d}, r² = {r2}");
            }
        }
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
                for (fast, kernel) in
                    [(false, PairKernel::Portable), (true, PairKernel::Portable), (true, PairKernel::Auto)]
                {
                    let p = all_pairs(&xs, &ys, &t, false, kernel);
                    let (mut sx, mut sy, mut scale) = (0.0, 0.0, 0.0);
                    for i in 1..n {
                        let s = if fast {
                            interaction_force_fast(&p, i, [xs[0], ys[0]], &zero)
                        } else {
                            interaction_force(&p, i, [xs[0], ys[0]], &zero, |_| Link::Kept)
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
                for (n, kernel) in sizes.into_iter().flat_map(|n| KERNELS.map(|k| (n, k))) {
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
                            let scalar = interaction_force(&all, i, target, &leader, |_| Link::Kept);
                            let r = |x: f64, y: f64| (x - xs[i]).hypot(y - ys[i]);
                            // Coincident robots, or closer than the cubic-log floor (the
                            // leader, which the SIMD loop leaves out, aside).
                            let close = (1..n).any(|j| j != i && j != t.parent[i] && r(xs[j], ys[j]) < 1e-9);
                            rows[usize::from(close)] += 1;
                            let tol = 1e-12 * scale(&xs, &ys, i, &t, target, &leader);
                            let what = format!("{kind:?} {bump:?} {kernel:?} n={n} shape={shape} i={i}");
                            for (name, inputs) in [("all pairs", &all), ("grid", &gridded)] {
                                let fast = interaction_force_fast(inputs, i, target, &leader);
                                let slow = interaction_force(inputs, i, target, &leader, |_| Link::Kept);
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
            for (unlinked, kernel) in
                [Unlinked::Repulsive, Unlinked::None].into_iter().flat_map(|u| KERNELS.map(|k| (u, k)))
            {
                // Robot 1 a green, robot 2 a blue group's leader: different formations.
                let name = if unlinked == Unlinked::Repulsive { "repulsive" } else { "none" };
                let t = with_colours(&[None, None, Some(0)], link, &[], name);
                assert!(!t.linked(1, 2));
                let p = all_pairs(&xs, &ys, &t, false, kernel);
                let f = interaction_force_fast(&p, 1, [xs[0], ys[0]], &zero).force;
                let g = interaction_force(&p, 1, [xs[0], ys[0]], &zero, |_| Link::Kept).force;
                if repels && unlinked == Unlinked::Repulsive {
                    assert!(f[0] < 0.0 && (f[0] - g[0]).abs() < 1e-12, "{f:?} {g:?}");
                } else {
                    assert_eq!((f, g), ([0.0; 2], [0.0; 2]), "gap {gap} {unlinked:?}");
                }
            }
        }
    }
}
