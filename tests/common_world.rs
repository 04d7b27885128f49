//! Shared by the integration tests: blank and walled bitmap worlds written to a temp folder.

#![allow(dead_code)]

use std::path::PathBuf;

/// Writes a `w × h` pixel PNG whose pixel `(x, y)` (from the top-left) has colour `f(x, y)`.
pub fn write_map(name: &str, w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("formation-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Tests run in parallel: every map gets its own file.
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = dir.join(format!("{name}-{k}.png"));
    image::RgbImage::from_fn(w, h, |x, y| image::Rgb(f(x, y))).save(&path).unwrap();
    path
}

/// A blank 60 m × 60 m world at 0.1 m per pixel.
pub fn open_map() -> PathBuf {
    write_map("open", 600, 600, |_, _| [255; 3])
}

/// A scenario text on `map` with the given extra tables.
pub fn scenario_text(map: &std::path::Path, extra: &str) -> String {
    format!("[world]\nmap = {:?}\nresolution = 0.1\n{extra}\n", map.display().to_string())
}
