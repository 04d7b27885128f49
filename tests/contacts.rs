//! What the contact metrics report is what the trajectory shows, and with
//! `[physics] contacts = "resolve"` bodies never pass into walls or into each other.
//!
//! Each test steps a run one step at a time and recomputes, by brute force over every pair
//! of body centres, what the metrics claim: the least pair distance, the contact events (a
//! pair closer than its radii, in contact until it parts by the hysteresis), the overlap.

use std::path::{Path, PathBuf};

use formation_core::metrics::{CONTACT_HYSTERESIS, CONTACT_SLACK};
use formation_core::vehicle::RobotKind;
use formation_core::{Scenario, Simulation};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(path)
}

fn load(path: &str, overrides: &[(&str, &str)]) -> Simulation {
    let o: Vec<(String, String)> = overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    Simulation::new(&Scenario::from_file(&repo(path), &o).unwrap()).unwrap()
}

/// Brute-force bookkeeping of the contact metrics over a trajectory.
struct Witness {
    min_pair: f64,
    contacts: Vec<(usize, usize)>,
    collisions: u64,
    /// The deepest body–body overlap seen (m).
    pair_overlap: f64,
    /// The deepest body–obstacle overlap seen (m).
    wall_overlap: f64,
}

impl Witness {
    fn new() -> Self {
        Self {
            min_pair: f64::INFINITY,
            contacts: Vec::new(),
            collisions: 0,
            pair_overlap: f64::NEG_INFINITY,
            wall_overlap: f64::NEG_INFINITY,
        }
    }

    /// Folds in the state the simulation holds now.
    fn observe(&mut self, sim: &Simulation) {
        let (p, r) = (sim.positions(), sim.radii());
        let mut next = Vec::new();
        for a in 0..p.len() {
            for b in a + 1..p.len() {
                let d = (p[a][0] - p[b][0]).hypot(p[a][1] - p[b][1]);
                self.min_pair = self.min_pair.min(d);
                self.pair_overlap = self.pair_overlap.max(r[a] + r[b] - d);
                let was = self.contacts.contains(&(a, b));
                if d < r[a] + r[b] + CONTACT_SLACK || (was && d <= r[a] + r[b] + CONTACT_HYSTERESIS) {
                    self.collisions += u64::from(!was);
                    next.push((a, b));
                }
            }
        }
        self.contacts = next;
        for (q, r) in p.iter().zip(&r) {
            self.wall_overlap = self.wall_overlap.max(r - sim.world().clearance(*q));
        }
    }
}

/// Steps `sim` `steps` times (stopping when every follower has arrived), observing the
/// state before each step, as the metrics do.
fn witness(sim: &mut Simulation, steps: u64) -> Witness {
    let mut w = Witness::new();
    for _ in 0..steps {
        if sim.scenario().sim.stop_when_arrived && sim.all_arrived() {
            break;
        }
        w.observe(sim);
        sim.step();
    }
    w
}

fn assert_metrics_match(what: &str, sim: &Simulation, w: &Witness) {
    let m = sim.metrics();
    let min_pair = m.min_pair_distance_m.unwrap();
    assert!(
        (min_pair - w.min_pair).abs() <= 1e-12 * w.min_pair,
        "{what}: min_pair_distance_m {min_pair} vs {}",
        w.min_pair
    );
    assert_eq!(m.collisions, w.collisions, "{what}: collisions");
}

/// Test 7a's differential team, as the thesis ran it (no contact model): its bodies do touch
/// (robots 7 and 8 at t ≈ 1.7 s), and the metrics, measured on body centres, say so; with
/// contacts resolved they still count the touches, of bodies held apart.
#[test]
fn differential_contacts_are_counted_on_body_centres() {
    let mut sim = load("worlds/thesis/test07a.toml", &[("physics.contacts", "\"none\"")]);
    let w = witness(&mut sim, 600);
    assert!(w.collisions > 0, "Test 7a's bodies touch");
    assert_metrics_match("test07a none", &sim, &w);
    let mut sim = load("worlds/thesis/test07a.toml", &[("physics.contacts", "\"resolve\"")]);
    let w = witness(&mut sim, 600);
    assert_metrics_match("test07a resolve", &sim, &w);
    assert!(w.pair_overlap <= 0.01, "overlap {}", w.pair_overlap);
}

/// A mixed team (differential robots with long HP offsets among holonomic ones) packed
/// tight: the metrics agree with the trajectory step for step, whatever the contact model.
#[test]
fn a_mixed_teams_metrics_agree_with_its_trajectory() {
    for model in ["none", "resolve"] {
        let mut sim = load(
            "worlds/thesis/test07a.toml",
            &[
                ("physics.contacts", &format!("{model:?}")),
                ("robots.alpha", "1.0"),
                ("robots.overrides", "[{ robot = 1, kind = \"holonomic\" }, { robot = 3, kind = \"holonomic\" }]"),
                ("links.vehicle.d0", "0.45"),
            ],
        );
        let w = witness(&mut sim, 400);
        assert!(w.collisions > 0, "{model}: the packed team touches");
        assert_metrics_match(model, &sim, &w);
    }
}

/// The fence world: one-pixel diagonal walls. With contacts resolved no body is ever inside
/// an obstacle (beyond 1 cm) or another body, in every tracking mode, with the obstacle
/// repulsion on and with it off (the links then drag the followers straight at the fences).
#[test]
fn bodies_never_enter_one_cell_walls_in_any_tracking_mode() {
    for mode in ["off", "v1", "v2", "los"] {
        for eta in ["2.0", "0.0"] {
            let what = format!("{mode}, eta {eta}");
            let overrides = [("tracking.mode", format!("{mode:?}")), ("obstacles.eta", eta.to_string())];
            let overrides: Vec<(&str, &str)> = overrides.iter().map(|(k, v)| (*k, v.as_str())).collect();
            let mut sim = load("worlds/maps/fences.toml", &overrides);
            let w = witness(&mut sim, 3000);
            assert!(w.wall_overlap <= 0.01, "{what}: a body {} m inside a wall", w.wall_overlap);
            assert!(w.pair_overlap <= 0.01, "{what}: two bodies overlap by {} m", w.pair_overlap);
            assert_metrics_match(&what, &sim, &w);
        }
    }
}

/// Without the contact model the same run lets bodies into the fences: the test above
/// could fail.
#[test]
fn without_contacts_bodies_walk_into_the_fences() {
    let mut sim = load("worlds/maps/fences.toml", &[("physics.contacts", "\"none\""), ("obstacles.eta", "0.0")]);
    let w = witness(&mut sim, 3000);
    assert!(w.wall_overlap > 0.05, "deepest {}", w.wall_overlap);
}

/// The contact model is deterministic: one thread and two give the same bits.
#[test]
fn resolved_contacts_are_the_same_on_any_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sim = load("worlds/thesis/test07a.toml", &[("links.vehicle.d0", "0.45")]);
            sim.run(300);
            (sim.positions(), sim.velocities(), sim.headings())
        })
    };
    assert_eq!(run(1), run(2));
}

/// Every scenario shipped under worlds/maps/, run as shipped: every follower home, no
/// collision, a positive clearance; and the metrics agree with the trajectory, every step.
#[test]
fn every_shipped_map_scenario_brings_its_team_home_untouched() {
    let mut names: Vec<PathBuf> = std::fs::read_dir(repo("worlds/maps"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 6, "{names:?}");
    for path in names {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let mut sim = load(&format!("worlds/maps/{name}"), &[]);
        let steps = sim.scenario().sim.steps;
        let w = witness(&mut sim, steps);
        let m = sim.metrics();
        assert_eq!(m.arrived, Some(m.n_followers), "{name}: {m:?}");
        assert_eq!(m.collisions, 0, "{name}: {m:?}");
        assert!(m.min_obstacle_clearance_m.is_some_and(|c| c > 0.0), "{name}: {m:?}");
        assert!(w.wall_overlap < 0.0 && w.pair_overlap < 0.0, "{name}: overlaps {} {}", w.wall_overlap, w.pair_overlap);
        assert_metrics_match(&name, &sim, &w);
    }
}

/// Holonomic teams, whose least pair distance the metrics take from the pair pass's nearest
/// distances when those are exact (over all pairs, or within the grid's reach): the metrics
/// agree with the trajectory after every step, over all pairs and over the grid, with and
/// without the contact model. Test 2 packs 45 robots into a disc (many contacts); Test 5
/// shakes them with random forces.
#[test]
fn a_holonomic_teams_metrics_agree_with_its_trajectory_every_step() {
    for world in ["worlds/thesis/test02.toml", "worlds/thesis/test05.toml"] {
        for neighbours in ["all-pairs", "grid"] {
            for model in ["none", "resolve"] {
                let what = format!("{world} {neighbours} {model}");
                let mut sim = load(
                    world,
                    &[("physics.contacts", &format!("{model:?}")), ("sim.neighbours", &format!("{neighbours:?}"))],
                );
                let robots = &sim.scenario().robots;
                assert!(robots.kind == RobotKind::Holonomic && robots.overrides.is_empty(), "{what}: holonomic");
                let mut w = Witness::new();
                for step in 0..300 {
                    w.observe(&sim);
                    sim.step();
                    assert_metrics_match(&format!("{what} step {step}"), &sim, &w);
                }
            }
        }
    }
}

/// The contact model's stress case: 1 024 bodies that all-to-all cubic-log links press into
/// a jam 30 bodies across. Each correction crosses about one body a sweep, so it takes many
/// sweeps of the pairs in order (Gauss–Seidel) to hold them apart, and the impulses of its
/// velocity pass found together: the deepest overlap over the collapse stays within 3 mm
/// (1.3 mm measured). The 8 simultaneous sweeps this model once had left 40 cm, 64 in order
/// 2.3 cm, and 256 with a velocity pass of one sweep 6.2 mm. The least pair distance is the
/// trajectory's.
#[test]
fn a_jammed_crowd_stays_apart() {
    let mut sim = load("worlds/scale/collapse1024.toml", &[]);
    assert_eq!(sim.positions().len(), 1025);
    let (mut deepest, mut least) = (f64::NEG_INFINITY, f64::INFINITY);
    for _ in 0..300 {
        let (p, r) = (sim.positions(), sim.radii());
        for a in 0..p.len() {
            for b in a + 1..p.len() {
                let d = (p[a][0] - p[b][0]).hypot(p[a][1] - p[b][1]);
                least = least.min(d);
                deepest = deepest.max(r[a] + r[b] - d);
            }
        }
        sim.step();
    }
    assert!(deepest <= 3e-3, "the jam overlaps by {deepest} m");
    assert!(deepest > 0.0 && sim.metrics().collisions > 1000, "the crowd jams: {deepest} m, {:?}", sim.metrics());
    let min_pair = sim.metrics().min_pair_distance_m.unwrap();
    assert!((min_pair - least).abs() <= 1e-12 * least, "min_pair_distance_m {min_pair} vs {least}");
}

/// The inelastic velocity pass leaves no contact approaching: in the collapsing crowd,
/// after every step, touching bodies close on each other at most a fraction of the 6 m/s
/// they arrive at (0.10 m/s measured), and once the crowd has jammed (from step 150) hardly
/// at all (0.03 m/s). One sweep from nothing, as this model once had, left touching pairs
/// closing at 7.3 and 6.1 m/s: removing one pair's approach passes it on to the next.
#[test]
fn a_jam_leaves_no_contact_approaching() {
    let mut sim = load("worlds/scale/collapse1024.toml", &[]);
    let (mut collapsing, mut jammed): (f64, f64) = (0.0, 0.0);
    for step in 0..300 {
        sim.step();
        let (p, v, r) = (sim.positions(), sim.velocities(), sim.radii());
        let fastest = if step < 150 { &mut collapsing } else { &mut jammed };
        for a in 0..p.len() {
            for b in a + 1..p.len() {
                let (dx, dy) = (p[b][0] - p[a][0], p[b][1] - p[a][1]);
                let d = dx.hypot(dy);
                if d <= r[a] + r[b] + CONTACT_SLACK {
                    let closing = -((v[b][0] - v[a][0]) * dx + (v[b][1] - v[a][1]) * dy) / d;
                    *fastest = fastest.max(closing);
                }
            }
        }
    }
    assert!(collapsing <= 1.0, "touching bodies close at {collapsing} m/s in the collapse");
    assert!(jammed <= 0.2, "touching bodies close at {jammed} m/s in the jam");
}
