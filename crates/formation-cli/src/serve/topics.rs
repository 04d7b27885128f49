//! The channels the live server advertises, and their messages built from the simulation.
//!
//! The recording's topics and schemas (`formation_core::record`), built by the same
//! builders, plus two live-only topics: `/leader` (the leader's state and who drives it) and
//! `/server` (the server's pacing and load figures).

use formation_core::Simulation;
use formation_core::record::build;
use formation_core::record::message::Time;
use formation_core::record::{schema, topic};
use formation_core::render::Scene;
use serde_json::{Value, json};

use super::protocol::Channel;

/// The leader's state and driver.
pub const LEADER: &str = "/leader";
/// Server figures.
pub const SERVER: &str = "/server";

/// Channel ids (1-based: the index in [`channels`] plus one).
pub mod id {
    /// `/world`.
    pub const WORLD: u32 = 1;
    /// `/leader/path`.
    pub const LEADER_PATH: u32 = 2;
    /// `/robots`.
    pub const ROBOTS: u32 = 3;
    /// `/links`.
    pub const LINKS: u32 = 4;
    /// `/sonar`.
    pub const SONAR: u32 = 5;
    /// `/tf`.
    pub const TF: u32 = 6;
    /// `/metrics`.
    pub const METRICS: u32 = 7;
    /// `/leader`.
    pub const LEADER: u32 = 8;
    /// `/server`.
    pub const SERVER: u32 = 9;
    /// How many channels there are.
    pub const COUNT: usize = 9;
}

fn time() -> Value {
    json!({ "type": "object", "title": "time",
        "properties": { "sec": { "type": "integer", "minimum": 0 }, "nsec": { "type": "integer", "minimum": 0 } } })
}

fn xy() -> Value {
    json!({ "type": "object", "properties": { "x": { "type": "number" }, "y": { "type": "number" } } })
}

/// `formation.Leader`.
fn leader_schema() -> Value {
    json!({
        "title": "formation.Leader",
        "description": "The leader's state, and what drives it: the scenario's path or the live operator",
        "type": "object",
        "properties": {
            "timestamp": time(),
            "position": xy(),
            "velocity": xy(),
            "command": xy(),
            "driver": { "type": "string", "enum": ["path", "operator", "stopped"] },
            "operator_connected": { "type": "boolean" },
        },
    })
}

/// `formation.Server`.
fn server_schema() -> Value {
    let number = json!({ "type": "number" });
    json!({
        "title": "formation.Server",
        "description": "Live server figures: pacing against the wall clock, clients, dropped frames",
        "type": "object",
        "properties": {
            "timestamp": time(),
            "wall_time_unix_ns": { "type": "integer", "minimum": 0 },
            "steps": { "type": "integer", "minimum": 0 },
            "sim_time_s": number,
            "speed": number,
            "step_rate_hz": number,
            "realtime_factor": number,
            "clients": { "type": "integer", "minimum": 0 },
            "dropped_frames": { "type": "integer", "minimum": 0 },
            "refused_commands": { "type": "integer", "minimum": 0 },
        },
    })
}

/// Every channel, in id order.
pub fn channels() -> Vec<Channel> {
    let scene = schema::scene_update();
    let list: [(&str, &str, Value); id::COUNT] = [
        (topic::WORLD, "foxglove.Grid", schema::grid()),
        (topic::LEADER_PATH, "foxglove.SceneUpdate", scene.clone()),
        (topic::ROBOTS, "foxglove.SceneUpdate", scene.clone()),
        (topic::LINKS, "foxglove.SceneUpdate", scene.clone()),
        (topic::SONAR, "foxglove.SceneUpdate", scene),
        (topic::TF, "foxglove.FrameTransforms", schema::frame_transforms()),
        (topic::METRICS, "formation.Metrics", schema::metrics()),
        (LEADER, "formation.Leader", leader_schema()),
        (SERVER, "formation.Server", server_schema()),
    ];
    list.into_iter()
        .enumerate()
        .map(|(k, (topic, name, schema))| Channel {
            id: k as u32 + 1,
            topic: topic.into(),
            encoding: "json".into(),
            schema_name: name.into(),
            schema: schema.to_string(),
            schema_encoding: "jsonschema".into(),
        })
        .collect()
}

/// Simulated time (s) as log time (ns).
pub fn nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 { (t * 1e9).round() as u64 } else { 0 }
}

fn bytes<T: serde::Serialize>(msg: &T) -> Vec<u8> {
    // Plain data with string keys: serialisation cannot fail.
    serde_json::to_vec(msg).unwrap_or_default()
}

/// `/world`, once.
pub fn world(sim: &Simulation) -> Vec<u8> {
    bytes(&build::world_grid(sim, Time::from_ns(nanos(sim.time()))))
}

/// What drives the leader, for `/leader`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// The operator's command (m/s), while it applies.
    pub command: Option<[f64; 2]>,
    /// Whether the leader was stopped by the operator's silence or departure.
    pub stopped: bool,
    /// Whether a client holds control.
    pub operator_connected: bool,
}

/// The per-state messages, for the channels `wanted` says someone subscribes to (indexed by
/// id − 1). `/leader/path` is not among them: [`leader_path`] sends it when it changes.
pub fn state(sim: &Simulation, drive: Drive, wanted: &[bool; id::COUNT]) -> Vec<(u32, Vec<u8>)> {
    let t = Time::from_ns(nanos(sim.time()));
    let want = |c: u32| wanted[c as usize - 1];
    let mut out = Vec::new();
    if want(id::ROBOTS) || want(id::LINKS) || want(id::SONAR) || want(id::TF) {
        let scene = Scene::from_simulation(sim);
        if want(id::ROBOTS) {
            out.push((id::ROBOTS, bytes(&build::robots(&scene, t))));
        }
        if want(id::LINKS) {
            out.push((id::LINKS, bytes(&build::links(&scene, t))));
        }
        if want(id::SONAR) {
            out.push((id::SONAR, bytes(&build::sonar(&scene, t))));
        }
        if want(id::TF) {
            out.push((id::TF, bytes(&build::transforms(&scene, t))));
        }
    }
    if want(id::METRICS) {
        out.push((id::METRICS, bytes(&build::metrics(sim, t))));
    }
    if want(id::LEADER) {
        let [px, py] = sim.leader_position();
        let [vx, vy] = sim.leader_velocity();
        let [cx, cy] = drive.command.unwrap_or([0.0, 0.0]);
        let driver = match (drive.command, drive.stopped) {
            (Some(_), _) => "operator",
            (None, true) => "stopped",
            (None, false) => "path",
        };
        let msg = json!({
            "timestamp": { "sec": t.sec, "nsec": t.nsec },
            "position": { "x": px, "y": py },
            "velocity": { "x": vx, "y": vy },
            "command": { "x": cx, "y": cy },
            "driver": driver,
            "operator_connected": drive.operator_connected,
        });
        out.push((id::LEADER, bytes(&msg)));
    }
    out
}

/// `/leader/path` (sent at the start and whenever the path or the next waypoint changes).
pub fn leader_path(sim: &Simulation) -> Vec<u8> {
    let scene = Scene::from_simulation(sim);
    bytes(&build::leader_path(&scene, Time::from_ns(nanos(sim.time()))))
}

/// `/server`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ServerFigures {
    /// Wall clock, Unix time (ns), when the message was built.
    pub wall_time_unix_ns: u64,
    /// Target sim seconds per wall second.
    pub speed: f64,
    /// Steps a wall second over the last second.
    pub step_rate_hz: f64,
    /// Sim seconds a wall second over the last second.
    pub realtime_factor: f64,
    /// Connected WebSocket clients.
    pub clients: usize,
    /// Frames dropped for clients that read too slowly.
    pub dropped_frames: u64,
    /// Operator commands refused.
    pub refused_commands: u64,
}

/// `/server`.
pub fn server(sim: &Simulation, f: &ServerFigures) -> Vec<u8> {
    let t = Time::from_ns(nanos(sim.time()));
    bytes(&json!({
        "timestamp": { "sec": t.sec, "nsec": t.nsec },
        "wall_time_unix_ns": f.wall_time_unix_ns,
        "steps": sim.steps_taken(),
        "sim_time_s": sim.time(),
        "speed": f.speed,
        "step_rate_hz": f.step_rate_hz,
        "realtime_factor": f.realtime_factor,
        "clients": f.clients,
        "dropped_frames": f.dropped_frames,
        "refused_commands": f.refused_commands,
    }))
}
