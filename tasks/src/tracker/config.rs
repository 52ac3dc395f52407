//! [`TrackerConfig`]: everything the tracking environment reads besides the
//! robot model and the motion library. Every field documents its default;
//! the lead's config file embeds it under `[tracker]`.

use serde::{Deserialize, Serialize};
use striker_sim::arena::{ArenaConfig, RandomizationConfig};
use striker_sim::motion::BuiltinSplit;

pub use super::sampling::AdaptiveSamplingConfig;

/// The motion-tracking task (Stage I).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerConfig {
    /// What the action is added to: "reference" (the reference's joint
    /// angles at the start of the step: `q* = q_ref + action_scale · a`, so
    /// a = 0 replays the clip) or "default" (the spawn keyframe:
    /// `q* = q_default + action_scale · a`, legged_gym's convention).
    /// Default "reference": with a few CPU cores' worth of samples, a policy
    /// that starts by replaying the clip keeps its episodes long enough to
    /// learn from.
    pub action_offset: ActionOffset,
    /// Joint target per unit of action (the scale above),
    /// rad. Default 0.25 (legged_gym).
    pub action_scale: f64,
    /// Finite actions are clipped to `[−action_clip, action_clip]` (the
    /// action box, as Gymnasium clips). Default 100 (legged_gym's
    /// `clip_actions`).
    pub action_clip: f32,
    /// Future reference frames K in the observation. Default 3.
    pub reference_frames: usize,
    /// Control steps between consecutive reference frames: frame k
    /// (1-based) is the reference `k · reference_spacing` steps ahead.
    /// Default 1 (the next K control steps).
    pub reference_spacing: usize,
    /// Episode horizon, s: the episode is truncated after
    /// `round(max_episode_s / control_dt)` steps. Default 10.
    pub max_episode_s: f64,
    /// Reference state initialisation draws the start time uniformly in
    /// `[0, max(0, duration − start_margin_s)]`, s. Default 1.0.
    pub start_margin_s: f64,
    /// Domain randomisation: sets `arena.randomization.enabled`, and
    /// turns on `obs_noise`. Default true (training); [`super::evaluate`]
    /// always runs with it off.
    pub randomize: bool,
    /// Append privileged observations (see the module docs) after the
    /// policy's: the critic reads them, the actor does not (BeyondMimic's
    /// asymmetric actor-critic, `s_priv`). Default true.
    pub privileged_critic: bool,
    /// Uniform noise on the policy's observations while `randomize` is on.
    pub obs_noise: ObsNoiseConfig,
    /// Start times (and clips) drawn by recent failures instead of
    /// uniformly.
    pub adaptive_sampling: AdaptiveSamplingConfig,
    /// Links whose positions and orientations the body reward terms
    /// compare, by name. Default empty: every link of the model.
    pub body_links: Vec<String>,
    /// Which built-in clips `striker train tracker --motions builtin`
    /// trains on: "train" (the training split: every clip but
    /// `striker_sim::motion::HELD_OUT_CLIPS` and their mirrors), "all", or
    /// "held_out". Default "train", so that `striker eval tracker` has
    /// clips the policy never saw.
    pub train_clips: BuiltinSplit,
    /// `striker eval tracker`'s windows ([`EvalConfig`]).
    pub eval: EvalConfig,
    /// Reward weights and kernel widths.
    pub reward: RewardConfig,
    /// Early-termination thresholds.
    pub termination: TerminationConfig,
    /// The arena (engine, PD gains, physics step, randomisation ranges,
    /// `bout.foot_links` for the contact rules). The tracker always runs it
    /// with `robots = 1` and `randomization.enabled = randomize`, whatever
    /// these two fields hold. Default: the arena's defaults.
    pub arena: ArenaConfig,
}

/// The joint angles an action is an offset from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActionOffset {
    Reference,
    Default,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            action_offset: ActionOffset::Reference,
            action_scale: 0.25,
            action_clip: 100.0,
            reference_frames: 3,
            reference_spacing: 1,
            max_episode_s: 10.0,
            start_margin_s: 1.0,
            randomize: true,
            privileged_critic: true,
            obs_noise: ObsNoiseConfig::default(),
            adaptive_sampling: AdaptiveSamplingConfig::default(),
            body_links: Vec::new(),
            train_clips: BuiltinSplit::Train,
            eval: EvalConfig::default(),
            reward: RewardConfig::default(),
            termination: TerminationConfig::default(),
            arena: ArenaConfig {
                robots: 1,
                randomization: RandomizationConfig {
                    enabled: true,
                    ..RandomizationConfig::default()
                },
                ..ArenaConfig::default()
            },
        }
    }
}

/// Half-widths of the uniform noise `U(−w, w)` added to each field of the
/// policy's observation while `randomize` is on (BeyondMimic's values);
/// 0 turns a field's noise off. The previous action, the reference joint
/// angles and the privileged part are never noised.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObsNoiseConfig {
    /// Default true (applies only while `randomize` is on).
    pub enabled: bool,
    /// `joint_pos`, rad. Default 0.01.
    pub joint_pos: f32,
    /// `joint_vel`, rad/s. Default 0.5.
    pub joint_vel: f32,
    /// `base_ang_vel`, rad/s. Default 0.2.
    pub base_ang_vel: f32,
    /// `projected_gravity`. Default 0.05.
    pub projected_gravity: f32,
    /// `ref{k}_root_pos`, m. Default 0.25 (BeyondMimic's anchor position).
    pub ref_root_pos: f32,
    /// `ref{k}_root_rot`. Default 0.05.
    pub ref_root_rot: f32,
}

impl Default for ObsNoiseConfig {
    fn default() -> Self {
        ObsNoiseConfig {
            enabled: true,
            joint_pos: 0.01,
            joint_vel: 0.5,
            base_ang_vel: 0.2,
            projected_gravity: 0.05,
            ref_root_pos: 0.25,
            ref_root_rot: 0.05,
        }
    }
}

impl ObsNoiseConfig {
    /// The half-width for an observation field, by its name in the layout.
    pub fn width_of(&self, field: &str) -> f32 {
        match field {
            "joint_pos" => self.joint_pos,
            "joint_vel" => self.joint_vel,
            "base_ang_vel" => self.base_ang_vel,
            "projected_gravity" => self.projected_gravity,
            f if f.starts_with("ref") && f.ends_with("_root_pos") => self.ref_root_pos,
            f if f.starts_with("ref") && f.ends_with("_root_rot") => self.ref_root_rot,
            _ => 0.0,
        }
    }
}

/// How [`super::evaluate_windows`] (`striker eval tracker`) samples and
/// scores its windows. Randomisation is always off.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Windows per clip from random start times, besides the one from
    /// t = 0. Default 4.
    pub random_windows: usize,
    /// Longest window, s: a window ends after this, or at the clip's end.
    /// Default 5.
    pub window_s: f64,
    /// Random start times are uniform in `[0, max(0, duration −
    /// start_margin_s)]`, so a window is at least this long (or the whole
    /// clip), s. Default 0.5.
    pub start_margin_s: f64,
    /// Seed of the start times (per clip, mixed with the clip's name, so a
    /// clip gets the same windows in any library). Default 0.
    pub seed: u64,
    /// MPKPE with falls counted: every step of a window after its fall
    /// counts at `max(fall_penalty_mm, MPKPE at the fall)`, mm. Default
    /// 500 (a fallen G1's links are ~0.5 m below their reference).
    pub fall_penalty_mm: f64,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            random_windows: 4,
            window_s: 5.0,
            start_margin_s: 0.5,
            seed: 0,
            fall_penalty_mm: 500.0,
        }
    }
}

/// One exponential tracking term `weight · exp(−err / sigma²)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KernelTerm {
    /// Weight of the term in the reward.
    pub weight: f64,
    /// Kernel width σ, in the unit of the error's square root (m, rad,
    /// m/s, rad/s): the term is `e⁻¹` of its weight at `err = σ²`.
    pub sigma: f64,
}

impl KernelTerm {
    const fn new(weight: f64, sigma: f64) -> Self {
        KernelTerm { weight, sigma }
    }
    /// `exp(−err / σ²)`.
    pub fn kernel(&self, err: f64) -> f64 {
        (-err / (self.sigma * self.sigma)).exp()
    }
}

/// Reward weights and widths; defaults from BeyondMimic (Liao et al. 2025,
/// `tracking_env_cfg.py`), where its body velocity terms become root
/// velocity terms here. The reward is the plain weighted sum (not
/// multiplied by the control period as Isaac Lab does).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Root position, err = `‖p − p_ref‖²` (world, m²). Default weight 0.5, σ 0.3 m.
    pub root_pos: KernelTerm,
    /// Root orientation, err = angle(q⁻¹ q_ref)² (rad²). Default weight 0.5, σ 0.4 rad.
    pub root_ori: KernelTerm,
    /// Body positions relative to the root, in each root's heading (yaw)
    /// frame, err = mean over links of `‖Δ‖²` (m²). Default weight 1.0, σ 0.3 m.
    pub body_pos: KernelTerm,
    /// Body orientations in each root's heading frame, err = mean over
    /// links of angle² (rad²). Default weight 1.0, σ 0.4 rad.
    pub body_ori: KernelTerm,
    /// Root linear velocity, err = `‖v − v_ref‖²` (world, (m/s)²).
    /// Default weight 0 (the root is one of the bodies of `body_lin_vel`), σ 1.0 m/s.
    pub root_lin_vel: KernelTerm,
    /// Root angular velocity, err = `‖ω − ω_ref‖²` (world, (rad/s)²).
    /// Default weight 0 (see `body_ang_vel`), σ π rad/s.
    pub root_ang_vel: KernelTerm,
    /// Body linear velocities, err = mean over links of `‖v − v_ref‖²`
    /// (world, (m/s)²), each velocity the link's displacement over the
    /// last control step ÷ the step. Default weight 1.0, σ 1.0 m/s
    /// (BeyondMimic).
    pub body_lin_vel: KernelTerm,
    /// Body angular velocities, err = mean over links of `‖ω − ω_ref‖²`
    /// (world, (rad/s)²), from each link's rotation over the last control
    /// step. Default weight 1.0, σ π rad/s (BeyondMimic's 3.14).
    pub body_ang_vel: KernelTerm,
    /// Joint positions, err = mean over joints of `(q − q_ref)²` (rad²).
    /// Default weight 0 (off, as in BeyondMimic), σ 0.5 rad.
    pub joint_pos: KernelTerm,
    /// Weight of `‖a_t − a_{t−1}‖²` (action units²). Default −0.1.
    pub action_rate: f64,
    /// Weight of the joint-limit violation `Σ_j max(0, q_j − hi_j) +
    /// max(0, lo_j − q_j)` beyond the soft limits (rad). Default −10.
    pub joint_limit: f64,
    /// Soft limits: each joint range shrunk about its middle to this
    /// fraction. Default 0.9 (legged_gym `soft_dof_pos_limit`).
    pub soft_limit_factor: f64,
    /// Weight of the number of non-foot links touching the ground
    /// (`arena.bout.foot_links` are the feet). Default −0.1.
    pub undesired_contacts: f64,
    /// Ground contact force above which a link counts as touching, N. Default 1.0.
    pub contact_force: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            root_pos: KernelTerm::new(0.5, 0.3),
            root_ori: KernelTerm::new(0.5, 0.4),
            body_pos: KernelTerm::new(1.0, 0.3),
            body_ori: KernelTerm::new(1.0, 0.4),
            root_lin_vel: KernelTerm::new(0.0, 1.0),
            root_ang_vel: KernelTerm::new(0.0, std::f64::consts::PI),
            body_lin_vel: KernelTerm::new(1.0, 1.0),
            body_ang_vel: KernelTerm::new(1.0, std::f64::consts::PI),
            joint_pos: KernelTerm::new(0.0, 0.5),
            action_rate: -0.1,
            joint_limit: -10.0,
            soft_limit_factor: 0.9,
            undesired_contacts: -0.1,
            contact_force: 1.0,
        }
    }
}

/// When an episode terminates early (BeyondMimic's thresholds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TerminationConfig {
    /// Pose collapse: `|z_root − z_ref_root|` above this, m. Default 0.25.
    pub root_height: f64,
    /// Orientation collapse: `|g_z − g_ref_z|` above this, with `g` the unit
    /// gravity direction in the root frame (0 upright-alike, 2 upside down).
    /// Default 0.8.
    pub gravity_z: f64,
    /// End-effector height error `|z − z_ref|` above this on any of
    /// `end_effector_links`, m. Default 0.25.
    pub end_effector_height: f64,
    /// The links checked against `end_effector_height`. Default the ankle-roll
    /// (feet) and wrist-yaw (hands) links.
    pub end_effector_links: Vec<String>,
    /// Terminate when the arena's fall rule fires (a non-foot link on the
    /// ground). Default true.
    pub on_fall: bool,
}

impl Default for TerminationConfig {
    fn default() -> Self {
        TerminationConfig {
            root_height: 0.25,
            gravity_z: 0.8,
            end_effector_height: 0.25,
            end_effector_links: vec![
                "left_ankle_roll_link".into(),
                "right_ankle_roll_link".into(),
                "left_wrist_yaw_link".into(),
                "right_wrist_yaw_link".into(),
            ],
            on_fall: true,
        }
    }
}

/// A configuration value out of its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("tracker config: `{key}` = {value}: {reason}")]
pub struct TrackerConfigError {
    pub key: &'static str,
    pub value: String,
    pub reason: &'static str,
}

impl TrackerConfig {
    /// The same task for evaluation: randomisation off.
    pub fn evaluation(&self) -> TrackerConfig {
        TrackerConfig {
            randomize: false,
            ..self.clone()
        }
    }

    /// The arena config the tracker actually runs (`robots = 1`,
    /// randomisation from [`Self::randomize`]).
    pub fn arena_config(&self) -> ArenaConfig {
        let mut a = self.arena.clone();
        a.robots = 1;
        a.randomization.enabled = self.randomize;
        a
    }

    /// Checks ranges; run after parsing and overrides, before building.
    pub fn validate(&self) -> Result<(), TrackerConfigError> {
        let err = |key, value: &dyn std::fmt::Display, reason| {
            Err(TrackerConfigError {
                key,
                value: value.to_string(),
                reason,
            })
        };
        if !(self.action_scale > 0.0 && self.action_scale.is_finite()) {
            return err("tracker.action_scale", &self.action_scale, "must be > 0");
        }
        if self.action_clip.is_nan() || self.action_clip <= 0.0 {
            return err("tracker.action_clip", &self.action_clip, "must be > 0");
        }
        if self.reference_frames == 0 {
            return err("tracker.reference_frames", &0, "must be >= 1");
        }
        if self.reference_spacing == 0 {
            return err("tracker.reference_spacing", &0, "must be >= 1");
        }
        if !(self.max_episode_s > 0.0 && self.max_episode_s.is_finite()) {
            return err("tracker.max_episode_s", &self.max_episode_s, "must be > 0");
        }
        if !(self.start_margin_s >= 0.0 && self.start_margin_s.is_finite()) {
            return err(
                "tracker.start_margin_s",
                &self.start_margin_s,
                "must be >= 0",
            );
        }
        let e = &self.eval;
        if !(e.window_s > 0.0 && e.window_s.is_finite()) {
            return err("tracker.eval.window_s", &e.window_s, "must be > 0");
        }
        if !(e.start_margin_s >= 0.0 && e.start_margin_s.is_finite()) {
            return err(
                "tracker.eval.start_margin_s",
                &e.start_margin_s,
                "must be >= 0",
            );
        }
        if !(e.fall_penalty_mm >= 0.0 && e.fall_penalty_mm.is_finite()) {
            return err(
                "tracker.eval.fall_penalty_mm",
                &e.fall_penalty_mm,
                "must be >= 0",
            );
        }
        let r = &self.reward;
        let kernels = [
            ("tracker.reward.root_pos.sigma", r.root_pos),
            ("tracker.reward.root_ori.sigma", r.root_ori),
            ("tracker.reward.body_pos.sigma", r.body_pos),
            ("tracker.reward.body_ori.sigma", r.body_ori),
            ("tracker.reward.root_lin_vel.sigma", r.root_lin_vel),
            ("tracker.reward.root_ang_vel.sigma", r.root_ang_vel),
            ("tracker.reward.body_lin_vel.sigma", r.body_lin_vel),
            ("tracker.reward.body_ang_vel.sigma", r.body_ang_vel),
            ("tracker.reward.joint_pos.sigma", r.joint_pos),
        ];
        for (key, k) in kernels {
            if !(k.sigma > 0.0 && k.sigma.is_finite() && k.weight.is_finite()) {
                return err(key, &k.sigma, "sigma must be > 0, weight finite");
            }
        }
        if !(r.soft_limit_factor > 0.0 && r.soft_limit_factor <= 1.0) {
            return err(
                "tracker.reward.soft_limit_factor",
                &r.soft_limit_factor,
                "must be in (0, 1]",
            );
        }
        let n = &self.obs_noise;
        for (key, v) in [
            ("tracker.obs_noise.joint_pos", n.joint_pos),
            ("tracker.obs_noise.joint_vel", n.joint_vel),
            ("tracker.obs_noise.base_ang_vel", n.base_ang_vel),
            ("tracker.obs_noise.projected_gravity", n.projected_gravity),
            ("tracker.obs_noise.ref_root_pos", n.ref_root_pos),
            ("tracker.obs_noise.ref_root_rot", n.ref_root_rot),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return err(key, &v, "must be >= 0 and finite");
            }
        }
        self.adaptive_sampling.validate()?;
        let t = &self.termination;
        for (key, v) in [
            ("tracker.termination.root_height", t.root_height),
            ("tracker.termination.gravity_z", t.gravity_z),
            (
                "tracker.termination.end_effector_height",
                t.end_effector_height,
            ),
        ] {
            if v.is_nan() || v <= 0.0 {
                return err(key, &v, "must be > 0");
            }
        }
        Ok(())
    }
}
