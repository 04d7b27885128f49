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
    /// How much of the followers' holonomic-point tracks is back-and-forth (Figures
    /// 5.13–5.15): `1 − L_s / L`, L the summed length of the HP tracks and L_s that of the
    /// same tracks smoothed by a first-order low-pass of time constant `metrics.oscillation_tau`
    /// ([`OscillationMeter`]). 0 for motion at constant velocity; in [0, 1]; 0 when nothing moved.
    pub oscillation_index: f64,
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
    pub const NAMES: [&'static str; 20] = [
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
        "oscillation_index",
        "tracking_time_s",
        "cap_switches",
        "broken_links_max",
        "min_intergroup_distance_m",
    ];

    /// The metrics a run may leave out: no goal, no differential robots, fewer than two
    /// bodies or none, one group. The sweep's columns and Python's rows keep them.
    pub const OPTIONAL: [&'static str; 6] = [
        "min_pair_distance_m",
        "min_obstacle_clearance_m",
        "arrived",
        "arrived_fraction",
        "heading_rate_rms_radps",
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
            Some(Float(self.oscillation_index)),
            Some(Float(self.tracking_time_s)),
            Some(Int(self.cap_switches)),
            Some(Int(self.broken_links_max)),
            self.min_intergroup_distance_m.map(Float),
        ];
        Self::NAMES.iter().zip(all).filter_map(|(n, v)| v.map(|v| (*n, v))).collect()
    }
}

/// One robot's track and its low-passed twin, the sums behind `oscillation_index`.
///
/// Each observation moves the smoothed point `s` toward the track point `p` by
/// `α = 1 − e^{−Δt/τ}` (an exact first-order filter for a track held over each step), and
/// adds both steps' lengths. The smoothed velocity is a weighted mean of past velocities with
/// weights summing to at most 1, so `L_s ≤ L`: a track at constant velocity keeps its length
/// (`L_s = L`), and a wiggle of angular frequency ω ≫ 1/τ about a straight line loses
/// its lateral part, its amplitude scaled by `1/√(1 + (ωτ)²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OscillationMeter {
    last: [f64; 2],
    smooth: [f64; 2],
    /// Length of the track so far (m).
    pub length: f64,
    /// Length of the smoothed track so far (m).
    pub smooth_length: f64,
}

impl OscillationMeter {
    /// A track starting at `p`, smoothed point included.
    pub fn new(p: [f64; 2]) -> Self {
        Self { last: p, smooth: p, length: 0.0, smooth_length: 0.0 }
    }

    /// The filter's gain for a step of `dt` with time constant `tau`.
    pub fn gain(dt: f64, tau: f64) -> f64 {
        -(-dt / tau).exp_m1()
    }

    /// Extends the track to `p` with the filter gain `alpha` ([`Self::gain`]).
    #[inline]
    pub fn observe(&mut self, p: [f64; 2], alpha: f64) {
        let step = [alpha * (p[0] - self.smooth[0]), alpha * (p[1] - self.smooth[1])];
        self.smooth = [self.smooth[0] + step[0], self.smooth[1] + step[1]];
        // √(x² + y²) rather than hypot (a libm call, 4 % of a 100 000-robot step): a step's
        // motion is at most 10⁹ m/s · dt, far from overflow.
        let length = |x: f64, y: f64| (x * x + y * y).sqrt();
        self.smooth_length += length(step[0], step[1]);
        self.length += length(p[0] - self.last[0], p[1] - self.last[1]);
        self.last = p;
    }

    /// `1 − L_s / L` of summed lengths; 0 for a track that has not moved.
    pub fn index(length: f64, smooth_length: f64) -> f64 {
        if length > 0.0 { 1.0 - smooth_length / length } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every metric serialised, by name and in order; the absent ones exactly `OPTIONAL`.
    #[test]
    fn the_table_is_the_json() {
        let all = Metrics {
            n_robots: 1,
            n_followers: 1,
            steps: 1,
            sim_time_s: 1.0,
            wall_time_s: 1.0,
            min_pair_distance_m: Some(1.0),
            collisions: 1,
            min_obstacle_clearance_m: Some(1.0),
            obstacle_contacts: 1,
            formation_error_m: 1.0,
            arrived: Some(1),
            arrived_fraction: Some(1.0),
            trapped: 1,
            max_speed_mps: 1.0,
            heading_rate_rms_radps: Some(1.0),
            oscillation_index: 1.0,
            tracking_time_s: 1.0,
            cap_switches: 1,
            broken_links_max: 1,
            min_intergroup_distance_m: Some(1.0),
        };
        let json = |m: &Metrics| -> Vec<String> {
            let v = serde_json::to_value(m).unwrap();
            v.as_object().unwrap().keys().cloned().collect()
        };
        let names: Vec<&str> = all.entries().iter().map(|(n, _)| *n).collect();
        assert_eq!(names, Metrics::NAMES);
        let mut sorted = Metrics::NAMES.map(String::from).to_vec();
        sorted.sort();
        let mut keys = json(&all);
        keys.sort();
        assert_eq!(keys, sorted, "the JSON has every name of the table, and no other");
        let none = Metrics {
            min_pair_distance_m: None,
            min_obstacle_clearance_m: None,
            arrived: None,
            arrived_fraction: None,
            heading_rate_rms_radps: None,
            min_intergroup_distance_m: None,
            ..all
        };
        let present: Vec<&str> = none.entries().iter().map(|(n, _)| *n).collect();
        let absent: Vec<&str> = Metrics::NAMES.iter().copied().filter(|n| !present.contains(n)).collect();
        assert_eq!(absent, Metrics::OPTIONAL);
        assert_eq!(json(&none).len(), Metrics::NAMES.len() - Metrics::OPTIONAL.len());
    }

    /// Runs a track sampled every `dt` for `t_end` seconds through a meter.
    fn meter(track: impl Fn(f64) -> [f64; 2], dt: f64, t_end: f64, tau: f64) -> OscillationMeter {
        let mut m = OscillationMeter::new(track(0.0));
        let alpha = OscillationMeter::gain(dt, tau);
        for k in 1..=(t_end / dt).round() as u64 {
            m.observe(track(k as f64 * dt), alpha);
        }
        m
    }

    #[test]
    fn constant_velocity_and_rest_do_not_oscillate() {
        let m = meter(|t| [1.0 + 0.8 * t, 2.0 - 0.6 * t], 0.01, 30.0, 1.0);
        assert!((m.length - 30.0).abs() < 1e-9, "{}", m.length);
        // The smoothed point starts at rest and catches up: only that transient is lost.
        assert!(OscillationMeter::index(m.length, m.smooth_length) < 1.5 / 30.0);
        let m = meter(|_| [3.0, 4.0], 0.01, 10.0, 1.0);
        assert_eq!(OscillationMeter::index(m.length, m.smooth_length), 0.0);
    }

    /// A sinusoidal wiggle y = A sin ωt on a straight run x = vt: after the transient the
    /// smoothed track is the same run with the wiggle scaled by 1/√(1 + (ωτ)²), so over whole
    /// periods L_s / L is the ratio of ∫√(v² + (A'ω cos ωt)²) dt to ∫√(v² + (Aω cos ωt)²) dt.
    #[test]
    fn a_wiggle_loses_its_lateral_part() {
        let (v, a, w, tau, dt) = (1.0, 0.3, 2.0 * std::f64::consts::PI, 1.0, 1e-3);
        let scaled = a / (1.0 + (w * tau).powi(2)).sqrt();
        let length = |amp: f64| {
            let n = 100_000;
            (0..n)
                .map(|k| (v * v + (amp * w * (k as f64 / n as f64 * 2.0 * std::f64::consts::PI).cos()).powi(2)).sqrt())
                .sum::<f64>()
                / n as f64
        };
        let expected = 1.0 - length(scaled) / length(a);
        // 10 τ of transient, then 20 whole periods measured as differences.
        let track = |t: f64| [v * t, a * (w * t).sin()];
        let (warm, full) = (meter(track, dt, 10.0, tau), meter(track, dt, 30.0, tau));
        let got = OscillationMeter::index(full.length - warm.length, full.smooth_length - warm.smooth_length);
        assert!((got - expected).abs() < 2e-3, "index {got}, analytic {expected}");
        assert!(got > 0.25, "a 0.3 m wiggle a metre should count: {got}");
        // In place (v = 0) the ratio is the amplitude ratio.
        let m = meter(|t| [0.0, a * (w * t).sin()], dt, 30.0, tau);
        let in_place = OscillationMeter::index(m.length, m.smooth_length);
        assert!((in_place - (1.0 - scaled / a)).abs() < 5e-3, "{in_place}");
    }

    #[test]
    fn the_index_is_step_size_independent() {
        let track = |t: f64| [t, 0.2 * (3.0 * t).sin()];
        let m = |dt| {
            let m = meter(track, dt, 20.0, 0.5);
            OscillationMeter::index(m.length, m.smooth_length)
        };
        assert!((m(0.01) - m(0.001)).abs() < 2e-3, "{} vs {}", m(0.01), m(0.001));
    }
}
