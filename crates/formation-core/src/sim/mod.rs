//! The simulation: state as struct-of-arrays, and [`Simulation::step`], one pass that reads
//! the state at t and writes t + dt.
//!
//! A [`Simulation`] holds four parts: its `Model`, the scenario validated and resolved
//! once (`Model::new` in `build.rs`: the team placed, overrides applied, topology, leader
//! path), immutable and shared by clones; the `Run`, what the next step starts from; the
//! step's `Scratch` buffers; and the `Measurements`, folded each step and reported from
//! the model and the run alone.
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
pub(crate) use step::SAFETY_LIMIT;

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

impl State {
    /// Every row's holonomic point (2.23), row 0 (the leader, robot or virtual) included.
    pub fn hp_rows<'a>(&'a self, bodies: &'a [Body]) -> impl Iterator<Item = [f64; 2]> + 'a {
        (0..self.x.len()).map(|i| vehicle::hp_position([self.x[i], self.y[i]], self.heading[i], bodies[i].l))
    }
}

/// What a reward compares the state with: each follower's distance to the goal at the
/// start of the last step and the action it applied (one entry a follower).
#[derive(Debug, Clone, Default)]
pub(crate) struct ControlMemory {
    pub goal_distance: Vec<f64>,
    pub actions: Vec<[f64; 2]>,
}

/// What a simulation is made of and never changes while it runs: the scenario with its
/// overrides resolved and validated, the world, the team (bodies, links, placement) and the
/// start. [`Simulation::new`] builds it once (`build.rs`); clones of a simulation share it.
#[derive(Debug, Clone)]
pub(crate) struct Model {
    pub scenario: Scenario,
    pub world: Arc<World>,
    pub field: Arc<DistanceField>,
    pub params: StepParams,
    pub sonar: SonarParams,
    pub leader_is_body: bool,
    pub radius: Vec<f64>,
    pub bodies: Vec<Body>,
    pub topology: Arc<Topology>,
    pub navigation: Option<Arc<NavigationFunction>>,
    /// The farthest apart two HPs can be while their bodies touch: twice the largest radius
    /// and twice the largest HP offset.
    pub contact_reach: f64,
    /// The state and the leader's driver at the start, for [`Simulation::reset`].
    pub initial: State,
    pub initial_driver: LeaderDriver,
    /// Warnings raised while building (e.g. robots placed on top of each other).
    pub warnings: Vec<String>,
}

impl Model {
    /// The first row that is a body: 1 when the leader is a virtual point.
    pub fn first_body(&self) -> usize {
        usize::from(!self.leader_is_body)
    }
}

/// What the next step starts from: the robots' state, the leader's driver, the clock, the
/// track log and each follower's attraction point, the actions held, and the random streams.
#[derive(Debug, Clone)]
pub(crate) struct Run {
    pub state: State,
    pub driver: LeaderDriver,
    pub time: f64,
    pub steps: u64,
    pub track_log: TrackLog,
    pub caps: Vec<Cap>,
    /// Each follower's action (rows 1…n; row 0 unused), held until set again.
    pub actions: Vec<[f64; 2]>,
    /// What the last step's rewards compare with.
    pub memory: ControlMemory,
    pub random_rngs: Vec<Pcg64>,
    pub sonar_rngs: Vec<Pcg64>,
}

/// Buffers a step fills from the state it starts from, reused step after step; what the
/// last step measured (HPs, sonar readings, repulsions, nearest distances, dropped links)
/// stays readable until the next.
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    pub force: Vec<[f64; 2]>,
    pub hp_velocity: Vec<[f64; 2]>,
    pub hp_x: Vec<f64>,
    pub hp_y: Vec<f64>,
    pub neighbours: NeighbourGrid,
    pub mutual: MutualPass,
    /// Body centres binned for the sonar's view of teammates (`[sonar] sees_robots`).
    pub bodies_grid: NeighbourGrid,
    /// The contact model's buffers (`[physics] contacts = "resolve"`).
    pub contacts: contact::Contacts,
    pub nearest_other_group: Vec<f64>,
    pub dropped: Vec<u32>,
    pub repulsion: Vec<[f64; 2]>,
    pub readings: Vec<f64>,
    pub nearest: Vec<f64>,
    pub clearance: Vec<f64>,
    /// Each body's distance field bound at t, from the sensing pass.
    pub bounds: Vec<f64>,
}

/// A running simulation: its model (immutable, shared), the run's state, the step's
/// scratch and the metrics so far.
#[derive(Debug, Clone)]
pub struct Simulation {
    model: Arc<Model>,
    run: Run,
    scratch: Scratch,
    measurements: Measurements,
}

impl Simulation {
    /// The scenario this simulation runs (after overrides).
    pub fn scenario(&self) -> &Scenario {
        &self.model.scenario
    }
    /// The world.
    pub fn world(&self) -> &World {
        &self.model.world
    }
    /// Per-step parameters.
    pub fn params(&self) -> &StepParams {
        &self.model.params
    }
    /// Warnings raised while building (e.g. robots placed on top of each other).
    pub fn warnings(&self) -> &[String] {
        &self.model.warnings
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.run.time
    }
    /// Steps taken since the start (or the last reset).
    pub fn steps_taken(&self) -> u64 {
        self.run.steps
    }
    /// Whether the leader is a robot (body row 0) rather than a virtual point.
    pub fn leader_is_body(&self) -> bool {
        self.model.leader_is_body
    }
    /// Followers.
    pub fn n_followers(&self) -> usize {
        self.run.state.x.len() - 1
    }
    /// Robots with a body: the followers, and the leader when it is a robot (Python's
    /// `n_robots`, the metrics' `n_robots`; the rows of [`Self::positions`]).
    pub fn n_robots(&self) -> usize {
        self.run.state.x.len() - usize::from(!self.model.leader_is_body)
    }
    fn first_body(&self) -> usize {
        self.model.first_body()
    }
    fn rows(&self, a: &[f64], b: &[f64]) -> Vec<[f64; 2]> {
        let f = self.first_body();
        a[f..].iter().zip(&b[f..]).map(|(&x, &y)| [x, y]).collect()
    }
    /// Body centres (m); the leader robot is row 0.
    pub fn positions(&self) -> Vec<[f64; 2]> {
        self.rows(&self.run.state.x, &self.run.state.y)
    }
    /// Holonomic points (m): where the control force applies (2.23). For holonomic robots
    /// this is the body centre.
    pub fn hp_positions(&self) -> Vec<[f64; 2]> {
        self.hp_rows().skip(self.first_body()).collect()
    }
    /// Every row's holonomic point (2.23), row 0 (the leader, robot or virtual) included.
    fn hp_rows(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.run.state.hp_rows(&self.model.bodies)
    }
    /// Holonomic points' velocities (m/s, 2.24) of the current state; the body velocity for
    /// holonomic robots.
    pub fn hp_velocities(&self) -> Vec<[f64; 2]> {
        let s = &self.run.state;
        (self.first_body()..s.x.len())
            .map(|i| match self.model.bodies[i].kind {
                crate::scenario::RobotKind::Holonomic => [s.vx[i], s.vy[i]],
                crate::scenario::RobotKind::Differential => {
                    vehicle::hp_velocity(s.heading[i], s.speed[i], s.omega[i], self.model.bodies[i].l)
                }
            })
            .collect()
    }
    /// Holonomic-point offsets `l` (m, 2.23), row by row: 0 for holonomic robots.
    pub fn hp_offsets(&self) -> Vec<f64> {
        self.model.bodies[self.first_body()..].iter().map(|b| b.l).collect()
    }
    /// Robot kinds, row by row.
    pub fn kinds(&self) -> Vec<crate::scenario::RobotKind> {
        self.model.bodies[self.first_body()..].iter().map(|b| b.kind).collect()
    }
    /// Body velocities (m/s).
    pub fn velocities(&self) -> Vec<[f64; 2]> {
        self.rows(&self.run.state.vx, &self.run.state.vy)
    }
    /// Body headings (rad).
    pub fn headings(&self) -> Vec<f64> {
        self.run.state.heading[self.first_body()..].to_vec()
    }
    /// Body radii (m).
    pub fn radii(&self) -> Vec<f64> {
        self.model.radius[self.first_body()..].to_vec()
    }
    /// The leader's position, robot or virtual (m).
    pub fn leader_position(&self) -> [f64; 2] {
        [self.run.state.x[0], self.run.state.y[0]]
    }
    /// The leader's velocity (m/s).
    pub fn leader_velocity(&self) -> [f64; 2] {
        [self.run.state.vx[0], self.run.state.vy[0]]
    }
    /// Sonar readings of the last step, `n_robots × n_bearings` row-major (m from the
    /// boundary; `f64::INFINITY` for no echo).
    pub fn sonar_readings(&self) -> &[f64] {
        if self.model.sonar.is_empty() {
            return &[];
        }
        &self.scratch.readings[self.first_body() * self.model.sonar.len()..]
    }
    /// Number of sonar bearings.
    pub fn n_bearings(&self) -> usize {
        self.model.sonar.len()
    }
    /// Each follower's current attraction point while it tracks the leader's log (3.3),
    /// `None` while it follows the leader directly; one entry per follower.
    pub fn attraction_points(&self) -> Vec<Option<[f64; 2]>> {
        let head = [self.scratch.hp_x[0], self.scratch.hp_y[0]];
        self.run.caps[1..]
            .iter()
            .map(|c| c.map(|id| self.run.track_log.point(head, self.run.track_log.position_of(id))))
            .collect()
    }
    /// Vehicle links each follower dropped in the last step (3.3.2); one entry per follower.
    pub fn dropped_links(&self) -> &[u32] {
        &self.scratch.dropped[1..]
    }
    /// Whether robot `i` dropped its link to teammate `j` in the last step (3.3.2: the
    /// repulsion and the direction to j failed the clearance condition; `los`: j out of
    /// sight), rows as in [`Self::topology`] (0 = the leader). Always false with tracking off.
    pub fn link_dropped(&self, i: usize, j: usize) -> bool {
        let track = &self.model.scenario.tracking;
        if track.mode == crate::scenario::TrackingMode::Off || i == 0 || i == j {
            return false;
        }
        let probe = crate::tracking::Probe {
            q: [self.scratch.hp_x[i], self.scratch.hp_y[i]],
            f_rep: self.scratch.repulsion[i],
            radius: self.model.bodies[i].radius,
            grid: &self.model.world.grid,
            field: &self.model.field,
        };
        let at = [self.scratch.hp_x[j], self.scratch.hp_y[j]];
        crate::tracking::link_state(track, &probe, at, self.model.bodies[j].radius) != crate::tracking::LinkState::Kept
    }
    /// The team's links: formations of a hierarchy, explicit pairs.
    pub fn topology(&self) -> &Topology {
        &self.model.topology
    }
    /// The leader's driver (path and operator command).
    pub fn driver(&self) -> &LeaderDriver {
        &self.run.driver
    }
    /// Operator input: the leader follows this velocity (m/s) until a new path is set.
    ///
    /// A non-finite component, or a speed beyond the engine's bound on every speed
    /// (10⁹ m/s), is refused, and the command left unchanged.
    pub fn set_leader_velocity(&mut self, v: [f64; 2]) -> Result<(), crate::Error> {
        if !(v[0].is_finite() && v[1].is_finite()) {
            return Err(crate::Error::Command(format!("leader velocity {v:?} is not finite")));
        }
        if v[0].hypot(v[1]) > SAFETY_LIMIT {
            return Err(crate::Error::Command(format!(
                "leader velocity [{}, {}] m/s is beyond the bound on every speed, {} m/s",
                crate::error::number(v[0]),
                crate::error::number(v[1]),
                crate::error::number(SAFETY_LIMIT)
            )));
        }
        self.run.driver.set_velocity(v);
        Ok(())
    }
    /// Gives the leader a new waypoint path (m), ending any operator override.
    pub fn set_leader_path(&mut self, path: Vec<[f64; 2]>) -> Result<(), crate::Error> {
        if let Some(p) = path.iter().find(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(crate::Error::Command(format!("leader path point {p:?} is not finite")));
        }
        self.run.driver.set_path(path);
        Ok(())
    }

    /// Whether the body in row `row` (of the full state, leader at 0) overlaps an obstacle:
    /// the distance field's bound first, the exact clearance only near one.
    pub(crate) fn body_in_obstacle(&self, row: usize) -> bool {
        let (q, r) = ([self.run.state.x[row], self.run.state.y[row]], self.model.radius[row]);
        self.model.field.lower_bound(&self.model.world.grid, q) < r && self.model.world.clearance(q) < r
    }
    /// Stores validated actions (one a follower) for the next steps.
    pub(crate) fn store_actions(&mut self, actions: &[[f64; 2]]) {
        self.run.actions[1..].copy_from_slice(actions);
    }
    /// What the last step's rewards compare with.
    pub(crate) fn control_memory(&self) -> &ControlMemory {
        &self.run.memory
    }

    /// The metrics so far.
    pub fn metrics(&self) -> Metrics {
        self.measurements.report(&self.model, &self.run)
    }

    /// Whether every follower is inside `[goal]` (false without a goal or followers).
    pub fn all_arrived(&self) -> bool {
        match (&self.model.scenario.goal, self.n_followers()) {
            (Some(g), n) if n > 0 => (1..=n)
                .all(|i| (self.run.state.x[i] - g.center[0]).hypot(self.run.state.y[i] - g.center[1]) <= g.radius),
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
        let stop = self.model.scenario.sim.stop_when_arrived;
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
