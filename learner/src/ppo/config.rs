//! PPO hyperparameters. Defaults follow rsl_rl's `PPO` / `OnPolicyRunner`
//! as the G1 tracking tasks run them; every field documents its default.

use serde::{Deserialize, Serialize};
use striker_tasks::policy::NetSpec;

/// Learning-rate schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Schedule {
    /// rsl_rl's adaptive schedule: after each minibatch, lr ÷ 1.5 if
    /// KL > 2·desired_kl, lr × 1.5 if KL < desired_kl / 2 (within
    /// [`PpoConfig::lr_min`, `PpoConfig::lr_max`]).
    Adaptive,
    /// The learning rate stays at `learning_rate`.
    Fixed,
}

/// Everything PPO needs besides the environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Parallel environments. Default 16.
    pub num_envs: usize,
    /// Steps per environment per iteration (rollout length T). Default 24.
    pub steps_per_env: usize,
    /// Threads stepping the environments (1 = inline). Default 1.
    pub env_threads: usize,
    /// Passes over each rollout. Default 5.
    pub epochs: usize,
    /// Minibatches per pass. Default 4.
    pub minibatches: usize,
    /// Surrogate clip ε. Default 0.2.
    pub clip: f32,
    /// Discount γ. Default 0.99.
    pub gamma: f32,
    /// GAE λ. Default 0.95.
    pub lambda: f32,
    /// Value-loss weight. Default 1.0.
    pub value_coef: f32,
    /// Clip the value loss around the old values (by `clip`). Default true.
    pub clipped_value_loss: bool,
    /// Entropy bonus weight. Default 0.005.
    pub entropy_coef: f32,
    /// Adam learning rate (initial, for the adaptive schedule). Default 1e-3.
    pub learning_rate: f64,
    /// Default "adaptive".
    pub schedule: Schedule,
    /// Target KL of the adaptive schedule. Default 0.01.
    pub desired_kl: f32,
    /// Floor of the adaptive schedule. Default 1e-5 (rsl_rl).
    pub lr_min: f64,
    /// Ceiling of the adaptive schedule. Default 1e-2 (rsl_rl).
    pub lr_max: f64,
    /// Global gradient-norm clip (actor and critic together). Default 1.0.
    pub max_grad_norm: f32,
    /// Normalise advantages over the rollout. Default true.
    pub normalize_advantages: bool,
    /// Normalise observations with running statistics. Default true.
    pub normalize_observations: bool,
    /// Initial action standard deviation (Gaussian). Default 1.0.
    pub init_noise_std: f32,
    /// Actor hidden widths. Default [512, 256, 128].
    pub actor_hidden: Vec<usize>,
    /// Critic hidden widths. Default [512, 256, 128].
    pub critic_hidden: Vec<usize>,
    /// Hidden activation: "elu", "tanh" or "relu". Default "elu".
    pub activation: String,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            num_envs: 16,
            steps_per_env: 24,
            env_threads: 1,
            epochs: 5,
            minibatches: 4,
            clip: 0.2,
            gamma: 0.99,
            lambda: 0.95,
            value_coef: 1.0,
            clipped_value_loss: true,
            entropy_coef: 0.005,
            learning_rate: 1e-3,
            schedule: Schedule::Adaptive,
            desired_kl: 0.01,
            lr_min: 1e-5,
            lr_max: 1e-2,
            max_grad_norm: 1.0,
            normalize_advantages: true,
            normalize_observations: true,
            init_noise_std: 1.0,
            actor_hidden: vec![512, 256, 128],
            critic_hidden: vec![512, 256, 128],
            activation: "elu".into(),
        }
    }
}

/// A configuration value out of range: names the key and the value.
#[derive(Debug, thiserror::Error)]
#[error("ppo config: `{key}` = {value}: {reason}")]
pub struct PpoConfigError {
    pub key: &'static str,
    pub value: String,
    pub reason: &'static str,
}

impl PpoConfig {
    /// The networks' shape and initialisation.
    pub fn net(&self) -> NetSpec {
        NetSpec {
            actor_hidden: self.actor_hidden.clone(),
            critic_hidden: self.critic_hidden.clone(),
            activation: self.activation.clone(),
            normalize_observations: self.normalize_observations,
            init_noise_std: self.init_noise_std,
        }
    }

    /// Checks ranges; run after parsing and overrides.
    pub fn validate(&self) -> Result<(), PpoConfigError> {
        let err = |key, value: &dyn std::fmt::Display, reason| {
            Err(PpoConfigError {
                key,
                value: value.to_string(),
                reason,
            })
        };
        let batch = self.num_envs * self.steps_per_env;
        if self.num_envs == 0 || self.steps_per_env == 0 {
            return err(
                "ppo.num_envs",
                &self.num_envs,
                "envs and steps_per_env must be >= 1",
            );
        }
        if self.minibatches == 0 || self.minibatches > batch {
            return err(
                "ppo.minibatches",
                &self.minibatches,
                "must be in [1, num_envs * steps_per_env]",
            );
        }
        if self.epochs == 0 {
            return err("ppo.epochs", &self.epochs, "must be >= 1");
        }
        if self.env_threads == 0 {
            return err("ppo.env_threads", &self.env_threads, "must be >= 1");
        }
        if !(self.clip > 0.0 && self.clip < 1.0) {
            return err("ppo.clip", &self.clip, "must be in (0, 1)");
        }
        if !((0.0..=1.0).contains(&self.gamma) && (0.0..=1.0).contains(&self.lambda)) {
            return err(
                "ppo.gamma",
                &self.gamma,
                "gamma and lambda must be in [0, 1]",
            );
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return err("ppo.learning_rate", &self.learning_rate, "must be > 0");
        }
        if !(self.lr_min > 0.0 && self.lr_min <= self.lr_max && self.lr_max.is_finite()) {
            return err(
                "ppo.lr_min",
                &self.lr_min,
                "must be > 0 and <= ppo.lr_max (finite)",
            );
        }
        if !(self.desired_kl > 0.0) {
            return err("ppo.desired_kl", &self.desired_kl, "must be > 0");
        }
        if !(self.max_grad_norm > 0.0) {
            return err("ppo.max_grad_norm", &self.max_grad_norm, "must be > 0");
        }
        if !(self.init_noise_std > 0.0) {
            return err("ppo.init_noise_std", &self.init_noise_std, "must be > 0");
        }
        if !["elu", "tanh", "relu"].contains(&self.activation.as_str()) {
            return err(
                "ppo.activation",
                &self.activation,
                "must be elu, tanh or relu",
            );
        }
        if !(self.value_coef >= 0.0 && self.entropy_coef >= 0.0) {
            return err(
                "ppo.value_coef",
                &self.value_coef,
                "loss weights must be >= 0",
            );
        }
        Ok(())
    }

    /// Samples per rollout: `num_envs · steps_per_env`.
    pub fn batch_size(&self) -> usize {
        self.num_envs * self.steps_per_env
    }
}
