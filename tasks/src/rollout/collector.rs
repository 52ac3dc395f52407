//! Rollout collection, shared by the learner's local trainer and the
//! distributed actors: a [`VecEnv`], its current observations, the
//! sampling RNG, scratch space and the recent finished episodes.
//!
//! One [`Collector::collect`] call steps every lane `T` times under a given
//! [`Policy`] and fills, step-major `[T, N]` (sample `t·N + e`):
//!
//! - a [`Rollout`]: raw observations, sampled actions, distribution
//!   parameters, log-probabilities, values `V(s_t)`, rewards with
//!   `γ·V(final observation)` added on truncated steps, done flags;
//! - a [`Segment`]: what a [`TrajectoryChunk`](striker_proto::TrajectoryChunk)
//!   carries besides that: the raw rewards, `terminated` and `truncated`
//!   separately, `V(final observation)` on truncated steps, `V(s_T)` of the
//!   observation after the last step `[N]`, and the episodes that ended.
//!
//! Returns and advantages are left to the learner, which computes them over
//! several actors' segments exactly as its local trainer does over one.

use super::buffer::Rollout;
use super::vec_env::{Episode, VecEnv, VecStep};
use crate::policy::{AcWorkspace, Actor, Policy};
use faer::MatRef;
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use std::time::Instant;

/// Episodes kept for the running mean return and length.
pub const RECENT_EPISODES: usize = 100;

/// What one collection produced besides the [`Rollout`], step-major `[T, N]`.
#[derive(Clone, Debug, Default)]
pub struct Segment {
    /// Steps per env `T`.
    pub steps: usize,
    /// Rewards as the envs returned them (no bootstrap added) `[T·N]`.
    pub rewards: Vec<f32>,
    /// The episode ended in a terminal state after this step `[T·N]`.
    pub terminated: Vec<bool>,
    /// A time limit cut the episode after this step `[T·N]`.
    pub truncated: Vec<bool>,
    /// `V(final observation)` on truncated steps, 0 elsewhere `[T·N]`.
    pub truncation_values: Vec<f32>,
    /// `V(s_T)` of the observation after the last step `[N]`.
    pub last_values: Vec<f32>,
    /// Episodes that ended during the collection, in step order.
    pub episodes: Vec<Episode>,
}

/// Time and episodes of one [`Collector::collect`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CollectStats {
    /// Wall time in the envs' `step`, s.
    pub time_sim_s: f64,
    /// Wall time in the policy's forward passes, s.
    pub time_inference_s: f64,
    /// Episodes that ended.
    pub episodes: usize,
}

/// A non-finite number came out of an environment; names where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("non-finite {what} from env lane {env} at rollout step {step} (check the environment)")]
pub struct RolloutError {
    /// `reward`, `observation` or `final observation`.
    pub what: &'static str,
    /// The lane.
    pub env: usize,
    /// The step within the collection.
    pub step: usize,
}

/// Lockstep envs plus everything needed to act in them.
pub struct Collector {
    pub env: VecEnv,
    rng: ChaCha8Rng,
    ws: AcWorkspace,
    obs: Vec<f32>,
    step_out: VecStep,
    values: Vec<f32>,
    final_values: Vec<f32>,
    recent: VecDeque<(f64, usize)>,
    /// Environment steps collected so far (all envs).
    pub env_steps: u64,
}

impl Collector {
    /// Resets the envs; `rng` draws the sampled actions.
    pub fn new(mut env: VecEnv, rng: ChaCha8Rng) -> Self {
        let mut obs = vec![0.0; env.num_lanes() * env.obs_dim()];
        env.reset(&mut obs);
        Collector {
            env,
            rng,
            ws: AcWorkspace::default(),
            obs,
            step_out: VecStep::default(),
            values: Vec::new(),
            final_values: Vec::new(),
            recent: VecDeque::new(),
            env_steps: 0,
        }
    }

    /// The sampling RNG (the local trainer also shuffles minibatches with it).
    pub fn rng_mut(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// The current observations `[N, obs]` (the next step's input).
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }

    /// Mean return and length of the last [`RECENT_EPISODES`] finished
    /// episodes (NaN before the first one ends).
    pub fn recent_means(&self) -> (f64, f64) {
        recent_means(&self.recent)
    }

    /// Steps every lane `steps` times under `ac`, filling `ro` and `seg`
    /// (resized here); `gamma` scales the truncation bootstrap added to
    /// `ro.rew`.
    pub fn collect(
        &mut self,
        ac: &Policy,
        steps: usize,
        gamma: f32,
        ro: &mut Rollout,
        seg: &mut Segment,
    ) -> Result<CollectStats, RolloutError> {
        let mut log = CollectStats::default();
        let n = self.env.num_lanes();
        let (d, a, p) = (
            self.env.obs_dim(),
            self.env.action_width(),
            ac.actor.dist_width(),
        );
        let total = n * steps;
        self.prepare(steps, p, ro, seg);
        if let Actor::Gaussian(g) = &ac.actor {
            ro.old_log_std.extend_from_slice(g.log_std());
        }
        self.values.resize(n, 0.0);
        self.final_values.resize(n, 0.0);
        for t in 0..steps {
            let ti = Instant::now();
            let o = MatRef::from_row_major_slice(&self.obs, n, d);
            ac.load_obs(&mut self.ws, o);
            ac.forward(&mut self.ws, &mut self.values);
            let rows = t * n..(t + 1) * n;
            ro.obs[rows.start * d..rows.end * d].copy_from_slice(&self.obs);
            let (acts, logp) = (
                &mut ro.act[rows.start * a..rows.end * a],
                &mut ro.logp[rows.clone()],
            );
            ac.actor
                .act(&self.ws.actor, &mut self.rng, false, acts, logp);
            let dist = ac.actor.dist(&self.ws.actor);
            for i in 0..n {
                for j in 0..p {
                    ro.dist[(rows.start + i) * p + j] = dist[(i, j)];
                }
            }
            ro.val[rows.clone()].copy_from_slice(&self.values);
            log.time_inference_s += ti.elapsed().as_secs_f64();

            self.step_envs(t, ro, seg, &mut log)?;
            let s = &self.step_out;
            // Time-limit truncation: bootstrap with V(final observation).
            if s.truncated.iter().any(|&x| x) {
                let ti = Instant::now();
                check_env(&s.final_obs, d, "final observation", t)?;
                let fo = MatRef::from_row_major_slice(&s.final_obs, n, d);
                ac.load_obs(&mut self.ws, fo);
                ac.value_of_loaded(&mut self.ws, &mut self.final_values);
                for i in 0..n {
                    if s.truncated[i] {
                        ro.rew[rows.start + i] += gamma * self.final_values[i];
                        seg.truncation_values[rows.start + i] = self.final_values[i];
                    }
                }
                log.time_inference_s += ti.elapsed().as_secs_f64();
            }
            self.record_episodes(seg, &mut log);
        }
        self.env_steps += total as u64;
        let ti = Instant::now();
        let o = MatRef::from_row_major_slice(&self.obs, n, d);
        ac.load_obs(&mut self.ws, o);
        ac.value_of_loaded(&mut self.ws, &mut seg.last_values);
        log.time_inference_s += ti.elapsed().as_secs_f64();
        Ok(log)
    }

    /// Steps the envs with the actions of row block `t` of `ro` and
    /// records rewards and done flags (rows `t·N..(t+1)·N`).
    fn step_envs(
        &mut self,
        t: usize,
        ro: &mut Rollout,
        seg: &mut Segment,
        log: &mut CollectStats,
    ) -> Result<(), RolloutError> {
        let (n, d, a) = (
            self.env.num_lanes(),
            self.env.obs_dim(),
            self.env.action_width(),
        );
        let rows = t * n..(t + 1) * n;
        let ts = Instant::now();
        let acts = &ro.act[rows.start * a..rows.end * a];
        self.env.step(acts, &mut self.obs, &mut self.step_out);
        log.time_sim_s += ts.elapsed().as_secs_f64();
        let s = &self.step_out;
        check_env(&s.rewards, 1, "reward", t)?;
        check_env(&self.obs, d, "observation", t)?;
        let x = ro.extras_dim;
        check_env(&s.extras, x.max(1), "extras", t)?;
        ro.extras[rows.start * x..rows.end * x].copy_from_slice(&s.extras);
        for (i, &r) in s.rewards.iter().enumerate() {
            let k = rows.start + i;
            ro.rew[k] = r;
            ro.done[k] = s.terminated[i] || s.truncated[i];
            seg.rewards[k] = r;
            seg.terminated[k] = s.terminated[i];
            seg.truncated[k] = s.truncated[i];
        }
        Ok(())
    }

    /// Sizes `ro` and `seg` for `steps` steps with `p` distribution parameters.
    fn prepare(&mut self, steps: usize, p: usize, ro: &mut Rollout, seg: &mut Segment) {
        let n = self.env.num_lanes();
        let total = n * steps;
        ro.resize(total, self.env.obs_dim(), self.env.action_width(), p);
        ro.extras_dim = self.env.seat().extras_dim;
        ro.extras.resize(total * ro.extras_dim, 0.0);
        ro.old_log_std.clear();
        seg.steps = steps;
        seg.rewards.resize(total, 0.0);
        seg.terminated.resize(total, false);
        seg.truncated.resize(total, false);
        seg.truncation_values.clear();
        seg.truncation_values.resize(total, 0.0);
        seg.last_values.clear();
        seg.last_values.resize(n, 0.0);
        seg.episodes.clear();
    }

    fn record_episodes(&mut self, seg: &mut Segment, log: &mut CollectStats) {
        for e in &self.step_out.episodes {
            push_recent(&mut self.recent, e.ret, e.len);
            seg.episodes.push(*e);
            log.episodes += 1;
        }
    }

    /// Steps every lane `steps` times under a deterministic policy
    /// (`act`: observations `[N, obs]` → actions `[N, action]`, both
    /// row-major), as [`collect`](Self::collect) but with no distribution,
    /// log-probabilities or values (all zero, `dist_width` 0): what a
    /// supervised learner (DAgger) needs.
    pub fn collect_deterministic(
        &mut self,
        act: &mut dyn FnMut(&[f32], &mut [f32]),
        steps: usize,
        ro: &mut Rollout,
        seg: &mut Segment,
    ) -> Result<CollectStats, RolloutError> {
        let mut log = CollectStats::default();
        let (n, d, a) = (
            self.env.num_lanes(),
            self.env.obs_dim(),
            self.env.action_width(),
        );
        self.prepare(steps, 0, ro, seg);
        for t in 0..steps {
            let rows = t * n..(t + 1) * n;
            let ti = Instant::now();
            ro.obs[rows.start * d..rows.end * d].copy_from_slice(&self.obs);
            act(&self.obs, &mut ro.act[rows.start * a..rows.end * a]);
            ro.logp[rows.clone()].fill(0.0);
            ro.val[rows].fill(0.0);
            log.time_inference_s += ti.elapsed().as_secs_f64();
            self.step_envs(t, ro, seg, &mut log)?;
            self.record_episodes(seg, &mut log);
        }
        self.env_steps += (n * steps) as u64;
        Ok(log)
    }
}

/// Appends one episode to a window of the last [`RECENT_EPISODES`].
pub fn push_recent(recent: &mut VecDeque<(f64, usize)>, ret: f64, len: usize) {
    if recent.len() == RECENT_EPISODES {
        recent.pop_front();
    }
    recent.push_back((ret, len));
}

/// Mean return and length of a window (NaN when empty).
pub fn recent_means(recent: &VecDeque<(f64, usize)>) -> (f64, f64) {
    let (n, r, l) = recent.iter().fold((0, 0.0, 0.0), |(n, r, l), e| {
        (n + 1, r + e.0, l + e.1 as f64)
    });
    if n > 0 {
        (r / n as f64, l / n as f64)
    } else {
        (f64::NAN, f64::NAN)
    }
}

/// Fails on the first non-finite value of a row-major `[N, width]` buffer.
fn check_env(
    values: &[f32],
    width: usize,
    what: &'static str,
    step: usize,
) -> Result<(), RolloutError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(RolloutError {
            what,
            env: i / width,
            step,
        }),
    }
}
