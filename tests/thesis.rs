//! Chapter 5 reproduced: each phenomenon the thesis reports, asserted on the shipped
//! scenario of worlds/thesis/ that shows it (docs/thesis/README.md has the figures).

use std::path::Path;

use formation_core::Simulation;
use formation_core::metrics::OscillationMeter;
use formation_core::render::{LinkKind, Scene};

fn thesis(name: &str, overrides: &[(&str, &str)]) -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis").join(name);
    let o: Vec<(String, String)> = overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    formation_core::load(&path, &o).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Test 4 (Figure 5.5): without dissipation (κ = 0) two runs whose starts differ by 1 nm end
/// metres apart after 600 s, the sensitivity of a chaotic system; with κ = 2 the same
/// nanometre dies out.
#[test]
fn test04_without_dissipation_is_sensitive_to_the_start() {
    let separation = |kappa: &str| {
        let start = |dx: f64| format!("[[{}, 15.0], [15.0, 21.0]]", 19.0 + dx);
        let run = |dx: f64| {
            let followers = start(dx);
            let o = [("team.leader", "[15.0, 15.0]"), ("team.followers", followers.as_str()), ("sim.kappa", kappa)];
            let mut s = thesis("test04.toml", &o);
            s.run(60_000);
            s.positions()
        };
        let (a, b) = (run(0.0), run(1e-9));
        a.iter().zip(&b).map(|(&p, &q)| dist(p, q)).fold(0.0, f64::max)
    };
    let chaotic = separation("0.0");
    assert!(chaotic > 0.1, "κ = 0: 1 nm grew only to {chaotic:e} m in 600 s");
    let damped = separation("2.0");
    assert!(damped < 1e-9, "κ = 2: 1 nm should shrink, got {damped:e} m");
}

/// `oscillation_index` is what the HP tracks did: recomputed from every step's holonomic
/// points of Test 9's ten differential followers (the leader's track left out), it matches.
#[test]
fn oscillation_index_agrees_with_the_hp_tracks() {
    let mut s = thesis("test09_10.toml", &[("sim.steps", "1500")]);
    let gain = OscillationMeter::gain(s.scenario().sim.dt, s.scenario().metrics.oscillation_tau);
    let mut tracks: Vec<OscillationMeter> = s.hp_positions()[1..].iter().map(|&p| OscillationMeter::new(p)).collect();
    for _ in 0..1500 {
        s.run(1);
        for (m, &p) in tracks.iter_mut().zip(&s.hp_positions()[1..]) {
            m.observe(p, gain);
        }
    }
    let (l, ls) = tracks.iter().fold((0.0, 0.0), |(l, ls), m| (l + m.length, ls + m.smooth_length));
    let witness = OscillationMeter::index(l, ls);
    let reported = s.metrics().oscillation_index;
    assert!((reported - witness).abs() < 1e-12, "reported {reported}, from the tracks {witness}");
    // Differential robots' HPs do wiggle (Figure 5.13); centres would say otherwise.
    assert!(witness > 0.02, "{witness}");
}

/// Figures 5.13–5.15 and Table 5.1: the thesis' hand adjustments against the HP
/// oscillations. The dissipation κ = 5 halves `oscillation_index`; Table 5.1's link gains
/// (ξ 18× and 10× those of Table 4.10) raise it, for a stiffer spring at the same damping
/// oscillates more; the whole tuning (v_max 2, κ 5 and Table 5.1) ends above the plain run.
#[test]
fn test09_tuning_kappa_damps_the_oscillation_and_the_gains_excite_it() {
    let index = |o: &[(&str, &str)]| {
        let mut s = thesis("test09_10.toml", o);
        s.run(6000);
        s.metrics().oscillation_index
    };
    let plain = index(&[]);
    let kappa = index(&[("sim.kappa", "5.0")]);
    let gains = index(&[("links.leader.xi", "0.9"), ("links.vehicle.xi", "0.5"), ("links.vehicle.d0", "5.0")]);
    let mut tuned = thesis("test09_10_tuned.toml", &[]);
    tuned.run(6000);
    let tuned = tuned.metrics().oscillation_index;
    assert!(kappa < 0.6 * plain, "κ 5: {kappa} against {plain}");
    assert!(gains > 2.0 * plain, "Table 5.1 gains: {gains} against {plain}");
    assert!(tuned > plain && tuned < gains, "tuned {tuned}, plain {plain}, gains alone {gains}");
}

/// Figures 5.16 and 5.19 as drawn: a follower tracking a logged point is linked to that point
/// (the thesis' yellow line) and not to the leader, and a vehicle link dropped by link
/// breaking is drawn as broken; both happen in Test 11, and each drawn kind matches the
/// simulation's state at that step.
#[test]
fn test11_figures_show_the_tracked_points_and_the_broken_links() {
    let mut s = thesis("test11.toml", &[]);
    let (mut tracking_steps, mut broken_steps) = (0, 0);
    for _ in 0..6000 {
        s.run(1);
        let scene = Scene::from_simulation(&s);
        let caps = s.attraction_points();
        let drawn: Vec<_> = scene.links.iter().filter(|l| l.kind == LinkKind::Tracking).collect();
        assert_eq!(drawn.len(), caps.iter().flatten().count(), "t = {}", s.time());
        for l in &drawn {
            assert!(caps.iter().flatten().any(|&c| c == l.a), "a tracking link from {:?}, not a CAP", l.a);
        }
        let broken = scene.links.iter().filter(|l| l.kind == LinkKind::Broken).count();
        if broken > 0 {
            assert!(s.dropped_links().iter().any(|&d| d > 0), "broken links drawn, none dropped");
        }
        tracking_steps += usize::from(!drawn.is_empty());
        broken_steps += usize::from(broken > 0);
    }
    assert!(tracking_steps > 0 && broken_steps > 0, "tracking {tracking_steps}, broken {broken_steps} steps");
}

/// The least clearance (m) along the segment from `a` to `b`, sampled every 5 cm.
fn segment_clearance(s: &Simulation, a: [f64; 2], b: [f64; 2]) -> f64 {
    let n = (dist(a, b) / 0.05).ceil().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            s.world().clearance([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
        })
        .fold(f64::INFINITY, f64::min)
}

/// Every follower's final distance to the goal's centre.
fn goal_distances(s: &Simulation) -> Vec<f64> {
    let g = s.scenario().goal.expect("a goal").center;
    s.positions()[1..].iter().map(|&p| dist(p, g)).collect()
}

/// Figure 5.12: the V of `test08_trap` traps plain following (one follower ends in the apex,
/// the leader beyond the wall, the rest held outside the goal); Algorithm 4 brings every
/// follower home, without a contact either way.
#[test]
fn test08_trap_off_leaves_a_follower_v2_brings_all_home() {
    let mut off = thesis("test08_trap.toml", &[]);
    off.run(12_000);
    let m = off.metrics();
    assert!(m.trapped >= 1 && m.arrived.unwrap() < 4, "off: {m:?}");
    assert_eq!(m.collisions, 0);
    let leader = off.leader_position();
    let far = off.positions()[1..].iter().map(|&p| dist(p, leader)).fold(0.0, f64::max);
    assert!(far > 21.0, "off: the trapped follower is only {far} m from the leader");
    let mut v2 = thesis("test08_trap.toml", &[("tracking.mode", "\"v2\"")]);
    v2.run(12_000);
    let m = v2.metrics();
    assert_eq!((m.arrived_fraction, m.trapped, m.collisions), (Some(1.0), 0, 0), "v2: {m:?}");
    assert!(m.tracking_time_s > 0.2 && m.cap_switches >= 2, "v2 tracked the log: {m:?}");
    assert!(goal_distances(&v2).iter().all(|&d| d < 8.5), "{:?}", goal_distances(&v2));
}

/// Figure 5.11: the formation splits around an obstacle. In `test08_split` the disc at
/// (24.5, 15) sits inside the leader's turn: follower 2 goes round its north-west side, the
/// other three its south-east side (where each first crosses y = 15 northward, against the
/// disc's span x ∈ [23, 26]).
#[test]
fn test08_split_the_formation_passes_an_obstacle_on_both_sides() {
    let mut s = thesis("test08_split.toml", &[]);
    let mut crossing = [None; 5];
    let mut last = s.positions();
    for _ in 0..8000 {
        s.run(1);
        let now = s.positions();
        for i in 1..5 {
            if crossing[i].is_none() && last[i][1] < 15.0 && now[i][1] >= 15.0 {
                crossing[i] = Some(now[i][0]);
            }
        }
        last = now;
    }
    let x: Vec<f64> = crossing[1..].iter().map(|c| c.expect("every follower goes north past the disc")).collect();
    assert!(x[1] < 22.5, "follower 2 passes west of the disc: {x:?}");
    assert!([x[0], x[2], x[3]].iter().all(|&c| c > 27.0), "followers 1, 3, 4 pass east of it: {x:?}");
    let m = s.metrics();
    assert_eq!((m.arrived, m.collisions), (Some(4), 0), "{m:?}");
}

/// Figure 5.11(d): in `test08_held` followers 2 and 4 end pressed on the L's far wall; 1 and
/// 3 got round it and see the leader, with clear straight lines to it, yet stop short of it,
/// held by their links to the stuck pair. Without the vehicle links the same two arrive.
#[test]
fn test08_held_followers_with_clearance_are_held_back_by_stuck_teammates() {
    let mut s = thesis("test08_held.toml", &[]);
    s.run(12_000);
    let (p, v, leader) = (s.positions(), s.velocities(), s.leader_position());
    let m = s.metrics();
    assert_eq!((m.arrived, m.collisions), (Some(0), 0), "{m:?}");
    for i in [1, 3] {
        assert!(dist(p[i], leader) > 12.0, "follower {i} should be held: {:?}", p[i]);
        assert!(segment_clearance(&s, p[i], leader) > 0.25, "follower {i} should see the leader");
        assert!(v[i][0].hypot(v[i][1]) < 0.01, "follower {i} should be at rest: {:?}", v[i]);
    }
    for i in [2, 4] {
        assert!(dist(p[i], leader) > 21.0, "follower {i} should be stuck: {:?}", p[i]);
        assert!(segment_clearance(&s, p[i], leader) < 0.25, "follower {i} should be behind the wall");
    }
    let mut free = thesis("test08_held.toml", &[("links.pairs", "[[0, 1], [0, 2], [0, 3], [0, 4]]")]);
    free.run(12_000);
    let d = goal_distances(&free);
    let g = free.scenario().goal.unwrap().radius;
    assert!(d[0] < g && d[2] < g, "without vehicle links 1 and 3 arrive: {d:?}");
}

/// Runs `name` for `steps` steps and returns the metrics at half-time and at the end.
fn halves(name: &str, overrides: &[(&str, &str)], steps: u64) -> (formation_core::Metrics, formation_core::Metrics) {
    let mut s = thesis(name, overrides);
    s.run(steps / 2);
    let half = s.metrics();
    s.run(steps - steps / 2);
    (half, s.metrics())
}

/// Figure 5.16(a, b), Test 10 as shipped: the block hides the leader, Algorithm 1 tracks
/// the leader's log round its end and the follower arrives; plain following leaves it
/// pressed on the block.
#[test]
fn test10_the_track_log_takes_the_follower_round_the_block() {
    let (_, m) = halves("test10.toml", &[], 8000);
    assert_eq!((m.arrived, m.collisions), (Some(1), 0), "{m:?}");
    assert!(m.tracking_time_s > 1.0 && m.cap_switches >= 2, "the log engaged: {m:?}");
    assert!(m.min_obstacle_clearance_m.is_some_and(|c| c > 0.0), "{m:?}");
    let (_, off) = halves("test10.toml", &[("tracking.mode", "\"off\"")], 8000);
    assert_eq!(off.arrived, Some(0), "without the log: {off:?}");
}

/// Figures 5.16(c, d) and 5.17: the leader goes sideways on the far side of the cup, the
/// cone of (3.5) stops containing F_rep and Algorithm 1 is fooled: the follower never
/// arrives and switches between the leader and a logged point all run long.
#[test]
fn test10_fooled_v1_oscillates_between_two_valid_conditions() {
    let (half, m) = halves("test10_fooled.toml", &[], 10_000);
    assert_eq!(m.arrived, Some(0), "{m:?}");
    assert!(m.cap_switches > 500, "{m:?}");
    assert!(m.cap_switches as f64 > 1.5 * half.cap_switches as f64, "still switching: {half:?} then {m:?}");
}

/// Section 5.2.2's cycle of version II: beside the wall's end the logged points pull the
/// follower up until its sonar clears the wall, the repulsion vanishes, direct clearance to
/// the leader draws it back, and again, all run long; it never arrives. Line of sight
/// breaks the cycle. So does tracking the oldest point when nothing has clearance
/// (`tracking.fallback = "track-oldest"`): the cycle lives in steps where no logged point
/// passes the test, which Algorithm 4 as written leaves to the leader link's own parameters.
#[test]
fn test11_cycle_version_two_keeps_cycling_line_of_sight_escapes() {
    let (half, m) = halves("test11_cycle.toml", &[], 12_000);
    assert_eq!(m.arrived, Some(0), "{m:?}");
    assert!(m.cap_switches > 300 && m.tracking_time_s > 90.0, "{m:?}");
    assert!(m.cap_switches as f64 > 1.5 * half.cap_switches as f64, "still cycling: {half:?} then {m:?}");
    for fix in [("tracking.mode", "\"los\""), ("tracking.fallback", "\"track-oldest\"")] {
        let (_, m) = halves("test11_cycle.toml", &[fix], 12_000);
        assert_eq!((m.arrived, m.collisions), (Some(1), 0), "{fix:?}: {m:?}");
    }
}
