//! The figures' typeface: a subset of DejaVu Sans bundled with the crate
//! (`assets/DejaVuSans-subset.ttf`, Latin, Greek, arrows and mathematical operators; licence
//! in `assets/LICENSE-DejaVu.txt`). Layout measures text with its advances; the raster
//! backend fills its glyph outlines; the SVG names the family and lets the viewer draw it.

use std::sync::OnceLock;

use ttf_parser::{Face, GlyphId, OutlineBuilder};

/// The family the SVG asks for, with a generic fallback.
pub(crate) const FAMILY: &str = "DejaVu Sans, Verdana, sans-serif";

static DATA: &[u8] = include_bytes!("../../assets/DejaVuSans-subset.ttf");

/// The bundled face.
pub(crate) struct Font {
    face: Face<'static>,
    /// Font units per em, as f32.
    em: f32,
}

/// The bundled font, parsed once.
pub(crate) fn font() -> &'static Font {
    static FONT: OnceLock<Font> = OnceLock::new();
    FONT.get_or_init(|| {
        // The file is part of the crate, and `the_bundled_font_has_latin_and_greek` parses it.
        let face = Face::parse(DATA, 0).expect("the bundled font parses");
        Font { em: f32::from(face.units_per_em()), face }
    })
}

impl Font {
    fn glyph(&self, c: char) -> GlyphId {
        self.face.glyph_index(c).unwrap_or(GlyphId(0))
    }

    fn advance(&self, g: GlyphId) -> f32 {
        f32::from(self.face.glyph_hor_advance(g).unwrap_or(0)) / self.em
    }

    /// Width (px) of `text` at `size` px a em.
    pub fn width(&self, text: &str, size: f32) -> f32 {
        text.chars().map(|c| self.advance(self.glyph(c))).sum::<f32>() * size
    }

    /// Height of a capital (px) at `size`, for centring text on a line: the top of `H`.
    pub fn cap_height(&self, size: f32) -> f32 {
        let top = self.face.glyph_bounding_box(self.glyph('H')).map_or(self.face.ascender(), |b| b.y_max);
        f32::from(top) / self.em * size
    }

    /// Feeds the outlines of `text` to `sink` in pixels: the baseline's left end at the
    /// origin, y down, `size` px a em.
    pub fn outline(&self, text: &str, size: f32, sink: &mut dyn Sink) {
        let mut pen = 0.0;
        for c in text.chars() {
            let g = self.glyph(c);
            let mut b = Scaled { sink, dx: pen, scale: size / self.em };
            self.face.outline_glyph(g, &mut b);
            pen += self.advance(g) * size;
        }
    }
}

/// What receives glyph outlines (pixels, y down).
pub(crate) trait Sink {
    fn move_to(&mut self, x: f32, y: f32);
    fn line_to(&mut self, x: f32, y: f32);
    fn quad_to(&mut self, x1: f32, y1: f32, x: f32, y: f32);
    fn cubic_to(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, x: f32, y: f32);
    fn close(&mut self);
}

/// Font units to pixels: scaled, shifted by the pen, y flipped.
struct Scaled<'a> {
    sink: &'a mut dyn Sink,
    dx: f32,
    scale: f32,
}

impl Scaled<'_> {
    fn at(&self, x: f32, y: f32) -> (f32, f32) {
        (self.dx + x * self.scale, -y * self.scale)
    }
}

impl OutlineBuilder for Scaled<'_> {
    fn move_to(&mut self, x: f32, y: f32) {
        let (x, y) = self.at(x, y);
        self.sink.move_to(x, y);
    }
    fn line_to(&mut self, x: f32, y: f32) {
        let (x, y) = self.at(x, y);
        self.sink.line_to(x, y);
    }
    fn quad_to(&mut self, x1: f32, y1: f32, x: f32, y: f32) {
        let ((x1, y1), (x, y)) = (self.at(x1, y1), self.at(x, y));
        self.sink.quad_to(x1, y1, x, y);
    }
    fn curve_to(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, x: f32, y: f32) {
        let ((x1, y1), (x2, y2), (x, y)) = (self.at(x1, y1), self.at(x2, y2), self.at(x, y));
        self.sink.cubic_to(x1, y1, x2, y2, x, y);
    }
    fn close(&mut self) {
        self.sink.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Count(usize);
    impl Sink for Count {
        fn move_to(&mut self, _: f32, _: f32) {
            self.0 += 1;
        }
        fn line_to(&mut self, _: f32, _: f32) {}
        fn quad_to(&mut self, _: f32, _: f32, _: f32, _: f32) {}
        fn cubic_to(&mut self, _: f32, _: f32, _: f32, _: f32, _: f32, _: f32) {}
        fn close(&mut self) {}
    }

    #[test]
    fn the_bundled_font_has_latin_and_greek() {
        let f = font();
        for c in "0123456789.-−ξκθ×m()abcxyz".chars() {
            assert_ne!(f.glyph(c), GlyphId(0), "{c:?}");
        }
        // Widths add up and scale with the size; a space has no outline.
        let (a, b) = (f.width("ξ", 10.0), f.width("ξξ", 10.0));
        assert!(a > 3.0 && (b - 2.0 * a).abs() < 1e-4, "{a} {b}");
        assert!((f.width("ξ", 20.0) - 2.0 * a).abs() < 1e-4);
        let mut n = Count(0);
        f.outline("o ", 12.0, &mut n);
        assert_eq!(n.0, 2, "o has two contours");
        assert!(f.cap_height(10.0) > 6.0 && f.cap_height(10.0) < 8.0);
    }
}
