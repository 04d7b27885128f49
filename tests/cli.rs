//! End-to-end tests of the real `formation-cli` binary: the main job, and every bad input
//! getting exit 2 with one line that names the culprit.

mod common_world;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common_world::{scenario_text, write_map};

fn cli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_formation-cli")).args(args).output().unwrap()
}

fn repo(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(path).display().to_string()
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("formation-cli-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write_scenario(name: &str, text: &str) -> String {
    let path = temp(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// Asserts exit 2 and a single stderr line containing every `needle`.
fn bad_input(out: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err:?}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn test08_runs_without_collision() {
    let m = temp("m.json");
    let out = cli(&["run", &repo("worlds/thesis/test08.toml"), "--metrics", m.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let metrics: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
    assert_eq!(metrics["collisions"], 0);
    assert_eq!(metrics["n_robots"], 5);
    assert!(metrics["min_obstacle_clearance_m"].as_f64().unwrap() > 0.0, "{metrics}");
    assert_eq!(metrics["steps"], 6000);
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("collisions") && summary.contains("5 robots"), "{summary}");
}

#[test]
fn steps_seed_and_set_override_the_scenario() {
    let m = temp("m2.json");
    let out = cli(&[
        "run",
        &repo("worlds/thesis/test08.toml"),
        "--steps",
        "50",
        "--seed",
        "4",
        "--set",
        "sim.dt=0.02",
        "--metrics",
        m.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let metrics: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
    assert_eq!(metrics["steps"], 50);
    assert!((metrics["sim_time_s"].as_f64().unwrap() - 1.0).abs() < 1e-9);
}

#[test]
fn validate_json_counts_cells() {
    let out = cli(&["validate", &repo("worlds/thesis/test08.toml"), "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((v["width_cells"].as_u64(), v["height_cells"].as_u64()), (Some(400), Some(200)));
    let (occ, free) = (v["occupied_cells"].as_u64().unwrap(), v["free_cells"].as_u64().unwrap());
    assert_eq!(occ + free, 400 * 200);
    assert!(occ > 1000 && v["unknown_cells"] == 0 && v["n_robots"] == 5, "{v}");
    let out = cli(&["validate", &repo("worlds/thesis/test08.toml"), "--print"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("[links.vehicle]") && text.contains("trap_distance = 20.0"), "{text}");
}

#[test]
fn bad_scenario_values_name_the_key() {
    let map = write_map("blank", 100, 100, |_, _| [255; 3]);
    let team = "[team]\nleader = [5.0, 5.0]\nfollowers = [[3.0, 3.0]]\n";
    for (extra, needle) in [
        ("[robots]\nradius = -0.5", "robots.radius"),
        ("[robots]\nradiuss = 0.5", "radiuss"),
        ("[links.vehicle]\nd0 = 5.0\nd1 = 3.0", "links.vehicle.d1"),
        ("[links.leader]\nbump = { a = 5.0, b = 2.0 }", "links.leader.bump"),
        ("[sim]\ndt = 0.0", "sim.dt"),
        ("[sim]\nkappa = nan", "sim.kappa"),
        ("[goal]\ncenter = [1.0, 2.0]", "radius"),
    ] {
        let path = write_scenario("bad.toml", &scenario_text(&map, &format!("{team}{extra}")));
        bad_input(&cli(&["run", &path]), &[needle, "bad.toml"]);
        bad_input(&cli(&["validate", &path]), &[needle]);
    }
    let ok = write_scenario("ok.toml", &scenario_text(&map, team));
    bad_input(&cli(&["run", &ok, "--set", "links.vehicle.xii=0.4"]), &["xii"]);
    bad_input(&cli(&["run", &ok, "--set", "novalue"]), &["novalue"]);
    bad_input(&cli(&["run", &ok, "--set", "sim.dt=-1"]), &["sim.dt"]);
    bad_input(&cli(&["run", &ok, "--threads", "0"]), &["--threads"]);
    bad_input(&cli(&["run", &ok, "--set", "leader.path=[[1.0, nan]]"]), &["leader.path[0][1]"]);
}

#[test]
fn bad_files_name_the_file_or_pixel() {
    bad_input(&cli(&["run", "/no/such/scenario.toml"]), &["/no/such/scenario.toml"]);
    // A missing map names the key, the value and the absolute path it resolved to.
    let missing = write_scenario("missing-map.toml", "[world]\nmap = \"nowhere.png\"\n");
    let resolved = temp("nowhere.png").display().to_string();
    bad_input(&cli(&["run", &missing]), &["`world.map` = \"nowhere.png\"", &resolved]);
    let garbage = temp("garbage.png");
    std::fs::write(&garbage, b"not a png").unwrap();
    let s = write_scenario("garbage.toml", &scenario_text(&garbage, ""));
    bad_input(&cli(&["validate", &s]), &["garbage.png"]);
    let grey = write_map("grey", 50, 40, |x, y| if (x, y) == (7, 9) { [120, 120, 120] } else { [255; 3] });
    let s = write_scenario("grey.toml", &scenario_text(&grey, ""));
    bad_input(&cli(&["validate", &s]), &["pixel (7, 9)", "(120, 120, 120)"]);
    let s = write_scenario("syntax.toml", "[world\nmap = 1");
    bad_input(&cli(&["run", &s]), &["syntax.toml:1"]);
}

#[test]
fn robots_inside_obstacles_are_named() {
    // A follower pixel right beside a black block: its disc overlaps the obstacle.
    let map = write_map("overlap", 60, 60, |x, y| match (x, y) {
        (30, 30) => [255, 0, 0],
        (11, 20) => [0, 255, 0],
        (8..=10, _) => [0; 3],
        _ => [255; 3],
    });
    let s = write_scenario("overlap.toml", &scenario_text(&map, ""));
    bad_input(&cli(&["validate", &s]), &["pixel (11, 20)", "follower 1", "overlaps"]);
    // And a robot on the map edge.
    let map = write_map("edge", 60, 60, |x, y| match (x, y) {
        (30, 30) => [255, 0, 0],
        (0, 5) => [0, 255, 0],
        _ => [255; 3],
    });
    let s = write_scenario("edge.toml", &scenario_text(&map, ""));
    bad_input(&cli(&["run", &s]), &["pixel (0, 5)"]);
    // From [team], the key is named.
    let map = write_map("blank2", 100, 100, |_, _| [255; 3]);
    let s = write_scenario("team.toml", &scenario_text(&map, "[team]\nleader = [5.0, 5.0]\nfollowers = [[0.1, 3.0]]"));
    bad_input(&cli(&["run", &s]), &["team.followers[0]"]);
}

/// Usage errors in clap's words, with its suggestions and the usage line, on stderr: exit 2.
#[test]
fn usage_errors_say_what_clap_knows() {
    let usage = |args: &[&str], needles: &[&str]| {
        let out = cli(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(needles.iter().all(|n| err.contains(n)), "{args:?}: {err}");
        assert!(out.stdout.is_empty());
    };
    usage(&["swep", "x"], &["unrecognized subcommand 'swep'", "sweep", "Usage:"]);
    usage(&["run"], &["<SCENARIO>", "Usage:"]);
    usage(&[], &["Usage:", "run", "sweep"]);
    usage(&["run", "x.toml", "--bogus"], &["--bogus", "Usage:"]);
}

/// Inputs no machine can hold or that never end: refused on one line, before any work.
#[test]
fn sizes_beyond_any_machine_and_endless_files_are_refused() {
    let test08 = repo("worlds/thesis/test08.toml");
    let m = temp("never.json");
    let m = m.to_str().unwrap();
    bad_input(&cli(&["run", &test08, "--threads", "100000", "--metrics", m]), &["--threads 100000: at most 1024"]);
    bad_input(
        &cli(&["run", &test08, "--set", "tracking.log_len=9223372036854775807", "--metrics", m]),
        &["tracking.log_len: must be 1 to 10000000"],
    );
    let sphere = repo("worlds/navfn/three_discs.toml");
    for set in ["world.boundary.radius=1e4", "world.resolution=1e-6", "world.boundary.radius=1e300"] {
        bad_input(&cli(&["validate", &sphere, "--set", set]), &["world.resolution", "cells, more than 134217728"]);
    }
    bad_input(&cli(&["validate", &sphere, "--set", "world.resolution=1e300"]), &["at most the boundary's radius"]);
    // A scenario or a map that is a device: /dev/zero would never end.
    bad_input(&cli(&["validate", "/dev/zero"]), &["/dev/zero", "not a regular file"]);
    let zero = temp("zero.png");
    let _ = std::fs::remove_file(&zero);
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let s = write_scenario("zero.toml", &scenario_text(&zero, ""));
    bad_input(&cli(&["validate", &s]), &["world.map", "zero.png", "not a regular file"]);
    let dir = temp("folder.png");
    std::fs::create_dir_all(&dir).unwrap();
    let folder = write_scenario("folder.toml", &scenario_text(&dir, ""));
    bad_input(&cli(&["validate", &folder]), &["world.map", "is a folder"]);
    assert!(!Path::new(m).exists());
}

/// Values that would have been read as something else, or run nothing.
#[test]
fn inputs_that_mean_nothing_are_refused() {
    let test08 = repo("worlds/thesis/test08.toml");
    let m = temp("nothing.json");
    let m = m.to_str().unwrap();
    // A run of no step (no metric would describe anything).
    let zero = cli(&["run", &test08, "--steps", "0", "--metrics", m]);
    assert_eq!(zero.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&zero.stderr).contains("--steps"));
    bad_input(&cli(&["run", &test08, "--set", "sim.steps=0", "--metrics", m]), &["sim.steps: must be >= 1"]);
    // --steps beside a --set of the same key: which one was meant?
    bad_input(&cli(&["run", &test08, "--set", "sim=3", "--steps", "5"]), &["--steps and --set sim: give one of them"]);
    bad_input(&cli(&["run", &test08, "--set", "sim.steps=9", "--steps", "5"]), &["--set sim.steps"]);
    // A point of three numbers is not a point.
    let map = write_map("points", 60, 40, |_, _| [255; 3]);
    let s = write_scenario("three.toml", &scenario_text(&map, "[team]\nleader = [1.0, 2.0, 77.0]\nfollowers = 0"));
    bad_input(&cli(&["run", &s, "--metrics", m]), &["three.toml:5", "expected an array of length 2"]);
    // Robots outside the map, on every side, named by key; the map's extent is given.
    for (leader, follower, key) in [
        ("[100.0, 2.0]", "[3.0, 2.0]", "team.leader"),
        ("[3.0, 2.0]", "[3.0, 100.0]", "team.followers[0]"),
        ("[3.0, 2.0]", "[3.0, -100.0]", "team.followers[0]"),
        ("[3.0, 2.0]", "[-1e300, 2.0]", "team.followers[0]"),
    ] {
        let team = format!("[team]\nleader = {leader}\nfollowers = [{follower}]");
        let s = write_scenario("outside.toml", &scenario_text(&map, &team));
        bad_input(
            &cli(&["run", &s, "--metrics", m]),
            &[key, "is outside the map, which spans [0.000, 6.000] x [0.000, 4.000] m"],
        );
    }
    // Bytes of a binary file quoted in a message come out escaped, on one line.
    let ctrl = temp("ctrl.map");
    std::fs::write(&ctrl, b"type octile\nheight 2\x1c\x07\nwidth 2\nmap\n..\n..\n").unwrap();
    let s = write_scenario("ctrl.toml", &format!("[world]\nmap = {:?}\n", ctrl.display().to_string()));
    let out = cli(&["validate", &s]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(!err.trim_end().chars().any(char::is_control) && err.trim_end().lines().count() == 1, "{err:?}");
    assert!(!Path::new(m).exists());
}

#[test]
fn any_u64_seed_is_accepted() {
    let out = cli(&["run", &repo("worlds/thesis/test05.toml"), "--steps", "5", "--seed", "18446744073709551615"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// Outputs are checked before the run: the extension names the format.
#[test]
fn outputs_are_checked_before_the_run() {
    let scenario = repo("worlds/thesis/test08_single.toml");
    let (jpg, png) = (temp("fig.jpg"), temp("same.png"));
    let (jpg, png) = (jpg.to_str().unwrap(), png.to_str().unwrap());
    bad_input(&cli(&["run", &scenario, "--steps", "5", "--png", jpg]), &["--png", "fig.jpg", "*.png"]);
    assert!(!Path::new(jpg).exists());
    // Every format has its own extension, so one path cannot go to two outputs.
    bad_input(&cli(&["run", &scenario, "--png", png, "--metrics", png]), &["--metrics", "same.png", "*.json"]);
    let m = temp("twice.json");
    let m = m.to_str().unwrap();
    bad_input(&cli(&["run", &scenario, "--metrics", m, "--trajectory", m]), &["--trajectory", "*.csv"]);
    assert!(!Path::new(png).exists() && !Path::new(m).exists());
}

#[test]
fn failed_outputs_leave_no_file() {
    // An output folder that does not exist: exit 1, nothing half-written.
    let m = temp("no-such-dir/m.json");
    let out =
        cli(&["run", &repo("worlds/thesis/test08_single.toml"), "--steps", "10", "--metrics", m.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!m.exists());
}

#[test]
fn trajectory_is_bit_identical_over_thread_counts() {
    let run = |threads: &str| {
        let t = temp(&format!("traj-{threads}.csv"));
        let out = cli(&[
            "run",
            &repo("worlds/thesis/test05.toml"),
            "--steps",
            "300",
            "--threads",
            threads,
            "--trajectory",
            t.to_str().unwrap(),
        ]);
        assert!(out.status.success());
        std::fs::read_to_string(t).unwrap()
    };
    let one = run("1");
    assert!(one.lines().count() > 23 * 30, "{}", one.lines().count());
    assert_eq!(one, run("2"));
}
