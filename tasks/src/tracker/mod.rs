//! Stage I motion tracking: a G1 (29 actuated joints, floating base) in a
//! single-robot arena learns to follow retargeted motion clips.
//!
//! **Episode start (reference state initialisation).** [`Env::reset`]
//! draws a clip and a start time `t₀` in `[0, max(0, duration −
//! start_margin_s)]` from the env's ChaCha8 RNG (by default adaptively:
//! where this env's recent episodes failed, [`AdaptiveSamplingConfig`];
//! otherwise the clip uniformly, then `t₀` uniformly), and puts the robot
//! in the clip's state at `t₀`: root pose, root linear and angular
//! velocity (world), joint angles and velocities. Same seed ⇒ same
//! episodes, bit for bit.
//! The reference of step `n` is the clip at `t_n = t₀ + n · control_dt`.
//!
//! **Observation** `obs: [93 + 38K (+ 4 + 3L)] f32`: the policy's 207
//! values for the G1 and K = 3 ([`Seat::actor_obs_dim`]), then, with
//! `privileged_critic` (default), the critic's privileged part (L links;
//! 301 in all for the G1). The policy part follows the layouts of
//! [`striker_sim::obs`]; while `randomize` is on it carries uniform noise
//! ([`ObsNoiseConfig`]; the previous action and the reference joint
//! angles are never noised):
//!
//! | offset | len | field | unit |
//! |---|---|---|---|
//! | 0 | 29 | `joint_pos`, q − q_default | rad |
//! | 29 | 29 | `joint_vel` | rad/s |
//! | 58 | 3 | `base_ang_vel`, root frame | rad/s |
//! | 61 | 3 | `projected_gravity`, unit, root frame | 1 |
//! | 64 | 29 | `prev_action`, the last action applied (clipped); after a reset (q_ref(t₀) − q_default) / action_scale, the action holding the start pose | action |
//! | 93 + 38k | 29 | `ref{k}_joint_pos`, q_ref − q_default | rad |
//! | 93 + 38k + 29 | 3 | `ref{k}_root_pos`, p_ref − p, in the root's yaw frame | m |
//! | 93 + 38k + 32 | 6 | `ref{k}_root_rot`, first two columns of R_rootᵀ R_ref | 1 |
//! | 93 + 38K | 3 | `priv_base_lin_vel`, root linear velocity in the root frame (no noise) | m/s |
//! | 96 + 38K | 1 | `priv_root_height`, root z | m |
//! | 97 + 38K | 3L | `priv_body_pos_error`, per link: position relative to the root in the root's yaw frame minus the reference's | m |
//!
//! Reference frame `k = 0..K` is the clip at `t_n + (k + 1) · reference_spacing
//! · control_dt` (clamped to the clip's end): with the default spacing 1,
//! the references of the next K control steps. [`TrackerEnv::obs_layout`]
//! gives the same table as data.
//!
//! **Action** `[29] f32`, joint targets `q* = q_default + action_scale · a`
//! (`action_scale` 0.25 rad, `q_default` the arena's spawn keyframe),
//! tracked by the arena's PD controller at the nominal gains. Finite values
//! are clipped to `±action_clip` (100). A NaN or infinity is not a panic:
//! the step is rejected before the physics, counted
//! ([`TrackerEnv::invalid_actions`]), its error names the joint
//! ([`TrackerEnv::last_error`]), and it returns reward 0, `terminated`.
//!
//! **Reward** `Σ wᵢ termᵢ` ([`RewardConfig`], BeyondMimic's values):
//!
//! | term | value | weight | σ |
//! |---|---|---|---|
//! | `root_pos` | exp(−‖p − p_ref‖²/σ²) | 0.5 | 0.3 m |
//! | `root_ori` | exp(−angle(q⁻¹q_ref)²/σ²) | 0.5 | 0.4 rad |
//! | `body_pos` | exp(−mean_links ‖Δp_local‖²/σ²), positions relative to the root in its yaw frame | 1.0 | 0.3 m |
//! | `body_ori` | exp(−mean_links angle²/σ²), orientations in the root's yaw frame | 1.0 | 0.4 rad |
//! | `root_lin_vel` | exp(−‖v − v_ref‖²/σ²) | 0 (off) | 1.0 m/s |
//! | `root_ang_vel` | exp(−‖ω − ω_ref‖²/σ²) | 0 (off) | π rad/s |
//! | `body_lin_vel` | exp(−mean_links ‖v − v_ref‖²/σ²), link velocities over the control step, world | 1.0 | 1.0 m/s |
//! | `body_ang_vel` | exp(−mean_links ‖ω − ω_ref‖²/σ²), likewise | 1.0 | π rad/s |
//! | `joint_pos` | exp(−mean_joints (q − q_ref)²/σ²) | 0 (off) | 0.5 rad |
//! | `action_rate` | ‖a_t − a_{t−1}‖² | −0.1 | |
//! | `joint_limit` | Σ violation of the soft limits (0.9 of the range), rad | −10 | |
//! | `undesired_contacts` | non-foot links touching the ground (> 1 N) | −0.1 | |
//!
//! The maximum is 5.0 per step. [`TrackerEnv::last_reward_terms`] holds
//! the unweighted terms of the last step ([`RewardTerms::weighted`]
//! multiplies them).
//!
//! **Termination** ([`TerminationConfig`]): `|z_root − z_ref| > 0.25 m`;
//! `|g_z − g_ref,z| > 0.8` (projected gravity); any hand or foot
//! (`*_wrist_yaw_link`, `*_ankle_roll_link`) with `|z − z_ref| > 0.25 m`;
//! the arena's fall rule (a non-foot link on the ground). **Truncation**:
//! at `max_episode_s` (10 s, 500 steps) and when `t_n` reaches the clip's
//! end. Both may be set on the same step.
//!
//! **Randomisation**: on by default (`randomize`: the arena's ranges and
//! the observation noise); evaluation turns it off.
//!
//! **Evaluation.** During training, [`evaluate`] runs every training clip
//! from its start (a progress signal). [`evaluate_run`] (`striker eval
//! tracker`) is the honest one: [`evaluate_sets`] on the training and the
//! held-out split of the built-in library (`striker_sim::motion::HELD_OUT_CLIPS`
//! and their mirrors, never trained on by default: `train_clips`) or on
//! given clips, windows from t = 0 and from seeded random start times, fall
//! rate, completed fraction, MPKPE before the fall and with falls counted,
//! each beside the zero-action baseline ([`EvalFigures`] has the
//! definitions).
//!
//! ```no_run
//! use striker_tasks::Env;
//! use striker_tasks::tracker::{TrackerConfig, TrackerEnv};
//! use striker_sim::motion::MotionLibrary;
//! let model = striker_sim::robot::g1();
//! let lib = MotionLibrary::builtin(&model);
//! let mut env = TrackerEnv::new(&model, lib, TrackerConfig::default(), 7).unwrap();
//! let mut obs = vec![0.0; env.obs_dim()];
//! env.reset(&mut obs);
//! let step = env.step_one(&[0.0; 29], &mut obs);
//! println!("{} {:?}", step.reward, env.last_reward_terms());
//! ```

mod config;
mod env;
mod eval;
mod reference;
mod reward;
mod sampling;

pub use config::{
    ActionOffset, AdaptiveSamplingConfig, EvalConfig, KernelTerm, ObsNoiseConfig, RewardConfig,
    TerminationConfig, TrackerConfig, TrackerConfigError,
};
pub use env::{TrackerEnv, TrackerError};
pub use eval::{
    ClipEval, ClipReport, ClipSet, ClipWindows, EvalFigures, EvalReport, EvalStep, SetReport,
    WindowEval, evaluate, evaluate_sets, evaluate_windows, window_starts,
};
pub use reward::{RewardTerms, Termination};
pub use sampling::StartBin;

#[cfg(doc)]
use crate::env::{Env, Seat};
