//! The PPO loop, top to bottom as rsl_rl's `OnPolicyRunner.learn` reads:
//! collect a rollout → bootstrap and compute GAE returns → update
//! (epochs × minibatches of the clipped surrogate, clipped value loss and
//! entropy bonus, adaptive-KL learning rate, global gradient clipping) →
//! log. Checkpointing and progress display belong to the caller, who gets
//! an [`IterationLog`] after every iteration.
//!
//! Rollout buffers are step-major `[T, N]` (sample `t·N + e`), each sample
//! a row of `obs` / `actions` / distribution parameters.

use super::actor::{Actor, gather};
use super::config::{PpoConfig, Schedule};
use super::gae::gae;
use super::policy::{AcWorkspace, ActorCritic};
use super::vec_env::{VecEnv, VecStep};
use faer::{Mat, MatRef};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::VecDeque;
use std::time::Instant;
use striker_nn::clip_grad_norm;

/// What one iteration did, for logs and curves.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct IterationLog {
    pub iteration: usize,
    /// Environment steps so far (all envs).
    pub env_steps: u64,
    /// Mean undiscounted return and length of the last 100 finished
    /// episodes (NaN before the first one ends).
    pub mean_return: f64,
    pub mean_episode_length: f64,
    /// Episodes that ended during this iteration.
    pub episodes: usize,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    /// Mean over minibatches of E[(r − 1) − log r] (r the probability ratio).
    pub approx_kl: f64,
    /// Fraction of samples whose ratio left [1 − ε, 1 + ε].
    pub clipfrac: f64,
    /// 1 − Var(R − V) / Var(R) over the rollout, before the update.
    pub explained_variance: f64,
    pub learning_rate: f64,
    /// Pre-clip global gradient norm, mean over minibatches.
    pub grad_norm: f64,
    pub steps_per_s: f64,
    /// Wall time split, s.
    pub time_sim_s: f64,
    pub time_inference_s: f64,
    pub time_update_s: f64,
}

/// A non-finite number reached the learner; names its source.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("non-finite {what} from env {env} at rollout step {step} (check the environment)")]
    EnvOutput {
        what: &'static str,
        env: usize,
        step: usize,
    },
    #[error("non-finite {0} in the PPO update (learning rate or loss scale too large?)")]
    Update(String),
    #[error("{0}")]
    Config(#[from] super::config::PpoConfigError),
}

/// Rollout storage and the loop's state.
pub struct Trainer {
    pub config: PpoConfig,
    pub ac: ActorCritic,
    pub env: VecEnv,
    rng: ChaCha8Rng,
    ws: AcWorkspace,
    obs: Vec<f32>,
    step_out: VecStep,
    // [T·N, ·] rollout buffers
    buf_obs: Vec<f32>,
    buf_act: Vec<f32>,
    buf_dist: Vec<f32>,
    buf_logp: Vec<f32>,
    buf_val: Vec<f32>,
    buf_rew: Vec<f32>,
    buf_done: Vec<bool>,
    adv: Vec<f32>,
    ret: Vec<f32>,
    old_log_std: Vec<f32>,
    recent: VecDeque<(f64, usize)>,
    pub iteration: usize,
    pub env_steps: u64,
}

impl Trainer {
    /// Fresh networks from `seed`; resets the envs.
    pub fn new(config: PpoConfig, mut env: VecEnv, seed: u64) -> Result<Self, TrainError> {
        config.validate()?;
        assert_eq!(
            env.num_envs(),
            config.num_envs,
            "VecEnv size vs ppo.num_envs"
        );
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let ac = ActorCritic::new(&config, env.obs_dim(), env.action_space(), &mut rng);
        let mut obs = vec![0.0; env.num_envs() * env.obs_dim()];
        env.reset(&mut obs);
        Ok(Trainer {
            config,
            ac,
            env,
            rng,
            ws: AcWorkspace::default(),
            obs,
            step_out: VecStep::default(),
            buf_obs: Vec::new(),
            buf_act: Vec::new(),
            buf_dist: Vec::new(),
            buf_logp: Vec::new(),
            buf_val: Vec::new(),
            buf_rew: Vec::new(),
            buf_done: Vec::new(),
            adv: Vec::new(),
            ret: Vec::new(),
            old_log_std: Vec::new(),
            recent: VecDeque::new(),
            iteration: 0,
            env_steps: 0,
        })
    }

    /// One collect → returns → update iteration.
    pub fn iterate(&mut self) -> Result<IterationLog, TrainError> {
        let start = Instant::now();
        let mut log = IterationLog::default();
        self.collect(&mut log)?;
        let t = Instant::now();
        self.update(&mut log)?;
        log.time_update_s = t.elapsed().as_secs_f64();
        self.iteration += 1;
        log.iteration = self.iteration;
        log.env_steps = self.env_steps;
        let (n, r, l) = self.recent.iter().fold((0, 0.0, 0.0), |(n, r, l), e| {
            (n + 1, r + e.0, l + e.1 as f64)
        });
        log.mean_return = if n > 0 { r / n as f64 } else { f64::NAN };
        log.mean_episode_length = if n > 0 { l / n as f64 } else { f64::NAN };
        log.learning_rate = self.ac.actor_opt.lr();
        log.steps_per_s = self.config.batch_size() as f64 / start.elapsed().as_secs_f64();
        Ok(log)
    }

    fn collect(&mut self, log: &mut IterationLog) -> Result<(), TrainError> {
        let (n, t_len) = (self.config.num_envs, self.config.steps_per_env);
        let (d, a, p) = (
            self.env.obs_dim(),
            self.env.action_width(),
            self.ac.actor.dist_width(),
        );
        let total = n * t_len;
        self.buf_obs.resize(total * d, 0.0);
        self.buf_act.resize(total * a, 0.0);
        self.buf_dist.resize(total * p, 0.0);
        for b in [&mut self.buf_logp, &mut self.buf_val, &mut self.buf_rew] {
            b.resize(total, 0.0);
        }
        self.buf_done.resize(total, false);
        if let Actor::Gaussian(g) = &self.ac.actor {
            self.old_log_std = g.log_std().to_vec();
        }
        let mut values = vec![0.0; n];
        let mut final_values = vec![0.0; n];
        for t in 0..t_len {
            let ti = Instant::now();
            let o = MatRef::from_row_major_slice(&self.obs, n, d);
            self.ac.load_obs(&mut self.ws, o, true);
            self.ac.forward(&mut self.ws, &mut values);
            let rows = t * n..(t + 1) * n;
            self.buf_obs[rows.start * d..rows.end * d].copy_from_slice(&self.obs);
            let (acts, logp) = (
                &mut self.buf_act[rows.start * a..rows.end * a],
                &mut self.buf_logp[rows.clone()],
            );
            self.ac
                .actor
                .act(&self.ws.actor, &mut self.rng, false, acts, logp);
            let dist = self.ac.actor.dist(&self.ws.actor);
            for i in 0..n {
                for j in 0..p {
                    self.buf_dist[(rows.start + i) * p + j] = dist[(i, j)];
                }
            }
            self.buf_val[rows.clone()].copy_from_slice(&values);
            log.time_inference_s += ti.elapsed().as_secs_f64();

            let ts = Instant::now();
            let acts = &self.buf_act[rows.start * a..rows.end * a];
            self.env.step(acts, &mut self.obs, &mut self.step_out);
            log.time_sim_s += ts.elapsed().as_secs_f64();
            let s = &self.step_out;
            check_env(&s.rewards, 1, "reward", t)?;
            check_env(&self.obs, d, "observation", t)?;
            for (i, &r) in s.rewards.iter().enumerate() {
                self.buf_rew[rows.start + i] = r;
                self.buf_done[rows.start + i] = s.terminated[i] || s.truncated[i];
            }
            // Time-limit truncation: bootstrap with V(final observation).
            if s.truncated.iter().any(|&x| x) {
                let ti = Instant::now();
                check_env(&s.final_obs, d, "final observation", t)?;
                let fo = MatRef::from_row_major_slice(&s.final_obs, n, d);
                self.ac.load_obs(&mut self.ws, fo, false);
                self.ac.value_of_loaded(&mut self.ws, &mut final_values);
                for i in 0..n {
                    if s.truncated[i] {
                        self.buf_rew[rows.start + i] += self.config.gamma * final_values[i];
                    }
                }
                log.time_inference_s += ti.elapsed().as_secs_f64();
            }
            for e in &s.episodes {
                if self.recent.len() == 100 {
                    self.recent.pop_front();
                }
                self.recent.push_back((e.ret, e.len));
                log.episodes += 1;
            }
        }
        self.env_steps += total as u64;
        // Returns and advantages.
        let ti = Instant::now();
        let o = MatRef::from_row_major_slice(&self.obs, n, d);
        self.ac.load_obs(&mut self.ws, o, false);
        self.ac.value_of_loaded(&mut self.ws, &mut values);
        log.time_inference_s += ti.elapsed().as_secs_f64();
        self.adv.resize(total, 0.0);
        self.ret.resize(total, 0.0);
        let c = &self.config;
        gae(
            &self.buf_rew,
            &self.buf_val,
            &self.buf_done,
            &values,
            c.gamma,
            c.lambda,
            &mut self.adv,
            &mut self.ret,
        );
        log.explained_variance = explained_variance(&self.buf_val, &self.ret);
        if c.normalize_advantages {
            normalize(&mut self.adv);
        }
        Ok(())
    }

    fn update(&mut self, log: &mut IterationLog) -> Result<(), TrainError> {
        let c = self.config.clone();
        let total = c.batch_size();
        let mb = total / c.minibatches;
        let (d, a, p) = (
            self.env.obs_dim(),
            self.env.action_width(),
            self.ac.actor.dist_width(),
        );
        let mut idx: Vec<usize> = (0..total).collect();
        let (mut obs, mut act, mut old_dist) = (Mat::new(), Mat::new(), Mat::new());
        let mut v = vec![0.0f32; mb];
        let mut logp = vec![0.0f32; mb];
        let mut ent = vec![0.0f32; mb];
        let mut kl = vec![0.0f32; mb];
        let mut d_logp = vec![0.0f32; mb];
        let d_ent = vec![-c.entropy_coef / mb as f32; mb];
        let mut d_v = Mat::<f32>::zeros(mb, 1);
        let mut sums = [0.0f64; 6]; // policy, value, entropy, approx_kl, clipfrac, grad norm
        let mut updates = 0usize;
        for _ in 0..c.epochs {
            idx.shuffle(&mut self.rng);
            for ids in idx.chunks_exact(mb) {
                gather(&self.buf_obs, d, ids, &mut obs);
                gather(&self.buf_act, a, ids, &mut act);
                gather(&self.buf_dist, p, ids, &mut old_dist);
                self.ac.load_obs(&mut self.ws, obs.as_ref(), false);
                self.ac.forward(&mut self.ws, &mut v);
                let actor = &self.ac.actor;
                actor.log_prob(&self.ws.actor, act.as_ref(), &mut logp);
                actor.entropy(&self.ws.actor, &mut ent);
                if c.schedule == Schedule::Adaptive {
                    actor.kl(
                        &self.ws.actor,
                        old_dist.as_ref(),
                        &self.old_log_std,
                        &mut kl,
                    );
                    let mean_kl = mean(&kl);
                    let mut lr = self.ac.actor_opt.lr();
                    if mean_kl > 2.0 * c.desired_kl as f64 {
                        lr = (lr / 1.5).max(1e-5);
                    } else if mean_kl < c.desired_kl as f64 / 2.0 && mean_kl > 0.0 {
                        lr = (lr * 1.5).min(1e-2);
                    }
                    self.ac.actor_opt.set_lr(lr);
                    self.ac.critic_opt.set_lr(lr);
                }
                let (mut pl, mut vl, mut akl, mut cf) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
                for (k, &i) in ids.iter().enumerate() {
                    let adv = self.adv[i];
                    let log_ratio = logp[k] - self.buf_logp[i];
                    let ratio = log_ratio.exp();
                    let unclipped = -adv * ratio;
                    let clipped = -adv * ratio.clamp(1.0 - c.clip, 1.0 + c.clip);
                    pl += unclipped.max(clipped) as f64;
                    // d/d logp of max(−A·r, −A·clip(r)): −A·r where the
                    // unclipped term is the larger (or they are equal).
                    d_logp[k] = if unclipped >= clipped {
                        -adv * ratio / mb as f32
                    } else {
                        0.0
                    };
                    akl += ((ratio - 1.0) - log_ratio) as f64;
                    cf += ((ratio - 1.0).abs() > c.clip) as u8 as f64;
                    let (ret, old_v) = (self.ret[i], self.buf_val[i]);
                    let e = v[k] - ret;
                    let g = if c.clipped_value_loss {
                        let vc = old_v + (v[k] - old_v).clamp(-c.clip, c.clip);
                        let ec = vc - ret;
                        if e * e >= ec * ec {
                            vl += (e * e) as f64;
                            2.0 * e
                        } else {
                            vl += (ec * ec) as f64;
                            if (v[k] - old_v).abs() < c.clip {
                                2.0 * ec
                            } else {
                                0.0
                            }
                        }
                    } else {
                        vl += (e * e) as f64;
                        2.0 * e
                    };
                    d_v[(k, 0)] = c.value_coef * g / mb as f32;
                }
                self.ac.actor.params_mut().zero_grad();
                self.ac.critic.params_mut().zero_grad();
                self.ac
                    .actor
                    .backward(&mut self.ws.actor, act.as_ref(), &d_logp, &d_ent);
                self.ac.critic.backward(&mut self.ws.critic, d_v.as_ref());
                let norm = clip_grad_norm(
                    &mut [
                        self.ac.actor.params_mut().grads_mut(),
                        self.ac.critic.params_mut().grads_mut(),
                    ],
                    c.max_grad_norm,
                );
                if !norm.is_finite() {
                    let which = [self.ac.actor.params(), self.ac.critic.params()]
                        .iter()
                        .find_map(|p| p.check_finite().err())
                        .map_or("gradient norm".to_string(), |e| format!("gradient ({e})"));
                    return Err(TrainError::Update(which));
                }
                self.ac.actor_opt.step(self.ac.actor.params_mut());
                self.ac.critic_opt.step(self.ac.critic.params_mut());
                let n = mb as f64;
                for (s, x) in
                    sums.iter_mut()
                        .zip([pl / n, vl / n, mean(&ent), akl / n, cf / n, norm as f64])
                {
                    *s += x;
                }
                updates += 1;
            }
        }
        for params in [self.ac.actor.params(), self.ac.critic.params()] {
            params
                .check_finite()
                .map_err(|e| TrainError::Update(format!("parameter ({e})")))?;
        }
        let u = updates.max(1) as f64;
        log.policy_loss = sums[0] / u;
        log.value_loss = sums[1] / u;
        log.entropy = sums[2] / u;
        log.approx_kl = sums[3] / u;
        log.clipfrac = sums[4] / u;
        log.grad_norm = sums[5] / u;
        Ok(())
    }
}

/// Fails on the first non-finite value of a row-major `[N, width]` buffer.
fn check_env(
    values: &[f32],
    width: usize,
    what: &'static str,
    step: usize,
) -> Result<(), TrainError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(TrainError::EnvOutput {
            what,
            env: i / width,
            step,
        }),
    }
}

fn mean(x: &[f32]) -> f64 {
    x.iter().map(|&v| v as f64).sum::<f64>() / x.len().max(1) as f64
}

/// Zero mean, unit variance (in place).
fn normalize(x: &mut [f32]) {
    let m = mean(x);
    let var = x.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / x.len().max(1) as f64;
    let inv = 1.0 / (var.sqrt() + 1e-8);
    for v in x {
        *v = ((*v as f64 - m) * inv) as f32;
    }
}

/// 1 − Var(y − ŷ) / Var(y) (NaN when Var(y) = 0).
pub fn explained_variance(pred: &[f32], y: &[f32]) -> f64 {
    let var = |it: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = it.collect();
        let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len().max(1) as f64
    };
    let vy = var(&mut y.iter().map(|&v| v as f64));
    let vr = var(&mut y.iter().zip(pred).map(|(&a, &b)| (a - b) as f64));
    if vy == 0.0 { f64::NAN } else { 1.0 - vr / vy }
}
