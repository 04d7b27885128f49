//! The scenario file (docs/ARCHITECTURE.md): one TOML file, every default the thesis' Test 8 value.
//!
//! `*Config` structs mirror the file's tables one to one. Unknown keys are errors;
//! [`Scenario::validate`] rejects impossible values naming the dotted key. The keys are
//! documented for users in `worlds/README.md`.

mod arrays;
mod load;
mod validate;

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::potential::{Bump, LinkParams, PotentialKind};

pub use crate::vehicle::RobotKind;
pub use crate::world::placement::Layout;
pub use load::apply_override;

/// A whole scenario. Only `[world]` is required.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The map.
    pub world: WorldConfig,
    /// Robot bodies.
    #[serde(default)]
    pub robots: RobotsConfig,
    /// The leader and how it moves.
    #[serde(default)]
    pub leader: LeaderConfig,
    /// Interaction potentials.
    #[serde(default)]
    pub links: LinksConfig,
    /// The obstacle detection layer.
    #[serde(default)]
    pub sonar: SonarConfig,
    /// Obstacle repulsion.
    #[serde(default)]
    pub obstacles: ObstaclesConfig,
    /// Random forces (Test 5).
    #[serde(default)]
    pub random: RandomConfig,
    /// Leader track log and clearance (3.3).
    #[serde(default)]
    pub tracking: TrackingConfig,
    /// Integration and control constants.
    #[serde(default)]
    pub sim: SimConfig,
    /// Formations of a hierarchy (2.5, Test 6) beyond the map's colour groups.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub groups: Vec<GroupConfig>,
    /// Team placement for maps without coloured pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub team: Option<TeamConfig>,
    /// Where the team should end up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<GoalConfig>,
    /// Metric settings.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// The contact model.
    #[serde(default)]
    pub physics: PhysicsConfig,
    /// Who decides the followers' control (the law, actions, or both).
    #[serde(default)]
    pub control: crate::control::ControlConfig,
    /// What a follower observes.
    #[serde(default)]
    pub observation: crate::control::ObservationConfig,
    /// The reward's weights.
    #[serde(default)]
    pub reward: crate::control::RewardConfig,
    /// Folder that relative paths are resolved against (the scenario file's).
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// Name of the source, for error messages (`<string>` when given as text).
    #[serde(skip)]
    pub source: String,
}

/// `[world]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldConfig {
    /// The map, relative to the scenario file: a palette bitmap (`.png`, `.bmp`, `.ppm`), a
    /// ROS map_server YAML, or a Moving AI `.map`. Absent for a sphere world.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<PathBuf>,
    /// A sphere world's boundary disc (Appendix A), in place of `map`; its obstacles are the
    /// `[[obstacles.disc]]` tables, and `resolution` is the grid the sonar sees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary: Option<DiscConfig>,
    /// Metres per pixel of a bitmap.
    #[serde(default = "defaults::resolution")]
    pub resolution: f64,
    /// What unknown cells of ROS and Moving AI maps become.
    #[serde(default)]
    pub unknown: UnknownPolicy,
    /// Bitmaps: the largest per-channel difference from a palette colour that matches it.
    #[serde(default = "defaults::palette_tolerance")]
    pub palette_tolerance: u8,
    /// Bitmaps: pixels matching no palette colour are obstacles below this luminance
    /// (0–255) and free at or above it; absent: such a pixel is an error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threshold: Option<u8>,
}

/// A disc: a sphere world's boundary or one of its obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiscConfig {
    /// Centre (m).
    #[serde(deserialize_with = "arrays::exact")]
    pub center: [f64; 2],
    /// Radius (m).
    pub radius: f64,
}

/// `[world] unknown`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum UnknownPolicy {
    /// Unknown cells are obstacles.
    #[default]
    Obstacle,
    /// Unknown cells are free.
    Free,
}

/// `[robots]`: the bodies of the leader robot and the followers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotsConfig {
    /// Holonomic or differential.
    pub kind: RobotKind,
    /// Body radius R (m).
    pub radius: f64,
    /// Differential: L = alpha · R (2.23), α ∈ (0, 1].
    pub alpha: f64,
    /// Mass (kg); holonomic robots are unit-mass double integrators whatever this says.
    pub mass: f64,
    /// Moment of inertia J (kg m²), differential robots.
    pub inertia: f64,
    /// Initial heading (rad) of robots placed from a map.
    pub heading: f64,
    /// Differential: damping (1/s) of the HP's lateral velocity, the fix for the HP
    /// oscillations of thesis Figures 5.13–5.14; 0 = the thesis' control law.
    pub lateral_damping: f64,
    /// Differential: |v| limit (m/s); 0 = none.
    pub speed_limit: f64,
    /// Differential: |ω| limit (rad/s); 0 = none.
    pub turn_rate_limit: f64,
    /// Differential: wheel base (m) for `wheel_speed_limit`; 0 = none.
    pub wheel_base: f64,
    /// Differential: wheel rim speed limit (m/s); 0 = none.
    pub wheel_speed_limit: f64,
    /// Overrides per map colour (`red`, `green`, `blue`, `yellow`, `cyan`, `magenta`, `orange`).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub groups: BTreeMap<String, RobotOverride>,
    /// Overrides per robot (`robot` = row in `positions`, the leader robot being 0).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<RobotOverride>,
}

impl Scenario {
    /// Whether `sim.seed` can change a run: random forces (Test 5), sonar noise, or a
    /// randomly placed team. Without any of them every seed gives the same bits.
    pub fn uses_seed(&self) -> bool {
        let random_team = self.team.as_ref().is_some_and(|t| {
            t.layout == crate::world::placement::Layout::Random && matches!(t.followers, Followers::Count(n) if n > 0)
        });
        self.random.min != self.random.max || self.sonar.noise_std > 0.0 || random_team
    }

    /// Whether setting the dotted `key` can make [`Self::uses_seed`] true: the random forces,
    /// the sonar noise, the team's placement.
    pub fn key_feeds_seed(key: &str) -> bool {
        ["random", "sonar.noise_std", "team"].iter().any(|t| key_under(key, t))
    }

    /// Whether the world a scenario loads depends on the dotted `key`: the `[world]` table
    /// and a sphere world's `[[obstacles.disc]]` are all the world loader (`load_world` in
    /// `sim/build.rs`) reads.
    pub fn key_changes_world(key: &str) -> bool {
        ["world", "obstacles.disc"].iter().any(|t| key_under(key, t))
    }
}

/// Whether the dotted `key` is `table` or a key inside it.
fn key_under(key: &str, table: &str) -> bool {
    key.strip_prefix(table).is_some_and(|rest| rest.is_empty() || rest.starts_with('.'))
}

impl Default for RobotsConfig {
    fn default() -> Self {
        Self {
            kind: RobotKind::Holonomic,
            radius: 0.25,
            alpha: 1.0,
            mass: 1.0,
            inertia: 0.03125,
            heading: 0.0,
            lateral_damping: 0.0,
            speed_limit: 0.0,
            turn_rate_limit: 0.0,
            wheel_base: 0.0,
            wheel_speed_limit: 0.0,
            groups: BTreeMap::new(),
            overrides: Vec::new(),
        }
    }
}

/// Body settings that a group colour or one robot overrides (every key optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RobotOverride {
    /// The robot's row (in `[[robots.overrides]]` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robot: Option<usize>,
    /// Kind.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<RobotKind>,
    /// Radius (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// α.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// Mass (kg).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Inertia (kg m²).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia: Option<f64>,
    /// Initial heading (rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    /// Lateral HP damping (1/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lateral_damping: Option<f64>,
}

/// One robot's resolved body settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotSpec {
    /// The body.
    pub body: crate::vehicle::Body,
    /// Initial heading (rad).
    pub heading: f64,
}

impl RobotsConfig {
    /// The settings of robot `row` of map colour `colour`: defaults, then the colour's
    /// group, then the robot's own overrides.
    pub fn spec(&self, colour: Option<&str>, row: usize) -> RobotSpec {
        let mut o = RobotOverride::default();
        let layers = colour
            .and_then(|c| self.groups.get(c))
            .into_iter()
            .chain(self.overrides.iter().filter(|r| r.robot == Some(row)));
        for l in layers {
            o.kind = l.kind.or(o.kind);
            o.radius = l.radius.or(o.radius);
            o.alpha = l.alpha.or(o.alpha);
            o.mass = l.mass.or(o.mass);
            o.inertia = l.inertia.or(o.inertia);
            o.heading = l.heading.or(o.heading);
            o.lateral_damping = l.lateral_damping.or(o.lateral_damping);
        }
        let kind = o.kind.unwrap_or(self.kind);
        let radius = o.radius.unwrap_or(self.radius);
        let alpha = o.alpha.unwrap_or(self.alpha);
        RobotSpec {
            body: crate::vehicle::Body {
                kind,
                radius,
                l: if kind == RobotKind::Differential { alpha * radius } else { 0.0 },
                mass: o.mass.unwrap_or(self.mass),
                inertia: o.inertia.unwrap_or(self.inertia),
                lateral_damping: o.lateral_damping.unwrap_or(self.lateral_damping),
                limits: crate::vehicle::DriveLimits {
                    speed: self.speed_limit,
                    turn_rate: self.turn_rate_limit,
                    wheel_base: self.wheel_base,
                    wheel_speed: self.wheel_speed_limit,
                },
            },
            heading: o.heading.unwrap_or(self.heading),
        }
    }
}

/// Leader kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LeaderKind {
    /// A team robot with a body, sonar and dynamics.
    #[default]
    Robot,
    /// A reference point moved kinematically: no body, no sonar.
    Virtual,
}

/// `[leader]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LeaderConfig {
    /// Robot or virtual point.
    pub kind: LeaderKind,
    /// Waypoints (m); empty: the leader stays put.
    #[serde(deserialize_with = "arrays::exact_each")]
    pub path: Vec<[f64; 2]>,
    /// Cruise speed along the path (m/s).
    pub speed: f64,
    /// Plan the path to `[goal]` on the grid.
    pub plan: bool,
}

impl Default for LeaderConfig {
    fn default() -> Self {
        Self { kind: LeaderKind::Robot, path: Vec::new(), speed: 1.0, plan: false }
    }
}

/// One link type: `[links.leader]` or `[links.vehicle]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkConfig {
    /// Profile.
    pub potential: PotentialKind,
    /// Scaling factor ξ.
    pub xi: f64,
    /// Desired distance d0 (m).
    pub d0: f64,
    /// Range d1 (m).
    pub d1: f64,
    /// Optional sin² bump (2.15), `a < b ≤ d1`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bump: Option<Bump>,
    /// Navigation-function exponent k ≥ 1 (A.4), `potential = "navigation"` only (default 2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self { potential: PotentialKind::CubicLog, xi: 0.05, d0: 6.0, d1: 100.0, bump: None, k: None }
    }
}

impl LinkConfig {
    /// The link's numbers for the force pass, with ξ multiplied by `scale`.
    pub fn params(&self, scale: f64) -> LinkParams {
        LinkParams { kind: self.potential, xi: self.xi * scale, d0: self.d0, d1: self.d1, bump: self.bump }
    }
}

/// `[links]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct LinksConfig {
    /// Multiply every ξ by 1/(N(N−1)), N the team size with the leader (Test 1 remark).
    pub scale_by_pairs: bool,
    /// Vehicle–leader link (Table 4.10); level 1 of a hierarchy.
    pub leader: LinkConfig,
    /// Vehicle–vehicle link; level 1 of a hierarchy.
    pub vehicle: LinkConfig,
    /// `[[links.levels]]`: the links of hierarchy levels 2, 3, … in order (Table 4.6).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub levels: Vec<LevelConfig>,
    /// An explicit link graph (section 6.1, Figure 6.2): pairs of robot indices (0 = the
    /// leader, followers 1…n). When given, exactly these pairs are linked.
    #[serde(skip_serializing_if = "Vec::is_empty", deserialize_with = "arrays::exact_each")]
    pub pairs: Vec<[usize; 2]>,
    /// What pairs without a link feel.
    pub unlinked: Unlinked,
}

/// One level of a hierarchy: its vehicle–leader and vehicle–vehicle links.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct LevelConfig {
    /// The link of a member to its formation's leader.
    pub leader: LinkConfig,
    /// The link between two members.
    pub vehicle: LinkConfig,
}

/// What two robots without a link feel (section 6.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Unlinked {
    /// The repulsive part of the level-1 vehicle link (the force while it pushes apart), so
    /// that they still avoid each other.
    #[default]
    Repulsive,
    /// Nothing: the robots ignore each other (the thesis' Test 6).
    None,
}

/// `[[groups]]`: one formation of a hierarchy (2.5), named by robot indices (0 = the
/// leader, followers 1…n in map or list order).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupConfig {
    /// The formation's leader: its members' leader link points at it.
    pub leader: usize,
    /// The members, linked to each other and to `leader`.
    pub members: Vec<usize>,
    /// The formation's level (1 = `[links.leader]`/`[links.vehicle]`, k ≥ 2 = `links.levels[k − 2]`).
    #[serde(default = "level_one")]
    pub level: usize,
}

fn level_one() -> usize {
    1
}

/// `[sim] neighbours`: how the pair pass finds a robot's neighbours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NeighbourSearch {
    /// The cheaper of the two by an estimate made each step from the team's spread.
    #[default]
    Auto,
    /// Every pair (O(N²)).
    AllPairs,
    /// A uniform grid of cells one cutoff wide (near O(N) with a short cutoff).
    Grid,
}

/// `[sim] kernel`: which vectors the pair pass runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PairKernel {
    /// The widest this CPU has: `avx512`, else `avx2`, else `portable`; but `portable` on a
    /// CPU that splits each 256-bit operation in two ([`splits_256_bit_vectors`]), where it
    /// measured faster than `avx2`. The same bits on every entry point and thread count of
    /// one machine, and on every machine without AVX-512.
    #[default]
    Auto,
    /// Four lanes, one correctly rounded square root and division a pair: the same bits on
    /// every machine.
    Portable,
    /// `portable`'s arithmetic, four lanes in one AVX2 register (x86-64): the same bits as
    /// `portable`, in half the instructions.
    Avx2,
    /// Eight lanes with AVX-512F (x86-64): `1/r` from `vrsqrt14pd` refined to a few ulps. The
    /// same bits on every machine that has it.
    Avx512,
}

/// Whether this CPU runs 256-bit vector operations as two 128-bit halves: AMD's Zen and
/// Zen+ (family 17h, models below 30h, such as the first EPYC and Ryzen), whose AVX2 then
/// does the work of two SSE2 registers in as many operations and more shuffles. On one
/// (2 vCPUs of an AMD EPYC, family 17h model 1), all pairs at N = 4 096 took 39.1 ms a step
/// on `avx2` against 35.9 ms on `portable` on one thread (`benches/README.md`). Read once
/// from `cpuid`.
pub fn splits_256_bit_vectors() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static SPLITS: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *SPLITS.get_or_init(|| {
            use std::arch::x86_64::__cpuid;
            let vendor = __cpuid(0);
            let amd = [vendor.ebx, vendor.edx, vendor.ecx] == [0x6874_7541, 0x6974_6e65, 0x444d_4163]; // "AuthenticAMD"
            let sig = __cpuid(1).eax;
            let (base, ext) = ((sig >> 8) & 0xf, (sig >> 20) & 0xff);
            let family = if base == 0xf { base + ext } else { base };
            let model = ((sig >> 4) & 0xf) | ((sig >> 12) & 0xf0);
            amd && family == 0x17 && model < 0x30
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl PairKernel {
    /// Every kernel this CPU can run, the widest first, `Portable` last (never `Auto`).
    pub fn available() -> Vec<PairKernel> {
        [PairKernel::Avx512, PairKernel::Avx2, PairKernel::Portable].into_iter().filter(|k| k.runs_here()).collect()
    }

    /// Whether this CPU can run the kernel (`Auto` and `Portable` always).
    pub fn runs_here(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            match self {
                PairKernel::Auto | PairKernel::Portable => true,
                PairKernel::Avx2 => is_x86_feature_detected!("avx2"),
                PairKernel::Avx512 => is_x86_feature_detected!("avx512f"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            matches!(self, PairKernel::Auto | PairKernel::Portable)
        }
    }

    /// The kernel that runs: `Auto` resolved as its doc says; any other itself.
    pub fn resolved(self) -> PairKernel {
        match self {
            PairKernel::Auto if PairKernel::Avx512.runs_here() => PairKernel::Avx512,
            PairKernel::Auto if PairKernel::Avx2.runs_here() && !splits_256_bit_vectors() => PairKernel::Avx2,
            PairKernel::Auto => PairKernel::Portable,
            k => k,
        }
    }

    /// The kernel's name, as `sim.kernel` spells it.
    pub fn name(self) -> &'static str {
        match self {
            PairKernel::Auto => "auto",
            PairKernel::Portable => "portable",
            PairKernel::Avx2 => "avx2",
            PairKernel::Avx512 => "avx512",
        }
    }
}

/// `[sonar]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SonarConfig {
    /// Bearings (degrees): world-fixed for holonomic robots, relative to the heading for
    /// differential ones.
    pub bearings_deg: Vec<f64>,
    /// Range (m) from the robot's boundary.
    pub range: f64,
    /// Standard deviation (m) of Gaussian range noise; 0 = exact.
    pub noise_std: f64,
    /// Whether the rays stop at teammates' bodies too (a real ring sees them; the thesis'
    /// sensing layer sees the map only).
    pub sees_robots: bool,
    /// Each bearing's beam width (degrees): its reading is the nearest echo inside the cone
    /// (real sonars have 15–30°); 0 = one ray a bearing.
    pub beam_deg: f64,
}

impl Default for SonarConfig {
    fn default() -> Self {
        Self {
            bearings_deg: vec![-135.0, -90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0],
            range: 4.0,
            noise_std: 0.0,
            sees_robots: false,
            beam_deg: 0.0,
        }
    }
}

/// `[obstacles]`: repulsion parameters (Table 4.9).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstaclesConfig {
    /// Followers' η.
    pub eta: f64,
    /// Followers' d_l (m).
    pub dl: f64,
    /// Leader's η.
    pub leader_eta: f64,
    /// Leader's d_l (m).
    pub leader_dl: f64,
    /// Disc obstacles of a sphere world (`[[obstacles.disc]]`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub disc: Vec<DiscConfig>,
}

impl Default for ObstaclesConfig {
    fn default() -> Self {
        Self { eta: 40.0, dl: 2.0, leader_eta: 100.0, leader_dl: 4.0, disc: Vec::new() }
    }
}

/// `[random]`: uniform force per component in `[min, max]` N, off when equal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RandomConfig {
    /// Lower bound (N).
    pub min: f64,
    /// Upper bound (N).
    pub max: f64,
}

/// `[tracking] mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TrackingMode {
    /// No track log.
    #[default]
    Off,
    /// Algorithm 1.
    V1,
    /// Algorithm 4.
    V2,
    /// Line of sight on the grid.
    Los,
}

/// What v1 and v2 do when no point of the log, the leader's position included, has clearance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TrackingFallback {
    /// Algorithms 1 and 4 as written: the search ends at the oldest point without
    /// `modifySimulationParameters`, so the follower is drawn to that point by the leader
    /// link's own d0 and ξ.
    #[default]
    Thesis,
    /// Track the oldest point as a clear CAP would be tracked (d0 = 0, ξ × `gain`): the first
    /// version's reading, kept for comparison.
    TrackOldest,
}

/// `[tracking]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingConfig {
    /// Mode.
    pub mode: TrackingMode,
    /// Positions kept in Q_LOG.
    pub log_len: usize,
    /// Metres between samples; 0 = one a step.
    pub log_spacing: f64,
    /// ξ_max of (3.5), v1 and los.
    pub xi_max: f64,
    /// ξ_max1 of Algorithm 4 (v2): the clearance condition while rolling up the log toward
    /// the leader, as the pseudo-code uses it (the prose beside it pairs the two the other
    /// way round; the pseudo-code is followed).
    pub xi_max1: f64,
    /// ξ_max2 of Algorithm 4 (v2): the condition while rolling back down to a point that
    /// verifies it.
    pub xi_max2: f64,
    /// Leader-link gain factor while tracking a logged point.
    pub gain: f64,
    /// v1, v2: the attraction when no logged point has clearance.
    pub fallback: TrackingFallback,
    /// los: the followers' obstacle repulsion (3.3) also pushes from teammates' bodies.
    pub teammate_repulsion: bool,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            mode: TrackingMode::Off,
            log_len: 2000,
            log_spacing: 0.0,
            xi_max: -0.8,
            xi_max1: -0.8,
            xi_max2: -0.4,
            gain: 5.0,
            fallback: TrackingFallback::Thesis,
            teammate_repulsion: true,
        }
    }
}

/// `[sim]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Time step (s).
    pub dt: f64,
    /// Steps of a run.
    pub steps: u64,
    /// Seed of every random stream.
    pub seed: u64,
    /// Damping κ (2.11).
    pub kappa: f64,
    /// Control force saturation (N); 0 = none.
    pub f_max: f64,
    /// Speed saturation (m/s); 0 = none.
    pub v_max: f64,
    /// End the run once every follower is inside `[goal]`.
    pub stop_when_arrived: bool,
    /// How the pair pass finds neighbours.
    pub neighbours: NeighbourSearch,
    /// Which vectors the pair pass runs on.
    pub kernel: PairKernel,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt: 0.01,
            steps: 6000,
            seed: 1,
            kappa: 2.0,
            f_max: 40.0,
            v_max: 6.0,
            stop_when_arrived: false,
            neighbours: NeighbourSearch::Auto,
            kernel: PairKernel::Auto,
        }
    }
}

/// `[team] followers`: a count to place, or explicit positions.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Followers {
    /// How many to place by `layout`.
    Count(usize),
    /// Where (m).
    List(Vec<[f64; 2]>),
}

/// By hand rather than `untagged`, so that a wrong value says what is expected.
impl<'de> Deserialize<'de> for Followers {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Followers;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a count of followers (an integer ≥ 0) or a list of [x, y] positions")
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Followers, E> {
                usize::try_from(v).map(Followers::Count).map_err(|_| E::custom(format!("{v} followers is too many")))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Followers, E> {
                u64::try_from(v)
                    .map_err(|_| E::custom(format!("a count of followers must be ≥ 0, got {v}")))
                    .and_then(|v| self.visit_u64(v))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<Followers, A::Error> {
                arrays::exact_each(serde::de::value::SeqAccessDeserializer::new(seq)).map(Followers::List)
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// `[team]`: overrides the map's coloured pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamConfig {
    /// The leader's start (m).
    #[serde(deserialize_with = "arrays::exact")]
    pub leader: [f64; 2],
    /// Followers.
    pub followers: Followers,
    /// Placement pattern for a count.
    #[serde(default)]
    pub layout: Layout,
    /// Lattice pitch (m).
    #[serde(default = "defaults::spacing")]
    pub spacing: f64,
}

/// `[goal]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalConfig {
    /// Centre (m).
    #[serde(deserialize_with = "arrays::exact")]
    pub center: [f64; 2],
    /// Radius (m).
    pub radius: f64,
}

/// `[physics] contacts`: what happens when bodies meet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ContactModel {
    /// Bodies cannot pass through obstacles or each other: after every step overlaps are
    /// projected out and the approaching normal velocity removed (inelastic).
    #[default]
    Resolve,
    /// The thesis' idealisation: bodies pass through everything; contacts are only counted.
    None,
}

/// `[physics]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// The contact model.
    pub contacts: ContactModel,
}

/// `[metrics]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// A follower farther than this from the leader at the end is trapped (m).
    pub trap_distance: f64,
    /// Time constant (s) of the low-pass behind `oscillation_index`.
    pub oscillation_tau: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self { trap_distance: 20.0, oscillation_tau: 1.0 }
    }
}

mod defaults {
    pub fn resolution() -> f64 {
        0.1
    }
    pub fn palette_tolerance() -> u8 {
        crate::world::bitmap::TOLERANCE
    }
    pub fn spacing() -> f64 {
        3.0
    }
}
