//! Figures: a small software rasteriser that draws a run like the thesis' figures (world,
//! robots, links, tracks, sonar rays, a legend and a scale bar), as PNG stills and GIF
//! animations.
//!
//! What is drawn is a [`Scene`], one instant of a run, taken from a [`Simulation`] by
//! [`Scene::from_simulation`] or read back from a recording ([`crate::record::Recording`]);
//! the world is a [`Map`]. A [`Renderer`] rasterises the map once at the chosen width and
//! then draws scenes over it; [`render_png`] is the one-call form for a simulation.
//! Every pixel takes a colour of the fixed [`palette`], so that GIF frames need no
//! quantiser and PNGs of the same run are the same bytes.
//!
//! [`Simulation`]: crate::Simulation

mod canvas;
mod error;
mod font;
mod frame;
mod gif;
pub mod palette;
mod scene;

pub use error::RenderError;
pub use frame::{Frame, Renderer, encode_png, render_png};
pub use gif::GifEncoder;
pub use image::RgbImage;
pub use scene::{Disc, Link, LinkKind, Map, MapCell, Scene, Tracks};
