//! Reward terms, errors and termination checks of one control step.
//!
//! Tracking terms are kernels `exp(−err / σ²)` in (0, 1]; regularisers are
//! non-negative penalties. The reward is `Σ weight · term` with the weights
//! of [`RewardConfig`] (the penalties' weights are negative).

use super::config::{RewardConfig, TerminationConfig};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde::Serialize;
use striker_sim::metrics::{heading, projected_gravity};
use striker_sim::motion::MotionFrame;
use striker_sim::physics::{Body, ContactForce, RobotState};

/// Unweighted reward terms of the last step (log these).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RewardTerms {
    /// `exp(−‖p − p_ref‖² / σ²)`, root position kernel.
    pub root_pos: f64,
    /// Root orientation kernel.
    pub root_ori: f64,
    /// Root-relative body position kernel.
    pub body_pos: f64,
    /// Body orientation kernel.
    pub body_ori: f64,
    /// Root linear velocity kernel.
    pub root_lin_vel: f64,
    /// Root angular velocity kernel.
    pub root_ang_vel: f64,
    /// Body linear velocity kernel.
    pub body_lin_vel: f64,
    /// Body angular velocity kernel.
    pub body_ang_vel: f64,
    /// Joint position kernel.
    pub joint_pos: f64,
    /// `‖a_t − a_{t−1}‖²`, action units².
    pub action_rate: f64,
    /// Joint-limit violation beyond the soft limits, rad (summed over joints).
    pub joint_limit: f64,
    /// Number of non-foot links touching the ground.
    pub undesired_contacts: f64,
}

impl RewardTerms {
    /// Field names, in [`Self::values`] order.
    pub const NAMES: [&'static str; 12] = [
        "root_pos",
        "root_ori",
        "body_pos",
        "body_ori",
        "root_lin_vel",
        "root_ang_vel",
        "body_lin_vel",
        "body_ang_vel",
        "joint_pos",
        "action_rate",
        "joint_limit",
        "undesired_contacts",
    ];

    /// The terms in [`Self::NAMES`] order.
    pub fn values(&self) -> [f64; 12] {
        [
            self.root_pos,
            self.root_ori,
            self.body_pos,
            self.body_ori,
            self.root_lin_vel,
            self.root_ang_vel,
            self.body_lin_vel,
            self.body_ang_vel,
            self.joint_pos,
            self.action_rate,
            self.joint_limit,
            self.undesired_contacts,
        ]
    }

    /// The weights of `cfg`, in [`Self::NAMES`] order.
    pub fn weights(cfg: &RewardConfig) -> [f64; 12] {
        [
            cfg.root_pos.weight,
            cfg.root_ori.weight,
            cfg.body_pos.weight,
            cfg.body_ori.weight,
            cfg.root_lin_vel.weight,
            cfg.root_ang_vel.weight,
            cfg.body_lin_vel.weight,
            cfg.body_ang_vel.weight,
            cfg.joint_pos.weight,
            cfg.action_rate,
            cfg.joint_limit,
            cfg.undesired_contacts,
        ]
    }

    /// Each term times its weight, in [`Self::NAMES`] order.
    pub fn weighted(&self, cfg: &RewardConfig) -> [f64; 12] {
        let w = Self::weights(cfg);
        let mut v = self.values();
        for (v, w) in v.iter_mut().zip(w) {
            *v *= w;
        }
        v
    }

    /// The reward: `Σ weight · term`.
    pub fn total(&self, cfg: &RewardConfig) -> f64 {
        self.weighted(cfg).iter().sum()
    }
}

/// Why an episode terminated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// Root height error above `termination.root_height`.
    RootHeight,
    /// Projected-gravity z error above `termination.gravity_z`.
    Orientation,
    /// An end effector's height error above `termination.end_effector_height`.
    EndEffector,
    /// The arena's fall rule: a non-foot link on the ground.
    Fall,
    /// The action held a NaN or infinity (see [`super::TrackerEnv::last_error`]).
    InvalidAction,
    /// The physics state became non-finite.
    PhysicsDiverged,
}

/// Link indices and limits the reward needs, resolved once.
#[derive(Clone, Debug)]
pub(crate) struct RewardContext {
    /// Links of the body terms.
    pub body_links: Vec<usize>,
    /// Links checked for end-effector height.
    pub end_effectors: Vec<usize>,
    /// Per link: allowed on the ground.
    pub is_foot: Vec<bool>,
    /// Soft joint limits `[lo, hi]`, rad.
    pub soft_limits: Vec<[f64; 2]>,
}

/// The robot and its reference at one instant, and their link poses one
/// control step `dt` earlier (body velocities).
pub(crate) struct Snapshot<'a> {
    pub state: &'a RobotState,
    pub links: &'a [Isometry3<f64>],
    pub reference: &'a MotionFrame,
    pub ref_links: &'a [Isometry3<f64>],
    pub prev_links: &'a [Isometry3<f64>],
    pub prev_ref_links: &'a [Isometry3<f64>],
    pub dt: f64,
}

/// Linear and angular velocity (world) of a link that moved from `a` to
/// `b` in `dt`.
fn link_velocity(a: &Isometry3<f64>, b: &Isometry3<f64>, dt: f64) -> (Vector3<f64>, Vector3<f64>) {
    let v = (b.translation.vector - a.translation.vector) / dt;
    let w = (b.rotation * a.rotation.inverse()).scaled_axis() / dt;
    (v, w)
}

/// Rotation about z by the heading of `q` (yaw, robust to tilt).
pub(crate) fn yaw_of(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let h = heading(q);
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), h.y.atan2(h.x))
}

/// Position of link `i` relative to the root, in the root's heading frame.
pub(crate) fn local_pos(
    links: &[Isometry3<f64>],
    yaw_inv: &UnitQuaternion<f64>,
    i: usize,
) -> Vector3<f64> {
    yaw_inv * (links[i].translation.vector - links[0].translation.vector)
}

impl RewardContext {
    /// The terms for the step that ended in `s`.
    pub fn terms(
        &self,
        cfg: &RewardConfig,
        s: &Snapshot,
        action: &[f64],
        prev_action: &[f64],
        contacts: &[ContactForce],
    ) -> RewardTerms {
        let (st, r) = (s.state, s.reference);
        let root_ori_err = st.root_quat.angle_to(&r.root_quat).powi(2);
        let yaw_inv = yaw_of(&st.root_quat).inverse();
        let ref_yaw_inv = yaw_of(&r.root_quat).inverse();
        let (mut pos_err, mut ori_err, mut lin_err, mut ang_err) = (0.0, 0.0, 0.0, 0.0);
        for &i in &self.body_links {
            let (v, w) = link_velocity(&s.prev_links[i], &s.links[i], s.dt);
            let (vr, wr) = link_velocity(&s.prev_ref_links[i], &s.ref_links[i], s.dt);
            lin_err += (v - vr).norm_squared();
            ang_err += (w - wr).norm_squared();
            let d = local_pos(s.links, &yaw_inv, i) - local_pos(s.ref_links, &ref_yaw_inv, i);
            pos_err += d.norm_squared();
            let a = yaw_inv * s.links[i].rotation;
            let b = ref_yaw_inv * s.ref_links[i].rotation;
            ori_err += a.angle_to(&b).powi(2);
        }
        let nb = self.body_links.len().max(1) as f64;
        let joint_err = st
            .joint_pos
            .iter()
            .zip(&r.joints)
            .map(|(q, qr)| (q - qr).powi(2))
            .sum::<f64>()
            / st.joint_pos.len().max(1) as f64;
        let action_rate = action
            .iter()
            .zip(prev_action)
            .map(|(a, p)| (a - p).powi(2))
            .sum();
        let joint_limit = st
            .joint_pos
            .iter()
            .zip(&self.soft_limits)
            .map(|(q, [lo, hi])| (q - hi).max(0.0) + (lo - q).max(0.0))
            .sum();
        let undesired = contacts
            .iter()
            .filter(|c| c.force > cfg.contact_force && c.a == Body::Ground)
            .filter(|c| matches!(c.b, Body::Link { link, .. } if !self.is_foot[link]))
            .count() as f64;
        RewardTerms {
            root_pos: cfg
                .root_pos
                .kernel((st.root_pos - r.root_pos).norm_squared()),
            root_ori: cfg.root_ori.kernel(root_ori_err),
            body_pos: cfg.body_pos.kernel(pos_err / nb),
            body_ori: cfg.body_ori.kernel(ori_err / nb),
            root_lin_vel: cfg
                .root_lin_vel
                .kernel((st.root_lin_vel - r.root_lin_vel).norm_squared()),
            root_ang_vel: cfg
                .root_ang_vel
                .kernel((st.root_ang_vel - r.root_ang_vel).norm_squared()),
            body_lin_vel: cfg.body_lin_vel.kernel(lin_err / nb),
            body_ang_vel: cfg.body_ang_vel.kernel(ang_err / nb),
            joint_pos: cfg.joint_pos.kernel(joint_err),
            action_rate,
            joint_limit,
            undesired_contacts: undesired,
        }
    }

    /// The first early-termination rule `s` breaks, if any (the arena's
    /// fall rule is checked by the caller).
    pub fn check(&self, cfg: &TerminationConfig, s: &Snapshot) -> Option<Termination> {
        let (st, r) = (s.state, s.reference);
        if (st.root_pos.z - r.root_pos.z).abs() > cfg.root_height {
            return Some(Termination::RootHeight);
        }
        let gz = projected_gravity(&st.root_quat).z - projected_gravity(&r.root_quat).z;
        if gz.abs() > cfg.gravity_z {
            return Some(Termination::Orientation);
        }
        let ee_bad = self.end_effectors.iter().any(|&i| {
            (s.links[i].translation.vector.z - s.ref_links[i].translation.vector.z).abs()
                > cfg.end_effector_height
        });
        ee_bad.then_some(Termination::EndEffector)
    }
}
