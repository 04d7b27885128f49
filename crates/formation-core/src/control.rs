//! Bring your own controller: actions in, observations and rewards out.
//!
//! Under `[control] mode = "apf+action"` each follower's action, a 2-vector set before a
//! step, is added to the control law (3.4) before saturation; under `"action"` it replaces
//! the law. The action is what the law produces: the control force u of a holonomic robot,
//! the HP control c of a differential one (feedback linearisation, 2.28, still applies).
//!
//! A follower's **observation** is one row of [`Observations`], all in the world frame, of
//! the state the simulation holds now, positions and velocities of holonomic points (the
//! body centres of holonomic robots):
//!
//! | columns | what | unit |
//! |---|---|---|
//! | `vel_x`, `vel_y` | its own HP velocity | m/s |
//! | `leader_dx`, `leader_dy` | the leader's position less its own | m |
//! | `leader_dvx`, `leader_dvy` | the leader's velocity less its own | m/s |
//! | `goal_dx`, `goal_dy` | the goal's centre less its own position (0 without a goal) | m |
//! | `sonar_0` … | its sonar readings of the last step (m from its boundary; the range when nothing echoes) | m |
//! | `mate0_dx`, `mate0_dy`, `mate0_dvx`, `mate0_dvy`, … | the k nearest other followers' relative positions and velocities, nearest first, zero-padded | m, m/s |
//!
//! k is `[observation] neighbours`. The **reward** of follower i for the last step is
//!
//! `r_i = −w_formation e_i + w_progress (g_i(t) − g_i(t + dt)) − w_collision n_i − w_obstacle o_i − w_action |a_i|²`
//!
//! with e_i its formation error (|‖q_i − q_L‖ − d0| of its leader link, plus the mean
//! |r − d0| of its vehicle links to the k nearest followers within the link's cutoff), g_i its
//! distance to the goal's centre (0 without a goal), n_i the bodies its body overlaps,
//! o_i = 1 when its body overlaps an obstacle, and a_i its action (weights `[reward]`).
//! An episode terminates when every follower is inside the goal and is truncated at
//! `sim.steps`.

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::sim::Simulation;

/// `[control] mode`: who decides the followers' control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ControlMode {
    /// The potential-field law (3.4) alone; actions are refused.
    #[default]
    #[serde(rename = "apf")]
    Apf,
    /// The law plus each follower's action.
    #[serde(rename = "apf+action")]
    ApfAction,
    /// The actions alone.
    #[serde(rename = "action")]
    Action,
}

/// `[control]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Who decides the followers' control.
    pub mode: ControlMode,
}

/// `[observation]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationConfig {
    /// Nearest teammates in each observation.
    pub neighbours: usize,
}

impl Default for ObservationConfig {
    fn default() -> Self {
        Self { neighbours: 4 }
    }
}

/// `[reward]`: the weights of the reward's terms (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Per metre of formation error.
    pub formation: f64,
    /// Per metre of progress toward the goal.
    pub progress: f64,
    /// Per overlapping body.
    pub collision: f64,
    /// For overlapping an obstacle.
    pub obstacle: f64,
    /// Per N² of action.
    pub action: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self { formation: 0.1, progress: 10.0, collision: 1.0, obstacle: 1.0, action: 1e-4 }
    }
}

/// The observations of every follower, row-major `n_followers × dim`.
#[derive(Debug, Clone, PartialEq)]
pub struct Observations {
    /// Columns a row.
    pub dim: usize,
    /// The rows.
    pub data: Vec<f64>,
}

impl Observations {
    /// Follower `i`'s row (0-based among the followers).
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }
}

/// A control law written in Rust: it sees the observations a Python policy gets and writes
/// one action a follower.
pub trait Controller {
    /// Fills `actions` (one 2-vector a follower) from `obs`.
    fn act(&mut self, obs: &Observations, actions: &mut [[f64; 2]]);
}

/// The columns of an observation row for `bearings` sonar bearings and `k` neighbours.
pub fn observation_names(bearings: usize, k: usize) -> Vec<String> {
    let mut names: Vec<String> =
        ["vel_x", "vel_y", "leader_dx", "leader_dy", "leader_dvx", "leader_dvy", "goal_dx", "goal_dy"]
            .into_iter()
            .map(String::from)
            .collect();
    names.extend((0..bearings).map(|b| format!("sonar_{b}")));
    for m in 0..k {
        names.extend(["dx", "dy", "dvx", "dvy"].map(|c| format!("mate{m}_{c}")));
    }
    names
}

/// Followers' HP positions and velocities and the leader's, the inputs of observations and
/// rewards.
struct Points {
    q: Vec<[f64; 2]>,
    v: Vec<[f64; 2]>,
    leader: [f64; 2],
    leader_v: [f64; 2],
}

impl Points {
    fn of(sim: &Simulation) -> Self {
        let f = usize::from(sim.leader_is_body());
        let (hp, vel) = (sim.hp_positions(), sim.hp_velocities());
        let (leader, leader_v) =
            if sim.leader_is_body() { (hp[0], vel[0]) } else { (sim.leader_position(), sim.leader_velocity()) };
        Self { q: hp[f..].to_vec(), v: vel[f..].to_vec(), leader, leader_v }
    }

    /// The `k` nearest other followers of follower `i`, nearest first (ties by index).
    fn nearest(&self, i: usize, k: usize, out: &mut Vec<(f64, usize)>) {
        out.clear();
        let qi = self.q[i];
        out.extend(self.q.iter().enumerate().filter(|&(j, _)| j != i).map(|(j, q)| {
            let (dx, dy) = (q[0] - qi[0], q[1] - qi[1]);
            ((dx * dx + dy * dy).sqrt(), j)
        }));
        let by = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        if out.len() > k {
            out.select_nth_unstable_by(k, by);
            out.truncate(k);
        }
        out.sort_unstable_by(by);
    }
}

impl Simulation {
    /// Every follower's observation of the current state (see the module doc for the
    /// columns, [`observation_names`] for their names).
    pub fn observations(&self) -> Observations {
        let sc = self.scenario();
        let (k, bearings) = (sc.observation.neighbours, self.n_bearings());
        let dim = 8 + bearings + 4 * k;
        let pts = Points::of(self);
        let goal = sc.goal.map(|g| g.center);
        let readings = self.sonar_readings();
        let first = usize::from(self.leader_is_body());
        let mut data = Vec::with_capacity(pts.q.len() * dim);
        let mut near = Vec::new();
        for (i, (q, v)) in pts.q.iter().zip(&pts.v).enumerate() {
            data.extend([v[0], v[1], pts.leader[0] - q[0], pts.leader[1] - q[1]]);
            data.extend([pts.leader_v[0] - v[0], pts.leader_v[1] - v[1]]);
            data.extend(goal.map_or([0.0; 2], |g| [g[0] - q[0], g[1] - q[1]]));
            let row = (first + i) * bearings;
            data.extend(readings[row..row + bearings].iter().map(|&r| r.min(sc.sonar.range)));
            pts.nearest(i, k, &mut near);
            for &(_, j) in &near {
                let (qj, vj) = (pts.q[j], pts.v[j]);
                data.extend([qj[0] - q[0], qj[1] - q[1], vj[0] - v[0], vj[1] - v[1]]);
            }
            data.resize(data.len() + 4 * (k - near.len()), 0.0);
        }
        Observations { dim, data }
    }

    /// Every follower's reward for the last step (see the module doc); zeros before the
    /// first step.
    pub fn rewards(&self) -> Vec<f64> {
        let sc = self.scenario();
        let w = sc.reward;
        let pts = Points::of(self);
        let (leader_link, vehicle) = (self.params().leader_link, self.params().vehicle);
        let (centres, radii) = (self.positions(), self.radii());
        let first = usize::from(self.leader_is_body());
        let prev = self.control_memory();
        let mut near = Vec::new();
        (0..pts.q.len())
            .map(|i| {
                if self.steps_taken() == 0 {
                    return 0.0;
                }
                let q = pts.q[i];
                let mut error = ((pts.leader[0] - q[0]).hypot(pts.leader[1] - q[1]) - leader_link.d0).abs();
                pts.nearest(i, sc.observation.neighbours, &mut near);
                let (sum, links) = near
                    .iter()
                    .filter(|n| n.0 <= vehicle.cutoff())
                    .fold((0.0, 0u32), |(s, k), n| (s + (n.0 - vehicle.d0).abs(), k + 1));
                if links > 0 {
                    error += sum / f64::from(links);
                }
                let progress = sc.goal.map_or(0.0, |g| {
                    let now = (g.center[0] - q[0]).hypot(g.center[1] - q[1]);
                    prev.goal_distance[i] - now
                });
                let body = first + i;
                let c = centres[body];
                let overlaps = (0..centres.len())
                    .filter(|&j| j != body)
                    .filter(|&j| (centres[j][0] - c[0]).hypot(centres[j][1] - c[1]) < radii[j] + radii[body])
                    .count() as f64;
                let in_wall = f64::from(u8::from(self.body_in_obstacle(i + 1)));
                let a = prev.actions[i];
                -w.formation * error + w.progress * progress
                    - w.collision * overlaps
                    - w.obstacle * in_wall
                    - w.action * (a[0] * a[0] + a[1] * a[1])
            })
            .collect()
    }

    /// Sets every follower's action for the next step (one 2-vector a follower, see the
    /// module doc). Refused, leaving the actions unchanged, under `[control] mode = "apf"`,
    /// for a wrong count, or for a non-finite value (the error names the row).
    pub fn set_actions(&mut self, actions: &[[f64; 2]]) -> Result<(), Error> {
        accepts_actions(self)?;
        if actions.len() != self.n_followers() {
            return Err(Error::Command(format!(
                "actions: expected {} rows (one a follower), got {}",
                self.n_followers(),
                actions.len()
            )));
        }
        if let Some(row) = actions.iter().position(|a| !(a[0].is_finite() && a[1].is_finite())) {
            return Err(Error::Command(format!("actions: row {row} is not finite ({:?})", actions[row])));
        }
        self.store_actions(actions);
        Ok(())
    }

    /// One step driven by `controller`: it sees the current observations and sets the
    /// actions (under `[control] mode = "apf"` it is an error).
    pub fn step_with(&mut self, controller: &mut impl Controller) -> Result<(), Error> {
        let obs = self.observations();
        let mut actions = vec![[0.0; 2]; self.n_followers()];
        controller.act(&obs, &mut actions);
        self.set_actions(&actions)?;
        self.step();
        Ok(())
    }

    /// Whether the episode is over: every follower home (terminated) or `sim.steps` taken
    /// (truncated).
    pub fn episode_end(&self) -> (bool, bool) {
        (self.all_arrived(), self.steps_taken() >= self.scenario().sim.steps)
    }
}

/// Refuses actions under `[control] mode = "apf"`.
fn accepts_actions(sim: &Simulation) -> Result<(), Error> {
    if sim.scenario().control.mode == ControlMode::Apf {
        return Err(Error::Command(
            "actions need `control.mode = \"apf+action\"` or `\"action\"` (the scenario's is \"apf\")".into(),
        ));
    }
    Ok(())
}

/// Environment `k`'s seed for its `episode`-th episode of a batch seeded `seed`: a
/// splitmix64 mix of the three, so that no two environments share a random stream and the
/// result does not depend on how the batch is stepped.
pub fn env_seed(seed: u64, k: u64, episode: u64) -> u64 {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    mix(mix(mix(seed) ^ k) ^ episode)
}

/// A batch of environments of one scenario, stepped together across the cores: the engine
/// behind `formation.VecSimulation`. An environment that ends (terminated or truncated) is
/// reset at once with its next episode's seed ([`env_seed`]).
#[derive(Debug, Clone)]
pub struct VecEnv {
    envs: Vec<Simulation>,
    seed: u64,
    episodes: Vec<u64>,
}

/// What one batch step returns, every array flattened row-major with environments outermost.
#[derive(Debug, Clone, PartialEq)]
pub struct VecStep {
    /// `n_envs × n_followers × dim` observations (of the new episode where one ended).
    pub observations: Vec<f64>,
    /// `n_envs × n_followers` rewards.
    pub rewards: Vec<f64>,
    /// Every follower home, per environment.
    pub terminated: Vec<bool>,
    /// `sim.steps` reached, per environment.
    pub truncated: Vec<bool>,
    /// The last observations of the episodes that ended (of the stepped state elsewhere).
    pub final_observations: Vec<f64>,
    /// Steps of each environment's episode when it was observed (before any reset).
    pub episode_steps: Vec<u64>,
}

impl VecEnv {
    /// `n_envs` copies of `sim` (sharing its world), environment k seeded
    /// `env_seed(seed, k, 0)`. Needs `n_envs ≥ 1`.
    pub fn new(sim: Simulation, n_envs: usize, seed: u64) -> Result<Self, Error> {
        if n_envs == 0 {
            return Err(Error::Command("n_envs: must be at least 1".into()));
        }
        let mut env = Self { envs: vec![sim; n_envs], seed, episodes: vec![0; n_envs] };
        env.reset(None);
        Ok(env)
    }

    /// Environments.
    pub fn n_envs(&self) -> usize {
        self.envs.len()
    }

    /// The first environment (all share the scenario and the team).
    pub fn first(&self) -> &Simulation {
        &self.envs[0]
    }

    /// Columns of an observation row.
    pub fn observation_dim(&self) -> usize {
        let sim = &self.envs[0];
        8 + sim.n_bearings() + 4 * sim.scenario().observation.neighbours
    }

    /// Resets every environment (with a new batch seed when given: episodes count from 0
    /// again) and returns the observations.
    pub fn reset(&mut self, seed: Option<u64>) -> Vec<f64> {
        use rayon::prelude::*;
        if let Some(s) = seed {
            self.seed = s;
        }
        self.episodes.fill(0);
        let batch = self.seed;
        self.envs.par_iter_mut().enumerate().for_each(|(k, sim)| sim.reset(env_seed(batch, k as u64, 0)));
        self.envs.iter().flat_map(|s| s.observations().data).collect()
    }

    /// Steps every environment under `actions` (`n_envs × n_followers` rows); refused as a
    /// whole, nothing stepped, when a row is not finite or the count is wrong.
    pub fn step(&mut self, actions: &[[f64; 2]]) -> Result<VecStep, Error> {
        use rayon::prelude::*;
        let nf = self.envs[0].n_followers();
        if actions.len() != self.envs.len() * nf {
            return Err(Error::Command(format!(
                "actions: expected {} × {nf} rows (environments × followers), got {}",
                self.envs.len(),
                actions.len()
            )));
        }
        if let Some(r) = actions.iter().position(|a| !(a[0].is_finite() && a[1].is_finite())) {
            let (e, i) = (r / nf.max(1), r % nf.max(1));
            return Err(Error::Command(format!("actions[{e}, {i}] is not finite ({:?})", actions[r])));
        }
        accepts_actions(&self.envs[0])?;
        let batch = self.seed;
        let rows: Vec<_> = self
            .envs
            .par_iter_mut()
            .zip(self.episodes.par_iter_mut())
            .enumerate()
            .map(|(k, (sim, episode))| {
                // Checked above for the whole batch (mode, count, finite values); indexed
                // rather than chunked so that a team without followers still steps.
                sim.store_actions(&actions[k * nf..(k + 1) * nf]);
                sim.step();
                let (obs, rewards) = (sim.observations().data, sim.rewards());
                let (terminated, truncated) = sim.episode_end();
                let steps = sim.steps_taken();
                let next = if terminated || truncated {
                    *episode += 1;
                    sim.reset(env_seed(batch, k as u64, *episode));
                    sim.observations().data
                } else {
                    obs.clone()
                };
                (next, rewards, terminated, truncated, obs, steps)
            })
            .collect();
        let mut out = VecStep {
            observations: Vec::new(),
            rewards: Vec::new(),
            terminated: Vec::new(),
            truncated: Vec::new(),
            final_observations: Vec::new(),
            episode_steps: Vec::new(),
        };
        for (next, rewards, terminated, truncated, last, steps) in rows {
            out.observations.extend(next);
            out.rewards.extend(rewards);
            out.terminated.push(terminated);
            out.truncated.push(truncated);
            out.final_observations.extend(last);
            out.episode_steps.push(steps);
        }
        Ok(out)
    }
}
