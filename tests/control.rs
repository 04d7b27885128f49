//! Actions in, observations and rewards out (`[control]`, `[observation]`, `[reward]`):
//! each checked against what it must equal.

mod common_world;

use std::path::Path;

use common_world::{open_map, scenario_text};
use formation_core::control::{Controller, Observations, VecEnv, observation_names};
use formation_core::{Scenario, Simulation};

fn sim(extra: &str) -> Simulation {
    let map = open_map();
    let s = Scenario::from_toml(&scenario_text(&map, extra), "control.toml", Path::new("/"), &[]).unwrap();
    Simulation::new(&s).unwrap()
}

const TEAM: &str = "[team]\nleader = [30.0, 30.0]\nfollowers = [[34.0, 30.0], [30.0, 35.0], [26.0, 31.0]]\n\
    [goal]\ncenter = [50.0, 30.0]\nradius = 2.0\n[leader]\npath = [[50.0, 30.0]]\n";

/// Under `mode = "action"` a holonomic follower's law is its action: with no saturation,
/// q̈ = a exactly, so after n steps of semi-implicit Euler v = n a dt and
/// q = q0 + a dt² n(n+1)/2.
#[test]
fn an_action_is_the_holonomic_acceleration() {
    let mut s = sim(&format!(
        "{TEAM}[control]\nmode = \"action\"\n[sim]\nf_max = 0.0\nv_max = 0.0\n[physics]\ncontacts = \"none\""
    ));
    let a = [[0.3, -0.2], [0.0, 0.0], [-1.0, 0.5]];
    s.set_actions(&a).unwrap();
    let q0 = s.positions();
    let (n, dt) = (200.0, s.params().dt);
    s.run(200);
    let (q, v) = (s.positions(), s.velocities());
    for (k, a) in a.iter().enumerate() {
        let i = k + 1; // row 0 is the leader robot
        for c in 0..2 {
            assert!((v[i][c] - n * a[c] * dt).abs() < 1e-12, "v[{i}][{c}] = {}", v[i][c]);
            let expect = q0[i][c] + a[c] * dt * dt * n * (n + 1.0) / 2.0;
            assert!((q[i][c] - expect).abs() < 1e-9, "q[{i}][{c}] = {} vs {expect}", q[i][c]);
        }
    }
}

/// `"apf+action"` with zero actions is the law itself, to the bit; a constant action shifts
/// the run.
#[test]
fn zero_actions_added_to_the_law_change_nothing() {
    let mut apf = sim(TEAM);
    let mut zero = sim(&format!("{TEAM}[control]\nmode = \"apf+action\""));
    apf.run(300);
    zero.set_actions(&[[0.0; 2]; 3]).unwrap();
    zero.run(300);
    assert_eq!(apf.positions(), zero.positions());
    let mut pushed = sim(&format!("{TEAM}[control]\nmode = \"apf+action\""));
    pushed.set_actions(&[[0.0, 1.0]; 3]).unwrap();
    pushed.run(300);
    assert_ne!(apf.positions(), pushed.positions());
}

/// Bad actions are refused with the row named, and the state is left as it was.
#[test]
fn bad_actions_are_refused_and_nothing_moves() {
    let mut apf = sim(TEAM);
    let e = apf.set_actions(&[[0.0; 2]; 3]).unwrap_err().to_string();
    assert!(e.contains("control.mode"), "{e}");
    let mut s = sim(&format!("{TEAM}[control]\nmode = \"action\""));
    s.set_actions(&[[1.0, 1.0]; 3]).unwrap();
    let e = s.set_actions(&[[0.0; 2]; 2]).unwrap_err().to_string();
    assert!(e.contains("expected 3 rows") && e.contains("got 2"), "{e}");
    let e = s.set_actions(&[[0.0; 2], [f64::NAN, 0.0], [0.0; 2]]).unwrap_err().to_string();
    assert!(e.contains("row 1"), "{e}");
    // The earlier actions stand: one step of a = (1, 1) from rest.
    s.step();
    let v = s.velocities();
    assert!((v[1][0] - s.params().dt).abs() < 1e-12, "{v:?}");
}

/// Commands near f64::MAX stay finite: with no saturation an action is still held to the
/// engine's bound on every speed (10⁹ m/s) in its own direction, where `v · max / |v|`
/// alone would be inf / inf = NaN; an operator's leader speed beyond that bound is refused.
#[test]
fn huge_commands_stay_finite_or_are_refused() {
    let free = "[control]\nmode = \"action\"\n[sim]\nf_max = 0.0\nv_max = 0.0\n[physics]\ncontacts = \"none\"";
    let mut s = sim(&format!("{TEAM}{free}"));
    s.set_actions(&[[f64::MAX, -f64::MAX], [1e308, 0.0], [0.0, -1e300]]).unwrap();
    s.step();
    // One step from rest: v = c dt, with |c| held at the bound.
    let (v, c) = (s.velocities(), 1e9 * s.params().dt);
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * c;
    assert!(near(v[1][0], c / 2f64.sqrt()) && near(v[1][1], -c / 2f64.sqrt()), "{:?}", v[1]);
    assert!(near(v[2][0], c) && v[2][1] == 0.0, "{:?}", v[2]);
    assert!(v[3][0] == 0.0 && near(v[3][1], -c), "{:?}", v[3]);
    assert!(s.positions().iter().flatten().all(|c| c.is_finite()));
    let e = s.set_leader_velocity([1e308, 0.0]).unwrap_err().to_string();
    assert!(e.contains("leader velocity [1e308, 0]") && e.contains("1e9 m/s"), "{e}");
    s.set_leader_velocity([3.0, 4.0]).unwrap();
}

/// The observation's columns hold what their names say, of the current state.
#[test]
fn observations_match_their_names() {
    let mut s = sim(&format!("{TEAM}[control]\nmode = \"apf+action\"\n[observation]\nneighbours = 3"));
    s.run(50);
    let obs = s.observations();
    let names = observation_names(s.n_bearings(), 3);
    assert_eq!(obs.dim, names.len());
    assert_eq!(obs.data.len(), 3 * obs.dim);
    let col = |name: &str| names.iter().position(|n| n == name).unwrap();
    let (q, v) = (s.hp_positions(), s.hp_velocities());
    let (lq, lv) = (s.leader_position(), s.leader_velocity());
    for k in 0..3 {
        let row = obs.row(k);
        let i = k + 1;
        assert_eq!(row[col("vel_x")], v[i][0]);
        assert_eq!(row[col("leader_dy")], lq[1] - q[i][1]);
        assert_eq!(row[col("leader_dvx")], lv[0] - v[i][0]);
        assert_eq!(row[col("goal_dx")], 50.0 - q[i][0]);
        // Nothing within 4 m of an open map's boundary: every bearing reads the range.
        assert!((0..s.n_bearings()).all(|b| row[col(&format!("sonar_{b}"))] == 4.0));
        // Two other followers, nearest first, then zero padding.
        let d = |m: usize| row[col(&format!("mate{m}_dx"))].hypot(row[col(&format!("mate{m}_dy"))]);
        assert!(d(0) > 0.0 && d(0) <= d(1), "{row:?}");
        assert!(["dx", "dy", "dvx", "dvy"].iter().all(|c| row[col(&format!("mate2_{c}"))] == 0.0));
    }
}

/// With only the progress weight, a follower's reward is the distance it closed on the goal
/// in the last step; the action weight charges |a|².
#[test]
fn rewards_are_their_terms() {
    let extra = "[reward]\nformation = 0.0\nprogress = 1.0\ncollision = 0.0\nobstacle = 0.0\naction = 0.0";
    let mut s = sim(&format!("{TEAM}[control]\nmode = \"apf+action\"\n{extra}"));
    assert_eq!(s.rewards(), vec![0.0; 3]);
    s.run(20);
    let before: Vec<f64> = s.hp_positions()[1..].iter().map(|q| (50.0 - q[0]).hypot(30.0 - q[1])).collect();
    s.step();
    let after: Vec<f64> = s.hp_positions()[1..].iter().map(|q| (50.0 - q[0]).hypot(30.0 - q[1])).collect();
    for ((r, b), a) in s.rewards().iter().zip(&before).zip(&after) {
        assert!((r - (b - a)).abs() < 1e-12, "{r} vs {}", b - a);
    }
    let charge = "[reward]\nformation = 0.0\nprogress = 0.0\ncollision = 0.0\nobstacle = 0.0\naction = 0.5";
    let mut s = sim(&format!("{TEAM}[control]\nmode = \"apf+action\"\n{charge}"));
    s.set_actions(&[[3.0, 4.0], [0.0, 0.0], [1.0, 0.0]]).unwrap();
    s.step();
    assert_eq!(s.rewards(), vec![-12.5, 0.0, -0.5]);
}

/// A controller in Rust drives the followers through `step_with`: a proportional pull to the
/// leader with damping keeps them near it, as the law does.
#[test]
fn a_rust_controller_drives_the_team() {
    struct Pull;
    impl Controller for Pull {
        fn act(&mut self, obs: &Observations, actions: &mut [[f64; 2]]) {
            for (k, a) in actions.iter_mut().enumerate() {
                let r = obs.row(k);
                *a = [0.5 * r[2] - 1.5 * r[0], 0.5 * r[3] - 1.5 * r[1]];
            }
        }
    }
    let mut s = sim(&format!("{TEAM}[control]\nmode = \"action\""));
    for _ in 0..3000 {
        s.step_with(&mut Pull).unwrap();
    }
    let l = s.leader_position();
    assert!(s.positions()[1..].iter().all(|p| (p[0] - l[0]).hypot(p[1] - l[1]) < 3.0), "{:?}", s.positions());
}

/// Batched environments: the same bits on one thread and two; environments seeded apart;
/// an episode truncated at `sim.steps` starts over; bad input refused with nothing stepped.
#[test]
fn batched_environments_are_deterministic_and_reset_themselves() {
    let extra = format!("{TEAM}[control]\nmode = \"apf+action\"\n[random]\nmin = -1.0\nmax = 1.0\n[sim]\nsteps = 30");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut v = VecEnv::new(sim(&extra), 4, 7).unwrap();
            let mut last = None;
            for t in 0..45 {
                let a: Vec<[f64; 2]> = (0..12).map(|r| [0.01 * (r + t) as f64, -0.02 * r as f64]).collect();
                last = Some(v.step(&a).unwrap());
            }
            last.unwrap()
        })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    // 45 steps: each environment was truncated at 30 and is 15 steps into its next episode.
    assert_eq!(one.episode_steps, vec![15; 4]);
    let dim = one.observations.len() / 12;
    assert_ne!(one.observations[..3 * dim], one.observations[3 * dim..6 * dim], "environments 0 and 1 share a seed");

    let mut v = VecEnv::new(sim(&extra), 2, 0).unwrap();
    let fresh = v.reset(Some(3));
    let first = v.step(&[[0.0; 2]; 6]).unwrap();
    for _ in 0..28 {
        v.step(&[[0.0; 2]; 6]).unwrap();
    }
    let end = v.step(&[[0.0; 2]; 6]).unwrap();
    assert_eq!((end.truncated.clone(), end.episode_steps.clone()), (vec![true, true], vec![30, 30]));
    assert_eq!(end.observations, v.reset(Some(3)), "the ended episodes start over as reset does");
    assert_ne!(end.final_observations, end.observations);
    assert_eq!(v.step(&[[0.0; 2]; 6]).unwrap(), first);
    assert_eq!(fresh.len(), 2 * 3 * dim);

    let e = v.step(&[[0.0; 2]; 5]).unwrap_err().to_string();
    assert!(e.contains("actions") && e.contains("got 5"), "{e}");
    let mut bad = vec![[0.0; 2]; 6];
    bad[4] = [0.0, f64::INFINITY];
    let e = v.step(&bad).unwrap_err().to_string();
    assert!(e.contains("actions[1, 1]"), "{e}");
    assert_eq!(v.step(&[[0.0; 2]; 6]).unwrap().episode_steps, vec![2, 2], "a refused step moved something");
    assert!(VecEnv::new(sim(&extra), 0, 0).unwrap_err().to_string().contains("n_envs"));
}

/// A batch of environments whose team is the leader alone still steps (no follower, no
/// action rows).
#[test]
fn a_batch_without_followers_steps() {
    let extra =
        "[team]\nleader = [30.0, 30.0]\nfollowers = 0\n[leader]\npath = [[50.0, 30.0]]\n[control]\nmode = \"action\"";
    let mut v = VecEnv::new(sim(extra), 3, 0).unwrap();
    assert_eq!(v.step(&[]).unwrap().episode_steps, vec![1; 3]);
    assert!(v.step(&[[0.0; 2]]).unwrap_err().to_string().contains("got 1"));
}
