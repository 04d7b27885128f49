//! Run metrics (docs/ARCHITECTURE.md): the same names everywhere (CLI JSON, sweep CSV, Python).

use serde::Serialize;

/// Extra distance (m) a contact must open up by before it ends (hysteresis).
pub const CONTACT_HYSTERESIS: f64 = 0.01;

/// Gap (m) within which two bodies, or a body and an obstacle, touch: a micrometre, so that
/// bodies the contact model holds exactly apart (up to rounding) are counted as touching.
pub const CONTACT_SLACK: f64 = 1e-6;

/// One metric value: counts stay integers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MetricValue {
    /// A count.
    Int(u64),
    /// A measure.
    Float(f64),
}

/// The metrics of a run so far.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Bodies simulated: followers, and the leader when it is a robot.
    pub n_robots: u64,
    /// Followers.
    pub n_followers: u64,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// Wall-clock time spent stepping (s).
    pub wall_time_s: f64,
    /// Smallest centre distance between two bodies over the run (m); absent with < 2 bodies.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_pair_distance_m: Option<f64>,
    /// Body–body contact events.
    pub collisions: u64,
    /// Smallest obstacle distance minus radius over the run (m; negative = overlap).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_obstacle_clearance_m: Option<f64>,
    /// Body–obstacle contact events.
    pub obstacle_contacts: u64,
    /// Mean |q_ij − d0| over active links at the end (m).
    pub formation_error_m: f64,
    /// Followers inside `[goal]` at the end.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arrived: Option<u64>,
    /// `arrived` over the number of followers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arrived_fraction: Option<f64>,
    /// Followers farther than `metrics.trap_distance` from the leader at the end.
    pub trapped: u64,
    /// Largest body speed over the run (m/s).
    pub max_speed_mps: f64,
    /// Root mean square of the differential robots' turn rates ω over the run (rad/s);
    /// absent without differential robots. Measures the HP oscillations of Figure 5.14.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading_rate_rms_radps: Option<f64>,
    /// Mean time (s) a follower spent tracking a logged point instead of the leader (3.3).
    pub tracking_time_s: f64,
    /// Times a follower switched between the leader and a logged point, either way.
    pub cap_switches: u64,
    /// Most vehicle links dropped at once (3.3.2), counting each robot's side.
    pub broken_links_max: u64,
    /// Smallest centre distance between bodies of different groups over the run (m; the
    /// thesis saw groups of a hierarchy come critically close, Test 6); absent with one group.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_intergroup_distance_m: Option<f64>,
}

impl Metrics {
    /// The metric names in their fixed order (the sweep CSV's columns).
    pub const NAMES: [&'static str; 19] = [
        "n_robots",
        "n_followers",
        "steps",
        "sim_time_s",
        "wall_time_s",
        "min_pair_distance_m",
        "collisions",
        "min_obstacle_clearance_m",
        "obstacle_contacts",
        "formation_error_m",
        "arrived",
        "arrived_fraction",
        "trapped",
        "max_speed_mps",
        "heading_rate_rms_radps",
        "tracking_time_s",
        "cap_switches",
        "broken_links_max",
        "min_intergroup_distance_m",
    ];

    /// `(name, value)` pairs in [`Self::NAMES`] order, leaving out absent ones.
    pub fn entries(&self) -> Vec<(&'static str, MetricValue)> {
        use MetricValue::{Float, Int};
        let all = [
            Some(Int(self.n_robots)),
            Some(Int(self.n_followers)),
            Some(Int(self.steps)),
            Some(Float(self.sim_time_s)),
            Some(Float(self.wall_time_s)),
            self.min_pair_distance_m.map(Float),
            Some(Int(self.collisions)),
            self.min_obstacle_clearance_m.map(Float),
            Some(Int(self.obstacle_contacts)),
            Some(Float(self.formation_error_m)),
            self.arrived.map(Int),
            self.arrived_fraction.map(Float),
            Some(Int(self.trapped)),
            Some(Float(self.max_speed_mps)),
            self.heading_rate_rms_radps.map(Float),
            Some(Float(self.tracking_time_s)),
            Some(Int(self.cap_switches)),
            Some(Int(self.broken_links_max)),
            self.min_intergroup_distance_m.map(Float),
        ];
        Self::NAMES.iter().zip(all).filter_map(|(n, v)| v.map(|v| (*n, v))).collect()
    }
}
