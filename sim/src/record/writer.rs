//! [`Recorder`]: writes a bout as an MCAP file Foxglove plays back in 3D.

use super::config::{RecorderConfig, RobotVisual, check_robots};
use super::error::{RecordError, json_kind};
use super::foxglove::{self as fx, nanos};
use super::schema;
use crate::robot::{Link, RobotModel};
use nalgebra::Isometry3;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Topics written by every recording.
pub const TOPIC_TF: &str = "/tf";
pub const TOPIC_SCENE: &str = "/scene";
pub const TOPIC_METRICS: &str = "/metrics";
pub const TOPIC_EVENTS: &str = "/events";

/// Name put in the `name` field of `/events` log messages.
const LOG_NAME: &str = "striker";

/// Writes frames, metrics and events of one bout to an MCAP file.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    config: RecorderConfig,
    robots: Vec<RobotVisual>,
    links: Vec<Link>,
    /// `frames[robot][link]` = `"{robot}/{link}"`.
    frames: Vec<Vec<String>>,
    /// (channel id, next sequence number) for tf, scene, metrics, events.
    channels: [(u16, u32); 4],
    last_scene_ns: Option<u64>,
}

const TF: usize = 0;
const SCENE: usize = 1;
const METRICS: usize = 2;
const EVENTS: usize = 3;

impl Recorder {
    /// Creates `path` (truncating it) with default [`RecorderConfig`].
    pub fn create(
        path: &Path,
        model: &RobotModel,
        robots: &[RobotVisual],
    ) -> Result<Recorder, RecordError> {
        Self::create_with_config(path, model, robots, RecorderConfig::default())
    }

    /// Creates `path` and writes the schemas and channels.
    pub fn create_with_config(
        path: &Path,
        model: &RobotModel,
        robots: &[RobotVisual],
        config: RecorderConfig,
    ) -> Result<Recorder, RecordError> {
        check_robots(path, robots)?;
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.into(),
            op: "create",
            source,
        })?;
        let mcap_err = |what: &str| {
            let what = what.to_string();
            move |source| RecordError::Mcap {
                path: path.into(),
                what,
                source,
            }
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // Chunks are small; worker threads would only compete with the sim.
            .compression_threads(0)
            .profile("")
            .library(concat!("striker-sim ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_err("writing header"))?;
        let mut channels = [(0u16, 0u32); 4];
        let specs = [
            (
                TOPIC_TF,
                schema::FRAME_TRANSFORMS,
                schema::frame_transforms(),
            ),
            (TOPIC_SCENE, schema::SCENE_UPDATE, schema::scene_update()),
            (TOPIC_METRICS, schema::STEP_METRICS, schema::step_metrics()),
            (TOPIC_EVENTS, schema::LOG, schema::log()),
        ];
        for (slot, (topic, name, body)) in channels.iter_mut().zip(specs) {
            let body = serde_json::to_vec(&body).map_err(|source| RecordError::Json {
                path: path.into(),
                topic: topic.into(),
                source,
            })?;
            let schema_id = writer
                .add_schema(name, "jsonschema", &body)
                .map_err(mcap_err(&format!("adding schema {name}")))?;
            let id = writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(mcap_err(&format!("adding channel {topic}")))?;
            *slot = (id, 0);
        }
        let frames = robots
            .iter()
            .map(|r| {
                let names = model.links.iter();
                names.map(|l| format!("{}/{}", r.name, l.name)).collect()
            })
            .collect();
        Ok(Recorder {
            path: path.into(),
            writer,
            config,
            robots: robots.to_vec(),
            links: model.links.clone(),
            frames,
            channels,
            last_scene_ns: None,
        })
    }

    /// One frame: link world poses for each robot (outer = robot in the
    /// order given to `create`, inner = link in model order). Writes `/tf`,
    /// and `/scene` on the first frame and every `scene_refresh_s`.
    pub fn write_frame(
        &mut self,
        time_s: f64,
        links: &[&[Isometry3<f64>]],
    ) -> Result<(), RecordError> {
        let ns = self.check_time(time_s)?;
        let bad_frame = |what: String| RecordError::BadFrame {
            path: self.path.clone(),
            time_s,
            what,
        };
        if links.len() != self.robots.len() {
            let n = self.robots.len();
            return Err(bad_frame(format!("{} robots, expected {n}", links.len())));
        }
        let mut transforms = Vec::with_capacity(links.len() * self.links.len());
        for (r, poses) in links.iter().enumerate() {
            if poses.len() != self.links.len() {
                let (name, n) = (&self.robots[r].name, self.links.len());
                let got = poses.len();
                return Err(bad_frame(format!(
                    "robot {name}: {got} link poses, expected {n}"
                )));
            }
            for (frame, iso) in self.frames[r].iter().zip(poses.iter()) {
                let t = iso.translation.vector;
                let q = iso.rotation.coords;
                if let Some(&value) = t.iter().chain(q.iter()).find(|v| !v.is_finite()) {
                    return Err(RecordError::NonFinite {
                        path: self.path.clone(),
                        time_s,
                        what: format!("{frame} pose"),
                        value,
                    });
                }
                transforms.push(fx::frame_transform(
                    ns,
                    &self.config.fixed_frame,
                    frame,
                    iso,
                ));
            }
        }
        self.write(TF, ns, &serde_json::json!({ "transforms": transforms }))?;
        let refresh_ns = nanos(self.config.scene_refresh_s.max(0.0));
        let due = match self.last_scene_ns {
            None => true,
            Some(last) => ns < last || ns - last >= refresh_ns,
        };
        if due {
            let scene = self.scene(ns);
            self.write(SCENE, ns, &scene)?;
            self.last_scene_ns = Some(ns);
        }
        Ok(())
    }

    /// Per-step metrics or contacts on `/metrics`: any JSON object.
    pub fn write_metrics(
        &mut self,
        time_s: f64,
        value: &serde_json::Value,
    ) -> Result<(), RecordError> {
        let ns = self.check_time(time_s)?;
        if !value.is_object() {
            return Err(RecordError::MetricsNotObject {
                path: self.path.clone(),
                time_s,
                kind: json_kind(value),
            });
        }
        self.write(METRICS, ns, value)
    }

    /// A `foxglove.Log` (level INFO) on `/events`: hits, falls, bout end.
    pub fn write_event(&mut self, time_s: f64, text: &str) -> Result<(), RecordError> {
        let ns = self.check_time(time_s)?;
        self.write(EVENTS, ns, &fx::log(ns, LOG_NAME, text))
    }

    /// Writes the summary and footer and flushes the file.
    pub fn finish(self) -> Result<(), RecordError> {
        let Recorder {
            path, mut writer, ..
        } = self;
        writer.finish().map_err(|source| RecordError::Mcap {
            path: path.clone(),
            what: "writing summary".into(),
            source,
        })?;
        writer
            .into_inner()
            .into_inner()
            .map_err(|e| RecordError::Io {
                path: path.clone(),
                op: "flush",
                source: e.into_error(),
            })?
            .sync_all()
            .map_err(|source| RecordError::Io {
                path,
                op: "sync",
                source,
            })
    }

    /// The whole scene in one message: ground plus one entity per robot
    /// link. One message, so a player that restores "the last message on
    /// `/scene`" after a seek restores everything.
    fn scene(&self, ns: u64) -> serde_json::Value {
        let c = &self.config;
        let mut entities = vec![fx::ground_entity(
            ns,
            &c.fixed_frame,
            c.ground_size_m,
            c.ground_thickness_m,
        )];
        for (robot, frames) in self.robots.iter().zip(&self.frames) {
            for (link, frame) in self.links.iter().zip(frames) {
                entities.push(fx::link_entity(ns, frame, link, robot.color));
            }
        }
        serde_json::json!({ "deletions": [], "entities": entities })
    }

    fn check_time(&self, time_s: f64) -> Result<u64, RecordError> {
        // 1.8e10 s ≈ u64::MAX ns.
        if time_s.is_finite() && (0.0..1.8e10).contains(&time_s) {
            Ok(nanos(time_s))
        } else {
            Err(RecordError::NonFinite {
                path: self.path.clone(),
                time_s,
                what: "time".into(),
                value: time_s,
            })
        }
    }

    fn write(
        &mut self,
        slot: usize,
        ns: u64,
        value: &serde_json::Value,
    ) -> Result<(), RecordError> {
        let topic = [TOPIC_TF, TOPIC_SCENE, TOPIC_METRICS, TOPIC_EVENTS][slot];
        let data = serde_json::to_vec(value).map_err(|source| RecordError::Json {
            path: self.path.clone(),
            topic: topic.into(),
            source,
        })?;
        let (channel_id, sequence) = self.channels[slot];
        self.channels[slot].1 = sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(|source| RecordError::Mcap {
                path: self.path.clone(),
                what: format!("writing {topic}"),
                source,
            })
    }
}
