//! Figures: `run --png/--gif` while a run goes, and `formation-cli render RUN.mcap`, which
//! redraws them from a recording.

use std::path::{Path, PathBuf};

use clap::Args;
use formation_core::Simulation;
use formation_core::record::Recording;
use formation_core::render::{Frame, GifEncoder, LinkKind, Map, Renderer, Scene, Tracks, encode_png};

use crate::output::{Output, check_outputs, write_atomic};
use crate::{Failure, interrupted};

/// Widths (px) a figure may have.
const WIDTHS: std::ops::RangeInclusive<u32> = 16..=16384;

/// Figure options shared by `run` and `render`.
#[derive(Debug, Args)]
pub struct FigureArgs {
    /// Write a PNG of the final state, with the robots' tracks.
    #[arg(long, value_name = "FILE.png")]
    png: Option<PathBuf>,
    /// Write an animated GIF of the run.
    #[arg(long, value_name = "FILE.gif")]
    gif: Option<PathBuf>,
    /// Put every K-th state in the GIF: steps for `run` (default 10), recorded states for
    /// `render` (default 1).
    #[arg(long, value_name = "K")]
    gif_every: Option<u64>,
    /// Width of the PNG and GIF (px); the height follows the map.
    #[arg(long, value_name = "W", default_value_t = 800)]
    png_width: u32,
}

impl FigureArgs {
    fn wanted(&self) -> bool {
        self.png.is_some() || self.gif.is_some()
    }

    /// The figure files asked for, for [`crate::output::check_outputs`].
    pub fn outputs(&self) -> Vec<Output<'_>> {
        let png = self.png.as_deref().map(|path| Output { flag: "--png", path, ext: "png" });
        let gif = self.gif.as_deref().map(|path| Output { flag: "--gif", path, ext: "gif" });
        png.into_iter().chain(gif).collect()
    }

    /// Checks the numbers; returns the GIF cadence.
    fn check(&self, default_every: u64) -> Result<u64, Failure> {
        if !WIDTHS.contains(&self.png_width) {
            return Err(Failure::Input(format!(
                "--png-width {}: expected {} to {} pixels",
                self.png_width,
                WIDTHS.start(),
                WIDTHS.end()
            )));
        }
        match self.gif_every.unwrap_or(default_every) {
            0 => Err(Failure::Input("--gif-every must be at least 1".into())),
            k => Ok(k),
        }
    }
}

/// Tracks kept about half a pixel apart: finer detail cannot show.
fn tracks_for(map: &Map, width: u32) -> Tracks {
    Tracks::new(0.5 * map.extent()[0] / f64::from(width))
}

fn png_bytes(img: &formation_core::render::RgbImage) -> Result<Vec<u8>, Failure> {
    encode_png(img).map_err(|e| Failure::Other(e.into()))
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    write_atomic(path, |w| w.write_all(bytes)).map_err(Failure::Other)
}

/// The figures of a running simulation: tracks every step, a GIF frame every K-th.
pub struct Figures<'a> {
    args: &'a FigureArgs,
    renderer: Renderer,
    tracks: Tracks,
    gif: Option<GifEncoder<Vec<u8>>>,
    every: u64,
    last_frame: Option<u64>,
}

impl<'a> Figures<'a> {
    /// `None` when neither `--png` nor `--gif` was given.
    pub fn new(args: &'a FigureArgs, sim: &Simulation) -> Result<Option<Self>, Failure> {
        let every = args.check(10)?;
        if !args.wanted() {
            return Ok(None);
        }
        let map = Map::from_world(sim.world());
        let tracking = sim.scenario().tracking.mode != formation_core::scenario::TrackingMode::Off;
        let goal = sim.scenario().goal.is_some();
        let renderer = Renderer::new(&map, &Frame { tracking, goal, ..Frame::with_width(args.png_width) });
        let gif = match &args.gif {
            Some(_) => {
                let (w, h) = renderer.size();
                let frame_time = sim.scenario().sim.dt * every as f64;
                Some(GifEncoder::new(Vec::new(), w, h, frame_time).map_err(|e| Failure::Input(format!("--gif: {e}")))?)
            }
            None => None,
        };
        Ok(Some(Self { args, renderer, tracks: tracks_for(&map, args.png_width), gif, every, last_frame: None }))
    }

    fn frame(&mut self, sim: &Simulation) -> Result<(), Failure> {
        if let Some(gif) = self.gif.as_mut()
            && self.last_frame != Some(sim.steps_taken())
        {
            let img = self.renderer.draw(&Scene::from_simulation(sim), &self.tracks);
            gif.push(&img).map_err(|e| Failure::Other(e.into()))?;
            self.last_frame = Some(sim.steps_taken());
        }
        Ok(())
    }

    /// Takes in the state before step `k` (call it once a step).
    pub fn observe(&mut self, sim: &Simulation, k: u64) -> Result<(), Failure> {
        self.tracks.record(sim);
        if k.is_multiple_of(self.every) { self.frame(sim) } else { Ok(()) }
    }

    /// Draws the final state and writes the files.
    pub fn finish(mut self, sim: &Simulation) -> Result<(), Failure> {
        self.tracks.record(sim);
        self.frame(sim)?;
        if let Some(path) = &self.args.png {
            let img = self.renderer.draw(&Scene::from_simulation(sim), &self.tracks);
            write_file(path, &png_bytes(&img)?)?;
        }
        if let (Some(path), Some(gif)) = (&self.args.gif, self.gif.take()) {
            write_file(path, &gif.finish().map_err(|e| Failure::Other(e.into()))?)?;
        }
        Ok(())
    }
}

/// Arguments of `render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// A recording written by `run --record`.
    recording: PathBuf,
    #[command(flatten)]
    figures: FigureArgs,
}

/// `formation-cli render RUN.mcap --png OUT.png [--gif OUT.gif]`.
pub fn render(args: &RenderArgs) -> Result<(), Failure> {
    let every = args.figures.check(1)?;
    if !args.figures.wanted() {
        return Err(Failure::Input("render: give --png FILE.png, --gif FILE.gif or both".into()));
    }
    check_outputs(&args.figures.outputs())?;
    let rec = Recording::read(&args.recording).map_err(|e| Failure::Input(e.to_string()))?;
    let map = rec.map.as_ref().ok_or_else(|| {
        Failure::Input(format!("{}: no /world grid: not a formation recording", args.recording.display()))
    })?;
    let width = args.figures.png_width;
    let tracking =
        rec.frames.iter().flat_map(|f| &f.links).any(|l| matches!(l.kind, LinkKind::Tracking | LinkKind::Broken));
    let goal = rec.frames.iter().any(|f| f.goal.is_some());
    let renderer = Renderer::new(map, &Frame { tracking, goal, ..Frame::with_width(width) });
    let mut tracks = tracks_for(map, width);
    let mut gif = match &args.figures.gif {
        Some(_) => {
            let (w, h) = renderer.size();
            let interval = match rec.frames.as_slice() {
                [a, b, ..] => b.time - a.time,
                _ => 0.1,
            };
            Some(
                GifEncoder::new(Vec::new(), w, h, interval * every as f64)
                    .map_err(|e| Failure::Input(format!("--gif: {e}")))?,
            )
        }
        None => None,
    };
    let last = rec.frames.len() - 1;
    for (k, scene) in rec.frames.iter().enumerate() {
        tracks.push_scene(scene);
        if let Some(g) = gif.as_mut()
            && ((k as u64).is_multiple_of(every) || k == last)
        {
            g.push(&renderer.draw(scene, &tracks)).map_err(|e| Failure::Other(e.into()))?;
        }
        if interrupted() {
            return Err(Failure::Interrupted);
        }
    }
    if let Some(path) = &args.figures.png {
        write_file(path, &png_bytes(&renderer.draw(&rec.frames[last], &tracks))?)?;
    }
    if let (Some(path), Some(g)) = (&args.figures.gif, gif) {
        write_file(path, &g.finish().map_err(|e| Failure::Other(e.into()))?)?;
    }
    Ok(())
}
