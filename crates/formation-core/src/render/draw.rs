//! A figure as a list of shapes in pixels (y down), drawn in order: the one description that
//! the SVG writer ([`super::svg`]) and the rasteriser ([`super::raster`]) both render, so
//! that the vector and the bitmap figure show the same thing.

/// An RGB colour.
pub(crate) type Rgb = [u8; 3];

/// A point (px).
pub(crate) type Px = [f32; 2];

/// Whether a point can be drawn: a diverged run's NaN or infinite points are left out, by
/// the SVG writer and the rasteriser alike.
pub(crate) fn finite(p: &Px) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// How a shape's outline is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pen {
    pub colour: Rgb,
    /// Width (px).
    pub width: f32,
    pub opacity: f32,
    /// Dash and gap lengths (px), or solid.
    pub dash: Option<[f32; 2]>,
}

impl Pen {
    pub fn solid(colour: Rgb, width: f32) -> Self {
        Self { colour, width, opacity: 1.0, dash: None }
    }
    pub fn dashed(colour: Rgb, width: f32, dash: [f32; 2]) -> Self {
        Self { dash: Some(dash), ..Self::solid(colour, width) }
    }
}

/// Where a text's anchor point lies along it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Anchor {
    Start,
    Middle,
    End,
}

/// What is drawn.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Shape {
    /// An axis-aligned rectangle: left, top, width, height.
    Rect([f32; 4]),
    /// A circle: centre, radius.
    Circle(Px, f32),
    /// Straight segments joining the points in turn.
    Polyline(Vec<Px>),
    /// Separate segments sharing one pen (links, sonar rays, heading marks).
    Segments(Vec<[Px; 2]>),
    /// Text on a baseline: its anchor point, size (px a em), anchor, turned a quarter
    /// anticlockwise (a y-axis label).
    Text { at: Px, text: String, size: f32, anchor: Anchor, turned: bool },
}

/// A shape with its paint.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Item {
    pub shape: Shape,
    /// Fill colour and opacity.
    pub fill: Option<(Rgb, f32)>,
    pub pen: Option<Pen>,
    /// Drawn inside the axes only.
    pub clip: bool,
    /// Pixel-aligned and not anti-aliased (map cells: no seams between neighbours).
    pub crisp: bool,
    /// What it shows, for SVG readers and tests (`class`).
    pub class: &'static str,
}

impl Item {
    fn new(shape: Shape, class: &'static str) -> Self {
        Self { shape, fill: None, pen: None, clip: false, crisp: false, class }
    }
    pub fn filled(shape: Shape, colour: Rgb, class: &'static str) -> Self {
        Self { fill: Some((colour, 1.0)), ..Self::new(shape, class) }
    }
    pub fn stroked(shape: Shape, pen: Pen, class: &'static str) -> Self {
        Self { pen: Some(pen), ..Self::new(shape, class) }
    }
    pub fn text(at: Px, text: impl Into<String>, size: f32, anchor: Anchor, class: &'static str) -> Self {
        let shape = Shape::Text { at, text: text.into(), size, anchor, turned: false };
        Self::filled(shape, super::palette::TEXT, class)
    }
    /// The same, with an outline too.
    pub fn outlined(mut self, pen: Pen) -> Self {
        self.pen = Some(pen);
        self
    }
    /// The same, inside the axes only.
    pub fn clipped(mut self) -> Self {
        self.clip = true;
        self
    }
}

/// A figure: its size and its shapes, bottom first, with the axes' rectangle that clipped
/// shapes stay inside.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Drawing {
    pub width: u32,
    pub height: u32,
    /// Left, top, width, height (px).
    pub axes: [f32; 4],
    pub items: Vec<Item>,
}
