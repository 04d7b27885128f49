//! The scaling table of issue "scale" (benches/README.md): time per robot-step at constant
//! density with short links (d1 = 3·d0), sonar on, for growing teams, and the peak RSS.
//!
//! ```text
//! cargo run --release -p formation-core --example scaling -- [N ...] [--steps K] [--no-sonar]
//!     [--contacts none|resolve] [--d1 M] [--set KEY=VALUE ...]
//! ```
//!
//! `--d1 1000` links every pair (the all-pairs pass); `--set sim.kernel=portable` (or
//! `avx2`, `avx512`) picks the pair kernel. The first line says which kernel ran and what the
//! CPU has.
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
const USAGE: &str =
    "usage: scaling [N ...] [--steps K] [--no-sonar] [--contacts none|resolve] [--d1 M] [--set KEY=VALUE ...]";

/// The CPU's model name and its vector extensions, as `/proc/cpuinfo` gives them (Linux).
pub fn cpu_line() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model =
        info.lines().find_map(|l| l.strip_prefix("model name")).map_or("?", |m| m.trim_start_matches([' ', '\t', ':']));
    let flags: Vec<&str> =
        info.lines().find_map(|l| l.strip_prefix("flags")).unwrap_or("").split_whitespace().collect();
    let has = |f: &str| if flags.contains(&f) { "yes" } else { "no" };
    format!("{model}: avx512f {}, avx2 {}, fma {}", has("avx512f"), has("avx2"), has("fma"))
}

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
    let mut d1 = 3.0 * PITCH;
    let mut set = Vec::new();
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
            "--d1" => d1 = args.next().and_then(|s| s.parse().ok()).unwrap_or_else(|| refuse("--d1 takes metres")),
            "--set" => {
                let kv = args.next().unwrap_or_else(|| refuse("--set takes KEY=VALUE"));
                let (k, v) = kv.split_once('=').unwrap_or_else(|| refuse("--set takes KEY=VALUE"));
                let v = if v.parse::<f64>().is_ok() || v == "true" || v == "false" {
                    v.to_string()
                } else {
                    format!("{v:?}")
                };
                set.push((k.to_string(), v));
            }
            "--contacts" => contacts = args.next().unwrap_or_else(|| refuse("--contacts takes none or resolve")),
            n => sizes.push(n.parse::<usize>().unwrap_or_else(|_| refuse(&format!("{n:?} is not a robot count")))),
        }
    }
    if sizes.is_empty() {
        sizes = vec![1_000, 10_000, 100_000];
    }
    let threads = rayon::current_num_threads();
    let on = if sonar { "on" } else { "off" };
    set.push(("physics.contacts".to_string(), format!("{contacts:?}")));
    println!("# {}", cpu_line());
    println!(
        "threads {threads}, {steps} timed steps a size (median), d0 = {PITCH} m, d1 = {d1} m, sonar {on}, contacts {contacts}"
    );
    println!("| N | kernel | build (s) | ms / step | ns / robot-step | steps / s | robot-steps / s | peak RSS (MiB) |");
    println!("|---|---|---|---|---|---|---|---|");
    for n in sizes {
        let t0 = Instant::now();
        let (map, text) = lattice::scenario(n, d1, sonar);
        let s = Scenario::from_toml(&text, "scaling.toml", std::path::Path::new("/"), &set)
            .unwrap_or_else(|e| refuse(&e.to_string()));
        // `--set` can make the team impossible (a radius that puts robots in the pillars).
        let mut sim = Simulation::new(&s).unwrap_or_else(|e| refuse(&e.to_string()));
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
            "| {n} | {} | {build:.2} | {ms:.2} | {:.0} | {:.1} | {:.3e} | {rss} |",
            s.sim.kernel.resolved().name(),
            ms * 1e6 / n as f64,
            1e3 / ms,
            n as f64 * 1e3 / ms
        );
        assert!(sim.positions().iter().all(|p| p[0].is_finite() && p[1].is_finite()));
        let _ = std::fs::remove_file(map);
    }
}
