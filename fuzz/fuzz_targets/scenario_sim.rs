//! Scenario text that loads and builds a simulation on a small fixed world (bitmap, ROS or
//! Moving AI, picked by the `map` the text names), then 30 steps: building never panics and
//! the state stays finite. Catches what validation lets through but the engine cannot take.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use formation_core::scenario::Followers;
use formation_core::{Scenario, Simulation};
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

/// 40 × 30 pixels: a wall block, the leader (red) and three followers (green).
fn bmp() -> Vec<u8> {
    // An uncompressed-deflate PNG by hand would be long; a BMP is simple: 24-bit, bottom-up.
    let (w, h) = (40u32, 30u32);
    let row = (w * 3).div_ceil(4) * 4;
    let size = 54 + row * h;
    let mut b = Vec::with_capacity(size as usize);
    b.extend_from_slice(b"BM");
    b.extend_from_slice(&size.to_le_bytes());
    b.extend_from_slice(&[0; 4]);
    b.extend_from_slice(&54u32.to_le_bytes());
    b.extend_from_slice(&40u32.to_le_bytes());
    b.extend_from_slice(&w.to_le_bytes());
    b.extend_from_slice(&h.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&24u16.to_le_bytes());
    b.extend_from_slice(&[0; 24]);
    for y in (0..h).rev() {
        for x in 0..w {
            let rgb: [u8; 3] = match (x, y) {
                (20..=23, 5..=20) => [0, 0, 0],
                (8, 15) => [255, 0, 0],
                (4, 12) | (5, 18) | (12, 15) => [0, 255, 0],
                _ => [255, 255, 255],
            };
            b.extend_from_slice(&[rgb[2], rgb[1], rgb[0]]);
        }
        b.resize(b.len() + (row - w * 3) as usize, 0);
    }
    b
}

fn world_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        common::write("m.bmp", &bmp());
        let mut pgm = b"P5\n40 30\n255\n".to_vec();
        pgm.extend((0..1200).map(|i| if (i % 40) > 25 && (i / 40) % 7 == 0 { 0 } else { 254 }));
        common::write("m.pgm", &pgm);
        common::write(
            "m.yaml",
            b"image: m.pgm\nresolution: 0.5\norigin: [-3.0, 1.0, 0.0]\nnegate: 0\n\
              occupied_thresh: 0.65\nfree_thresh: 0.196\n",
        );
        let mut map = b"type octile\nheight 30\nwidth 40\nmap\n".to_vec();
        for y in 0..30 {
            map.extend((0..40).map(|x| if x == 30 && y > 3 { b'@' } else { b'.' }));
            map.push(b'\n');
        }
        common::write("m.map", &map);
        common::scratch().to_path_buf()
    })
}

fn finite(v: &[[f64; 2]]) -> bool {
    v.iter().all(|p| p[0].is_finite() && p[1].is_finite())
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let dir = world_dir();
    let Ok(mut s) = Scenario::from_toml(text, "fuzz.toml", dir, &[]) else { return };
    // Keep each run short: placement of huge teams is bounded but slow, and the point here
    // is the physics of odd values, not the cost of big ones.
    match &s.team {
        Some(t) if matches!(&t.followers, Followers::Count(n) if *n > 40) => return,
        Some(t) if matches!(&t.followers, Followers::List(l) if l.len() > 40) => return,
        _ => {}
    }
    if s.sonar.bearings_deg.len() > 32 || s.leader.path.len() > 64 {
        return;
    }
    let ext = s.world.map.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    s.world.map = match ext.as_str() {
        "yaml" | "yml" => "m.yaml",
        "map" => "m.map",
        _ => "m.bmp",
    }
    .into();
    let mut sim = match Simulation::new(&s) {
        Ok(sim) => sim,
        Err(e) => return common::one_line(&e),
    };
    for k in 0..30 {
        sim.step();
        let ok = finite(&sim.positions())
            && finite(&sim.velocities())
            && sim.headings().iter().all(|h| h.is_finite())
            && sim.leader_position().iter().all(|v| v.is_finite());
        assert!(ok, "non-finite state after step {}:\n{}", k + 1, s.to_toml());
    }
    for (name, v) in sim.metrics().entries() {
        if let formation_core::MetricValue::Float(x) = v {
            assert!(!x.is_nan(), "metric {name} is NaN:\n{}", s.to_toml());
        }
    }
});
