//! Bitmap worlds (thesis 4.1, 4.3): black pixels are obstacles, white free, a red pixel
//! the leader, green pixels followers, and further colours groups (Test 6).
//!
//! Colours match the palette when every channel is within [`TOLERANCE`] of it, so that
//! images saved by editors that nudge colours still load; anything else is an error naming
//! the pixel. Alpha is ignored. Robots stand on free space. Pixel `(x, y)` counts from the
//! top-left; its world centre is `((x + ½) h, (H − y − ½) h)` (y up).

use std::path::Path;

use super::grid::{Cell, RawGrid};
use crate::error::WorldError;

/// How far (per 8-bit channel) a pixel may be from a palette colour.
pub const TOLERANCE: u8 = 10;

/// The group colours of hierarchical worlds, in palette order.
pub const GROUP_COLOURS: [(&str, [u8; 3]); 5] = [
    ("blue", [0, 0, 255]),
    ("yellow", [255, 255, 0]),
    ("cyan", [0, 255, 255]),
    ("magenta", [255, 0, 255]),
    ("orange", [255, 128, 0]),
];

/// What a robot pixel stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The red pixel.
    Leader,
    /// A green pixel.
    Follower,
    /// A pixel of group colour `GROUP_COLOURS[i]`.
    Group(u8),
}

/// A robot placed by a map pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spawn {
    /// Its role.
    pub role: Role,
    /// The pixel (column, row from the top).
    pub pixel: (u32, u32),
    /// The pixel's centre in world metres.
    pub position: [f64; 2],
}

/// A loaded bitmap: the grid and the robots its pixels place, in row-major order.
#[derive(Debug, Clone)]
pub struct Bitmap {
    /// Cells, row 0 at the bottom.
    pub grid: RawGrid,
    /// Robot pixels, row-major from the top-left.
    pub spawns: Vec<Spawn>,
}

fn near(p: [u8; 3], c: [u8; 3]) -> bool {
    p.iter().zip(c).all(|(&a, b)| a.abs_diff(b) <= TOLERANCE)
}

/// Loads a PNG, BMP or PPM/PGM bitmap at `resolution` metres per pixel.
pub fn load_bitmap(path: &Path, resolution: f64) -> Result<Bitmap, WorldError> {
    let bytes = std::fs::read(path).map_err(|source| WorldError::Io { path: path.into(), source })?;
    let img = image::load_from_memory(&bytes)
        .map_err(|e| WorldError::Format {
            path: path.into(),
            line: None,
            message: format!("not a readable image: {e}"),
        })?
        .to_rgb8();
    let (w, h) = img.dimensions();
    if w == 0 || h == 0 {
        return Err(WorldError::Format { path: path.into(), line: None, message: "the image is empty".into() });
    }
    let mut cells = vec![Cell::Free; (w * h) as usize];
    let mut spawns = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let p = img.get_pixel(x, y).0;
            let cell = &mut cells[((h - 1 - y) * w + x) as usize];
            let role = if near(p, [0, 0, 0]) {
                *cell = Cell::Occupied;
                continue;
            } else if near(p, [255, 255, 255]) {
                continue;
            } else if near(p, [255, 0, 0]) {
                Role::Leader
            } else if near(p, [0, 255, 0]) {
                Role::Follower
            } else if let Some(g) = GROUP_COLOURS.iter().position(|(_, c)| near(p, *c)) {
                Role::Group(g as u8)
            } else {
                return Err(WorldError::Pixel {
                    path: path.into(),
                    x,
                    y,
                    message: format!(
                        "colour ({}, {}, {}) is not in the palette (black, white, red, green, blue, yellow, cyan, magenta, orange)",
                        p[0], p[1], p[2]
                    ),
                });
            };
            if role == Role::Leader && spawns.iter().any(|s: &Spawn| s.role == Role::Leader) {
                return Err(WorldError::Pixel {
                    path: path.into(),
                    x,
                    y,
                    message: "a second red (leader) pixel; a world has one leader".into(),
                });
            }
            let position = [(x as f64 + 0.5) * resolution, ((h - y) as f64 - 0.5) * resolution];
            spawns.push(Spawn { role, pixel: (x, y), position });
        }
    }
    Ok(Bitmap {
        grid: RawGrid { width: w as usize, height: h as usize, resolution, origin: [0.0, 0.0], cells },
        spawns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_png(name: &str, w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> std::path::PathBuf {
        let path = std::env::temp_dir().join(format!("formation-bitmap-{}-{name}.png", std::process::id()));
        let img = image::RgbImage::from_fn(w, h, |x, y| image::Rgb(f(x, y)));
        img.save(&path).unwrap();
        path
    }

    #[test]
    fn palette_rows_and_positions() {
        let path = write_png("ok", 4, 3, |x, y| match (x, y) {
            (0, 0) => [0, 0, 0],
            (1, 1) => [255, 0, 0],
            (3, 2) => [2, 250, 5],
            (2, 2) => [0, 0, 255],
            _ => [255, 255, 255],
        });
        let b = load_bitmap(&path, 0.5).unwrap();
        // The top-left pixel is the first cell of the top row (row 2 from the bottom).
        assert_eq!(b.grid.cells[2 * 4], Cell::Occupied);
        assert_eq!(b.grid.cells.iter().filter(|&&c| c == Cell::Occupied).count(), 1);
        let roles: Vec<_> = b.spawns.iter().map(|s| (s.role, s.pixel)).collect();
        assert_eq!(roles, vec![(Role::Leader, (1, 1)), (Role::Group(0), (2, 2)), (Role::Follower, (3, 2))]);
        assert_eq!(b.spawns[0].position, [0.75, 0.75]);
        assert_eq!(b.spawns[2].position, [1.75, 0.25]);
    }

    #[test]
    fn foreign_colour_names_the_pixel() {
        let path = write_png("bad", 5, 5, |x, y| if (x, y) == (3, 1) { [128, 128, 128] } else { [255; 3] });
        let e = load_bitmap(&path, 0.1).unwrap_err().to_string();
        assert!(e.contains("pixel (3, 1)") && e.contains("(128, 128, 128)"), "{e}");
        let path = write_png("two", 5, 5, |x, _| if x < 2 { [255, 0, 0] } else { [255; 3] });
        assert!(load_bitmap(&path, 0.1).unwrap_err().to_string().contains("second red"));
    }
}
