//! The soak (issue 13): one million steps of a 50-follower team looping through the
//! obstacles of `worlds/thesis/test09_10.png`, a mixed team (every fifth follower
//! differential), random forces and sonar noise on. Every 100 000 steps it samples the
//! resident memory (VmRSS of /proc/self/status), the stepping rate and the state, which must
//! hold no NaN or infinity. Memory must stay flat: `step` allocates nothing in steady state.
//!
//! Not a test (it takes minutes): `scripts/soak.sh` builds it in release and runs it.
//!
//! ```text
//! cargo run --release -p formation-core --example soak -- [STEPS] [EVERY]
//! ```
//!
//! Exit 0 when the state stayed finite and the RSS grew by less than 1 MiB between the
//! first and the last sample; exit 1 otherwise.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use formation_core::{Scenario, Simulation};

/// The loop the leader drives (m): along the bottom, then back through the 5 m gap between
/// the disc and the rectangle.
const LOOP: [[f64; 2]; 5] = [[8.0, 10.0], [34.0, 6.0], [36.0, 16.0], [20.0, 19.5], [8.0, 20.0]];

fn scenario() -> Scenario {
    let overrides: String = (1..=50)
        .filter(|i| i % 5 == 0)
        .map(|i| format!("[[robots.overrides]]\nrobot = {i}\nkind = \"differential\"\nlateral_damping = 2.0\n"))
        .collect();
    let text = format!(
        "[world]\nmap = \"test09_10.png\"\nresolution = 0.1\n\
         {overrides}\
         [leader]\npath = {LOOP:?}\nspeed = 1.0\n\
         [links.leader]\nxi = 0.02\nd0 = 4.0\nd1 = 100.0\n\
         [links.vehicle]\nxi = 0.5\nd0 = 2.0\nd1 = 4.0\nbump = {{ a = 3.0, b = 4.0 }}\n\
         [random]\nmin = -2.0\nmax = 2.0\n[sonar]\nnoise_std = 0.02\n\
         [sim]\ndt = 0.01\nseed = 13\n\
         [team]\nleader = [10.0, 20.0]\nfollowers = 50\nlayout = \"hex\"\nspacing = 2.0\n"
    );
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis");
    Scenario::from_toml(&text, "soak.toml", &base, &[]).unwrap_or_else(|e| panic!("soak scenario: {e}"))
}

/// Resident memory (KiB), from /proc/self/status.
fn rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn finite(sim: &Simulation) -> bool {
    let vecs = sim.positions().into_iter().chain(sim.velocities()).chain(sim.hp_positions());
    vecs.chain([sim.leader_position()]).all(|p| p[0].is_finite() && p[1].is_finite())
        && sim.headings().iter().all(|h| h.is_finite())
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let steps: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
    let every: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let mut sim = Simulation::new(&scenario()).unwrap_or_else(|e| panic!("soak world: {e}"));
    println!(
        "soak: {} bodies ({} followers), {steps} steps, sample every {every}, {} rayon threads",
        sim.n_robots(),
        sim.n_followers(),
        rayon::current_num_threads()
    );
    println!(
        "{:>9} {:>10} {:>9} {:>6} {:>14} {:>10} {:>10} {:>6}",
        "step", "rss_kib", "steps/s", "loops", "leader_m", "min_clr_m", "collisions", "finite"
    );
    let mut samples = Vec::new();
    let mut ok = true;
    let mut loops = 0u64;
    let started = Instant::now();
    let mut last = Instant::now();
    let mut done = 0;
    while done < steps {
        let chunk = every.min(steps - done);
        for _ in 0..chunk {
            if sim.driver().next_waypoint() >= LOOP.len() {
                loops += 1;
                // A fresh copy of the loop: the driver starts again from its first waypoint.
                let _ = sim.set_leader_path(LOOP.to_vec());
            }
            sim.step();
        }
        done += chunk;
        let rate = chunk as f64 / last.elapsed().as_secs_f64();
        last = Instant::now();
        let rss = rss_kib().unwrap_or(0);
        let fin = finite(&sim);
        ok &= fin;
        let m = sim.metrics();
        let l = sim.leader_position();
        println!(
            "{done:>9} {rss:>10} {rate:>9.0} {loops:>6} {:>14} {:>10.4} {:>10} {fin:>6}",
            format!("({:.1}, {:.1})", l[0], l[1]),
            m.min_obstacle_clearance_m.unwrap_or(f64::NAN),
            m.collisions
        );
        samples.push(rss);
        if !fin {
            break;
        }
    }
    let total = started.elapsed().as_secs_f64();
    let (first, last) = (samples.first().copied().unwrap_or(0), samples.last().copied().unwrap_or(0));
    let growth = last as i64 - first as i64;
    println!(
        "soak: {done} steps in {total:.1} s ({:.0} steps/s); RSS {first} → {last} KiB ({growth:+} KiB); {}",
        done as f64 / total,
        if ok { "state finite throughout" } else { "NON-FINITE STATE" }
    );
    println!("metrics: {:?}", sim.metrics());
    if ok && growth < 1024 { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}
