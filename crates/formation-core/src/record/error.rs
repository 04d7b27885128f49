//! Errors of recordings: writing them, and reading them back.

use std::path::PathBuf;

/// Errors raised while writing or reading an MCAP recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file (or its temporary sibling) could not be created, written, renamed or read.
    #[error("{path}: {source}")]
    Io {
        /// The recording.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The MCAP container could not be written, or is not a valid MCAP file.
    #[error("{path}: MCAP: {source}")]
    Mcap {
        /// The recording.
        path: PathBuf,
        /// What the MCAP library said.
        source: mcap::McapError,
    },
    /// The file is MCAP but not a formation recording, or one of its messages is malformed.
    #[error("{path}: {message}")]
    Format {
        /// The recording.
        path: PathBuf,
        /// What is wrong, naming the topic and time.
        message: String,
    },
}
