//! Worlds: the occupancy grid, its loaders and the geometry queries on it.

pub mod bitmap;
pub mod distance;
pub mod geometry;
pub mod grid;
pub mod movingai;
pub mod placement;
pub mod plan;
pub mod raycast;
pub mod ros;

use std::path::Path;

pub use bitmap::{Palette, Role, Spawn};
pub use geometry::ObstacleShapes;
pub use grid::{Cell, CellCounts, OccupancyGrid, RawGrid};
pub use raycast::Caster;

use crate::error::WorldError;

/// Most cells a world's grid may have: a bound on what a scenario's numbers can ask the
/// rasteriser for (a sphere world's radius over its resolution): 128 Mi cells, about 2 GB
/// with the layers built on the grid (distances, shapes).
pub const MAX_GRID_CELLS: usize = 1 << 27;

/// A loaded world: the grid, its parry geometry, and the robots its pixels place.
#[derive(Debug, Clone)]
pub struct World {
    /// The occupancy grid (unknown policy applied).
    pub grid: OccupancyGrid,
    /// The same obstacles as parry shapes.
    pub shapes: ObstacleShapes,
    /// Robots placed by coloured pixels (bitmaps only), row-major from the top-left.
    pub spawns: Vec<Spawn>,
    /// The discs of a sphere world, for navigation functions.
    pub sphere: Option<crate::navigation::SphereWorld>,
}

impl World {
    /// Loads a map file, choosing the format by its extension: `.png`, `.bmp`, `.ppm` are
    /// palette bitmaps at `resolution` m/pixel; `.yaml`/`.yml` a ROS map_server map (which
    /// carries its own resolution and origin); `.map` a Moving AI grid at `resolution`.
    pub fn load(path: &Path, resolution: f64, unknown_is_obstacle: bool) -> Result<Self, WorldError> {
        Self::load_with(path, resolution, unknown_is_obstacle, &Palette::default())
    }

    /// [`Self::load`] with a bitmap's [`Palette`] (tolerance and grey threshold).
    pub fn load_with(
        path: &Path,
        resolution: f64,
        unknown_is_obstacle: bool,
        palette: &Palette,
    ) -> Result<Self, WorldError> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let (raw, spawns) = match ext.as_str() {
            "png" | "bmp" | "ppm" => {
                let b = bitmap::load_bitmap(path, resolution, palette)?;
                (b.grid, b.spawns)
            }
            "yaml" | "yml" => (ros::load_ros_map(path)?, Vec::new()),
            "map" => (movingai::load_movingai_map(path, resolution)?, Vec::new()),
            _ => {
                return Err(WorldError::Format {
                    path: path.into(),
                    line: None,
                    message: format!("unknown map format `.{ext}` (expected .png, .bmp, .ppm, .yaml or .map)"),
                });
            }
        };
        Ok(Self::from_grid(OccupancyGrid::from_raw(raw, unknown_is_obstacle), spawns))
    }

    /// A sphere world (Appendix A) rasterised at `resolution` m per cell: a grid over the
    /// boundary disc's bounding square whose cells are occupied when their centre lies
    /// outside the boundary or inside an obstacle disc, so that the sonar sees the discs.
    pub fn sphere(sphere: crate::navigation::SphereWorld, resolution: f64) -> Self {
        let b = sphere.boundary;
        let origin = [b.center[0] - b.radius, b.center[1] - b.radius];
        let n = ((2.0 * b.radius / resolution).ceil() as usize).max(1);
        let mut cells = Vec::with_capacity(n * n);
        for cy in 0..n {
            for cx in 0..n {
                let p = [origin[0] + (cx as f64 + 0.5) * resolution, origin[1] + (cy as f64 + 0.5) * resolution];
                let inside = |d: &crate::navigation::Disc| (p[0] - d.center[0]).hypot(p[1] - d.center[1]) < d.radius;
                let blocked = !inside(&b) || sphere.obstacles.iter().any(inside);
                cells.push(if blocked { Cell::Occupied } else { Cell::Free });
            }
        }
        let raw = RawGrid { width: n, height: n, resolution, origin, cells };
        let mut world = Self::from_grid(OccupancyGrid::from_raw(raw, true), Vec::new());
        world.sphere = Some(sphere);
        world
    }

    /// A world around an existing grid.
    pub fn from_grid(grid: OccupancyGrid, spawns: Vec<Spawn>) -> Self {
        let shapes = ObstacleShapes::new(&grid);
        Self { grid, shapes, spawns, sphere: None }
    }

    /// Exact distance (m) from `p` to the nearest obstacle or world edge (0 inside one).
    pub fn clearance(&self, p: [f64; 2]) -> f64 {
        self.shapes.distance(p)
    }
}

/// A scratch folder for loader tests, unique in the process, removed on drop (tests only).
#[cfg(test)]
pub(crate) struct Scratch(pub std::path::PathBuf);

#[cfg(test)]
impl Scratch {
    pub fn new(name: &str) -> Self {
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("formation-world-{}-{k}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    pub fn write(&self, name: &str, content: impl AsRef<[u8]>) -> std::path::PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, content).unwrap();
        p
    }
}

#[cfg(test)]
impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The real maps bundled under `worlds/maps/` (tests only).
#[cfg(test)]
pub(crate) fn test_maps_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/maps")
}
