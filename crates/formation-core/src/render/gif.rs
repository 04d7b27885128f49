//! Animated GIFs of figures. Frames are indexed against the fixed table of
//! [`palette::gif_table`], the figure colours and their blends with white, each pixel to
//! its nearest entry (no adaptive quantiser, so the same run gives the same bytes and every
//! frame the same colours); each frame stores only the rectangle
//! that changed since the previous one, with its unchanged pixels transparent (long runs of
//! one index, which LZW packs well), and a frame equal to the previous one lengthens its
//! delay instead of being stored.

use std::collections::HashMap;
use std::io::Write;

use image::RgbImage;

use super::error::RenderError;
use super::palette;

/// The index after the colour table's last, used as the transparent index of partial frames.
fn transparent() -> u8 {
    palette::gif_table().len() as u8
}

/// A frame waiting for its successor (which may extend its delay).
struct Pending {
    left: u16,
    top: u16,
    width: u16,
    height: u16,
    pixels: Vec<u8>,
    delay: u16,
    transparent: bool,
}

/// Collects figures into an animated GIF that loops forever.
pub struct GifEncoder<W: Write> {
    encoder: gif::Encoder<W>,
    width: u32,
    height: u32,
    delay: u16,
    previous: Vec<u8>,
    pending: Option<Pending>,
    frames: usize,
    /// Colours seen so far and their table index.
    indices: HashMap<[u8; 3], u8>,
}

impl<W: Write> std::fmt::Debug for GifEncoder<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GifEncoder")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("delay_cs", &self.delay)
            .field("frames", &self.frames)
            .finish()
    }
}

impl<W: Write> GifEncoder<W> {
    /// An animation of `width × height` px frames shown `frame_time` seconds each (rounded to
    /// hundredths, at least 0.02 s, the shortest delay viewers honour).
    pub fn new(w: W, width: u32, height: u32, frame_time: f64) -> Result<Self, RenderError> {
        let size_error = |message: &str| RenderError::Size { width, height, message: message.into() };
        let (Ok(w16), Ok(h16)) = (u16::try_from(width), u16::try_from(height)) else {
            return Err(size_error("GIF frames are at most 65535 px a side"));
        };
        if w16 == 0 || h16 == 0 {
            return Err(size_error("empty frame"));
        }
        let mut flat: Vec<u8> = palette::gif_table().iter().flatten().copied().collect();
        flat.extend([255, 0, 255]);
        let mut encoder = gif::Encoder::new(w, w16, h16, &flat)?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        let cs = if frame_time.is_finite() { (frame_time * 100.0).round().clamp(2.0, 65535.0) } else { 10.0 };
        Ok(Self {
            encoder,
            width,
            height,
            delay: cs as u16,
            previous: Vec::new(),
            pending: None,
            frames: 0,
            indices: HashMap::new(),
        })
    }

    /// Frames pushed so far (identical frames included).
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Appends a frame; it must have the size given to [`Self::new`].
    pub fn push(&mut self, img: &RgbImage) -> Result<(), RenderError> {
        if img.dimensions() != (self.width, self.height) {
            let (width, height) = img.dimensions();
            return Err(RenderError::Size {
                width,
                height,
                message: format!("frame differs from the animation's {} x {} px", self.width, self.height),
            });
        }
        let indexed = self.index(img);
        self.frames += 1;
        let (w, h) = (self.width as usize, self.height as usize);
        let rect = if self.previous.is_empty() { Some((0, 0, w, h)) } else { changed(&self.previous, &indexed, w, h) };
        match rect {
            None => {
                if let Some(p) = self.pending.as_mut() {
                    p.delay = p.delay.saturating_add(self.delay);
                }
            }
            Some((x0, y0, x1, y1)) => {
                self.flush()?;
                let first = self.previous.is_empty();
                let mut pixels = Vec::with_capacity((x1 - x0) * (y1 - y0));
                for y in y0..y1 {
                    let row = y * w + x0..y * w + x1;
                    if first {
                        pixels.extend_from_slice(&indexed[row]);
                    } else {
                        let (new, old) = (&indexed[row.clone()], &self.previous[row]);
                        pixels.extend(new.iter().zip(old).map(|(&n, &o)| if n == o { transparent() } else { n }));
                    }
                }
                // The rectangle lies inside a frame whose sides fit u16, checked in `new`.
                self.pending = Some(Pending {
                    left: x0 as u16,
                    top: y0 as u16,
                    width: (x1 - x0) as u16,
                    height: (y1 - y0) as u16,
                    pixels,
                    delay: self.delay,
                    transparent: !first,
                });
                self.previous = indexed;
            }
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), RenderError> {
        if let Some(p) = self.pending.take() {
            let mut frame =
                gif::Frame::from_indexed_pixels(p.width, p.height, p.pixels, p.transparent.then(transparent));
            frame.left = p.left;
            frame.top = p.top;
            frame.delay = p.delay;
            self.encoder.write_frame(&frame)?;
        }
        Ok(())
    }

    /// Writes the last frame and the trailer; returns the writer.
    pub fn finish(mut self) -> Result<W, RenderError> {
        self.flush()?;
        Ok(self.encoder.into_inner()?)
    }
}

impl<W: Write> GifEncoder<W> {
    /// Table indices of an image's pixels; each colour is looked up once an animation, and
    /// a run of one colour (most of a figure) once a run.
    fn index(&mut self, img: &RgbImage) -> Vec<u8> {
        let mut last: Option<([u8; 3], u8)> = None;
        let mut out = Vec::with_capacity(img.as_raw().len() / 3);
        for px in img.as_raw().chunks_exact(3) {
            let c = [px[0], px[1], px[2]];
            let i = match last {
                Some((l, i)) if l == c => i,
                _ => *self.indices.entry(c).or_insert_with(|| palette::nearest(c)),
            };
            last = Some((c, i));
            out.push(i);
        }
        out
    }
}

/// The bounding box `(x0, y0, x1, y1)` (exclusive ends) of the pixels that differ.
fn changed(a: &[u8], b: &[u8], w: usize, h: usize) -> Option<(usize, usize, usize, usize)> {
    let mut rows = (0..h).filter(|&y| a[y * w..(y + 1) * w] != b[y * w..(y + 1) * w]);
    let y0 = rows.next()?;
    let y1 = rows.next_back().unwrap_or(y0) + 1;
    let (mut x0, mut x1) = (w, 0);
    for y in y0..y1 {
        let (ra, rb) = (&a[y * w..(y + 1) * w], &b[y * w..(y + 1) * w]);
        if let Some(first) = (0..w).find(|&x| ra[x] != rb[x]) {
            x0 = x0.min(first);
            let last = (first..w).rev().find(|&x| ra[x] != rb[x]).unwrap_or(first);
            x1 = x1.max(last + 1);
        }
    }
    Some((x0, y0, x1, y1))
}

#[cfg(test)]
mod tests {
    use image::Rgb;

    use super::*;

    #[test]
    fn frames_round_trip_through_a_decoder() {
        let mut a = RgbImage::from_pixel(30, 20, Rgb(palette::FREE));
        let mut enc = GifEncoder::new(Vec::new(), 30, 20, 0.1).unwrap();
        enc.push(&a).unwrap();
        for x in 5..9 {
            a.put_pixel(x, 7, Rgb(palette::LEADER));
        }
        enc.push(&a).unwrap();
        enc.push(&a).unwrap(); // identical: lengthens the second frame
        assert!(enc.push(&RgbImage::new(3, 3)).is_err());
        assert_eq!(enc.frames(), 3);
        let bytes = enc.finish().unwrap();

        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::Indexed);
        let mut dec = opts.read_info(bytes.as_slice()).unwrap();
        let f1 = dec.read_next_frame().unwrap().unwrap().clone();
        assert_eq!((f1.width, f1.height, f1.delay), (30, 20, 10));
        let f2 = dec.read_next_frame().unwrap().unwrap().clone();
        assert_eq!((f2.left, f2.top, f2.width, f2.height, f2.delay), (5, 7, 4, 1, 20));
        assert!(f2.buffer.iter().all(|&i| i == palette::nearest(palette::LEADER)));
        assert_eq!(f2.transparent, Some(transparent()));
        assert!(dec.read_next_frame().unwrap().is_none());
    }

    #[test]
    fn oversized_frames_are_refused() {
        assert!(GifEncoder::new(Vec::new(), 70_000, 10, 0.1).is_err());
        assert!(GifEncoder::new(Vec::new(), 0, 10, 0.1).is_err());
    }
}
