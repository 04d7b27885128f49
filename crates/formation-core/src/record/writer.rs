//! [`Recorder`]: writes a run as an MCAP file, atomically.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use serde::Serialize;

use super::error::RecordError;
use super::message::{
    Color, CylinderPrimitive, FrameTransform, FrameTransforms, Grid, KeyValuePair, LINE_LIST, LINE_STRIP,
    LinePrimitive, PackedElementField, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Time, UINT8,
    Vector2, Vector3,
};
use super::{FRAME, METADATA, schema, topic};
use crate::Simulation;
use crate::metrics::MetricValue;
use crate::render::palette as pal;
use crate::render::{LinkKind, Scene};

/// zstd level of the chunks: fixed, so that a run records the same bytes every time.
const ZSTD_LEVEL: u32 = 3;
/// Height (m) of the cylinders drawn for robots.
const ROBOT_HEIGHT: f64 = 0.3;
/// Diameter (m) of the sphere marking a virtual leader.
const VIRTUAL_LEADER_SIZE: f64 = 0.3;

/// Channel ids of the topics.
#[derive(Debug, Clone, Copy)]
struct Channels {
    world: u16,
    robots: u16,
    links: u16,
    sonar: u16,
    path: u16,
    tf: u16,
    metrics: u16,
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordSummary {
    /// The file written.
    pub path: PathBuf,
    /// States recorded (one message on each per-state topic each).
    pub states: u64,
    /// Messages on every topic together.
    pub messages: u64,
}

/// Writes a run to an MCAP file that Foxglove opens: the world once, then the state each
/// time [`Recorder::record`] is called, with log time = simulated time.
///
/// The file is written to a temporary sibling and renamed into place by
/// [`Recorder::finish`]. Dropping a recorder finishes it too (errors are then lost), so a
/// run ended by an error or Ctrl-C still leaves a complete, indexed file; only a process
/// killed outright leaves the temporary sibling behind instead.
pub struct Recorder {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: Channels,
    sequence: u32,
    last_step: Option<u64>,
    last_path: Option<(Vec<[f64; 2]>, usize)>,
    states: u64,
    messages: u64,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .field("states", &self.states)
            .field("messages", &self.messages)
            .field("open", &self.writer.is_some())
            .finish()
    }
}

/// The temporary sibling of `path` that a recording is written to.
fn temporary(path: &Path) -> Result<PathBuf, RecordError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| RecordError::Io {
        path: path.into(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"),
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    Ok(path.with_file_name(format!(".{}.partial-{}-{n}", name.to_string_lossy(), std::process::id())))
}

/// Simulated time (s) as log time (ns).
fn nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 { (t * 1e9).round() as u64 } else { 0 }
}

impl Recorder {
    /// Starts a recording of `sim` at `path`: writes the metadata, the channels and the
    /// world. Call [`Self::record`] for every state to keep, then [`Self::finish`].
    pub fn create(path: &Path, sim: &Simulation) -> Result<Self, RecordError> {
        let tmp = temporary(path)?;
        let file = File::create(&tmp).map_err(|source| RecordError::Io { path: tmp.clone(), source })?;
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(0)
            .profile("");
        let writer = match options.create(BufWriter::new(file)) {
            Ok(w) => w,
            Err(source) => {
                let _ = std::fs::remove_file(&tmp);
                return Err(RecordError::Mcap { path: path.into(), source });
            }
        };
        let mut recorder = Self {
            path: path.into(),
            tmp,
            writer: Some(writer),
            channels: Channels { world: 0, robots: 0, links: 0, sonar: 0, path: 0, tf: 0, metrics: 0 },
            sequence: 0,
            last_step: None,
            last_path: None,
            states: 0,
            messages: 0,
        };
        if let Err(e) = recorder.start(sim) {
            recorder.discard();
            return Err(e);
        }
        Ok(recorder)
    }

    /// Abandons the file: nothing is left at the path or beside it.
    fn discard(&mut self) {
        drop(self.writer.take());
        let _ = std::fs::remove_file(&self.tmp);
    }

    fn mcap(&self, source: mcap::McapError) -> RecordError {
        RecordError::Mcap { path: self.path.clone(), source }
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>, RecordError> {
        let path = self.path.clone();
        self.writer.as_mut().ok_or_else(|| RecordError::Format { path, message: "the recording is finished".into() })
    }

    fn start(&mut self, sim: &Simulation) -> Result<(), RecordError> {
        let scenario = sim.scenario();
        let mut meta = BTreeMap::new();
        meta.insert("scenario".to_string(), scenario.to_toml());
        meta.insert("seed".to_string(), scenario.sim.seed.to_string());
        meta.insert("dt".to_string(), scenario.sim.dt.to_string());
        meta.insert("version".to_string(), env!("CARGO_PKG_VERSION").to_string());
        // The recording format's key (docs/recordings.md) predates the method's name.
        meta.insert("n_bodies".to_string(), sim.n_robots().to_string());
        meta.insert("n_followers".to_string(), sim.n_followers().to_string());
        meta.insert("leader".to_string(), if sim.leader_is_body() { "robot" } else { "virtual" }.to_string());
        meta.insert("frame".to_string(), FRAME.to_string());
        let team = super::reader::Team::of(sim);
        meta.insert("team".to_string(), serde_json::to_string(&team).unwrap_or_default());
        let schemas = [
            ("foxglove.Grid", schema::grid()),
            ("foxglove.SceneUpdate", schema::scene_update()),
            ("foxglove.FrameTransforms", schema::frame_transforms()),
            ("formation.Metrics", schema::metrics()),
        ];
        let w = self.writer()?;
        let mut ids = [0u16; 4];
        let mut result = Ok(());
        for (slot, (name, s)) in ids.iter_mut().zip(&schemas) {
            match w.add_schema(name, "jsonschema", s.to_string().as_bytes()) {
                Ok(id) => *slot = id,
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        let [grid, scene, tf, metrics] = ids;
        let none = BTreeMap::new();
        let channels = result.and_then(|()| {
            w.write_metadata(&mcap::records::Metadata { name: METADATA.into(), metadata: meta })?;
            Ok(Channels {
                world: w.add_channel(grid, topic::WORLD, "json", &none)?,
                robots: w.add_channel(scene, topic::ROBOTS, "json", &none)?,
                links: w.add_channel(scene, topic::LINKS, "json", &none)?,
                sonar: w.add_channel(scene, topic::SONAR, "json", &none)?,
                path: w.add_channel(scene, topic::LEADER_PATH, "json", &none)?,
                tf: w.add_channel(tf, topic::TF, "json", &none)?,
                metrics: w.add_channel(metrics, topic::METRICS, "json", &none)?,
            })
        });
        self.channels = channels.map_err(|e| self.mcap(e))?;
        let t = nanos(sim.time());
        let grid = world_grid(sim, Time::from_ns(t));
        self.write(self.channels.world, t, &grid)
    }

    fn write<T: Serialize>(&mut self, channel: u16, log_time: u64, msg: &T) -> Result<(), RecordError> {
        // Plain data with string keys: serialisation cannot fail.
        let data = serde_json::to_vec(msg).unwrap_or_default();
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let w = self.writer()?;
        w.write_to_known_channel(&header, &data).map_err(|e| self.mcap(e))?;
        self.messages += 1;
        Ok(())
    }

    /// Records the simulation's current state: robots, links, sonar rays, frames, metrics,
    /// and the leader's path when it changed. A second call at the same step is ignored.
    pub fn record(&mut self, sim: &Simulation) -> Result<(), RecordError> {
        if self.last_step == Some(sim.steps_taken()) {
            return Ok(());
        }
        let t = nanos(sim.time());
        let stamp = Time::from_ns(t);
        let scene = Scene::from_simulation(sim);
        let driver = sim.driver();
        let path_key = (driver.path().to_vec(), driver.next_waypoint());
        if self.last_path.as_ref() != Some(&path_key) {
            self.write(self.channels.path, t, &leader_path(&scene, stamp))?;
            self.last_path = Some(path_key);
        }
        self.write(self.channels.robots, t, &robots(&scene, stamp))?;
        self.write(self.channels.links, t, &links(&scene, stamp))?;
        self.write(self.channels.sonar, t, &sonar(&scene, stamp))?;
        self.write(self.channels.tf, t, &transforms(&scene, stamp))?;
        self.write(self.channels.metrics, t, &metrics(sim, stamp))?;
        self.last_step = Some(sim.steps_taken());
        self.states += 1;
        Ok(())
    }

    /// States recorded so far.
    pub fn states(&self) -> u64 {
        self.states
    }

    /// Writes the summary and index, and moves the file into place.
    pub fn finish(mut self) -> Result<RecordSummary, RecordError> {
        self.close()?;
        Ok(RecordSummary { path: self.path.clone(), states: self.states, messages: self.messages })
    }

    fn close(&mut self) -> Result<(), RecordError> {
        let Some(mut w) = self.writer.take() else { return Ok(()) };
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| RecordError::Io { path, source }
        };
        let result = w
            .finish()
            .map_err(|e| self.mcap(e))
            .and_then(|_| w.into_inner().into_inner().map_err(|e| io(&self.tmp)(e.into_error())))
            .and_then(|file| file.sync_all().map_err(io(&self.tmp)))
            .and_then(|()| std::fs::rename(&self.tmp, &self.path).map_err(io(&self.path)));
        if result.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        result
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.close();
    }
}

fn update(entities: Vec<SceneEntity>) -> SceneUpdate {
    SceneUpdate { deletions: Vec::new(), entities }
}

fn line(kind: u8, points: &[[f64; 2]], z: f64, px: f64, colour: [u8; 3]) -> LinePrimitive {
    LinePrimitive {
        kind,
        pose: Pose::default(),
        thickness: px,
        scale_invariant: true,
        points: points.iter().map(|&p| Vector3::at(p, z)).collect(),
        color: Color::rgb(colour),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn cylinder(center: [f64; 2], radius: f64, heading: f64, colour: [u8; 3]) -> CylinderPrimitive {
    CylinderPrimitive {
        pose: Pose { position: Vector3::at(center, 0.5 * ROBOT_HEIGHT), orientation: Quaternion::yaw(heading) },
        size: Vector3 { x: 2.0 * radius, y: 2.0 * radius, z: ROBOT_HEIGHT },
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Color::rgb(colour),
    }
}

fn role(value: &str) -> Vec<KeyValuePair> {
    vec![KeyValuePair { key: "role".into(), value: value.into() }]
}

/// `/leader/path`: the leader's remaining path as a line strip.
pub fn leader_path(scene: &Scene, t: Time) -> SceneUpdate {
    let mut e = SceneEntity::new("leader/path", t);
    e.lines.push(line(LINE_STRIP, &scene.leader_path, 0.02, 2.0, pal::PATH));
    update(vec![e])
}

/// The entity of each link kind on `/links`, with its height and colour.
pub const LINK_ENTITIES: [(&str, LinkKind, f64, [u8; 3]); 4] = [
    ("links/leader", LinkKind::Leader, 0.11, pal::LEADER_LINK),
    ("links/tracking", LinkKind::Tracking, 0.12, pal::TRACKING_LINK),
    ("links/vehicle", LinkKind::Vehicle, 0.1, pal::LINK),
    ("links/broken", LinkKind::Broken, 0.1, pal::BROKEN_LINK),
];

/// `/links`: the links as one line list a kind ([`LINK_ENTITIES`]).
pub fn links(scene: &Scene, t: Time) -> SceneUpdate {
    let entities = LINK_ENTITIES.iter().map(|&(id, kind, z, colour)| {
        let mut e = SceneEntity::new(id, t);
        let ends: Vec<[f64; 2]> = scene.links.iter().filter(|l| l.kind == kind).flat_map(|l| [l.a, l.b]).collect();
        e.lines.push(line(LINE_LIST, &ends, z, 2.0, colour));
        e
    });
    update(entities.collect())
}

/// `/sonar`: the sonar rays with an echo, as one line list.
pub fn sonar(scene: &Scene, t: Time) -> SceneUpdate {
    let mut sonar = SceneEntity::new("sonar", t);
    let rays: Vec<[f64; 2]> = scene.sonar.iter().flat_map(|r| [r[0], r[1]]).collect();
    sonar.lines.push(line(LINE_LIST, &rays, 0.05, 1.0, pal::SONAR));
    update(vec![sonar])
}

/// `/robots`: one entity a robot, `leader` and `follower/1`…, cylinders coloured by role; a
/// virtual leader is a small sphere.
pub fn robots(scene: &Scene, t: Time) -> SceneUpdate {
    let mut entities = Vec::with_capacity(scene.followers.len() + 1);
    let mut leader = SceneEntity::new("leader", t);
    let l = scene.leader;
    if scene.leader_is_body {
        leader.cylinders.push(cylinder(l.center, l.radius, l.heading, pal::LEADER));
        leader.metadata = role("leader");
    } else {
        leader.spheres.push(SpherePrimitive {
            pose: Pose {
                position: Vector3::at(l.center, 0.5 * VIRTUAL_LEADER_SIZE),
                orientation: Quaternion::default(),
            },
            size: Vector3 { x: VIRTUAL_LEADER_SIZE, y: VIRTUAL_LEADER_SIZE, z: VIRTUAL_LEADER_SIZE },
            color: Color::rgb(pal::LEADER),
        });
        leader.metadata = role("virtual leader");
    }
    entities.push(leader);
    for (i, f) in scene.followers.iter().enumerate() {
        let mut e = SceneEntity::new(format!("follower/{}", i + 1), t);
        e.cylinders.push(cylinder(f.center, f.radius, f.heading, pal::FOLLOWER));
        e.metadata = role("follower");
        entities.push(e);
    }
    update(entities)
}

/// `/tf`: a frame a robot (`leader`, `follower/1`, …) in the world frame.
pub fn transforms(scene: &Scene, t: Time) -> FrameTransforms {
    let frame = |id: String, d: &crate::render::Disc| FrameTransform {
        timestamp: t,
        parent_frame_id: FRAME.into(),
        child_frame_id: id,
        translation: Vector3::at(d.center, 0.0),
        rotation: Quaternion::yaw(d.heading),
    };
    let mut transforms = vec![frame("leader".into(), &scene.leader)];
    transforms.extend(scene.followers.iter().enumerate().map(|(i, f)| frame(format!("follower/{}", i + 1), f)));
    FrameTransforms { transforms }
}

/// `/metrics`: every metric but the wall-clock time, which would make the file differ from
/// run to run.
pub fn metrics(sim: &Simulation, t: Time) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    m.insert("timestamp".into(), serde_json::json!({ "sec": t.sec, "nsec": t.nsec }));
    for (name, value) in sim.metrics().entries() {
        if name == "wall_time_s" {
            continue;
        }
        let v = match value {
            MetricValue::Int(i) => serde_json::Value::from(i),
            MetricValue::Float(f) => serde_json::Number::from_f64(f).map_or(serde_json::Value::Null, Into::into),
        };
        if !v.is_null() {
            m.insert(name.into(), v);
        }
    }
    serde_json::Value::Object(m)
}

/// Offset of each field in a `/world` cell: occupancy (0 free, 100 occupied, as ROS maps),
/// then the colour Foxglove draws it with.
pub(super) const GRID_FIELDS: [&str; 5] = ["occupancy", "red", "green", "blue", "alpha"];

/// `/world`: the occupancy grid, row-major from the bottom row, one 5-byte cell each.
pub fn world_grid(sim: &Simulation, t: Time) -> Grid {
    let g = &sim.world().grid;
    let stride = GRID_FIELDS.len();
    let mut data = Vec::with_capacity(g.cells().len() * stride);
    for &occupied in g.cells() {
        let (value, colour) = if occupied { (100u8, pal::OBSTACLE) } else { (0u8, pal::FREE) };
        data.extend_from_slice(&[value, colour[0], colour[1], colour[2], 255]);
    }
    Grid {
        timestamp: t,
        frame_id: FRAME.into(),
        pose: Pose { position: Vector3::at(g.origin(), 0.0), orientation: Quaternion::default() },
        column_count: g.width() as u32,
        cell_size: Vector2 { x: g.resolution(), y: g.resolution() },
        row_stride: (g.width() * stride) as u32,
        cell_stride: stride as u32,
        fields: GRID_FIELDS
            .iter()
            .enumerate()
            .map(|(k, name)| PackedElementField { name: (*name).into(), offset: k as u32, kind: UINT8 })
            .collect(),
        data: BASE64.encode(&data),
    }
}
