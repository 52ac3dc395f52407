//! The PPO loop, top to bottom as rsl_rl's `OnPolicyRunner.learn` reads:
//! collect a rollout → bootstrap and compute GAE returns → update
//! (epochs × minibatches of the clipped surrogate, clipped value loss and
//! entropy bonus, adaptive-KL learning rate, global gradient clipping) →
//! log. Checkpointing and progress display belong to the caller, who gets
//! an [`IterationLog`] after every iteration.
//!
//! Rollout buffers are step-major `[T, N]` (sample `t·N + e`), each sample
//! a row of `obs` / `actions` / distribution parameters.

use super::actor::Actor;
use super::config::PpoConfig;
use super::gae::gae;
use super::policy::{AcWorkspace, ActorCritic};
use super::rollout::Rollout;
use super::update::ppo_update;
use super::vec_env::{VecEnv, VecStep};
use faer::MatRef;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::VecDeque;
use std::time::Instant;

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
    #[error(transparent)]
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
    ro: Rollout,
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
            ro: Rollout::default(),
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
        ppo_update(
            &mut self.ac,
            &mut self.ws,
            &self.ro,
            &self.config,
            &mut self.rng,
            &mut log,
        )?;
        // The normaliser's statistics hold still over a rollout and its
        // update (the recorded distributions and the ratios then refer to
        // the same normalisation); the rollout is folded in afterwards.
        if let Some(norm) = &mut self.ac.obs_norm {
            let d = self.ro.obs_dim;
            norm.observe(MatRef::from_row_major_slice(&self.ro.obs, self.ro.len(), d));
        }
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
        self.ro.resize(total, d, a, p);
        if let Actor::Gaussian(g) = &self.ac.actor {
            self.ro.old_log_std = g.log_std().to_vec();
        }
        let mut values = vec![0.0; n];
        let mut final_values = vec![0.0; n];
        for t in 0..t_len {
            let ti = Instant::now();
            let o = MatRef::from_row_major_slice(&self.obs, n, d);
            self.ac.load_obs(&mut self.ws, o, false);
            self.ac.forward(&mut self.ws, &mut values);
            let rows = t * n..(t + 1) * n;
            self.ro.obs[rows.start * d..rows.end * d].copy_from_slice(&self.obs);
            let (acts, logp) = (
                &mut self.ro.act[rows.start * a..rows.end * a],
                &mut self.ro.logp[rows.clone()],
            );
            self.ac
                .actor
                .act(&self.ws.actor, &mut self.rng, false, acts, logp);
            let dist = self.ac.actor.dist(&self.ws.actor);
            for i in 0..n {
                for j in 0..p {
                    self.ro.dist[(rows.start + i) * p + j] = dist[(i, j)];
                }
            }
            self.ro.val[rows.clone()].copy_from_slice(&values);
            log.time_inference_s += ti.elapsed().as_secs_f64();

            let ts = Instant::now();
            let acts = &self.ro.act[rows.start * a..rows.end * a];
            self.env.step(acts, &mut self.obs, &mut self.step_out);
            log.time_sim_s += ts.elapsed().as_secs_f64();
            let s = &self.step_out;
            check_env(&s.rewards, 1, "reward", t)?;
            check_env(&self.obs, d, "observation", t)?;
            for (i, &r) in s.rewards.iter().enumerate() {
                self.ro.rew[rows.start + i] = r;
                self.ro.done[rows.start + i] = s.terminated[i] || s.truncated[i];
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
                        self.ro.rew[rows.start + i] += self.config.gamma * final_values[i];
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
        let c = &self.config;
        gae(
            &self.ro.rew,
            &self.ro.val,
            &self.ro.done,
            &values,
            c.gamma,
            c.lambda,
            &mut self.ro.adv,
            &mut self.ro.ret,
        );
        log.explained_variance = explained_variance(&self.ro.val, &self.ro.ret);
        if c.normalize_advantages {
            normalize(&mut self.ro.adv);
        }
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

/// Mean in f64 (0 for an empty slice).
pub(super) fn mean(x: &[f32]) -> f64 {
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
