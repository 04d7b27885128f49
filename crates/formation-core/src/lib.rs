//! formation-core: multi-robot formation control with artificial potential fields, after
//! the thesis *Non-Holonomic Robot Formations with Obstacle Compliant Geometry*.
//!
//! Load a [`Scenario`], build a [`Simulation`], [`Simulation::step`] it, read
//! [`Simulation::metrics`]. Validation happens when a scenario is loaded; stepping cannot
//! fail.
#![warn(missing_docs)]

pub mod control;
pub mod error;
mod input;
pub mod leader;
pub mod metrics;
pub mod navigation;
pub mod potential;
pub mod record;
pub mod render;
pub mod scenario;
pub mod sim;
pub mod sonar;
pub mod topology;
pub mod tracking;
pub mod vehicle;
pub mod world;

pub use error::{Error, ScenarioError, WorldError};
pub use metrics::{MetricValue, Metrics};
pub use scenario::Scenario;
pub use sim::Simulation;

/// Loads a scenario file with `KEY=VALUE` overrides and builds its simulation.
pub fn load(path: &std::path::Path, overrides: &[(String, String)]) -> Result<Simulation, Error> {
    let scenario = Scenario::from_file(path, overrides)?;
    Simulation::new(&scenario)
}
