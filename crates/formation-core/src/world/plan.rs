//! Global path planning on an [`OccupancyGrid`]: A* over cells with clearance, then string
//! pulling.
//!
//! A cell is *traversable* when it is free and its centre is at least `clearance` metres from
//! every occupied cell and from the grid's edge, in the sense of
//! [`OccupancyGrid::distance_within`] (distance to the cell squares): it is blocked exactly
//! when `distance_within(centre, clearance)` is `Some(d)` with `d < clearance`. The test is
//! exact but fast: an exact Euclidean distance transform between cell centres (Felzenszwalb and
//! Huttenlocher) bounds the distance from both sides, and `distance_within` settles only the
//! cells whose bounds straddle the clearance.
//!
//! A* runs on the 8-connected traversable cells (orthogonal steps cost one cell, diagonal
//! steps √2; a diagonal step needs both cells it passes between to be traversable, so paths
//! never cut corners) with the octile heuristic. Ties between open cells of equal `f` go to
//! the smaller heuristic (the cell nearer the goal), then to the smaller row-major index, so a
//! plan depends only on its inputs.
//!
//! The cell path becomes a polyline from the start point through the centres of the
//! intermediate cells to the goal point, which string pulling then shortens: from each kept
//! point it jumps to the farthest following point such that every segment up to it is
//! acceptable, stopping at the first that is not. A segment is acceptable when every point
//! sampled along it, ends included, at most `resolution / 2` apart, lies in a free cell and
//! keeps the clearance (the same test as the cell centres), and the segment crosses no
//! occupied cell (an exact grid traversal, so no shortcut cuts through an obstacle's corner
//! between two samples). When even the next point fails
//! (the start or goal point itself can be closer to a wall than its cell's centre, and a grid
//! step can brush a corner by less than half a cell), that single step is kept: the result is
//! never worse than the grid path.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::error::WorldError;
use crate::world::distance::squared_distance_transform;
use crate::world::grid::OccupancyGrid;

/// Plans a path from `start` to `goal` (world metres) keeping `clearance` metres from
/// obstacles and the grid's edge.
///
/// Returns the waypoints after the start, which is **not included**; the last waypoint is
/// exactly `goal`. When start and goal share a cell the result is `[goal]`. See the
/// [module documentation](self) for the search and the shortening.
///
/// With `clearance == 0` every free cell is traversable and segments are only checked for
/// samples falling in occupied cells, so a shortcut may graze an obstacle's corner.
///
/// # Errors
/// [`WorldError::Geometry`] saying why: a clearance that is negative or not finite, a start or
/// goal that is not finite or lies outside the grid, a start or goal whose cell is occupied or
/// whose cell centre is closer than `clearance` to an obstacle or the edge, or no path between
/// them.
pub fn plan_path(
    grid: &OccupancyGrid,
    start: [f64; 2],
    goal: [f64; 2],
    clearance: f64,
) -> Result<Vec<[f64; 2]>, WorldError> {
    if !(clearance.is_finite() && clearance >= 0.0) {
        return Err(WorldError::Geometry(format!(
            "path planning: the clearance must be a non-negative number of metres, got {clearance}"
        )));
    }
    let map = ClearanceMap::new(grid, clearance);
    let start_cell = map.endpoint_cell("start", start)?;
    let goal_cell = map.endpoint_cell("goal", goal)?;
    if start_cell == goal_cell {
        return Ok(vec![goal]);
    }
    let traversable = map.traversable_cells();
    let search = astar(grid.width(), grid.height(), &traversable, start_cell, goal_cell);
    let cells = match search {
        Search::Found { cells, .. } => cells,
        Search::Unreachable { explored } => {
            return Err(WorldError::Geometry(format!(
                "no path from start {} to goal {} with clearance {clearance} m: the {explored} \
                 traversable cells reachable from the start do not include the goal",
                point(start),
                point(goal)
            )));
        }
    };

    let w = grid.width();
    let mut polyline = Vec::with_capacity(cells.len());
    polyline.push(start);
    for &c in &cells[1..cells.len() - 1] {
        polyline.push(grid.cell_center((c % w) as i64, (c / w) as i64));
    }
    polyline.push(goal);
    Ok(string_pull(&map, &polyline))
}

/// `(x, y)` for messages.
fn point(p: [f64; 2]) -> String {
    format!("({}, {})", p[0], p[1])
}

/// Shortens a polyline (see the module docs); the first point is left out of the result.
fn string_pull(map: &ClearanceMap<'_>, polyline: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let mut i = 0;
    while i + 1 < polyline.len() {
        let mut j = i + 1;
        while j + 1 < polyline.len() && map.segment_keeps(polyline[i], polyline[j + 1]) {
            j += 1;
        }
        out.push(polyline[j]);
        i = j;
    }
    out
}

/// The clearance test for points, backed by a distance transform.
#[derive(Debug)]
struct ClearanceMap<'a> {
    grid: &'a OccupancyGrid,
    clearance: f64,
    /// Per cell, metres from its centre to the nearest occupied cell's centre (infinite when
    /// nothing is occupied); empty when `clearance == 0`.
    centre_distance: Vec<f64>,
    /// Slack on the bounds, so that rounding never decides a case `distance_within` should.
    slack: f64,
}

impl<'a> ClearanceMap<'a> {
    fn new(grid: &'a OccupancyGrid, clearance: f64) -> Self {
        let centre_distance = if clearance > 0.0 {
            let h = grid.resolution();
            squared_distance_transform(grid.width(), grid.height(), grid.cells())
                .into_iter()
                .map(|d2| h * d2.sqrt())
                .collect()
        } else {
            Vec::new()
        };
        let slack = 1e-9 * (grid.resolution() + clearance);
        Self { grid, clearance, centre_distance, slack }
    }

    /// Whether `p` lies in a free cell and keeps the clearance from obstacles and the edge.
    fn keeps(&self, p: [f64; 2]) -> bool {
        let g = self.grid;
        let (cx, cy) = g.cell_of(p);
        if g.is_occupied(cx, cy) {
            return false;
        }
        let c = self.clearance;
        if c == 0.0 {
            return true;
        }
        let h = g.resolution();
        let o = g.origin();
        let (ox, oy) = (p[0] - o[0], p[1] - o[1]);
        // The edge distance exactly as `distance_within` computes it.
        let edge = ox.min(oy).min(g.width() as f64 * h - ox).min(g.height() as f64 * h - oy);
        if edge < c {
            return false;
        }
        let to_obstacle_centre = self.centre_distance[cy as usize * g.width() + cx as usize];
        if to_obstacle_centre.is_infinite() {
            return true;
        }
        let centre = g.cell_center(cx, cy);
        let off = (p[0] - centre[0]).hypot(p[1] - centre[1]);
        // An occupied square lies within h/√2 of its centre, and contains the disc of radius
        // h/2 around it: the gap from `p` to the nearest square is at least the first bound and
        // at most the second.
        if to_obstacle_centre - off - h * std::f64::consts::FRAC_1_SQRT_2 > c + self.slack {
            return true;
        }
        if to_obstacle_centre + off - h * 0.5 < c - self.slack {
            return false;
        }
        !matches!(g.distance_within(p, c), Some(d) if d < c)
    }

    /// Whether `a`–`b` crosses only free cells and every point sampled on it at most
    /// `resolution / 2` apart keeps the clearance.
    fn segment_keeps(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        if !self.segment_avoids_occupied(a, b) {
            return false;
        }
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let step = self.grid.resolution() * 0.5;
        let n = ((dx.hypot(dy) / step).ceil() as usize).max(1);
        (0..=n).all(|k| {
            let t = k as f64 / n as f64;
            self.keeps([a[0] + t * dx, a[1] + t * dy])
        })
    }

    /// Whether every cell the segment `a`–`b` passes through is free (Amanatides–Woo grid
    /// traversal). Passing exactly through a cell corner needs both cells beside the corner
    /// free, as diagonal grid steps do. Undecidable cases (rounding) count as blocked.
    fn segment_avoids_occupied(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let g = self.grid;
        let (mut cx, mut cy) = g.cell_of(a);
        let target = g.cell_of(b);
        if g.is_occupied(cx, cy) || g.is_occupied(target.0, target.1) {
            return false;
        }
        let h = g.resolution();
        let o = g.origin();
        let axis = |d: f64, from: f64, cell: i64, origin: f64| -> (i64, f64, f64) {
            if d > 0.0 {
                (1, (origin + (cell + 1) as f64 * h - from) / d, h / d)
            } else if d < 0.0 {
                (-1, (origin + cell as f64 * h - from) / d, -h / d)
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (sx, mut tx, dtx) = axis(b[0] - a[0], a[0], cx, o[0]);
        let (sy, mut ty, dty) = axis(b[1] - a[1], a[1], cy, o[1]);
        let steps = (target.0 - cx).unsigned_abs() + (target.1 - cy).unsigned_abs();
        let tie = 1e-12 * (dtx.min(dty).min(1.0));
        for _ in 0..steps {
            if (cx, cy) == target {
                return true;
            }
            if (tx - ty).abs() <= tie {
                if g.is_occupied(cx + sx, cy) || g.is_occupied(cx, cy + sy) {
                    return false;
                }
                cx += sx;
                cy += sy;
                tx += dtx;
                ty += dty;
            } else if tx < ty {
                cx += sx;
                tx += dtx;
            } else {
                cy += sy;
                ty += dty;
            }
            if g.is_occupied(cx, cy) {
                return false;
            }
        }
        (cx, cy) == target
    }

    /// Traversability of every cell, row-major.
    fn traversable_cells(&self) -> Vec<bool> {
        let g = self.grid;
        let mut out = Vec::with_capacity(g.width() * g.height());
        for cy in 0..g.height() as i64 {
            for cx in 0..g.width() as i64 {
                out.push(self.keeps(g.cell_center(cx, cy)));
            }
        }
        out
    }

    /// The row-major index of the cell of a start or goal point, or why it cannot be used.
    fn endpoint_cell(&self, what: &str, p: [f64; 2]) -> Result<usize, WorldError> {
        let g = self.grid;
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(WorldError::Geometry(format!("path planning: the {what} {} is not a finite point", point(p))));
        }
        let (cx, cy) = g.cell_of(p);
        if cx < 0 || cy < 0 || cx >= g.width() as i64 || cy >= g.height() as i64 {
            let (lo, hi) = (g.origin(), g.upper());
            return Err(WorldError::Geometry(format!(
                "path planning: the {what} {} is outside the map, which spans [{}, {}] × [{}, {}]",
                point(p),
                lo[0],
                hi[0],
                lo[1],
                hi[1]
            )));
        }
        if g.is_occupied(cx, cy) {
            return Err(WorldError::Geometry(format!(
                "path planning: the {what} {} is blocked: it lies in occupied cell ({cx}, {cy})",
                point(p)
            )));
        }
        let centre = g.cell_center(cx, cy);
        if !self.keeps(centre) {
            let d = g.distance_within(centre, self.clearance).unwrap_or(self.clearance);
            return Err(WorldError::Geometry(format!(
                "path planning: the {what} {} is blocked: the centre of its cell ({cx}, {cy}) is \
                 {d:.3} m from an obstacle or the map's edge, less than the clearance {} m",
                point(p),
                self.clearance
            )));
        }
        Ok(cy as usize * g.width() + cx as usize)
    }
}

/// The outcome of an A* search.
#[derive(Debug)]
enum Search {
    /// Row-major cell indices from start to goal, and the path's length in cells.
    Found {
        cells: Vec<usize>,
        #[cfg_attr(not(test), allow(dead_code, reason = "the tests check optimality with it"))]
        length: f64,
    },
    /// The goal is unreachable; `explored` cells were reachable.
    Unreachable { explored: usize },
}

/// An open cell in the A* queue: the smallest `f`, then the smallest `h`, then the smallest
/// index comes out first.
#[derive(Debug, Clone, Copy)]
struct Open {
    f: f64,
    h: f64,
    index: usize,
}

impl PartialEq for Open {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Open {}
impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // Reversed: `BinaryHeap` is a max-heap.
        other.f.total_cmp(&self.f).then_with(|| other.h.total_cmp(&self.h)).then_with(|| other.index.cmp(&self.index))
    }
}

/// A* over the traversable cells, 8-connected without corner cutting, in cell units.
fn astar(width: usize, height: usize, traversable: &[bool], start: usize, goal: usize) -> Search {
    const NONE: usize = usize::MAX;
    let sqrt2 = std::f64::consts::SQRT_2;
    let (gx, gy) = ((goal % width) as i64, (goal / width) as i64);
    let heuristic = |i: usize| {
        let dx = ((i % width) as i64 - gx).unsigned_abs() as f64;
        let dy = ((i / width) as i64 - gy).unsigned_abs() as f64;
        dx.max(dy) + (sqrt2 - 1.0) * dx.min(dy)
    };
    let free = |x: i64, y: i64| {
        x >= 0
            && y >= 0
            && (x as usize) < width
            && (y as usize) < height
            && traversable[y as usize * width + x as usize]
    };
    let n = width * height;
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![NONE; n];
    let mut closed = vec![false; n];
    let mut open = BinaryHeap::new();
    g[start] = 0.0;
    open.push(Open { f: heuristic(start), h: heuristic(start), index: start });
    let mut explored = 0;
    const STEPS: [(i64, i64, bool); 8] = [
        (1, 0, false),
        (-1, 0, false),
        (0, 1, false),
        (0, -1, false),
        (1, 1, true),
        (-1, 1, true),
        (1, -1, true),
        (-1, -1, true),
    ];
    while let Some(Open { index, .. }) = open.pop() {
        if closed[index] {
            continue;
        }
        closed[index] = true;
        explored += 1;
        if index == goal {
            let mut cells = vec![goal];
            let mut c = goal;
            while parent[c] != NONE {
                c = parent[c];
                cells.push(c);
            }
            cells.reverse();
            return Search::Found { cells, length: g[goal] };
        }
        let (x, y) = ((index % width) as i64, (index / width) as i64);
        for (dx, dy, diagonal) in STEPS {
            let (nx, ny) = (x + dx, y + dy);
            if !free(nx, ny) || (diagonal && !(free(x + dx, y) && free(x, y + dy))) {
                continue;
            }
            let next = ny as usize * width + nx as usize;
            if closed[next] {
                continue;
            }
            let cost = g[index] + if diagonal { sqrt2 } else { 1.0 };
            if cost < g[next] {
                g[next] = cost;
                parent[next] = index;
                let h = heuristic(next);
                open.push(Open { f: cost + h, h, index: next });
            }
        }
    }
    Search::Unreachable { explored }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::grid::{Cell, RawGrid};
    use crate::world::movingai::{load_movingai_map, load_movingai_scen};
    use crate::world::ros::load_ros_map;

    use crate::world::test_maps_dir as maps_dir;

    /// A deterministic pseudo-random occupancy pattern (xorshift), `density` in 0..=255.
    fn random_grid(w: usize, h: usize, density: u64, seed: u64) -> OccupancyGrid {
        let mut s = seed | 1;
        let mut g = OccupancyGrid::empty(w, h, 0.1, [-1.3, 0.7]);
        for y in 0..h {
            for x in 0..w {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                if s % 256 < density {
                    g.set_occupied(x, y, true);
                }
            }
        }
        g
    }

    /// The clearance test written directly from its definition.
    fn brute_keeps(g: &OccupancyGrid, p: [f64; 2], c: f64) -> bool {
        let (cx, cy) = g.cell_of(p);
        !g.is_occupied(cx, cy) && !matches!(g.distance_within(p, c), Some(d) if d < c)
    }

    /// Checks a plan independently: ends at the goal, and every segment, sampled finely,
    /// keeps the clearance (except the single grid steps the docs allow).
    fn check_path(g: &OccupancyGrid, start: [f64; 2], goal: [f64; 2], c: f64, path: &[[f64; 2]]) {
        assert_eq!(path.last().copied(), Some(goal));
        let mut prev = start;
        for &p in path {
            let len = (p[0] - prev[0]).hypot(p[1] - prev[1]);
            let n = (len / (g.resolution() / 8.0)).ceil().max(1.0) as usize;
            let worst = (0..=n)
                .map(|k| {
                    let t = k as f64 / n as f64;
                    let q = [prev[0] + t * (p[0] - prev[0]), prev[1] + t * (p[1] - prev[1])];
                    let (cx, cy) = g.cell_of(q);
                    assert!(!g.is_occupied(cx, cy), "segment {prev:?}-{p:?} enters an obstacle");
                    g.distance_within(q, c).unwrap_or(c)
                })
                .fold(f64::INFINITY, f64::min);
            // A long segment was checked by the planner at h/2 and must keep nearly all the
            // clearance; a one-cell grid step may lose at most a little.
            let allowed = if len <= g.resolution() * 1.5 { 0.3 * g.resolution() } else { 0.05 * g.resolution() };
            assert!(worst >= c - allowed, "segment {prev:?}-{p:?} comes {worst} m from a wall");
            prev = p;
        }
    }

    fn length(start: [f64; 2], path: &[[f64; 2]]) -> f64 {
        let mut prev = start;
        let mut total = 0.0;
        for &p in path {
            total += (p[0] - prev[0]).hypot(p[1] - prev[1]);
            prev = p;
        }
        total
    }

    #[test]
    fn clearance_test_matches_its_definition() {
        let g = random_grid(60, 45, 6, 11);
        for c in [0.0, 0.05, 0.1, 0.1 * 2f64.sqrt(), 0.15, 0.2, 0.25, 0.3, 0.55] {
            let map = ClearanceMap::new(&g, c);
            // Cell centres, then points off the centres.
            let trav = map.traversable_cells();
            for cy in 0..g.height() as i64 {
                for cx in 0..g.width() as i64 {
                    let p = g.cell_center(cx, cy);
                    assert_eq!(
                        trav[cy as usize * g.width() + cx as usize],
                        brute_keeps(&g, p, c),
                        "c {c} cell ({cx}, {cy})"
                    );
                    for off in [[0.031, -0.017], [-0.049, 0.049], [0.0, 0.05]] {
                        let q = [p[0] + off[0], p[1] + off[1]];
                        assert_eq!(map.keeps(q), brute_keeps(&g, q, c), "c {c} point {q:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn straight_line_in_open_space_is_one_waypoint() {
        let g = OccupancyGrid::empty(40, 30, 0.1, [0.0, 0.0]);
        let path = plan_path(&g, [0.55, 0.55], [3.45, 2.35], 0.3).unwrap();
        assert_eq!(path, vec![[3.45, 2.35]]);
        assert_eq!(plan_path(&g, [1.01, 1.02], [1.03, 1.04], 0.3).unwrap(), vec![[1.03, 1.04]]);
    }

    #[test]
    fn goes_through_the_gap_in_a_wall() {
        // A wall at x = 2.0..2.1 with a 1 m gap at y = 2.0..3.0.
        let mut g = OccupancyGrid::empty(50, 50, 0.1, [0.0, 0.0]);
        for y in 0..50 {
            if !(20..30).contains(&y) {
                g.set_occupied(20, y, true);
            }
        }
        let (start, goal) = ([0.75, 0.75], [4.25, 0.75]);
        for c in [0.0, 0.2, 0.4] {
            let path = plan_path(&g, start, goal, c).unwrap();
            check_path(&g, start, goal, c, &path);
            // Via the gap: some waypoint near it, and not much longer than the taut string
            // around the gap's corners.
            assert!(path.iter().any(|p| p[1] >= 2.0), "{path:?}");
            let corner = [2.05, 2.0 + c];
            let taut = length(start, &[corner, goal]);
            let got = length(start, &path);
            assert!(got >= taut - 0.2 && got <= taut + 0.3, "c {c}: {got} vs {taut}: {path:?}");
            assert!(path.len() <= 4, "c {c}: {path:?}");
        }
        // A clearance wider than half the gap closes it.
        let err = plan_path(&g, start, goal, 0.55).unwrap_err();
        assert!(err.to_string().contains("no path"), "{err}");
    }

    #[test]
    fn errors_say_why() {
        let mut g = OccupancyGrid::empty(30, 30, 0.1, [0.0, 0.0]);
        for y in 0..30 {
            g.set_occupied(15, y, true);
        }
        g.set_occupied(5, 5, true);
        let cases: &[([f64; 2], [f64; 2], f64, &str)] = &[
            ([0.55, 0.55], [0.55, 1.5], 0.2, "start (0.55, 0.55) is blocked: it lies in occupied"),
            ([0.35, 0.55], [0.55, 1.5], 0.2, "start (0.35, 0.55) is blocked: the centre"),
            ([0.05, 1.5], [0.55, 1.5], 0.2, "map's edge"),
            ([1.0, 1.5], [1.55, 2.0], 0.2, "goal (1.55, 2) is blocked"),
            ([1.0, 1.5], [5.0, 1.5], 0.2, "goal (5, 1.5) is outside the map"),
            ([-1.0, 1.5], [1.0, 1.0], 0.2, "start (-1, 1.5) is outside"),
            ([f64::NAN, 1.5], [1.0, 1.0], 0.2, "not a finite point"),
            ([1.0, 1.5], [2.5, 1.5], 0.2, "no path from start (1, 1.5) to goal (2.5, 1.5)"),
            ([1.0, 1.5], [2.5, 1.5], -0.1, "clearance"),
            ([1.0, 1.5], [2.5, 1.5], f64::NAN, "clearance"),
        ];
        for &(s, goal, c, needle) in cases {
            match plan_path(&g, s, goal, c) {
                Err(WorldError::Geometry(m)) => assert!(m.contains(needle), "{m:?} lacks {needle:?}"),
                other => panic!("{s:?} → {goal:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn grid_search_is_optimal_on_moving_ai_scenarios() {
        let dir = maps_dir().join("movingai");
        let raw = load_movingai_map(&dir.join("arena.map"), 1.0).unwrap();
        let grid = OccupancyGrid::from_raw(raw, true);
        let map = ClearanceMap::new(&grid, 0.0);
        let trav = map.traversable_cells();
        let entries = load_movingai_scen(&dir.join("arena.map.scen")).unwrap();
        assert!(!entries.is_empty());
        for e in &entries {
            let cell = |p: [f64; 2]| {
                let (x, y) = grid.cell_of(p);
                y as usize * grid.width() + x as usize
            };
            let (s, t) = (cell(e.start_world(1.0)), cell(e.goal_world(1.0)));
            match astar(grid.width(), grid.height(), &trav, s, t) {
                Search::Found { length, cells } => {
                    assert!((length - e.optimal_length).abs() < 1e-4, "{e:?}: {length}");
                    assert_eq!((cells[0], cells[cells.len() - 1]), (s, t));
                }
                Search::Unreachable { .. } => panic!("{e:?} unreachable"),
            }
        }
    }

    #[test]
    fn plans_are_deterministic_and_clear_on_a_real_map() {
        let raw = load_ros_map(&maps_dir().join("ros/willow-full.yaml")).unwrap();
        let grid = OccupancyGrid::from_raw(raw, true);
        let c = 0.3;
        // The traversable cell nearest each chosen spot (left wing, top-right corridor).
        let map = ClearanceMap::new(&grid, c);
        let trav = map.traversable_cells();
        let nearest = |p: [f64; 2]| {
            let mut best = (f64::INFINITY, [0.0, 0.0]);
            for (i, _) in trav.iter().enumerate().filter(|(_, t)| **t) {
                let q = grid.cell_center((i % grid.width()) as i64, (i / grid.width()) as i64);
                let d = (q[0] - p[0]).hypot(q[1] - p[1]);
                if d < best.0 {
                    best = (d, q);
                }
            }
            best.1
        };
        let start = nearest([5.0, 13.0]);
        let goal = nearest([50.0, 48.0]);
        let path = plan_path(&grid, start, goal, c).unwrap();
        check_path(&grid, start, goal, c, &path);
        let straight = (goal[0] - start[0]).hypot(goal[1] - start[1]);
        assert!(length(start, &path) > straight && path.len() > 2, "{path:?}");
        assert_eq!(plan_path(&grid, start, goal, c).unwrap(), path);
        // Back again: also a valid plan.
        let back = plan_path(&grid, goal, start, c).unwrap();
        check_path(&grid, goal, start, c, &back);
    }

    #[test]
    fn unknown_cells_follow_the_policy() {
        // A band of unknown cells splits the map: passable only when unknown is free.
        let (w, h) = (20, 10);
        let cells = (0..w * h).map(|i| if i % w == 10 { Cell::Unknown } else { Cell::Free }).collect();
        let raw = RawGrid { width: w, height: h, resolution: 0.1, origin: [0.0, 0.0], cells };
        let (s, t) = ([0.25, 0.55], [1.85, 0.55]);
        let open = OccupancyGrid::from_raw(raw.clone(), false);
        assert_eq!(plan_path(&open, s, t, 0.1).unwrap(), vec![t]);
        let closed = OccupancyGrid::from_raw(raw, true);
        assert!(plan_path(&closed, s, t, 0.1).is_err());
    }
}
