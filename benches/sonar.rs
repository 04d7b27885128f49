//! The sonar (issue 9): N = 1 024 and 4 096 robots × 8 world-fixed bearings, range 4 m, on
//! a 0.1 m grid, one thread.
//!
//! * `sonar/dda/N`: [`cast_dda`] over the N × 8 rays (origins on the robots' boundaries).
//! * `sonar/reference/N`: the same rays through [`traverse`] with `is_occupied`, which was
//!   `cast_dda` before issue 9 (the same answers, bit for bit).
//! * `sonar/table/N`: the same rays read from a per-cell table of distances from cell
//!   centres (approximate; measured, not used by the library: see `Table`).
//! * `sonar/sense/N`: [`SonarParams::sense`] for every robot (the ring, repulsion; no noise),
//!   given the distance field's bound as the engine gives it.
//! * `sonar/sense-turned/N`: the same ring turned by each robot's heading (differential
//!   robots), so bearings are not the 8 world-fixed ones.
//!
//! The world is a 60 m × 60 m grid (600 × 600 cells) with walls and a seeded random field of
//! pillars; robots are seeded uniform draws that keep clear of every obstacle. Before timing,
//! the bench counts the cells each ray visits with [`traverse`] and a counting `stop`
//! (the traversal `cast_dda` is defined by), checks that `cast_dda` returns the same bits
//! for every ray, and prints the counts and an estimate of the core clock, so that
//! cycles per cell = ns per batch × GHz / cells (see `benches/README.md`, "Sonar").
//!
//! `cargo bench -p formation-core --bench sonar`.

use std::hint::black_box;
use std::time::Instant;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use formation_core::sonar::{Repulsion, SonarParams};
use formation_core::world::distance::DistanceField;
use formation_core::world::raycast::{cast_dda, traverse};
use formation_core::world::{OccupancyGrid, World};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// Cell size (m).
const H: f64 = 0.1;
/// Cells a side (60 m).
const SIDE: usize = 600;
/// Sonar range (m).
const RANGE: f64 = 4.0;
/// Robot radius (m).
const RADIUS: f64 = 0.25;
/// The default ring (`[sonar] bearings_deg`).
const BEARINGS: [f64; 8] = [-135.0, -90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0];

/// 600 × 600 cells: a 0.2 m wall round the edge, two interior walls with doorways, and
/// 900 seeded square pillars of 0.2–0.8 m a side.
fn world() -> World {
    let mut g = OccupancyGrid::empty(SIDE, SIDE, H, [0.0, 0.0]);
    let mut fill = |x0: usize, y0: usize, w: usize, h: usize| {
        for cy in y0..(y0 + h).min(SIDE) {
            for cx in x0..(x0 + w).min(SIDE) {
                g.set_occupied(cx, cy, true);
            }
        }
    };
    fill(0, 0, SIDE, 2);
    fill(0, SIDE - 2, SIDE, 2);
    fill(0, 0, 2, SIDE);
    fill(SIDE - 2, 0, 2, SIDE);
    // x = 20 m and y = 40 m, 0.2 m thick, with 2 m doorways every 10 m.
    for k in 0..6 {
        fill(200, k * 100 + 20, 2, 80);
        fill(k * 100 + 20, 400, 80, 2);
    }
    let mut rng = Pcg64::seed_from_u64(9);
    for _ in 0..900 {
        let s = rng.random_range(2..=8);
        fill(rng.random_range(2..SIDE - 10), rng.random_range(2..SIDE - 10), s, s);
    }
    World::from_grid(g, vec![])
}

/// `n` robot centres, seeded, each at least its radius + 5 cm from every obstacle.
fn robots(grid: &OccupancyGrid, n: usize) -> Vec<[f64; 2]> {
    let mut rng = Pcg64::seed_from_u64(n as u64);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let p = [rng.random_range(0.5..59.5), rng.random_range(0.5..59.5)];
        if grid.distance_within(p, RADIUS + 0.05).is_none() {
            out.push(p);
        }
    }
    out
}

/// The rays `sense` casts for robots at `ps` (origin on the boundary, unit direction), the
/// ring turned by `headings[i]` if given, as `sense` computes them.
fn rays(ps: &[[f64; 2]], headings: Option<&[f64]>) -> Vec<([f64; 2], [f64; 2])> {
    let mut out = Vec::with_capacity(ps.len() * BEARINGS.len());
    for (i, p) in ps.iter().enumerate() {
        for b in BEARINGS {
            let d = match headings {
                None => [b.to_radians().cos(), b.to_radians().sin()],
                Some(h) => {
                    let a = b.to_radians() + h[i];
                    [a.cos(), a.sin()]
                }
            };
            out.push(([p[0] + RADIUS * d[0], p[1] + RADIUS * d[1]], d));
        }
    }
    out
}

/// The approximate alternative for world-fixed bearings, measured and not used: for every
/// cell and bearing, the distance from the cell's centre to the first hit (f32, `INFINITY`
/// beyond range + a cell), so a reading is one load corrected by the origin's offset from
/// the centre along the ray. Not exact: a diagonal ray from another point of the cell
/// crosses other cells, so it can pass a corner the centre's ray hits, or the reverse.
struct Table {
    dirs: Vec<[f64; 2]>,
    dist: Vec<f32>,
}

impl Table {
    fn new(grid: &OccupancyGrid) -> Self {
        let dirs: Vec<[f64; 2]> = BEARINGS.iter().map(|b| [b.to_radians().cos(), b.to_radians().sin()]).collect();
        let mut dist = Vec::with_capacity(SIDE * SIDE * dirs.len());
        for cy in 0..SIDE as i64 {
            for cx in 0..SIDE as i64 {
                let c = grid.cell_center(cx, cy);
                for d in &dirs {
                    dist.push(cast_dda(grid, c, *d, RANGE + 2.0 * H).map_or(f32::INFINITY, |t| t as f32));
                }
            }
        }
        Self { dirs, dist }
    }

    /// Bearing `k`'s reading from `o`, as `cast_dda(grid, o, dirs[k], RANGE)` approximately.
    #[inline]
    fn read(&self, grid: &OccupancyGrid, o: [f64; 2], k: usize) -> Option<f64> {
        let (cx, cy) = grid.cell_of(o);
        if grid.is_occupied(cx, cy) {
            return Some(0.0);
        }
        let c = grid.cell_center(cx, cy);
        let d = self.dirs[k];
        let t = f64::from(self.dist[(cy as usize * SIDE + cx as usize) * self.dirs.len() + k])
            - ((o[0] - c[0]) * d[0] + (o[1] - c[1]) * d[1]);
        (t <= RANGE).then_some(t.max(0.0))
    }
}

/// Seconds for `cast` over all `rays`, the best of 50 batches (the figure the fewest
/// preemptions inflate; criterion's medians are the headline).
fn best_batch(rays: &[([f64; 2], [f64; 2])], cast: impl Fn([f64; 2], [f64; 2]) -> Option<f64>) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..50 {
        let t = Instant::now();
        let mut s = 0.0;
        for &(o, d) in rays {
            s += cast(black_box(o), d).unwrap_or(0.0);
        }
        black_box(s);
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

/// Cells visited (occupancy reads, start and hit cell included) by all `rays`, and hits;
/// panics unless `cast_dda` gives the same bits as the counting traversal for every ray.
fn count_cells(grid: &OccupancyGrid, rays: &[([f64; 2], [f64; 2])]) -> (u64, usize) {
    let (mut cells, mut hits) = (0u64, 0);
    for &(o, d) in rays {
        let counted = traverse(grid.resolution(), grid.origin(), o, d, RANGE, |cx, cy| {
            cells += 1;
            grid.is_occupied(cx, cy)
        });
        let fast = cast_dda(grid, o, d, RANGE);
        assert_eq!(counted.map(f64::to_bits), fast.map(f64::to_bits), "ray {o:?} {d:?}");
        hits += usize::from(counted.is_some());
    }
    (cells, hits)
}

/// The core clock (GHz) from a chain of dependent integer xor-and-rotate steps (one cycle
/// each for `xor` and `rol` on every x86-64 core; f64 add latency differs: 3 cycles on
/// Zen 1, 2 on Golden Cove), which the compiler cannot fold into a closed form: the best of
/// 400 runs of 0.1 ms, so that a run the other processes did not preempt is among them.
fn clock_ghz() -> f64 {
    let n = black_box(200_000u64);
    let mut best = f64::INFINITY;
    for _ in 0..400 {
        let (k, mut x) = (black_box(0x9e37_79b9_7f4a_7c15u64), black_box(1u64));
        let t = Instant::now();
        for _ in 0..n {
            x = (x ^ k).rotate_left(7);
        }
        black_box(x);
        best = best.min(t.elapsed().as_secs_f64());
    }
    2.0 * n as f64 / best / 1e9
}

fn sonar(c: &mut Criterion) {
    let world = world();
    let grid = &world.grid;
    let occ = grid.occupied_count() as f64 / (SIDE * SIDE) as f64;
    let ghz = clock_ghz();
    eprintln!(
        "sonar: 600 x 600 cells of {H} m, {:.1} % occupied; core clock ≈ {ghz:.3} GHz (xor-rotate chain)",
        occ * 100.0
    );
    let ring = SonarParams::new(&BEARINGS, RANGE, 0.0);
    let rep = Repulsion { eta: 40.0, dl: 2.0 };
    let table = Table::new(grid);
    let mut group = c.benchmark_group("sonar");
    group.sample_size(30);
    for n in [1024, 4096] {
        let ps = robots(grid, n);
        let mut hrng = Pcg64::seed_from_u64(2);
        let headings: Vec<f64> =
            (0..n).map(|_| hrng.random_range(-std::f64::consts::PI..std::f64::consts::PI)).collect();
        let rays = rays(&ps, None);
        for (what, rs) in [("world-fixed", &rays), ("turned", &self::rays(&ps, Some(&headings)))] {
            let (cells, hits) = count_cells(grid, rs);
            let per_cell = |secs: f64| secs * ghz * 1e9 / cells as f64;
            let fast = best_batch(rs, |o, d| cast_dda(grid, o, d, RANGE));
            let before =
                best_batch(rs, |o, d| traverse(H, grid.origin(), o, d, RANGE, |cx, cy| grid.is_occupied(cx, cy)));
            eprintln!(
                "sonar/{n} {what}: {} rays, {hits} hits ({:.1} %), {cells} cells, {:.2} cells a ray; best of 50: \
                 cast_dda {:.1} ns a ray, {:.2} cycles a cell at {ghz:.2} GHz; reference {:.1} ns, {:.2} cycles",
                rs.len(),
                100.0 * hits as f64 / rs.len() as f64,
                cells as f64 / rs.len() as f64,
                fast * 1e9 / rs.len() as f64,
                per_cell(fast),
                before * 1e9 / rs.len() as f64,
                per_cell(before),
            );
        }
        let (mut wrong, mut cm, mut worst) = (0, 0, 0.0f64);
        for (i, &(o, d)) in rays.iter().enumerate() {
            match (table.read(grid, o, i % BEARINGS.len()), cast_dda(grid, o, d, RANGE)) {
                (Some(a), Some(b)) if (a - b).abs() <= 1e-6 => {}
                (Some(a), Some(b)) => {
                    wrong += 1;
                    cm += usize::from((a - b).abs() > 0.01);
                    worst = worst.max((a - b).abs());
                }
                (None, None) => {}
                _ => wrong += 1,
            }
        }
        eprintln!(
            "sonar/{n} table: {wrong} of {} readings off by more than 1e-6 m or a hit against a miss, \
             {cm} hits off by more than 1 cm (largest error between two hits {worst:.3} m)",
            rays.len()
        );
        group.throughput(Throughput::Elements(rays.len() as u64));
        group.bench_with_input(BenchmarkId::new("reference", n), &rays, |b, rays| {
            b.iter(|| {
                let mut s = 0.0;
                for &(o, d) in rays {
                    let t = traverse(H, grid.origin(), black_box(o), d, RANGE, |cx, cy| grid.is_occupied(cx, cy));
                    s += t.unwrap_or(0.0);
                }
                s
            })
        });
        group.bench_with_input(BenchmarkId::new("table", n), &rays, |b, rays| {
            b.iter(|| {
                let mut s = 0.0;
                for (i, &(o, _)) in rays.iter().enumerate() {
                    s += table.read(grid, black_box(o), i % BEARINGS.len()).unwrap_or(0.0);
                }
                s
            })
        });
        group.bench_with_input(BenchmarkId::new("dda", n), &rays, |b, rays| {
            b.iter(|| {
                let mut s = 0.0;
                for &(o, d) in rays {
                    s += cast_dda(grid, black_box(o), d, RANGE).unwrap_or(0.0);
                }
                s
            })
        });
        let mut out = vec![0.0; BEARINGS.len()];
        let mut rng = Pcg64::seed_from_u64(1);
        let field = DistanceField::new(&world.grid);
        let bound = |p: [f64; 2]| field.lower_bound(&world.grid, p);
        group.bench_with_input(BenchmarkId::new("sense", n), &ps, |b, ps| {
            b.iter(|| {
                let mut f = [0.0; 2];
                for &p in ps {
                    let g = ring.sense(&world, black_box(p), None, RADIUS, bound(p), &[], rep, &mut rng, &mut out);
                    f = [f[0] + g[0], f[1] + g[1]];
                }
                f
            })
        });
        group.bench_with_input(BenchmarkId::new("sense-turned", n), &ps, |b, ps| {
            b.iter(|| {
                let mut f = [0.0; 2];
                for (&p, &h) in ps.iter().zip(&headings) {
                    let g = ring.sense(&world, black_box(p), Some(h), RADIUS, bound(p), &[], rep, &mut rng, &mut out);
                    f = [f[0] + g[0], f[1] + g[1]];
                }
                f
            })
        });
    }
    group.finish();
}

criterion_group!(benches, sonar);
criterion_main!(benches);
