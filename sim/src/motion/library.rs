//! [`MotionLibrary`]: a set of clips at the control rate, loaded from CSV
//! files, a directory of them, a cache file, or the built-in boxing set;
//! and [`inspect`], the per-clip summary the CLI prints.

use super::builtin::{BuiltinSplit, builtin_library};
use super::cache::{CACHE_MAGIC, read_cache};
use super::clip::{MotionClip, SEAM_LIMIT_RAD};
use super::csv::load_lafan_csv;
use super::error::MotionError;
use super::mirror::MirrorTable;
use crate::robot::RobotModel;
use serde::Serialize;
use std::path::Path;

/// Distance to a joint limit under which a frame counts as "near the
/// limit" in [`ClipSummary::frames_near_limits`], rad.
pub const NEAR_LIMIT_MARGIN: f64 = 0.02;

/// A list of clips, every one at [`super::CONTROL_FPS`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotionLibrary {
    pub clips: Vec<MotionClip>,
}

impl MotionLibrary {
    /// The embedded boxing set (guard, jab, cross, hook, uppercut, slip,
    /// step_in, step_out) followed by their `_mirror` (southpaw) versions,
    /// in the order of [`super::builtin_names`].
    pub fn builtin(model: &RobotModel) -> MotionLibrary {
        builtin_library(model).with_mirrors(model)
    }

    /// The part `split` of [`Self::builtin`], in the same order: the
    /// training split (12 clips), the held-out split
    /// ([`super::HELD_OUT_CLIPS`] and their mirrors, 4 clips) or all 16.
    pub fn builtin_split(model: &RobotModel, split: BuiltinSplit) -> MotionLibrary {
        let mut lib = Self::builtin(model);
        lib.clips.retain(|c| split.contains(&c.name));
        lib
    }

    /// Loads a `.csv` file, a directory of `.csv` files (sorted by name,
    /// not recursive) or a cache file (recognised by its magic bytes).
    pub fn load(path: &Path, model: &RobotModel) -> Result<MotionLibrary, MotionError> {
        if path.is_dir() {
            let entries = std::fs::read_dir(path).map_err(|e| MotionError::io(path, e))?;
            let mut files = Vec::new();
            for entry in entries {
                let p = entry.map_err(|e| MotionError::io(path, e))?.path();
                if p.is_file() && is_csv(&p) {
                    files.push(p);
                }
            }
            if files.is_empty() {
                return Err(MotionError::UnknownFormat {
                    path: path.display().to_string(),
                    what: "directory holds no .csv files".into(),
                });
            }
            files.sort();
            let clips = files
                .iter()
                .map(|f| load_lafan_csv(f, model))
                .collect::<Result<_, _>>()?;
            return Ok(MotionLibrary { clips });
        }
        if is_csv(path) {
            return Ok(MotionLibrary {
                clips: vec![load_lafan_csv(path, model)?],
            });
        }
        let mut head = [0u8; 6];
        let mut file = std::fs::File::open(path).map_err(|e| MotionError::io(path, e))?;
        let is_cache =
            std::io::Read::read_exact(&mut file, &mut head).is_ok() && &head == CACHE_MAGIC;
        if !is_cache {
            return Err(MotionError::UnknownFormat {
                path: path.display().to_string(),
                what: "neither a .csv file, a directory, nor a STKMOT cache".into(),
            });
        }
        read_cache(path)
    }

    /// Appends the mirror image of every clip (after all originals). Panics
    /// if the model is not mirror-symmetric (see [`MirrorTable::new`]).
    pub fn with_mirrors(mut self, model: &RobotModel) -> Self {
        let table = match MirrorTable::new(model) {
            Ok(t) => t,
            Err(e) => panic!("{e}"),
        };
        let mirrors: Vec<_> = self.clips.iter().map(|c| table.mirror_clip(c)).collect();
        self.clips.extend(mirrors);
        self
    }

    /// Evaluation clips of `seconds` each, one per clip of the library:
    /// clip i, then each time the next clip in library order (wrapping)
    /// whose first pose meets the last one within [`SEAM_LIMIT_RAD`] (so
    /// the built-in clips chain with their own stance, mirrors with
    /// mirrors), played back to back with [`MotionClip::chain`] until
    /// `seconds` are covered, then cut there. Named `chain_{first clip}`.
    pub fn chained(&self, seconds: f64) -> Result<MotionLibrary, MotionError> {
        let n = self.clips.len();
        let meets = |a: &MotionClip, b: &MotionClip| {
            let (end, start) = (&a.frames[a.frames.len() - 1].joints, &b.frames[0].joints);
            end.iter()
                .zip(start)
                .all(|(x, y)| (x - y).abs() <= SEAM_LIMIT_RAD)
        };
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let mut order = vec![i];
            let mut total = self.clips[i].duration();
            while total < seconds {
                let last = *order.last().expect("starts with clip i");
                // The next clip that fits; if none does, `chain` names the seam.
                let next = (1..=n)
                    .map(|k| (last + k) % n)
                    .find(|&j| meets(&self.clips[last], &self.clips[j]))
                    .unwrap_or((last + 1) % n);
                total += self.clips[next].duration();
                order.push(next);
            }
            let parts: Vec<&MotionClip> = order.iter().map(|&k| &self.clips[k]).collect();
            let clip = MotionClip::chain(format!("chain_{}", self.clips[i].name), &parts)?;
            out.push(clip.slice(0.0, seconds.min(clip.duration()))?);
        }
        Ok(MotionLibrary { clips: out })
    }

    /// A clip by name.
    pub fn get(&self, name: &str) -> Option<&MotionClip> {
        self.clips.iter().find(|c| c.name == name)
    }
}

fn is_csv(p: &Path) -> bool {
    p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"))
}

/// The range one joint covers in a clip.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointRange {
    pub joint: String,
    /// rad.
    pub min: f64,
    /// rad.
    pub max: f64,
}

/// What `striker motion inspect` reports about a clip.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClipSummary {
    pub name: String,
    pub frames: usize,
    pub fps: f64,
    pub duration_s: f64,
    /// Per joint, in model order.
    pub joints: Vec<JointRange>,
    /// Length of the root's path, `Σ ‖p[i+1] − p[i]‖`, m.
    pub root_path_length_m: f64,
    /// Largest `|q̇|` over all joints and frames, rad/s.
    pub max_joint_velocity: f64,
    /// The joint where [`Self::max_joint_velocity`] occurs.
    pub max_joint_velocity_joint: String,
    /// Frames where some joint is within [`NEAR_LIMIT_MARGIN`] of (or
    /// beyond) its range.
    pub frames_near_limits: usize,
}

/// Summarises a clip against the model's joint names and limits.
pub fn inspect(clip: &MotionClip, model: &RobotModel) -> ClipSummary {
    let joints: Vec<_> = model.joints().collect();
    let mut ranges: Vec<JointRange> = joints
        .iter()
        .map(|j| JointRange {
            joint: j.name.clone(),
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        })
        .collect();
    let (mut vmax, mut vjoint, mut near) = (0.0_f64, String::new(), 0);
    for f in &clip.frames {
        let mut is_near = false;
        for (i, (q, v)) in f
            .joints
            .iter()
            .zip(&f.joint_vel)
            .enumerate()
            .take(joints.len())
        {
            ranges[i].min = ranges[i].min.min(*q);
            ranges[i].max = ranges[i].max.max(*q);
            let [lo, hi] = joints[i].range;
            is_near |= q - lo < NEAR_LIMIT_MARGIN || hi - q < NEAR_LIMIT_MARGIN;
            if v.abs() > vmax {
                vmax = v.abs();
                vjoint = joints[i].name.clone();
            }
        }
        near += usize::from(is_near);
    }
    let path = clip
        .frames
        .windows(2)
        .map(|w| (w[1].root_pos - w[0].root_pos).norm())
        .sum();
    ClipSummary {
        name: clip.name.clone(),
        frames: clip.frames.len(),
        fps: clip.fps,
        duration_s: clip.duration(),
        joints: ranges,
        root_path_length_m: path,
        max_joint_velocity: vmax,
        max_joint_velocity_joint: vjoint,
        frames_near_limits: near,
    }
}
