//! `formation-cli run`: one scenario, a summary on stdout, optional output files.

use std::io::Write;
use std::ops::ControlFlow;
use std::path::PathBuf;

use clap::Args;
use formation_core::error::fixed;
use formation_core::record::Recorder;
use formation_core::{MetricValue, Metrics, Simulation};

use crate::output::{Output, check_outputs, print, write_atomic};
use crate::render::{FigureArgs, Figures};
use crate::{Failure, ScenarioArgs, interrupted, pool};

/// Arguments of `run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Steps to run (overrides `sim.steps`).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    steps: Option<u64>,
    /// Seed (overrides `sim.seed`; any u64, also beyond the 2^63 − 1 a TOML file can hold).
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write the metrics as JSON.
    #[arg(long, value_name = "FILE.json")]
    metrics: Option<PathBuf>,
    /// Write a CSV trajectory: time, robot, x, y, vx, vy, heading.
    #[arg(long, value_name = "FILE.csv")]
    trajectory: Option<PathBuf>,
    /// Record every K-th step in the trajectory and the recording (and the last step).
    #[arg(long, value_name = "K", default_value_t = 10)]
    record_every: u64,
    /// Write an MCAP recording that Foxglove opens (world, robots, links, sonar, metrics).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    #[command(flatten)]
    figures: FigureArgs,
}

pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let mut overrides = args.scenario.overrides()?;
    if let Some(s) = args.steps {
        if let Some((key, _)) = overrides.iter().find(|(k, _)| k == "sim.steps" || k == "sim") {
            return Err(Failure::Input(format!("--steps and --set {key}: give one of them")));
        }
        overrides.push(("sim.steps".into(), s.to_string()));
    }
    if args.record_every == 0 {
        return Err(Failure::Input("--record-every must be at least 1".into()));
    }
    let files = [(args.metrics.as_deref(), "--metrics", "json"), (args.trajectory.as_deref(), "--trajectory", "csv")];
    let files = files.into_iter().chain([(args.record.as_deref(), "--record", "mcap")]);
    let mut outputs: Vec<Output<'_>> =
        files.filter_map(|(p, flag, ext)| p.map(|path| Output { flag, path, ext })).collect();
    outputs.extend(args.figures.outputs());
    check_outputs(&outputs)?;
    let mut scenario = formation_core::Scenario::from_file(&args.scenario.scenario, &overrides)
        .map_err(formation_core::Error::from)?;
    // Set after parsing: a TOML integer stops at 2^63 − 1, a seed does not.
    if let Some(s) = args.seed {
        scenario.sim.seed = s;
    }
    let mut sim = Simulation::new(&scenario)?;
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    let steps = sim.scenario().sim.steps;
    let mut trajectory = args.trajectory.as_ref().map(|_| Vec::<u8>::new());
    let mut last_row = None;
    let pool = pool(args.threads)?;
    let mut figures = Figures::new(&args.figures, &sim)?;
    // Dropped on an error below, the recorder still finishes its file.
    let mut recorder = match &args.record {
        Some(path) => Some(Recorder::create(path, &sim).map_err(|e| Failure::Other(e.into()))?),
        None => None,
    };
    let record_error = |e: formation_core::record::RecordError| Failure::Other(e.into());
    pool.install(|| -> Result<(), Failure> {
        // Before each step: the trajectory's and the recording's rows, the figures' frames.
        let ended = sim.run_observed(steps, |sim, k| {
            let mut keep = || -> Result<(), Failure> {
                if k % args.record_every == 0 {
                    if let Some(buf) = trajectory.as_mut() {
                        trajectory_rows(sim, buf);
                        last_row = Some(k);
                    }
                    if let Some(r) = recorder.as_mut() {
                        r.record(sim).map_err(record_error)?;
                    }
                }
                figures.as_mut().map_or(Ok(()), |f| f.observe(sim, k))
            };
            match keep() {
                Err(e) => ControlFlow::Break(Some(e)),
                Ok(()) if interrupted() => ControlFlow::Break(None),
                Ok(()) => ControlFlow::Continue(()),
            }
        });
        match ended {
            Err((_, Some(e))) => Err(e),
            Ok(_) | Err((_, None)) => Ok(()),
        }
    })?;
    let n = sim.steps_taken();
    if let Some(buf) = trajectory.as_mut()
        && last_row != Some(n)
        && (n % args.record_every == 0 || n == steps)
    {
        trajectory_rows(&sim, buf);
    }
    if let Some(mut r) = recorder.take() {
        // The last state always ends the recording (recording it twice is a no-op).
        r.record(&sim).map_err(record_error)?;
        r.finish().map_err(record_error)?;
    }
    if let Some(f) = figures.take() {
        f.finish(&sim)?;
    }
    let metrics = sim.metrics();
    if let (Some(path), Some(buf)) = (&args.trajectory, &trajectory) {
        write_atomic(path, |w| {
            w.write_all(b"time,robot,x,y,vx,vy,heading\n")?;
            w.write_all(buf)
        })?;
    }
    if let Some(path) = &args.metrics {
        let json = serde_json::to_string_pretty(&metrics).map_err(anyhow::Error::from)?;
        write_atomic(path, |w| writeln!(w, "{json}"))?;
    }
    print(&summary(&args.scenario.scenario.display().to_string(), &metrics));
    if interrupted() {
        return Err(Failure::Interrupted);
    }
    Ok(())
}

fn trajectory_rows(sim: &Simulation, buf: &mut Vec<u8>) {
    let t = sim.time();
    let (p, v, h) = (sim.positions(), sim.velocities(), sim.headings());
    for i in 0..p.len() {
        let _ = writeln!(buf, "{t},{i},{},{},{},{},{}", p[i][0], p[i][1], v[i][0], v[i][1], h[i]);
    }
}

/// The human summary: one line of sizes and speed, then the metrics.
pub fn summary(name: &str, m: &Metrics) -> String {
    let rate = if m.wall_time_s > 0.0 { m.steps as f64 / m.wall_time_s } else { 0.0 };
    let head = format!("{} s simulated in {:.3} s ({rate:.0} steps/s)", fixed(m.sim_time_s, 2), m.wall_time_s);
    summary_with(name, &head, m)
}

/// The summary of a live run that lasted `elapsed` seconds: how long it ran, and what share
/// of that the stepping took.
pub fn summary_live(name: &str, m: &Metrics, elapsed: f64) -> String {
    let busy = if elapsed > 0.0 { 100.0 * m.wall_time_s / elapsed } else { 0.0 };
    let head = format!(
        "{} s simulated live over {elapsed:.2} s (stepping took {:.3} s, {busy:.1} % of it)",
        fixed(m.sim_time_s, 2),
        m.wall_time_s
    );
    summary_with(name, &head, m)
}

/// The first line (sizes, then `head`) and the metrics.
fn summary_with(name: &str, head: &str, m: &Metrics) -> String {
    let mut s = format!("{name}: {} robots ({} followers), {} steps, {head}\n", m.n_robots, m.n_followers, m.steps);
    for (k, v) in m.entries() {
        if matches!(k, "n_robots" | "n_followers" | "steps" | "sim_time_s" | "wall_time_s") {
            continue;
        }
        match v {
            MetricValue::Int(i) => s += &format!("  {k:<26} {i}\n"),
            MetricValue::Float(f) => s += &format!("  {k:<26} {}\n", fixed(f, 4)),
        }
    }
    s
}
