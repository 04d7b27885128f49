//! The Foxglove messages a recording carries, JSON-encoded: the subset of `foxglove.Grid`,
//! `foxglove.SceneUpdate` and `foxglove.FrameTransforms` that formation writes, field for
//! field as Foxglove's message reference names them. Every field is written (empty arrays
//! included), and every field defaults when read, so that files written by later versions
//! still read.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// A time stamp (`time`): seconds and nanoseconds since the start of the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, 0..1e9.
    pub nsec: u32,
}

impl Time {
    /// A time in nanoseconds.
    pub fn from_ns(ns: u64) -> Self {
        Self { sec: (ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32, nsec: (ns % 1_000_000_000) as u32 }
    }
}

/// `foxglove.Vector3` and `foxglove.Point3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Vector3 {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// z (m).
    pub z: f64,
}

impl Vector3 {
    /// A point of the plane at height `z`.
    pub fn at(p: [f64; 2], z: f64) -> Self {
        Self { x: p[0], y: p[1], z }
    }
}

/// `foxglove.Vector2`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Vector2 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

impl Quaternion {
    /// A turn by `yaw` rad about +z.
    pub fn yaw(yaw: f64) -> Self {
        let h = 0.5 * yaw;
        Self { x: 0.0, y: 0.0, z: h.sin(), w: h.cos() }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Pose {
    /// Position (m).
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `foxglove.Color`, components in 0..1.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha.
    pub a: f64,
}

impl Color {
    /// An opaque colour from 0–255 components.
    pub fn rgb(c: [u8; 3]) -> Self {
        Self { r: f64::from(c[0]) / 255.0, g: f64::from(c[1]) / 255.0, b: f64::from(c[2]) / 255.0, a: 1.0 }
    }
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.SpherePrimitive`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct SpherePrimitive {
    /// Centre.
    pub pose: Pose,
    /// Diameters along x, y, z (m).
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CylinderPrimitive`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct CylinderPrimitive {
    /// Centre; the flat faces are perpendicular to z.
    pub pose: Pose,
    /// Bounding box (m): diameter, diameter, height.
    pub size: Vector3,
    /// Bottom face diameter over the box's.
    pub bottom_scale: f64,
    /// Top face diameter over the box's.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.LineType`: `LINE_STRIP`.
pub const LINE_STRIP: u8 = 0;
/// `foxglove.LineType`: `LINE_LIST`, segments 0–1, 2–3, …
pub const LINE_LIST: u8 = 2;

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct LinePrimitive {
    /// `foxglove.LineType`.
    #[serde(rename = "type")]
    pub kind: u8,
    /// Origin of the points.
    pub pose: Pose,
    /// Thickness (px when `scale_invariant`, else m).
    pub thickness: f64,
    /// Whether `thickness` is in screen pixels.
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Vector3>,
    /// Colour of the whole line.
    pub color: Color,
    /// Per-point colours (unused: empty).
    pub colors: Vec<Color>,
    /// Indices into `points` (unused: empty).
    pub indices: Vec<u32>,
}

/// `duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nsec: u32,
}

/// `foxglove.SceneEntity`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct SceneEntity {
    /// Time stamp.
    pub timestamp: Time,
    /// Frame of reference.
    pub frame_id: String,
    /// Identifier: an entity replaces the earlier one of the same id on its topic.
    pub id: String,
    /// Lifetime; zero = until replaced.
    pub lifetime: Duration,
    /// Whether the entity follows its frame.
    pub frame_locked: bool,
    /// Key–value pairs.
    pub metadata: Vec<KeyValuePair>,
    /// Arrows (unused).
    pub arrows: Vec<Value>,
    /// Cubes (unused).
    pub cubes: Vec<Value>,
    /// Spheres.
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinders.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Triangle lists (unused).
    pub triangles: Vec<Value>,
    /// Texts (unused).
    pub texts: Vec<Value>,
    /// Models (unused).
    pub models: Vec<Value>,
}

impl SceneEntity {
    /// An empty entity `id` in the world frame at `t`.
    pub fn new(id: impl Into<String>, t: Time) -> Self {
        Self { timestamp: t, frame_id: super::FRAME.into(), id: id.into(), ..Self::default() }
    }
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct SceneUpdate {
    /// Deletions (unused: entities are replaced by id).
    pub deletions: Vec<Value>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.PackedElementField`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct PackedElementField {
    /// Name.
    pub name: String,
    /// Byte offset within a cell.
    pub offset: u32,
    /// `foxglove.NumericType` (1 = UINT8).
    #[serde(rename = "type")]
    pub kind: u8,
}

/// `foxglove.NumericType`: `UINT8`.
pub const UINT8: u8 = 1;

/// `foxglove.Grid`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Grid {
    /// Time stamp.
    pub timestamp: Time,
    /// Frame of reference.
    pub frame_id: String,
    /// The grid's lower-left corner.
    pub pose: Pose,
    /// Cells per row.
    pub column_count: u32,
    /// Cell size (m).
    pub cell_size: Vector2,
    /// Bytes between rows.
    pub row_stride: u32,
    /// Bytes between cells.
    pub cell_stride: u32,
    /// Fields of a cell.
    pub fields: Vec<PackedElementField>,
    /// Cells, base64, row-major from the bottom row.
    pub data: String,
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct FrameTransform {
    /// Time stamp.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: String,
    /// Child frame.
    pub child_frame_id: String,
    /// The child's origin in the parent.
    pub translation: Vector3,
    /// The child's orientation in the parent.
    pub rotation: Quaternion,
}

/// `foxglove.FrameTransforms`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct FrameTransforms {
    /// Transforms.
    pub transforms: Vec<FrameTransform>,
}
