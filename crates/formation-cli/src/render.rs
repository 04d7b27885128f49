//! Figures: `run --png/--svg/--gif` while a run goes, and `formation-cli render RUN.mcap`,
//! which redraws them from a recording.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use formation_core::Simulation;
use formation_core::record::Recording;
use formation_core::render::{
    Frame, GifEncoder, Layers, Map, Renderer, Scene, Tracks, encode_png, fit, union, valid_view,
};

use crate::output::{Output, check_outputs, write_atomic};
use crate::{Failure, interrupted};

/// Widths (px) a figure may have.
const WIDTHS: std::ops::RangeInclusive<u32> = 16..=16384;

/// What a figure frames when no `--view` is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Fit {
    /// The whole map.
    World,
    /// The robots, their tracks and the leader's path, with a margin.
    Team,
}

/// Figure options shared by `run` and `render`.
#[derive(Debug, Args)]
pub struct FigureArgs {
    /// Write a PNG of the final state, with the robots' tracks (anti-aliased).
    #[arg(long, value_name = "FILE.png")]
    png: Option<PathBuf>,
    /// Write an SVG (vector) figure of the final state, with the robots' tracks.
    #[arg(long, value_name = "FILE.svg")]
    svg: Option<PathBuf>,
    /// Write an animated GIF of the run.
    #[arg(long, value_name = "FILE.gif")]
    gif: Option<PathBuf>,
    /// Put every K-th state in the GIF: steps for `run` (default 10), recorded states for
    /// `render` (default 1).
    #[arg(long, value_name = "K")]
    gif_every: Option<u64>,
    /// Width of the figures (px); the height follows the view.
    #[arg(long, value_name = "W", default_value_t = 800)]
    png_width: u32,
    /// Show the world rectangle x0..x1 × y0..y1 (m), e.g. `--view 0,20,-5,5`.
    #[arg(long, value_name = "X0,X1,Y0,Y1", allow_hyphen_values = true)]
    view: Option<String>,
    /// Frame the whole map (`world`) or the team's tracks with a margin (`team`).
    #[arg(long, value_enum, default_value = "world")]
    fit: Fit,
    /// Draw only these layers (comma-separated): grid, goal, path, tracks, sonar, links,
    /// legend. Robots are always drawn.
    #[arg(long, value_name = "LIST")]
    layers: Option<String>,
    /// A title above the axes (Greek letters work: `--title "ξ = 0.4"`).
    #[arg(long, value_name = "TEXT")]
    title: Option<String>,
}

/// The checked figure options.
struct Options {
    every: u64,
    frame: Frame,
    fit_team: bool,
}

impl FigureArgs {
    fn wanted(&self) -> bool {
        self.png.is_some() || self.svg.is_some() || self.gif.is_some()
    }

    /// The figure files asked for, for [`crate::output::check_outputs`].
    pub fn outputs(&self) -> Vec<Output<'_>> {
        let png = self.png.as_deref().map(|path| Output { flag: "--png", path, ext: "png" });
        let svg = self.svg.as_deref().map(|path| Output { flag: "--svg", path, ext: "svg" });
        let gif = self.gif.as_deref().map(|path| Output { flag: "--gif", path, ext: "gif" });
        png.into_iter().chain(svg).chain(gif).collect()
    }

    /// Checks the options (exit 2 naming the flag).
    fn check(&self, default_every: u64) -> Result<Options, Failure> {
        if !WIDTHS.contains(&self.png_width) {
            return Err(Failure::Input(format!(
                "--png-width {}: expected {} to {} pixels",
                self.png_width,
                WIDTHS.start(),
                WIDTHS.end()
            )));
        }
        let every = match self.gif_every.unwrap_or(default_every) {
            0 => return Err(Failure::Input("--gif-every must be at least 1".into())),
            k => k,
        };
        let mut frame = Frame::with_width(self.png_width);
        if let Some(list) = &self.layers {
            frame.layers = Layers::parse(list).map_err(|e| Failure::Input(format!("--layers {list}: {e}")))?;
        }
        if let Some(text) = &self.view {
            let bad = |why: &str| Failure::Input(format!("--view {text}: {why}"));
            let parts: Vec<f64> = text
                .split(',')
                .map(|s| s.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad("expected four numbers x0,x1,y0,y1 (m)"))?;
            let view: [f64; 4] = parts.try_into().map_err(|_| bad("expected four numbers x0,x1,y0,y1 (m)"))?;
            if !valid_view(&view) {
                return Err(bad("expected finite numbers with x0 < x1 and y0 < y1"));
            }
            frame.view = Some(view);
        }
        frame.title = self.title.clone();
        Ok(Options { every, frame, fit_team: self.view.is_none() && self.fit == Fit::Team })
    }
}

/// Tracks kept about half a pixel apart: finer detail cannot show.
fn tracks_for(map: &Map, width: u32) -> Tracks {
    Tracks::new(0.5 * map.extent()[0] / f64::from(width))
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    write_atomic(path, |w| w.write_all(bytes)).map_err(Failure::Other)?;
    eprintln!("wrote {} ({})", path.display(), size(bytes.len()));
    Ok(())
}

/// `12.3 kB`, `1.4 MB`.
fn size(bytes: usize) -> String {
    match bytes {
        b if b < 10_000 => format!("{b} B"),
        b if b < 10_000_000 => format!("{:.1} kB", b as f64 / 1e3),
        b => format!("{:.1} MB", b as f64 / 1e6),
    }
}

/// Writes the final figures: PNG and SVG of `scene` with `tracks`.
fn write_stills(args: &FigureArgs, renderer: &Renderer, scene: &Scene, tracks: &Tracks) -> Result<(), Failure> {
    if let Some(path) = &args.png {
        let bytes = encode_png(&renderer.draw(scene, tracks)).map_err(|e| Failure::Other(e.into()))?;
        write_file(path, &bytes)?;
    }
    if let Some(path) = &args.svg {
        write_file(path, renderer.svg(scene, tracks).as_bytes())?;
    }
    Ok(())
}

/// A GIF being written, frame by frame.
struct Animation {
    encoder: GifEncoder<Vec<u8>>,
}

impl Animation {
    fn new(renderer: &Renderer, frame_time: f64) -> Result<Self, Failure> {
        let (w, h) = renderer.size();
        let encoder =
            GifEncoder::new(Vec::new(), w, h, frame_time).map_err(|e| Failure::Input(format!("--gif: {e}")))?;
        Ok(Self { encoder })
    }

    fn push(&mut self, renderer: &Renderer, scene: &Scene, tracks: &Tracks) -> Result<(), Failure> {
        self.encoder.push(&renderer.draw(scene, tracks)).map_err(|e| Failure::Other(e.into()))
    }

    fn finish(self, path: &Path) -> Result<(), Failure> {
        let frames = self.encoder.frames();
        let bytes = self.encoder.finish().map_err(|e| Failure::Other(e.into()))?;
        write_file(path, &bytes)?;
        eprintln!("{}: {frames} frames", path.display());
        Ok(())
    }
}

/// The figures of a running simulation: tracks every step, a GIF frame every K-th. With
/// `--fit team` the view is known only at the end, so GIF frames are kept (their scenes and
/// how long each track was) and drawn then.
pub struct Figures<'a> {
    args: &'a FigureArgs,
    map: Map,
    options: Options,
    /// The renderer, when the view is known from the start.
    renderer: Option<Renderer>,
    tracks: Tracks,
    gif: Option<Animation>,
    kept: Vec<(Scene, Vec<usize>)>,
    last_frame: Option<u64>,
    frame_time: f64,
}

impl<'a> Figures<'a> {
    /// `None` when no figure was asked for.
    pub fn new(args: &'a FigureArgs, sim: &Simulation) -> Result<Option<Self>, Failure> {
        let mut options = args.check(10)?;
        if !args.wanted() {
            return Ok(None);
        }
        let map = Map::from_world(sim.world());
        options.frame.shows.include(&Scene::from_simulation(sim));
        options.frame.shows.tracking |= sim.scenario().tracking.mode != formation_core::scenario::TrackingMode::Off;
        options.frame.shows.sonar |= sim.n_bearings() > 0;
        let renderer = (!options.fit_team).then(|| Renderer::new(&map, &options.frame));
        let frame_time = sim.scenario().sim.dt * options.every as f64;
        let gif = match (&args.gif, &renderer) {
            (Some(_), Some(r)) => Some(Animation::new(r, frame_time)?),
            _ => None,
        };
        let tracks = tracks_for(&map, args.png_width);
        Ok(Some(Self { args, map, options, renderer, tracks, gif, kept: Vec::new(), last_frame: None, frame_time }))
    }

    fn frame(&mut self, sim: &Simulation) -> Result<(), Failure> {
        if self.args.gif.is_none() || self.last_frame == Some(sim.steps_taken()) {
            return Ok(());
        }
        let scene = Scene::from_simulation(sim);
        match (&mut self.gif, &self.renderer) {
            (Some(gif), Some(r)) => gif.push(r, &scene, &self.tracks)?,
            _ => self.kept.push((scene, self.tracks.lengths())),
        }
        self.last_frame = Some(sim.steps_taken());
        Ok(())
    }

    /// Takes in the state before step `k` (call it once a step).
    pub fn observe(&mut self, sim: &Simulation, k: u64) -> Result<(), Failure> {
        self.tracks.record(sim);
        if k.is_multiple_of(self.options.every) { self.frame(sim) } else { Ok(()) }
    }

    /// Draws the final state and writes the files.
    pub fn finish(mut self, sim: &Simulation) -> Result<(), Failure> {
        self.tracks.record(sim);
        self.frame(sim)?;
        let last = Scene::from_simulation(sim);
        let renderer = match self.renderer.take() {
            Some(r) => r,
            None => {
                let team =
                    self.kept.iter().fold(union(last.bounds(), self.tracks.bounds()), |b, (s, _)| union(b, s.bounds()));
                let frame = Frame { view: team.map(|b| fit(b, &self.map)), ..self.options.frame.clone() };
                Renderer::new(&self.map, &frame)
            }
        };
        write_stills(self.args, &renderer, &last, &self.tracks)?;
        if let Some(path) = &self.args.gif {
            let mut gif = match self.gif.take() {
                Some(g) => g,
                None => Animation::new(&renderer, self.frame_time)?,
            };
            for (scene, lengths) in &self.kept {
                gif.push(&renderer, scene, &self.tracks.prefix(lengths))?;
            }
            gif.finish(path)?;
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

/// `formation-cli render RUN.mcap --png OUT.png [--svg OUT.svg] [--gif OUT.gif]`.
pub fn render(args: &RenderArgs) -> Result<(), Failure> {
    let mut options = args.figures.check(1)?;
    if !args.figures.wanted() {
        return Err(Failure::Input("render: give --png FILE.png, --svg FILE.svg, --gif FILE.gif or several".into()));
    }
    check_outputs(&args.figures.outputs())?;
    let rec = Recording::read(&args.recording).map_err(|e| Failure::Input(e.to_string()))?;
    let map = rec.map.as_ref().ok_or_else(|| {
        Failure::Input(format!("{}: no /world grid: not a formation recording", args.recording.display()))
    })?;
    let width = args.figures.png_width;
    for scene in &rec.frames {
        options.frame.shows.include(scene);
    }
    if options.fit_team {
        let team = rec.frames.iter().fold(None, |b, s| union(b, s.bounds()));
        options.frame.view = team.map(|b| fit(b, map));
    }
    let renderer = Renderer::new(map, &options.frame);
    let mut tracks = tracks_for(map, width);
    let mut gif = match &args.figures.gif {
        Some(_) => {
            let interval = match rec.frames.as_slice() {
                [a, b, ..] => b.time - a.time,
                _ => 0.1,
            };
            Some(Animation::new(&renderer, interval * options.every as f64)?)
        }
        None => None,
    };
    let last = rec.frames.len() - 1;
    for (k, scene) in rec.frames.iter().enumerate() {
        tracks.push_scene(scene);
        if let Some(g) = gif.as_mut()
            && ((k as u64).is_multiple_of(options.every) || k == last)
        {
            g.push(&renderer, scene, &tracks)?;
        }
        if interrupted() {
            return Err(Failure::Interrupted);
        }
    }
    write_stills(&args.figures, &renderer, &rec.frames[last], &tracks)?;
    if let (Some(path), Some(g)) = (&args.figures.gif, gif) {
        g.finish(path)?;
    }
    Ok(())
}
