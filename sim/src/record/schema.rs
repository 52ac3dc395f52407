//! JSON Schemas (encoding `jsonschema`) for the channels of a recording.
//!
//! Foxglove recognises its well-known types by schema *name*
//! (`foxglove.SceneUpdate`, …) and reads JSON messages with the field
//! layout of its documented message schemas; the schema bodies below spell
//! that layout out (field names, JSON types, required fields) so other
//! tools can validate and introspect the messages too. Only the fields this
//! crate writes are exercised, but every documented field of the types we
//! use is described, so messages written elsewhere with the same schema
//! stay valid.

use serde_json::{Value, json};

/// Schema name of the `/tf` channel.
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
/// Schema name of the `/scene` channel.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
/// Schema name of the `/events` channel.
pub const LOG: &str = "foxglove.Log";
/// Schema name of the `/metrics` channel (Striker's own).
pub const STEP_METRICS: &str = "striker.StepMetrics";

/// `{sec, nsec}`: a point in time (`time`) or a span (`duration`, whose
/// `sec` may be negative).
fn time(title: &str) -> Value {
    let sec = if title == "duration" {
        json!({"type": "integer"})
    } else {
        json!({"type": "integer", "minimum": 0})
    };
    json!({
        "type": "object", "title": title,
        "properties": {
            "sec": sec,
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
    })
}

fn object(title: &str, props: Value, required: &[&str]) -> Value {
    json!({"title": title, "type": "object", "properties": props, "required": required})
}

fn numbers(title: &str, names: &[&str]) -> Value {
    let props: serde_json::Map<String, Value> = names
        .iter()
        .map(|n| (n.to_string(), json!({"type": "number"})))
        .collect();
    object(title, Value::Object(props), names)
}

fn vector3() -> Value {
    numbers("foxglove.Vector3", &["x", "y", "z"])
}
fn point3() -> Value {
    numbers("foxglove.Point3", &["x", "y", "z"])
}
fn quaternion() -> Value {
    numbers("foxglove.Quaternion", &["x", "y", "z", "w"])
}
fn color() -> Value {
    numbers("foxglove.Color", &["r", "g", "b", "a"])
}
fn pose() -> Value {
    object(
        "foxglove.Pose",
        json!({"position": vector3(), "orientation": quaternion()}),
        &["position", "orientation"],
    )
}
fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}
fn enumeration(title: &str, values: &[&str]) -> Value {
    let one_of: Vec<Value> = values
        .iter()
        .enumerate()
        .map(|(i, v)| json!({"title": v, "const": i}))
        .collect();
    json!({"title": title, "oneOf": one_of})
}

/// `foxglove.FrameTransforms`: `{transforms: [FrameTransform]}`.
pub fn frame_transforms() -> Value {
    let transform = object(
        "foxglove.FrameTransform",
        json!({
            "timestamp": time("time"),
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": vector3(),
            "rotation": quaternion(),
        }),
        &[
            "timestamp",
            "parent_frame_id",
            "child_frame_id",
            "translation",
            "rotation",
        ],
    );
    object(
        FRAME_TRANSFORMS,
        json!({"transforms": array(transform)}),
        &["transforms"],
    )
}

/// `foxglove.SceneUpdate`: `{deletions: [SceneEntityDeletion], entities: [SceneEntity]}`.
pub fn scene_update() -> Value {
    let deletion = object(
        "foxglove.SceneEntityDeletion",
        json!({
            "timestamp": time("time"),
            "type": enumeration("foxglove.SceneEntityDeletionType", &["MATCHING_ID", "ALL"]),
            "id": {"type": "string"},
        }),
        &["timestamp", "type", "id"],
    );
    let kv = object(
        "foxglove.KeyValuePair",
        json!({"key": {"type": "string"}, "value": {"type": "string"}}),
        &["key", "value"],
    );
    let sized = |title: &str| {
        object(
            title,
            json!({"pose": pose(), "size": vector3(), "color": color()}),
            &["pose", "size", "color"],
        )
    };
    let arrow = object(
        "foxglove.ArrowPrimitive",
        json!({
            "pose": pose(), "shaft_length": {"type": "number"}, "shaft_diameter": {"type": "number"},
            "head_length": {"type": "number"}, "head_diameter": {"type": "number"}, "color": color(),
        }),
        &[
            "pose",
            "shaft_length",
            "shaft_diameter",
            "head_length",
            "head_diameter",
            "color",
        ],
    );
    let cylinder = object(
        "foxglove.CylinderPrimitive",
        json!({
            "pose": pose(), "size": vector3(), "bottom_scale": {"type": "number"},
            "top_scale": {"type": "number"}, "color": color(),
        }),
        &["pose", "size", "bottom_scale", "top_scale", "color"],
    );
    let line = object(
        "foxglove.LinePrimitive",
        json!({
            "type": enumeration("foxglove.LineType", &["LINE_STRIP", "LINE_LOOP", "LINE_LIST"]),
            "pose": pose(), "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"},
            "points": array(point3()), "color": color(), "colors": array(color()),
            "indices": array(json!({"type": "integer", "minimum": 0})),
        }),
        &[
            "type",
            "pose",
            "thickness",
            "scale_invariant",
            "points",
            "color",
            "colors",
            "indices",
        ],
    );
    let triangles = object(
        "foxglove.TriangleListPrimitive",
        json!({
            "pose": pose(), "points": array(point3()), "color": color(), "colors": array(color()),
            "indices": array(json!({"type": "integer", "minimum": 0})),
        }),
        &["pose", "points", "color", "colors", "indices"],
    );
    let text = object(
        "foxglove.TextPrimitive",
        json!({
            "pose": pose(), "billboard": {"type": "boolean"}, "font_size": {"type": "number"},
            "scale_invariant": {"type": "boolean"}, "color": color(), "text": {"type": "string"},
        }),
        &[
            "pose",
            "billboard",
            "font_size",
            "scale_invariant",
            "color",
            "text",
        ],
    );
    let model = object(
        "foxglove.ModelPrimitive",
        json!({
            "pose": pose(), "scale": vector3(), "color": color(), "override_color": {"type": "boolean"},
            "url": {"type": "string"}, "media_type": {"type": "string"},
            "data": {"type": "string", "contentEncoding": "base64"},
        }),
        &[
            "pose",
            "scale",
            "color",
            "override_color",
            "url",
            "media_type",
            "data",
        ],
    );
    let entity = object(
        "foxglove.SceneEntity",
        json!({
            "timestamp": time("time"), "frame_id": {"type": "string"}, "id": {"type": "string"},
            "lifetime": time("duration"), "frame_locked": {"type": "boolean"},
            "metadata": array(kv), "arrows": array(arrow),
            "cubes": array(sized("foxglove.CubePrimitive")),
            "spheres": array(sized("foxglove.SpherePrimitive")),
            "cylinders": array(cylinder), "lines": array(line), "triangles": array(triangles),
            "texts": array(text), "models": array(model),
        }),
        &ENTITY_FIELDS,
    );
    object(
        SCENE_UPDATE,
        json!({"deletions": array(deletion), "entities": array(entity)}),
        &["deletions", "entities"],
    )
}

/// The fields every `foxglove.SceneEntity` carries.
pub const ENTITY_FIELDS: [&str; 14] = [
    "timestamp",
    "frame_id",
    "id",
    "lifetime",
    "frame_locked",
    "metadata",
    "arrows",
    "cubes",
    "spheres",
    "cylinders",
    "lines",
    "triangles",
    "texts",
    "models",
];

/// `foxglove.Log`: `{timestamp, level, message, name, file, line}`.
pub fn log() -> Value {
    object(
        LOG,
        json!({
            "timestamp": time("time"),
            "level": enumeration("foxglove.LogLevel", &["UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"]),
            "message": {"type": "string"}, "name": {"type": "string"}, "file": {"type": "string"},
            "line": {"type": "integer", "minimum": 0},
        }),
        &["timestamp", "level", "message", "name", "file", "line"],
    )
}

/// `striker.StepMetrics`: any JSON object (fields chosen by the caller,
/// numbers plot directly in Foxglove as `/metrics.field`).
pub fn step_metrics() -> Value {
    json!({
        "title": STEP_METRICS,
        "description": "Per-step bout metrics and contacts; fields chosen by the writer",
        "type": "object",
    })
}
