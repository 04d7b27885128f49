//! JSON Schemas (encoding `jsonschema`) of the messages a recording carries, written from
//! Foxglove's published message reference: the field names, types and enumerations of
//! `foxglove.Grid`, `foxglove.SceneUpdate` and `foxglove.FrameTransforms`, so that Foxglove
//! picks the right panel for each topic, plus `formation.Metrics`.
//!
//! The schemas describe what formation writes; primitives it never writes (arrows, cubes,
//! triangles, texts, models) are left as arrays of objects. Built with `serde_json`, whose
//! maps keep their keys sorted, so the bytes never change between runs.

use serde_json::{Value, json};

use crate::metrics::Metrics;

fn number() -> Value {
    json!({ "type": "number" })
}

fn integer(min: u64) -> Value {
    json!({ "type": "integer", "minimum": min })
}

fn object(title: Option<&str>, props: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let properties: serde_json::Map<String, Value> = props.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    let mut o = json!({ "type": "object", "properties": properties, "required": required });
    if let Some(t) = title {
        o["title"] = json!(t);
    }
    o
}

fn array(items: Value) -> Value {
    json!({ "type": "array", "items": items })
}

fn time() -> Value {
    object(
        Some("time"),
        vec![("sec", integer(0)), ("nsec", json!({ "type": "integer", "minimum": 0, "maximum": 999_999_999 }))],
    )
}

fn duration() -> Value {
    object(
        Some("duration"),
        vec![
            ("sec", json!({ "type": "integer" })),
            ("nsec", json!({ "type": "integer", "minimum": 0, "maximum": 999_999_999 })),
        ],
    )
}

fn xyz(title: &str) -> Value {
    object(Some(title), vec![("x", number()), ("y", number()), ("z", number())])
}

fn quaternion() -> Value {
    object(Some("foxglove.Quaternion"), vec![("x", number()), ("y", number()), ("z", number()), ("w", number())])
}

fn pose() -> Value {
    object(Some("foxglove.Pose"), vec![("position", xyz("foxglove.Vector3")), ("orientation", quaternion())])
}

fn color() -> Value {
    object(Some("foxglove.Color"), vec![("r", number()), ("g", number()), ("b", number()), ("a", number())])
}

fn enumeration(title: &str, values: &[(&str, u64)]) -> Value {
    let one_of: Vec<Value> = values.iter().map(|(name, v)| json!({ "title": name, "const": v })).collect();
    json!({ "title": title, "oneOf": one_of })
}

fn sphere() -> Value {
    object(
        Some("foxglove.SpherePrimitive"),
        vec![("pose", pose()), ("size", xyz("foxglove.Vector3")), ("color", color())],
    )
}

fn cylinder() -> Value {
    object(
        Some("foxglove.CylinderPrimitive"),
        vec![
            ("pose", pose()),
            ("size", xyz("foxglove.Vector3")),
            ("bottom_scale", number()),
            ("top_scale", number()),
            ("color", color()),
        ],
    )
}

fn line() -> Value {
    object(
        Some("foxglove.LinePrimitive"),
        vec![
            ("type", enumeration("foxglove.LineType", &[("LINE_STRIP", 0), ("LINE_LOOP", 1), ("LINE_LIST", 2)])),
            ("pose", pose()),
            ("thickness", number()),
            ("scale_invariant", json!({ "type": "boolean" })),
            ("points", array(xyz("foxglove.Point3"))),
            ("color", color()),
            ("colors", array(color())),
            ("indices", array(integer(0))),
        ],
    )
}

fn entity() -> Value {
    let other = || array(json!({ "type": "object" }));
    object(
        Some("foxglove.SceneEntity"),
        vec![
            ("timestamp", time()),
            ("frame_id", json!({ "type": "string" })),
            ("id", json!({ "type": "string" })),
            ("lifetime", duration()),
            ("frame_locked", json!({ "type": "boolean" })),
            (
                "metadata",
                array(object(
                    Some("foxglove.KeyValuePair"),
                    vec![("key", json!({ "type": "string" })), ("value", json!({ "type": "string" }))],
                )),
            ),
            ("arrows", other()),
            ("cubes", other()),
            ("spheres", array(sphere())),
            ("cylinders", array(cylinder())),
            ("lines", array(line())),
            ("triangles", other()),
            ("texts", other()),
            ("models", other()),
        ],
    )
}

/// `foxglove.SceneUpdate`.
pub fn scene_update() -> Value {
    let mut s = object(
        Some("foxglove.SceneUpdate"),
        vec![
            (
                "deletions",
                array(object(
                    Some("foxglove.SceneEntityDeletion"),
                    vec![
                        ("timestamp", time()),
                        ("type", enumeration("foxglove.SceneEntityDeletionType", &[("MATCHING_ID", 0), ("ALL", 1)])),
                        ("id", json!({ "type": "string" })),
                    ],
                )),
            ),
            ("entities", array(entity())),
        ],
    );
    s["description"] = json!("An update to the entities displayed in a 3D scene");
    s
}

/// `foxglove.Grid`.
pub fn grid() -> Value {
    let numeric = enumeration(
        "foxglove.NumericType",
        &[
            ("UNKNOWN", 0),
            ("UINT8", 1),
            ("INT8", 2),
            ("UINT16", 3),
            ("INT16", 4),
            ("UINT32", 5),
            ("INT32", 6),
            ("FLOAT32", 7),
            ("FLOAT64", 8),
        ],
    );
    let mut s = object(
        Some("foxglove.Grid"),
        vec![
            ("timestamp", time()),
            ("frame_id", json!({ "type": "string" })),
            ("pose", pose()),
            ("column_count", integer(0)),
            ("cell_size", object(Some("foxglove.Vector2"), vec![("x", number()), ("y", number())])),
            ("row_stride", integer(0)),
            ("cell_stride", integer(0)),
            (
                "fields",
                array(object(
                    Some("foxglove.PackedElementField"),
                    vec![("name", json!({ "type": "string" })), ("offset", integer(0)), ("type", numeric)],
                )),
            ),
            ("data", json!({ "type": "string", "contentEncoding": "base64" })),
        ],
    );
    s["description"] = json!("A 2D grid of data");
    s
}

/// `foxglove.FrameTransforms`.
pub fn frame_transforms() -> Value {
    let transform = object(
        Some("foxglove.FrameTransform"),
        vec![
            ("timestamp", time()),
            ("parent_frame_id", json!({ "type": "string" })),
            ("child_frame_id", json!({ "type": "string" })),
            ("translation", xyz("foxglove.Vector3")),
            ("rotation", quaternion()),
        ],
    );
    let mut s = object(Some("foxglove.FrameTransforms"), vec![("transforms", array(transform))]);
    s["description"] = json!("An array of FrameTransform messages");
    s
}

/// The metric names whose values are counts (the others are measures).
pub const COUNT_METRICS: [&str; 7] =
    ["n_robots", "n_followers", "steps", "collisions", "obstacle_contacts", "arrived", "trapped"];

/// `formation.Metrics`: the run's metrics so far (docs/ARCHITECTURE.md names), and the time stamp.
pub fn metrics() -> Value {
    let mut props = serde_json::Map::new();
    props.insert("timestamp".into(), time());
    for name in Metrics::NAMES {
        props.insert(name.into(), if COUNT_METRICS.contains(&name) { integer(0) } else { number() });
    }
    json!({
        "title": "formation.Metrics",
        "description": "Run metrics so far (docs/ARCHITECTURE.md names); wall_time_s is left out so that a run records the same bytes every time",
        "type": "object",
        "properties": props,
        "required": ["timestamp", "steps", "sim_time_s"],
        "additionalProperties": { "type": "number" },
    })
}
