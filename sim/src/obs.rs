//! Observations, as flat `f32` vectors with a documented layout.
//!
//! All vectors are expressed in the ego robot's root (pelvis) frame unless a
//! field says otherwise. For the G1 (29 joints, 2 fists, K = 3):
//!
//! | block | field | offset | len | unit |
//! |---|---|---|---|---|
//! | proprio | `joint_pos` (q − q_default) | 0 | 29 | rad |
//! | proprio | `joint_vel` | 29 | 29 | rad/s |
//! | proprio | `base_ang_vel` (root frame) | 58 | 3 | rad/s |
//! | proprio | `projected_gravity` (unit, root frame) | 61 | 3 | 1 |
//! | proprio | `prev_action` | 64 | 29 | action units |
//! | goal | `ego_fists_to_opp_torso` (per fist) | 0 | 6 | m |
//! | goal | `opp_fists_to_ego_torso` (per fist) | 6 | 6 | m |
//! | reference, per future frame k | `ref_joint_pos` (q_ref − q_default) | 38k | 29 | rad |
//! | reference, per future frame k | `ref_root_pos` (ref root − root, yaw frame) | 38k + 29 | 3 | m |
//! | reference, per future frame k | `ref_root_rot` (first two columns of R_rootᵀ R_ref) | 38k + 32 | 6 | 1 |
//!
//! Proprioception: 93 values, goal: 12, reference window: 114. Offsets
//! within each block; [`ObsLayout`] gives them for any model.

use crate::arena::BoutRules;
use crate::metrics::projected_gravity;
use crate::physics::RobotState;
use crate::robot::RobotPose;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde::Serialize;

/// One named slice of an observation vector.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObsField {
    pub name: String,
    pub offset: usize,
    pub len: usize,
    pub unit: &'static str,
}

/// Names, offsets and units of an observation vector.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ObsLayout {
    pub fields: Vec<ObsField>,
}

impl ObsLayout {
    /// Appends a field of `len` values after the last one.
    pub fn push(&mut self, name: impl Into<String>, len: usize, unit: &'static str) {
        let offset = self.size();
        self.fields.push(ObsField {
            name: name.into(),
            offset,
            len,
            unit,
        });
    }
    /// Total length.
    pub fn size(&self) -> usize {
        self.fields.last().map_or(0, |f| f.offset + f.len)
    }
    /// Proprioception for `joints` joints.
    pub fn proprio(joints: usize) -> Self {
        let mut l = ObsLayout::default();
        l.push("joint_pos", joints, "rad");
        l.push("joint_vel", joints, "rad/s");
        l.push("base_ang_vel", 3, "rad/s");
        l.push("projected_gravity", 3, "1");
        l.push("prev_action", joints, "action");
        l
    }
    /// Goal observation for `fists` fists.
    pub fn goal(fists: usize) -> Self {
        let mut l = ObsLayout::default();
        l.push("ego_fists_to_opp_torso", 3 * fists, "m");
        l.push("opp_fists_to_ego_torso", 3 * fists, "m");
        l
    }
    /// Tracking reference window of `k` future frames.
    pub fn reference(joints: usize, k: usize) -> Self {
        let mut l = ObsLayout::default();
        for i in 0..k {
            l.push(format!("ref{i}_joint_pos"), joints, "rad");
            l.push(format!("ref{i}_root_pos"), 3, "m");
            l.push(format!("ref{i}_root_rot"), 6, "1");
        }
        l
    }
}

fn put(out: &mut Vec<f32>, v: &Vector3<f64>) {
    out.extend(v.iter().map(|x| *x as f32));
}

/// Appends proprioception (see the table) to `out`.
pub fn write_proprio(
    state: &RobotState,
    default_q: &[f64],
    prev_action: &[f64],
    out: &mut Vec<f32>,
) {
    out.extend(
        state
            .joint_pos
            .iter()
            .zip(default_q)
            .map(|(q, d)| (q - d) as f32),
    );
    out.extend(state.joint_vel.iter().map(|v| *v as f32));
    put(
        out,
        &state
            .root_quat
            .inverse_transform_vector(&state.root_ang_vel),
    );
    put(out, &projected_gravity(&state.root_quat));
    out.extend(prev_action.iter().map(|a| *a as f32));
}

/// Appends the goal observation: each ego fist → opponent torso, then each
/// opponent fist → ego torso, all rotated into the ego root frame.
pub fn write_goal(
    rules: &BoutRules,
    ego: &[Isometry3<f64>],
    opp: &[Isometry3<f64>],
    out: &mut Vec<f32>,
) {
    let root = &ego[0];
    let opp_torso = rules.target_position(opp);
    let ego_torso = rules.target_position(ego);
    for k in 0..rules.num_fists() {
        put(
            out,
            &root
                .rotation
                .inverse_transform_vector(&(opp_torso - rules.fist_position(ego, k))),
        );
    }
    for k in 0..rules.num_fists() {
        put(
            out,
            &root
                .rotation
                .inverse_transform_vector(&(ego_torso - rules.fist_position(opp, k))),
        );
    }
}

/// Appends the tracking reference window relative to the current root.
/// Positions are rotated by the current yaw only (so they do not depend
/// on the robot's tilt); orientations are relative rotations as 6D.
pub fn write_reference(
    state: &RobotState,
    default_q: &[f64],
    frames: &[RobotPose],
    out: &mut Vec<f32>,
) {
    let (_, _, yaw) = state.root_quat.euler_angles();
    let yaw_q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    for f in frames {
        out.extend(f.joints.iter().zip(default_q).map(|(q, d)| (q - d) as f32));
        put(
            out,
            &yaw_q.inverse_transform_vector(&(f.root_pos - state.root_pos)),
        );
        let rel = (state.root_quat.inverse() * f.root_quat).to_rotation_matrix();
        let m = rel.matrix();
        out.extend(
            [
                m[(0, 0)],
                m[(1, 0)],
                m[(2, 0)],
                m[(0, 1)],
                m[(1, 1)],
                m[(2, 1)],
            ]
            .map(|v| v as f32),
        );
    }
}
