//! Shared by the fuzz targets: a scratch folder on tmpfs, since the loaders read files.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A folder of this process's own (on /dev/shm when there is one, so writes stay in memory).
pub fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = if Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
        let dir = base.join(format!("formation-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir
    })
}

/// Writes `bytes` to `name` in the scratch folder and returns its path.
pub fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let path = scratch().join(name);
    std::fs::write(&path, bytes).expect("scratch write");
    path
}

/// Every error the loaders return must be one line (the CLI prints it as is).
pub fn one_line(e: &impl std::fmt::Display) {
    let s = e.to_string();
    assert!(!s.contains('\n'), "multi-line error: {s:?}");
}
