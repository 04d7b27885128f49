//! `formation-cli`: batch runs of formation scenarios (README.md, docs/ARCHITECTURE.md).
//!
//! A thin binary over `formation-core`. Exit codes: 0 success, 1 a failure that is not the
//! input's fault, 2 bad input (one line naming the file, key or pixel; a usage error as clap
//! words it, with its suggestions), 130 interrupted.

mod output;
mod render;
mod run;
#[cfg(feature = "serve")]
mod serve;
mod sweep;
mod validate;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Args, Parser, Subcommand};
use formation_core::error::printable;

/// Multi-robot formation control with artificial potential fields.
#[derive(Debug, Parser)]
#[command(name = "formation-cli", version, about, arg_required_else_help = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one scenario and print a summary.
    Run(run::RunArgs),
    /// Load and check a scenario.
    Validate(validate::ValidateArgs),
    /// Redraw figures (PNG, GIF) from a recording made by `run --record`.
    Render(render::RenderArgs),
    /// Run the Cartesian product of `--set KEY=V1,V2,...` values × seeds, one CSV row a run.
    Sweep(sweep::SweepArgs),
    /// Run a scenario live: Foxglove WebSocket on --port, the bundled page on --http-port.
    #[cfg(feature = "serve")]
    Serve(serve::ServeArgs),
}

/// Options every command that loads a scenario shares.
#[derive(Debug, Args)]
struct ScenarioArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Override a scenario value by its dotted key, e.g. `links.vehicle.xi=0.4` (repeatable).
    #[arg(long = "set", value_name = "KEY=V")]
    set: Vec<String>,
}

impl ScenarioArgs {
    /// The `--set` pairs, split at the first `=`.
    fn overrides(&self) -> Result<Vec<(String, String)>, Failure> {
        self.set
            .iter()
            .map(|kv| match kv.split_once('=') {
                Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
                _ => Err(Failure::Input(format!("--set {kv}: expected KEY=VALUE"))),
            })
            .collect()
    }
}

/// How a command failed, which decides the exit code.
#[derive(Debug)]
enum Failure {
    /// Bad input: exit 2.
    Input(String),
    /// Anything else (an output file that cannot be written): exit 1.
    Other(anyhow::Error),
    /// Ctrl-C: exit 130, after the files were finished.
    Interrupted,
}

impl From<formation_core::Error> for Failure {
    fn from(e: formation_core::Error) -> Self {
        Failure::Input(e.to_string())
    }
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}

/// Set by Ctrl-C; long loops poll it and finish their files.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

/// Most workers `--threads` may ask for: each one is an OS thread that every parallel pass
/// wakes, so far more than the cores only slows a run down.
const THREADS_MAX: usize = 1024;

/// A rayon pool of `threads` workers (`None`: all cores).
fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, Failure> {
    match threads {
        Some(0) => return Err(Failure::Input("--threads must be at least 1".into())),
        Some(t) if t > THREADS_MAX => {
            return Err(Failure::Input(format!("--threads {t}: at most {THREADS_MAX}")));
        }
        _ => {}
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::Other(anyhow::anyhow!("cannot start the thread pool: {e}")))
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Help and version go to stdout as clap prints them; a usage error is one line.
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        // A usage error in clap's own words, suggestions and usage line included; bare
        // `formation-cli` prints the help. Both on stderr, exit 2.
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(2);
        }
    };
    // Without a handler Ctrl-C kills the process mid-write; if it cannot be installed
    // (no signal support) the run still works, it just is not interruptible cleanly.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::Relaxed));
    let result = match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Validate(args) => validate::validate(&args),
        Command::Render(args) => render::render(&args),
        Command::Sweep(args) => sweep::sweep(&args),
        #[cfg(feature = "serve")]
        Command::Serve(args) => serve::serve(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(msg)) => {
            eprintln!("error: {}", printable(&msg));
            ExitCode::from(2)
        }
        Err(Failure::Other(e)) => {
            eprintln!("error: {}", printable(&format!("{e:#}")));
            ExitCode::from(1)
        }
        Err(Failure::Interrupted) => {
            eprintln!("interrupted");
            ExitCode::from(130)
        }
    }
}
