//! Physics that would fail if an equation were wrong: equilibria at d0, energy
//! conservation (κ = 0) and dissipation (κ > 0), walls that are never entered, and
//! bit-identical results on any thread count.

mod common_world;

use std::path::Path;

use common_world::{open_map, scenario_text, write_map};
use formation_core::scenario::PairKernel;
use formation_core::{Scenario, Simulation};

fn sim(map: &Path, extra: &str) -> Simulation {
    let s = Scenario::from_toml(&scenario_text(map, extra), "test.toml", Path::new("/"), &[]).unwrap();
    Simulation::new(&s).unwrap()
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// A static leader robot and one follower: the follower settles at the leader link's d0.
fn settles_at_d0(potential: &str) {
    let map = open_map();
    let mut s = sim(
        &map,
        &format!(
            "[team]\nleader = [30.0, 30.0]\nfollowers = [[33.0, 32.0]]\n\
             [links.leader]\npotential = \"{potential}\"\nxi = 0.4\nd0 = 6.0\nd1 = 100.0\n[sim]\nf_max = 0.0\nv_max = 0.0"
        ),
    );
    s.run(6000);
    let p = s.positions();
    assert!((dist(p[0], p[1]) - 6.0).abs() < 1e-3, "{potential}: leader distance {}", dist(p[0], p[1]));

    // Two followers on a line through a virtual leader: both links are satisfied at
    // q12 = 4 (vehicle d0) with each follower at 2 (leader d0). (Off the line the angular
    // mode is only quartic and converges algebraically, which would test patience.)
    let mut s = sim(
        &map,
        &format!(
            "[team]\nleader = [30.0, 30.0]\nfollowers = [[27.0, 30.0], [31.0, 30.0]]\n[leader]\nkind = \"virtual\"\n\
             [links.leader]\npotential = \"{potential}\"\nxi = 0.4\nd0 = 2.0\n\
             [links.vehicle]\npotential = \"{potential}\"\nxi = 0.4\nd0 = 4.0\n[sim]\nf_max = 0.0\nv_max = 0.0"
        ),
    );
    s.run(8000);
    let p = s.positions();
    assert!((dist(p[0], p[1]) - 4.0).abs() < 1e-3, "{potential}: pair distance {}", dist(p[0], p[1]));
}

/// A scenario changed after it was loaded (its fields are public) is validated again when a
/// simulation is built from it.
#[test]
fn a_scenario_changed_after_loading_is_validated_again() {
    let map = open_map();
    let team = "[team]\nleader = [30.0, 30.0]\nfollowers = [[33.0, 32.0]]";
    let mut s = Scenario::from_toml(&scenario_text(&map, team), "s.toml", Path::new("/"), &[]).unwrap();
    assert!(Simulation::new(&s).is_ok());
    s.robots.radius = -1.0;
    let Err(err) = Simulation::new(&s) else { panic!("a negative radius was accepted") };
    let err = err.to_string();
    assert!(err.contains("robots.radius"), "{err}");
}

#[test]
fn quadratic_settles_at_d0() {
    settles_at_d0("quadratic");
}

#[test]
fn cubic_log_settles_at_d0() {
    settles_at_d0("cubic-log");
}

/// The conic well's force has constant magnitude and flips at d0: the follower chatters
/// around d0 (thesis Test 1) but stays within ξ·dt²-scale of it once damped.
#[test]
fn conic_stays_near_d0() {
    let map = open_map();
    let mut s = sim(
        &map,
        "[team]\nleader = [30.0, 30.0]\nfollowers = [[33.0, 32.0]]\n\
         [links.leader]\npotential = \"conic\"\nxi = 1.8\nd0 = 6.0\n[sim]\nf_max = 0.0\nv_max = 0.0",
    );
    s.run(3000);
    let mut worst: f64 = 0.0;
    for _ in 0..3000 {
        s.step();
        let p = s.positions();
        worst = worst.max((dist(p[0], p[1]) - 6.0).abs());
    }
    // Bound: ten steps of the full force, 10 ξ dt² = 1.8e-3 m (measured: 1.06e-3 m).
    assert!(worst < 1.8e-3, "conic follower strays {worst} m from d0");
}

/// Kinetic energy of the followers plus their pair and leader-link potentials.
///
/// Semi-implicit Euler's velocities live half a step behind the positions (it is leapfrog
/// in disguise), so the kinetic term uses the synchronised `v + ½ dt a(q)`, with the
/// acceleration recomputed here from eq. 2.13 as an independent oracle.
fn energy(s: &Simulation) -> f64 {
    let (p, v) = (s.positions(), s.velocities());
    let lead = s.leader_position();
    let first = usize::from(s.leader_is_body());
    let (vl, ll) = (s.params().vehicle, s.params().leader_link);
    let dt = s.params().dt;
    let pull = |link: &formation_core::potential::LinkParams, from: [f64; 2], to: [f64; 2]| {
        let r = dist(from, to);
        let f = link.magnitude(r);
        [f * (to[0] - from[0]) / r, f * (to[1] - from[1]) / r]
    };
    let mut e = 0.0;
    for i in first..p.len() {
        let mut a = pull(&ll, p[i], lead);
        for j in first..p.len() {
            if j != i {
                let b = pull(&vl, p[i], p[j]);
                a = [a[0] + b[0], a[1] + b[1]];
            }
        }
        let w = [v[i][0] + 0.5 * dt * a[0], v[i][1] + 0.5 * dt * a[1]];
        e += 0.5 * (w[0] * w[0] + w[1] * w[1]) + ll.potential(dist(p[i], lead));
        for j in i + 1..p.len() {
            e += vl.potential(dist(p[i], p[j]));
        }
    }
    e
}

const TEST4: &str = "[team]\nleader = [30.0, 30.0]\nfollowers = [[34.0, 30.0], [30.0, 36.0]]\n\
    [links.leader]\nxi = 0.1\nd0 = 5.0\n[links.vehicle]\nxi = 0.01\nd0 = 3.0\n[sim]\nf_max = 0.0\nv_max = 0.0";

/// Test 4: κ = 0, no saturation, static leader: total energy is conserved to 1 %.
#[test]
fn undamped_energy_is_conserved() {
    let map = open_map();
    // The thesis' idealisation: the energy law is the potentials'; an inelastic contact
    // (a follower swinging through the static leader) would dissipate.
    let mut s = sim(&map, &format!("{TEST4}\nkappa = 0.0\n[physics]\ncontacts = \"none\""));
    let e0 = energy(&s);
    let (mut lo, mut hi) = (e0, e0);
    for _ in 0..1000 {
        s.step();
        let e = energy(&s);
        lo = lo.min(e);
        hi = hi.max(e);
    }
    assert!(s.leader_velocity() == [0.0, 0.0], "the static leader moved");
    assert!(e0 > 1.0, "the test needs energy to move: {e0}");
    assert!((hi - lo) / e0 < 0.01, "energy drifted from {e0} within [{lo}, {hi}]");
}

/// κ > 0 with a static leader: energy never rises by more than the integrator's error
/// (semi-implicit Euler's energy oscillates by O(dt) of the power: bound 1e-3 of E0).
#[test]
fn damped_energy_does_not_increase() {
    let map = open_map();
    let mut s = sim(&map, &format!("{TEST4}\nkappa = 2.0"));
    let e0 = energy(&s);
    let mut prev = e0;
    for _ in 0..1000 {
        s.step();
        let e = energy(&s);
        assert!(e <= prev + 1e-3 * e0, "energy rose from {prev} to {e}");
        prev = e;
    }
    assert!(prev < 0.5 * e0, "damping dissipated too little: {e0} -> {prev}");
}

/// A leader driven straight at a wall by the operator never enters it: the repulsion
/// (3.3) stops it and, once the command is gone, pushes it back out of d_l.
#[test]
fn wall_is_never_entered() {
    // Wall: pixels x >= 400 (x >= 40 m).
    let map = write_map("wall", 600, 300, |x, _| if x >= 400 { [0; 3] } else { [255; 3] });
    let mut s = sim(&map, "[team]\nleader = [30.0, 15.0]\nfollowers = [[20.0, 15.0]]");
    s.set_leader_velocity([3.0, 0.0]).unwrap();
    let mut closest = f64::INFINITY;
    for _ in 0..3000 {
        s.step();
        closest = closest.min(40.0 - s.leader_position()[0] - 0.25);
    }
    assert!(closest > 0.0, "the leader reached the wall: clearance {closest}");
    assert!(s.metrics().obstacle_contacts == 0 && s.metrics().min_obstacle_clearance_m.is_some_and(|c| c > 0.0));
    s.set_leader_velocity([0.0, 0.0]).unwrap();
    s.run(2000);
    let gap = 40.0 - s.leader_position()[0] - 0.25;
    assert!(gap > closest && gap > 3.0, "not pushed back: {closest} -> {gap}");
}

/// The same scenario gives the same bits on 1, 2 and 3 threads.
#[test]
fn thread_count_determinism() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test05.toml");
    let run = |threads: usize, kernel: &str| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let over = [("sim.steps".into(), "400".into()), ("sim.kernel".into(), format!("\"{kernel}\""))];
            let mut s = formation_core::load(&path, &over).unwrap();
            s.run(400);
            (s.positions(), s.velocities(), s.sonar_readings().to_vec())
        })
    };
    for kernel in PairKernel::available().into_iter().map(PairKernel::name) {
        let one = run(1, kernel);
        assert_eq!(one, run(2, kernel), "{kernel}");
        assert_eq!(one, run(3, kernel), "{kernel}");
    }
}

/// Every kernel this CPU has tells the same story: `portable` and `avx2` (the same arithmetic
/// in one AVX2 register) the same bits, `avx512` (1/r from `vrsqrt14pd`, refined) the same
/// robots within a micrometre after 2 000 steps of Test 5, with other last bits. A kernel the
/// CPU lacks is reported as skipped, and `auto` runs as the kernel it resolves to.
#[test]
fn every_pair_kernel_tells_the_same_story() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test05.toml");
    let run = |kernel: PairKernel| {
        let over = [("sim.kernel".into(), format!("\"{}\"", kernel.name()))];
        let mut s = formation_core::load(&path, &over).unwrap();
        s.run(2000);
        s.positions()
    };
    let portable = run(PairKernel::Portable);
    for kernel in [PairKernel::Avx2, PairKernel::Avx512] {
        if !kernel.runs_here() {
            eprintln!("skipped the {} kernel: this CPU lacks it", kernel.name());
            continue;
        }
        let other = run(kernel);
        if kernel == PairKernel::Avx2 {
            assert_eq!(other, portable, "avx2 is the portable arithmetic, bit for bit");
        } else {
            let worst = other.iter().zip(&portable).map(|(a, p)| (a[0] - p[0]).hypot(a[1] - p[1])).fold(0.0, f64::max);
            assert!(worst < 1e-6, "{worst} m apart");
            assert_ne!(other, portable, "the AVX-512 kernel's last bits differ");
        }
    }
    assert_eq!(
        run(PairKernel::Auto),
        run(PairKernel::Auto.resolved()),
        "auto is {}",
        PairKernel::Auto.resolved().name()
    );
    let err = formation_core::load(&path, &[("sim.kernel".into(), "\"fast\"".into())]).unwrap_err().to_string();
    assert!(err.contains("kernel") && err.contains("fast"), "{err}");
}

fn load_thesis(name: &str) -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis").join(name);
    formation_core::load(&path, &[]).unwrap()
}

/// Tests 7 and 9: differential teams keep formation without collision, and Test 9's
/// followers reach the goal region among obstacles. (Test 7a's 20 robots, spreading from
/// their start, touch once: robots 7 and 8 at t ≈ 1.7 s, centres 0.468 m apart, as the
/// body-centre metrics report; with contacts resolved they are held 0.5 m apart.)
#[test]
fn differential_teams_do_not_collide() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test07a.toml");
    for (model, closest) in [("none", 0.46), ("resolve", 0.5 - 1e-6)] {
        let mut s = formation_core::load(&path, &[("physics.contacts".into(), format!("{model:?}"))]).unwrap();
        s.run(s.scenario().sim.steps);
        let m = s.metrics();
        // Held apart, the pair still touches (it may part and touch again).
        assert!(if model == "none" { m.collisions == 1 } else { m.collisions >= 1 }, "test07a {model}: {m:?}");
        assert!(m.min_pair_distance_m.is_some_and(|d| d > closest), "test07a {model}: {m:?}");
    }
    for name in ["test07b.toml", "test09_1.toml", "test09_5.toml", "test09_10.toml"] {
        let mut s = load_thesis(name);
        s.run(s.scenario().sim.steps);
        let m = s.metrics();
        assert_eq!(m.collisions, 0, "{name}: {m:?}");
        assert!(
            m.min_obstacle_clearance_m.is_some_and(|c| c > 0.0) && m.heading_rate_rms_radps.is_some(),
            "{name}: {m:?}"
        );
        if name.starts_with("test09") {
            assert_eq!(m.arrived_fraction, Some(1.0), "{name}: {m:?}");
        }
        // The HP is L = αR ahead of the centre along the heading (2.23).
        let (c, h, hp) = (s.positions(), s.headings(), s.hp_positions());
        for i in 0..c.len() {
            let l = 0.25;
            assert!(
                (hp[i][0] - c[i][0] - l * h[i].cos()).abs() < 1e-12
                    && (hp[i][1] - c[i][1] - l * h[i].sin()).abs() < 1e-12
            );
        }
    }
}

/// The oscillation fix: damping the HP's lateral velocity lowers the turn-rate RMS of
/// Test 9 (10 followers) by at least a third, without costing arrival or contacts.
#[test]
fn lateral_damping_calms_the_heading() {
    let run = |name: &str| {
        let mut s = load_thesis(name);
        s.run(6000);
        s.metrics()
    };
    let (plain, damped) = (run("test09_10.toml"), run("test09_10_damped.toml"));
    let (a, b) = (plain.heading_rate_rms_radps.unwrap(), damped.heading_rate_rms_radps.unwrap());
    assert!(b < 0.67 * a, "turn-rate RMS {a} -> {b}");
    assert_eq!((damped.collisions, damped.arrived_fraction), (0, Some(1.0)));
}

/// A mixed team: one follower (row 2) overridden to differential among holonomic ones.
#[test]
fn mixed_teams_run_together() {
    let map = open_map();
    let mut s = sim(
        &map,
        "[team]\nleader = [30.0, 30.0]\nfollowers = [[26.0, 30.0], [34.0, 30.0], [30.0, 25.0]]\n\
         [[robots.overrides]]\nrobot = 2\nkind = \"differential\"\nalpha = 0.5\n[leader]\npath = [[40.0, 30.0]]",
    );
    use formation_core::scenario::RobotKind::{Differential, Holonomic};
    assert_eq!(s.kinds(), vec![Holonomic, Holonomic, Differential, Holonomic]);
    s.run(3000);
    let m = s.metrics();
    assert_eq!(m.collisions, 0);
    assert!(s.positions().iter().all(|p| p[0] > 31.0), "the team did not follow: {:?}", s.positions());
}

/// Appendix A / 6.1: followers descending the navigation function gather around a static
/// leader in a sphere world from starts behind its discs, without touching one.
#[test]
fn navigation_leader_link_brings_followers_home() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/navfn/three_discs.toml");
    let mut s = formation_core::load(&path, &[]).unwrap();
    s.run(6000);
    let m = s.metrics();
    assert_eq!((m.arrived_fraction, m.obstacle_contacts, m.collisions), (Some(1.0), 0, 0), "{m:?}");
    // The grid the sonar sees holds the discs: the cell at a disc's centre is occupied.
    let g = &s.world().grid;
    let (cx, cy) = g.cell_of([5.0, -3.0]);
    assert!(g.is_occupied(cx, cy) && !g.is_occupied(g.cell_of([2.0, 2.0]).0, g.cell_of([2.0, 2.0]).1));
}

/// Sphere worlds that break Appendix A's conditions are errors naming the discs.
#[test]
fn invalid_sphere_worlds_name_the_discs() {
    let base = "[world]\nboundary = { center = [0.0, 0.0], radius = 10.0 }\n[team]\nleader = [0.0, 0.0]\nfollowers = [[1.0, 1.0]]\n";
    for (extra, needle) in [
        (
            "[[obstacles.disc]]\ncenter = [5.0, 0.0]\nradius = 2.0\n[[obstacles.disc]]\ncenter = [6.0, 1.0]\nradius = 2.0\n",
            "obstacles.disc[1]",
        ),
        ("[[obstacles.disc]]\ncenter = [9.5, 0.0]\nradius = 2.0\n", "obstacles.disc[0]"),
        ("[[obstacles.disc]]\ncenter = [5.0, 0.0]\nradius = -2.0\n", "obstacles.disc[0].radius"),
        ("[links.vehicle]\npotential = \"navigation\"\n", "links.vehicle.potential"),
        ("[links.leader]\npotential = \"navigation\"\nk = 0.5\n", "links.leader.k"),
    ] {
        let text = format!("{base}{extra}");
        let err = Scenario::from_toml(&text, "s.toml", Path::new("/"), &[])
            .map_err(formation_core::Error::from)
            .and_then(|s| Simulation::new(&s).map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle), "{needle}: {err}");
    }
}

/// Issue 4: under `los` every follower of the trap worlds with the most contacts before the
/// fix (gap and spiral, both kinds) reaches the goal with no robot–robot contact; without
/// the teammates' repulsion (3.3 on body gaps) the same runs touch.
#[test]
fn issue4_los_escapes_the_traps_without_contact() {
    let traps = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/traps");
    let run = |name: &str, teammates: bool| {
        let set = vec![
            ("tracking.mode".to_string(), "los".to_string()),
            ("tracking.teammate_repulsion".to_string(), teammates.to_string()),
        ];
        let mut s = formation_core::load(&traps.join(name), &set).unwrap();
        s.run(s.scenario().sim.steps);
        s.metrics()
    };
    let mut contacts_without = 0;
    for name in ["gap.toml", "spiral.toml", "spiral_diff.toml"] {
        let m = run(name, true);
        assert_eq!((m.arrived_fraction, m.collisions), (Some(1.0), 0), "{name}: {m:?}");
        contacts_without += run(name, false).collisions;
    }
    assert!(contacts_without > 0, "the vehicle link alone should let these runs touch");
}

/// The one run loop: `observe` sees the state before each step, a `Break` ends the run at
/// that step with its reason, and `stop_when_arrived` ends it `Ok` with fewer steps.
#[test]
fn run_observed_sees_every_step_and_stops_where_told() {
    use std::ops::ControlFlow;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test08_single.toml");
    let mut s = formation_core::load(&path, &[]).unwrap();
    let dt = s.scenario().sim.dt;
    let mut seen = Vec::new();
    let ended = s.run_observed(100, |sim, k| {
        assert!((sim.time() - k as f64 * dt).abs() < 1e-9, "step {k} at t = {}", sim.time());
        seen.push(k);
        if k == 40 { ControlFlow::Break("enough") } else { ControlFlow::Continue(()) }
    });
    assert_eq!(ended, Err((40, "enough")));
    assert_eq!((seen, s.steps_taken()), ((0..=40).collect::<Vec<_>>(), 40));
    assert_eq!(s.run_observed(10, |_, _| ControlFlow::<()>::Continue(())), Ok(10));
    let over = [("sim.stop_when_arrived".to_string(), "true".to_string())];
    let mut s = formation_core::load(&path, &over).unwrap();
    let taken = s.run_observed(6000, |_, _| ControlFlow::<()>::Continue(())).unwrap();
    assert!(taken < 6000 && s.all_arrived(), "arrived after {taken} steps");
    let mut again = formation_core::load(&path, &over).unwrap();
    assert_eq!(again.run(6000), taken, "run is the same loop");
}
