//! Drawing primitives on an RGB image, clipped to it: rectangles, discs, rings, thick and
//! dashed lines, text in the built-in font. Coordinates are pixels, y down; pixel (i, j)
//! covers `[i, i + 1) × [j, j + 1)`. No anti-aliasing: every pixel takes exactly the colour
//! it is painted with.

use image::{Rgb, RgbImage};

use super::font;

/// An image being drawn on.
pub(crate) struct Canvas<'a> {
    img: &'a mut RgbImage,
}

impl<'a> Canvas<'a> {
    pub fn new(img: &'a mut RgbImage) -> Self {
        Self { img }
    }

    #[inline]
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && x < i64::from(self.img.width()) && y < i64::from(self.img.height()) {
            self.img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }

    /// Fills pixels `x0..x1 × y0..y1`.
    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: [u8; 3]) {
        let (w, h) = (i64::from(self.img.width()), i64::from(self.img.height()));
        for y in y0.max(0)..y1.min(h) {
            for x in x0.max(0)..x1.min(w) {
                self.img.put_pixel(x as u32, y as u32, Rgb(c));
            }
        }
    }

    /// Fills every pixel whose centre lies within `r` of `(cx, cy)`; at least the pixel under
    /// the centre.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
        self.annulus(cx, cy, 0.0, r, c);
        self.put(cx.floor() as i64, cy.floor() as i64, c);
    }

    /// Fills the pixels whose centres lie between `r0` and `r1` from `(cx, cy)`.
    pub fn annulus(&mut self, cx: f64, cy: f64, r0: f64, r1: f64, c: [u8; 3]) {
        if !(cx.is_finite() && cy.is_finite() && r1.is_finite()) {
            return;
        }
        let (w, h) = (f64::from(self.img.width()), f64::from(self.img.height()));
        if cx + r1 < 0.0 || cy + r1 < 0.0 || cx - r1 > w || cy - r1 > h {
            return;
        }
        let (x0, x1) = ((cx - r1).floor().max(0.0) as i64, (cx + r1).ceil().min(w) as i64);
        let (y0, y1) = ((cy - r1).floor().max(0.0) as i64, (cy + r1).ceil().min(h) as i64);
        let (a, b) = (r0 * r0, r1 * r1);
        for y in y0..y1 {
            let dy = y as f64 + 0.5 - cy;
            for x in x0..x1 {
                let dx = x as f64 + 0.5 - cx;
                let d = dx * dx + dy * dy;
                if d <= b && d >= a {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// A line `width` pixels thick from `a` to `b` (pixel coordinates).
    pub fn line(&mut self, a: [f64; 2], b: [f64; 2], width: u32, c: [u8; 3]) {
        self.dashed(a, b, width, None, c);
    }

    /// A line, drawn `on` pixels then skipped `off` pixels when `dash = Some((on, off))`.
    pub fn dashed(&mut self, a: [f64; 2], b: [f64; 2], width: u32, dash: Option<(u32, u32)>, c: [u8; 3]) {
        let margin = f64::from(width) + 1.0;
        let (w, h) = (f64::from(self.img.width()), f64::from(self.img.height()));
        let Some((a, b)) = clip(a, b, [-margin, -margin], [w + margin, h + margin]) else {
            return;
        };
        let (mut x, mut y) = (a[0].floor() as i64, a[1].floor() as i64);
        let (x1, y1) = (b[0].floor() as i64, b[1].floor() as i64);
        let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
        let (sx, sy) = (if x < x1 { 1 } else { -1 }, if y < y1 { 1 } else { -1 });
        let mut err = dx + dy;
        let lo = -(i64::from(width) - 1) / 2;
        let hi = lo + i64::from(width);
        let mut step = 0u32;
        loop {
            let ink = dash.is_none_or(|(on, off)| step % (on + off).max(1) < on);
            if ink {
                for oy in lo..hi {
                    for ox in lo..hi {
                        self.put(x + ox, y + oy, c);
                    }
                }
            }
            if x == x1 && y == y1 {
                break;
            }
            step += 1;
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Draws `text` with its top-left corner at `(x, y)`, each font pixel `scale` pixels.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: u32, c: [u8; 3]) {
        let s = i64::from(scale.max(1));
        for (k, ch) in text.chars().enumerate() {
            let gx = x + k as i64 * i64::from(font::ADVANCE) * s;
            for (row, bits) in font::glyph(ch).iter().enumerate() {
                for col in 0..font::WIDTH {
                    if bits & (1 << (font::WIDTH - 1 - col)) != 0 {
                        let (px, py) = (gx + i64::from(col) * s, y + row as i64 * s);
                        self.fill_rect(px, py, px + s, py + s, c);
                    }
                }
            }
        }
    }
}

/// Liang–Barsky: the part of segment `a`–`b` inside the box `lo`–`hi`, if any.
fn clip(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> Option<([f64; 2], [f64; 2])> {
    if !(a.iter().chain(&b).all(|v| v.is_finite())) {
        return None;
    }
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        for (p, q) in [(-d[k], a[k] - lo[k]), (d[k], hi[k] - a[k])] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
    }
    (t0 <= t1).then(|| ([a[0] + t0 * d[0], a[1] + t0 * d[1]], [a[0] + t1 * d[0], a[1] + t1 * d[1]]))
}

#[cfg(test)]
mod tests {
    use super::*;

    const INK: [u8; 3] = [1, 2, 3];

    fn count(img: &RgbImage) -> usize {
        img.pixels().filter(|p| p.0 == INK).count()
    }

    #[test]
    fn disc_covers_its_area() {
        let mut img = RgbImage::new(100, 100);
        Canvas::new(&mut img).disc(50.0, 50.0, 10.0, INK);
        let n = count(&img) as f64;
        assert!((n - std::f64::consts::PI * 100.0).abs() < 20.0, "{n}");
        assert_eq!(img.get_pixel(50, 50).0, INK);
        assert_ne!(img.get_pixel(50, 62).0, INK);
        // A tiny disc still shows.
        let mut img = RgbImage::new(10, 10);
        Canvas::new(&mut img).disc(3.2, 4.7, 0.1, INK);
        assert_eq!(count(&img), 1);
        assert_eq!(img.get_pixel(3, 4).0, INK);
    }

    #[test]
    fn lines_join_their_ends_and_clip() {
        let mut img = RgbImage::new(20, 20);
        Canvas::new(&mut img).line([2.5, 3.5], [15.5, 9.5], 1, INK);
        assert_eq!(img.get_pixel(2, 3).0, INK);
        assert_eq!(img.get_pixel(15, 9).0, INK);
        assert_eq!(count(&img), 14);
        // Far outside: clipped, not looped over.
        let mut img = RgbImage::new(20, 20);
        Canvas::new(&mut img).line([-1e12, 10.5], [1e12, 10.5], 3, INK);
        assert_eq!(count(&img), 60);
        let mut img = RgbImage::new(20, 20);
        Canvas::new(&mut img).line([-5.0, -5.0], [-1.0, 30.0], 1, INK);
        assert_eq!(count(&img), 0);
        let mut img = RgbImage::new(20, 20);
        Canvas::new(&mut img).dashed([0.5, 0.5], [19.5, 0.5], 1, Some((2, 2)), INK);
        assert_eq!(count(&img), 10);
    }

    #[test]
    fn text_uses_the_font() {
        let mut img = RgbImage::new(40, 20);
        Canvas::new(&mut img).text(1, 1, "1", 2, INK);
        // '1' has 1 + 2 + 1 + 1 + 1 + 1 + 3 = 10 font pixels; scale 2 makes each 4 pixels.
        assert_eq!(count(&img), 40);
    }
}
