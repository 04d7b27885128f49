//! Laws that hold over random teams, parameters and worlds (issue 13), by proptest:
//!
//! * the state never holds NaN or infinity, nor do the metrics;
//! * within the speed limits (`v_max · dt` well below the cell size and `d_l`), no robot
//!   centre ever lies in an obstacle cell;
//! * internal forces obey Newton's third law: with no leader link, damping, obstacles or
//!   random force, the holonomic followers' total momentum stays zero;
//! * pair forces attract beyond d0 and repel inside it, are finite at r = 0 and vanish past
//!   the cutoff;
//! * results are bit-identical on rayon pools of 1 and 2 threads.
//!
//! Case counts are modest so that CI stays fast (32 a property, ≤ 12 followers, ≤ 300 steps);
//! `PROPTEST_CASES=1000` runs more, and the seed is fixed unless `PROPTEST_RNG_SEED` is set.
//! Worlds are random rectangles on a blank bitmap; robots start on free cells clear of them.

mod common_world;

use std::path::Path;

use common_world::write_map;
use formation_core::potential::{Bump, LinkParams, PotentialKind};
use formation_core::world::World;
use formation_core::{MetricValue, Scenario, Simulation};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// The map: 200 × 200 pixels at 0.1 m, so 20 m a side.
const PIXELS: u32 = 200;
const RES: f64 = 0.1;

fn config() -> Config {
    let mut c = Config {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(32),
        failure_persistence: None,
        ..Config::default()
    };
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        c.rng_seed = RngSeed::Fixed(13);
    }
    c
}

/// A rectangle of obstacle pixels: left, top, width, height.
type Rect = (u32, u32, u32, u32);

fn rects() -> impl Strategy<Value = Vec<Rect>> {
    prop::collection::vec((0..PIXELS - 10, 0..PIXELS - 10, 3u32..40, 3u32..40), 0..7)
}

fn write_world(rects: &[Rect]) -> std::path::PathBuf {
    let rects = rects.to_vec();
    write_map("prop", PIXELS, PIXELS, move |x, y| {
        let inside = rects.iter().any(|&(x0, y0, w, h)| (x0..x0 + w).contains(&x) && (y0..y0 + h).contains(&y));
        if inside { [0; 3] } else { [255; 3] }
    })
}

fn point() -> impl Strategy<Value = [f64; 2]> {
    let side = f64::from(PIXELS) * RES;
    [0.5..side - 0.5, 0.5..side - 0.5]
}

fn kind() -> impl Strategy<Value = PotentialKind> {
    prop_oneof![Just(PotentialKind::Quadratic), Just(PotentialKind::Conic), Just(PotentialKind::CubicLog)]
}

fn kind_name(k: PotentialKind) -> &'static str {
    match k {
        PotentialKind::Quadratic => "quadratic",
        PotentialKind::Conic => "conic",
        PotentialKind::CubicLog => "cubic-log",
        // The navigation function is a leader link of its own (sphere worlds): not drawn here.
        other => panic!("{other:?} is not generated"),
    }
}

/// A link: kind, ξ, d0, d1 > d0 and an optional bump `a < b ≤ d1`.
fn link(max_xi: f64, max_d0: f64, max_range: f64) -> impl Strategy<Value = LinkParams> {
    (kind(), 0.01..max_xi, 0.5..max_d0, 0.5..max_range, prop::option::of((0.05..0.95f64, 0.0..1.0f64))).prop_map(
        |(kind, xi, d0, extra, bump)| {
            let d1 = d0 + extra;
            let bump = bump.map(|(fa, fb)| {
                let a = fa * d1;
                Bump { a, b: (a + (d1 - a) * (0.05 + 0.95 * fb)).min(d1) }
            });
            LinkParams { kind, xi, d0, d1, bump }
        },
    )
}

fn link_toml(table: &str, l: &LinkParams) -> String {
    let bump = l.bump.map(|b| format!("bump = {{ a = {:?}, b = {:?} }}\n", b.a, b.b)).unwrap_or_default();
    format!(
        "[links.{table}]\npotential = \"{}\"\nxi = {:?}\nd0 = {:?}\nd1 = {:?}\n{bump}",
        kind_name(l.kind),
        l.xi,
        l.d0,
        l.d1
    )
}

/// Everything a random run needs, apart from the world.
#[derive(Debug, Clone)]
struct Run {
    rects: Vec<Rect>,
    /// Leader start candidates (the first clear one is taken).
    leader: Vec<[f64; 2]>,
    /// Follower start candidates (the clear ones are taken, up to `followers`).
    candidates: Vec<[f64; 2]>,
    followers: usize,
    virtual_leader: bool,
    path: Vec<[f64; 2]>,
    speed: f64,
    differential: bool,
    /// A row whose kind is the other one (mixed teams), if any.
    odd_one: Option<usize>,
    radius: f64,
    alpha: f64,
    leader_link: LinkParams,
    vehicle_link: LinkParams,
    scale_by_pairs: bool,
    eta: f64,
    dl: f64,
    leader_eta: f64,
    leader_dl: f64,
    random: Option<f64>,
    noise: f64,
    dt: f64,
    kappa: f64,
    f_max: f64,
    v_max: f64,
    seed: u64,
}

/// Runs within the documented limits: `v_max · dt` ≤ 0.04 m, below the 0.1 m cell and far
/// below `d_l` (≥ 1 m); saturated forces; links and random forces of the thesis' order.
fn run_within_limits() -> impl Strategy<Value = Run> {
    let world = (rects(), prop::collection::vec(point(), 8), prop::collection::vec(point(), 40), 0usize..=12);
    let leader = (any::<bool>(), prop::collection::vec(point(), 0..4), 0.2..1.5f64);
    let bodies = (any::<bool>(), prop::option::of(0usize..13), 0.15..0.3f64, 0.3..=1.0f64);
    let links = (link(0.1, 6.0, 20.0), link(0.1, 6.0, 20.0), any::<bool>());
    let obstacles = (10.0..100.0f64, 1.0..3.0f64, 20.0..150.0f64, 1.5..4.0f64);
    let noise = (prop::option::of(0.1..3.0f64), prop_oneof![Just(0.0), 0.0..0.05f64]);
    let sim = (0.005..0.02f64, 0.0..4.0f64, 5.0..60.0f64, 0.3..2.0f64, any::<u64>());
    (world, leader, bodies, links, obstacles, noise, sim).prop_map(
        |(
            (rects, leader, candidates, followers),
            (virtual_leader, path, speed),
            (differential, odd_one, radius, alpha),
            (leader_link, vehicle_link, scale_by_pairs),
            (eta, dl, leader_eta, leader_dl),
            (random, noise),
            (dt, kappa, f_max, v_max, seed),
        )| Run {
            rects,
            leader,
            candidates,
            followers,
            virtual_leader,
            path,
            speed,
            differential,
            odd_one,
            radius,
            alpha,
            leader_link,
            vehicle_link,
            scale_by_pairs,
            eta,
            dl,
            leader_eta,
            leader_dl,
            random,
            noise,
            dt,
            kappa,
            f_max,
            // Keep v_max · dt ≤ 0.04 m.
            v_max: v_max.min(0.04 / dt),
            seed,
        },
    )
}

/// The scenario of `run` on its world, with robots on clear free cells; `None` when no
/// candidate leader start is clear.
fn build(run: &Run) -> Option<Simulation> {
    build_on(run, &write_world(&run.rects))
}

/// One-cell walls: runs of single pixels from (x, y), `len` long, horizontal, vertical or
/// diagonal either way (diagonal cells touch only at their corners).
type Fence = (u32, u32, u32, usize);

fn fences() -> impl Strategy<Value = Vec<Fence>> {
    prop::collection::vec((0..PIXELS, 0..PIXELS, 5u32..120, 0usize..4), 1..10)
}

fn write_fences(fences: &[Fence]) -> std::path::PathBuf {
    const DIRS: [(i64, i64); 4] = [(1, 0), (0, 1), (1, 1), (1, -1)];
    let fences = fences.to_vec();
    write_map("fences", PIXELS, PIXELS, move |x, y| {
        let on = fences.iter().any(|&(x0, y0, len, dir)| {
            let (dx, dy) = DIRS[dir];
            let k = if dx != 0 { i64::from(x) - i64::from(x0) } else { i64::from(y) - i64::from(y0) };
            (0..i64::from(len)).contains(&k)
                && i64::from(x) == i64::from(x0) + dx * k
                && i64::from(y) == i64::from(y0) + dy * k
        });
        if on { [0; 3] } else { [255; 3] }
    })
}

/// The deepest body–body and body–obstacle overlaps of the current state (m), by brute force.
fn overlaps(sim: &Simulation) -> (f64, f64) {
    let (p, r) = (sim.positions(), sim.radii());
    let mut pair: f64 = 0.0;
    for a in 0..p.len() {
        for b in a + 1..p.len() {
            pair = pair.max(r[a] + r[b] - (p[a][0] - p[b][0]).hypot(p[a][1] - p[b][1]));
        }
    }
    let wall = p.iter().zip(&r).map(|(q, r)| r - sim.world().clearance(*q)).fold(0.0, f64::max);
    (pair, wall)
}

/// The scenario of `run` on the world `map`, with robots on clear free cells.
fn build_on(run: &Run, map: &Path) -> Option<Simulation> {
    let world = World::load(map, RES, true).unwrap();
    let margin = run.radius + 0.3;
    let clear = |p: [f64; 2]| world.clearance(p) >= margin;
    let leader = *run.leader.iter().find(|&&p| clear(p))?;
    let mut team: Vec<[f64; 2]> = Vec::new();
    for &p in &run.candidates {
        if team.len() == run.followers {
            break;
        }
        let apart = |q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) >= 2.0 * run.radius + 0.1;
        if clear(p) && apart(leader) && team.iter().all(|&q| apart(q)) {
            team.push(p);
        }
    }
    let kind = |d: bool| if d { "differential" } else { "holonomic" };
    // Rows past the team are a scenario error; keep the override on an existing robot.
    let odd = run
        .odd_one
        .filter(|&row| row < team.len())
        .map(|row| format!("[[robots.overrides]]\nrobot = {row}\nkind = \"{}\"\n", kind(!run.differential)))
        .unwrap_or_default();
    let random = run.random.map(|r| format!("[random]\nmin = {:?}\nmax = {r:?}\n", -r)).unwrap_or_default();
    let text = format!(
        "[world]\nmap = {map:?}\nresolution = {RES:?}\n\
         [robots]\nkind = \"{}\"\nradius = {:?}\nalpha = {:?}\n{odd}\
         [leader]\nkind = \"{}\"\npath = {:?}\nspeed = {:?}\n\
         {}{}[links]\nscale_by_pairs = {}\n\
         [obstacles]\neta = {:?}\ndl = {:?}\nleader_eta = {:?}\nleader_dl = {:?}\n\
         {random}[sonar]\nnoise_std = {:?}\n\
         [sim]\ndt = {:?}\nkappa = {:?}\nf_max = {:?}\nv_max = {:?}\nseed = {}\n\
         [team]\nleader = {leader:?}\nfollowers = {team:?}\n",
        kind(run.differential),
        run.radius,
        run.alpha,
        if run.virtual_leader { "virtual" } else { "robot" },
        run.path,
        run.speed,
        link_toml("leader", &run.leader_link),
        link_toml("vehicle", &run.vehicle_link),
        run.scale_by_pairs,
        run.eta,
        run.dl,
        run.leader_eta,
        run.leader_dl,
        run.noise,
        run.dt,
        run.kappa,
        run.f_max,
        run.v_max,
        run.seed,
        map = map.display().to_string(),
    );
    let scenario = Scenario::from_toml(&text, "prop.toml", Path::new("/"), &[])
        .unwrap_or_else(|e| panic!("a generated scenario is invalid: {e}\n{text}"));
    Some(Simulation::new(&scenario).unwrap_or_else(|e| panic!("a generated scenario does not build: {e}\n{text}")))
}

fn all_finite(sim: &Simulation) -> bool {
    let pairs = sim.positions().into_iter().chain(sim.velocities()).chain(sim.hp_positions());
    let mut ok = true;
    for q in pairs.chain([sim.leader_position(), sim.leader_velocity()]) {
        ok &= q[0].is_finite() && q[1].is_finite();
    }
    ok && sim.headings().iter().all(|h| h.is_finite())
}

fn metrics_finite(sim: &Simulation) -> Result<(), String> {
    let m = sim.metrics();
    // A virtual leader alone simulates no body: no clearance is reported.
    if (sim.n_robots() == 0) != m.min_obstacle_clearance_m.is_none() {
        return Err(format!(
            "min_obstacle_clearance_m {:?} with {} bodies",
            m.min_obstacle_clearance_m,
            sim.n_robots()
        ));
    }
    for (name, v) in m.entries() {
        if let MetricValue::Float(x) = v
            && !x.is_finite()
        {
            return Err(format!("metric {name} = {x}"));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    /// No NaN or infinity in the state or the metrics, and no robot centre in an obstacle
    /// cell, at any step.
    #[test]
    fn state_is_finite_and_centres_stay_out_of_obstacles(run in run_within_limits(), steps in 50u64..=300) {
        let Some(mut sim) = build(&run) else { return Err(TestCaseError::reject("no clear leader start")) };
        for k in 0..steps {
            sim.step();
            prop_assert!(all_finite(&sim), "step {}: {:?} {:?}", k + 1, sim.positions(), sim.velocities());
            let g = &sim.world().grid;
            for (i, p) in sim.positions().into_iter().enumerate() {
                let (cx, cy) = g.cell_of(p);
                prop_assert!(!g.is_occupied(cx, cy), "step {}: body {i} at {p:?} is in obstacle cell ({cx}, {cy})", k + 1);
            }
        }
        metrics_finite(&sim).map_err(TestCaseError::fail)?;
    }

    /// With contacts resolved (the default), on worlds of one-cell walls (straight and
    /// diagonal) and random teams of both kinds: after every step no body overlaps an
    /// obstacle or another body by more than 1 cm, and nothing is NaN.
    #[test]
    fn resolved_bodies_never_overlap_walls_or_each_other(
        run in run_within_limits(),
        walls in fences(),
        steps in 50u64..=300,
    ) {
        let Some(mut sim) = build_on(&run, &write_fences(&walls)) else {
            return Err(TestCaseError::reject("no clear leader start"));
        };
        for k in 0..steps {
            sim.step();
            prop_assert!(all_finite(&sim), "step {}: {:?} {:?}", k + 1, sim.positions(), sim.velocities());
            let (pair, wall) = overlaps(&sim);
            prop_assert!(pair <= 0.01, "step {}: two bodies overlap by {pair} m", k + 1);
            prop_assert!(wall <= 0.01, "step {}: a body is {wall} m inside a wall", k + 1);
        }
        metrics_finite(&sim).map_err(TestCaseError::fail)?;
    }

    /// Bodies pulled into each other (the vehicle link's d0 inside their diameter) exchange
    /// momentum in contact equally and oppositely: with only pair forces and contacts acting,
    /// Σ v of the holonomic (unit-mass) followers stays zero, while they touch and are held
    /// apart.
    #[test]
    fn contacts_exchange_equal_and_opposite_momentum(
        starts in prop::collection::vec([9.0..11.0f64, 9.0..11.0], 2..=8),
        radius in 0.2..0.4f64,
        xi in 2.0..10.0f64,
        steps in 200u64..=500,
    ) {
        let mut team: Vec<[f64; 2]> = Vec::new();
        for p in starts {
            if team.iter().all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= 2.0 * radius + 0.05) {
                team.push(p);
            }
        }
        prop_assume!(team.len() >= 2);
        let map = write_world(&[]);
        let text = format!(
            "[world]\nmap = {:?}\nresolution = {RES:?}\n[robots]\nradius = {radius:?}\n\
             [leader]\nkind = \"virtual\"\n[links.leader]\nxi = 1.0\nd0 = 0.5\nd1 = 1.0\n\
             [links.vehicle]\npotential = \"quadratic\"\nxi = {xi:?}\nd0 = {:?}\nd1 = 30.0\n\
             [obstacles]\neta = 0.0\nleader_eta = 0.0\n[sim]\nkappa = 0.0\nf_max = 0.0\nv_max = 0.0\n\
             [team]\nleader = [0.5, 0.5]\nfollowers = {team:?}\n",
            map.display().to_string(),
            0.5 * radius,
        );
        let scenario = Scenario::from_toml(&text, "momentum.toml", Path::new("/"), &[]).unwrap();
        let mut sim = Simulation::new(&scenario).unwrap();
        for k in 0..steps {
            sim.step();
            let v = sim.velocities();
            let (sx, sy) = v.iter().fold((0.0, 0.0), |(x, y), w| (x + w[0], y + w[1]));
            let scale: f64 = v.iter().map(|w| w[0].abs() + w[1].abs()).sum();
            prop_assert!(
                sx.hypot(sy) <= 1e-9 * scale.max(f64::MIN_POSITIVE),
                "step {}: Σv = ({sx:e}, {sy:e}) against Σ|v| = {scale:e}", k + 1
            );
            prop_assert!(overlaps(&sim).0 <= 0.01, "step {}: overlap {}", k + 1, overlaps(&sim).0);
        }
        prop_assert!(sim.metrics().collisions > 0, "the bodies never met");
    }

    /// Σ v of holonomic followers is conserved (it starts at zero) when only the pair forces
    /// act: a virtual leader out of its link's range, κ = 0, η = 0, no random force, no
    /// saturation. The sum is compared with Σ |v| (relative 1e-9).
    #[test]
    fn pair_forces_conserve_momentum(
        vehicle in link(0.3, 4.0, 20.0),
        starts in prop::collection::vec([6.0..16.0f64, 6.0..16.0], 2..=12),
        scale_by_pairs in any::<bool>(),
        dt in 0.002..0.02f64,
        steps in 50u64..=300,
    ) {
        // Followers start at least 0.6 m apart (closer starts only make the cubic-log forces
        // stiffer), the leader sits in a corner, 5 m out of its 1 m link range.
        let mut team: Vec<[f64; 2]> = Vec::new();
        for p in starts {
            if team.iter().all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= 0.6) {
                team.push(p);
            }
        }
        prop_assume!(team.len() >= 2);
        let map = write_world(&[]);
        let text = format!(
            "[world]\nmap = {:?}\nresolution = {RES:?}\n[leader]\nkind = \"virtual\"\n\
             [links.leader]\nxi = 1.0\nd0 = 0.5\nd1 = 1.0\n{}[links]\nscale_by_pairs = {scale_by_pairs}\n\
             [obstacles]\neta = 0.0\nleader_eta = 0.0\n\
             [sim]\ndt = {dt:?}\nkappa = 0.0\nf_max = 0.0\nv_max = 0.0\n\
             [team]\nleader = [0.5, 0.5]\nfollowers = {team:?}\n",
            map.display().to_string(),
            link_toml("vehicle", &vehicle),
        );
        let scenario = Scenario::from_toml(&text, "momentum.toml", Path::new("/"), &[]).unwrap();
        let mut sim = Simulation::new(&scenario).unwrap();
        let interacting = team.iter().enumerate().any(|(i, p)| {
            team[..i].iter().any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) < vehicle.cutoff())
        });
        let mut moved = false;
        for k in 0..steps {
            // The leader link must stay out of range, or the law does not apply.
            let l = sim.leader_position();
            if sim.positions().iter().any(|p| (p[0] - l[0]).hypot(p[1] - l[1]) <= 1.0) {
                break;
            }
            sim.step();
            let v = sim.velocities();
            let (sx, sy) = v.iter().fold((0.0, 0.0), |(x, y), w| (x + w[0], y + w[1]));
            let scale: f64 = v.iter().map(|w| w[0].abs() + w[1].abs()).sum();
            moved |= scale > 0.0;
            prop_assert!(scale.is_finite(), "step {}: {v:?}", k + 1);
            prop_assert!(
                sx.hypot(sy) <= 1e-9 * scale.max(f64::MIN_POSITIVE),
                "step {}: Σv = ({sx:e}, {sy:e}) against Σ|v| = {scale:e}", k + 1
            );
        }
        // The check means something only if the pair forces acted.
        prop_assert!(moved || !interacting, "pairs within range but nothing moved");
    }

    /// The pair force of every profile: finite for every r ≥ 0 (coincident robots included),
    /// zero past the cutoff, attracting between d0 and the bump's start, repelling below d0.
    #[test]
    fn pair_force_signs_and_cutoff(l in link(2.0, 8.0, 40.0), t in 0.0..1.0f64) {
        let cutoff = l.cutoff();
        for r in [0.0, 1e-300, 1e-9, 0.5 * l.d0, l.d0, cutoff, cutoff * (1.0 + 1e-12) + 1e-12, 1e6, f64::MAX] {
            prop_assert!(l.magnitude(r).is_finite(), "f({r}) = {}", l.magnitude(r));
        }
        prop_assert_eq!(l.magnitude(cutoff * 1.001 + 1e-9), 0.0);
        let below = t * l.d0;
        if below < l.d0 && l.bump.is_none_or(|b| below < b.b) {
            prop_assert!(l.magnitude(below) < 0.0, "f({below}) = {} should repel", l.magnitude(below));
        }
        let top = l.bump.map_or(l.d1, |b| b.a);
        let above = l.d0 + t * (top - l.d0);
        if above > l.d0 && above < top {
            prop_assert!(l.magnitude(above) > 0.0, "f({above}) = {} should attract", l.magnitude(above));
        }
    }

    /// Bit-identical positions, velocities and headings on 1 and 2 threads, random forces and
    /// sonar noise included.
    #[test]
    fn thread_count_does_not_change_a_bit(run in run_within_limits(), steps in 20u64..=150) {
        let Some(a) = build(&run) else { return Err(TestCaseError::reject("no clear leader start")) };
        let mut runs = Vec::new();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut sim = a.clone();
            pool.install(|| {
                for _ in 0..steps {
                    sim.step();
                }
            });
            let bits = |v: Vec<[f64; 2]>| v.iter().flat_map(|p| [p[0].to_bits(), p[1].to_bits()]).collect::<Vec<_>>();
            let headings: Vec<u64> = sim.headings().iter().map(|h| h.to_bits()).collect();
            runs.push((bits(sim.positions()), bits(sim.velocities()), headings, sim.metrics().collisions));
        }
        prop_assert_eq!(&runs[0], &runs[1]);
    }
}
