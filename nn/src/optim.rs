//! Adam and AdamW with PyTorch's defaults and update order, and gradient
//! clipping like `torch.nn.utils.clip_grad_norm_`.
//!
//! One step t (t = 1, 2, …) on every element, as `torch.optim.Adam`
//! (`_single_tensor_adam`, amsgrad off) does it, in f32 except the scalar
//! bias corrections (f64 like Python floats):
//!
//! ```text
//! AdamW:  θ ← θ · (1 − lr·λ)                      (decoupled decay)
//! Adam:   g ← g + λ·θ                             (L2 in the gradient)
//! m ← m + (1 − β₁)(g − m)                         (torch's lerp)
//! v ← v·β₂ + (1 − β₂)·g·g
//! θ ← θ − (lr / (1 − β₁ᵗ)) · m / (√v / √(1 − β₂ᵗ) + ε)
//! ```
//!
//! m and v have the layout of the [`Params`] buffer they belong to, so a
//! checkpoint stores them per tensor (`adam.actor.0.weight.m`).

use crate::params::Params;
use serde::{Deserialize, Serialize};

/// Hyper-parameters of [`Adam`]. Defaults are PyTorch's `Adam`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AdamConfig {
    /// Learning rate. Default 1e-3; may change every step (adaptive-KL).
    pub lr: f64,
    /// β₁, default 0.9.
    pub beta1: f64,
    /// β₂, default 0.999.
    pub beta2: f64,
    /// ε, default 1e-8.
    pub eps: f64,
    /// λ, default 0 (Adam) or 0.01 (AdamW).
    pub weight_decay: f64,
    /// Decoupled weight decay (AdamW). Default false.
    pub decoupled: bool,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig::adam()
    }
}

impl AdamConfig {
    /// `torch.optim.Adam` defaults: lr 1e-3, betas (0.9, 0.999), eps 1e-8,
    /// weight_decay 0.
    pub fn adam() -> Self {
        AdamConfig {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
            decoupled: false,
        }
    }
    /// `torch.optim.AdamW` defaults: as Adam with weight_decay 0.01, decoupled.
    pub fn adamw() -> Self {
        AdamConfig {
            weight_decay: 0.01,
            decoupled: true,
            ..AdamConfig::adam()
        }
    }
    /// The same with another learning rate.
    pub fn with_lr(self, lr: f64) -> Self {
        AdamConfig { lr, ..self }
    }
}

/// Adam (or AdamW, by [`AdamConfig::decoupled`]) state for one [`Params`].
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    /// Hyper-parameters; `config.lr` may be changed between steps.
    pub config: AdamConfig,
    pub(crate) step: u64,
    pub(crate) m: Vec<f32>,
    pub(crate) v: Vec<f32>,
}

impl Adam {
    /// Zero moments for `params`.
    pub fn new(config: AdamConfig, params: &Params) -> Self {
        Adam {
            config,
            step: 0,
            m: vec![0.0; params.len()],
            v: vec![0.0; params.len()],
        }
    }
    /// PyTorch `AdamW` defaults.
    pub fn adamw(params: &Params) -> Self {
        Adam::new(AdamConfig::adamw(), params)
    }
    /// Sets the learning rate for the next steps.
    pub fn set_lr(&mut self, lr: f64) {
        self.config.lr = lr;
    }
    /// The learning rate.
    pub fn lr(&self) -> f64 {
        self.config.lr
    }
    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// First moments, in the parameter layout.
    pub fn m(&self) -> &[f32] {
        &self.m
    }
    /// Second moments, in the parameter layout.
    pub fn v(&self) -> &[f32] {
        &self.v
    }

    /// One update of `params` from its gradient buffer (gradients are left
    /// as they are; zero them before the next backward).
    ///
    /// # Panics
    /// If `params` is not the buffer this state was made for (length).
    pub fn step(&mut self, params: &mut Params) {
        assert_eq!(params.len(), self.m.len(), "Adam state of another network");
        let c = self.config;
        self.step += 1;
        let t = self.step as f64;
        let bc1 = 1.0 - c.beta1.powf(t);
        let bc2_sqrt = (1.0 - c.beta2.powf(t)).sqrt() as f32;
        let neg_step = (-(c.lr / bc1)) as f32;
        let one_m_b1 = (1.0 - c.beta1) as f32;
        let b2 = c.beta2 as f32;
        let one_m_b2 = (1.0 - c.beta2) as f32;
        let eps = c.eps as f32;
        let wd = c.weight_decay as f32;
        let decay = (1.0 - c.lr * c.weight_decay) as f32;
        let (values, grads) = params.values_and_grads_mut();
        let it = values
            .iter_mut()
            .zip(grads.iter())
            .zip(self.m.iter_mut().zip(self.v.iter_mut()));
        for ((p, &g), (m, v)) in it {
            let g = if c.decoupled {
                if c.weight_decay != 0.0 {
                    *p *= decay;
                }
                g
            } else if c.weight_decay != 0.0 {
                g + wd * *p
            } else {
                g
            };
            *m += one_m_b1 * (g - *m);
            *v = *v * b2 + one_m_b2 * g * g;
            let denom = v.sqrt() / bc2_sqrt + eps;
            *p += neg_step * *m / denom;
        }
    }
}

/// Scales gradients so their total L2 norm is at most `max_norm`, like
/// `torch.nn.utils.clip_grad_norm_`: norm = ‖(‖g₁‖, ‖g₂‖, …)‖₂,
/// coef = max_norm / (norm + 1e-6), applied only when coef < 1. Norms are
/// summed in f64. Returns the norm before clipping (NaN/Inf if a gradient
/// is; nothing is scaled then — check with [`Params::check_grads_finite`]).
pub fn clip_grad_norm(grads: &mut [&mut [f32]], max_norm: f32) -> f32 {
    let total: f64 = grads
        .iter()
        .map(|g| g.iter().map(|&x| (x as f64) * (x as f64)).sum::<f64>())
        .sum::<f64>()
        .sqrt();
    let norm = total as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        grads
            .iter_mut()
            .for_each(|g| g.iter_mut().for_each(|x| *x *= coef));
    }
    norm
}
