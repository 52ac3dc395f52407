//! The PPO loop, top to bottom as rsl_rl's `OnPolicyRunner.learn` reads:
//! collect a rollout → bootstrap and compute GAE returns → update
//! (epochs × minibatches of the clipped surrogate, clipped value loss and
//! entropy bonus, adaptive-KL learning rate, global gradient clipping) →
//! log. Checkpointing and progress display belong to the caller, who gets
//! an [`IterationLog`] after every iteration.
//!
//! Rollout buffers are step-major `[T, N]` (sample `t·N + e`), each sample
//! a row of `obs` / `actions` / distribution parameters.

use super::config::PpoConfig;
use super::gae::gae;
use super::policy::ActorCritic;
use super::update::ppo_update;
use faer::MatRef;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::time::Instant;
use striker_tasks::policy::AcWorkspace;
use striker_tasks::rollout::{CollectStats, Collector, Rollout, RolloutError, Segment, VecEnv};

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
    #[error(transparent)]
    EnvOutput(#[from] RolloutError),
    #[error("non-finite {0} in the PPO update (learning rate or loss scale too large?)")]
    Update(String),
    #[error(transparent)]
    Config(#[from] super::config::PpoConfigError),
}

/// The local loop: a [`Collector`] over its own envs, GAE and the PPO update.
pub struct Trainer {
    pub config: PpoConfig,
    pub ac: ActorCritic,
    pub collector: Collector,
    ws: AcWorkspace,
    ro: Rollout,
    seg: Segment,
    pub iteration: usize,
    pub env_steps: u64,
}

impl Trainer {
    /// Fresh networks from `seed`; resets the envs. One ChaCha8 stream
    /// seeded `seed` initialises the networks, then samples the actions and
    /// shuffles the minibatches.
    pub fn new(config: PpoConfig, env: VecEnv, seed: u64) -> Result<Self, TrainError> {
        config.validate()?;
        assert_eq!(
            env.num_lanes(),
            config.num_envs,
            "VecEnv lanes vs ppo.num_envs"
        );
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let ac = ActorCritic::new(&config, env.seat(), &mut rng);
        Ok(Trainer {
            config,
            ac,
            collector: Collector::new(env, rng),
            ws: AcWorkspace::default(),
            ro: Rollout::default(),
            seg: Segment::default(),
            iteration: 0,
            env_steps: 0,
        })
    }

    /// The environments.
    pub fn env(&self) -> &VecEnv {
        &self.collector.env
    }

    /// One collect → returns → update iteration.
    pub fn iterate(&mut self) -> Result<IterationLog, TrainError> {
        self.iterate_shaped(&mut |_, _| Ok(()))
    }

    /// [`iterate`](Self::iterate) with `shape` run on the collected
    /// rollout before the returns: it may rewrite `ro.rew` (e.g. add a
    /// style reward from `ro.extras`; `seg` holds the raw rewards, `ro.rew`
    /// has `γ·V(final)` added on truncated steps).
    pub fn iterate_shaped(
        &mut self,
        shape: &mut dyn FnMut(&mut Rollout, &Segment) -> Result<(), TrainError>,
    ) -> Result<IterationLog, TrainError> {
        let start = Instant::now();
        let mut log = IterationLog::default();
        let c = &self.config;
        let stats = self.collector.collect(
            &self.ac.policy,
            c.steps_per_env,
            c.gamma,
            &mut self.ro,
            &mut self.seg,
        )?;
        log.add_collection(&stats);
        shape(&mut self.ro, &self.seg)?;
        self.env_steps += self.ro.len() as u64;
        log.explained_variance = compute_returns(&mut self.ro, &self.seg.last_values, c);
        let t = Instant::now();
        ppo_update(
            &mut self.ac,
            &mut self.ws,
            &self.ro,
            c,
            self.collector.rng_mut(),
            &mut log,
        )?;
        // The normaliser's statistics hold still over a rollout and its
        // update (the recorded distributions and the ratios then refer to
        // the same normalisation); the rollout is folded in afterwards.
        observe_rollout(&mut self.ac, &self.ro);
        log.time_update_s = t.elapsed().as_secs_f64();
        self.iteration += 1;
        log.iteration = self.iteration;
        log.env_steps = self.env_steps;
        (log.mean_return, log.mean_episode_length) = self.collector.recent_means();
        log.learning_rate = self.ac.actor_opt.lr();
        log.steps_per_s = self.config.batch_size() as f64 / start.elapsed().as_secs_f64();
        Ok(log)
    }
}

impl IterationLog {
    /// Adds a collection's time split and episode count.
    pub fn add_collection(&mut self, s: &CollectStats) {
        self.time_sim_s += s.time_sim_s;
        self.time_inference_s += s.time_inference_s;
        self.episodes += s.episodes;
    }
}

/// Folds a rollout's raw observations into the observation normaliser (if any).
pub fn observe_rollout(ac: &mut ActorCritic, ro: &Rollout) {
    let d = ro.obs_dim;
    ac.policy
        .observe(MatRef::from_row_major_slice(&ro.obs, ro.len(), d));
}

/// GAE advantages and returns over a filled rollout (`last_values`
/// `V(s_T)` `[N]`, `ro.rew` already bootstrapped on truncated steps), then
/// advantage normalisation if configured. Returns the explained variance
/// of the values before the update.
pub fn compute_returns(ro: &mut Rollout, last_values: &[f32], c: &PpoConfig) -> f64 {
    gae(
        &ro.rew,
        &ro.val,
        &ro.done,
        last_values,
        c.gamma,
        c.lambda,
        &mut ro.adv,
        &mut ro.ret,
    );
    let ev = explained_variance(&ro.val, &ro.ret);
    if c.normalize_advantages {
        normalize(&mut ro.adv);
    }
    ev
}

/// Mean in f64 (0 for an empty slice).
pub(super) fn mean(x: &[f32]) -> f64 {
    x.iter().map(|&v| v as f64).sum::<f64>() / x.len().max(1) as f64
}

/// Zero mean, unit variance (in place).
pub(super) fn normalize(x: &mut [f32]) {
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
