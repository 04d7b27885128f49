//! Figure layout: the map scaled to the requested width, the run drawn over it, and a legend
//! strip below with the time and a scale bar in metres.

use image::{Rgb, RgbImage};

use super::canvas::Canvas;
use super::error::RenderError;
use super::font;
use super::palette as pal;
use super::scene::{LinkKind, Map, MapCell, Scene, Tracks};
use crate::Simulation;

/// What a figure shows and how large it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// Image width (px), clamped to 16..=16384; the height follows from the map's aspect
    /// ratio (plus the legend strip). Default 800.
    pub width: u32,
    /// Past positions as polylines (the thesis' Figure 5.4). Default on.
    pub tracks: bool,
    /// Active links: vehicle–vehicle blue, vehicle–leader red. Default on.
    pub links: bool,
    /// Sonar rays to their echoes. Default on.
    pub sonar: bool,
    /// The leader's remaining waypoint path, dashed. Default on.
    pub leader_path: bool,
    /// The goal disc's outline, and its legend entry. Default on.
    pub goal: bool,
    /// Unknown cells grey (otherwise as free space). Default on.
    pub unknown_grey: bool,
    /// The legend strip: items, time, scale bar. Default on.
    pub legend: bool,
    /// Legend entries for the track log's links: a follower's link to the logged point it
    /// tracks, and vehicle links dropped by link breaking (drawn whenever a scene has them).
    /// Default off.
    pub tracking: bool,
}

impl Default for Frame {
    fn default() -> Self {
        Self {
            width: 800,
            tracks: true,
            links: true,
            sonar: true,
            leader_path: true,
            goal: true,
            unknown_grey: true,
            legend: true,
            tracking: false,
        }
    }
}

impl Frame {
    /// Default options at `width` px.
    pub fn with_width(width: u32) -> Self {
        Self { width, ..Self::default() }
    }
}

/// Smallest and largest image width (px).
const WIDTH_RANGE: (u32, u32) = (16, 16384);

/// Draws scenes over one map at one size; the map is rasterised once.
#[derive(Debug, Clone)]
pub struct Renderer {
    frame: Frame,
    background: RgbImage,
    /// Pixels per metre.
    scale: f64,
    origin: [f64; 2],
    map_height: u32,
    legend: Option<Legend>,
}

/// Where the legend strip's parts go, laid out once for the image width: the scale bar at
/// the right of the first row, the time and the items flowing left to right over as many
/// rows as they need.
#[derive(Debug, Clone)]
struct Legend {
    /// Font pixel size (px).
    font_scale: u32,
    /// Row height (px).
    row_height: u32,
    /// The scale bar: length (m), left end and right end (px), its label and where it goes.
    bar: Option<(f64, i64, i64, String, i64)>,
    /// Items: row, x (px), and what goes there.
    items: Vec<(u32, i64, Entry)>,
}

/// A legend item: a name and its swatch, or `None` for the time.
type Entry = Option<(&'static str, Swatch)>;

/// Characters reserved for the time, `t = 9999.9 s`.
const TIME_CHARS: u32 = 12;

impl Legend {
    fn layout(frame: &Frame, scale: f64, extent_x: f64) -> (Self, u32) {
        let fs = (frame.width / 400).max(1);
        let width = i64::from(frame.width);
        let ch = i64::from(font::ADVANCE * fs);
        let (gap, swatch) = (ch * 2, ch * 2);
        let row_height = (font::HEIGHT + 6) * fs;

        let metres = nice_length(extent_x / 5.0);
        let label = format!("{} m", trim_number(metres));
        let bar_px = (metres * scale).round() as i64;
        let label_w = i64::from(font::text_width(&label) * fs);
        let label_x = width - gap / 2 - label_w;
        let bar_x1 = label_x - ch;
        let bar_x0 = bar_x1 - bar_px;
        let bar = (bar_x0 > width / 3).then_some((metres, bar_x0, bar_x1, label, label_x));
        let first_limit = bar.as_ref().map_or(width, |b| b.1 - gap);

        let mut entries: Vec<Entry> = vec![
            None,
            Some(("leader", Swatch::Disc(pal::LEADER, pal::LEADER_EDGE))),
            Some(("follower", Swatch::Disc(pal::FOLLOWER, pal::FOLLOWER_EDGE))),
        ];
        if frame.links {
            entries.push(Some(("link", Swatch::Line(pal::LINK))));
            entries.push(Some(("leader link", Swatch::Line(pal::LEADER_LINK))));
            if frame.tracking {
                entries.push(Some(("tracking link", Swatch::Line(pal::TRACKING_LINK))));
                entries.push(Some(("broken link", Swatch::Dashed(pal::BROKEN_LINK))));
            }
        }
        if frame.tracks {
            entries.push(Some(("track", Swatch::Line(pal::FOLLOWER_TRACK))));
            entries.push(Some(("leader track", Swatch::Line(pal::LEADER_TRACK))));
        }
        if frame.goal {
            entries.push(Some(("goal", Swatch::Line(pal::GOAL))));
        }
        if frame.sonar {
            entries.push(Some(("sonar", Swatch::Line(pal::SONAR))));
        }
        let (mut row, mut x) = (0u32, gap / 2);
        let mut items = Vec::new();
        for e in entries {
            let w = match e {
                None => i64::from(TIME_CHARS * font::ADVANCE * fs),
                Some((name, _)) => swatch + ch + i64::from(font::text_width(name) * fs),
            };
            let limit = if row == 0 { first_limit } else { width };
            if x + w > limit && x > gap / 2 {
                row += 1;
                x = gap / 2;
            }
            items.push((row, x, e));
            x += w + gap;
        }
        let strip = (row + 1) * row_height + 2;
        (Self { font_scale: fs, row_height, bar, items }, strip)
    }
}

impl Renderer {
    /// Prepares figures of `map` with options `frame`.
    pub fn new(map: &Map, frame: &Frame) -> Self {
        let width = frame.width.clamp(WIDTH_RANGE.0, WIDTH_RANGE.1);
        let frame = Frame { width, ..*frame };
        let extent = map.extent();
        let ok = extent[0] > 0.0 && extent[1] > 0.0 && extent.iter().all(|e| e.is_finite());
        let extent = if ok { extent } else { [1.0, 1.0] };
        let scale = f64::from(width) / extent[0];
        let map_height = ((extent[1] * scale).round() as u32).clamp(1, WIDTH_RANGE.1);
        let (legend, strip) = if frame.legend {
            let (l, strip) = Legend::layout(&frame, scale, extent[0]);
            (Some(l), strip)
        } else {
            (None, 0)
        };
        let mut background = RgbImage::from_pixel(width, map_height + strip, Rgb(pal::PANEL));
        raster_map(&mut background, map, scale, map_height, frame.unknown_grey);
        if frame.legend {
            Canvas::new(&mut background).fill_rect(
                0,
                i64::from(map_height),
                i64::from(width),
                i64::from(map_height) + 1,
                pal::RULE,
            );
        }
        Self { frame, background, scale, origin: map.origin, map_height, legend }
    }

    /// Image size (px).
    pub fn size(&self) -> (u32, u32) {
        self.background.dimensions()
    }

    /// Pixel position of world point `p` (m).
    pub fn to_pixel(&self, p: [f64; 2]) -> [f64; 2] {
        [(p[0] - self.origin[0]) * self.scale, f64::from(self.map_height) - (p[1] - self.origin[1]) * self.scale]
    }

    /// Line width (px) for links and tracks.
    fn line_width(&self) -> u32 {
        (self.frame.width / 600).max(1)
    }

    /// Draws `scene` with `tracks` over the map.
    pub fn draw(&self, scene: &Scene, tracks: &Tracks) -> RgbImage {
        let mut img = self.background.clone();
        let lw = self.line_width();
        {
            let mut c = Canvas::new(&mut img);
            if self.frame.goal
                && let Some((center, r)) = scene.goal
            {
                let p = self.to_pixel(center);
                let rp = r * self.scale;
                c.annulus(p[0], p[1], rp - f64::from(lw), rp, pal::GOAL);
            }
            if self.frame.leader_path {
                for w in scene.leader_path.windows(2) {
                    c.dashed(self.to_pixel(w[0]), self.to_pixel(w[1]), lw, Some((6 * lw, 4 * lw)), pal::PATH);
                }
            }
            if self.frame.tracks {
                for t in tracks.followers() {
                    self.polyline(&mut c, t, lw, pal::FOLLOWER_TRACK);
                }
                self.polyline(&mut c, tracks.leader(), lw, pal::LEADER_TRACK);
            }
            if self.frame.sonar {
                for ray in &scene.sonar {
                    let (a, b) = (self.to_pixel(ray[0]), self.to_pixel(ray[1]));
                    c.line(a, b, 1, pal::SONAR);
                    c.disc(b[0], b[1], 1.5 * f64::from(lw), pal::SONAR);
                }
            }
            if self.frame.links {
                // Vehicle links first, so that the leader's links stay visible on top.
                for (kind, colour) in [
                    (LinkKind::Vehicle, pal::LINK),
                    (LinkKind::Broken, pal::BROKEN_LINK),
                    (LinkKind::Leader, pal::LEADER_LINK),
                    (LinkKind::Tracking, pal::TRACKING_LINK),
                ] {
                    let dash = (kind == LinkKind::Broken).then_some((4 * lw, 3 * lw));
                    for l in scene.links.iter().filter(|l| l.kind == kind) {
                        c.dashed(self.to_pixel(l.a), self.to_pixel(l.b), lw, dash, colour);
                    }
                }
            }
            for f in &scene.followers {
                self.robot(&mut c, f.center, f.radius, pal::FOLLOWER, pal::FOLLOWER_EDGE);
            }
            if scene.leader_is_body {
                self.robot(&mut c, scene.leader.center, scene.leader.radius, pal::LEADER, pal::LEADER_EDGE);
            } else {
                // A virtual leader: a cross, no body.
                let p = self.to_pixel(scene.leader.center);
                let r = 4.0 * f64::from(lw) + 2.0;
                c.line([p[0] - r, p[1] - r], [p[0] + r, p[1] + r], lw + 1, pal::LEADER);
                c.line([p[0] - r, p[1] + r], [p[0] + r, p[1] - r], lw + 1, pal::LEADER);
            }
        }
        if let Some(legend) = &self.legend {
            self.legend(&mut img, legend, scene);
        }
        img
    }

    fn polyline(&self, c: &mut Canvas<'_>, points: &[[f64; 2]], lw: u32, colour: [u8; 3]) {
        for w in points.windows(2) {
            c.line(self.to_pixel(w[0]), self.to_pixel(w[1]), lw, colour);
        }
    }

    fn robot(&self, c: &mut Canvas<'_>, center: [f64; 2], radius: f64, fill: [u8; 3], edge: [u8; 3]) {
        let p = self.to_pixel(center);
        let r = (radius * self.scale).max(2.5);
        c.disc(p[0], p[1], r, edge);
        if r > 3.0 {
            c.disc(p[0], p[1], r - (r / 5.0).clamp(1.0, 3.0), fill);
        }
    }

    /// The legend strip: the time, swatches and names, a scale bar.
    fn legend(&self, img: &mut RgbImage, legend: &Legend, scene: &Scene) {
        let fs = legend.font_scale;
        let text_h = i64::from(font::HEIGHT * fs);
        let lw = i64::from(self.line_width() + 1);
        let ch = i64::from(font::ADVANCE * fs);
        let row_top =
            |row: u32| i64::from(self.map_height) + 1 + i64::from(row * legend.row_height) + 3 * i64::from(fs);
        let mut c = Canvas::new(img);
        if let Some((_, x0, x1, label, label_x)) = &legend.bar {
            let top = row_top(0);
            let y = top + text_h / 2 - lw / 2;
            c.fill_rect(*x0, y, *x1, y + lw, pal::TEXT);
            for x in [*x0, *x1 - lw] {
                c.fill_rect(x, top, x + lw, top + text_h, pal::TEXT);
            }
            c.text(*label_x, top, label, fs, pal::TEXT);
        }
        for &(row, x, item) in &legend.items {
            let top = row_top(row);
            let mid = top as f64 + text_h as f64 / 2.0;
            let Some((name, swatch)) = item else {
                c.text(x, top, &format!("t = {:.1} s", scene.time), fs, pal::TEXT);
                continue;
            };
            match swatch {
                Swatch::Disc(fill, edge) => {
                    let r = text_h as f64 / 2.0;
                    let cx = (x + ch) as f64;
                    c.disc(cx, mid, r, edge);
                    c.disc(cx, mid, r - (r / 5.0).clamp(1.0, 3.0), fill);
                }
                Swatch::Line(colour) => c.line([x as f64, mid], [(x + 2 * ch) as f64, mid], lw as u32, colour),
                Swatch::Dashed(colour) => {
                    let (a, b) = ([x as f64, mid], [(x + 2 * ch) as f64, mid]);
                    let dash = (2 * lw as u32 + 1, lw as u32 + 1);
                    c.dashed(a, b, lw as u32, Some(dash), colour);
                }
            }
            c.text(x + 3 * ch, top, name, fs, pal::TEXT);
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Swatch {
    Disc([u8; 3], [u8; 3]),
    Line([u8; 3]),
    Dashed([u8; 3]),
}

/// Paints the map area: obstacles win over unknown, unknown over free, so thin walls stay
/// visible when a pixel covers several cells.
fn raster_map(img: &mut RgbImage, map: &Map, scale: f64, map_height: u32, unknown_grey: bool) {
    let width = img.width();
    if map.width == 0 || map.height == 0 || map.cells.len() != map.width * map.height {
        for y in 0..map_height {
            for x in 0..width {
                img.put_pixel(x, y, Rgb(pal::FREE));
            }
        }
        return;
    }
    let cells_per_px = 1.0 / (scale * map.resolution);
    // Column range of cells under each pixel column, computed once.
    let span = |i: u32, n: usize| -> (usize, usize) {
        let a = (f64::from(i) * cells_per_px).floor().max(0.0) as usize;
        let b = ((f64::from(i + 1) * cells_per_px).ceil() as usize).max(a + 1);
        (a.min(n - 1), b.min(n))
    };
    let cols: Vec<(usize, usize)> = (0..width).map(|i| span(i, map.width)).collect();
    for j in 0..map_height {
        // Pixel row j counts from the top; map rows from the bottom.
        let (r0, r1) = span(map_height - 1 - j, map.height);
        for (i, &(c0, c1)) in cols.iter().enumerate() {
            let mut cell = MapCell::Free;
            'search: for cy in r0..r1 {
                for cx in c0..c1 {
                    match map.cell(cx, cy) {
                        MapCell::Occupied => {
                            cell = MapCell::Occupied;
                            break 'search;
                        }
                        MapCell::Unknown => cell = MapCell::Unknown,
                        MapCell::Free => {}
                    }
                }
            }
            let colour = match cell {
                MapCell::Occupied => pal::OBSTACLE,
                MapCell::Unknown if unknown_grey => pal::UNKNOWN,
                _ => pal::FREE,
            };
            img.put_pixel(i as u32, j, Rgb(colour));
        }
    }
}

/// The largest 1, 2 or 5 × 10^k not above `target` (m); at least 1 mm.
fn nice_length(target: f64) -> f64 {
    if !(target.is_finite() && target > 1e-3) {
        return 1e-3;
    }
    let k = target.log10().floor();
    let base = 10f64.powf(k);
    [5.0, 2.0, 1.0].into_iter().map(|m| m * base).find(|&l| l <= target * (1.0 + 1e-9)).unwrap_or(base)
}

/// `2`, `0.5`, `0.02`: a scale-bar length without trailing zeros.
fn trim_number(x: f64) -> String {
    let s = format!("{x:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// Draws the simulation's current state with `tracks`: the one-call form of [`Renderer`].
pub fn render_png(sim: &Simulation, tracks: &Tracks, frame: &Frame) -> RgbImage {
    Renderer::new(&Map::from_world(sim.world()), frame).draw(&Scene::from_simulation(sim), tracks)
}

/// Encodes an image as PNG bytes.
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>, RenderError> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out).write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::scene::{Disc, Link};

    fn map() -> Map {
        // 20 m x 10 m at 0.5 m/cell; an obstacle column at x = 15..15.5 m.
        let (w, h) = (40, 20);
        let mut cells = vec![MapCell::Free; w * h];
        for cy in 0..h {
            cells[cy * w + 30] = MapCell::Occupied;
        }
        cells[0] = MapCell::Unknown;
        Map { width: w, height: h, resolution: 0.5, origin: [-2.0, 1.0], cells }
    }

    fn scene() -> Scene {
        let leader = Disc { center: [3.0, 6.0], radius: 0.5, heading: 0.0 };
        let follower = Disc { center: [8.0, 4.0], radius: 0.5, heading: 0.0 };
        Scene {
            time: 1.5,
            leader,
            leader_is_body: true,
            followers: vec![follower],
            links: vec![Link { a: leader.center, b: follower.center, kind: LinkKind::Leader }],
            sonar: vec![],
            leader_path: vec![],
            goal: None,
        }
    }

    #[test]
    fn robots_and_map_land_where_the_world_says() {
        let r = Renderer::new(&map(), &Frame::with_width(400));
        assert_eq!(r.size().0, 400);
        let img = r.draw(&scene(), &Tracks::default());
        let at = |p: [f64; 2]| {
            let q = r.to_pixel(p);
            img.get_pixel(q[0] as u32, q[1] as u32).0
        };
        assert_eq!(at([3.0, 6.0]), pal::LEADER);
        assert_eq!(at([8.0, 4.0]), pal::FOLLOWER);
        assert_eq!(at([13.25, 5.0]), pal::OBSTACLE);
        assert_eq!(at([-1.9, 1.1]), pal::UNKNOWN);
        assert_eq!(at([10.0, 9.0]), pal::FREE);
        // Halfway along the leader link.
        assert_eq!(at([5.5, 5.0]), pal::LEADER_LINK);
        // 20 m across 400 px: 20 px a metre, 10 m tall plus the legend strip.
        assert_eq!(r.map_height, 200);
        assert!(r.size().1 > 200);
        // Every pixel is a palette colour.
        assert!(img.pixels().all(|p| pal::ALL.contains(&p.0)));
    }

    #[test]
    fn thin_walls_survive_downscaling() {
        let r = Renderer::new(&map(), &Frame { width: 16, legend: false, ..Frame::default() });
        let img = r.draw(&Scene { followers: vec![], links: vec![], ..scene() }, &Tracks::default());
        let dark = (0..img.width()).filter(|&x| img.get_pixel(x, 4).0 == pal::OBSTACLE).count();
        assert!(dark >= 1, "the wall vanished");
    }

    #[test]
    fn scale_bar_lengths_are_round() {
        assert_eq!(nice_length(8.0), 5.0);
        assert_eq!(nice_length(2.5), 2.0);
        assert_eq!(nice_length(1.0), 1.0);
        assert!((nice_length(0.37) - 0.2).abs() < 1e-12);
        assert_eq!(trim_number(0.2), "0.2");
        assert_eq!(trim_number(50.0), "50");
    }

    #[test]
    fn test08_robots_show_in_their_colours_at_their_positions() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test08.toml");
        let mut sim = crate::load(&path, &[]).unwrap();
        let mut tracks = Tracks::new(0.0);
        for _ in 0..100 {
            tracks.record(&sim);
            sim.step();
        }
        tracks.record(&sim);
        let frame = Frame::with_width(600);
        let img = render_png(&sim, &tracks, &frame);
        let r = Renderer::new(&Map::from_world(sim.world()), &frame);
        assert_eq!(img.dimensions(), r.size());
        let at = |p: [f64; 2]| {
            let q = r.to_pixel(p);
            img.get_pixel(q[0] as u32, q[1] as u32).0
        };
        assert_eq!(at(sim.leader_position()), pal::LEADER);
        let followers = &sim.positions()[1..];
        assert_eq!(followers.len(), 4);
        for &p in followers {
            assert_eq!(at(p), pal::FOLLOWER, "follower at {p:?}");
        }
        for colour in [pal::LEADER_TRACK, pal::FOLLOWER_TRACK, pal::LINK, pal::LEADER_LINK, pal::OBSTACLE, pal::TEXT] {
            assert!(img.pixels().any(|p| p.0 == colour), "no {colour:?} pixel");
        }
    }

    #[test]
    fn png_bytes_decode_to_the_same_image() {
        let img = Renderer::new(&map(), &Frame::with_width(100)).draw(&scene(), &Tracks::default());
        let bytes = encode_png(&img).unwrap();
        let back = image::load_from_memory(&bytes).unwrap().to_rgb8();
        assert_eq!(back, img);
    }
}
