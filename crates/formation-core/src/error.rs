//! Error types: one enum per area, gathered in [`Error`].
//!
//! Every message is one line that names the culprit (file, key, line or pixel), so that the
//! CLI can print it as is and exit 2.

use std::path::PathBuf;

/// Errors raised while loading or checking a world (maps, bitmaps, sphere worlds).
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A file a scenario key names could not be read: the key, the value as written, and
    /// the path it resolved to.
    #[error("`{key}` = \"{given}\": cannot read {}: {source}", path.display())]
    Named {
        /// The dotted key, e.g. `world.map`.
        key: &'static str,
        /// The value as the scenario gives it.
        given: String,
        /// The path it resolved to (absolute where the working directory is known).
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The file was read but its content is malformed.
    #[error("{path}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Format {
        /// The file.
        path: PathBuf,
        /// The 1-based line, where the format has lines.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A pixel of a bitmap world is not in the palette, or places a robot badly.
    #[error("{path}: pixel ({x}, {y}): {message}")]
    Pixel {
        /// The bitmap.
        path: PathBuf,
        /// Column, from the left.
        x: u32,
        /// Row, from the top.
        y: u32,
        /// What is wrong.
        message: String,
    },
    /// The world's geometry is impossible (no free cell, overlapping discs, …).
    #[error("{0}")]
    Geometry(String),
}

/// `v` for a one-line message: as Rust prints it at everyday magnitudes, in exponent form
/// (`1e300`, `1e-300`) where that would run to hundreds of digits.
pub fn number(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !v.is_finite() || (1e-5..1e9).contains(&a) { format!("{v}") } else { format!("{v:e}") }
}

/// `message` on one line that a terminal shows as written: control characters (bytes of a
/// binary file quoted in an error, a newline) escaped.
pub fn printable(message: &str) -> String {
    message.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
}

/// `v` with `decimals` decimals for a message or a summary, in exponent form beyond a
/// billion (where fixed notation runs to hundreds of digits).
pub fn fixed(v: f64, decimals: usize) -> String {
    if v.abs() < 1e9 || !v.is_finite() { format!("{v:.decimals$}") } else { format!("{v:.decimals$e}") }
}

/// What a scenario's name in errors ends with when `KEY=VALUE` overrides were applied
/// (`test08.toml (with --set)`).
pub const WITH_OVERRIDES: &str = " (with --set)";

/// Errors raised while reading or validating a scenario file.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The scenario file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// TOML syntax errors and unknown or mistyped keys.
    #[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The file (or `<string>` for scenarios given as text).
        file: String,
        /// The 1-based line of the offending text, where known.
        line: Option<usize>,
        /// What the parser said, on one line.
        message: String,
    },
    /// A key the scenario format does not have (a misspelling, a table that does not take it).
    #[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    UnknownKey {
        /// The file (or `<string>`).
        file: String,
        /// The 1-based line of the key, where known.
        line: Option<usize>,
        /// The dotted key, e.g. `links.vehicle.xii`.
        key: String,
        /// What the parser said, on one line.
        message: String,
    },
    /// A value that parses but is impossible (a negative radius, d1 ≤ d0, NaN, …).
    #[error("{file}: {key}: {message}")]
    Invalid {
        /// The file (or `<string>`).
        file: String,
        /// The dotted key, e.g. `links.vehicle.d1`.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// An override given as `KEY=VALUE` (CLI `--set`, Python dicts) that cannot apply.
    #[error("--set {0}")]
    Override(String),
}

/// Everything that can go wrong in `formation-core`; all of it is the input's fault.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A world could not be loaded.
    #[error(transparent)]
    World(#[from] WorldError),
    /// A scenario could not be loaded.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A command given to a running simulation (operator velocity, new path) is invalid.
    #[error("{0}")]
    Command(String),
}
