//! Bitmap worlds (thesis 4.1, 4.3): black pixels are obstacles, white free, a red pixel
//! the leader, green pixels followers, and further colours groups (Test 6).
//!
//! A pixel takes the nearest palette colour whose every channel is within the tolerance
//! ([`Palette::tolerance`], default [`TOLERANCE`]), so that images saved by editors that nudge
//! colours still load. Anything else is an error naming the pixel, unless the palette has a
//! [`Palette::threshold`]: then it is an obstacle when its luminance is below the threshold
//! and free otherwise (grey or anti-aliased maps). Alpha is ignored. Robots stand on free
//! space. Pixel `(x, y)` counts from the top-left; its world centre is
//! `((x + ½) h, (H − y − ½) h)` (y up).

use std::path::Path;

use super::grid::{Cell, RawGrid};
use crate::error::WorldError;

/// How far (per 8-bit channel) a pixel may be from a palette colour, by default.
pub const TOLERANCE: u8 = 10;

/// How pixels map to the palette (`world.palette_tolerance`, `world.threshold`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Palette {
    /// The largest per-channel difference from a palette colour that still matches it.
    pub tolerance: u8,
    /// Pixels that match no palette colour: obstacle below this luminance (0–255,
    /// `(299 R + 587 G + 114 B) / 1000`), free at or above it; `None`: an error.
    pub threshold: Option<u8>,
}

impl Default for Palette {
    fn default() -> Self {
        Self { tolerance: TOLERANCE, threshold: None }
    }
}

/// What a pixel stands for.
enum Pixel {
    Obstacle,
    Free,
    Robot(Role),
}

impl Palette {
    /// The nearest palette colour within the tolerance, else the threshold's reading.
    fn classify(&self, p: [u8; 3]) -> Option<Pixel> {
        let named = [([0, 0, 0], Pixel::Obstacle), ([255, 255, 255], Pixel::Free)].into_iter();
        let robots = [([255, 0, 0], Role::Leader), ([0, 255, 0], Role::Follower)].into_iter();
        let groups = GROUP_COLOURS.iter().enumerate().map(|(g, (_, c))| (*c, Role::Group(g as u8)));
        let candidates = named.chain(robots.chain(groups).map(|(c, r)| (c, Pixel::Robot(r))));
        let within = |c: [u8; 3]| p.iter().zip(c).all(|(&a, b)| a.abs_diff(b) <= self.tolerance);
        let distance = |c: [u8; 3]| p.iter().zip(c).map(|(&a, b)| u32::from(a.abs_diff(b)).pow(2)).sum::<u32>();
        // The first of equally near colours wins (palette order), so the choice is fixed.
        let nearest = candidates.filter(|(c, _)| within(*c)).min_by_key(|(c, _)| distance(*c));
        nearest.map(|(_, px)| px).or_else(|| {
            self.threshold.map(|t| {
                let luma = (299 * u32::from(p[0]) + 587 * u32::from(p[1]) + 114 * u32::from(p[2])) / 1000;
                if luma < u32::from(t) { Pixel::Obstacle } else { Pixel::Free }
            })
        })
    }
}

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

/// Loads a PNG, BMP or PPM/PGM bitmap at `resolution` metres per pixel.
pub fn load_bitmap(path: &Path, resolution: f64, palette: &Palette) -> Result<Bitmap, WorldError> {
    let bytes = crate::input::read(path).map_err(|source| WorldError::Io { path: path.into(), source })?;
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
            let role = match palette.classify(p) {
                Some(Pixel::Obstacle) => {
                    *cell = Cell::Occupied;
                    continue;
                }
                Some(Pixel::Free) => continue,
                Some(Pixel::Robot(role)) => role,
                None => {
                    return Err(WorldError::Pixel {
                        path: path.into(),
                        x,
                        y,
                        message: format!(
                            "colour ({}, {}, {}) is not in the palette (black, white, red, green, blue, yellow, cyan, \
                             magenta, orange) within {} a channel; raise `world.palette_tolerance` or set \
                             `world.threshold` for a grey or anti-aliased map",
                            p[0], p[1], p[2], palette.tolerance
                        ),
                    });
                }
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
        let b = load_bitmap(&path, 0.5, &Palette::default()).unwrap();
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
        let e = load_bitmap(&path, 0.1, &Palette::default()).unwrap_err().to_string();
        assert!(e.contains("pixel (3, 1)") && e.contains("(128, 128, 128)") && e.contains("world.threshold"), "{e}");
        let path = write_png("two", 5, 5, |x, _| if x < 2 { [255, 0, 0] } else { [255; 3] });
        assert!(load_bitmap(&path, 0.1, &Palette::default()).unwrap_err().to_string().contains("second red"));
    }

    /// An anti-aliased edge: greys between black and white, and a reddish leader pixel.
    #[test]
    fn tolerance_and_threshold_read_grey_maps() {
        let path =
            write_png("aa", 6, 1, |x, _| [[0; 3], [60; 3], [128; 3], [200; 3], [230, 20, 25], [255; 3]][x as usize]);
        let strict = load_bitmap(&path, 0.1, &Palette::default()).unwrap_err().to_string();
        assert!(strict.contains("pixel (1, 0)"), "{strict}");
        // Within 60 a channel: (60,60,60) is black, (230,20,25) red; 128 and 200 still fail.
        let wide = Palette { tolerance: 60, threshold: None };
        assert!(load_bitmap(&path, 0.1, &wide).unwrap_err().to_string().contains("pixel (2, 0)"));
        let grey = Palette { tolerance: 30, threshold: Some(128) };
        let b = load_bitmap(&path, 0.1, &grey).unwrap();
        let occupied: Vec<bool> = b.grid.cells.iter().map(|&c| c == Cell::Occupied).collect();
        // 0 and 60 are dark; 128 is at the threshold, so free; the reddish pixel is the leader.
        assert_eq!(occupied, [true, true, false, false, false, false]);
        assert_eq!(b.spawns.iter().map(|s| (s.role, s.pixel)).collect::<Vec<_>>(), [(Role::Leader, (4, 0))]);
    }
}
