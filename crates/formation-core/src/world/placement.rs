//! Initial placement of a team's followers around its leader.
//!
//! A follower of radius `r` fits at `p` when its disc stays inside the grid and clear of
//! obstacles (it is rejected when [`OccupancyGrid::distance_within`]`(p, r)` is `Some(d)`
//! with `d < r`) and when its centre is at least `2r` from the leader's and from every
//! follower placed before it.
//!
//! * [`Layout::Hex`] and [`Layout::Grid`] try the sites of a lattice of pitch `spacing` centred
//!   on the leader (hexagonal, with one lattice axis along world x; or square, axis-aligned),
//!   skipping the leader's own site. Sites are taken nearest first; sites at the same distance
//!   in order of angle, counter-clockwise from world +x (angle in `[0, 2π)`). Each site that
//!   fits is taken, so a wall or a narrow spot only removes the sites it blocks.
//! * [`Layout::Random`] draws positions uniformly in a disc around the leader from a
//!   [`Pcg64`] seeded with `seed`, keeping those that fit. The disc starts as large as a
//!   hexagonal team of the same size and spacing would be (radius
//!   `spacing·√((count+1)·√3/(2π))`), and grows by a quarter after every `16·(followers still
//!   missing) + 64` draws. Followers come out in the order they were drawn; the same seed
//!   gives the same team.
//!
//! The search is bounded: lattice sites and the random disc reach at most the distance from the
//! leader to the farthest corner of the grid (no site beyond can fit), and at most 2²⁰ lattice
//! sites or 2²² random draws are tried. When fewer than `count` followers fit, the error says
//! how many did and why the other candidates were turned down.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use crate::error::{WorldError, fixed, number};
use crate::world::grid::OccupancyGrid;

/// The most lattice sites one placement examines.
const MAX_SITES: usize = 1 << 20;
/// The most random positions one placement draws.
const MAX_DRAWS: usize = 1 << 22;

/// How followers are arranged around the leader (`[team] layout`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// Rings of a hexagonal lattice of pitch `spacing` around the leader.
    #[default]
    Hex,
    /// Rings of a square lattice of pitch `spacing` around the leader.
    Grid,
    /// Uniform random positions (seeded) in a disc around the leader that grows as needed.
    Random,
}

/// Places `count` followers of radius `radius` around `leader` (world metres) on `grid`.
///
/// Returns the followers' positions (the leader is not included), in the order they were
/// placed: nearest site first for the lattice layouts, draw order for [`Layout::Random`].
/// `seed` only matters for [`Layout::Random`]. See the [module documentation](self) for the
/// rules.
///
/// # Errors
/// [`WorldError::Geometry`] when `leader` is not finite, `spacing` or `radius` is not a
/// positive finite number, or fewer than `count` followers fit; the message then says how many
/// fitted, how many candidates were tried and how many crossed the map's edge, overlapped an
/// obstacle, or overlapped the leader or another follower.
pub fn place_team(
    grid: &OccupancyGrid,
    leader: [f64; 2],
    count: usize,
    layout: Layout,
    spacing: f64,
    radius: f64,
    seed: u64,
) -> Result<Vec<[f64; 2]>, WorldError> {
    if !(leader[0].is_finite() && leader[1].is_finite()) {
        return Err(WorldError::Geometry(format!(
            "team placement: the leader ({}, {}) is not a finite point",
            number(leader[0]),
            number(leader[1])
        )));
    }
    for (name, value) in [("spacing", spacing), ("radius", radius)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(WorldError::Geometry(format!(
                "team placement: the {name} must be a positive number of metres, got {}",
                number(value)
            )));
        }
    }
    if count == 0 {
        return Ok(Vec::new());
    }
    let reach = farthest_corner(grid, leader);
    let mut team = Team::new(grid, leader, radius);
    let (tried, reached, capped) = match layout {
        Layout::Hex | Layout::Grid => {
            let mut sites = LatticeSites::new(layout == Layout::Hex);
            let mut tried = 0;
            let mut reached = 0.0;
            let mut capped = false;
            while team.placed.len() < count {
                if tried == MAX_SITES {
                    capped = true;
                    break;
                }
                let (norm, offset) = sites.next_site();
                let distance = spacing * (norm as f64).sqrt();
                if distance > reach {
                    break;
                }
                tried += 1;
                reached = distance;
                team.try_place([leader[0] + spacing * offset[0], leader[1] + spacing * offset[1]]);
            }
            (tried, reached, capped)
        }
        Layout::Random => {
            let mut rng = Pcg64::seed_from_u64(seed);
            let hex_team = spacing * ((count as f64 + 1.0) * 3f64.sqrt() / (2.0 * std::f64::consts::PI)).sqrt();
            let mut disc = hex_team.min(reach);
            let mut tried = 0;
            let mut capped = false;
            'stages: loop {
                let budget = (count - team.placed.len()).saturating_mul(16).saturating_add(64);
                for _ in 0..budget {
                    if tried == MAX_DRAWS {
                        capped = true;
                        break 'stages;
                    }
                    tried += 1;
                    let r = disc * rng.random_range(0.0..1.0f64).sqrt();
                    let angle = rng.random_range(0.0..std::f64::consts::TAU);
                    team.try_place([leader[0] + r * angle.cos(), leader[1] + r * angle.sin()]);
                    if team.placed.len() == count {
                        break 'stages;
                    }
                }
                if disc >= reach {
                    break;
                }
                disc = (disc * 1.25).min(reach);
            }
            (tried, disc, capped)
        }
    };
    if team.placed.len() == count {
        return Ok(team.placed);
    }
    let what = match layout {
        Layout::Hex => "hexagonal lattice sites",
        Layout::Grid => "square lattice sites",
        Layout::Random => "random positions",
    };
    let limit = if capped { ", where the search stopped at its limit" } else { "" };
    Err(WorldError::Geometry(format!(
        "team placement: only {} of {count} followers fit around the leader ({}, {}) with spacing {} m \
         and radius {} m: of {tried} {what} tried up to {} m from the leader{limit}, \
         {} crossed the map's edge, {} overlapped an obstacle and {} overlapped the leader or another follower",
        team.placed.len(),
        number(leader[0]),
        number(leader[1]),
        number(spacing),
        number(radius),
        fixed(reached, 2),
        team.rejected_edge,
        team.rejected_obstacle,
        team.rejected_robot,
    )))
}

/// Distance from `p` to the grid corner farthest from it.
fn farthest_corner(grid: &OccupancyGrid, p: [f64; 2]) -> f64 {
    let (lo, hi) = (grid.origin(), grid.upper());
    let dx = (p[0] - lo[0]).abs().max((hi[0] - p[0]).abs());
    let dy = (p[1] - lo[1]).abs().max((hi[1] - p[1]).abs());
    dx.hypot(dy)
}

/// The followers placed so far and the tally of rejected candidates.
#[derive(Debug)]
struct Team<'a> {
    grid: &'a OccupancyGrid,
    leader: [f64; 2],
    radius: f64,
    placed: Vec<[f64; 2]>,
    /// Placed followers by square bucket of side `2·radius`.
    buckets: HashMap<(i64, i64), Vec<[f64; 2]>>,
    rejected_edge: usize,
    rejected_obstacle: usize,
    rejected_robot: usize,
}

impl<'a> Team<'a> {
    fn new(grid: &'a OccupancyGrid, leader: [f64; 2], radius: f64) -> Self {
        Self {
            grid,
            leader,
            radius,
            placed: Vec::new(),
            buckets: HashMap::new(),
            rejected_edge: 0,
            rejected_obstacle: 0,
            rejected_robot: 0,
        }
    }

    fn bucket(&self, p: [f64; 2]) -> (i64, i64) {
        let side = 2.0 * self.radius;
        ((p[0] / side).floor() as i64, (p[1] / side).floor() as i64)
    }

    /// Places a follower at `p` if it fits, else counts why not.
    fn try_place(&mut self, p: [f64; 2]) {
        let g = self.grid;
        let r = self.radius;
        // The edge distance as `distance_within` computes it.
        let (o, h) = (g.origin(), g.resolution());
        let (ox, oy) = (p[0] - o[0], p[1] - o[1]);
        let edge = ox.min(oy).min(g.width() as f64 * h - ox).min(g.height() as f64 * h - oy);
        if edge < r {
            self.rejected_edge += 1;
            return;
        }
        let too_close = |q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 2.0 * r;
        let (bx, by) = self.bucket(p);
        let near_robot = too_close(self.leader)
            || (bx - 1..=bx + 1).any(|x| {
                (by - 1..=by + 1).any(|y| self.buckets.get(&(x, y)).is_some_and(|b| b.iter().any(|&q| too_close(q))))
            });
        if near_robot {
            self.rejected_robot += 1;
            return;
        }
        if matches!(g.distance_within(p, r), Some(d) if d < r) {
            self.rejected_obstacle += 1;
            return;
        }
        self.placed.push(p);
        self.buckets.entry((bx, by)).or_default().push(p);
    }
}

/// A lattice site waiting in [`LatticeSites`]: the smallest norm, then the smallest angle,
/// comes out first.
#[derive(Debug, Clone, Copy)]
struct Site {
    /// Squared distance from the leader in units of `spacing²` (an integer on both lattices).
    norm: i64,
    /// Counter-clockwise from +x, in `[0, 2π)`.
    angle: f64,
    /// Offset from the leader in units of `spacing`.
    offset: [f64; 2],
}

impl PartialEq for Site {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Site {}
impl PartialOrd for Site {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Site {
    fn cmp(&self, other: &Self) -> Ordering {
        // Reversed: `BinaryHeap` is a max-heap.
        other.norm.cmp(&self.norm).then_with(|| other.angle.total_cmp(&self.angle))
    }
}

/// The sites of a hexagonal or square lattice other than the origin, nearest first, ties by
/// angle; rings are generated lazily.
#[derive(Debug)]
struct LatticeSites {
    hex: bool,
    /// The next ring to generate (hexagonal or Chebyshev distance from the origin).
    next_ring: i64,
    pending: BinaryHeap<Site>,
}

impl LatticeSites {
    fn new(hex: bool) -> Self {
        Self { hex, next_ring: 1, pending: BinaryHeap::new() }
    }

    /// Four times the smallest norm a site of ring `k` can have.
    fn ring_floor_times_4(&self, k: i64) -> i64 {
        // Hexagonal ring k: the norm a² + ab + b² is at least 3k²/4; square ring k: k².
        if self.hex { 3 * k * k } else { 4 * k * k }
    }

    /// The next site: its norm and offset (in units of `spacing`).
    fn next_site(&mut self) -> (i64, [f64; 2]) {
        loop {
            if let Some(top) = self.pending.peek()
                && 4 * top.norm < self.ring_floor_times_4(self.next_ring)
            {
                let site = *top;
                self.pending.pop();
                return (site.norm, site.offset);
            }
            self.push_ring(self.next_ring);
            self.next_ring += 1;
        }
    }

    fn push_ring(&mut self, k: i64) {
        let mut push = |x: f64, y: f64, norm: i64| {
            let angle = y.atan2(x);
            let angle = if angle < 0.0 { angle + std::f64::consts::TAU } else { angle };
            self.pending.push(Site { norm, angle, offset: [x, y] });
        };
        if self.hex {
            // Axial coordinates (a, b): offset a·(1, 0) + b·(1/2, √3/2).
            const DIRS: [(i64, i64); 6] = [(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)];
            let (mut a, mut b) = (0, -k);
            for (da, db) in DIRS {
                for _ in 0..k {
                    push(a as f64 + 0.5 * b as f64, b as f64 * 3f64.sqrt() / 2.0, a * a + a * b + b * b);
                    a += da;
                    b += db;
                }
            }
        } else {
            for i in -k..=k {
                for j in -k..=k {
                    if i.abs().max(j.abs()) == k {
                        push(i as f64, j as f64, i * i + j * j);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::ros::load_ros_map;

    use crate::world::test_maps_dir as maps_dir;

    fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    /// Checks every rule independently of the placement code.
    fn check_team(g: &OccupancyGrid, leader: [f64; 2], team: &[[f64; 2]], r: f64) {
        for (i, &p) in team.iter().enumerate() {
            assert!(!matches!(g.distance_within(p, r), Some(d) if d < r), "follower {i} at {p:?} hits a wall");
            assert!(dist(p, leader) >= 2.0 * r, "follower {i} overlaps the leader");
            for &q in &team[..i] {
                assert!(dist(p, q) >= 2.0 * r, "followers at {p:?} and {q:?} overlap");
            }
        }
    }

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        dist(a, b) < 1e-9
    }

    #[test]
    fn hex_rings_nearest_first_then_by_angle() {
        let g = OccupancyGrid::empty(100, 100, 0.1, [-5.0, -5.0]);
        let s = 0.5;
        let team = place_team(&g, [0.0, 0.0], 18, Layout::Hex, s, 0.1, 0).unwrap();
        assert_eq!(team.len(), 18);
        let h = 3f64.sqrt() / 2.0;
        // Ring 1, from angle 0 counter-clockwise.
        let ring1 = [[1.0, 0.0], [0.5, h], [-0.5, h], [-1.0, 0.0], [-0.5, -h], [0.5, -h]];
        for (p, want) in team.iter().zip(ring1) {
            assert!(close(*p, [s * want[0], s * want[1]]), "{p:?} vs {want:?}");
        }
        // Then the six sites at √3·s (angles 30°, 90°, …), then the six at 2s.
        for (i, p) in team[6..12].iter().enumerate() {
            let a = (30.0 + 60.0 * i as f64).to_radians();
            assert!(close(*p, [s * 3f64.sqrt() * a.cos(), s * 3f64.sqrt() * a.sin()]), "{i}: {p:?}");
        }
        for (i, p) in team[12..].iter().enumerate() {
            let a = (60.0 * i as f64).to_radians();
            assert!(close(*p, [2.0 * s * a.cos(), 2.0 * s * a.sin()]), "{i}: {p:?}");
        }
        check_team(&g, [0.0, 0.0], &team, 0.1);
    }

    #[test]
    fn hex_order_is_by_distance_across_rings() {
        // Far rings interleave (ring 7 reaches in to 7·√3/2 ≈ 6.06 < ring 6's corners at 6):
        // the sequence must still be sorted by distance, then angle.
        let mut sites = LatticeSites::new(true);
        let all: Vec<(i64, [f64; 2])> = (0..2000).map(|_| sites.next_site()).collect();
        for w in all.windows(2) {
            let (a, b) = (w[0], w[1]);
            let angle = |o: [f64; 2]| o[1].atan2(o[0]).rem_euclid(std::f64::consts::TAU);
            assert!(a.0 < b.0 || (a.0 == b.0 && angle(a.1) < angle(b.1)), "{a:?} then {b:?}");
            assert!(((b.1[0].powi(2) + b.1[1].powi(2)) - b.0 as f64).abs() < 1e-9);
        }
        // Every lattice site within distance 20 appears exactly once.
        let within: usize = (-40i64..=40)
            .flat_map(|a| (-40i64..=40).map(move |b| a * a + a * b + b * b))
            .filter(|&n| n > 0 && n <= 400)
            .count();
        assert_eq!(all.iter().filter(|s| s.0 <= 400).count(), within);
    }

    #[test]
    fn grid_rings_and_obstacles() {
        let mut g = OccupancyGrid::empty(100, 100, 0.1, [0.0, 0.0]);
        let leader = [5.05, 5.05];
        let team = place_team(&g, leader, 8, Layout::Grid, 1.0, 0.2, 0).unwrap();
        let want =
            [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
        for (p, w) in team.iter().zip(want) {
            assert!(close(*p, [leader[0] + w[0], leader[1] + w[1]]), "{p:?} vs {w:?}");
        }
        // A wall at x = 6.0..6.1 blocks the three sites at x = 6.05: the next ones take their place.
        for y in 0..100 {
            g.set_occupied(60, y, true);
        }
        let team = place_team(&g, leader, 8, Layout::Grid, 1.0, 0.2, 0).unwrap();
        assert!(team.iter().all(|p| (p[0] - 6.05).abs() > 0.5), "{team:?}");
        check_team(&g, leader, &team, 0.2);
        assert!(close(team[0], [5.05, 6.05]) && close(team[3], [4.05, 6.05]), "{team:?}");
    }

    #[test]
    fn edges_and_spacing_smaller_than_the_robots() {
        let g = OccupancyGrid::empty(40, 40, 0.1, [0.0, 0.0]);
        // Near the lower-left corner: sites whose disc leaves the map are skipped.
        let leader = [0.3, 0.3];
        let team = place_team(&g, leader, 5, Layout::Hex, 0.5, 0.2, 0).unwrap();
        assert!(team.iter().all(|p| p[0] >= 0.2 && p[1] >= 0.2), "{team:?}");
        check_team(&g, leader, &team, 0.2);
        // A pitch below the robots' diameter: the lattice is thinned, never overlapping.
        let team = place_team(&g, [2.0, 2.0], 10, Layout::Hex, 0.25, 0.2, 0).unwrap();
        check_team(&g, [2.0, 2.0], &team, 0.2);
        assert!(team.iter().all(|p| dist(*p, [2.0, 2.0]) > 0.3));
    }

    #[test]
    fn random_layout_is_seeded_and_valid() {
        let mut g = OccupancyGrid::empty(80, 80, 0.1, [-4.0, -4.0]);
        for x in 0..80 {
            g.set_occupied(x, 45, true);
        }
        let leader = [0.0, 0.0];
        let a = place_team(&g, leader, 25, Layout::Random, 0.6, 0.15, 42).unwrap();
        let b = place_team(&g, leader, 25, Layout::Random, 0.6, 0.15, 42).unwrap();
        let c = place_team(&g, leader, 25, Layout::Random, 0.6, 0.15, 43).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.len(), 25);
        check_team(&g, leader, &a, 0.15);
        check_team(&g, leader, &c, 0.15);
        // The disc starts small: the team stays well inside the map.
        assert!(a.iter().all(|p| dist(*p, leader) < 3.5), "{a:?}");
    }

    #[test]
    fn a_closed_room_reports_how_many_fit() {
        // A 1.4 m room, walled all round: besides the leader in the middle, the six hexagonal
        // ring-1 sites (at 0.5 m) fit, the next ones (0.87 m away) do not; on the square
        // lattice the eight sites at 0.5 m and 0.71 m fit.
        let mut g = OccupancyGrid::empty(40, 40, 0.1, [0.0, 0.0]);
        for y in 0..40 {
            for x in 0..40 {
                if !((11..25).contains(&x) && (11..25).contains(&y)) {
                    g.set_occupied(x, y, true);
                }
            }
        }
        let leader = [1.8, 1.8];
        assert_eq!(place_team(&g, leader, 6, Layout::Hex, 0.5, 0.15, 0).unwrap().len(), 6);
        for layout in [Layout::Hex, Layout::Grid, Layout::Random] {
            let err = place_team(&g, leader, 30, layout, 0.5, 0.15, 1).unwrap_err();
            let WorldError::Geometry(m) = err else { panic!("{err:?}") };
            assert!(m.contains("of 30 followers fit"), "{m}");
            match layout {
                Layout::Hex => assert!(m.starts_with("team placement: only 6 of 30"), "{m}"),
                Layout::Grid => assert!(m.starts_with("team placement: only 8 of 30"), "{m}"),
                Layout::Random => {}
            }
            assert!(m.contains("overlapped an obstacle") && m.contains("crossed the map's edge"), "{m}");
        }
    }

    #[test]
    fn bad_arguments_are_errors() {
        let g = OccupancyGrid::empty(10, 10, 0.1, [0.0, 0.0]);
        assert_eq!(place_team(&g, [0.5, 0.5], 0, Layout::Hex, 0.3, 0.1, 0).unwrap(), Vec::<[f64; 2]>::new());
        for (leader, spacing, radius, needle) in [
            ([f64::NAN, 0.5], 0.3, 0.1, "leader"),
            ([0.5, 0.5], 0.0, 0.1, "spacing"),
            ([0.5, 0.5], f64::INFINITY, 0.1, "spacing"),
            ([0.5, 0.5], 0.3, -0.1, "radius"),
            ([0.5, 0.5], 0.3, 0.0, "radius"),
        ] {
            match place_team(&g, leader, 3, Layout::Grid, spacing, radius, 0) {
                Err(WorldError::Geometry(m)) => assert!(m.contains(needle), "{m}"),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn teams_on_a_real_map() {
        let raw = load_ros_map(&maps_dir().join("ros/willow-full.yaml")).unwrap();
        let g = OccupancyGrid::from_raw(raw, true);
        // A leader in a free spot with room around it.
        let leader = (0..g.height() as i64)
            .flat_map(|y| (0..g.width() as i64).map(move |x| (x, y)))
            .map(|(x, y)| g.cell_center(x, y))
            .find(|&p| g.distance_within(p, 1.5).is_none())
            .unwrap();
        for layout in [Layout::Hex, Layout::Grid, Layout::Random] {
            let team = place_team(&g, leader, 30, layout, 0.6, 0.2, 7).unwrap();
            assert_eq!(team.len(), 30);
            check_team(&g, leader, &team, 0.2);
        }
    }
}
