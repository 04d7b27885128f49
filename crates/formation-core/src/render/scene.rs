//! What a figure or a recording shows: the world as a [`Map`], one instant of a run as a
//! [`Scene`], and the robots' past positions as [`Tracks`].
//!
//! Links and sonar rays are derived here from the simulation's public state, the same way
//! for figures and recordings: a vehicle–vehicle link joins two linked followers (of one
//! formation, or listed in `links.pairs`) closer than their level's vehicle cutoff, a leader
//! link joins a follower to its formation's leader within its level's leader cutoff (a link
//! with ξ = 0 exerts no force and is not shown), and a sonar ray runs from the robot's
//! boundary to its echo (bearings without an echo are not shown).

use crate::Simulation;
use crate::potential::LinkParams;
use crate::scenario::RobotKind;
use crate::topology::Topology;
use crate::world::{Cell, OccupancyGrid, RawGrid, World};

/// One cell of a [`Map`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapCell {
    /// Free space.
    Free,
    /// An obstacle.
    Occupied,
    /// Unknown (drawn grey).
    Unknown,
}

/// The world as figures see it: square cells, row-major, row 0 at the bottom (y up).
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    /// Cells per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Metres per cell.
    pub resolution: f64,
    /// World position (m) of the lower-left corner.
    pub origin: [f64; 2],
    /// `width × height` cells, row 0 at the bottom.
    pub cells: Vec<MapCell>,
}

impl Map {
    /// The occupancy grid (after the unknown policy, so every cell is free or occupied).
    pub fn from_grid(grid: &OccupancyGrid) -> Self {
        Self {
            width: grid.width(),
            height: grid.height(),
            resolution: grid.resolution(),
            origin: grid.origin(),
            cells: grid.cells().iter().map(|&o| if o { MapCell::Occupied } else { MapCell::Free }).collect(),
        }
    }

    /// The world's grid.
    pub fn from_world(world: &World) -> Self {
        Self::from_grid(&world.grid)
    }

    /// A map as its loader read it, unknown cells kept (drawn grey).
    pub fn from_raw(raw: &RawGrid) -> Self {
        Self {
            width: raw.width,
            height: raw.height,
            resolution: raw.resolution,
            origin: raw.origin,
            cells: raw
                .cells
                .iter()
                .map(|c| match c {
                    Cell::Free => MapCell::Free,
                    Cell::Occupied => MapCell::Occupied,
                    Cell::Unknown => MapCell::Unknown,
                })
                .collect(),
        }
    }

    /// The map's rectangle, `[x0, x1, y0, y1]` (m).
    pub fn bounds(&self) -> [f64; 4] {
        let e = self.extent();
        [self.origin[0], self.origin[0] + e[0], self.origin[1], self.origin[1] + e[1]]
    }

    /// World size (m) along x and y.
    pub fn extent(&self) -> [f64; 2] {
        [self.width as f64 * self.resolution, self.height as f64 * self.resolution]
    }

    /// The cell at column `cx`, row `cy` (inside the map).
    #[inline]
    pub fn cell(&self, cx: usize, cy: usize) -> MapCell {
        self.cells[cy * self.width + cx]
    }
}

/// A robot body, or the leader's mark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre (m).
    pub center: [f64; 2],
    /// Radius (m); 0 for a virtual leader.
    pub radius: f64,
    /// Heading (rad).
    pub heading: f64,
    /// A differential-drive robot (drawn with its heading and holonomic point).
    pub differential: bool,
    /// The holonomic point (2.23), the point the control moves: the centre of a holonomic
    /// robot.
    pub hp: [f64; 2],
    /// Colour group ([`crate::render::palette::GROUPS`]): 0 for a team without groups; in a
    /// hierarchy, the rank of the lowest-level formation the robot leads or belongs to.
    pub group: u32,
}

impl Disc {
    /// A holonomic body of group 0.
    pub fn body(center: [f64; 2], radius: f64, heading: f64) -> Self {
        Self { center, radius, heading, differential: false, hp: center, group: 0 }
    }
}

/// Each follower's colour group: the rank, among the followers' groups, of the formation a
/// robot leads (if it leads one) or belongs to ([`Topology::group`]). A team without groups
/// is all 0.
pub fn colour_groups(topology: &Topology) -> Vec<u32> {
    let followers = topology.group.get(1..).unwrap_or_default();
    let mut distinct: Vec<f64> = followers.to_vec();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    followers.iter().map(|g| distinct.partition_point(|d| d < g) as u32).collect()
}

/// Which potential a link carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkKind {
    /// Follower–follower.
    Vehicle,
    /// Follower–leader.
    Leader,
    /// Follower–CAP: the logged point a follower tracks in place of its leader (3.3; the
    /// thesis' yellow line, Figure 3.5).
    Tracking,
    /// A vehicle link the follower dropped in the last step (3.3.2; the red lines of
    /// Figure 5.19).
    Broken,
}

/// An active link between two robots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// One end (m).
    pub a: [f64; 2],
    /// The other end (m).
    pub b: [f64; 2],
    /// Vehicle–vehicle or vehicle–leader.
    pub kind: LinkKind,
}

/// One instant of a run, in world coordinates (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Simulated time (s).
    pub time: f64,
    /// The leader: a robot, or a virtual point (`leader_is_body == false`, radius 0).
    pub leader: Disc,
    /// Whether the leader is a robot with a body.
    pub leader_is_body: bool,
    /// The followers, numbered 1.. in this order.
    pub followers: Vec<Disc>,
    /// Active links.
    pub links: Vec<Link>,
    /// Sonar rays, from a robot's boundary to its echo.
    pub sonar: Vec<[[f64; 2]; 2]>,
    /// The leader's remaining path: its position, then the waypoints still ahead (empty
    /// when none is).
    pub leader_path: Vec<[f64; 2]>,
    /// The goal disc (centre, radius), if the scenario has one.
    pub goal: Option<([f64; 2], f64)>,
}

impl Scene {
    /// The simulation's current state.
    pub fn from_simulation(sim: &Simulation) -> Self {
        let (pos, radii, headings) = (sim.positions(), sim.radii(), sim.headings());
        let (hp, kinds) = (sim.hp_positions(), sim.kinds());
        let body = sim.leader_is_body();
        let first = usize::from(body);
        let disc = |i: usize, group: u32| Disc {
            center: pos[i],
            radius: radii[i],
            heading: headings[i],
            differential: kinds[i] == RobotKind::Differential,
            hp: hp[i],
            group,
        };
        let leader = if body { disc(0, 0) } else { Disc::body(sim.leader_position(), 0.0, 0.0) };
        let groups = colour_groups(sim.topology());
        let followers: Vec<Disc> = (first..pos.len()).map(|i| disc(i, groups[i - first])).collect();
        let caps = sim.attraction_points();
        let links =
            links(&leader, &followers, sim.topology(), &caps, |i, j| sim.link_dropped(i, j) || sim.link_dropped(j, i));
        let sonar = sonar_rays(sim, &pos, &radii, &headings);
        let driver = sim.driver();
        let ahead = driver.path().get(driver.next_waypoint()..).unwrap_or_default();
        let leader_path = if ahead.is_empty() {
            Vec::new()
        } else {
            std::iter::once(leader.center).chain(ahead.iter().copied()).collect()
        };
        Self {
            time: sim.time(),
            leader,
            leader_is_body: body,
            followers,
            links,
            sonar,
            leader_path,
            goal: sim.scenario().goal.map(|g| (g.center, g.radius)),
        }
    }
}

/// The smallest `[x0, x1, y0, y1]` (m) holding `points`, each grown by its radius.
fn bounds(points: impl IntoIterator<Item = ([f64; 2], f64)>) -> Option<[f64; 4]> {
    points.into_iter().filter(|(p, r)| p[0].is_finite() && p[1].is_finite() && r.is_finite()).fold(None, |b, (p, r)| {
        let [x0, x1, y0, y1] = b.unwrap_or([f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY]);
        Some([x0.min(p[0] - r), x1.max(p[0] + r), y0.min(p[1] - r), y1.max(p[1] + r)])
    })
}

/// The union of two optional boxes.
pub fn union(a: Option<[f64; 4]>, b: Option<[f64; 4]>) -> Option<[f64; 4]> {
    match (a, b) {
        (Some(a), Some(b)) => Some([a[0].min(b[0]), a[1].max(b[1]), a[2].min(b[2]), a[3].max(b[3])]),
        (a, b) => a.or(b),
    }
}

impl Scene {
    /// What the scene's robots and the leader's path cover, `[x0, x1, y0, y1]` (m).
    pub fn bounds(&self) -> Option<[f64; 4]> {
        let robots = self.followers.iter().chain([&self.leader]).map(|d| (d.center, d.radius));
        bounds(robots.chain(self.leader_path.iter().map(|&p| (p, 0.0))))
    }
}

/// Whether a link of these parameters acts at distance `r`.
fn active(p: &LinkParams, r: f64) -> bool {
    p.xi != 0.0 && r <= p.cutoff()
}

/// The active links of the team (`followers[k]` is robot k + 1 of `topology`). Vehicle
/// pairs come from a sweep along x no wider than the longest cutoff, so that a large team
/// with short links is drawn in near O(N). A follower tracking a logged point (`caps[k]`)
/// is linked to that point instead of its leader; a vehicle link either end `dropped` is
/// [`LinkKind::Broken`].
fn links(
    leader: &Disc,
    followers: &[Disc],
    topology: &Topology,
    caps: &[Option<[f64; 2]>],
    dropped: impl Fn(usize, usize) -> bool,
) -> Vec<Link> {
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let at = |i: usize| if i == 0 { leader.center } else { followers[i - 1].center };
    let mut out = Vec::new();
    for (k, f) in followers.iter().enumerate() {
        let (i, parent) = (k + 1, topology.parent[k + 1]);
        let linked = !topology.has_pairs() || topology.linked(i, parent);
        if let Some(&Some(cap)) = caps.get(k) {
            out.push(Link { a: cap, b: f.center, kind: LinkKind::Tracking });
        } else if linked && active(&topology.links_of(i).leader, dist(f.center, at(parent))) {
            out.push(Link { a: at(parent), b: f.center, kind: LinkKind::Leader });
        }
    }
    let reach = topology.levels.iter().map(|l| if l.vehicle.xi != 0.0 { l.vehicle.cutoff() } else { 0.0 });
    let reach = reach.fold(0.0, f64::max);
    let mut order: Vec<usize> = (0..followers.len()).collect();
    order.sort_by(|&a, &b| followers[a].center[0].total_cmp(&followers[b].center[0]));
    for (s, &a) in order.iter().enumerate() {
        for &b in &order[s + 1..] {
            let (fa, fb) = (&followers[a], &followers[b]);
            if fb.center[0] - fa.center[0] > reach {
                break;
            }
            let (i, j) = (a.min(b) + 1, a.max(b) + 1);
            let shown = topology.linked(i, j) && topology.parent[i] != j && topology.parent[j] != i;
            if shown && active(&topology.links_of(i).vehicle, dist(fa.center, fb.center)) {
                let kind = if dropped(i, j) { LinkKind::Broken } else { LinkKind::Vehicle };
                out.push(Link { a: at(i), b: at(j), kind });
            }
        }
    }
    out
}

fn sonar_rays(sim: &Simulation, pos: &[[f64; 2]], radii: &[f64], headings: &[f64]) -> Vec<[[f64; 2]; 2]> {
    let nb = sim.n_bearings();
    let readings = sim.sonar_readings();
    let bearings: Vec<f64> = sim.scenario().sonar.bearings_deg.iter().map(|b| b.to_radians()).collect();
    if nb == 0 || bearings.len() != nb {
        return Vec::new();
    }
    // Each robot's own kind: a mixed team has world-fixed and turned rings side by side.
    let kinds = sim.kinds();
    let mut out = Vec::new();
    for (b, p) in pos.iter().enumerate() {
        let turn = kinds[b] == RobotKind::Differential;
        for (k, bearing) in bearings.iter().enumerate() {
            let Some(&d) = readings.get(b * nb + k) else { continue };
            if !d.is_finite() {
                continue;
            }
            let a = bearing + if turn { headings[b] } else { 0.0 };
            let dir = [a.cos(), a.sin()];
            let from = [p[0] + radii[b] * dir[0], p[1] + radii[b] * dir[1]];
            out.push([from, [from[0] + d * dir[0], from[1] + d * dir[1]]]);
        }
    }
    out
}

/// The robots' past positions: track 0 is the leader's, track i follower i's.
///
/// A new position is kept only when it lies at least `min_spacing` metres from the last one
/// kept, which bounds memory on long runs (one pixel's worth is plenty for a figure).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tracks {
    paths: Vec<Vec<[f64; 2]>>,
    min_spacing: f64,
}

impl Tracks {
    /// Empty tracks keeping points at least `min_spacing` m apart (0: every point).
    pub fn new(min_spacing: f64) -> Self {
        Self { paths: Vec::new(), min_spacing: if min_spacing.is_finite() { min_spacing.max(0.0) } else { 0.0 } }
    }

    /// Appends the simulation's current positions.
    pub fn record(&mut self, sim: &Simulation) {
        let pos = sim.positions();
        let first = usize::from(sim.leader_is_body());
        self.push(sim.leader_position(), pos.get(first..).unwrap_or_default());
    }

    /// Appends a scene's positions.
    pub fn push_scene(&mut self, scene: &Scene) {
        let pos: Vec<[f64; 2]> = scene.followers.iter().map(|f| f.center).collect();
        self.push(scene.leader.center, &pos);
    }

    /// Appends the leader's and the followers' positions (m).
    pub fn push(&mut self, leader: [f64; 2], followers: &[[f64; 2]]) {
        if self.paths.len() < followers.len() + 1 {
            self.paths.resize(followers.len() + 1, Vec::new());
        }
        let s2 = self.min_spacing * self.min_spacing;
        for (path, &p) in self.paths.iter_mut().zip(std::iter::once(&leader).chain(followers)) {
            let far = path.last().is_none_or(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) >= s2);
            if far && p[0].is_finite() && p[1].is_finite() {
                path.push(p);
            }
        }
    }

    /// The leader's track.
    pub fn leader(&self) -> &[[f64; 2]] {
        self.paths.first().map_or(&[], Vec::as_slice)
    }

    /// Follower tracks, follower 1 first.
    pub fn followers(&self) -> &[Vec<[f64; 2]>] {
        self.paths.get(1..).unwrap_or_default()
    }

    /// What the tracks cover, `[x0, x1, y0, y1]` (m).
    pub fn bounds(&self) -> Option<[f64; 4]> {
        bounds(self.paths.iter().flatten().map(|&p| (p, 0.0)))
    }

    /// How many points each track holds: with [`Self::prefix`], the tracks as they were.
    pub fn lengths(&self) -> Vec<usize> {
        self.paths.iter().map(Vec::len).collect()
    }

    /// The tracks cut to `lengths` (from [`Self::lengths`] earlier: tracks only grow).
    pub fn prefix(&self, lengths: &[usize]) -> Self {
        let paths = self.paths.iter().zip(lengths).map(|(p, &n)| p[..n.min(p.len())].to_vec()).collect();
        Self { paths, min_spacing: self.min_spacing }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_maps_keep_unknown_cells() {
        let raw = RawGrid {
            width: 3,
            height: 1,
            resolution: 0.5,
            origin: [1.0, 2.0],
            cells: vec![Cell::Free, Cell::Occupied, Cell::Unknown],
        };
        let m = Map::from_raw(&raw);
        assert_eq!(m.cells, vec![MapCell::Free, MapCell::Occupied, MapCell::Unknown]);
        assert_eq!(m.extent(), [1.5, 0.5]);
        let g = Map::from_grid(&OccupancyGrid::from_raw(raw, true));
        assert_eq!(g.cells, vec![MapCell::Free, MapCell::Occupied, MapCell::Occupied]);
    }

    #[test]
    fn tracks_thin_out_close_points() {
        let mut t = Tracks::new(0.5);
        t.push([0.0, 0.0], &[[1.0, 1.0]]);
        t.push([0.1, 0.0], &[[1.0, 1.6]]);
        t.push([0.6, 0.0], &[[1.0, 1.7]]);
        assert_eq!(t.leader(), &[[0.0, 0.0], [0.6, 0.0]]);
        assert_eq!(t.followers()[0], vec![[1.0, 1.0], [1.0, 1.6]]);
    }

    #[test]
    fn sonar_rays_turn_with_each_differential_robot_only() {
        // Test 8 with follower 2 differential and turned by 1 rad: its rays start at bearing
        // + heading on its boundary, every other robot's at the world-fixed bearings.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis");
        let text = std::fs::read_to_string(dir.join("test08.toml")).unwrap()
            + "\n[[robots.overrides]]\nrobot = 2\nkind = \"differential\"\nheading = 1.0\n";
        let s = crate::Scenario::from_toml(&text, "test08.toml", &dir, &[]).unwrap();
        let mut sim = Simulation::new(&s).unwrap();
        sim.step();
        let scene = Scene::from_simulation(&sim);
        let (pos, radii, headings) = (sim.positions(), sim.radii(), sim.headings());
        let bearings: Vec<f64> = s.sonar.bearings_deg.iter().map(|b| b.to_radians()).collect();
        let mut turned = 0;
        for [from, _] in &scene.sonar {
            let b = (0..pos.len())
                .find(|&b| ((from[0] - pos[b][0]).hypot(from[1] - pos[b][1]) - radii[b]).abs() < 1e-9)
                .expect("a ray starts on a robot's boundary");
            let angle = (from[1] - pos[b][1]).atan2(from[0] - pos[b][0]);
            let offset = if b == 2 { headings[2] } else { 0.0 };
            let matches = bearings.iter().any(|k| {
                let d = (angle - k - offset).rem_euclid(std::f64::consts::TAU);
                d.min(std::f64::consts::TAU - d) < 1e-9
            });
            assert!(matches, "robot {b}: ray at {angle} rad");
            turned += usize::from(b == 2);
        }
        assert!(turned > 0 && scene.sonar.len() > turned, "both kinds have echoes");
    }

    #[test]
    fn links_respect_cutoffs_and_zero_gains() {
        use crate::potential::PotentialKind;
        let link = |xi: f64, d1: f64| LinkParams { kind: PotentialKind::CubicLog, xi, d0: 1.0, d1, bump: None };
        let leader = Disc::body([0.0, 0.0], 0.25, 0.0);
        let f = |x: f64| Disc::body([x, 0.0], 0.25, 0.0);
        let followers = [f(1.0), f(3.0), f(10.0)];
        let flat = Topology::flat(4, link(1.0, 5.0), link(1.0, 7.5));
        let count = |l: &[Link], kind| l.iter().filter(|k| k.kind == kind).count();
        let l = links(&leader, &followers, &flat, &[], |_, _| false);
        assert_eq!((count(&l, LinkKind::Leader), count(&l, LinkKind::Vehicle)), (2, 2));
        let none = Topology::flat(4, link(0.0, 5.0), link(0.0, 7.5));
        assert!(links(&leader, &followers, &none, &[], |_, _| false).is_empty());
        // Follower 3 tracks a logged point, whatever its distance to the leader; followers 1
        // and 2 dropped their link.
        let caps = [None, None, Some([9.0, 1.0])];
        let l = links(&leader, &followers, &flat, &caps, |i, j| (i, j) == (1, 2));
        assert_eq!((count(&l, LinkKind::Leader), count(&l, LinkKind::Tracking)), (2, 1));
        assert_eq!((count(&l, LinkKind::Vehicle), count(&l, LinkKind::Broken)), (1, 1));
        let t = l.iter().find(|k| k.kind == LinkKind::Tracking).unwrap();
        assert_eq!((t.a, t.b), ([9.0, 1.0], [10.0, 0.0]));
    }
}
