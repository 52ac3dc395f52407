//! MCAP recordings of bouts that Foxglove plays back in 3D, and their
//! summary for `striker replay FILE.mcap`.
//!
//! A [`Recorder`] writes four JSON-encoded channels, each with a
//! `jsonschema` schema, chunked and zstd-compressed:
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransforms` | every frame: `world` → `{robot}/{link}` for every link |
//! | `/scene` | `foxglove.SceneUpdate` | ground plate + one entity per robot per link |
//! | `/metrics` | `striker.StepMetrics` | any JSON object per step (numbers plot as `/metrics.field`) |
//! | `/events` | `foxglove.Log` | hits, falls, bout end (level INFO) |
//!
//! **Units and frames.** Metres, z up, right-handed. The fixed frame is
//! `world` ([`RecorderConfig::fixed_frame`]); link frame `{robot}/{link}` is
//! the link's origin as computed by [`Kinematics`](crate::robot::Kinematics).
//! Quaternions are Foxglove's `{x, y, z, w}`. Times are seconds of sim time
//! given by the caller: message `log_time` = `publish_time` = round(t·1e9) ns,
//! and time fields inside messages are `{"sec", "nsec"}` of the same instant.
//!
//! **Why the scene is static and frame-locked.** Each link entity has
//! `frame_id` = `{robot}/{link}`, `frame_locked: true` and lifetime 0, and
//! carries the link's colliders in the link frame; motion comes only from
//! `/tf`. Foxglove then moves the drawn robots with the transforms at
//! whatever time the playhead is, interpolation included, while each frame
//! costs only ~60 transforms instead of a re-sent scene. The whole scene is
//! one `SceneUpdate` (so restoring "the last message on `/scene`" after a
//! seek restores every entity), and it is re-sent every
//! [`RecorderConfig::scene_refresh_s`] (1 s), so a viewer that joins or
//! seeks with a bounded look-back, or a file cut from a longer one, still
//! shows the robots within a second. A capsule collider is drawn as a
//! cylinder plus two end spheres (Foxglove has no capsule primitive).
//!
//! ```no_run
//! use striker_sim::record::{Recorder, RobotVisual, summarize};
//! use striker_sim::robot::{g1, Kinematics, RobotPose};
//! # fn main() -> Result<(), striker_sim::record::RecordError> {
//! let model = g1();
//! let (z, q) = model.keyframe("home").unwrap();
//! let pose = RobotPose { root_pos: [0.0, 0.0, z].into(), root_quat: Default::default(), joints: q };
//! let links = Kinematics::new(&model).forward(&pose);
//! let path = std::path::Path::new("bout.mcap");
//! let mut rec = Recorder::create(path, &model, &[RobotVisual { name: "g1".into(), color: [0.8, 0.1, 0.1, 1.0] }])?;
//! rec.write_frame(0.0, &[&links])?;
//! rec.write_metrics(0.0, &serde_json::json!({"reward": 0.5}))?;
//! rec.write_event(0.0, "bout start")?;
//! rec.finish()?;
//! println!("{}", summarize(path)?);
//! # Ok(()) }
//! ```

mod config;
mod error;
mod foxglove;
mod schema;
mod summary;
mod writer;

pub use config::{RecorderConfig, RobotVisual};
pub use error::RecordError;
pub use schema::{FRAME_TRANSFORMS, LOG, SCENE_UPDATE, STEP_METRICS};
pub use summary::{
    ChannelSummary, EventSummary, FieldStats, MAX_EVENTS, MetricsSummary, ReplaySummary, summarize,
};
pub use writer::{Recorder, TOPIC_EVENTS, TOPIC_METRICS, TOPIC_SCENE, TOPIC_TF};
