//! Scale (thesis 2.5, Tests 2 and 6, section 6.1): limited-range links, hierarchies of
//! formations, explicit link graphs, and the neighbour grid that makes short links cheap.

mod common_world;

use std::path::Path;

use common_world::{open_map, scenario_text};
use formation_core::{Scenario, Simulation};

fn thesis(name: &str, overrides: &[(&str, &str)]) -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis").join(name);
    let o: Vec<(String, String)> = overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    formation_core::load(&path, &o).unwrap()
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Test 2 (Figure 5.3): with d1 = 3 m between vehicles and 100 m to the leader, every
/// follower settles on the circle of radius d0 = 4 m around the leader.
#[test]
fn test02_followers_settle_on_the_leader_circle() {
    let mut s = thesis("test02.toml", &[]);
    s.run(6000);
    let leader = s.leader_position();
    let d: Vec<f64> = s.positions()[1..].iter().map(|&p| dist(p, leader)).collect();
    assert_eq!(d.len(), 24);
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let spread = d.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max);
    // The ring is crowded (24 robots on 25 m of circle against d0 = 2 m between them), but
    // the leader link (ξ = 10) holds every robot on it.
    assert!((3.95..4.2).contains(&mean), "mean leader distance {mean}");
    assert!(spread < 0.3, "leader distances {d:?}");
    // At rest no two robots overlap (the transient has contacts: the thesis' Figure 5.3 run
    // starts from a scatter, and so does ours).
    let p = s.positions();
    let gap = (1..p.len()).flat_map(|i| (i + 1..p.len()).map(move |j| (i, j))).map(|(i, j)| dist(p[i], p[j]));
    let gap = gap.fold(f64::INFINITY, f64::min);
    assert!(gap > 0.5, "closest pair at rest {gap} m");
}

/// Test 6 (Figure 5.7): group members gather around their group leader at level 1, the
/// group leaders around the leader at level 2 (d0 = 12 m).
#[test]
fn test06_groups_gather_around_their_leaders() {
    let mut s = thesis("test06.toml", &[]);
    let t = s.topology().clone();
    s.run(6000);
    let p = s.positions();
    let group_leaders: Vec<usize> = (1..p.len()).filter(|&i| t.level[i] == 1).collect();
    assert_eq!(group_leaders.len(), 3, "blue, yellow and cyan leaders");
    for &g in &group_leaders {
        let members: Vec<usize> = (1..p.len()).filter(|&i| t.parent[i] == g).collect();
        assert!(members.len() >= 6);
        for &m in &members {
            let d = dist(p[m], p[g]);
            eprintln!(
                "group {g}: member {m} at {d} {:?} leader {:?} parent {} level {} class {}",
                p[m], p[g], t.parent[m], t.level[m], t.class[m]
            );
            assert!(d < 4.5, "member {m} is {d} m from its group leader {g}");
        }
        let d = dist(p[g], p[0]);
        assert!((9.0..16.0).contains(&d), "group leader {g} is {d} m from the leader");
    }
    let m = s.metrics();
    let gap = m.min_intergroup_distance_m.expect("a hierarchy has groups");
    assert!(gap > 0.0 && gap < 12.0, "{gap}");
}

/// The neighbour grid and all pairs compute the same forces (to rounding), so short runs
/// agree closely; each is bit-identical over thread counts.
#[test]
fn neighbour_grid_agrees_with_all_pairs_and_is_deterministic() {
    let map = open_map();
    let mut sites = Vec::new();
    for k in 0..400 {
        sites.push(format!(
            "[{:.3}, {:.3}]",
            5.0 + (k % 20) as f64 * 1.2,
            5.0 + (k / 20) as f64 * 1.2 + 0.1 * (k % 3) as f64
        ));
    }
    let extra = format!(
        "[team]\nleader = [40.0, 40.0]\nfollowers = [{}]\n[leader]\npath = [[55.0, 55.0]]\n\
         [links.vehicle]\nxi = 0.5\nd0 = 1.0\nd1 = 3.0\n[links.leader]\nxi = 0.05\nd0 = 6.0\n",
        sites.join(", ")
    );
    let text = scenario_text(&map, &extra);
    let run = |mode: &str, threads: usize| {
        let o = vec![("sim.neighbours".to_string(), format!("\"{mode}\""))];
        let s = Scenario::from_toml(&text, "grid.toml", Path::new("/"), &o).unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sim = Simulation::new(&s).unwrap();
            sim.run(30);
            (sim.positions(), sim.metrics())
        })
    };
    let (all, m_all) = run("all-pairs", 2);
    let (grid, m_grid) = run("grid", 1);
    assert_eq!(run("grid", 2).0, grid);
    assert_eq!(run("auto", 2).0, grid, "auto picks the grid for d1 = 3 m over a 24 m team");
    let worst = all.iter().zip(&grid).map(|(a, b)| dist(*a, *b)).fold(0.0, f64::max);
    assert!(worst < 1e-9, "grid and all pairs drift apart by {worst} m in 30 steps");
    assert!((m_all.formation_error_m - m_grid.formation_error_m).abs() < 1e-9);
    assert_eq!(m_all.collisions, m_grid.collisions);
}

/// An explicit link graph (Figure 6.2's daisy chain): the last robot of a chain follows the
/// leader through the chain alone, and unlinked robots still keep apart.
#[test]
fn a_daisy_chain_follows_the_leader_link_by_link() {
    let map = open_map();
    let extra = "[team]\nleader = [10.0, 30.0]\nfollowers = [[8.0, 30.0], [6.0, 30.0], [4.0, 30.0], [2.0, 30.0]]\n\
         [leader]\npath = [[40.0, 30.0]]\nspeed = 0.5\n\
         [links]\npairs = [[0, 1], [1, 2], [2, 3], [3, 4]]\n\
         [links.leader]\nxi = 0.5\nd0 = 2.0\n[links.vehicle]\nxi = 0.5\nd0 = 2.0\n[sim]\nsteps = 8000\n";
    let s = Scenario::from_toml(&scenario_text(&map, extra), "chain.toml", Path::new("/"), &[]).unwrap();
    let mut sim = Simulation::new(&s).unwrap();
    sim.run(8000);
    let p = sim.positions();
    for k in 1..p.len() {
        let d = dist(p[k], p[k - 1]);
        assert!((1.5..3.5).contains(&d), "link {k}: {d} m");
    }
    // The tail is pulled only by its neighbour: it trails the leader by the chain's length.
    assert!(dist(p[4], p[0]) > 6.0);
    assert!(p[4][0] > 25.0, "the chain moved with the leader: {:?}", p[4]);
    assert_eq!(sim.metrics().collisions, 0);
}

/// Bad topologies name their key.
#[test]
fn bad_topologies_name_their_key() {
    let map = open_map();
    let team = "[team]\nleader = [10.0, 30.0]\nfollowers = [[8.0, 30.0], [6.0, 30.0]]\n";
    for (extra, key) in [
        ("[links]\npairs = [[0, 7]]\n", "links.pairs[0]"),
        ("[links]\npairs = [[1, 1]]\n", "links.pairs[0]"),
        ("[[groups]]\nleader = 1\nmembers = [2]\nlevel = 2\n", "groups[0].level"),
        ("[[groups]]\nleader = 1\nmembers = [0]\n", "groups[0].members"),
        ("[[groups]]\nleader = 2\nmembers = [1]\n[[groups]]\nleader = 1\nmembers = [2]\n", "groups"),
    ] {
        let text = scenario_text(&map, &format!("{team}{extra}"));
        let err = Scenario::from_toml(&text, "bad.toml", Path::new("/"), &[])
            .map_err(formation_core::Error::from)
            .and_then(|s| Simulation::new(&s).map(|_| ()))
            .expect_err(key);
        let message = err.to_string();
        assert!(message.contains(key) && !message.contains('\n'), "{key}: {message}");
    }
}
