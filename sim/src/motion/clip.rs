//! Clips of root-and-joint trajectories sampled at a fixed rate.
//!
//! A clip of `n` frames at `fps` spans `duration = (n - 1) / fps` seconds;
//! frame `i` is at `t_i = i / fps`. Between frames, [`MotionClip::sample`]
//! lerps positions, joints and velocities and slerps the root orientation
//! (shortest arc: consecutive quaternions are kept in one hemisphere).
//!
//! Velocities are finite differences of the poses, `h = 1 / fps`:
//! central `(x[i+1] - x[i-1]) / 2h` inside, one-sided `(x[1] - x[0]) / h`
//! and `(x[n-1] - x[n-2]) / h` at the ends. The root's angular velocity is
//! in the world frame, from the rotation vector of the quaternion
//! difference: `ω ≈ log(q[b] · q[a]⁻¹) / ((b - a) h)`.

use super::error::MotionError;
use crate::robot::RobotPose;
use nalgebra::{UnitQuaternion, Vector3};

/// Rate of every clip the library hands out: the control rate, Hz.
pub const CONTROL_FPS: f64 = 50.0;

/// Slack when comparing times against a clip's ends, s (absorbs rounding in
/// `duration * fps`).
const TIME_EPS: f64 = 1e-9;

/// One sampled instant of a motion: pose and its time derivative.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionFrame {
    /// World position of the root link, m, z up.
    pub root_pos: Vector3<f64>,
    /// World orientation of the root link.
    pub root_quat: UnitQuaternion<f64>,
    /// Joint angles in model order, rad.
    pub joints: Vec<f64>,
    /// World linear velocity of the root, m/s.
    pub root_lin_vel: Vector3<f64>,
    /// World angular velocity of the root, rad/s.
    pub root_ang_vel: Vector3<f64>,
    /// Joint velocities in model order, rad/s.
    pub joint_vel: Vec<f64>,
}

/// A named motion at a fixed frame rate.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionClip {
    pub name: String,
    /// Frames per second.
    pub fps: f64,
    /// At least one frame.
    pub frames: Vec<MotionFrame>,
}

impl MotionFrame {
    /// The frame's generalised position.
    pub fn pose(&self) -> RobotPose {
        RobotPose {
            root_pos: self.root_pos,
            root_quat: self.root_quat,
            joints: self.joints.clone(),
        }
    }

    /// Interpolates `a` (at `s = 0`) to `b` (at `s = 1`).
    fn interpolate(a: &MotionFrame, b: &MotionFrame, s: f64) -> MotionFrame {
        let lerp = |x: &[f64], y: &[f64]| -> Vec<f64> {
            x.iter().zip(y).map(|(x, y)| x + (y - x) * s).collect()
        };
        MotionFrame {
            root_pos: a.root_pos.lerp(&b.root_pos, s),
            root_quat: slerp_short(&a.root_quat, &b.root_quat, s),
            joints: lerp(&a.joints, &b.joints),
            root_lin_vel: a.root_lin_vel.lerp(&b.root_lin_vel, s),
            root_ang_vel: a.root_ang_vel.lerp(&b.root_ang_vel, s),
            joint_vel: lerp(&a.joint_vel, &b.joint_vel),
        }
    }
}

/// Slerp along the shorter arc (`b` is negated first if `a · b < 0`).
pub(crate) fn slerp_short(
    a: &UnitQuaternion<f64>,
    b: &UnitQuaternion<f64>,
    s: f64,
) -> UnitQuaternion<f64> {
    let b = if a.coords.dot(&b.coords) < 0.0 {
        UnitQuaternion::new_unchecked(-b.into_inner())
    } else {
        *b
    };
    a.try_slerp(&b, s, 1e-12).unwrap_or(b)
}

/// Flips quaternion signs so that consecutive ones have a non-negative dot
/// product (`q` and `-q` are the same rotation; slerp needs one hemisphere).
/// Returns how many were flipped.
pub fn fix_quaternion_signs(quats: &mut [UnitQuaternion<f64>]) -> usize {
    let mut flips = 0;
    for i in 1..quats.len() {
        if quats[i - 1].coords.dot(&quats[i].coords) < 0.0 {
            quats[i] = UnitQuaternion::new_unchecked(-quats[i].into_inner());
            flips += 1;
        }
    }
    flips
}

/// The horizontal part of a root pose: its ground position and heading
/// (yaw), as an isometry of the ground plane.
pub fn ground_pose(
    pos: &Vector3<f64>,
    quat: &nalgebra::UnitQuaternion<f64>,
) -> nalgebra::Isometry3<f64> {
    let (_, _, yaw) = quat.euler_angles();
    nalgebra::Isometry3::new(Vector3::new(pos.x, pos.y, 0.0), Vector3::z() * yaw)
}

impl MotionClip {
    /// Builds a clip from poses sampled at `fps`, fixing quaternion sign
    /// flips and computing velocities by finite differences (module doc).
    /// `poses` must be non-empty; a one-frame clip has zero velocities.
    pub fn from_poses(name: impl Into<String>, fps: f64, poses: Vec<RobotPose>) -> MotionClip {
        let n = poses.len();
        let mut quats: Vec<_> = poses.iter().map(|p| p.root_quat).collect();
        fix_quaternion_signs(&mut quats);
        let h = 1.0 / fps;
        // Neighbours used for the difference at frame i.
        let span = |i: usize| -> (usize, usize) {
            match (i, n) {
                (_, 1) => (0, 0),
                (0, _) => (0, 1),
                (i, n) if i == n - 1 => (n - 2, n - 1),
                (i, _) => (i - 1, i + 1),
            }
        };
        let frames = (0..n)
            .map(|i| {
                let (a, b) = span(i);
                let dt = (b - a) as f64 * h;
                let inv = if dt > 0.0 { 1.0 / dt } else { 0.0 };
                let rot = quats[b] * quats[a].inverse();
                MotionFrame {
                    root_pos: poses[i].root_pos,
                    root_quat: quats[i],
                    joints: poses[i].joints.clone(),
                    root_lin_vel: (poses[b].root_pos - poses[a].root_pos) * inv,
                    root_ang_vel: rot.scaled_axis() * inv,
                    joint_vel: poses[b]
                        .joints
                        .iter()
                        .zip(&poses[a].joints)
                        .map(|(qb, qa)| (qb - qa) * inv)
                        .collect(),
                }
            })
            .collect();
        MotionClip {
            name: name.into(),
            fps,
            frames,
        }
    }

    /// Length in seconds, `(frames - 1) / fps`.
    pub fn duration(&self) -> f64 {
        self.frames.len().saturating_sub(1) as f64 / self.fps
    }

    /// Pose of frame `i`. Panics if `i` is out of range.
    pub fn pose(&self, i: usize) -> RobotPose {
        self.frames[i].pose()
    }

    /// The motion at time `t`, clamped to `[0, duration]`, interpolated
    /// between the two neighbouring frames.
    pub fn sample(&self, t: f64) -> MotionFrame {
        let last = self.frames.len() - 1;
        let x = (t.clamp(0.0, self.duration()) * self.fps).max(0.0);
        let i = (x.floor() as usize).min(last);
        // On a frame instant (or past the end) the frame itself, exactly.
        if i == last || x == i as f64 {
            return self.frames[i].clone();
        }
        MotionFrame::interpolate(&self.frames[i], &self.frames[i + 1], x - i as f64)
    }

    /// The same motion at another rate: poses interpolated (slerp for the
    /// root orientation), velocities recomputed. The new clip has
    /// `floor(duration * fps) + 1` frames and keeps the name.
    pub fn resample(&self, fps: f64) -> MotionClip {
        let n = (self.duration() * fps + TIME_EPS).floor() as usize + 1;
        let poses = (0..n).map(|k| self.sample(k as f64 / fps).pose()).collect();
        MotionClip::from_poses(self.name.clone(), fps, poses)
    }

    /// The part between `start_s` and `end_s` (seconds, `0 <= start < end
    /// <= duration`), sampled at this clip's rate from `start_s`; frames
    /// (velocities included) are interpolated. The name gets no suffix.
    pub fn slice(&self, start_s: f64, end_s: f64) -> Result<MotionClip, MotionError> {
        let duration = self.duration();
        let ok = start_s.is_finite()
            && end_s.is_finite()
            && start_s >= 0.0
            && start_s < end_s
            && end_s <= duration + TIME_EPS;
        if !ok {
            return Err(MotionError::BadSlice {
                clip: self.name.clone(),
                start: start_s,
                end: end_s,
                duration,
            });
        }
        let n = ((end_s - start_s) * self.fps + TIME_EPS).floor() as usize + 1;
        let frames = (0..n)
            .map(|k| self.sample(start_s + k as f64 / self.fps))
            .collect();
        Ok(MotionClip {
            name: self.name.clone(),
            fps: self.fps,
            frames,
        })
    }
}

/// Largest joint-angle jump allowed where [`MotionClip::chain`] joins two
/// clips, rad.
pub const SEAM_LIMIT_RAD: f64 = 0.05;

impl MotionClip {
    /// Plays `clips` one after the other as one clip at the first clip's
    /// rate. Each following clip is moved on the ground (its root's start
    /// heading and horizontal position put where the previous clip ended);
    /// its first frame replaces the previous clip's last, and velocities are
    /// recomputed. The joint angles must meet within [`SEAM_LIMIT_RAD`] at
    /// every seam (the built-in clips all start and end in the guard
    /// stance).
    pub fn chain(
        name: impl Into<String>,
        clips: &[&MotionClip],
    ) -> Result<MotionClip, MotionError> {
        let first = clips.first().expect("chain of at least one clip");
        let fps = first.fps;
        let planar = |f: &MotionFrame| ground_pose(&f.root_pos, &f.root_quat);
        let mut poses: Vec<RobotPose> = Vec::new();
        let mut prev_name = String::new();
        for clip in clips {
            let clip = if clip.fps == fps {
                (*clip).clone()
            } else {
                clip.resample(fps)
            };
            let start = &clip.frames[0];
            let mut shift = nalgebra::Isometry3::identity();
            if let Some(end) = poses.pop() {
                let jump = end
                    .joints
                    .iter()
                    .zip(&start.joints)
                    .map(|(a, b)| (a - b).abs())
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((joint, jump)) = jump.filter(|(_, j)| *j > SEAM_LIMIT_RAD) {
                    return Err(MotionError::Seam {
                        prev: prev_name,
                        next: clip.name.clone(),
                        joint,
                        jump,
                        limit: SEAM_LIMIT_RAD,
                    });
                }
                let end_frame = MotionFrame {
                    root_pos: end.root_pos,
                    root_quat: end.root_quat,
                    ..start.clone()
                };
                shift = planar(&end_frame) * planar(start).inverse();
            }
            for f in &clip.frames {
                poses.push(RobotPose {
                    root_pos: (shift * nalgebra::Point3::from(f.root_pos)).coords,
                    root_quat: shift.rotation * f.root_quat,
                    joints: f.joints.clone(),
                });
            }
            prev_name = clip.name.clone();
        }
        Ok(MotionClip::from_poses(name, fps, poses))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(n: usize, fps: f64) -> MotionClip {
        let poses = (0..n)
            .map(|i| {
                let t = i as f64 / fps;
                RobotPose {
                    root_pos: Vector3::new(t, 0.0, 1.0),
                    root_quat: UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5 * t),
                    joints: vec![2.0 * t, -t],
                }
            })
            .collect();
        MotionClip::from_poses("ramp", fps, poses)
    }

    #[test]
    fn finite_differences_recover_constant_rates() {
        let c = ramp(11, 10.0);
        assert!((c.duration() - 1.0).abs() < 1e-12);
        for f in &c.frames {
            assert!((f.root_lin_vel - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-9);
            assert!((f.root_ang_vel - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-9);
            assert!((f.joint_vel[0] - 2.0).abs() < 1e-9 && (f.joint_vel[1] + 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn sample_clamps_and_interpolates() {
        let c = ramp(11, 10.0);
        assert_eq!(c.sample(-3.0), c.frames[0]);
        assert_eq!(c.sample(7.0), c.frames[10]);
        let m = c.sample(0.25);
        assert!((m.root_pos.x - 0.25).abs() < 1e-12);
        assert!((m.root_quat.euler_angles().2 - 0.125).abs() < 1e-9);
    }

    #[test]
    fn sign_flipped_quaternions_are_fixed_before_slerp() {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1);
        let mut qs = vec![q, UnitQuaternion::new_unchecked(-q.into_inner()), q];
        assert_eq!(fix_quaternion_signs(&mut qs), 1);
        assert!(qs.windows(2).all(|w| w[0].coords.dot(&w[1].coords) > 0.0));
    }

    #[test]
    fn bad_slices_are_rejected() {
        let c = ramp(11, 10.0);
        assert!(c.slice(0.5, 0.4).is_err());
        assert!(c.slice(-0.1, 0.4).is_err());
        assert!(c.slice(0.0, 1.5).is_err());
        assert!(c.slice(0.0, f64::NAN).is_err());
        let s = c.slice(0.2, 0.6).expect("valid slice");
        assert_eq!(s.frames.len(), 5);
        assert!((s.frames[0].root_pos.x - 0.2).abs() < 1e-12);
    }
}
