//! [`Recording`]: a formation recording read back into scenes, to redraw figures.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;

use super::message::{Grid, LinePrimitive, SceneUpdate};
use super::writer::GRID_FIELDS;
use super::{METADATA, topic};
use crate::input::MAX_INPUT_BYTES;
use crate::render::{Disc, Link, Map, MapCell, Scene};
use crate::scenario::Scenario;

/// A recording read back: its metadata, the world and one [`Scene`] per recorded state.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The `formation` metadata record: `scenario` (TOML), `seed`, `version`, …
    pub metadata: BTreeMap<String, String>,
    /// The world, from `/world`.
    pub map: Option<Map>,
    /// The recorded states in time order, one per `/robots` message.
    pub frames: Vec<Scene>,
    /// Messages read on each topic.
    pub counts: BTreeMap<String, u64>,
}

struct Reading {
    path: PathBuf,
}

impl Reading {
    fn format(&self, message: String) -> super::RecordError {
        super::RecordError::Format { path: self.path.clone(), message }
    }
    fn mcap(&self, source: mcap::McapError) -> super::RecordError {
        super::RecordError::Mcap { path: self.path.clone(), source }
    }
}

impl Recording {
    /// Reads the recording at `path`.
    pub fn read(path: &Path) -> Result<Self, super::RecordError> {
        let bytes = crate::input::read(path).map_err(|source| super::RecordError::Io { path: path.into(), source })?;
        Self::from_bytes(&bytes, path)
    }

    /// Reads a recording held in memory; `path` names it in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, super::RecordError> {
        let r = Reading { path: path.into() };
        // A file cut short (a copy interrupted, a disk filled) starts as MCAP but lacks the
        // closing magic; say so rather than what the record parser trips on.
        if bytes.starts_with(mcap::MAGIC) && !bytes.ends_with(mcap::MAGIC) {
            return Err(super::RecordError::Format {
                path: path.into(),
                message: format!(
                    "truncated: an MCAP file of {} bytes without its end (was the copy or the run cut short?)",
                    bytes.len()
                ),
            });
        }
        let mut metadata = BTreeMap::new();
        // This reader yields chunks whole; the message stream below decompresses them into
        // buffers of the size their headers claim, which a damaged file can make absurd.
        for record in mcap::read::LinearReader::new(bytes).map_err(|e| r.mcap(e))? {
            match record.map_err(|e| r.mcap(e))? {
                mcap::records::Record::Metadata(m) if m.name == METADATA => metadata = m.metadata,
                mcap::records::Record::Chunk { header, .. } if header.uncompressed_size > MAX_INPUT_BYTES => {
                    return Err(r.format(format!(
                        "damaged: a chunk claims {} bytes uncompressed, more than the {MAX_INPUT_BYTES} a \
                         recording may hold",
                        header.uncompressed_size
                    )));
                }
                _ => {}
            }
        }
        let goal = metadata
            .get("scenario")
            .and_then(|text| toml::from_str::<Scenario>(text).ok())
            .and_then(|s| s.goal)
            .map(|g| (g.center, g.radius));
        let mut out = Recording { metadata, map: None, frames: Vec::new(), counts: BTreeMap::new() };
        let mut path_ahead: Vec<[f64; 2]> = Vec::new();
        let mut last_time = None;
        let mut topics: BTreeMap<u16, String> = BTreeMap::new();
        for record in records(bytes) {
            let (header, data) = match record.map_err(|e| r.mcap(e))? {
                mcap::records::Record::Channel(c) => {
                    topics.insert(c.id, c.topic);
                    continue;
                }
                mcap::records::Record::Message { header, data } => (header, data),
                _ => continue,
            };
            let Some(topic) = topics.get(&header.channel_id).map(String::as_str) else {
                return Err(r.mcap(mcap::McapError::UnknownChannel(header.sequence, header.channel_id)));
            };
            *out.counts.entry(topic.to_string()).or_insert(0) += 1;
            let t = header.log_time;
            let at = |what: &str| format!("{topic} at {:.3} s: {what}", t as f64 * 1e-9);
            if last_time.is_some_and(|l| t < l) {
                return Err(r.format(at("log time goes backwards")));
            }
            last_time = Some(t);
            let data = data.as_ref();
            match topic {
                topic::WORLD => {
                    let grid: Grid = serde_json::from_slice(data).map_err(|e| r.format(at(&e.to_string())))?;
                    out.map = Some(map_of(&grid).map_err(|m| r.format(at(&m)))?);
                }
                topic::LEADER_PATH | topic::ROBOTS | topic::LINKS | topic::SONAR => {
                    let update: SceneUpdate = serde_json::from_slice(data).map_err(|e| r.format(at(&e.to_string())))?;
                    match topic {
                        topic::LEADER_PATH => {
                            path_ahead = entity_lines(&update, "leader/path").flat_map(points).collect();
                        }
                        topic::ROBOTS => {
                            let mut scene = robots_of(&update, t).map_err(|m| r.format(at(&m)))?;
                            scene.goal = goal;
                            if path_ahead.len() > 1 {
                                // The strip was stored from where the leader was then.
                                scene.leader_path = std::iter::once(scene.leader.center)
                                    .chain(path_ahead[1..].iter().copied())
                                    .collect();
                            }
                            out.frames.push(scene);
                        }
                        _ => {
                            // Links and rays belong to the state recorded at the same time.
                            let Some(scene) = out.frames.last_mut().filter(|s| nanos_eq(s.time, t)) else {
                                continue;
                            };
                            if topic == topic::LINKS {
                                for &(id, kind, ..) in &super::writer::LINK_ENTITIES {
                                    let ends: Vec<[f64; 2]> = entity_lines(&update, id).flat_map(points).collect();
                                    scene.links.extend(ends.chunks_exact(2).map(|p| Link { a: p[0], b: p[1], kind }));
                                }
                            } else {
                                let ends: Vec<[f64; 2]> = entity_lines(&update, "sonar").flat_map(points).collect();
                                scene.sonar.extend(ends.chunks_exact(2).map(|p| [p[0], p[1]]));
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        if out.frames.is_empty() {
            return Err(r.format("no /robots messages: not a formation recording".into()));
        }
        if let Some(team) = out.metadata.get("team") {
            let team: Team = serde_json::from_str(team).map_err(|e| r.format(format!("metadata `team`: {e}")))?;
            for scene in &mut out.frames {
                team.apply(scene).map_err(|m| r.format(format!("metadata `team`: {m}")))?;
            }
        }
        Ok(out)
    }

    /// The scenario the run used (TOML, every default filled in), if the file names it.
    pub fn scenario_toml(&self) -> Option<&str> {
        self.metadata.get("scenario").map(String::as_str)
    }
}

/// Every record of the MCAP file `bytes`, chunks unpacked, as the `mcap` crate's message
/// stream reads them, but with every record's length bounded by [`MAX_INPUT_BYTES`]: that
/// stream trusts the lengths of the records inside a chunk, and allocates what a damaged
/// file claims.
fn records(mut bytes: &[u8]) -> impl Iterator<Item = mcap::McapResult<mcap::records::Record<'static>>> + '_ {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let limit = usize::try_from(MAX_INPUT_BYTES).unwrap_or(usize::MAX);
    let mut reader = LinearReader::new_with_options(LinearReaderOptions::default().with_record_length_limit(limit));
    std::iter::from_fn(move || {
        while let Some(event) = reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(bytes.len());
                    reader.insert(n).copy_from_slice(&bytes[..n]);
                    reader.notify_read(n);
                    bytes = &bytes[n..];
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    return Some(mcap::read::parse_record(opcode, data).map(mcap::records::Record::into_owned));
                }
                Err(e) => return Some(Err(e)),
            }
        }
        None
    })
}

/// What the robots are, once a recording (metadata `team`): `kinds` has `h` (holonomic) or
/// `d` (differential) and `hp_offsets` the holonomic point's offset `l` (m, 2.23) for each
/// body, leader robot first; `groups` each follower's colour group.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct Team {
    pub kinds: String,
    pub hp_offsets: Vec<f64>,
    pub groups: Vec<u32>,
}

impl Team {
    pub fn of(sim: &crate::Simulation) -> Self {
        use crate::scenario::RobotKind;
        let kinds = sim.kinds().iter().map(|k| if *k == RobotKind::Differential { 'd' } else { 'h' }).collect();
        Self { kinds, hp_offsets: sim.hp_offsets(), groups: crate::render::colour_groups(sim.topology()) }
    }

    /// Sets the scene's kinds, holonomic points and groups.
    fn apply(&self, scene: &mut Scene) -> Result<(), String> {
        let leader = scene.leader_is_body.then_some(&mut scene.leader);
        let bodies: Vec<&mut Disc> = leader.into_iter().chain(scene.followers.iter_mut()).collect();
        let n = bodies.len();
        if self.kinds.chars().count() != n || self.hp_offsets.len() != n {
            return Err(format!(
                "{} kinds and {} offsets for {n} robots",
                self.kinds.chars().count(),
                self.hp_offsets.len()
            ));
        }
        for ((d, kind), &l) in bodies.into_iter().zip(self.kinds.chars()).zip(&self.hp_offsets) {
            d.differential = kind == 'd';
            d.hp = crate::vehicle::hp_position(d.center, d.heading, l);
        }
        for (f, &g) in scene.followers.iter_mut().zip(&self.groups) {
            f.group = g;
        }
        Ok(())
    }
}

fn nanos_eq(time_s: f64, ns: u64) -> bool {
    (time_s * 1e9 - ns as f64).abs() < 0.5
}

fn entity_lines<'a>(update: &'a SceneUpdate, id: &'a str) -> impl Iterator<Item = &'a LinePrimitive> + 'a {
    update.entities.iter().filter(move |e| e.id == id).flat_map(|e| &e.lines)
}

fn points(line: &LinePrimitive) -> impl Iterator<Item = [f64; 2]> + '_ {
    line.points.iter().map(|p| [p.x, p.y])
}

fn robots_of(update: &SceneUpdate, t: u64) -> Result<Scene, String> {
    let mut leader = None;
    let mut followers: Vec<(usize, Disc)> = Vec::new();
    for e in &update.entities {
        let body = e.cylinders.first().map(|c| {
            let yaw = 2.0 * c.pose.orientation.z.atan2(c.pose.orientation.w);
            Disc::body([c.pose.position.x, c.pose.position.y], 0.5 * c.size.x, yaw)
        });
        if e.id == "leader" {
            leader = match (body, e.spheres.first()) {
                (Some(d), _) => Some((d, true)),
                (None, Some(s)) => Some((Disc::body([s.pose.position.x, s.pose.position.y], 0.0, 0.0), false)),
                (None, None) => return Err("the leader entity has no cylinder or sphere".into()),
            };
        } else if let Some(n) = e.id.strip_prefix("follower/") {
            let n: usize = n.parse().map_err(|_| format!("entity id `{}` is not follower/<number>", e.id))?;
            let d = body.ok_or_else(|| format!("entity `{}` has no cylinder", e.id))?;
            followers.push((n, d));
        }
    }
    let (leader, leader_is_body) = leader.ok_or("no `leader` entity")?;
    followers.sort_by_key(|(n, _)| *n);
    Ok(Scene {
        time: t as f64 * 1e-9,
        leader,
        leader_is_body,
        followers: followers.into_iter().map(|(_, d)| d).collect(),
        links: Vec::new(),
        sonar: Vec::new(),
        leader_path: Vec::new(),
        goal: None,
    })
}

/// The map of a `/world` grid: the `occupancy` field, 0 free, 1–100 occupied, else unknown.
fn map_of(grid: &Grid) -> Result<Map, String> {
    let data = BASE64.decode(&grid.data).map_err(|e| format!("`data` is not base64: {e}"))?;
    let offset = grid
        .fields
        .iter()
        .find(|f| f.name == GRID_FIELDS[0])
        .map(|f| f.offset as usize)
        .ok_or("no `occupancy` field")?;
    let (cols, row, cell) = (grid.column_count as usize, grid.row_stride as usize, grid.cell_stride as usize);
    if cols == 0 || cell <= offset || row < cols * cell || data.len() % row != 0 {
        return Err(format!(
            "{} bytes do not make rows of {cols} cells ({cell} bytes a cell, {row} a row)",
            data.len()
        ));
    }
    let resolution = grid.cell_size.x;
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(format!("cell size {resolution} m"));
    }
    let rows = data.len() / row;
    let mut cells = Vec::with_capacity(rows * cols);
    for y in 0..rows {
        for x in 0..cols {
            cells.push(match data[y * row + x * cell + offset] {
                0 => MapCell::Free,
                1..=100 => MapCell::Occupied,
                _ => MapCell::Unknown,
            });
        }
    }
    Ok(Map { width: cols, height: rows, resolution, origin: [grid.pose.position.x, grid.pose.position.y], cells })
}
