//! Recording round trips through the `mcap` crate's reader (the Python `mcap` reader checks
//! the same files in `tests/python/test_record.py`).

use std::path::{Path, PathBuf};

use super::*;
use crate::Simulation;

fn test08() -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test08.toml");
    crate::load(&path, &[]).unwrap()
}

/// A fresh folder under the system's temporary directory.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("formation-record-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `steps` steps of Test 8, recording every `every`-th state and the last one.
fn record_run(path: &Path, steps: u64, every: u64) -> (Simulation, RecordSummary) {
    let mut sim = test08();
    let mut rec = Recorder::create(path, &sim).unwrap();
    for k in 0..steps {
        if k % every == 0 {
            rec.record(&sim).unwrap();
        }
        sim.step();
    }
    rec.record(&sim).unwrap();
    rec.record(&sim).unwrap(); // the same step twice is one state
    let summary = rec.finish().unwrap();
    (sim, summary)
}

#[test]
fn round_trip_counts_times_and_metadata() {
    let dir = scratch("round-trip");
    let path = dir.join("run.mcap");
    let (sim, summary) = record_run(&path, 300, 10);
    assert_eq!(summary.states, 31);
    // Nothing but the recording is left in the folder.
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("run.mcap")]);

    let bytes = std::fs::read(&path).unwrap();
    let file_summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    let stats = file_summary.stats.as_ref().unwrap();
    let count = |topic: &str| -> u64 {
        let id = file_summary.channels.values().find(|c| c.topic == topic).map(|c| c.id).unwrap();
        stats.channel_message_counts.get(&id).copied().unwrap_or(0)
    };
    assert_eq!(file_summary.channels.len(), topic::ALL.len());
    for t in [topic::ROBOTS, topic::LINKS, topic::SONAR, topic::TF, topic::METRICS] {
        assert_eq!(count(t), 31, "{t}");
    }
    assert_eq!(count(topic::WORLD), 1);
    assert!(count(topic::LEADER_PATH) >= 1);
    assert!(!file_summary.chunk_indexes.is_empty());
    for c in file_summary.channels.values() {
        assert_eq!(c.message_encoding, "json");
        let s = c.schema.as_ref().unwrap();
        assert_eq!(s.encoding, "jsonschema");
        let schema: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(schema["title"], serde_json::Value::from(s.name.clone()));
    }

    // Log times are the simulated times, never decreasing; every message is JSON carrying the
    // top-level fields its schema requires.
    let mut last = 0;
    let mut robot_times = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert!(m.log_time >= last);
        last = m.log_time;
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let schema: serde_json::Value = serde_json::from_slice(&m.channel.schema.as_ref().unwrap().data).unwrap();
        for key in schema["required"].as_array().unwrap() {
            assert!(v.get(key.as_str().unwrap()).is_some(), "{} lacks {key}", m.channel.topic);
        }
        if m.channel.topic == topic::ROBOTS {
            robot_times.push(m.log_time);
        }
    }
    let expect: Vec<u64> = (0..=30).map(|k| k * 100_000_000).collect();
    assert_eq!(robot_times.len(), expect.len());
    for (t, e) in robot_times.iter().zip(&expect) {
        assert!(t.abs_diff(*e) <= 1, "{t} vs {e}");
    }

    // Read back into scenes: the last one is the simulation's final state.
    let rec = Recording::read(&path).unwrap();
    assert_eq!(rec.frames.len(), 31);
    assert_eq!(rec.metadata["seed"], "1");
    assert_eq!(rec.metadata["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(rec.scenario_toml().unwrap(), sim.scenario().to_toml());
    let map = rec.map.as_ref().unwrap();
    assert_eq!((map.width, map.height), (sim.world().grid.width(), sim.world().grid.height()));
    assert_eq!(map, &crate::render::Map::from_world(sim.world()));
    let last = rec.frames.last().unwrap();
    let now = crate::render::Scene::from_simulation(&sim);
    assert_eq!(last.leader, now.leader);
    assert_eq!(last.followers, now.followers);
    assert_eq!(last.links, now.links);
    assert_eq!(last.sonar.len(), now.sonar.len());
    assert_eq!(last.goal, now.goal);
    assert!((last.time - sim.time()).abs() < 1e-9);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_same_run_records_the_same_bytes() {
    let dir = scratch("bytes");
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    record_run(&a, 120, 10);
    record_run(&b, 120, 10);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn dropping_a_recorder_still_leaves_a_complete_file() {
    let dir = scratch("drop");
    let path = dir.join("cut.mcap");
    {
        let mut sim = test08();
        let mut rec = Recorder::create(&path, &sim).unwrap();
        assert!(!path.exists(), "written beside the target until finished");
        for _ in 0..5 {
            rec.record(&sim).unwrap();
            sim.run(10);
        }
        // Dropped here, as when an error unwinds the run.
    }
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary and index written on drop");
    assert_eq!(summary.stats.unwrap().message_count, 1 + 1 + 5 * 5);
    assert_eq!(Recording::read(&path).unwrap().frames.len(), 5);
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unwritable_targets_and_foreign_files_are_errors() {
    let dir = scratch("errors");
    let sim = test08();
    let missing = dir.join("no/such/folder/run.mcap");
    assert!(matches!(Recorder::create(&missing, &sim), Err(RecordError::Io { .. })));
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file at all").unwrap();
    let e = Recording::read(&junk).unwrap_err();
    assert!(matches!(e, RecordError::Mcap { .. }), "{e}");
    assert!(e.to_string().contains("junk.mcap"));
    assert!(matches!(Recording::read(&dir.join("absent.mcap")), Err(RecordError::Io { .. })));
    // A recording cut anywhere after its opening magic says it is truncated.
    let whole = dir.join("whole.mcap");
    let mut rec = Recorder::create(&whole, &sim).unwrap();
    rec.record(&sim).unwrap();
    rec.finish().unwrap();
    let bytes = std::fs::read(&whole).unwrap();
    for cut in [mcap::MAGIC.len() + 1, bytes.len() / 2, bytes.len() - 1] {
        let e = Recording::from_bytes(&bytes[..cut], &dir.join("cut.mcap")).unwrap_err();
        assert!(e.to_string().contains("cut.mcap: truncated"), "cut at {cut}: {e}");
    }
    // A chunk whose header claims an absurd uncompressed size is refused before anything
    // is allocated for it: the size field of every chunk record (opcode 0x06, body:
    // start time, end time, uncompressed size, ...) set to 2^63 + 1.
    let mut damaged = bytes.clone();
    let (mut at, mut chunks) = (mcap::MAGIC.len(), 0);
    while at + 9 <= damaged.len() - mcap::MAGIC.len() {
        let len = u64::from_le_bytes(damaged[at + 1..at + 9].try_into().unwrap()) as usize;
        if damaged[at] == 0x06 {
            damaged[at + 9 + 16..at + 9 + 24].copy_from_slice(&((1u64 << 63) + 1).to_le_bytes());
            chunks += 1;
        }
        at += 9 + len;
    }
    assert!(chunks > 0, "the recording has no chunk to damage");
    let e = Recording::from_bytes(&damaged, &dir.join("damaged.mcap")).unwrap_err().to_string();
    assert!(e.contains("damaged.mcap: damaged: a chunk claims 9223372036854775809 bytes"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Damaged recordings (a few bytes anywhere overwritten) read as an error or as a
/// recording, never as a crash: among them are records whose length, inside a compressed
/// chunk, claims exabytes.
#[test]
fn damaged_recordings_are_errors_not_crashes() {
    use rand::{RngExt, SeedableRng};
    let dir = scratch("damaged");
    let path = dir.join("run.mcap");
    record_run(&path, 300, 10);
    let bytes = std::fs::read(&path).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let mut too_long = 0;
    for _ in 0..3000 {
        let mut damaged = bytes.clone();
        for _ in 0..rng.random_range(1..=4) {
            let at = rng.random_range(0..damaged.len());
            damaged[at] = rng.random();
        }
        if let Err(e) = Recording::from_bytes(&damaged, &path) {
            too_long += usize::from(e.to_string().contains("exceeds limit"));
        }
    }
    assert!(too_long > 0, "no damaged length was read: the test does not reach the bound");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn kinds_holonomic_points_and_groups_come_back_from_the_metadata() {
    // Test 6's four groups, two followers differential.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis");
    let text = std::fs::read_to_string(dir.join("test06.toml")).unwrap()
        + "\n[[robots.overrides]]\nrobot = 3\nkind = \"differential\"\n\n[[robots.overrides]]\nrobot = 20\nkind = \"differential\"\n";
    let s = crate::Scenario::from_toml(&text, "test06.toml", &dir, &[]).unwrap();
    let mut sim = Simulation::new(&s).unwrap();
    let path = scratch("team").join("run.mcap");
    let mut rec = Recorder::create(&path, &sim).unwrap();
    for _ in 0..30 {
        sim.step();
    }
    rec.record(&sim).unwrap();
    rec.finish().unwrap();
    let back = Recording::read(&path).unwrap();
    let (got, want) = (&back.frames[0], crate::render::Scene::from_simulation(&sim));
    let groups: std::collections::BTreeSet<u32> = want.followers.iter().map(|f| f.group).collect();
    assert_eq!(groups.len(), 4, "Test 6 has four colour groups");
    assert_eq!(want.followers.iter().filter(|f| f.differential).count(), 2);
    for (g, w) in got.followers.iter().zip(&want.followers) {
        assert_eq!((g.differential, g.group), (w.differential, w.group));
        assert!((g.hp[0] - w.hp[0]).abs() < 1e-9 && (g.hp[1] - w.hp[1]).abs() < 1e-9, "{:?} {:?}", g.hp, w.hp);
    }
}
