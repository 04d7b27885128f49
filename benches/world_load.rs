//! Loading real maps (ROS YAML + PGM, Moving AI) and planning the leader's path on them.
//!
//! `cargo bench --bench world_load`: the 1165 × 945 Willow Garage map must load in well
//! under a second.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use formation_core::world::{OccupancyGrid, World, plan};

fn maps() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/maps")
}

fn world_load(c: &mut Criterion) {
    let mut group = c.benchmark_group("world_load");
    group.sample_size(10);
    let willow = maps().join("ros/willow-full-0.05.yaml");
    group.bench_function("willow-full-0.05", |b| b.iter(|| World::load(black_box(&willow), 0.05, true).unwrap()));
    let maze = maps().join("movingai/maze512-32-9.map");
    group.bench_function("maze512-32-9", |b| b.iter(|| World::load(black_box(&maze), 0.1, true).unwrap()));
    let grid: OccupancyGrid = World::load(&willow, 0.05, true).unwrap().grid;
    group.bench_function("plan willow-full-0.05", |b| {
        b.iter(|| plan::plan_path(&grid, [13.075, 5.925], [50.825, 23.975], 0.3).unwrap())
    });
    group.finish();
}

criterion_group!(benches, world_load);
criterion_main!(benches);
