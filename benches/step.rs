//! One simulation step at N = 256, 1024, 4096 holonomic (and 1024, 4096 differential) followers in a 60 m × 60 m world with
//! obstacles and sonar on (every pair in range, d1 = 100 m as in the thesis).
//!
//! Group `threads`: the N = 4096 holonomic step on a rayon pool of 1 and of 2 threads, with
//! sonar on (`sonar`) and off (`pairs`: no sensing, so the step is the pair pass plus O(N)
//! bookkeeping, ~0.1 ms of it; the pair pass itself is `pub(crate)`), and the latter with
//! `sim.kernel = "portable"` (`portable`: 4 lanes, sqrt and division, on any machine).
//!
//! Group `contacts`: a step of a jam, where the contact pass's sweeps take most of the time:
//! `worlds/scale/collapse1024.toml` and the 10 000-robot lattice of `pairs_cutoff` (its
//! leader link pulls the team onto its leader), each after 300 steps.
//!
//! `cargo bench --bench step`; the world is generated, seeded, and the same every run.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use formation_core::{Scenario, Simulation};

#[path = "lattice.rs"]
mod lattice;

/// A 600 × 600 pixel (0.1 m) world with a grid of 2 m square pillars every 10 m.
fn world() -> PathBuf {
    let path = std::env::temp_dir().join("formation-bench-pillars.png");
    let img = image::RgbImage::from_fn(600, 600, |x, y| {
        let pillar = (x % 100) >= 40 && (x % 100) < 60 && (y % 100) >= 40 && (y % 100) < 60;
        image::Rgb(if pillar { [0; 3] } else { [255; 3] })
    });
    img.save(&path).expect("temp dir is writable");
    path
}

/// `n` followers on a lattice that avoids the pillars, and a leader crossing the world.
fn simulation(map: &std::path::Path, n: usize, kind: &str, sonar: bool, kernel: &str) -> Simulation {
    let mut sites = Vec::new();
    let pitch = (2800.0 / n as f64).sqrt().min(2.0);
    let mut y = 1.0;
    while sites.len() < n && y < 59.0 {
        let mut x = 1.0;
        while sites.len() < n && x < 59.0 {
            let (px, py) = (x % 10.0, y % 10.0);
            let near_pillar = (3.5..6.5).contains(&px) && (3.5..6.5).contains(&py);
            if !near_pillar && (x - 2.0f64).hypot(y - 2.0) > 1.0 {
                sites.push(format!("[{x:.3}, {y:.3}]"));
            }
            x += pitch;
        }
        y += pitch;
    }
    assert_eq!(sites.len(), n, "the lattice does not fit {n} robots");
    let text = format!(
        "[world]\nmap = {:?}\n[robots]\nkind = \"{kind}\"\n[team]\nleader = [2.0, 2.0]\nfollowers = [{}]\n[leader]\npath = [[58.0, 58.0]]\n\
         [links.vehicle]\nxi = 0.05\nd0 = 1.5\nd1 = 100.0\n[links.leader]\nxi = 0.05\nd0 = 6.0\n[sim]\nkernel = \"{kernel}\"\n{}",
        map.display().to_string(),
        sites.join(", "),
        if sonar { "" } else { "[sonar]\nbearings_deg = []\n" }
    );
    let scenario =
        Scenario::from_toml(&text, "bench.toml", std::path::Path::new("/"), &[]).expect("valid bench scenario");
    Simulation::new(&scenario).expect("valid bench team")
}

fn step(c: &mut Criterion) {
    let map = world();
    let mut group = c.benchmark_group("step");
    group.sample_size(20);
    for (kind, sizes) in [("holonomic", &[256, 1024, 4096][..]), ("differential", &[1024, 4096][..])] {
        for &n in sizes {
            let sim = simulation(&map, n, kind, true, "auto");
            group.throughput(Throughput::Elements(n as u64));
            // Every measured step starts from the same state (the clone is not timed).
            group.bench_with_input(BenchmarkId::new(kind, n), &n, |b, _| {
                b.iter_batched_ref(|| sim.clone(), |s| black_box(s).step(), BatchSize::LargeInput)
            });
        }
    }
    group.finish();
}

fn threads(c: &mut Criterion) {
    let map = world();
    let mut group = c.benchmark_group("threads");
    group.sample_size(20);
    let n = 4096;
    for (what, sonar, kernel) in [("sonar", true, "auto"), ("pairs", false, "auto"), ("portable", false, "portable")] {
        let sim = simulation(&map, n, "holonomic", sonar, kernel);
        for t in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().expect("a rayon pool");
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new(format!("{what}/{t}"), n), &n, |b, _| {
                pool.install(|| b.iter_batched_ref(|| sim.clone(), |s| black_box(s).step(), BatchSize::LargeInput))
            });
        }
    }
    group.finish();
}

/// A lattice team (benches/lattice.rs) with sonar off: the step is the pair pass plus O(N)
/// bookkeeping. `pairs`: every pair in range (d1 = 100 m ≥ the team's extent up to N = 4 096;
/// the core picks all pairs); `pairs_cutoff`: d1 = 3·d0 at constant density (the core picks
/// the neighbour grid).
fn pairs(c: &mut Criterion) {
    for (name, d1, sizes) in
        [("pairs", 1000.0, &[1024, 4096, 16384][..]), ("pairs_cutoff", 3.0 * lattice::PITCH, &[1024, 4096, 16384][..])]
    {
        let mut group = c.benchmark_group(name);
        group.sample_size(10);
        for &n in sizes {
            let (map, text) = lattice::scenario(n, d1, false);
            let s = Scenario::from_toml(&text, "bench.toml", std::path::Path::new("/"), &[]).expect("valid");
            let sim = Simulation::new(&s).expect("valid team");
            let _ = std::fs::remove_file(map);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
                b.iter_batched_ref(|| sim.clone(), |s| black_box(s).step(), BatchSize::LargeInput)
            });
        }
        group.finish();
    }
}

/// A step of a jammed crowd (see the module doc), from the state 300 steps in.
fn contacts(c: &mut Criterion) {
    const SETTLE: u64 = 300;
    let mut group = c.benchmark_group("contacts");
    group.sample_size(10);
    let collapse = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/scale/collapse1024.toml");
    let (map, text) = lattice::scenario(10_000, 3.0 * lattice::PITCH, true);
    let lattice = Scenario::from_toml(&text, "bench.toml", std::path::Path::new("/"), &[]).expect("valid");
    let jams = [
        ("collapse1024", formation_core::load(&collapse, &[]).expect("the shipped world loads")),
        ("lattice10000", Simulation::new(&lattice).expect("valid team")),
    ];
    let _ = std::fs::remove_file(map);
    for (name, mut sim) in jams {
        sim.run(SETTLE);
        group.throughput(Throughput::Elements(sim.positions().len() as u64));
        group.bench_function(name, |b| {
            b.iter_batched_ref(|| sim.clone(), |s| black_box(s).step(), BatchSize::LargeInput)
        });
    }
    group.finish();
}

criterion_group!(benches, step, threads, pairs, contacts);
criterion_main!(benches);
