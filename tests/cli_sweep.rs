//! End-to-end tests of `formation-cli sweep` (issue 8) on the real binary: rows, their order
//! and seeds, bad keys and bad values, determinism, JSON lines, Ctrl-C.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use formation_core::Metrics;

fn cli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_formation-cli")).args(args).output().unwrap()
}

fn test08() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test08.toml").display().to_string()
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("formation-cli-sweep-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Runs a sweep of test08 writing `out`; returns the process output.
fn sweep(out: &Path, args: &[&str]) -> Output {
    let scenario = test08();
    let mut all = vec!["sweep", scenario.as_str(), "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    cli(&all)
}

/// The CSV as a header and rows of cells (the sweep's own output never quotes these fields).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().map(|l| l.split(',').map(String::from).collect::<Vec<_>>());
    let header = lines.next().unwrap();
    (header, lines.collect())
}

fn col(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

fn ok(out: &Output) {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
}

#[test]
fn rows_come_in_point_order_then_seed_with_every_metric() {
    let out = temp("order.csv");
    let o = sweep(
        &out,
        &["--set", "links.vehicle.xi=0.02,0.2", "--set", "sim.kappa=1.5,2,3", "--seeds", "2", "--steps", "50"],
    );
    ok(&o);
    let (header, rows) = read_csv(&out);
    let mut expected = vec!["links.vehicle.xi", "sim.kappa", "seed"];
    expected.extend(Metrics::NAMES);
    expected.push("error");
    assert_eq!(header, expected);
    assert_eq!(rows.len(), 2 * 3 * 2);
    let mut k = 0;
    for xi in ["0.02", "0.2"] {
        for kappa in ["1.5", "2", "3"] {
            for seed in ["1", "2"] {
                let r = &rows[k];
                assert_eq!((&*r[0], &*r[1], &*r[2]), (xi, kappa, seed), "row {k}: {r:?}");
                assert_eq!(r[col(&header, "steps")], "50");
                assert_eq!(r[col(&header, "n_robots")], "5");
                assert_eq!(r[col(&header, "error")], "");
                // Test 8 has a goal and holonomic robots.
                assert_ne!(r[col(&header, "arrived_fraction")], "");
                assert_eq!(r[col(&header, "heading_rate_rms_radps")], "");
                k += 1;
            }
        }
    }
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(summary.contains("12 runs") && summary.contains("0 failed"), "{summary}");
}

#[test]
fn replicate_k_uses_the_points_seed_plus_k() {
    let out = temp("seeds.csv");
    ok(&sweep(&out, &["--set", "sim.seed=10,20", "--seeds", "3", "--steps", "5"]));
    let (header, rows) = read_csv(&out);
    let seeds: Vec<&str> = rows.iter().map(|r| &*r[col(&header, "seed")]).collect();
    assert_eq!(seeds, ["10", "11", "12", "20", "21", "22"]);
    // Without a swept seed the base is the scenario's `sim.seed` (1 in Test 8).
    ok(&sweep(&out, &["--seeds", "3", "--steps", "5"]));
    let (header, rows) = read_csv(&out);
    assert_eq!(header[0], "seed");
    let seeds: Vec<&str> = rows.iter().map(|r| &*r[0]).collect();
    assert_eq!(seeds, ["1", "2", "3"]);
}

#[test]
fn unknown_keys_are_bad_input_before_any_run() {
    for (set, needle) in [
        ("links.vehicle.xii=0.1,0.2", "xii"),
        ("goal.radiuss=1", "radiuss"),
        ("sim.dt.x=1", "sim.dt.x"),
        ("simm.dt=0.1", "simm"),
        ("=1", "=1"),
        ("sim.kappa", "sim.kappa"),
        ("sim.kappa=1,,2", "empty value"),
    ] {
        let out = temp("unknown.csv");
        let _ = std::fs::remove_file(&out);
        let o = sweep(&out, &["--set", "sim.kappa=1,2", "--set", set]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{set}: not one line: {err}");
        assert!(err.contains(needle), "{set}: {needle:?} not in {err}");
        assert!(!out.exists(), "{set}: an output file was written");
        assert!(o.stdout.is_empty(), "{set}: {}", String::from_utf8_lossy(&o.stdout));
    }
    // Keys of optional tables that the effective scenario does not show are known.
    let out = temp("optional.csv");
    ok(&sweep(&out, &["--set", "links.leader.bump={ a = 80.0, b = 100.0 }", "--steps", "5"]));
    assert_eq!(read_text_rows(&out), 1);
}

#[test]
fn sweeps_too_big_to_hold_and_outputs_of_another_format_are_refused() {
    let sizes = cli(&["sweep", &test08(), "--set", "sim.kappa=1:100:1", "--seeds", "1000000000000", "--out", "x.csv"]);
    let csv = temp("plain.txt");
    let jsonl = temp("lines.csv");
    for (o, needles) in [
        (sizes, &["100 points x 1000000000000 seeds", "more than 1000000 runs"][..]),
        (
            cli(&[
                "sweep",
                &test08(),
                "--set",
                "sim.kappa=1:100000:1",
                "--set",
                "sim.dt=0.01:0.1:0.001",
                "--out",
                "x.csv",
            ]),
            &["100000 x 91 points", "more than 1000000 runs"][..],
        ),
        (cli(&["sweep", &test08(), "--steps", "5", "--out", csv.to_str().unwrap()]), &["--out", "plain.txt", "*.csv"]),
        (
            cli(&["sweep", &test08(), "--steps", "5", "--jsonl", "--out", jsonl.to_str().unwrap()]),
            &["--out", "lines.csv", "*.jsonl"],
        ),
        (cli(&["sweep", &test08(), "--threads", "100000", "--out", "x.csv"]), &["--threads 100000: at most 1024"]),
        (cli(&["sweep", &test08(), "--steps", "5", "--set", "sim=1", "--out", "x.csv"]), &["--steps and --set sim"]),
    ] {
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
        for n in needles {
            assert!(err.contains(n), "{n:?} not in {err}");
        }
    }
    assert!(!csv.exists() && !jsonl.exists() && !Path::new("x.csv").exists());
}

fn read_text_rows(path: &Path) -> usize {
    std::fs::read_to_string(path).unwrap().lines().count() - 1
}

#[test]
fn bad_values_and_ranges_are_refused_before_any_run() {
    for (set, needles) in [
        ("sim.dt=0.01,-1,0.02", &["sim.dt=-1", "must be > 0"][..]),
        ("sim.kappa=1:3:0", &["sim.kappa", "1:3:0", "step"][..]),
        ("links.vehicle.d0=1:200:100", &["links.vehicle.d0=101", "d1"][..]),
        // Counts past any integer, and steps that would make them so, in a few digits.
        ("sim.seed=-9223372036854775808:9223372036854775807:1", &["18446744073709551616 values, more than 100000"][..]),
        ("sim.kappa=0:1:1e-300", &["9.999999999999999e299 values, more than 100000"][..]),
    ] {
        let out = temp("refused.csv");
        let o = sweep(&out, &["--set", set, "--steps", "20"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{set}: {err}");
        assert!(needles.iter().all(|n| err.contains(n)), "{set}: {err}");
        assert!(!out.exists(), "{set}: nothing is written");
    }
}

#[test]
fn ranges_expand_inclusively() {
    let out = temp("range.csv");
    ok(&sweep(&out, &["--set", "sim.kappa=1:3:0.5", "--steps", "5"]));
    let (header, rows) = read_csv(&out);
    let k = col(&header, "sim.kappa");
    let values: Vec<&str> = rows.iter().map(|r| r[k].as_str()).collect();
    // Floats print in shortest form, as every float cell does.
    assert_eq!(values, ["1", "1.5", "2", "2.5", "3"]);
}

#[test]
fn seeds_over_a_deterministic_scenario_warn() {
    let out = temp("seeds.csv");
    let o = sweep(&out, &["--seeds", "3", "--steps", "5"]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("warning: --seeds 3") && err.contains("same row"), "{err}");
    let o = sweep(&out, &["--seeds", "3", "--steps", "5", "--set", "random.min=-1", "--set", "random.max=1"]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning: --seeds"));
}

#[test]
fn impossible_combinations_are_error_rows_and_exit_1_with_every_row_written() {
    // Each value loads alone; d0 = 50 with d1 = 20 does not.
    let out = temp("bad.csv");
    let o = sweep(
        &out,
        &["--set", "links.vehicle.d0=5,50", "--set", "links.vehicle.d1=100,20", "--seeds", "2", "--steps", "20"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("2 of 8 runs failed") && err.contains("links.vehicle"), "{err}");
    let (header, rows) = read_csv(&out);
    assert_eq!(rows.len(), 8);
    let (e, steps) = (col(&header, "error"), col(&header, "steps"));
    for (i, r) in rows.iter().enumerate() {
        if (r[0].as_str(), r[1].as_str()) == ("50", "20") {
            assert!(r[e].contains("links.vehicle.d1"), "row {i}: {r:?}");
            assert_eq!(r[steps], "", "row {i}: {r:?}");
            assert_eq!(r[col(&header, "seed")], ["1", "2"][i % 2]);
        } else {
            assert_eq!(r[e], "", "row {i}: {r:?}");
            assert_eq!(r[steps], "20");
        }
    }
    assert_eq!(rows.iter().filter(|r| !r[e].is_empty()).count(), 2);
}

/// The CSV without the wall-clock column, the only one that may differ between runs.
fn without_wall_time(path: &Path) -> Vec<Vec<String>> {
    let (header, rows) = read_csv(path);
    let w = col(&header, "wall_time_s");
    std::iter::once(header)
        .chain(rows)
        .map(|mut r| {
            r.remove(w);
            r
        })
        .collect()
}

#[test]
fn sweeps_are_deterministic_over_runs_and_thread_counts() {
    // Random forces make the seeds matter.
    let args = |threads: &'static str| {
        [
            "--set",
            "links.vehicle.xi=0.02,0.2",
            "--set",
            "random.min=-0.5",
            "--set",
            "random.max=0.5",
            "--seeds",
            "3",
            "--steps",
            "300",
            "--threads",
            threads,
        ]
    };
    let (a, b, c) = (temp("det-a.csv"), temp("det-b.csv"), temp("det-c.csv"));
    ok(&sweep(&a, &args("2")));
    ok(&sweep(&b, &args("2")));
    ok(&sweep(&c, &args("1")));
    let (ra, rb, rc) = (without_wall_time(&a), without_wall_time(&b), without_wall_time(&c));
    assert_eq!(ra, rb);
    assert_eq!(ra, rc);
    // The seeds of one point do differ.
    let f = col(&ra[0], "formation_error_m");
    assert_ne!(ra[1][f], ra[2][f]);
}

#[test]
fn jsonl_has_the_csv_fields_and_values() {
    let (csv, jsonl) = (temp("same.csv"), temp("same.jsonl"));
    // Each value loads alone; d0 = 50 with d1 = 20 does not: error rows, exit 1.
    let args = [
        "--set",
        "sim.kappa=2,3",
        "--set",
        "links.vehicle.d0=5.5,50",
        "--set",
        "links.vehicle.d1=100,20",
        "--steps",
        "30",
    ];
    assert_eq!(sweep(&csv, &args).status.code(), Some(1));
    let mut jargs = args.to_vec();
    jargs.push("--jsonl");
    assert_eq!(sweep(&jsonl, &jargs).status.code(), Some(1));
    let (header, rows) = read_csv(&csv);
    let text = std::fs::read_to_string(&jsonl).unwrap();
    let objects: Vec<serde_json::Map<String, serde_json::Value>> =
        text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(objects.len(), rows.len());
    // Fields in column order: the swept keys and the seed first, the error last.
    let first = text.lines().next().unwrap();
    let keys = "{\"sim.kappa\":2,\"links.vehicle.d0\":5.5,\"links.vehicle.d1\":100,\"seed\":1,\"n_robots\":5,";
    assert!(first.starts_with(keys), "{first}");
    assert!(first.ends_with(",\"error\":\"\"}"), "{first}");
    for (row, obj) in rows.iter().zip(&objects) {
        let mut keys: Vec<&String> = obj.keys().collect();
        let mut names: Vec<&String> = header.iter().collect();
        keys.sort();
        names.sort();
        assert_eq!(keys, names);
        for (name, cell) in header.iter().zip(row) {
            if name == "wall_time_s" {
                continue;
            }
            match &obj[name] {
                serde_json::Value::Null => assert_eq!(cell, "", "{name}"),
                serde_json::Value::String(s) => assert_eq!(s, cell, "{name}"),
                serde_json::Value::Number(n) => {
                    assert_eq!(n.as_f64().unwrap(), cell.parse::<f64>().unwrap(), "{name}")
                }
                v => panic!("{name}: unexpected {v}"),
            }
        }
    }
}

#[test]
fn swept_world_keys_load_a_world_per_run() {
    let out = temp("world.csv");
    ok(&sweep(&out, &["--set", "world.resolution=0.1,0.05", "--steps", "10"]));
    let (header, rows) = read_csv(&out);
    let d = col(&header, "min_pair_distance_m");
    assert_eq!(rows.len(), 2);
    // Half the resolution, half the distances between the pixels the robots start on.
    let (a, b): (f64, f64) = (rows[0][d].parse().unwrap(), rows[1][d].parse().unwrap());
    assert!(b < 0.75 * a, "{a} {b}");
}

#[test]
fn unwritable_outputs_fail_before_the_runs() {
    let o = cli(&["sweep", &test08(), "--out", "/nonexistent-dir/x.csv"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("/nonexistent-dir/x.csv") && err.contains("cannot write"), "{err}");
    assert!(o.stdout.is_empty());
}

#[cfg(unix)]
#[test]
fn ctrl_c_writes_the_finished_rows_and_exits_130() {
    use std::io::Read;
    let out = temp("interrupted.csv");
    // Far more work than a second: 2 000 runs of 6 000 steps.
    let mut child = Command::new(env!("CARGO_BIN_EXE_formation-cli"))
        .args(["sweep", &test08(), "--seeds", "2000", "--threads", "2", "--out", out.to_str().unwrap()])
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("left"), "{err}");
    let (header, rows) = read_csv(&out);
    assert_eq!(header[0], "seed");
    assert!(rows.len() < 2000, "{} rows", rows.len());
    // The finished rows are complete and in sweep order (not necessarily a prefix: the
    // workers start at different ends of the list).
    let seeds: Vec<u64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert!(seeds.windows(2).all(|w| w[0] < w[1]), "{seeds:?}");
    assert!(rows.iter().all(|r| r[col(&header, "steps")] == "6000" && r[col(&header, "error")].is_empty()));
    let leftovers = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter(|e| e.as_ref().is_ok_and(|e| e.file_name().to_string_lossy().contains("partial")))
        .count();
    assert_eq!(leftovers, 0);
}
