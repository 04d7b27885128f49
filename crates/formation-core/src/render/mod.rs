//! Figures: a run drawn like the thesis' figures (world, robots, links, tracks, sonar rays)
//! with axes in metres and a legend, as SVG, anti-aliased PNG stills and GIF animations.
//!
//! What is drawn is a [`Scene`], one instant of a run, taken from a [`Simulation`] by
//! [`Scene::from_simulation`] or read back from a recording ([`crate::record::Recording`]);
//! the world is a [`Map`]. A [`Renderer`] lays out a figure of the map once, as a list of
//! shapes (`draw`), and then adds each scene's: the SVG writer (`svg`) and the rasteriser
//! (`raster`, tiny-skia) render the same list, so the vector and the bitmap figures agree.
//! Text is set in a bundled subset of DejaVu Sans (`font`). [`render_png`] is the
//! one-call form for a simulation.
//!
//! [`Simulation`]: crate::Simulation

mod draw;
mod error;
mod font;
mod frame;
mod gif;
pub mod palette;
mod raster;
mod scene;
mod svg;

pub use error::RenderError;
pub use frame::{Frame, Layers, Renderer, Shows, encode_png, fit, render_png, valid_view};
pub use gif::GifEncoder;
pub use image::RgbImage;
pub use scene::{Disc, Link, LinkKind, Map, MapCell, Scene, Tracks, colour_groups, union};
