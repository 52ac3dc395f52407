//! Sampling a clip into preallocated buffers: the same interpolation as
//! [`MotionClip::sample`] (lerp, shortest-arc slerp, bit for bit), without
//! allocating per step.

use nalgebra::UnitQuaternion;
use striker_sim::motion::{MotionClip, MotionFrame};
use striker_sim::robot::RobotPose;

/// A zeroed frame for `joints` joints, to be overwritten by [`sample_into`].
pub(crate) fn empty_frame(joints: usize) -> MotionFrame {
    MotionFrame {
        root_pos: Default::default(),
        root_quat: UnitQuaternion::identity(),
        joints: vec![0.0; joints],
        root_lin_vel: Default::default(),
        root_ang_vel: Default::default(),
        joint_vel: vec![0.0; joints],
    }
}

/// A zeroed pose for `joints` joints.
pub(crate) fn empty_pose(joints: usize) -> RobotPose {
    RobotPose {
        root_pos: Default::default(),
        root_quat: UnitQuaternion::identity(),
        joints: vec![0.0; joints],
    }
}

/// Writes `clip.sample(t)` into `out` (whose vectors have the clip's joint
/// count).
pub(crate) fn sample_into(clip: &MotionClip, t: f64, out: &mut MotionFrame) {
    let last = clip.frames.len() - 1;
    let x = (t.clamp(0.0, clip.duration()) * clip.fps).max(0.0);
    let i = (x.floor() as usize).min(last);
    let a = &clip.frames[i];
    if i == last || x == i as f64 {
        out.root_pos = a.root_pos;
        out.root_quat = a.root_quat;
        out.root_lin_vel = a.root_lin_vel;
        out.root_ang_vel = a.root_ang_vel;
        out.joints.copy_from_slice(&a.joints);
        out.joint_vel.copy_from_slice(&a.joint_vel);
        return;
    }
    let b = &clip.frames[i + 1];
    let s = x - i as f64;
    let lerp = |out: &mut [f64], x: &[f64], y: &[f64]| {
        for ((o, x), y) in out.iter_mut().zip(x).zip(y) {
            *o = x + (y - x) * s;
        }
    };
    out.root_pos = a.root_pos.lerp(&b.root_pos, s);
    out.root_quat = slerp_short(&a.root_quat, &b.root_quat, s);
    lerp(&mut out.joints, &a.joints, &b.joints);
    out.root_lin_vel = a.root_lin_vel.lerp(&b.root_lin_vel, s);
    out.root_ang_vel = a.root_ang_vel.lerp(&b.root_ang_vel, s);
    lerp(&mut out.joint_vel, &a.joint_vel, &b.joint_vel);
}

/// Copies a frame's pose into `out`.
pub(crate) fn pose_into(frame: &MotionFrame, out: &mut RobotPose) {
    out.root_pos = frame.root_pos;
    out.root_quat = frame.root_quat;
    out.joints.copy_from_slice(&frame.joints);
}

/// Slerp along the shorter arc, as the motion library does.
fn slerp_short(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, s: f64) -> UnitQuaternion<f64> {
    let b = if a.coords.dot(&b.coords) < 0.0 {
        UnitQuaternion::new_unchecked(-b.into_inner())
    } else {
        *b
    };
    a.try_slerp(&b, s, 1e-12).unwrap_or(b)
}
