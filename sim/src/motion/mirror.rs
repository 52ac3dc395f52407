//! Left-right mirroring across the sagittal (x-z) plane.
//!
//! The reflection is `M = diag(1, -1, 1)`. A point `p` maps to `M p`; a
//! rotation `R` to `M R M`, which for a quaternion `(w, x, y, z)` is
//! `(w, -x, y, -z)`; an angular velocity (an axial vector) to `-M ω =
//! (-ωx, ωy, -ωz)`. A hinge rotation `R(a, q)` in a link frame maps to
//! `R(-M a, q)` in the mirrored frame, so joint `i` becomes its partner `j`
//! (the joint whose name swaps `left`/`right`; unpaired joints are their own
//! partner) with angle `s_i q_i`, where `s_i = a_j · (-M a_i) = ±1`: axes
//! along y keep their sign (pitch, knee, elbow), axes along x or z flip it
//! (roll, yaw). The table is derived from the model and checked: partners
//! must exist, have mirrored axes and mirrored link origins.

use super::clip::{MotionClip, MotionFrame};
use super::error::MotionError;
use crate::robot::{RobotModel, quat_wxyz};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Tolerance on `|a_j · (-M a_i)| = 1` and on mirrored link origins
/// (m). The G1 description is symmetric to ~1e-5 m (the shoulder origins
/// are at y = +0.10022 / −0.10021), so link origins are checked to 1e-4 m.
pub const MIRROR_TOLERANCE: f64 = 1e-4;

/// Suffix appended to the name of a mirrored clip.
pub const MIRROR_SUFFIX: &str = "_mirror";

/// The reflection `M = diag(1, -1, 1)` applied to a vector.
pub fn mirror_point(p: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(p.x, -p.y, p.z)
}

/// An axial vector (angular velocity) under the reflection: `-M ω`.
pub fn mirror_axial(w: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-w.x, w.y, -w.z)
}

/// A rotation under the reflection: `M R M`, `(w, x, y, z) → (w, -x, y, -z)`.
pub fn mirror_quat(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(Quaternion::new(q.w, -q.i, q.j, -q.k))
}

/// Swaps `left` and `right` in a name (e.g. `left_knee_link` ↔
/// `right_knee_link`); other names are returned unchanged.
pub fn mirror_name(name: &str) -> String {
    const MARK: &str = "\u{0}";
    name.replace("left", MARK)
        .replace("right", "left")
        .replace(MARK, "right")
}

/// Which joint each joint becomes under mirroring, and with which sign.
#[derive(Clone, Debug, PartialEq)]
pub struct MirrorTable {
    /// `partner[i]`: the joint that joint `i`'s angle moves to.
    pub partner: Vec<usize>,
    /// `sign[i]`: `+1` for y-axis joints, `-1` for x/z-axis joints.
    pub sign: Vec<f64>,
}

impl MirrorTable {
    /// Derives and checks the table from the model's names, axes and
    /// link origins (module doc).
    pub fn new(model: &RobotModel) -> Result<MirrorTable, MotionError> {
        let fail = |message: String| MotionError::NotMirrorable {
            robot: model.name.clone(),
            message,
        };
        for link in &model.links {
            let twin_name = mirror_name(&link.name);
            let twin = model.link_index(&twin_name).ok_or_else(|| {
                fail(format!("link `{}` has no partner `{twin_name}`", link.name))
            })?;
            let (p, t) = (
                Vector3::from(link.pos),
                Vector3::from(model.links[twin].pos),
            );
            if (mirror_point(&p) - t).norm() > MIRROR_TOLERANCE && link.parent.is_some() {
                return Err(fail(format!(
                    "link `{}` origin {p:?} is not the mirror of `{twin_name}` {t:?}",
                    link.name
                )));
            }
            let (r, rt) = (quat_wxyz(link.quat), quat_wxyz(model.links[twin].quat));
            if mirror_quat(&r).angle_to(&rt) > MIRROR_TOLERANCE {
                return Err(fail(format!(
                    "link `{}` orientation is not the mirror of `{twin_name}`",
                    link.name
                )));
            }
        }
        let joints: Vec<_> = model.joints().collect();
        let mut table = MirrorTable {
            partner: Vec::with_capacity(joints.len()),
            sign: Vec::with_capacity(joints.len()),
        };
        for joint in &joints {
            let twin_name = mirror_name(&joint.name);
            let j = model.joint_index(&twin_name).ok_or_else(|| {
                fail(format!(
                    "joint `{}` has no partner `{twin_name}`",
                    joint.name
                ))
            })?;
            let dot = Vector3::from(joints[j].axis).dot(&mirror_axial(&Vector3::from(joint.axis)));
            if (dot.abs() - 1.0).abs() > MIRROR_TOLERANCE {
                return Err(fail(format!(
                    "joint `{}` axis {:?} does not mirror onto `{twin_name}` axis {:?}",
                    joint.name, joint.axis, joints[j].axis
                )));
            }
            table.partner.push(j);
            table.sign.push(dot.signum());
        }
        Ok(table)
    }

    /// Mirrors a joint-space vector (angles or velocities).
    pub fn mirror_joints(&self, q: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; q.len()];
        for (i, v) in q.iter().enumerate() {
            out[self.partner[i]] = self.sign[i] * v;
        }
        out
    }

    /// Mirrors one frame: root, joints and all velocities.
    pub fn mirror_frame(&self, f: &MotionFrame) -> MotionFrame {
        MotionFrame {
            root_pos: mirror_point(&f.root_pos),
            root_quat: mirror_quat(&f.root_quat),
            joints: self.mirror_joints(&f.joints),
            root_lin_vel: mirror_point(&f.root_lin_vel),
            root_ang_vel: mirror_axial(&f.root_ang_vel),
            joint_vel: self.mirror_joints(&f.joint_vel),
        }
    }

    /// Mirrors a whole clip; the name gets [`MIRROR_SUFFIX`].
    pub fn mirror_clip(&self, clip: &MotionClip) -> MotionClip {
        MotionClip {
            name: format!("{}{MIRROR_SUFFIX}", clip.name),
            fps: clip.fps,
            frames: clip.frames.iter().map(|f| self.mirror_frame(f)).collect(),
        }
    }
}

impl MotionClip {
    /// The left-right mirror image (orthodox ↔ southpaw), named
    /// `<name>_mirror`. Panics if the model is not mirror-symmetric (see
    /// [`MirrorTable::new`], which reports why); the built-in G1 is.
    pub fn mirrored(&self, model: &RobotModel) -> MotionClip {
        match MirrorTable::new(model) {
            Ok(table) => table.mirror_clip(self),
            Err(e) => panic!("{e}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::g1;

    #[test]
    fn names_swap_sides() {
        assert_eq!(mirror_name("left_hip_roll_joint"), "right_hip_roll_joint");
        assert_eq!(mirror_name("right_elbow_link"), "left_elbow_link");
        assert_eq!(mirror_name("waist_yaw_joint"), "waist_yaw_joint");
    }

    #[test]
    fn g1_table_swaps_sides_and_flips_roll_and_yaw() {
        let m = g1();
        let t = MirrorTable::new(&m).expect("G1 is mirror-symmetric");
        let idx = |n: &str| m.joint_index(n).expect("joint");
        let pairs = [
            ("left_hip_pitch_joint", "right_hip_pitch_joint", 1.0),
            ("left_hip_roll_joint", "right_hip_roll_joint", -1.0),
            ("left_hip_yaw_joint", "right_hip_yaw_joint", -1.0),
            ("left_knee_joint", "right_knee_joint", 1.0),
            ("left_ankle_roll_joint", "right_ankle_roll_joint", -1.0),
            ("waist_yaw_joint", "waist_yaw_joint", -1.0),
            ("waist_roll_joint", "waist_roll_joint", -1.0),
            ("waist_pitch_joint", "waist_pitch_joint", 1.0),
            ("right_shoulder_yaw_joint", "left_shoulder_yaw_joint", -1.0),
            ("right_elbow_joint", "left_elbow_joint", 1.0),
            ("left_wrist_yaw_joint", "right_wrist_yaw_joint", -1.0),
        ];
        for (a, b, s) in pairs {
            assert_eq!((t.partner[idx(a)], t.sign[idx(a)]), (idx(b), s), "{a}");
        }
        // The G1's ranges are mirror images too: a mirrored in-range pose
        // stays in range.
        let joints: Vec<_> = m.joints().collect();
        for (i, j) in joints.iter().enumerate() {
            let p = joints[t.partner[i]];
            let [lo, hi] = j.range.map(|v| v * t.sign[i]);
            assert!(
                (lo.min(hi) - p.range[0]).abs() < 1e-9 && (lo.max(hi) - p.range[1]).abs() < 1e-9,
                "{}",
                j.name
            );
        }
    }
}
