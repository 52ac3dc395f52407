//! The one error type of the recording module. Every variant names the file
//! it concerns and what was being done, so a message such as
//! `bout.mcap: not a readable MCAP file (reading messages): bad magic`
//! is enough to act on.

use std::path::PathBuf;

/// Errors from writing or reading a Striker MCAP recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The operating system refused an operation on the file.
    #[error("{}: {op}: {source}", path.display())]
    Io {
        path: PathBuf,
        /// What was being done, e.g. `create`, `read`, `flush`.
        op: &'static str,
        source: std::io::Error,
    },
    /// The MCAP library rejected the file or a record: not MCAP, truncated,
    /// bad CRC, corrupt chunk.
    #[error("{}: not a readable MCAP file ({what}): {source}", path.display())]
    Mcap {
        path: PathBuf,
        /// The step that failed, e.g. `reading messages`, `writing /tf`.
        what: String,
        source: mcap::McapError,
    },
    /// A message body did not (de)serialise as JSON.
    #[error("{}: JSON on topic {topic}: {source}", path.display())]
    Json {
        path: PathBuf,
        topic: String,
        source: serde_json::Error,
    },
    /// A message decoded as JSON but lacks a field its schema requires.
    #[error("{}: message on topic {topic} at {time_s:.6} s: {what}", path.display())]
    BadMessage {
        path: PathBuf,
        topic: String,
        time_s: f64,
        what: String,
    },
    /// The robot list given to [`Recorder::create`](super::Recorder::create)
    /// is unusable (duplicate, empty or `/`-containing name).
    #[error("{}: robot list: {what}", path.display())]
    BadRobots { path: PathBuf, what: String },
    /// A frame's shape does not match the recorder's robots and model.
    #[error("{}: frame at {time_s} s: {what}", path.display())]
    BadFrame {
        path: PathBuf,
        time_s: f64,
        what: String,
    },
    /// A time or pose component is NaN or infinite (JSON would silently
    /// turn it into `null`), or a time is negative.
    #[error("{}: {what} at {time_s} s is not finite or negative: {value}", path.display())]
    NonFinite {
        path: PathBuf,
        time_s: f64,
        /// e.g. `time`, `red/pelvis translation`.
        what: String,
        value: f64,
    },
    /// `write_metrics` was given something other than a JSON object
    /// (Foxglove addresses plot series by field path, so the top level must
    /// be an object).
    #[error("{}: metrics at {time_s} s must be a JSON object, got {kind}", path.display())]
    MetricsNotObject {
        path: PathBuf,
        time_s: f64,
        kind: &'static str,
    },
}

/// The JSON kind of a value, for error messages.
pub(crate) fn json_kind(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}
