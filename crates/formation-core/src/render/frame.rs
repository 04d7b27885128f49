//! Figure layout: axes in metres (a frame, ticks and numeric labels on the left and bottom,
//! axis titles), an optional title, the view (the map, or any rectangle of the world), and a
//! legend below that names everything drawn and the time. The static parts are laid out and
//! drawn once a [`Renderer`]; each scene adds its robots, links, tracks and rays.

use image::RgbImage;

use super::draw::{Anchor, Drawing, Item, Pen, Px, Rgb, Shape};
use super::error::RenderError;
use super::font::font;
use super::palette as pal;
use super::raster::Canvas;
use super::scene::{LinkKind, Map, MapCell, Scene, Tracks};
use crate::Simulation;

/// Which parts of a figure are drawn (robots always are).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layers {
    /// The occupancy grid: obstacles black, unknown cells grey.
    pub grid: bool,
    /// The goal disc's outline.
    pub goal: bool,
    /// The leader's remaining waypoint path, dashed.
    pub path: bool,
    /// Past positions, in their robot's colour (the thesis' Figure 5.4).
    pub tracks: bool,
    /// Sonar rays, from the robot's boundary to the echo.
    pub sonar: bool,
    /// Active links by kind.
    pub links: bool,
    /// The legend strip: the time and what each colour is.
    pub legend: bool,
}

impl Default for Layers {
    fn default() -> Self {
        Self { grid: true, goal: true, path: true, tracks: true, sonar: true, links: true, legend: true }
    }
}

impl Layers {
    /// The layers' names, as `--layers` takes them.
    pub const NAMES: [&'static str; 7] = ["grid", "goal", "path", "tracks", "sonar", "links", "legend"];

    /// Only the layers named (comma-separated, e.g. `tracks,links`); an unknown name is an
    /// error that lists the known ones.
    pub fn parse(list: &str) -> Result<Self, String> {
        let mut l =
            Self { grid: false, goal: false, path: false, tracks: false, sonar: false, links: false, legend: false };
        for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let slot = match name {
                "grid" => &mut l.grid,
                "goal" => &mut l.goal,
                "path" => &mut l.path,
                "tracks" => &mut l.tracks,
                "sonar" => &mut l.sonar,
                "links" => &mut l.links,
                "legend" => &mut l.legend,
                _ => return Err(format!("unknown layer `{name}`: expected any of {}", Self::NAMES.join(", "))),
            };
            *slot = true;
        }
        Ok(l)
    }
}

/// What a run shows, for the legend: only what appears is named.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Shows {
    /// Colour groups among the followers (1 for a team without groups).
    pub groups: u32,
    /// Differential robots (drawn with a heading mark and their holonomic point).
    pub differential: bool,
    /// A goal disc.
    pub goal: bool,
    /// Links to logged points and dropped links (the track log, 3.3).
    pub tracking: bool,
    /// A leader path with waypoints ahead.
    pub path: bool,
    /// Sonar echoes.
    pub sonar: bool,
    /// A virtual leader (a cross) rather than a robot.
    pub virtual_leader: bool,
}

impl Shows {
    /// What `scene` shows, added to what is already known.
    pub fn include(&mut self, scene: &Scene) {
        let groups = scene.followers.iter().map(|f| f.group + 1).max().unwrap_or(1);
        self.groups = self.groups.max(groups);
        self.differential |= scene.followers.iter().chain([&scene.leader]).any(|d| d.differential);
        self.goal |= scene.goal.is_some();
        self.tracking |= scene.links.iter().any(|l| matches!(l.kind, LinkKind::Tracking | LinkKind::Broken));
        self.path |= scene.leader_path.len() >= 2;
        self.sonar |= !scene.sonar.is_empty();
        self.virtual_leader |= !scene.leader_is_body;
    }
}

/// What a figure shows and how large it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Image width (px), clamped to 16..=16384; the height follows from the view's aspect
    /// ratio, the margins and the legend. Default 800.
    pub width: u32,
    /// What is drawn.
    pub layers: Layers,
    /// The world rectangle shown, `[x0, x1, y0, y1]` (m); `None`: the whole map.
    pub view: Option<[f64; 4]>,
    /// A title above the axes (any Unicode the bundled font has, Greek included).
    pub title: Option<String>,
    /// Unknown cells grey (otherwise as free space). Default on.
    pub unknown_grey: bool,
    /// What the legend names.
    pub shows: Shows,
}

impl Default for Frame {
    fn default() -> Self {
        Self::with_width(800)
    }
}

impl Frame {
    /// Default options at `width` px: every layer, the whole map, no title.
    pub fn with_width(width: u32) -> Self {
        Self {
            width,
            layers: Layers::default(),
            view: None,
            title: None,
            unknown_grey: true,
            shows: Shows { groups: 1, ..Shows::default() },
        }
    }
}

/// The view that frames `bounds` (`[x0, x1, y0, y1]`, m) with a margin of a tenth of its
/// longer side, at least 1 m, cut to the map (`--fit team`): nothing lies outside it.
pub fn fit(bounds: [f64; 4], map: &Map) -> [f64; 4] {
    let m = (0.1 * (bounds[1] - bounds[0]).max(bounds[3] - bounds[2])).max(1.0);
    let v = [bounds[0] - m, bounds[1] + m, bounds[2] - m, bounds[3] + m];
    let w = map.bounds();
    let cut = [v[0].max(w[0]), v[1].min(w[1]), v[2].max(w[2]), v[3].min(w[3])];
    if valid_view(&cut) { cut } else { v }
}

/// Whether `v` is a rectangle a figure can show.
pub fn valid_view(v: &[f64; 4]) -> bool {
    v.iter().all(|x| x.is_finite()) && v[1] > v[0] && v[3] > v[2]
}

/// Smallest and largest image side (px).
const SIDE: (u32, u32) = (16, 16384);

/// Characters reserved in the legend for the time, `t = 9999.9 s`.
const TIME_TEMPLATE: &str = "t = 9999.9 s";

/// The time label: tenths of a second below 10 000 s, then two digits and an exponent
/// (`t = 1.2e4 s`), or one where those are too wide (`t = 3e10 s`), so that it keeps within
/// [`TIME_TEMPLATE`]'s room in the legend.
fn time_label(t: f64) -> String {
    if t.abs() < 9999.95 {
        return format!("t = {t:.1} s");
    }
    let two = format!("t = {t:.1e} s");
    let f = font();
    if f.width(&two, 1.0) <= f.width(TIME_TEMPLATE, 1.0) { two } else { format!("t = {t:.0e} s") }
}

/// Where world points land and how large things are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Geometry {
    /// The view, `[x0, x1, y0, y1]` (m).
    view: [f64; 4],
    /// Pixels per metre.
    scale: f64,
    /// The axes' left and top edges (px).
    left: f64,
    top: f64,
    /// Font size (px a em).
    font: f32,
    /// Line width of links and tracks (px).
    line: f32,
}

impl Geometry {
    fn px(&self, p: [f64; 2]) -> Px {
        [
            (self.left + (p[0] - self.view[0]) * self.scale) as f32,
            (self.top + (self.view[3] - p[1]) * self.scale) as f32,
        ]
    }
    fn len(&self, metres: f64) -> f32 {
        (metres * self.scale) as f32
    }
}

/// Draws scenes of one map at one size; the axes, the map and the legend are drawn once.
#[derive(Debug, Clone)]
pub struct Renderer {
    frame: Frame,
    geometry: Geometry,
    /// The static parts.
    drawing: Drawing,
    /// The static parts rasterised.
    canvas: Option<Canvas>,
    /// Where the time goes: its baseline's left end.
    time_at: Px,
}

impl Renderer {
    /// Prepares figures of `map` with options `frame`.
    pub fn new(map: &Map, frame: &Frame) -> Self {
        let width = frame.width.clamp(SIDE.0, SIDE.1);
        let frame = Frame { width, ..frame.clone() };
        let view =
            frame.view.filter(valid_view).or(Some(map.bounds()).filter(valid_view)).unwrap_or([0.0, 1.0, 0.0, 1.0]);
        let f = font();
        let fs = (width as f32 / 62.0).clamp(9.0, 64.0);
        let tick = 0.4 * fs;
        let ticks_x = ticks(view[0], view[1], (width as f64 / (fs as f64 * 7.0)).clamp(2.0, 10.0));
        let label_w = |t: &[(f64, String)]| t.iter().map(|(_, s)| f.width(s, fs)).fold(0.0f32, f32::max);

        // Width first: the y labels' width depends on the y ticks, which depend on the
        // scale; one pass with the x axis' count of ticks is close enough for the margin.
        let y_guess = ticks(view[2], view[3], 6.0);
        let left = 1.5 * fs + label_w(&y_guess) + tick + 0.4 * fs;
        let right = 0.6 * f.width(ticks_x.last().map_or("0", |t| t.1.as_str()), fs) + 0.5 * fs;
        let top = if frame.title.is_some() { 2.4 * fs } else { 0.9 * fs };
        let axes_w = (width as f32 - left - right).max(8.0);
        let mut scale = f64::from(axes_w) / (view[1] - view[0]);
        let max_h = f64::from(SIDE.1) * 0.75;
        if (view[3] - view[2]) * scale > max_h {
            scale = max_h / (view[3] - view[2]);
        }
        let (aw, ah) = (((view[1] - view[0]) * scale) as f32, ((view[3] - view[2]) * scale) as f32);
        let ticks_y = ticks(view[2], view[3], (f64::from(ah) / (fs as f64 * 4.0)).clamp(2.0, 10.0));
        let bottom = tick + 1.3 * fs + 1.6 * fs;
        let line = (width as f32 / 600.0).max(1.0);
        let geometry = Geometry { view, scale, left: f64::from(left), top: f64::from(top), font: fs, line };

        let mut items = Vec::new();
        let (w, h_axes) = (width as f32, top + ah + bottom);
        if frame.layers.grid {
            map_cells(&mut items, map, &geometry, frame.unknown_grey);
        }
        // The frame and the ticks.
        let rule = Pen::solid(pal::RULE, line.max(1.0));
        items.push(Item::stroked(Shape::Rect([left, top, aw, ah]), rule, "frame"));
        let tick_pen = Pen::solid(pal::RULE, line.max(1.0));
        for (x, s) in &ticks_x {
            let px = geometry.px([*x, view[2]])[0];
            items.push(Item::stroked(Shape::Polyline(vec![[px, top + ah], [px, top + ah + tick]]), tick_pen, "tick"));
            items.push(Item::text([px, top + ah + tick + 1.05 * fs], s.clone(), fs, Anchor::Middle, "tick-label-x"));
        }
        let cap = f.cap_height(fs);
        for (y, s) in &ticks_y {
            let py = geometry.px([view[0], *y])[1];
            items.push(Item::stroked(Shape::Polyline(vec![[left - tick, py], [left, py]]), tick_pen, "tick"));
            items.push(Item::text(
                [left - tick - 0.3 * fs, py + 0.5 * cap],
                s.clone(),
                fs,
                Anchor::End,
                "tick-label-y",
            ));
        }
        let x_title = [left + 0.5 * aw, top + ah + tick + 2.5 * fs];
        items.push(Item::text(x_title, "x (m)", fs, Anchor::Middle, "axis-label"));
        let mut y_title = Item::text([1.1 * fs, top + 0.5 * ah], "y (m)", fs, Anchor::Middle, "axis-label");
        if let Shape::Text { turned, .. } = &mut y_title.shape {
            *turned = true;
        }
        items.push(y_title);
        if let Some(title) = &frame.title {
            items.push(Item::text([left + 0.5 * aw, 1.5 * fs], title.clone(), 1.2 * fs, Anchor::Middle, "title"));
        }
        let (legend_h, time_at) = if frame.layers.legend {
            legend(&mut items, &frame, &geometry, h_axes, w)
        } else {
            (0.0, [left + aw - 0.4 * fs, top + 1.3 * fs])
        };
        let height = ((h_axes + legend_h).ceil() as u32).clamp(SIDE.0, SIDE.1);
        let drawing = Drawing { width, height, axes: [left, top, aw, ah], items };
        let canvas = Canvas::new(&drawing);
        Self { frame, geometry, drawing, canvas, time_at }
    }

    /// Image size (px).
    pub fn size(&self) -> (u32, u32) {
        (self.drawing.width, self.drawing.height)
    }

    /// The view shown, `[x0, x1, y0, y1]` (m).
    pub fn view(&self) -> [f64; 4] {
        self.geometry.view
    }

    /// Pixel position of world point `p` (m).
    pub fn to_pixel(&self, p: [f64; 2]) -> [f64; 2] {
        self.geometry.px(p).map(f64::from)
    }

    /// `scene` with `tracks` as a bitmap, anti-aliased.
    pub fn draw(&self, scene: &Scene, tracks: &Tracks) -> RgbImage {
        match &self.canvas {
            Some(c) => {
                let mut c = c.clone();
                c.draw(&self.scene_items(scene, tracks));
                c.image()
            }
            None => RgbImage::new(self.drawing.width, self.drawing.height),
        }
    }

    /// `scene` with `tracks` as an SVG 1.1 document.
    pub fn svg(&self, scene: &Scene, tracks: &Tracks) -> String {
        super::svg::write(&self.drawing, &self.scene_items(scene, tracks))
    }

    /// What changes from scene to scene, bottom first.
    fn scene_items(&self, scene: &Scene, tracks: &Tracks) -> Vec<Item> {
        let (g, layers) = (&self.geometry, &self.frame.layers);
        let lw = g.line;
        let mut out = Vec::new();
        if layers.goal
            && let Some((c, r)) = scene.goal
        {
            out.push(
                Item::stroked(Shape::Circle(g.px(c), g.len(r)), Pen::solid(pal::GOAL, 1.5 * lw), "goal").clipped(),
            );
        }
        if layers.path && scene.leader_path.len() >= 2 {
            let pts = scene.leader_path.iter().map(|&p| g.px(p)).collect();
            let pen = Pen::dashed(pal::PATH, lw, [6.0 * lw, 4.0 * lw]);
            out.push(Item::stroked(Shape::Polyline(pts), pen, "path").clipped());
        }
        if layers.tracks {
            for (k, t) in tracks.followers().iter().enumerate() {
                let colour = scene.followers.get(k).map_or(pal::FOLLOWER, |f| pal::group(f.group).0);
                out.extend(track(g, t, colour, "track"));
            }
            out.extend(track(g, tracks.leader(), pal::LEADER, "leader-track"));
        }
        if layers.sonar && !scene.sonar.is_empty() {
            let rays = scene.sonar.iter().map(|r| [g.px(r[0]), g.px(r[1])]).collect();
            out.push(Item::stroked(Shape::Segments(rays), Pen::solid(pal::SONAR, 0.6 * lw), "sonar").clipped());
        }
        if layers.links {
            // Vehicle links first, so that the leader's links stay visible on top.
            for (kind, pen, class) in [
                (LinkKind::Vehicle, Pen::solid(pal::LINK, lw), "link"),
                (LinkKind::Broken, Pen::dashed(pal::BROKEN_LINK, lw, [4.0 * lw, 3.0 * lw]), "broken-link"),
                (LinkKind::Leader, Pen::solid(pal::LEADER_LINK, lw), "leader-link"),
                (LinkKind::Tracking, Pen::solid(pal::TRACKING_LINK, lw), "tracking-link"),
            ] {
                let segs: Vec<[Px; 2]> =
                    scene.links.iter().filter(|l| l.kind == kind).map(|l| [g.px(l.a), g.px(l.b)]).collect();
                if !segs.is_empty() {
                    out.push(Item::stroked(Shape::Segments(segs), pen, class).clipped());
                }
            }
        }
        for f in &scene.followers {
            let (fill, edge) = pal::group(f.group);
            robot(&mut out, g, f, fill, edge, "follower");
        }
        if scene.leader_is_body {
            robot(&mut out, g, &scene.leader, pal::LEADER, pal::LEADER_EDGE, "leader");
        } else {
            let p = g.px(scene.leader.center);
            let r = 4.0 * lw + 2.0;
            let cross =
                vec![[[p[0] - r, p[1] - r], [p[0] + r, p[1] + r]], [[p[0] - r, p[1] + r], [p[0] + r, p[1] - r]]];
            out.push(Item::stroked(Shape::Segments(cross), Pen::solid(pal::LEADER, lw + 1.0), "leader").clipped());
        }
        let time = time_label(scene.time);
        let anchor = if self.frame.layers.legend { Anchor::Start } else { Anchor::End };
        out.push(Item::text(self.time_at, time, g.font, anchor, "time"));
        out
    }
}

/// A track as a translucent polyline in its robot's colour.
fn track(g: &Geometry, points: &[[f64; 2]], colour: Rgb, class: &'static str) -> Option<Item> {
    (points.len() >= 2).then(|| {
        let pts = points.iter().map(|&p| g.px(p)).collect();
        let pen = Pen { opacity: pal::TRACK_OPACITY, ..Pen::solid(colour, g.line) };
        Item::stroked(Shape::Polyline(pts), pen, class).clipped()
    })
}

/// A robot: its disc, at least 1.5 px across so that every robot shows; a differential
/// robot adds its heading, a line from the centre out past its rim, and its holonomic point
/// (2.23), the point its control moves, as a dot.
fn robot(out: &mut Vec<Item>, g: &Geometry, d: &super::scene::Disc, fill: Rgb, edge: Rgb, class: &'static str) {
    let c = g.px(d.center);
    let r = g.len(d.radius).max(1.5);
    let rim = Pen::solid(edge, (r / 6.0).clamp(0.5, 2.5));
    out.push(Item::filled(Shape::Circle(c, r), fill, class).outlined(rim).clipped());
    if d.differential {
        // Past the rim, so that the heading of a robot a few pixels across still shows.
        let reach = (1.5 * r).max(r + 4.0);
        let tip = [c[0] + reach * d.heading.cos() as f32, c[1] - reach * d.heading.sin() as f32];
        out.push(
            Item::stroked(Shape::Polyline(vec![c, tip]), Pen::solid(edge, rim.width.max(1.0)), "heading").clipped(),
        );
        if d.hp != d.center {
            out.push(Item::filled(Shape::Circle(g.px(d.hp), (r / 5.0).max(1.2)), edge, "hp").clipped());
        }
    }
}

/// The map's occupied and unknown cells as rectangles, crisp, clipped to the axes. Where a
/// cell is smaller than a pixel, blocks of cells a pixel or more across are drawn instead,
/// occupied if any cell is, else unknown if any is, so that thin walls survive; runs of
/// equal blocks along a row and equal runs in successive rows merge.
fn map_cells(items: &mut Vec<Item>, map: &Map, g: &Geometry, unknown_grey: bool) {
    if map.width == 0 || map.height == 0 || map.cells.len() != map.width * map.height {
        return;
    }
    let res = map.resolution;
    let k = (1.0 / (res * g.scale)).ceil().max(1.0) as usize;
    let v = g.view;
    // Cell columns and rows that meet the view.
    let span = |lo: f64, hi: f64, origin: f64, n: usize| {
        let a = ((lo - origin) / res).floor().max(0.0) as usize;
        let b = (((hi - origin) / res).ceil().max(0.0) as usize).min(n);
        (a.min(b) / k * k, b)
    };
    let (c0, c1) = span(v[0], v[1], map.origin[0], map.width);
    let (r0, r1) = span(v[2], v[3], map.origin[1], map.height);
    let block = |bx: usize, by: usize| {
        let mut cell = MapCell::Free;
        for cy in by..(by + k).min(r1) {
            for cx in bx..(bx + k).min(c1) {
                match map.cell(cx, cy) {
                    MapCell::Occupied => return MapCell::Occupied,
                    MapCell::Unknown if unknown_grey => cell = MapCell::Unknown,
                    _ => {}
                }
            }
        }
        cell
    };
    // Open rectangles: (first column, end column, kind, first row, end row), in cells.
    let mut open: Vec<(usize, usize, MapCell, usize, usize)> = Vec::new();
    let mut done = Vec::new();
    let mut by = r0;
    while by < r1 {
        let row_end = (by + k).min(r1);
        let mut runs: Vec<(usize, usize, MapCell, usize, usize)> = Vec::new();
        let mut bx = c0;
        while bx < c1 {
            let cell = block(bx, by);
            let end = (bx + k).min(c1);
            match runs.last_mut() {
                Some((_, e, c, ..)) if *c == cell && *e == bx => *e = end,
                _ => runs.push((bx, end, cell, by, row_end)),
            }
            bx = end;
        }
        // Both lists run left to right without overlaps: one merging walk pairs a run with
        // the open rectangle of the same columns and kind, and closes the others.
        let mut next = Vec::with_capacity(runs.len());
        let mut j = 0;
        for run in runs.into_iter().filter(|r| r.2 != MapCell::Free) {
            while j < open.len() && open[j].0 < run.0 {
                done.push(open[j]);
                j += 1;
            }
            match open.get(j) {
                Some(o) if (o.0, o.1, o.2) == (run.0, run.1, run.2) => {
                    next.push((o.0, o.1, o.2, o.3, row_end));
                    j += 1;
                }
                _ => next.push(run),
            }
        }
        done.extend_from_slice(&open[j..]);
        open = next;
        by = row_end;
    }
    done.append(&mut open);
    done.sort_by_key(|o| (o.3, o.0));
    for (x0, x1, cell, y0, y1) in done {
        let (wx0, wx1) = (map.origin[0] + x0 as f64 * res, map.origin[0] + x1 as f64 * res);
        let (wy0, wy1) = (map.origin[1] + y0 as f64 * res, map.origin[1] + y1 as f64 * res);
        let (a, b) = (g.px([wx0, wy1]), g.px([wx1, wy0]));
        let colour = if cell == MapCell::Occupied { pal::OBSTACLE } else { pal::UNKNOWN };
        let mut item = Item::filled(Shape::Rect([a[0], a[1], b[0] - a[0], b[1] - a[1]]), colour, "map").clipped();
        item.crisp = true;
        items.push(item);
    }
}

/// A legend swatch.
#[derive(Debug, Clone, Copy)]
enum Swatch {
    Disc(Rgb, Rgb),
    Heading(Rgb, Rgb),
    Cross(Rgb),
    Ring(Rgb),
    Line(Pen),
}

/// The legend below the axes: the time's slot, then each thing drawn with its swatch,
/// flowing over as many rows as needed. Returns its height and where the time goes.
fn legend(items: &mut Vec<Item>, frame: &Frame, g: &Geometry, top: f32, width: f32) -> (f32, Px) {
    let (fs, lw, layers, shows) = (g.font, g.line, &frame.layers, &frame.shows);
    let mut entries: Vec<(String, Swatch)> = Vec::new();
    if shows.virtual_leader {
        entries.push(("virtual leader".into(), Swatch::Cross(pal::LEADER)));
    } else {
        entries.push(("leader".into(), Swatch::Disc(pal::LEADER, pal::LEADER_EDGE)));
    }
    if shows.groups <= 1 {
        entries.push(("follower".into(), Swatch::Disc(pal::FOLLOWER, pal::FOLLOWER_EDGE)));
    } else {
        // Colours repeat after the last: then each swatch names the groups that share it.
        let n = pal::GROUPS.len() as u32;
        for k in 0..shows.groups.min(n) {
            let (fill, edge) = pal::group(k);
            let name = if shows.groups <= n {
                format!("group {}", k + 1)
            } else {
                format!("groups {}, {}, …", k + 1, k + 1 + n)
            };
            entries.push((name, Swatch::Disc(fill, edge)));
        }
    }
    if shows.differential {
        entries.push(("heading, HP".into(), Swatch::Heading(pal::FOLLOWER, pal::FOLLOWER_EDGE)));
    }
    if layers.links {
        entries.push(("link".into(), Swatch::Line(Pen::solid(pal::LINK, lw + 0.5))));
        entries.push(("leader link".into(), Swatch::Line(Pen::solid(pal::LEADER_LINK, lw + 0.5))));
        if shows.tracking {
            entries.push(("tracking link".into(), Swatch::Line(Pen::solid(pal::TRACKING_LINK, lw + 0.5))));
            let dash = Pen::dashed(pal::BROKEN_LINK, lw + 0.5, [4.0 * lw, 3.0 * lw]);
            entries.push(("broken link".into(), Swatch::Line(dash)));
        }
    }
    if layers.tracks {
        let track = |c| Swatch::Line(Pen { opacity: pal::TRACK_OPACITY, ..Pen::solid(c, lw + 0.5) });
        entries.push(("track".into(), track(pal::FOLLOWER)));
        entries.push(("leader track".into(), track(pal::LEADER)));
    }
    if layers.path && shows.path {
        entries.push(("leader path".into(), Swatch::Line(Pen::dashed(pal::PATH, lw + 0.5, [6.0 * lw, 4.0 * lw]))));
    }
    if layers.goal && shows.goal {
        entries.push(("goal".into(), Swatch::Ring(pal::GOAL)));
    }
    if layers.sonar && shows.sonar {
        entries.push(("sonar".into(), Swatch::Line(Pen::solid(pal::SONAR, lw))));
    }
    let f = font();
    let (gap, swatch_w, row_h) = (1.2 * fs, 2.0 * fs, 1.6 * fs);
    let margin = g.left as f32;
    let time_w = f.width(TIME_TEMPLATE, fs);
    let (mut row, mut x) = (0u32, margin + time_w + gap);
    let baseline = |row: u32| top + 0.2 * fs + row as f32 * row_h + fs;
    let cap = f.cap_height(fs);
    for (name, swatch) in entries {
        let w = swatch_w + 0.4 * fs + f.width(&name, fs);
        if x + w > width - 0.5 * fs && x > margin {
            row += 1;
            x = margin;
        }
        let y = baseline(row);
        let mid = y - 0.5 * cap;
        let (a, b) = ([x, mid], [x + swatch_w, mid]);
        let centre = [x + 0.5 * swatch_w, mid];
        let r = 0.45 * fs;
        match swatch {
            Swatch::Disc(fill, edge) => {
                items.push(Item::filled(Shape::Circle(centre, r), fill, "legend").outlined(Pen::solid(edge, 1.0)));
            }
            Swatch::Heading(fill, edge) => {
                items.push(Item::filled(Shape::Circle(centre, r), fill, "legend").outlined(Pen::solid(edge, 1.0)));
                let tip = [centre[0] + r, centre[1]];
                items.push(Item::stroked(Shape::Polyline(vec![centre, tip]), Pen::solid(edge, 1.0), "legend"));
                items.push(Item::filled(Shape::Circle([centre[0] + 0.5 * r, centre[1]], 0.2 * r), edge, "legend"));
            }
            Swatch::Cross(c) => {
                let s = 0.4 * fs;
                let segs = vec![
                    [[centre[0] - s, mid - s], [centre[0] + s, mid + s]],
                    [[centre[0] - s, mid + s], [centre[0] + s, mid - s]],
                ];
                items.push(Item::stroked(Shape::Segments(segs), Pen::solid(c, lw + 1.0), "legend"));
            }
            Swatch::Ring(c) => items.push(Item::stroked(Shape::Circle(centre, r), Pen::solid(c, 1.5 * lw), "legend")),
            Swatch::Line(pen) => items.push(Item::stroked(Shape::Polyline(vec![a, b]), pen, "legend")),
        }
        items.push(Item::text([x + swatch_w + 0.4 * fs, y], name, fs, Anchor::Start, "legend"));
        x += w + gap;
    }
    ((row + 1) as f32 * row_h + 0.6 * fs, [margin, baseline(0)])
}

/// Ticks at multiples of a step of 1, 2 or 5 × 10^k, about `count` of them within
/// `lo..=hi`, with labels of as many decimals as the step needs.
fn ticks(lo: f64, hi: f64, count: f64) -> Vec<(f64, String)> {
    let step = nice_step((hi - lo) / count.max(1.0));
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    if last - first > 1000 {
        return Vec::new();
    }
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            let label = format!("{:.*}", decimals, if v.abs() < step * 1e-9 { 0.0 } else { v });
            (v, label)
        })
        .collect()
}

/// The smallest 1, 2 or 5 × 10^k not below `target`.
fn nice_step(target: f64) -> f64 {
    if !(target.is_finite() && target > 0.0) {
        return 1.0;
    }
    let base = 10f64.powf(target.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * base).find(|&s| s >= target * (1.0 - 1e-9)).unwrap_or(10.0 * base)
}

/// Draws the simulation's current state with `tracks`: the one-call form of [`Renderer`].
pub fn render_png(sim: &Simulation, tracks: &Tracks, frame: &Frame) -> RgbImage {
    let scene = Scene::from_simulation(sim);
    let mut frame = frame.clone();
    frame.shows.include(&scene);
    Renderer::new(&Map::from_world(sim.world()), &frame).draw(&scene, tracks)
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
mod tests;
