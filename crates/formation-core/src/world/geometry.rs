//! The obstacles of an occupancy grid as parry2d geometry: a compound of axis-aligned
//! rectangles (runs of occupied cells merged along rows, then across rows) plus four walls
//! around the grid. Used for exact shape queries (spawn checks, clearance) and as the
//! oracle of the grid ray traversal.

use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::{PointQuery, Ray, RayCast};
use parry2d_f64::shape::{Compound, SharedShape};

use super::grid::OccupancyGrid;

/// The obstacle geometry of one grid, in world coordinates.
#[derive(Clone)]
pub struct ObstacleShapes {
    compound: Compound,
    rects: usize,
}

impl std::fmt::Debug for ObstacleShapes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObstacleShapes").field("rects", &self.rects).finish()
    }
}

impl ObstacleShapes {
    /// Builds the compound of `grid`'s occupied cells and its boundary walls.
    pub fn new(grid: &OccupancyGrid) -> Self {
        let (w, h, res) = (grid.width(), grid.height(), grid.resolution());
        let [x0, y0] = grid.origin();
        // Row runs [start, end) of occupied cells, merged with the identical run of the row
        // below when there is one: rect = (cx0, cx1, cy0, cy1).
        let mut open: Vec<(usize, usize, usize, usize)> = Vec::new();
        let mut done: Vec<(usize, usize, usize, usize)> = Vec::new();
        for cy in 0..h {
            let mut runs = Vec::new();
            let mut cx = 0;
            while cx < w {
                if grid.is_occupied(cx as i64, cy as i64) {
                    let start = cx;
                    while cx < w && grid.is_occupied(cx as i64, cy as i64) {
                        cx += 1;
                    }
                    runs.push((start, cx));
                } else {
                    cx += 1;
                }
            }
            let mut next = Vec::with_capacity(runs.len());
            for (a, b) in runs {
                if let Some(i) = open.iter().position(|r| r.0 == a && r.1 == b) {
                    let mut r = open.swap_remove(i);
                    r.3 = cy + 1;
                    next.push(r);
                } else {
                    next.push((a, b, cy, cy + 1));
                }
            }
            done.append(&mut open);
            open = next;
        }
        done.append(&mut open);
        let rect = |xa: f64, xb: f64, ya: f64, yb: f64| {
            (
                Pose::from_translation(Vector::new(0.5 * (xa + xb), 0.5 * (ya + yb))),
                SharedShape::cuboid(0.5 * (xb - xa), 0.5 * (yb - ya)),
            )
        };
        let mut shapes: Vec<_> = done
            .iter()
            .map(|&(a, b, c, d)| {
                rect(x0 + a as f64 * res, x0 + b as f64 * res, y0 + c as f64 * res, y0 + d as f64 * res)
            })
            .collect();
        let rects = shapes.len();
        // The world is bounded: walls one grid-size thick around it.
        let [x1, y1] = grid.upper();
        let t = (x1 - x0).max(y1 - y0);
        shapes.push(rect(x0 - t, x1 + t, y0 - t, y0));
        shapes.push(rect(x0 - t, x1 + t, y1, y1 + t));
        shapes.push(rect(x0 - t, x0, y0, y1));
        shapes.push(rect(x1, x1 + t, y0, y1));
        Self { compound: Compound::new(shapes), rects }
    }

    /// Number of merged obstacle rectangles (walls excluded).
    pub fn rect_count(&self) -> usize {
        self.rects
    }

    /// Ray cast: distance to the first obstacle along unit `dir` within `max`, 0 from inside.
    pub fn cast(&self, origin: [f64; 2], dir: [f64; 2], max: f64) -> Option<f64> {
        let ray = Ray::new(Vector::new(origin[0], origin[1]), Vector::new(dir[0], dir[1]));
        self.compound.cast_ray(&Pose::identity(), &ray, max, true)
    }

    /// Distance from `p` to the nearest obstacle (0 inside one).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.compound.distance_to_point(&Pose::identity(), Vector::new(p[0], p[1]), true)
    }
}
