//! The embedded boxing library, generated from keyframes.
//!
//! Each clip is a list of [`Key`]s: upper-body joint angles, a pelvis
//! offset and yaw relative to the guard stance, and each foot's (x, y)
//! offset from its guard position. A foot whose offset changes between two
//! keys swings: it lifts by `STEP_LIFT · 4s(1 − s)` (peak at mid-step);
//! otherwise it is planted. Between keys every
//! channel follows minimum-jerk easing `s(u) = 10u³ − 15u⁴ + 6u⁵`, so
//! velocity (and acceleration) is zero at every key and clips chain. Every
//! clip starts and ends in the guard stance (possibly translated in x).
//!
//! The legs are not keyframed: per 50 Hz frame, a damped least-squares IK
//! ([`LegIk`]) sets hip/knee/ankle so that each foot (`*_ankle_roll_link`)
//! is flat, faces +x and sits at its target; a foot on the ground has its
//! lowest collider point (`link_min_z`) at z = 0. The robot faces +x and
//! stands orthodox (left foot and left hand lead); `_mirror` clips are the
//! southpaw versions.
//!
//! **Held-out split.** [`HELD_OUT_CLIPS`] (`hook`, `step_out`) and their
//! mirrors are never trained on by default ([`BuiltinSplit`],
//! [`MotionLibrary::builtin_split`]); evaluation reports them apart.

use super::clip::{CONTROL_FPS, MotionClip};
use super::error::MotionError;
use super::ik::LegIk;
use super::keys::{
    CLIPS, GUARD_ARMS, Key, STANCE_HALF_LENGTH, STANCE_HALF_WIDTH, STANCE_SINK, STEP_LIFT,
};
use super::library::MotionLibrary;
use super::mirror::MIRROR_SUFFIX;
use crate::robot::{Kinematics, RobotModel, RobotPose, link_min_z};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Names of the two feet links, left then right.
pub const FOOT_LINKS: [&str; 2] = ["left_ankle_roll_link", "right_ankle_roll_link"];
/// The keyframe of the model whose leg bend the guard stance starts from.
const BASE_KEYFRAME: &str = "knees_bent";

/// A generated clip with the contact schedule it was built with.
#[derive(Clone, Debug, PartialEq)]
pub struct BuiltinClip {
    pub clip: MotionClip,
    /// Per frame, `[left, right]`: the foot is planted (on the ground and
    /// not moving) for the whole segment between its two keys.
    pub contacts: Vec<[bool; 2]>,
}

/// Names of the built-in clips: the 8 orthodox clips, then their
/// `_mirror` (southpaw) versions, in [`MotionLibrary::builtin`] order.
pub fn builtin_names() -> Vec<String> {
    let base = CLIPS.iter().map(|(n, _)| n.to_string());
    base.clone()
        .chain(base.map(|n| format!("{n}{MIRROR_SUFFIX}")))
        .collect()
}

/// The held-out split of the built-in library: orthodox clips that
/// `striker train tracker` never trains on (by default), together with
/// their `_mirror` versions, so that no mirrored copy of a held-out clip
/// leaks into training. One punch (`hook`: the lead-hand hook; jab, cross
/// and uppercut stay in training) and one footwork clip (`step_out`:
/// `step_in` stays), so the held-out set asks for the same skills on
/// motions the policy has not seen. The other 6 clips and their mirrors
/// (12 of 16) are the training split.
pub const HELD_OUT_CLIPS: [&str; 2] = ["hook", "step_out"];

/// Which part of the built-in library ([`MotionLibrary::builtin_split`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BuiltinSplit {
    /// Every clip but [`HELD_OUT_CLIPS`] and their mirrors (12 clips).
    Train,
    /// [`HELD_OUT_CLIPS`] and their mirrors (4 clips).
    HeldOut,
    /// All 16 clips.
    All,
}

impl BuiltinSplit {
    /// Whether the split holds the built-in clip `name` (a name from
    /// [`builtin_names`]; `_mirror` clips go with their originals).
    pub fn contains(self, name: &str) -> bool {
        let held_out = is_held_out(name);
        match self {
            BuiltinSplit::Train => !held_out,
            BuiltinSplit::HeldOut => held_out,
            BuiltinSplit::All => true,
        }
    }
}

/// Whether `name` is a held-out built-in clip or the mirror of one.
pub fn is_held_out(name: &str) -> bool {
    let base = name.strip_suffix(MIRROR_SUFFIX).unwrap_or(name);
    HELD_OUT_CLIPS.contains(&base)
}

/// The 8 orthodox clips (no mirrors). Panics if the model is not a G1
/// (the keyframes name its joints and links).
pub(crate) fn builtin_library(model: &RobotModel) -> MotionLibrary {
    let clips = CLIPS
        .iter()
        .map(|(name, _)| match builtin_clip(name, model) {
            Ok(c) => c.clip,
            Err(e) => panic!("{e}"),
        })
        .collect();
    MotionLibrary { clips }
}

/// The guard stance: the pose (pelvis at x = y = 0, legs solved so both
/// soles are flat on the ground) and the feet's world positions
/// (ankle-roll link origins), left then right.
pub fn guard_stance(model: &RobotModel) -> Result<(RobotPose, [Vector3<f64>; 2]), MotionError> {
    let fail = |message: String| MotionError::Builtin {
        clip: "guard".into(),
        message,
    };
    let (_, mut joints) = model.keyframe(BASE_KEYFRAME).ok_or_else(|| {
        fail(format!(
            "robot `{}` has no `{BASE_KEYFRAME}` keyframe",
            model.name
        ))
    })?;
    set_joints(model, &mut joints, GUARD_ARMS, "guard")?;
    // Height of the ankle origin above the sole, for a flat foot.
    let foot = model
        .link_index(FOOT_LINKS[0])
        .ok_or_else(|| fail(format!("no link `{}`", FOOT_LINKS[0])))?;
    let sole = -link_min_z(model, foot, &Isometry3::identity());
    let mut pose = RobotPose {
        root_pos: Vector3::zeros(),
        root_quat: UnitQuaternion::identity(),
        joints,
    };
    let links = Kinematics::new(model).forward(&pose);
    pose.root_pos.z = sole - links[foot].translation.z - STANCE_SINK;
    let feet = [1.0, -1.0]
        .map(|side| Vector3::new(side * STANCE_HALF_LENGTH, side * STANCE_HALF_WIDTH, sole));
    for (link, target) in FOOT_LINKS.iter().zip(&feet) {
        let iso = Isometry3::from_parts(Translation3::from(*target), UnitQuaternion::identity());
        LegIk::new(model, link)?
            .solve(&mut pose, &iso)
            .map_err(|m| fail(format!("`{link}` cannot reach its stance: {m}")))?;
    }
    Ok((pose, feet))
}

/// Sets named joints in a joint vector.
fn set_joints(
    model: &RobotModel,
    q: &mut [f64],
    values: &[(&str, f64)],
    clip: &str,
) -> Result<(), MotionError> {
    for (name, v) in values {
        let j = model
            .joint_index(name)
            .ok_or_else(|| MotionError::Builtin {
                clip: clip.into(),
                message: format!("robot `{}` has no joint `{name}`", model.name),
            })?;
        q[j] = *v;
    }
    Ok(())
}

/// Minimum-jerk easing on `[0, 1]`.
fn min_jerk(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
}

/// Generates one built-in clip (orthodox) at [`CONTROL_FPS`].
pub fn builtin_clip(name: &str, model: &RobotModel) -> Result<BuiltinClip, MotionError> {
    let fail = |message: String| MotionError::Builtin {
        clip: name.into(),
        message,
    };
    let keys: &[Key] = CLIPS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, k)| *k)
        .ok_or_else(|| {
            fail(format!(
                "unknown clip; known: {}",
                builtin_names().join(", ")
            ))
        })?;
    let (guard, feet) = guard_stance(model)?;
    // Every key's full upper-body joint vector (guard plus overrides).
    let mut key_joints = Vec::with_capacity(keys.len());
    for k in keys {
        let mut q = guard.joints.clone();
        set_joints(model, &mut q, k.joints, name)?;
        key_joints.push(q);
    }
    let legs = [
        LegIk::new(model, FOOT_LINKS[0])?,
        LegIk::new(model, FOOT_LINKS[1])?,
    ];
    let duration = keys.last().map_or(0.0, |k| k.t);
    let n = (duration * CONTROL_FPS).round() as usize + 1;
    let mut poses = Vec::with_capacity(n);
    let mut contacts = Vec::with_capacity(n);
    let mut pose = guard.clone();
    // Upper body: everything but the 12 leg joints (set by IK below).
    let leg_joints: Vec<usize> = legs.iter().flat_map(|l| l.joint_indices()).collect();
    for i in 0..n {
        let t = i as f64 / CONTROL_FPS;
        let seg = keys
            .windows(2)
            .position(|w| t <= w[1].t + 1e-9)
            .unwrap_or(0);
        let (a, b) = (&keys[seg], &keys[seg + 1]);
        let s = min_jerk((t - a.t) / (b.t - a.t));
        let mix = |x: f64, y: f64| x + (y - x) * s;
        for (j, q) in pose.joints.iter_mut().enumerate() {
            if !leg_joints.contains(&j) {
                *q = mix(key_joints[seg][j], key_joints[seg + 1][j]);
            }
        }
        let pelvis = Vector3::from_fn(|r, _| mix(a.pelvis[r], b.pelvis[r]));
        pose.root_pos = guard.root_pos + pelvis;
        pose.root_quat = UnitQuaternion::from_euler_angles(0.0, 0.0, mix(a.pelvis[3], b.pelvis[3]));
        let mut planted = [false; 2];
        for (side, leg) in legs.iter().enumerate() {
            let (fa, fb) = (a.feet[side], b.feet[side]);
            let moving = fa != fb;
            let lift = if moving {
                STEP_LIFT * 4.0 * s * (1.0 - s)
            } else {
                0.0
            };
            let target = feet[side] + Vector3::new(mix(fa[0], fb[0]), mix(fa[1], fb[1]), lift);
            let iso = Isometry3::from_parts(Translation3::from(target), UnitQuaternion::identity());
            leg.solve(&mut pose, &iso)
                .map_err(|m| fail(format!("frame {i}: {} foot: {m}", ["left", "right"][side])))?;
            planted[side] = !moving;
        }
        poses.push(pose.clone());
        contacts.push(planted);
    }
    Ok(BuiltinClip {
        clip: MotionClip::from_poses(name, CONTROL_FPS, poses),
        contacts,
    })
}
