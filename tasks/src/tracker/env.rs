//! [`TrackerEnv`]: the [`Env`] implementation (see the module docs of
//! [`super`] for the observation, action, reward and termination).

use super::config::{ActionOffset, TrackerConfig, TrackerConfigError};
use super::reference::{empty_frame, empty_pose, pose_into, sample_into};
use super::reward::{RewardContext, RewardTerms, Snapshot, Termination, local_pos, yaw_of};
use super::sampling::{StartBin, StartSampler};
use crate::env::{ActionSpace, Env, Seat, Step};
use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use striker_sim::arena::{Arena, ArenaError, Controller, EndReason};
use striker_sim::metrics::mpkpe;
use striker_sim::motion::{MotionFrame, MotionLibrary};
use striker_sim::obs::{ObsField, ObsLayout, write_reference};
use striker_sim::physics::RobotState;
use striker_sim::robot::{Kinematics, RobotModel, RobotPose};

/// Slack when comparing the reference time with a clip's end, s.
const TIME_EPS: f64 = 1e-9;
/// Added to the seed for the arena's RNG (domain randomisation), so that it
/// and the episode RNG (clip, start time) are different streams.
const ARENA_SEED_OFFSET: u64 = 0x9E37_79B9_7F4A_7C15;
/// Added to the seed for the observation-noise RNG.
const NOISE_SEED_OFFSET: u64 = 0xD1B5_4A32_D192_ED03;

/// Errors from building or stepping a [`TrackerEnv`].
#[derive(Debug, thiserror::Error)]
pub enum TrackerError {
    #[error("{0}")]
    Config(#[from] TrackerConfigError),
    #[error("tracker arena: {0}")]
    Arena(#[from] ArenaError),
    #[error("tracker: the motion library holds no clips")]
    EmptyLibrary,
    #[error("tracker: clip `{clip}` has {got} joints per frame, the model has {want}")]
    ClipJoints {
        clip: String,
        got: usize,
        want: usize,
    },
    #[error("tracker config: `{key}` names link `{name}`, which the model does not have")]
    MissingLink { key: &'static str, name: String },
    #[error(
        "tracker: action value for joint {joint} (`{name}`) is {value}, not finite \
         (likely NaN in the policy output); the episode was terminated"
    )]
    NonFiniteAction {
        joint: usize,
        name: String,
        value: f32,
    },
}

/// Motion tracking of one G1 in a single-robot arena.
pub struct TrackerEnv {
    config: TrackerConfig,
    arena: Arena,
    library: Arc<MotionLibrary>,
    kin: Kinematics,
    ctx: RewardContext,
    rng: ChaCha8Rng,
    noise_rng: ChaCha8Rng,
    /// Per value of the policy's observation: the noise half-width
    /// (empty: no noise).
    noise_width: Vec<f32>,
    sampler: Option<StartSampler>,
    /// Length of the policy's part of the observation.
    actor_dim: usize,
    default_q: Vec<f64>,
    joint_names: Vec<String>,
    control_dt: f64,
    horizon: u32,
    layout: ObsLayout,
    /// The one seat: the tracked robot.
    seat: [Seat; 1],
    // Episode.
    clip: usize,
    start_s: f64,
    steps: u32,
    started: bool,
    // Per-step buffers, allocated once.
    action: Vec<f64>,
    prev_action: Vec<f64>,
    targets: Vec<f64>,
    reference: MotionFrame,
    ref_pose: RobotPose,
    ref_links: Vec<Isometry3<f64>>,
    prev_links: Vec<Isometry3<f64>>,
    prev_ref_links: Vec<Isometry3<f64>>,
    window: Vec<RobotPose>,
    scratch: MotionFrame,
    obs_buf: Vec<f32>,
    pts: [Vec<Vector3<f64>>; 4],
    // Results of the last reset/step.
    terms: RewardTerms,
    reward: f64,
    mpkpe: [f64; 2],
    termination: Option<Termination>,
    last_error: Option<TrackerError>,
    invalid_actions: u64,
    physics_failures: u64,
}

fn resolve(
    model: &RobotModel,
    key: &'static str,
    names: &[String],
) -> Result<Vec<usize>, TrackerError> {
    names
        .iter()
        .map(|n| {
            model
                .link_index(n)
                .ok_or_else(|| TrackerError::MissingLink {
                    key,
                    name: n.clone(),
                })
        })
        .collect()
}

impl TrackerEnv {
    /// Builds the env; `seed` fixes every episode (clip, start time, domain
    /// randomisation). Call [`Env::reset`] before stepping.
    pub fn new(
        model: &RobotModel,
        library: impl Into<Arc<MotionLibrary>>,
        config: TrackerConfig,
        seed: u64,
    ) -> Result<Self, TrackerError> {
        config.validate()?;
        let library = library.into();
        let n = model.num_joints();
        if library.clips.is_empty() {
            return Err(TrackerError::EmptyLibrary);
        }
        for c in &library.clips {
            let got = c.frames[0].joints.len();
            if got != n {
                return Err(TrackerError::ClipJoints {
                    clip: c.name.clone(),
                    got,
                    want: n,
                });
            }
        }
        let arena_cfg = config.arena_config();
        let body_links = if config.body_links.is_empty() {
            (0..model.links.len()).collect()
        } else {
            resolve(model, "tracker.body_links", &config.body_links)?
        };
        let end_effectors = resolve(
            model,
            "tracker.termination.end_effector_links",
            &config.termination.end_effector_links,
        )?;
        let mut is_foot = vec![false; model.links.len()];
        for i in resolve(
            model,
            "tracker.arena.bout.foot_links",
            &arena_cfg.bout.foot_links,
        )? {
            is_foot[i] = true;
        }
        let f = config.reward.soft_limit_factor;
        let soft_limits = model
            .joints()
            .map(|j| {
                let [lo, hi] = j.range;
                let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0 * f);
                [mid - half, mid + half]
            })
            .collect();
        let mut arena = Arena::new(model, arena_cfg, seed.wrapping_add(ARENA_SEED_OFFSET))?;
        arena.set_controller(0, Controller::Policy);
        let control_dt = arena.control_dt();
        let horizon = ((config.max_episode_s / control_dt).round() as u32).max(1);
        let k = config.reference_frames;
        let mut layout = ObsLayout::proprio(n);
        let off = layout.size();
        layout.fields.extend(
            ObsLayout::reference(n, k)
                .fields
                .into_iter()
                .map(|f| ObsField {
                    offset: f.offset + off,
                    ..f
                }),
        );
        let actor_dim = layout.size();
        let noise_width = if config.randomize && config.obs_noise.enabled {
            let mut w = vec![0.0; actor_dim];
            for f in &layout.fields {
                w[f.offset..f.offset + f.len].fill(config.obs_noise.width_of(&f.name));
            }
            w
        } else {
            Vec::new()
        };
        if config.privileged_critic {
            let links = model.links.len();
            for (name, len, unit) in [
                ("priv_base_lin_vel", 3, "m/s"),
                ("priv_root_height", 1, "m"),
                ("priv_body_pos_error", 3 * links, "m"),
            ] {
                layout.push(name, len, unit);
            }
        }
        let obs_dim = layout.size();
        let sampler = config.adaptive_sampling.enabled.then(|| {
            StartSampler::new(
                &library,
                config.start_margin_s,
                config.adaptive_sampling.clone(),
            )
        });
        Ok(TrackerEnv {
            default_q: arena.default_joint_pos().to_vec(),
            joint_names: model.joints().map(|j| j.name.clone()).collect(),
            kin: Kinematics::new(model),
            ctx: RewardContext {
                body_links,
                end_effectors,
                is_foot,
                soft_limits,
            },
            rng: ChaCha8Rng::seed_from_u64(seed),
            noise_rng: ChaCha8Rng::seed_from_u64(seed.wrapping_add(NOISE_SEED_OFFSET)),
            noise_width,
            sampler,
            actor_dim,
            control_dt,
            horizon,
            layout,
            seat: [Seat::new(
                "robot",
                obs_dim,
                ActionSpace::Box {
                    low: vec![-config.action_clip; n],
                    high: vec![config.action_clip; n],
                },
            )
            .with_actor_obs_dim(actor_dim)],
            clip: 0,
            start_s: 0.0,
            steps: 0,
            started: false,
            action: vec![0.0; n],
            prev_action: vec![0.0; n],
            targets: vec![0.0; n],
            reference: empty_frame(n),
            ref_pose: empty_pose(n),
            ref_links: Vec::with_capacity(model.links.len()),
            prev_links: Vec::with_capacity(model.links.len()),
            prev_ref_links: Vec::with_capacity(model.links.len()),
            window: (0..k).map(|_| empty_pose(n)).collect(),
            scratch: empty_frame(n),
            obs_buf: Vec::with_capacity(obs_dim),
            pts: std::array::from_fn(|_| Vec::with_capacity(model.links.len())),
            terms: RewardTerms::default(),
            reward: 0.0,
            mpkpe: [0.0; 2],
            termination: None,
            last_error: None,
            invalid_actions: 0,
            physics_failures: 0,
            arena,
            library,
            config,
        })
    }

    /// Starts an episode on clip `clip` (library index) at `start_s`
    /// seconds into it, in the reference state there (no RNG drawn by the
    /// env; the arena still samples randomisation if it is on).
    ///
    /// # Panics
    /// If `clip` is out of range, `start_s` is not finite, or `obs` has the
    /// wrong length.
    pub fn reset_to_clip(&mut self, clip: usize, start_s: f64, obs: &mut [f32]) {
        assert!(
            clip < self.library.clips.len(),
            "tracker: clip index {clip} out of range"
        );
        assert!(
            start_s.is_finite(),
            "tracker: start time {start_s} is not finite"
        );
        crate::env::check_len("Tracker", "observation", obs, self.obs_dim());
        self.clip = clip;
        self.start_s = start_s.clamp(0.0, self.library.clips[clip].duration());
        self.steps = 0;
        self.started = true;
        self.update_reference();
        let r = &self.reference;
        let state = RobotState {
            root_pos: r.root_pos,
            root_quat: r.root_quat,
            root_lin_vel: r.root_lin_vel,
            root_ang_vel: r.root_ang_vel,
            joint_pos: r.joints.clone(),
            joint_vel: r.joint_vel.clone(),
        };
        self.arena.reset_to(std::slice::from_ref(&state));
        self.keep_link_poses();
        let r = &self.reference;
        // The action that holds the start pose, as if the robot had been
        // following the clip: the first action-rate term does not punish
        // continuing the motion, and `prev_action` agrees with the state.
        let (c, scale) = (f64::from(self.config.action_clip), self.config.action_scale);
        for ((p, q), d) in self
            .prev_action
            .iter_mut()
            .zip(&r.joints)
            .zip(&self.default_q)
        {
            *p = match self.config.action_offset {
                ActionOffset::Default => ((q - d) / scale).clamp(-c, c),
                ActionOffset::Reference => 0.0,
            };
        }
        self.action.copy_from_slice(&self.prev_action);
        self.terms = self.compute_terms();
        self.reward = 0.0;
        self.termination = None;
        self.last_error = None;
        self.update_mpkpe();
        self.write_obs(obs);
    }

    /// Reference time of the current step, s into the clip.
    pub fn reference_time(&self) -> f64 {
        self.start_s + self.steps as f64 * self.control_dt
    }

    fn update_reference(&mut self) {
        let clip = &self.library.clips[self.clip];
        sample_into(clip, self.reference_time(), &mut self.reference);
        pose_into(&self.reference, &mut self.ref_pose);
        self.kin.forward_into(&self.ref_pose, &mut self.ref_links);
    }

    fn snapshot(&self) -> Snapshot<'_> {
        Snapshot {
            state: self.arena.state(0),
            links: self.arena.link_poses(0),
            reference: &self.reference,
            ref_links: &self.ref_links,
            prev_links: &self.prev_links,
            prev_ref_links: &self.prev_ref_links,
            dt: self.control_dt,
        }
    }

    /// Keeps the robot's and the reference's link poses as the previous
    /// step's (the body velocity terms).
    fn keep_link_poses(&mut self) {
        self.prev_links.clear();
        self.prev_links.extend_from_slice(self.arena.link_poses(0));
        self.prev_ref_links.clear();
        self.prev_ref_links.extend_from_slice(&self.ref_links);
    }

    fn compute_terms(&self) -> RewardTerms {
        self.ctx.terms(
            &self.config.reward,
            &self.snapshot(),
            &self.action,
            &self.prev_action,
            self.arena.contacts(),
        )
    }

    fn update_mpkpe(&mut self) {
        let links = self.arena.link_poses(0);
        let [sim, reference, sim_local, ref_local] = &mut self.pts;
        for v in [&mut *sim, &mut *reference, &mut *sim_local, &mut *ref_local] {
            v.clear();
        }
        let yaw_inv = yaw_of(&links[0].rotation).inverse();
        let ref_yaw_inv = yaw_of(&self.ref_links[0].rotation).inverse();
        for i in 0..links.len() {
            sim.push(links[i].translation.vector);
            reference.push(self.ref_links[i].translation.vector);
            sim_local.push(local_pos(links, &yaw_inv, i));
            ref_local.push(local_pos(&self.ref_links, &ref_yaw_inv, i));
        }
        self.mpkpe = [mpkpe(sim, reference), mpkpe(sim_local, ref_local)];
    }

    fn write_obs(&mut self, obs: &mut [f32]) {
        self.obs_buf.clear();
        self.arena.observe(0, &self.prev_action, &mut self.obs_buf);
        let clip = &self.library.clips[self.clip];
        let t = self.reference_time();
        let spacing = self.config.reference_spacing as f64 * self.control_dt;
        for (k, pose) in self.window.iter_mut().enumerate() {
            sample_into(clip, t + (k + 1) as f64 * spacing, &mut self.scratch);
            pose_into(&self.scratch, pose);
        }
        write_reference(
            self.arena.state(0),
            &self.default_q,
            &self.window,
            &mut self.obs_buf,
        );
        for (x, &w) in self.obs_buf.iter_mut().zip(&self.noise_width) {
            if w > 0.0 {
                *x += self.noise_rng.random_range(-w..w);
            }
        }
        if self.config.privileged_critic {
            let st = self.arena.state(0);
            let v = st.root_quat.inverse() * st.root_lin_vel;
            self.obs_buf.extend(v.iter().map(|&x| x as f32));
            self.obs_buf.push(st.root_pos.z as f32);
            let [_, _, sim_local, ref_local] = &self.pts;
            for (a, b) in sim_local.iter().zip(ref_local) {
                self.obs_buf.extend((a - b).iter().map(|&x| x as f32));
            }
        }
        obs.copy_from_slice(&self.obs_buf);
    }

    /// Ends the step as a termination without a reward (bad action or
    /// diverged physics).
    fn fail(&mut self, why: Termination, err: TrackerError, obs: &mut [f32]) -> Step {
        self.termination = Some(why);
        self.last_error = Some(err);
        self.terms = RewardTerms::default();
        self.reward = 0.0;
        if why == Termination::PhysicsDiverged {
            obs.fill(0.0);
        } else {
            self.write_obs(obs);
        }
        Step {
            reward: 0.0,
            terminated: true,
            truncated: false,
        }
    }
}

impl Env for TrackerEnv {
    fn seats(&self) -> &[Seat] {
        &self.seat
    }

    /// Reference state initialisation: with `adaptive_sampling` on, the
    /// episode that just ended is folded into the failure statistics and
    /// the clip and start time are drawn from them (`sampling` module
    /// docs); off, a clip uniformly from the library and a start time
    /// uniformly in `[0, max(0, duration − start_margin_s)]`.
    fn reset(&mut self, obs: &mut [f32]) {
        if let Some(sampler) = &mut self.sampler {
            if self.started && (self.steps > 0 || self.termination.is_some()) {
                let t = self.start_s + self.steps as f64 * self.control_dt;
                sampler.record(self.clip, t, self.termination.is_some());
            }
            let (clip, start) = sampler.sample(&mut self.rng);
            self.reset_to_clip(clip, start, obs);
            return;
        }
        let clip = self.rng.random_range(0..self.library.clips.len());
        let span = self.library.clips[clip].duration() - self.config.start_margin_s;
        let start = if span > 0.0 {
            self.rng.random_range(0.0..span)
        } else {
            0.0
        };
        self.reset_to_clip(clip, start, obs);
    }

    fn diagnostics(&self, _seat: usize, out: &mut Vec<f64>) {
        out.extend(self.last_reward_terms().values());
    }

    /// One control step. A non-finite action does not panic (unlike the
    /// trait's default contract): it is counted ([`TrackerEnv::invalid_actions`]),
    /// the error naming the joint is kept in [`TrackerEnv::last_error`], the
    /// robot is not stepped, and the step returns reward 0 and
    /// `terminated` ([`Termination::InvalidAction`]). Finite actions are
    /// clipped to the action box.
    ///
    /// # Panics
    /// Before the first reset or on slices of the wrong length.
    fn step(&mut self, action: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        crate::env::check_steps("Tracker", steps, 1);
        steps[0] = self.advance(action, obs);
    }
}

impl TrackerEnv {
    fn advance(&mut self, action: &[f32], obs: &mut [f32]) -> Step {
        assert!(self.started, "Tracker: step before reset");
        let n = self.default_q.len();
        crate::env::check_len("Tracker", "action", action, n);
        crate::env::check_len("Tracker", "observation", obs, self.obs_dim());
        if let Some(j) = action.iter().position(|a| !a.is_finite()) {
            self.invalid_actions += 1;
            let err = TrackerError::NonFiniteAction {
                joint: j,
                name: self.joint_names[j].clone(),
                value: action[j],
            };
            return self.fail(Termination::InvalidAction, err, obs);
        }
        let (c, scale) = (self.config.action_clip, self.config.action_scale);
        let base = match self.config.action_offset {
            ActionOffset::Default => &self.default_q,
            ActionOffset::Reference => &self.reference.joints,
        };
        let joints = self.action.iter_mut().zip(&mut self.targets);
        for (((a, t), raw), d) in joints.zip(action).zip(base) {
            *a = f64::from(raw.clamp(-c, c));
            *t = d + scale * *a;
        }
        self.keep_link_poses();
        let fell = match self.arena.step(&[&self.targets]) {
            Ok(info) => info.end.is_some_and(|e| e.reason == EndReason::Fall),
            Err(e) => {
                self.physics_failures += 1;
                return self.fail(Termination::PhysicsDiverged, e.into(), obs);
            }
        };
        self.steps += 1;
        self.update_reference();
        self.terms = self.compute_terms();
        self.reward = self.terms.total(&self.config.reward);
        self.update_mpkpe();
        self.termination = self
            .ctx
            .check(&self.config.termination, &self.snapshot())
            .or((fell && self.config.termination.on_fall).then_some(Termination::Fall));
        let clip_end = self.reference_time() >= self.library.clips[self.clip].duration() - TIME_EPS;
        let truncated = self.steps >= self.horizon || clip_end;
        std::mem::swap(&mut self.action, &mut self.prev_action);
        self.write_obs(obs);
        Step {
            reward: self.reward as f32,
            terminated: self.termination.is_some(),
            truncated,
        }
    }
}

/// Read access for logging, evaluation and recording.
impl TrackerEnv {
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }
    /// The single-robot arena (robot 0): state, link poses, contacts, torques.
    pub fn arena(&self) -> &Arena {
        &self.arena
    }
    pub fn library(&self) -> &MotionLibrary {
        &self.library
    }
    /// Names, offsets and units of the observation (see the module docs).
    pub fn obs_layout(&self) -> &ObsLayout {
        &self.layout
    }
    /// Length of the policy's part of the observation (the rest is the
    /// critic's privileged part).
    pub fn actor_obs_dim(&self) -> usize {
        self.actor_dim
    }
    /// Adaptive sampling's start bins with their probabilities now, if it is on.
    pub fn start_distribution(&mut self) -> Option<Vec<StartBin>> {
        let s = self.sampler.as_mut()?;
        let p = s.probabilities().to_vec();
        let bins = s.bins().iter().zip(p);
        Some(
            bins.map(|(&(clip, start_s, end_s), probability)| StartBin {
                clip,
                start_s,
                end_s,
                probability,
            })
            .collect(),
        )
    }
    /// `q_default`, the spawn keyframe's joint angles (the action offset), rad.
    pub fn default_joint_pos(&self) -> &[f64] {
        &self.default_q
    }
    /// Control period, s.
    pub fn control_dt(&self) -> f64 {
        self.control_dt
    }
    /// Steps after which an episode is truncated.
    pub fn horizon_steps(&self) -> u32 {
        self.horizon
    }
    /// Library index of the current episode's clip.
    pub fn clip_index(&self) -> usize {
        self.clip
    }
    /// Name of the current episode's clip.
    pub fn clip_name(&self) -> &str {
        &self.library.clips[self.clip].name
    }
    /// Where in the clip the episode started, s.
    pub fn start_time(&self) -> f64 {
        self.start_s
    }
    /// Control steps since the reset.
    pub fn steps(&self) -> u32 {
        self.steps
    }
    /// The robot's state now.
    pub fn state(&self) -> &RobotState {
        self.arena.state(0)
    }
    /// World pose of every link of the robot now.
    pub fn link_poses(&self) -> &[Isometry3<f64>] {
        self.arena.link_poses(0)
    }
    /// The reference at [`Self::reference_time`] (pose and velocities).
    pub fn reference_frame(&self) -> &MotionFrame {
        &self.reference
    }
    /// The reference pose at [`Self::reference_time`].
    pub fn reference_pose(&self) -> &RobotPose {
        &self.ref_pose
    }
    /// World pose of every link of the reference (FK of [`Self::reference_pose`]).
    pub fn reference_link_poses(&self) -> &[Isometry3<f64>] {
        &self.ref_links
    }
    /// Unweighted reward terms of the last step (after a reset: of the
    /// start state, zero action).
    pub fn last_reward_terms(&self) -> &RewardTerms {
        &self.terms
    }
    /// The last step's reward.
    pub fn last_reward(&self) -> f64 {
        self.reward
    }
    /// MPKPE now over all links, mm: `[world frame, root-relative in the
    /// heading frame]`.
    pub fn mpkpe_mm(&self) -> [f64; 2] {
        self.mpkpe
    }
    /// Why the last step terminated, if it did.
    pub fn last_termination(&self) -> Option<Termination> {
        self.termination
    }
    /// The error behind the last `InvalidAction`/`PhysicsDiverged`
    /// termination (cleared on reset).
    pub fn last_error(&self) -> Option<&TrackerError> {
        self.last_error.as_ref()
    }
    /// Non-finite actions rejected since construction.
    pub fn invalid_actions(&self) -> u64 {
        self.invalid_actions
    }
    /// Steps whose physics diverged since construction.
    pub fn physics_failures(&self) -> u64 {
        self.physics_failures
    }
}
