//! Building a simulation from a scenario: the world, the team, the parameters.

use std::path::Path;
use std::sync::Arc;

use rand_pcg::Pcg64;

use super::measure::Measurements;
use super::neighbours::NeighbourGrid;
use super::{Model, Run, Scratch, Simulation, State, StepParams};
use crate::error::{Error, ScenarioError, WorldError, fixed, number};
use crate::leader::LeaderDriver;
use crate::navigation::{Disc, NavigationFunction, SphereWorld};
use crate::potential::PotentialKind;
use crate::scenario::{Followers, LeaderKind, RobotSpec, Scenario, UnknownPolicy};
use crate::sonar::{Repulsion, SonarParams};
use crate::topology::Topology;
use crate::tracking::TrackLog;
use crate::world::bitmap::GROUP_COLOURS;
use crate::world::distance::DistanceField;
use crate::world::placement::place_team;
use crate::world::plan::plan_path;
use crate::world::{Palette, Role, World};

/// Where a robot's start came from, to name it in errors.
enum Source {
    Pixel(u32, u32),
    Key(String),
}

impl Simulation {
    /// Loads the scenario's world and builds the simulation.
    pub fn new(scenario: &Scenario) -> Result<Self, Error> {
        Self::with_world(scenario, Arc::new(load_world(scenario)?))
    }

    /// Builds the simulation on an already loaded world (sweeps share one). The scenario is
    /// validated again: its fields are public, and a caller may have changed one since it
    /// was loaded.
    pub fn with_world(scenario: &Scenario, world: Arc<World>) -> Result<Self, Error> {
        Ok(Self::start(Arc::new(Model::new(scenario, world)?)))
    }

    /// The simulation at the start of `model`'s run.
    fn start(model: Arc<Model>) -> Self {
        let (run, scratch) = (Run::start(&model), Scratch::new(&model));
        let n = run.state.x.len();
        let mut sim = Self { model, run, scratch, measurements: Measurements::new(n, f64::INFINITY) };
        sim.measurements = sim.new_measurements();
        sim
    }

    /// Back to the initial state with a new seed, in the gymnasium manner: the same
    /// simulation as one built with that seed.
    pub fn reset(&mut self, seed: u64) {
        // The seed is part of the scenario a recording names: a clone's model is its own.
        Arc::make_mut(&mut self.model).scenario.sim.seed = seed;
        *self = Self::start(Arc::clone(&self.model));
    }
}

impl Model {
    /// The one validation stage: checks the scenario, places the team on the world,
    /// resolves the per-robot overrides, the links' topology, the leader's path and the
    /// navigation function. Every failure names the key (or the world's pixel) at fault.
    pub(crate) fn new(scenario: &Scenario, world: Arc<World>) -> Result<Self, Error> {
        scenario.validate()?;
        let map_path = scenario.base_dir.join(scenario.world.map.as_deref().unwrap_or(Path::new("(sphere world)")));
        let fail = |key: &str, message: String| -> Error {
            ScenarioError::Invalid { file: scenario.source.clone(), key: key.into(), message }.into()
        };
        // The team: leader first, then followers in row-major pixel order or list order.
        let mut team: Vec<([f64; 2], Source, Option<&str>)> = Vec::new();
        match &scenario.team {
            Some(t) => {
                team.push((t.leader, Source::Key("team.leader".into()), None));
                match &t.followers {
                    Followers::List(list) => {
                        for (i, p) in list.iter().enumerate() {
                            team.push((*p, Source::Key(format!("team.followers[{i}]")), None));
                        }
                    }
                    Followers::Count(count) => {
                        let r = scenario.robots.radius;
                        let sites =
                            place_team(&world.grid, t.leader, *count, t.layout, t.spacing, r, scenario.sim.seed)
                                .map_err(|e| fail("team.followers", e.to_string()))?;
                        team.extend(sites.into_iter().map(|p| (p, Source::Key("team.followers".into()), None)));
                    }
                }
            }
            None => {
                let leader = world.spawns.iter().find(|s| s.role == Role::Leader).ok_or_else(|| {
                    Error::from(WorldError::Format {
                        path: map_path.clone(),
                        line: None,
                        message: "the map has no red (leader) pixel and the scenario no [team]".into(),
                    })
                })?;
                team.push((leader.position, Source::Pixel(leader.pixel.0, leader.pixel.1), Some("red")));
                for s in world.spawns.iter().filter(|s| s.role != Role::Leader) {
                    let colour = match s.role {
                        Role::Group(g) => GROUP_COLOURS[usize::from(g)].0,
                        _ => "green",
                    };
                    team.push((s.position, Source::Pixel(s.pixel.0, s.pixel.1), Some(colour)));
                }
            }
        }
        let leader_is_body = scenario.leader.kind == LeaderKind::Robot;
        let first = usize::from(!leader_is_body);
        let specs: Vec<RobotSpec> =
            team.iter().enumerate().map(|(i, t)| scenario.robots.spec(t.2, i.saturating_sub(first))).collect();
        let ([x0, y0], [x1, y1]) = (world.grid.origin(), world.grid.upper());
        let off_map = |p: [f64; 2]| !((x0..=x1).contains(&p[0]) && (y0..=y1).contains(&p[1]));
        let span = format!("[{}, {}] x [{}, {}] m", fixed(x0, 3), fixed(x1, 3), fixed(y0, 3), fixed(y1, 3));
        let point = |p: [f64; 2]| format!("({}, {}) m", fixed(p[0], 3), fixed(p[1], 3));
        for (i, (p, source, _)) in team.iter().enumerate() {
            if i == 0 && !leader_is_body {
                continue;
            }
            let r = specs[i].body.radius;
            // The clearance is to the map's obstacles and edges, right from a centre inside
            // the map; from one outside it, nothing need be near.
            let inside = !off_map(*p);
            let clearance = world.clearance(*p);
            if !inside || clearance < r {
                let who = if i == 0 { "the leader".to_string() } else { format!("follower {i}") };
                let at = format!("{who} at {}", point(*p));
                let message = if inside {
                    format!(
                        "{at} overlaps an obstacle or the map edge (clearance {} m < radius {} m)",
                        fixed(clearance, 3),
                        number(r)
                    )
                } else {
                    format!("{at} is outside the map, which spans {span}")
                };
                return Err(match source {
                    Source::Pixel(x, y) => WorldError::Pixel { path: map_path.clone(), x: *x, y: *y, message }.into(),
                    Source::Key(key) => fail(key, message),
                });
            }
        }
        // Overlapping starts: r² against (r_i + r_j)², no root. The first pairs are named,
        // the rest only counted (a team of N coincident robots has N(N − 1)/2 of them).
        const NAMED_OVERLAPS: u64 = 20;
        let mut warnings = Vec::new();
        let (kappa, dt) = (scenario.sim.kappa, scenario.sim.dt);
        if kappa * dt >= 2.0 {
            warnings.push(format!(
                "sim.kappa * sim.dt = {} >= 2: the damping overshoots every step and the run is unstable (it stays finite, but means nothing)",
                number(kappa * dt)
            ));
        }
        // A virtual leader or a waypoint off the map is legal but leads the team into its edge.
        if !leader_is_body && off_map(team[0].0) {
            warnings.push(format!(
                "the virtual leader starts at {}, outside the map ({span}): the team can only press against its edge",
                point(team[0].0)
            ));
        }
        if !scenario.leader.plan
            && let Some((k, p)) = scenario.leader.path.iter().enumerate().find(|(_, p)| off_map(**p))
        {
            warnings.push(format!(
                "leader.path[{k}] {} is outside the map ({span}): the team can only press against its edge",
                point(*p)
            ));
        }
        if let Some((k, o)) =
            scenario.robots.overrides.iter().enumerate().find(|(_, o)| o.robot.is_some_and(|r| r + first >= team.len()))
        {
            return Err(fail(
                &format!("robots.overrides[{k}].robot"),
                format!("row {} is beyond the team's {} rows", o.robot.unwrap_or(0), team.len() - first),
            ));
        }
        let mut overlaps = 0u64;
        let (xs, ys): (Vec<f64>, Vec<f64>) = team.iter().map(|t| (t.0[0], t.0[1])).unzip();
        let r_max = specs.iter().map(|s| s.body.radius).fold(0.0, f64::max);
        // Candidates from a neighbour grid two radii wide (all pairs when it cannot be built).
        let mut grid = NeighbourGrid::default();
        let gridded = grid.rebuild(&xs, &ys, &[], 2.0 * r_max);
        let mut close = Vec::new();
        for i in first..team.len() {
            close.clear();
            if gridded && i > 0 {
                close.extend(grid.runs(i).into_iter().flatten().map(|k| grid.order[k] as usize).filter(|&j| j > i));
                close.sort_unstable();
            } else {
                close.extend(i + 1..team.len());
            }
            let (a, ra) = (team[i].0, specs[i].body.radius);
            for &j in &close {
                let (b, touch) = (team[j].0, ra + specs[j].body.radius);
                let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
                if dx * dx + dy * dy < touch * touch {
                    overlaps += 1;
                    if overlaps <= NAMED_OVERLAPS {
                        warnings.push(format!("robots {i} and {j} start overlapping; they will separate"));
                    }
                }
            }
        }
        if overlaps > NAMED_OVERLAPS {
            warnings.push(format!(
                "{} more pairs of robots start overlapping ({overlaps} in all); they will separate",
                overlaps - NAMED_OVERLAPS
            ));
        }
        let n = team.len();
        let scale = if scenario.links.scale_by_pairs && n > 1 { 1.0 / (n * (n - 1)) as f64 } else { 1.0 };
        let colours: Vec<Option<u8>> = team
            .iter()
            .map(|t| t.2.and_then(|c| GROUP_COLOURS.iter().position(|g| g.0 == c)).map(|g| g as u8))
            .collect();
        let topology = Topology::new(scenario, &colours, scale).map_err(|(key, message)| fail(&key, message))?;
        let o = &scenario.obstacles;
        let params = StepParams {
            dt: scenario.sim.dt,
            kappa: scenario.sim.kappa,
            f_max: scenario.sim.f_max,
            v_max: scenario.sim.v_max,
            vehicle: scenario.links.vehicle.params(scale),
            leader_link: scenario.links.leader.params(scale),
            repulsion: Repulsion { eta: o.eta, dl: o.dl },
            leader_repulsion: Repulsion { eta: o.leader_eta, dl: o.leader_dl },
            random: (scenario.random.max > scenario.random.min).then_some((scenario.random.min, scenario.random.max)),
        };
        let r_max = specs.iter().map(|s| s.body.radius).fold(0.0, f64::max);
        let mut sonar = SonarParams::new(&scenario.sonar.bearings_deg, scenario.sonar.range, scenario.sonar.noise_std)
            .with_beam(scenario.sonar.beam_deg, world.grid.resolution(), r_max);
        sonar.sees_robots = scenario.sonar.sees_robots;
        let state = State {
            x: team.iter().map(|t| t.0[0]).collect(),
            y: team.iter().map(|t| t.0[1]).collect(),
            vx: vec![0.0; n],
            vy: vec![0.0; n],
            heading: specs.iter().map(|s| s.heading).collect(),
            speed: vec![0.0; n],
            omega: vec![0.0; n],
        };
        let field = Arc::new(DistanceField::new(&world.grid));
        let driver = LeaderDriver::new(leader_path(scenario, &world, team[0].0)?, scenario.leader.speed);
        Ok(Model {
            scenario: scenario.clone(),
            params,
            leader_is_body,
            radius: specs.iter().map(|s| s.body.radius).collect(),
            bodies: specs.iter().map(|s| s.body).collect(),
            navigation: navigation(scenario, &world)?,
            topology: Arc::new(topology),
            contact_reach: 2.0 * specs.iter().map(|s| s.body.radius + s.body.l).fold(0.0, f64::max),
            initial: state,
            initial_driver: driver,
            sonar,
            world,
            field,
            warnings,
        })
    }
}

impl Run {
    /// The run's start: the model's initial state, no log, no actions, the random streams
    /// of the scenario's seed.
    fn start(model: &Model) -> Self {
        let (n, seed, track) = (model.initial.x.len(), model.scenario.sim.seed, &model.scenario.tracking);
        Self {
            state: model.initial.clone(),
            driver: model.initial_driver.clone(),
            time: 0.0,
            steps: 0,
            track_log: TrackLog::new(track.log_len, track.log_spacing),
            caps: vec![None; n],
            actions: vec![[0.0; 2]; n],
            memory: super::ControlMemory { goal_distance: vec![0.0; n - 1], actions: vec![[0.0; 2]; n - 1] },
            random_rngs: streams(seed, 1, n),
            sonar_rngs: streams(seed, 2, n),
        }
    }
}

impl Scratch {
    /// Buffers sized for the model's team; nothing measured yet.
    fn new(model: &Model) -> Self {
        let n = model.initial.x.len();
        Self {
            force: vec![[0.0; 2]; n],
            hp_velocity: vec![[0.0; 2]; n],
            hp_x: model.initial.x.clone(),
            hp_y: model.initial.y.clone(),
            neighbours: Default::default(),
            mutual: Default::default(),
            bodies_grid: Default::default(),
            contacts: Default::default(),
            nearest_other_group: vec![f64::INFINITY; n],
            dropped: vec![0; n],
            repulsion: vec![[0.0; 2]; n],
            readings: vec![f64::INFINITY; n * model.sonar.len().max(1)],
            nearest: vec![f64::INFINITY; n],
            clearance: vec![f64::INFINITY; n],
            bounds: vec![0.0; n],
        }
    }
}

/// The navigation function of a `potential = "navigation"` leader link, on the world's discs.
fn navigation(scenario: &Scenario, world: &World) -> Result<Option<Arc<NavigationFunction>>, Error> {
    let link = &scenario.links.leader;
    match (link.potential, &world.sphere) {
        (PotentialKind::Navigation, Some(sphere)) => {
            Ok(Some(Arc::new(NavigationFunction::new(sphere.clone(), link.k.unwrap_or(2.0))?)))
        }
        _ => Ok(None),
    }
}

/// Margin (m) beyond the leader's radius that a planned path keeps from obstacles.
pub const PLAN_MARGIN: f64 = 0.25;

/// The leader's waypoints: the scenario's, or planned on the grid to the goal's centre.
fn leader_path(scenario: &Scenario, world: &World, start: [f64; 2]) -> Result<Vec<[f64; 2]>, Error> {
    match (scenario.leader.plan, &scenario.goal) {
        (true, Some(goal)) => {
            plan_path(&world.grid, start, goal.center, scenario.robots.radius + PLAN_MARGIN).map_err(|e| {
                ScenarioError::Invalid {
                    file: scenario.source.clone(),
                    key: "leader.plan".into(),
                    message: e.to_string(),
                }
                .into()
            })
        }
        _ => Ok(scenario.leader.path.clone()),
    }
}

/// Loads the world a scenario names.
pub fn load_world(scenario: &Scenario) -> Result<World, WorldError> {
    let w = &scenario.world;
    match (&w.map, w.boundary) {
        (Some(map), _) => {
            let path = scenario.base_dir.join(map);
            let palette = Palette { tolerance: w.palette_tolerance, threshold: w.threshold };
            World::load_with(&path, w.resolution, w.unknown == UnknownPolicy::Obstacle, &palette).map_err(|e| match e {
                WorldError::Io { path: p, source } if p == path => WorldError::Named {
                    key: "world.map",
                    given: map.display().to_string(),
                    path: std::path::absolute(&path).unwrap_or(path),
                    source,
                },
                e => e,
            })
        }
        (None, Some(b)) => {
            let disc = |d: &crate::scenario::DiscConfig| Disc { center: d.center, radius: d.radius };
            let sphere = SphereWorld::new(disc(&b), scenario.obstacles.disc.iter().map(disc).collect())?;
            Ok(World::sphere(sphere, w.resolution))
        }
        // Validation guarantees one of the two.
        (None, None) => Err(WorldError::Geometry("[world] needs `map` or `boundary`".into())),
    }
}

/// One independent PCG stream per robot: robot i's draws do not depend on any other
/// robot, on the thread that makes them, or on which other features are on (`salt`).
fn streams(seed: u64, salt: u64, n: usize) -> Vec<Pcg64> {
    let state = (u128::from(splitmix(seed ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15))) << 64)
        | u128::from(splitmix(seed.wrapping_add(salt)));
    (0..n).map(|i| Pcg64::new(state, i as u128)).collect()
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
