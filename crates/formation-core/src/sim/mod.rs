//! The simulation: state as struct-of-arrays, and [`Simulation::step`], one pass that reads
//! the state at t and writes t + dt.
//!
//! Body 0 is always the leader (a robot, or a virtual point with no body); followers are
//! 1..n. Public accessors hide a virtual leader from the body arrays (docs/ARCHITECTURE.md).

mod build;
mod contact;
mod kernel;
mod measure;
mod mutual;
mod neighbours;
mod pairs;
mod proximity;
// The one module with `unsafe`: AVX-512 intrinsics behind a run-time CPU check.
#[allow(unsafe_code)]
mod simd;
mod step;

use std::sync::Arc;

use rand_pcg::Pcg64;

use crate::leader::LeaderDriver;
use crate::metrics::Metrics;
use crate::navigation::NavigationFunction;
use crate::potential::LinkParams;
use crate::scenario::Scenario;
use crate::sonar::{Repulsion, SonarParams};
use crate::topology::Topology;
use crate::tracking::{Cap, TrackLog};
use crate::vehicle::{self, Body};
use crate::world::World;
use crate::world::distance::DistanceField;

use measure::Measurements;
use mutual::MutualPass;
use neighbours::NeighbourGrid;

/// Per-step numeric knobs (`Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepParams {
    /// Time step (s).
    pub dt: f64,
    /// Damping κ (2.11).
    pub kappa: f64,
    /// Force saturation (N); 0 = none.
    pub f_max: f64,
    /// Speed saturation (m/s); 0 = none.
    pub v_max: f64,
    /// Vehicle–vehicle link (level 1 of a hierarchy), ξ already scaled.
    pub vehicle: LinkParams,
    /// Vehicle–leader link (level 1 of a hierarchy), ξ already scaled.
    pub leader_link: LinkParams,
    /// Followers' repulsion.
    pub repulsion: Repulsion,
    /// Leader's repulsion.
    pub leader_repulsion: Repulsion,
    /// Uniform random force bounds per component (N), when on.
    pub random: Option<(f64, f64)>,
}

/// The robots' state, struct-of-arrays, leader at index 0.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct State {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub heading: Vec<f64>,
    /// Differential robots' forward speed v (m/s); unused for holonomic ones.
    pub speed: Vec<f64>,
    /// Differential robots' turn rate ω (rad/s).
    pub omega: Vec<f64>,
}

/// What a reward compares the state with: each follower's distance to the goal at the
/// start of the last step and the action it applied (one entry a follower).
#[derive(Debug, Clone, Default)]
pub(crate) struct ControlMemory {
    pub goal_distance: Vec<f64>,
    pub actions: Vec<[f64; 2]>,
}

/// A running simulation.
#[derive(Debug, Clone)]
pub struct Simulation {
    scenario: Scenario,
    world: Arc<World>,
    field: Arc<DistanceField>,
    params: StepParams,
    sonar: SonarParams,
    leader_is_body: bool,
    radius: Vec<f64>,
    bodies: Vec<Body>,
    state: State,
    initial: State,
    driver: LeaderDriver,
    initial_driver: LeaderDriver,
    time: f64,
    steps: u64,
    // Scratch, reused every step.
    force: Vec<[f64; 2]>,
    hp_velocity: Vec<[f64; 2]>,
    hp_x: Vec<f64>,
    hp_y: Vec<f64>,
    track_log: TrackLog,
    navigation: Option<Arc<NavigationFunction>>,
    caps: Vec<Cap>,
    topology: Arc<Topology>,
    neighbours: NeighbourGrid,
    mutual: MutualPass,
    /// The farthest apart two HPs can be while their bodies touch: twice the largest radius
    /// and twice the largest HP offset.
    contact_reach: f64,
    /// Body centres binned for the sonar's view of teammates (`[sonar] sees_robots`).
    bodies_grid: NeighbourGrid,
    /// Each follower's action (rows 1…n; row 0 unused), held until set again.
    actions: Vec<[f64; 2]>,
    /// What the last step's rewards compare with.
    memory: ControlMemory,
    /// The contact model's buffers (`[physics] contacts = "resolve"`).
    contacts: contact::Contacts,
    nearest_other_group: Vec<f64>,
    dropped: Vec<u32>,
    repulsion: Vec<[f64; 2]>,
    readings: Vec<f64>,
    nearest: Vec<f64>,
    clearance: Vec<f64>,
    random_rngs: Vec<Pcg64>,
    sonar_rngs: Vec<Pcg64>,
    measurements: Measurements,
    warnings: Vec<String>,
}

impl Simulation {
    /// The scenario this simulation runs (after overrides).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }
    /// Per-step parameters.
    pub fn params(&self) -> &StepParams {
        &self.params
    }
    /// Warnings raised while building (e.g. robots placed on top of each other).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Steps taken since the start (or the last reset).
    pub fn steps_taken(&self) -> u64 {
        self.steps
    }
    /// Whether the leader is a robot (body row 0) rather than a virtual point.
    pub fn leader_is_body(&self) -> bool {
        self.leader_is_body
    }
    /// Followers.
    pub fn n_followers(&self) -> usize {
        self.state.x.len() - 1
    }
    /// Bodies (followers, and the leader when it is a robot).
    pub fn n_bodies(&self) -> usize {
        self.state.x.len() - usize::from(!self.leader_is_body)
    }
    fn first_body(&self) -> usize {
        usize::from(!self.leader_is_body)
    }
    fn rows(&self, a: &[f64], b: &[f64]) -> Vec<[f64; 2]> {
        let f = self.first_body();
        a[f..].iter().zip(&b[f..]).map(|(&x, &y)| [x, y]).collect()
    }
    /// Body centres (m); the leader robot is row 0.
    pub fn positions(&self) -> Vec<[f64; 2]> {
        self.rows(&self.state.x, &self.state.y)
    }
    /// Holonomic points (m): where the control force applies (2.23). For holonomic robots
    /// this is the body centre.
    pub fn hp_positions(&self) -> Vec<[f64; 2]> {
        self.hp_rows().skip(self.first_body()).collect()
    }
    /// Every row's holonomic point (2.23), row 0 (the leader, robot or virtual) included.
    fn hp_rows(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        let s = &self.state;
        (0..s.x.len()).map(|i| vehicle::hp_position([s.x[i], s.y[i]], s.heading[i], self.bodies[i].l))
    }
    /// Holonomic points' velocities (m/s, 2.24) of the current state; the body velocity for
    /// holonomic robots.
    pub fn hp_velocities(&self) -> Vec<[f64; 2]> {
        let s = &self.state;
        (self.first_body()..s.x.len())
            .map(|i| match self.bodies[i].kind {
                crate::scenario::RobotKind::Holonomic => [s.vx[i], s.vy[i]],
                crate::scenario::RobotKind::Differential => {
                    vehicle::hp_velocity(s.heading[i], s.speed[i], s.omega[i], self.bodies[i].l)
                }
            })
            .collect()
    }
    /// Holonomic-point offsets `l` (m, 2.23), row by row: 0 for holonomic robots.
    pub fn hp_offsets(&self) -> Vec<f64> {
        self.bodies[self.first_body()..].iter().map(|b| b.l).collect()
    }
    /// Robot kinds, row by row.
    pub fn kinds(&self) -> Vec<crate::scenario::RobotKind> {
        self.bodies[self.first_body()..].iter().map(|b| b.kind).collect()
    }
    /// Body velocities (m/s).
    pub fn velocities(&self) -> Vec<[f64; 2]> {
        self.rows(&self.state.vx, &self.state.vy)
    }
    /// Body headings (rad).
    pub fn headings(&self) -> Vec<f64> {
        self.state.heading[self.first_body()..].to_vec()
    }
    /// Body radii (m).
    pub fn radii(&self) -> Vec<f64> {
        self.radius[self.first_body()..].to_vec()
    }
    /// The leader's position, robot or virtual (m).
    pub fn leader_position(&self) -> [f64; 2] {
        [self.state.x[0], self.state.y[0]]
    }
    /// The leader's velocity (m/s).
    pub fn leader_velocity(&self) -> [f64; 2] {
        [self.state.vx[0], self.state.vy[0]]
    }
    /// Sonar readings of the last step, `n_bodies × n_bearings` row-major (m from the
    /// boundary; `f64::INFINITY` for no echo).
    pub fn sonar_readings(&self) -> &[f64] {
        if self.sonar.is_empty() {
            return &[];
        }
        &self.readings[self.first_body() * self.sonar.len()..]
    }
    /// Number of sonar bearings.
    pub fn n_bearings(&self) -> usize {
        self.sonar.len()
    }
    /// Each follower's current attraction point while it tracks the leader's log (3.3),
    /// `None` while it follows the leader directly; one entry per follower.
    pub fn attraction_points(&self) -> Vec<Option<[f64; 2]>> {
        let head = [self.hp_x[0], self.hp_y[0]];
        self.caps[1..].iter().map(|c| c.map(|id| self.track_log.point(head, self.track_log.position_of(id)))).collect()
    }
    /// Vehicle links each follower dropped in the last step (3.3.2); one entry per follower.
    pub fn dropped_links(&self) -> &[u32] {
        &self.dropped[1..]
    }
    /// Whether robot `i` dropped its link to teammate `j` in the last step (3.3.2: the
    /// repulsion and the direction to j failed the clearance condition; `los`: j out of
    /// sight), rows as in [`Self::topology`] (0 = the leader). Always false with tracking off.
    pub fn link_dropped(&self, i: usize, j: usize) -> bool {
        let track = &self.scenario.tracking;
        if track.mode == crate::scenario::TrackingMode::Off || i == 0 || i == j {
            return false;
        }
        let probe = crate::tracking::Probe {
            q: [self.hp_x[i], self.hp_y[i]],
            f_rep: self.repulsion[i],
            radius: self.bodies[i].radius,
            grid: &self.world.grid,
            field: &self.field,
        };
        let at = [self.hp_x[j], self.hp_y[j]];
        crate::tracking::link_state(track, &probe, at, self.bodies[j].radius) != crate::tracking::LinkState::Kept
    }
    /// The team's links: formations of a hierarchy, explicit pairs.
    pub fn topology(&self) -> &Topology {
        &self.topology
    }
    /// The leader's driver (path and operator command).
    pub fn driver(&self) -> &LeaderDriver {
        &self.driver
    }
    /// Operator input: the leader follows this velocity (m/s) until a new path is set.
    ///
    /// A non-finite component is refused, and the command left unchanged.
    pub fn set_leader_velocity(&mut self, v: [f64; 2]) -> Result<(), crate::Error> {
        if !(v[0].is_finite() && v[1].is_finite()) {
            return Err(crate::Error::Command(format!("leader velocity {v:?} is not finite")));
        }
        self.driver.set_velocity(v);
        Ok(())
    }
    /// Gives the leader a new waypoint path (m), ending any operator override.
    pub fn set_leader_path(&mut self, path: Vec<[f64; 2]>) -> Result<(), crate::Error> {
        if let Some(p) = path.iter().find(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(crate::Error::Command(format!("leader path point {p:?} is not finite")));
        }
        self.driver.set_path(path);
        Ok(())
    }

    /// Whether the body in row `row` (of the full state, leader at 0) overlaps an obstacle:
    /// the distance field's bound first, the exact clearance only near one.
    pub(crate) fn body_in_obstacle(&self, row: usize) -> bool {
        let (q, r) = ([self.state.x[row], self.state.y[row]], self.radius[row]);
        self.field.lower_bound(&self.world.grid, q) < r && self.world.clearance(q) < r
    }
    /// Stores validated actions (one a follower) for the next steps.
    pub(crate) fn store_actions(&mut self, actions: &[[f64; 2]]) {
        self.actions[1..].copy_from_slice(actions);
    }
    /// What the last step's rewards compare with.
    pub(crate) fn control_memory(&self) -> &ControlMemory {
        &self.memory
    }

    /// The metrics so far.
    pub fn metrics(&self) -> Metrics {
        self.measurements.report(self)
    }

    /// Whether every follower is inside `[goal]` (false without a goal or followers).
    pub fn all_arrived(&self) -> bool {
        match (&self.scenario.goal, self.n_followers()) {
            (Some(g), n) if n > 0 => {
                (1..=n).all(|i| (self.state.x[i] - g.center[0]).hypot(self.state.y[i] - g.center[1]) <= g.radius)
            }
            _ => false,
        }
    }

    /// Runs `n` steps, stopping early when `[sim] stop_when_arrived` holds; returns the
    /// number of steps taken.
    pub fn run(&mut self, n: u64) -> u64 {
        match self.run_observed(n, |_, _| std::ops::ControlFlow::<()>::Continue(())) {
            Ok(k) | Err((k, ())) => k,
        }
    }

    /// [`Self::run`] with `observe(self, k)` called on the state before step `k` (recordings,
    /// figures, a user's stop condition), every step; the run ends early when it returns
    /// `Break(reason)`, giving the steps taken and the reason, or when `stop_when_arrived`
    /// holds (`Ok`). The one run loop of the CLI, Python and the core.
    pub fn run_observed<B>(
        &mut self,
        n: u64,
        mut observe: impl FnMut(&Self, u64) -> std::ops::ControlFlow<B>,
    ) -> Result<u64, (u64, B)> {
        let stop = self.scenario.sim.stop_when_arrived;
        for k in 0..n {
            if let std::ops::ControlFlow::Break(reason) = observe(self, k) {
                return Err((k, reason));
            }
            if stop && self.all_arrived() {
                return Ok(k);
            }
            self.step();
        }
        Ok(n)
    }
}
