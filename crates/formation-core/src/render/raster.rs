//! A [`Drawing`] rasterised with tiny-skia: anti-aliased shapes, text filled from the bundled
//! font's outlines, clipped shapes masked to the axes. Map cells are drawn crisp (no
//! anti-aliasing), so that neighbouring cells leave no seam.

use image::RgbImage;
use tiny_skia::{
    FillRule, LineCap, LineJoin, Mask, Paint, Path, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform,
};

use super::draw::{Anchor, Drawing, Item, Pen, Shape, finite};
use super::font::{Sink, font};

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
        let Some(path) = path(&item.shape) else { return };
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

/// The shape's path (`None` when it has no area or length, or a coordinate is not finite).
fn path(shape: &Shape) -> Option<Path> {
    match shape {
        Shape::Rect([x, y, w, h]) => Rect::from_xywh(*x, *y, *w, *h).map(PathBuilder::from_rect),
        Shape::Circle(c, r) if finite(c) => PathBuilder::from_circle(c[0], c[1], *r),
        Shape::Circle(..) => None,
        Shape::Polyline(pts) => {
            let mut b = PathBuilder::new();
            let mut first = true;
            for p in pts.iter().filter(|p| finite(p)) {
                if first {
                    b.move_to(p[0], p[1]);
                    first = false;
                } else {
                    b.line_to(p[0], p[1]);
                }
            }
            b.finish()
        }
        Shape::Segments(segs) => {
            let mut b = PathBuilder::new();
            for [p, q] in segs.iter().filter(|[p, q]| finite(p) && finite(q)) {
                b.move_to(p[0], p[1]);
                b.line_to(q[0], q[1]);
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
