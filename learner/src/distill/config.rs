//! [`DistillConfig`]: `striker train distill`'s `[distill]` section.

use serde::{Deserialize, Serialize};

/// Online DAgger of a tracker into the latent model. Every field
/// documents its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DistillConfig {
    /// Latent dimension d. Default 32 (RoboStriker).
    pub latent_dim: usize,
    /// Encoder hidden widths. Default [512, 256].
    pub encoder_hidden: Vec<usize>,
    /// Decoder hidden widths. Default [512, 256, 128] (the teacher's actor).
    pub decoder_hidden: Vec<usize>,
    /// Prior hidden widths. Default [256, 256].
    pub prior_hidden: Vec<usize>,
    /// "elu", "tanh" or "relu". Default "elu".
    pub activation: String,
    /// λ_prior, the KL weight (after the anneal). Default 0.001 (RoboStriker).
    pub kl_weight: f64,
    /// The KL weight at iteration 0, annealed linearly to `kl_weight`
    /// over `kl_anneal_iterations` (PULSE: 0.01 → 0.001). Default 0.001
    /// (no anneal).
    pub kl_weight_start: f64,
    /// Default 0.
    pub kl_anneal_iterations: usize,
    /// Adam learning rate. Default 5e-4.
    pub learning_rate: f64,
    /// Global gradient-norm clip of the three networks. Default 1.0.
    pub max_grad_norm: f32,
    /// Environments stepped per iteration. Default 32.
    pub num_envs: usize,
    /// Steps per environment per iteration. Default 32.
    pub steps_per_env: usize,
    /// Threads stepping the environments. Default 2.
    pub env_threads: usize,
    /// Gradient steps per iteration. Default 4.
    pub updates_per_iteration: usize,
    /// Samples per gradient step, drawn uniformly from the buffer. Default 1024.
    pub minibatch: usize,
    /// Aggregated (observation, label) pairs kept; beyond it the oldest
    /// are overwritten. Default 200 000 (~190 MB for the G1 tracker; at
    /// most 2^21).
    pub buffer: usize,
    /// Iterations at the start in which the teacher acts (its labels are
    /// the actions; the student only learns): a warm start. Default 0.
    pub teacher_forcing_iterations: usize,
}

impl Default for DistillConfig {
    fn default() -> Self {
        DistillConfig {
            latent_dim: 32,
            encoder_hidden: vec![512, 256],
            decoder_hidden: vec![512, 256, 128],
            prior_hidden: vec![256, 256],
            activation: "elu".into(),
            kl_weight: 0.001,
            kl_weight_start: 0.001,
            kl_anneal_iterations: 0,
            learning_rate: 5e-4,
            max_grad_norm: 1.0,
            num_envs: 32,
            steps_per_env: 32,
            env_threads: 2,
            updates_per_iteration: 4,
            minibatch: 1024,
            buffer: 200_000,
            teacher_forcing_iterations: 0,
        }
    }
}

/// A configuration value out of range: names the key and the value.
#[derive(Debug, thiserror::Error)]
#[error("distill config: `{key}` = {value}: {reason}")]
pub struct DistillConfigError {
    pub key: &'static str,
    pub value: String,
    pub reason: &'static str,
}

impl DistillConfig {
    /// The KL weight at `iteration`.
    pub fn kl_weight_at(&self, iteration: usize) -> f64 {
        if iteration >= self.kl_anneal_iterations {
            return self.kl_weight;
        }
        let f = iteration as f64 / self.kl_anneal_iterations as f64;
        self.kl_weight_start + f * (self.kl_weight - self.kl_weight_start)
    }

    /// Checks ranges; run after parsing and overrides.
    pub fn validate(&self) -> Result<(), DistillConfigError> {
        let err = |key, value: &dyn std::fmt::Display, reason| {
            Err(DistillConfigError {
                key,
                value: value.to_string(),
                reason,
            })
        };
        for (key, v, max) in [
            ("distill.latent_dim", self.latent_dim, 1024),
            ("distill.num_envs", self.num_envs, 4096),
            ("distill.steps_per_env", self.steps_per_env, 1 << 16),
            ("distill.env_threads", self.env_threads, 256),
            (
                "distill.updates_per_iteration",
                self.updates_per_iteration,
                1 << 16,
            ),
            ("distill.minibatch", self.minibatch, 1 << 20),
            ("distill.buffer", self.buffer, 1 << 21),
        ] {
            if v == 0 || v > max {
                return err(key, &v, "out of range (must be >= 1 and not absurd)");
            }
        }
        for (key, v) in [
            ("distill.kl_weight", self.kl_weight),
            ("distill.kl_weight_start", self.kl_weight_start),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return err(key, &v, "must be >= 0 and finite");
            }
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return err("distill.learning_rate", &self.learning_rate, "must be > 0");
        }
        if !(self.max_grad_norm > 0.0) {
            return err("distill.max_grad_norm", &self.max_grad_norm, "must be > 0");
        }
        if !["elu", "tanh", "relu"].contains(&self.activation.as_str()) {
            return err("distill.activation", &self.activation, "elu, tanh or relu");
        }
        Ok(())
    }
}
