//! What a recording draws and how: [`RobotVisual`] per robot and the
//! [`RecorderConfig`] of the whole file.

use super::error::RecordError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How one robot is drawn and named in a recording.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotVisual {
    /// Frame prefix, e.g. `red`, `blue` or `g1`: link frames are
    /// `{name}/{link}`. Non-empty, unique, without `/`.
    pub name: String,
    /// RGBA in 0–1, used for every collider of the robot.
    pub color: [f32; 4],
}

impl RobotVisual {
    /// A tracking rollout: the robot `g1` and its reference, translucent.
    pub fn tracking_pair() -> [RobotVisual; 2] {
        [
            RobotVisual {
                name: "g1".into(),
                color: [0.85, 0.25, 0.2, 1.0],
            },
            RobotVisual {
                name: "reference".into(),
                color: [0.6, 0.6, 0.6, 0.4],
            },
        ]
    }

    /// The two corners of a bout: robot 0 `red`, robot 1 `blue`.
    pub fn bout_pair() -> [RobotVisual; 2] {
        [
            RobotVisual {
                name: "red".into(),
                color: [0.85, 0.15, 0.15, 1.0],
            },
            RobotVisual {
                name: "blue".into(),
                color: [0.15, 0.3, 0.85, 1.0],
            },
        ]
    }
}

/// Recorder settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RecorderConfig {
    /// Fixed frame all link transforms are given in. Default `world`.
    pub fixed_frame: String,
    /// The full scene (all entities in one `SceneUpdate`) is re-sent when
    /// this much record time has passed since the last one, s. Default 1.0.
    pub scene_refresh_s: f64,
    /// Side of the square ground plate drawn at z = 0, m. Default 20.
    pub ground_size_m: f64,
    /// Thickness of the ground plate (its top face is z = 0), m. Default 0.02.
    pub ground_thickness_m: f64,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        RecorderConfig {
            fixed_frame: "world".into(),
            scene_refresh_s: 1.0,
            ground_size_m: 20.0,
            ground_thickness_m: 0.02,
        }
    }
}

/// Checks names are usable as frame prefixes and colours are in 0–1.
pub(crate) fn check_robots(path: &Path, robots: &[RobotVisual]) -> Result<(), RecordError> {
    let bad = |what: String| RecordError::BadRobots {
        path: path.into(),
        what,
    };
    for (i, r) in robots.iter().enumerate() {
        if r.name.is_empty() || r.name.contains('/') {
            return Err(bad(format!(
                "robot {i} name {:?} is empty or contains '/'",
                r.name
            )));
        }
        if robots[..i].iter().any(|o| o.name == r.name) {
            return Err(bad(format!("robot name {:?} appears twice", r.name)));
        }
        if let Some(c) = r.color.iter().find(|c| !(0.0..=1.0).contains(*c)) {
            return Err(bad(format!(
                "robot {:?} color component {c} outside 0..=1",
                r.name
            )));
        }
    }
    Ok(())
}
