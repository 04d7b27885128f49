//! A [`Drawing`] rasterised with tiny-skia: anti-aliased shapes, text filled from the bundled
//! font's outlines, clipped shapes masked to the axes. Map cells are drawn crisp (no
//! anti-aliasing), so that neighbouring cells leave no seam.

use image::RgbImage;
use tiny_skia::{
    FillRule, LineCap, LineJoin, Mask, Paint, Path, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform,
};

use super::draw::{Anchor, Drawing, Item, Pen, Px, Shape, finite};
use super::font::{Sink, font};

/// How far beyond the canvas (px) shapes are kept: farther than any pen reaches, so what
/// shows is unchanged. tiny-skia's fixed-point scan converter overflows, and panics, on the
/// coordinates a diverged run reaches (1e20 px), so shapes are clipped to this box first.
const BEYOND: f32 = 1024.0;

/// The box shapes are clipped to: the canvas and [`BEYOND`] around it (lowest, highest corner).
#[derive(Debug, Clone, Copy)]
struct Bounds([Px; 2]);

impl Bounds {
    fn around(width: u32, height: u32) -> Self {
        Self([[-BEYOND, -BEYOND], [width as f32 + BEYOND, height as f32 + BEYOND]])
    }

    /// The part of segment `p q` inside the box (Liang–Barsky), if any.
    fn segment(self, p: Px, q: Px) -> Option<[Px; 2]> {
        let [lo, hi] = self.0;
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for k in 0..2 {
            let d = q[k] - p[k];
            for (num, den) in [(p[k] - lo[k], -d), (hi[k] - p[k], d)] {
                // The segment leaves the slab where `den·t = num`; parallel to it, it is in
                // the slab or not at all.
                if den == 0.0 {
                    if num < 0.0 {
                        return None;
                    }
                } else {
                    let t = num / den;
                    if den < 0.0 { t0 = t0.max(t) } else { t1 = t1.min(t) }
                }
            }
        }
        // In f64 and kept in the box: from end points 1e27 px out, f32 would put the point
        // where the segment enters the box anywhere within 1e20 px of it.
        let at = |t: f32| {
            let t = f64::from(t);
            [0, 1].map(|k| {
                let (a, b) = (f64::from(p[k]), f64::from(q[k]));
                ((a + t * (b - a)) as f32).clamp(lo[k], hi[k])
            })
        };
        // Whole, the segment keeps its own end points (no rounding of what is in the box).
        (t0 <= t1).then(|| [if t0 > 0.0 { at(t0) } else { p }, if t1 < 1.0 { at(t1) } else { q }])
    }

    /// Whether the square of half-side `r` around `c` meets the box.
    fn meets(self, c: Px, r: f32) -> bool {
        let [lo, hi] = self.0;
        (0..2).all(|k| c[k] + r >= lo[k] && c[k] - r <= hi[k])
    }

    /// A circle too wide for tiny-skia ([`HUGE`]; a body in a view a micrometre wide) as
    /// the polygon of its part in the box: the box itself if the circle holds it, else the
    /// sector of the arc that can reach the box (the angle its diagonal spans seen from the
    /// centre, twice over), in [`ARC`] chords (an error of `2·diag² / (r·ARC²)`, under
    /// 0.01 px), clipped to the box.
    fn huge_circle(self, c: Px, r: f32) -> Option<Path> {
        /// Chords of the arc.
        const ARC: usize = 256;
        let [lo, hi] = self.0.map(|p| p.map(f64::from));
        let (c, r) = (c.map(f64::from), f64::from(r));
        let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
        let inside = |p: [f64; 2]| (p[0] - c[0]).hypot(p[1] - c[1]) <= r;
        let polygon: Vec<[f64; 2]> = if corners.iter().all(|&p| inside(p)) {
            corners.to_vec()
        } else {
            let diag = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
            let towards = (0.5 * (lo[1] + hi[1]) - c[1]).atan2(0.5 * (lo[0] + hi[0]) - c[0]);
            let span = (2.0 * diag / r).min(std::f64::consts::PI);
            let at = |k: usize| {
                let a = towards - span + 2.0 * span * k as f64 / ARC as f64;
                [c[0] + r * a.cos(), c[1] + r * a.sin()]
            };
            let sector: Vec<[f64; 2]> = (0..=ARC).map(at).chain([c]).collect();
            clip_polygon(sector, lo, hi)
        };
        let mut b = PathBuilder::new();
        let (first, rest) = polygon.split_first()?;
        b.move_to(first[0] as f32, first[1] as f32);
        for p in rest {
            b.line_to(p[0] as f32, p[1] as f32);
        }
        b.close();
        b.finish()
    }
}

/// Circles wider than this (px) are drawn by [`Bounds::huge_circle`].
const HUGE: f32 = 65536.0;

/// The part of a convex polygon's region inside the box `lo ..= hi` (Sutherland–Hodgman:
/// the polygon clipped by each of the box's four sides in turn).
fn clip_polygon(mut polygon: Vec<[f64; 2]>, lo: [f64; 2], hi: [f64; 2]) -> Vec<[f64; 2]> {
    // Each side as (axis, bound, whether the inside is below it).
    for (k, bound, below) in [(0, lo[0], false), (0, hi[0], true), (1, lo[1], false), (1, hi[1], true)] {
        let keeps = |p: &[f64; 2]| if below { p[k] <= bound } else { p[k] >= bound };
        let mut out = Vec::with_capacity(polygon.len() + 2);
        for (i, p) in polygon.iter().enumerate() {
            let q = &polygon[(i + 1) % polygon.len()];
            if keeps(p) {
                out.push(*p);
            }
            if keeps(p) != keeps(q) {
                let t = (bound - p[k]) / (q[k] - p[k]);
                let mut cut = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
                cut[k] = bound;
                out.push(cut);
            }
        }
        polygon = out;
    }
    // Rounding may leave a cut a little outside the other sides.
    polygon.iter_mut().for_each(|p| *p = [p[0].clamp(lo[0], hi[0]), p[1].clamp(lo[1], hi[1])]);
    polygon
}

/// A bitmap being drawn, with the mask of the axes.
#[derive(Debug, Clone)]
pub(crate) struct Canvas {
    pixmap: Pixmap,
    axes: Option<Mask>,
}

impl Canvas {
    /// A canvas of `drawing`'s size with its items drawn (`None` if the size is 0 or too large
    /// for tiny-skia).
    pub fn new(drawing: &Drawing) -> Option<Self> {
        let mut pixmap = Pixmap::new(drawing.width, drawing.height)?;
        pixmap.fill(tiny_skia::Color::WHITE);
        let [x, y, w, h] = drawing.axes;
        let axes = Rect::from_xywh(x, y, w, h).and_then(|r| {
            let mut m = Mask::new(drawing.width, drawing.height)?;
            m.fill_path(&PathBuilder::from_rect(r), FillRule::Winding, false, Transform::identity());
            Some(m)
        });
        let mut canvas = Self { pixmap, axes };
        canvas.draw(&drawing.items);
        Some(canvas)
    }

    /// Draws `items` in order.
    pub fn draw(&mut self, items: &[Item]) {
        for item in items {
            self.item(item);
        }
    }

    /// The picture as RGB (the background is opaque).
    pub fn image(&self) -> RgbImage {
        let (w, h) = (self.pixmap.width(), self.pixmap.height());
        let rgb = self.pixmap.pixels().iter().flat_map(|p| [p.red(), p.green(), p.blue()]).collect();
        RgbImage::from_raw(w, h, rgb).unwrap_or_else(|| RgbImage::new(w, h))
    }

    fn item(&mut self, item: &Item) {
        let bounds = Bounds::around(self.pixmap.width(), self.pixmap.height());
        let Some(path) = path(&item.shape, bounds) else { return };
        let mask = if item.clip { self.axes.as_ref() } else { None };
        let anti_alias = !item.crisp;
        if let Some((c, opacity)) = item.fill {
            let paint = paint(c, opacity, anti_alias);
            self.pixmap.fill_path(&path, &paint, FillRule::Winding, Transform::identity(), mask);
        }
        if let Some(pen) = item.pen
            && !matches!(item.shape, Shape::Text { .. })
        {
            let paint = paint(pen.colour, pen.opacity, anti_alias);
            self.pixmap.stroke_path(&path, &paint, &stroke(&pen, &item.shape), Transform::identity(), mask);
        }
    }
}

fn paint(c: [u8; 3], opacity: f32, anti_alias: bool) -> Paint<'static> {
    let mut p = Paint { anti_alias, ..Paint::default() };
    p.set_color_rgba8(c[0], c[1], c[2], (opacity.clamp(0.0, 1.0) * 255.0).round() as u8);
    p
}

fn stroke(pen: &Pen, shape: &Shape) -> Stroke {
    let round = !matches!(shape, Shape::Rect(_) | Shape::Circle(..));
    Stroke {
        width: pen.width,
        line_cap: if round && pen.dash.is_none() { LineCap::Round } else { LineCap::Butt },
        line_join: if round { LineJoin::Round } else { LineJoin::Miter },
        dash: pen.dash.and_then(|[on, off]| StrokeDash::new(vec![on, off], 0.0)),
        ..Stroke::default()
    }
}

/// The shape's path within `bounds` (`None` when it has no area or length there, or a
/// coordinate is not finite). A polyline leaving the box and coming back is drawn in
/// pieces; a circle outside it is left out.
fn path(shape: &Shape, bounds: Bounds) -> Option<Path> {
    match shape {
        Shape::Rect([x, y, w, h]) => {
            let [lo, hi] = bounds.0;
            let (l, t) = (x.max(lo[0]), y.max(lo[1]));
            Rect::from_ltrb(l, t, (x + w).min(hi[0]), (y + h).min(hi[1])).map(PathBuilder::from_rect)
        }
        Shape::Circle(c, r) if finite(c) && bounds.meets(*c, *r) => {
            if *r > HUGE {
                bounds.huge_circle(*c, *r)
            } else {
                PathBuilder::from_circle(c[0], c[1], *r)
            }
        }
        Shape::Circle(..) => None,
        Shape::Polyline(pts) => {
            let mut b = PathBuilder::new();
            let mut last: Option<Px> = None;
            let mut finite_pts = pts.iter().copied().filter(finite);
            let mut from = finite_pts.next()?;
            for to in finite_pts {
                if let Some([p, q]) = bounds.segment(from, to) {
                    if last != Some(p) {
                        b.move_to(p[0], p[1]);
                    }
                    b.line_to(q[0], q[1]);
                    last = Some(q);
                }
                from = to;
            }
            b.finish()
        }
        Shape::Segments(segs) => {
            let mut b = PathBuilder::new();
            for [p, q] in segs.iter().filter(|[p, q]| finite(p) && finite(q)) {
                if let Some([p, q]) = bounds.segment(*p, *q) {
                    b.move_to(p[0], p[1]);
                    b.line_to(q[0], q[1]);
                }
            }
            b.finish()
        }
        Shape::Text { at, text, size, anchor, turned } => {
            let f = font();
            let shift = match anchor {
                Anchor::Start => 0.0,
                Anchor::Middle => -0.5 * f.width(text, *size),
                Anchor::End => -f.width(text, *size),
            };
            let mut b = Glyphs(PathBuilder::new());
            f.outline(text, *size, &mut b);
            let local = b.0.finish()?;
            let place = if *turned {
                Transform::from_row(0.0, -1.0, 1.0, 0.0, at[0], at[1]).pre_translate(shift, 0.0)
            } else {
                Transform::from_translate(at[0] + shift, at[1])
            };
            local.transform(place)
        }
    }
}

/// Glyph outlines into a path.
struct Glyphs(PathBuilder);

impl Sink for Glyphs {
    fn move_to(&mut self, x: f32, y: f32) {
        self.0.move_to(x, y);
    }
    fn line_to(&mut self, x: f32, y: f32) {
        self.0.line_to(x, y);
    }
    fn quad_to(&mut self, x1: f32, y1: f32, x: f32, y: f32) {
        self.0.quad_to(x1, y1, x, y);
    }
    fn cubic_to(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, x: f32, y: f32) {
        self.0.cubic_to(x1, y1, x2, y2, x, y);
    }
    fn close(&mut self) {
        self.0.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::draw::Item;

    fn drawing(items: Vec<Item>) -> Drawing {
        Drawing { width: 60, height: 40, axes: [10.0, 10.0, 30.0, 20.0], items }
    }

    #[test]
    fn discs_are_anti_aliased_and_clipped_shapes_stay_in_the_axes() {
        let disc = Item::filled(Shape::Circle([25.0, 20.0], 8.0), [0, 0, 0], "robot");
        let img = Canvas::new(&drawing(vec![disc])).unwrap().image();
        let greys: std::collections::BTreeSet<u8> = img.pixels().map(|p| p.0[0]).collect();
        assert!(greys.len() > 8, "edge levels {greys:?}");
        assert_eq!(img.get_pixel(25, 20).0, [0, 0, 0]);
        assert_eq!(img.get_pixel(2, 2).0, [255, 255, 255]);
        let big = Item::filled(Shape::Rect([0.0, 0.0, 60.0, 40.0]), [0, 0, 0], "x").clipped();
        let img = Canvas::new(&drawing(vec![big])).unwrap().image();
        let inked = img.pixels().filter(|p| p.0 == [0, 0, 0]).count();
        assert_eq!(inked, 30 * 20);
    }

    /// A diverged run's track and links run out to 1e20 px: they are drawn up to the box
    /// around the canvas (tiny-skia panicked on them), and what shows of them is what a
    /// track ending just outside the canvas shows; shapes wholly outside are left out.
    #[test]
    fn shapes_flung_far_off_the_canvas_are_drawn_as_far_as_they_show() {
        let pen = Pen::solid([0, 0, 0], 2.0);
        let track = |end: Px| Item::stroked(Shape::Polyline(vec![[5.0, 20.0], [30.0, 20.0], end]), pen, "track");
        let far = track([1e20, 20.0]);
        let near = track([60.0 + BEYOND / 2.0, 20.0]);
        let img = |items| Canvas::new(&drawing(items)).unwrap().image();
        assert_eq!(img(vec![far]), img(vec![near]));
        let flung = vec![
            Item::stroked(
                Shape::Segments(vec![[[30.0, 20.0], [-3e19, -7e19]], [[1e20, 1e20], [2e20, -1e20]]]),
                pen,
                "link",
            ),
            Item::filled(Shape::Circle([1e20, -1e20], 3.0), [0, 0, 0], "robot"),
            Item::filled(Shape::Rect([-1e20, 30.0, 2e20, 1e20]), [0, 0, 0], "cell"),
        ];
        let shown = img(flung);
        assert_eq!(shown.get_pixel(30, 39).0, [0, 0, 0], "the rectangle's part in the canvas");
        assert_eq!(shown.get_pixel(30, 10).0, [255, 255, 255]);
        assert!(shown.enumerate_pixels().any(|(x, y, p)| p.0[0] < 128 && x < 26 && y < 8), "the link's first part");
        // A disc of radius 1e6 px whose edge crosses the canvas at x = 20 (a body in a view a
        // millimetre wide; the centre exact in f32): drawn left of it, as a disc of the
        // largest size drawn as a disc (whose edge bulges 1/300 px over the canvas's height).
        let edge = |r: f32| Item::filled(Shape::Circle([20.0 - r, 20.0], r), [0, 0, 0], "robot");
        let (huge, largest) = (img(vec![edge(1e6)]), img(vec![edge(HUGE)]));
        let differ = huge.pixels().zip(largest.pixels()).map(|(a, b)| a.0[0].abs_diff(b.0[0])).max();
        assert!(differ <= Some(2), "{differ:?}");
        assert_eq!((huge.get_pixel(19, 5).0, huge.get_pixel(21, 35).0), ([0; 3], [255; 3]));
        assert_eq!(
            img(vec![Item::filled(Shape::Circle([30.0, 20.0], 1e12), [0, 0, 0], "robot")]).get_pixel(0, 0).0,
            [0; 3]
        );
    }

    #[test]
    fn text_is_inked_where_its_anchor_says() {
        let t = |anchor| Item::text([30.0, 30.0], "ξ", 20.0, anchor, "label");
        let ink_x = |anchor| {
            let img = Canvas::new(&drawing(vec![t(anchor)])).unwrap().image();
            let xs: Vec<u32> = img.enumerate_pixels().filter(|p| p.2.0[0] < 128).map(|p| p.0).collect();
            (xs.iter().min().copied().unwrap(), xs.iter().max().copied().unwrap())
        };
        let (s, e) = (ink_x(Anchor::Start), ink_x(Anchor::End));
        assert!(s.0 >= 29 && e.1 <= 31, "start {s:?} end {e:?}");
    }
}
