//! The scaling table of issue "scale" (benches/README.md): time per robot-step at constant
//! density with short links (d1 = 3·d0), sonar on, for growing teams, and the peak RSS.
//!
//! ```text
//! cargo run --release -p formation-core --example scaling -- [N ...] [--steps K] [--no-sonar] [--contacts none|resolve]
//! ```
//!
//! Default sizes 1 000, 10 000, 100 000, in increasing order (so that the peak RSS printed
//! after each size is that size's), on the lattice worlds of `benches/lattice.rs`; every
//! step is timed after 5 warm-up steps, and the median is reported.

use std::time::Instant;

use formation_core::{Scenario, Simulation};

#[path = "lattice.rs"]
mod lattice;

use lattice::PITCH;

/// Peak resident set (KiB), from /proc (Linux).
fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The command line's usage, printed on `--help` and on a bad argument.
const USAGE: &str = "usage: scaling [N ...] [--steps K] [--no-sonar] [--contacts none|resolve]";

/// Prints `message` and the usage, and exits with status 2 (bad input).
fn refuse(message: &str) -> ! {
    eprintln!("scaling: {message}\n{USAGE}");
    std::process::exit(2)
}

fn main() {
    let mut sizes = Vec::new();
    let mut steps = 20usize;
    let mut sonar = true;
    let mut contacts = "resolve".to_string();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "-h" | "--help" => {
                println!("{USAGE}");
                return;
            }
            "--steps" => {
                steps = args.next().and_then(|s| s.parse().ok()).unwrap_or_else(|| refuse("--steps takes a count"))
            }
            "--no-sonar" => sonar = false,
            "--contacts" => contacts = args.next().unwrap_or_else(|| refuse("--contacts takes none or resolve")),
            n => sizes.push(n.parse::<usize>().unwrap_or_else(|_| refuse(&format!("{n:?} is not a robot count")))),
        }
    }
    if sizes.is_empty() {
        sizes = vec![1_000, 10_000, 100_000];
    }
    let threads = rayon::current_num_threads();
    let on = if sonar { "on" } else { "off" };
    println!(
        "threads {threads}, {steps} timed steps a size (median), d0 = {PITCH} m, d1 = 3·d0, sonar {on}, contacts {contacts}"
    );
    println!("| N | build (s) | ms / step | ns / robot-step | steps / s | robot-steps / s | peak RSS (MiB) |");
    println!("|---|---|---|---|---|---|---|");
    for n in sizes {
        let t0 = Instant::now();
        let (map, text) = lattice::scenario(n, 3.0 * PITCH, sonar);
        let set = [("physics.contacts".to_string(), format!("{contacts:?}"))];
        let s = Scenario::from_toml(&text, "scaling.toml", std::path::Path::new("/"), &set)
            .unwrap_or_else(|e| refuse(&e.to_string()));
        let mut sim = Simulation::new(&s).expect("valid team");
        let build = t0.elapsed().as_secs_f64();
        for _ in 0..5 {
            sim.step();
        }
        let mut times: Vec<f64> = (0..steps)
            .map(|_| {
                let t = Instant::now();
                sim.step();
                t.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let ms = times[times.len() / 2] * 1e3;
        let rss = peak_rss_kib().map_or("?".into(), |k| format!("{:.0}", k as f64 / 1024.0));
        println!(
            "| {n} | {build:.2} | {ms:.2} | {:.0} | {:.1} | {:.3e} | {rss} |",
            ms * 1e6 / n as f64,
            1e3 / ms,
            n as f64 * 1e3 / ms
        );
        assert!(sim.positions().iter().all(|p| p[0].is_finite() && p[1].is_finite()));
        let _ = std::fs::remove_file(map);
    }
}
