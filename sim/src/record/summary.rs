//! [`summarize`]: what `striker replay FILE.mcap` prints about a recording.

use super::error::RecordError;
use super::writer::{TOPIC_EVENTS, TOPIC_METRICS, TOPIC_TF};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How many events [`ReplaySummary::events`] keeps.
pub const MAX_EVENTS: usize = 20;

/// Overview of one recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplaySummary {
    pub path: PathBuf,
    /// All messages on all channels.
    pub messages: u64,
    /// Channels in the order they first appear.
    pub channels: Vec<ChannelSummary>,
    /// Log time of the first and last message, s; 0 for an empty file.
    pub start_s: f64,
    pub end_s: f64,
    /// `end_s - start_s`.
    pub duration_s: f64,
    /// Messages on `/tf` (one per recorded frame).
    pub frames: u64,
    /// Robot names (frame prefixes on `/tf`), in order of first appearance.
    pub robots: Vec<String>,
    /// `None` when `/metrics` has no messages.
    pub metrics: Option<MetricsSummary>,
    /// The first [`MAX_EVENTS`] events on `/events`.
    pub events: Vec<EventSummary>,
    /// All events on `/events`.
    pub events_total: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChannelSummary {
    pub topic: String,
    /// Schema name, e.g. `foxglove.SceneUpdate`; empty when schemaless.
    pub schema: String,
    pub message_encoding: String,
    pub messages: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricsSummary {
    pub messages: u64,
    /// The last `/metrics` message.
    pub last: Value,
    /// Per numeric field (nested objects as dotted paths, arrays skipped).
    pub fields: BTreeMap<String, FieldStats>,
}

/// Running statistics of one numeric metrics field.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FieldStats {
    /// Messages in which the field was a number.
    pub count: u64,
    pub min: f64,
    pub max: f64,
    pub mean: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EventSummary {
    pub time_s: f64,
    pub text: String,
}

#[derive(Deserialize)]
struct Transforms {
    transforms: Vec<TransformFrame>,
}
#[derive(Deserialize)]
struct TransformFrame {
    child_frame_id: String,
}
#[derive(Deserialize)]
struct LogText {
    message: String,
}

/// Reads the whole recording at `path` (CRCs checked) and summarises it.
/// Not MCAP, truncated or corrupt files give an error naming the file.
pub fn summarize(path: &Path) -> Result<ReplaySummary, RecordError> {
    let bytes = std::fs::read(path).map_err(|source| RecordError::Io {
        path: path.into(),
        op: "read",
        source,
    })?;
    let mcap_err = |what: &'static str| {
        move |source| RecordError::Mcap {
            path: path.into(),
            what: what.into(),
            source,
        }
    };
    let options = mcap::read::Options::ValidateChunkCrcs.into();
    let stream = mcap::MessageStream::new_with_options(&bytes, options)
        .map_err(mcap_err("reading header"))?;

    let mut s = ReplaySummary {
        path: path.into(),
        messages: 0,
        channels: Vec::new(),
        start_s: 0.0,
        end_s: 0.0,
        duration_s: 0.0,
        frames: 0,
        robots: Vec::new(),
        metrics: None,
        events: Vec::new(),
        events_total: 0,
    };
    let mut channel_index: BTreeMap<u16, usize> = BTreeMap::new();
    let (mut first_ns, mut last_ns) = (u64::MAX, 0u64);
    for message in stream {
        let m = message.map_err(mcap_err("reading messages"))?;
        s.messages += 1;
        first_ns = first_ns.min(m.log_time);
        last_ns = last_ns.max(m.log_time);
        let i = *channel_index.entry(m.channel.id).or_insert_with(|| {
            s.channels.push(ChannelSummary {
                topic: m.channel.topic.clone(),
                schema: m
                    .channel
                    .schema
                    .as_ref()
                    .map(|x| x.name.clone())
                    .unwrap_or_default(),
                message_encoding: m.channel.message_encoding.clone(),
                messages: 0,
            });
            s.channels.len() - 1
        });
        s.channels[i].messages += 1;
        let time_s = m.log_time as f64 * 1e-9;
        let json_err = |source| RecordError::Json {
            path: path.into(),
            topic: m.channel.topic.clone(),
            source,
        };
        match m.channel.topic.as_str() {
            TOPIC_TF => {
                s.frames += 1;
                let tf: Transforms = serde_json::from_slice(&m.data).map_err(json_err)?;
                for t in tf.transforms {
                    let robot = t.child_frame_id.split('/').next().unwrap_or_default();
                    if !s.robots.iter().any(|r| r == robot) {
                        s.robots.push(robot.to_string());
                    }
                }
            }
            TOPIC_METRICS => {
                let value: Value = serde_json::from_slice(&m.data).map_err(json_err)?;
                let metrics = s.metrics.get_or_insert_with(|| MetricsSummary {
                    messages: 0,
                    last: Value::Null,
                    fields: BTreeMap::new(),
                });
                metrics.messages += 1;
                accumulate(&mut metrics.fields, "", &value);
                metrics.last = value;
            }
            TOPIC_EVENTS => {
                s.events_total += 1;
                if s.events.len() < MAX_EVENTS {
                    let log: LogText = serde_json::from_slice(&m.data).map_err(json_err)?;
                    s.events.push(EventSummary {
                        time_s,
                        text: log.message,
                    });
                }
            }
            _ => {}
        }
    }
    if s.messages > 0 {
        s.start_s = first_ns as f64 * 1e-9;
        s.end_s = last_ns as f64 * 1e-9;
        s.duration_s = (last_ns - first_ns) as f64 * 1e-9;
    }
    if let Some(m) = &mut s.metrics {
        for f in m.fields.values_mut() {
            f.mean /= f.count as f64;
        }
    }
    Ok(s)
}

/// Adds every number under `value` to `fields` (mean holds the running sum
/// until [`summarize`] divides it).
fn accumulate(fields: &mut BTreeMap<String, FieldStats>, prefix: &str, value: &Value) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                accumulate(fields, &key, v);
            }
        }
        Value::Number(n) => {
            let Some(x) = n.as_f64() else { return };
            let f = fields.entry(prefix.to_string()).or_insert(FieldStats {
                count: 0,
                min: f64::INFINITY,
                max: f64::NEG_INFINITY,
                mean: 0.0,
            });
            f.count += 1;
            f.min = f.min.min(x);
            f.max = f.max.max(x);
            f.mean += x;
        }
        _ => {}
    }
}

impl std::fmt::Display for ReplaySummary {
    /// The human-readable report `striker replay` prints.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{}", self.path.display())?;
        let robots = self.robots.join(", ");
        writeln!(
            f,
            "  {:.3} s, {} frames, {} messages, robots: {robots}",
            self.duration_s, self.frames, self.messages
        )?;
        for c in &self.channels {
            writeln!(
                f,
                "  {:<10} {:<24} {:>8} msgs",
                c.topic, c.schema, c.messages
            )?;
        }
        if let Some(m) = &self.metrics {
            writeln!(f, "  metrics ({} msgs):", m.messages)?;
            for (k, v) in &m.fields {
                let (min, max, mean) = (v.min, v.max, v.mean);
                writeln!(
                    f,
                    "    {k:<24} min {min:<12.6} max {max:<12.6} mean {mean:.6}"
                )?;
            }
        }
        writeln!(f, "  events ({} total):", self.events_total)?;
        for e in &self.events {
            writeln!(f, "    {:>9.3} s  {}", e.time_s, e.text)?;
        }
        Ok(())
    }
}
