//! Extreme inputs (issue 13), each with a defined outcome: it runs and stays finite, or it is
//! an error that names the culprit. The catalogue of bad inputs is `tests/README.md`.

mod common_world;

use std::path::Path;

use common_world::{open_map, scenario_text, write_map};
use formation_core::{Error, MetricValue, Scenario, Simulation, WorldError};

const WHITE: [u8; 3] = [255; 3];
const BLACK: [u8; 3] = [0; 3];
const RED: [u8; 3] = [255, 0, 0];
const GREEN: [u8; 3] = [0, 255, 0];

fn scenario(map: &Path, extra: &str) -> Scenario {
    Scenario::from_toml(&scenario_text(map, extra), "extreme.toml", Path::new("/"), &[]).unwrap()
}

fn build(map: &Path, extra: &str) -> Result<Simulation, Error> {
    Simulation::new(&scenario(map, extra))
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Steps `n` times, checking after every step that no number of the state is NaN or infinite.
fn run_finite(sim: &mut Simulation, n: u64) {
    for k in 0..n {
        sim.step();
        let p = sim.positions();
        let v = sim.velocities();
        let finite = p.iter().chain(&v).chain(&sim.hp_positions()).all(|q| q[0].is_finite() && q[1].is_finite())
            && sim.headings().iter().all(|h| h.is_finite())
            && sim.leader_position().iter().all(|c| c.is_finite());
        assert!(finite, "step {}: positions {p:?} velocities {v:?}", k + 1);
    }
    for (name, value) in sim.metrics().entries() {
        if let MetricValue::Float(x) = value {
            assert!(x.is_finite(), "metric {name} = {x}");
        }
    }
}

#[test]
fn a_leader_alone_runs_without_pair_metrics() {
    let map = open_map();
    for followers in ["[]", "0"] {
        let mut sim = build(
            &map,
            &format!("[team]\nleader = [30.0, 30.0]\nfollowers = {followers}\n[leader]\npath = [[40.0, 35.0]]"),
        )
        .unwrap();
        assert_eq!((sim.n_robots(), sim.n_followers()), (1, 0));
        run_finite(&mut sim, 300);
        let m = sim.metrics();
        assert_eq!(m.min_pair_distance_m, None, "{m:?}");
        assert_eq!((m.n_robots, m.n_followers, m.collisions, m.trapped), (1, 0, 0, 0));
        assert_eq!(m.formation_error_m, 0.0);
        assert!(m.max_speed_mps > 0.5, "the leader should have moved: {m:?}");
        assert!(!m.entries().iter().any(|(n, _)| *n == "min_pair_distance_m"));
    }
    // The same from a bitmap that has only the red pixel.
    let map = write_map("red-only", 100, 100, |x, y| if (x, y) == (50, 50) { RED } else { WHITE });
    let mut sim = build(&map, "").unwrap();
    run_finite(&mut sim, 50);
    assert_eq!(sim.metrics().min_pair_distance_m, None);
}

#[test]
fn coincident_robots_separate_with_a_warning() {
    let map = open_map();
    for (label, extra) in [
        ("saturated", ""),
        ("unsaturated", "[sim]\nf_max = 0.0\nv_max = 0.0\n"),
        ("conic", "[links.vehicle]\npotential = \"conic\"\n"),
        ("quadratic", "[links.vehicle]\npotential = \"quadratic\"\n"),
        ("differential", "[robots]\nkind = \"differential\"\n"),
    ] {
        let mut sim = build(
            &map,
            &format!("[team]\nleader = [36.0, 30.0]\nfollowers = [[30.0, 30.0], [30.0, 30.0], [30.0, 30.0]]\n{extra}"),
        )
        .unwrap();
        let w = sim.warnings().join("; ");
        for pair in ["robots 1 and 2", "robots 1 and 3", "robots 2 and 3"] {
            assert!(w.contains(pair) && w.contains("separate"), "{label}: {w}");
        }
        run_finite(&mut sim, 200);
        let p = sim.positions();
        for (i, j) in [(1, 2), (1, 3), (2, 3)] {
            assert!(dist(p[i], p[j]) > 0.0, "{label}: robots {i} and {j} still coincide: {p:?}");
        }
    }
    // A follower on top of the leader is the same warning.
    let sim = build(&map, "[team]\nleader = [30.0, 30.0]\nfollowers = [[30.0, 30.0]]").unwrap();
    assert!(sim.warnings().iter().any(|w| w.contains("robots 0 and 1")), "{:?}", sim.warnings());
}

#[test]
fn a_leader_led_off_the_map_is_a_warning() {
    let map = open_map();
    let team = "[team]\nleader = [30.0, 30.0]\nfollowers = [[25.0, 30.0]]\n";
    let off = |extra: &str| -> Vec<String> {
        let sim = build(&map, &format!("{team}{extra}")).unwrap();
        sim.warnings().iter().filter(|w| w.contains("outside the map")).cloned().collect()
    };
    // Inside the 60 m square, on its edge included: nothing to say.
    assert_eq!(off("[leader]\npath = [[0.0, 60.0], [59.0, 1.0]]\n"), Vec::<String>::new());
    let w = off("[leader]\npath = [[40.0, 30.0], [61.0, 30.0], [-5.0, 3.0]]\n");
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].starts_with("leader.path[1] (61.000, 30.000) m is outside the map ([0.000, 60.000] x"), "{w:?}");
    // A virtual leader may start anywhere; off the map it is named.
    let virt = "[team]\nleader = [70.0, 30.0]\nfollowers = [[25.0, 30.0]]\n[leader]\nkind = \"virtual\"\n";
    let sim = build(&map, virt).unwrap();
    assert!(
        sim.warnings()
            .iter()
            .any(|w| w.starts_with("the virtual leader starts at (70.000, 30.000) m, outside the map")),
        "{:?}",
        sim.warnings()
    );
    // A robot leader there is still an error.
    let err = build(&map, "[team]\nleader = [70.0, 30.0]\nfollowers = [[25.0, 30.0]]\n").unwrap_err().to_string();
    assert!(err.contains("team.leader") && err.contains("is outside the map"), "{err}");
}

#[test]
fn a_robot_on_the_map_edge_is_an_error_naming_the_pixel() {
    // A follower pixel in the left column, a leader pixel in the bottom-right corner, and a
    // follower next to a wall: each is an error naming that pixel.
    for (what, pixel) in [("follower on the edge", (0, 5)), ("leader in the corner", (19, 19))] {
        let map = write_map("edge", 20, 20, |x, y| match (x, y) {
            p if p == pixel => {
                if what.starts_with("leader") {
                    RED
                } else {
                    GREEN
                }
            }
            (10, 10) if what.starts_with("follower") => RED,
            _ => WHITE,
        });
        let e = build(&map, "").unwrap_err();
        assert!(matches!(e, Error::World(WorldError::Pixel { x, y, .. }) if (x, y) == pixel), "{what}: {e:?}");
        let shown = e.to_string();
        assert!(shown.contains(&format!("pixel ({}, {})", pixel.0, pixel.1)), "{shown}");
        assert!(shown.contains("overlaps an obstacle or the map edge") && !shown.contains('\n'), "{shown}");
    }
    let map = write_map("by-wall", 20, 20, |x, y| match (x, y) {
        (10, 10) => RED,
        (4, 4) => GREEN,
        (5, 4) => BLACK,
        _ => WHITE,
    });
    let e = build(&map, "").unwrap_err().to_string();
    assert!(e.contains("pixel (4, 4)") && e.contains("follower 1"), "{e}");

    // Placed by [team] instead: the error names the key.
    let map = open_map();
    let e = build(&map, "[team]\nleader = [0.0, 30.0]\nfollowers = 0").unwrap_err().to_string();
    assert!(e.contains("team.leader") && e.contains("the leader at (0.000, 30.000)"), "{e}");
    let e = build(&map, "[team]\nleader = [30.0, 30.0]\nfollowers = [[35.0, 35.0], [59.9, 30.0]]").unwrap_err();
    assert!(e.to_string().contains("team.followers[1]"), "{e}");
    let e = build(&map, "[team]\nleader = [30.0, 30.0]\nfollowers = [[-5.0, 30.0]]").unwrap_err();
    assert!(e.to_string().contains("team.followers[0]"), "{e}");
}

#[test]
fn a_huge_time_step_stays_finite() {
    // dt = 1 s is far beyond stability for the link and damping gains; the force and speed
    // limits keep the state bounded (at most v_max · dt a step), so it stays finite.
    let map = open_map();
    for kind in ["holonomic", "differential"] {
        let mut sim = build(
            &map,
            &format!(
                "[robots]\nkind = \"{kind}\"\n[team]\nleader = [30.0, 30.0]\nfollowers = 12\nspacing = 2.0\n\
                 [leader]\npath = [[45.0, 30.0], [30.0, 45.0]]\n[random]\nmin = -5.0\nmax = 5.0\n[sim]\ndt = 1.0"
            ),
        )
        .unwrap();
        run_finite(&mut sim, 500);
        let m = sim.metrics();
        assert!(m.max_speed_mps <= 6.0 + 1e-9, "{kind}: {m:?}");
    }
}

#[test]
fn one_pixel_worlds() {
    // A single white pixel: nothing places a leader.
    let white = write_map("one-white", 1, 1, |_, _| WHITE);
    let e = build(&white, "").unwrap_err().to_string();
    assert!(e.contains("no red (leader) pixel") && e.contains("[team]"), "{e}");
    // A single red pixel 0.1 m wide: the leader's 0.25 m disc overlaps the map edge.
    let red = write_map("one-red", 1, 1, |_, _| RED);
    let e = build(&red, "").unwrap_err();
    assert!(matches!(e, Error::World(WorldError::Pixel { x: 0, y: 0, .. })), "{e:?}");
    // A single black pixel: an obstacle, so no leader either.
    let black = write_map("one-black", 1, 1, |_, _| BLACK);
    assert!(build(&black, "").unwrap_err().to_string().contains("no red (leader) pixel"));

    // At 1 m per pixel the leader fits in the middle: it runs, sonar echoes from every side.
    for (map, extra) in [(&red, ""), (&white, "[team]\nleader = [0.5, 0.5]\nfollowers = 0")] {
        let text = format!("[world]\nmap = {:?}\nresolution = 1.0\n{extra}\n", map.display().to_string());
        let s = Scenario::from_toml(&text, "one.toml", Path::new("/"), &[]).unwrap();
        let mut sim = Simulation::new(&s).unwrap();
        assert_eq!(sim.world().grid.width() * sim.world().grid.height(), 1);
        run_finite(&mut sim, 100);
        let p = sim.positions()[0];
        assert!(dist(p, [0.5, 0.5]) < 0.25, "the leader left its pixel: {p:?}");
        assert!(sim.sonar_readings().iter().all(|r| r.is_finite()), "{:?}", sim.sonar_readings());
        // No follower fits beside it.
        let s = Scenario::from_toml(
            &format!(
                "[world]\nmap = {:?}\nresolution = 1.0\n[team]\nleader = [0.5, 0.5]\nfollowers = 1\n",
                map.display().to_string()
            ),
            "one.toml",
            Path::new("/"),
            &[],
        )
        .unwrap();
        let e = Simulation::new(&s).unwrap_err().to_string();
        assert!(e.contains("team.followers") && e.contains("only 0 of 1 followers fit"), "{e}");
    }
}

#[test]
fn a_million_followers_is_a_placement_error() {
    // 10 m × 10 m: the error says how many fitted, after a bounded search (no abort, no OOM).
    let map = write_map("small", 100, 100, |_, _| WHITE);
    for layout in ["hex", "grid", "random"] {
        let e = build(
            &map,
            &format!("[team]\nleader = [5.0, 5.0]\nfollowers = 1000000\nlayout = \"{layout}\"\nspacing = 1.0"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("team.followers") && e.contains("of 1000000 followers fit"), "{layout}: {e}");
        let fitted: usize = e.split("only ").nth(1).and_then(|s| s.split(' ').next()).unwrap().parse().unwrap();
        assert!((1..1000).contains(&fitted), "{layout}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
}

#[test]
fn empty_and_unreadable_images_are_format_errors() {
    let dir = std::env::temp_dir().join(format!("formation-extremes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, bytes) in [
        ("empty.png", &b""[..]),
        ("text.png", b"not an image at all"),
        ("truncated.png", b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR\x00\x00"),
        ("zero-width.ppm", b"P6\n0 4\n255\n"),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let e = build(&path, "").unwrap_err();
        let shown = e.to_string();
        assert!(matches!(e, Error::World(WorldError::Format { .. })), "{name}: {e:?}");
        let why = if name.starts_with("zero") { "the image is empty" } else { "not a readable image" };
        assert!(shown.contains(name) && shown.contains(why) && !shown.contains('\n'), "{shown}");
    }
}

/// The scenario rows of the catalogue in `tests/README.md` that no other test covers: each
/// is one line naming the file and the key (or line), through the library as the CLI sees it.
#[test]
fn bad_scenario_inputs_name_file_and_key() {
    let blank = write_map("blank", 100, 100, |_, _| WHITE);
    let map = format!("[world]\nmap = {:?}\n", blank.display().to_string());
    let team = "[team]\nleader = [5.0, 5.0]\n";
    for (text, needles) in [
        ("[world]\nresolution = 0.1\n".to_string(), &["bad.toml", "map"][..]),
        (format!("{map}[sim]\nsteps = \"many\"\n"), &["bad.toml:4", "expected u64"]),
        (format!("{map}[links.vehicle]\npotential = \"gauss\"\n"), &["bad.toml:4", "unknown variant `gauss`"]),
        (format!("{map}resolution = 0.0\n"), &["world.resolution", "must be > 0"]),
        (format!("{map}[leader]\nplan = true\n"), &["leader.plan", "[goal]"]),
        (format!("{map}[sim]\nstop_when_arrived = true\n"), &["sim.stop_when_arrived", "[goal]"]),
        (format!("{map}[goal]\ncenter = [1.0, 1.0]\nradius = 0.0\n"), &["goal.radius"]),
        (format!("{map}[tracking]\nxi_max = 2.0\n"), &["tracking.xi_max", "[-1, 1]"]),
        (format!("{map}[robots.groups.purple]\nradius = 0.2\n"), &["robots.groups.purple", "unknown colour"]),
        (format!("{map}[[robots.overrides]]\nradius = 0.2\n"), &["robots.overrides[0].robot", "required"]),
        (format!("{map}{team}followers = -3\n"), &["bad.toml:5", "must be ≥ 0, got -3"]),
        (format!("{map}{team}followers = 3\nspacing = 0.0\n"), &["team.spacing", "must be > 0"]),
        (format!("{map}{team}followers = [[1.0, inf]]\n"), &["team.followers[0][1]", "finite"]),
        (format!("{map}[leader]\nspeed = 1e300\n"), &["leader.speed", "at most 1e9 m/s", "got 1e300"]),
    ] {
        let e = Scenario::from_toml(&text, "bad.toml", Path::new("/"), &[]).unwrap_err().to_string();
        for n in needles {
            assert!(e.contains(n) && !e.contains('\n'), "{text:?}: {e:?} lacks {n:?}");
        }
    }
    // Map files: an unknown extension, a PGM given as a bitmap.
    let dir = std::env::temp_dir().join(format!("formation-extremes-ext-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["map.jpg", "map.pgm", "map"] {
        let path = dir.join(name);
        std::fs::write(&path, b"P5\n1 1\n255\n\xff").unwrap();
        let e = build(&path, "").unwrap_err().to_string();
        assert!(e.contains(name) && e.contains("unknown map format"), "{e}");
    }
    // A scenario file that is not UTF-8, and one that does not exist.
    let path = dir.join("latin1.toml");
    std::fs::write(&path, b"[world]\nmap = \"a.png\"\n# \xe9\n").unwrap();
    let e = Scenario::from_file(&path, &[]).unwrap_err().to_string();
    assert!(e.contains("latin1.toml") && e.contains("UTF-8"), "{e}");
    let e = Scenario::from_file(&dir.join("nothere.toml"), &[]).unwrap_err().to_string();
    assert!(e.contains("nothere.toml"), "{e}");
}
