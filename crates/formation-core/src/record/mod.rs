//! Recordings: a run written as an MCAP file that Foxglove opens, and read back.
//!
//! Messages are JSON (`json` message encoding) with JSON Schemas (`jsonschema`) stored in the
//! file, after Foxglove's message reference, on these topics, all in the [`FRAME`] frame
//! and with log time = simulated time (ns):
//!
//! | topic          | schema                     | when                    |
//! |----------------|----------------------------|-------------------------|
//! | `/world`       | `foxglove.Grid`            | once, at the start      |
//! | `/robots`      | `foxglove.SceneUpdate`     | every recorded state    |
//! | `/links`       | `foxglove.SceneUpdate`     | every recorded state    |
//! | `/sonar`       | `foxglove.SceneUpdate`     | every recorded state    |
//! | `/leader/path` | `foxglove.SceneUpdate`     | at the start and when the path changes |
//! | `/tf`          | `foxglove.FrameTransforms` | every recorded state    |
//! | `/metrics`     | `formation.Metrics`        | every recorded state    |
//!
//! A metadata record named [`METADATA`] holds the effective scenario (`scenario`, TOML), the
//! `seed`, `dt`, the crate `version` and the team's size. Chunks are zstd-compressed at a
//! fixed level on one thread and the wall-clock time is not recorded, so the same run
//! writes the same bytes.

mod error;
pub mod message;
mod reader;
pub mod schema;
mod writer;

pub use error::RecordError;
pub use reader::Recording;
pub use writer::{RecordSummary, Recorder};

/// The builders of the messages a recording carries, one a topic, for other sinks of the
/// same messages (the CLI's live server). Each stamps its message with time `t`.
pub mod build {
    pub use super::writer::{leader_path, links, metrics, robots, sonar, transforms, world_grid};
}

/// The fixed frame every message is expressed in.
pub const FRAME: &str = "world";

/// Name of the metadata record.
pub const METADATA: &str = "formation";

/// Topic names.
pub mod topic {
    /// The occupancy grid.
    pub const WORLD: &str = "/world";
    /// Robot bodies.
    pub const ROBOTS: &str = "/robots";
    /// Active links.
    pub const LINKS: &str = "/links";
    /// Sonar rays.
    pub const SONAR: &str = "/sonar";
    /// The leader's remaining path.
    pub const LEADER_PATH: &str = "/leader/path";
    /// Robot frames.
    pub const TF: &str = "/tf";
    /// Metrics so far.
    pub const METRICS: &str = "/metrics";
    /// Every topic, in the order a state writes them.
    pub const ALL: [&str; 7] = [WORLD, LEADER_PATH, ROBOTS, LINKS, SONAR, TF, METRICS];
}

#[cfg(test)]
mod tests;
