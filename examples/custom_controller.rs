//! A control law of your own, in Rust: a proportional-derivative pull toward a slot beside
//! the leader, driving Test 8's followers in place of the potential-field law
//! (`control.mode = "action"`), compared with the law itself on the same run.
//!
//! ```sh
//! cargo run --release -p formation-core --example custom_controller
//! ```

use std::path::Path;

use formation_core::control::{Controller, Observations, observation_names};
use formation_core::{Error, Simulation};

/// Each follower heads for a slot `spacing` metres behind the leader, spread sideways by its
/// index, with damping: `a = k_p (leader + slot − q) + k_d (v_leader − v)`.
struct Slots {
    kp: f64,
    kd: f64,
    spacing: f64,
}

impl Controller for Slots {
    fn act(&mut self, obs: &Observations, actions: &mut [[f64; 2]]) {
        let n = actions.len() as f64;
        for (i, a) in actions.iter_mut().enumerate() {
            let r = obs.row(i);
            // Columns: vel_x, vel_y, leader_dx, leader_dy, leader_dvx, leader_dvy, ...
            let side = (i as f64 - 0.5 * (n - 1.0)) * self.spacing;
            let (to_slot_x, to_slot_y) = (r[2] - self.spacing, r[3] + side);
            *a = [self.kp * to_slot_x + self.kd * r[4], self.kp * to_slot_y + self.kd * r[5]];
        }
    }
}

fn main() -> Result<(), Error> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/thesis/test08.toml");
    let mut law = formation_core::load(&path, &[])?;
    let mut mine: Simulation = formation_core::load(&path, &[("control.mode".into(), "\"action\"".into())])?;
    let names = observation_names(mine.n_bearings(), mine.scenario().observation.neighbours);
    println!("observation columns: {}", names.join(", "));
    let mut controller = Slots { kp: 1.0, kd: 2.0, spacing: 2.0 };
    let steps = law.scenario().sim.steps;
    law.run(steps);
    for _ in 0..steps {
        mine.step_with(&mut controller)?;
    }
    for (name, sim) in [("potential-field law", &law), ("slot controller", &mine)] {
        let m = sim.metrics();
        println!(
            "{name:>20}: arrived {:?} of {}, collisions {}, min clearance {:.3} m, formation error {:.3} m",
            m.arrived,
            m.n_followers,
            m.collisions,
            m.min_obstacle_clearance_m.unwrap_or(f64::NAN),
            m.formation_error_m
        );
    }
    Ok(())
}
