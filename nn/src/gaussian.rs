//! [`GaussianPolicy`]: a diagonal Gaussian whose mean is an [`Mlp`] and whose
//! log-std is a state-independent parameter vector (rsl_rl `ActorCritic`
//! with `noise_std_type = "log"`, cleanrl's `actor_logstd`).
//!
//! For obs: \[B, obs_dim\] → mean μ: \[B, A\], s = log σ: \[A\], actions a: \[B, A\]:
//!
//! ```text
//! log p(a) = Σ_j −(a_j − μ_j)² / (2σ_j²) − s_j − ½ ln 2π        [B]
//! H        = Σ_j ½ + ½ ln 2π + s_j                              (same for every row)
//! ∂log p/∂μ_j = (a_j − μ_j) / σ_j²
//! ∂log p/∂s_j = (a_j − μ_j)² / σ_j² − 1,   ∂H/∂s_j = 1
//! ```
//!
//! The log-std lives in the mean network's [`Params`] as `{name}.log_std`,
//! so one optimiser, one clip and one checkpoint entry cover the policy.

use crate::init::standard_normal;
use crate::mlp::{Mlp, MlpWorkspace};
use crate::params::Params;
use faer::{MatMut, MatRef};
use rand::Rng;

const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;

/// A Gaussian policy head over an MLP mean.
#[derive(Clone, Debug, PartialEq)]
pub struct GaussianPolicy {
    mlp: Mlp,
    log_std: usize,
}

/// Workspace of a [`GaussianPolicy`]: the mean network's cache and the
/// ∂L/∂μ buffer.
#[derive(Clone, Debug, Default)]
pub struct PolicyWorkspace {
    /// The mean network's workspace.
    pub mlp: MlpWorkspace,
    d_mean: Vec<f32>,
}

impl PolicyWorkspace {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }
    /// The mean of the last forward, [B, A].
    pub fn mean(&self) -> MatRef<'_, f32> {
        self.mlp.output()
    }
}

impl GaussianPolicy {
    /// Wraps `mlp` (its outputs are the action means) and appends
    /// `{name}.log_std` = ln(`init_std`) for every action.
    pub fn new(mut mlp: Mlp, init_std: f32) -> Self {
        let a = mlp.out_dim();
        let log_std = mlp
            .params_mut()
            .push("log_std", &[a], &vec![init_std.ln(); a]);
        GaussianPolicy { mlp, log_std }
    }
    /// The mean network.
    pub fn mlp(&self) -> &Mlp {
        &self.mlp
    }
    /// Parameters (mean network and log-std).
    pub fn params(&self) -> &Params {
        self.mlp.params()
    }
    /// Parameters, mutable.
    pub fn params_mut(&mut self) -> &mut Params {
        self.mlp.params_mut()
    }
    /// Action dimension A.
    pub fn action_dim(&self) -> usize {
        self.mlp.out_dim()
    }
    /// log σ, \[A\].
    pub fn log_std(&self) -> &[f32] {
        &self.params().values()[self.log_std..self.log_std + self.action_dim()]
    }

    /// The mean μ for obs: [B, obs_dim], as a view into `ws`.
    pub fn forward<'w>(
        &self,
        ws: &'w mut PolicyWorkspace,
        obs: MatRef<'_, f32>,
    ) -> MatRef<'w, f32> {
        self.mlp.forward(&mut ws.mlp, obs)
    }

    /// log p(a | μ) per row into `out` \[B\].
    pub fn log_prob(&self, mean: MatRef<'_, f32>, actions: MatRef<'_, f32>, out: &mut [f32]) {
        let b = mean.nrows();
        assert_eq!(
            (actions.nrows(), actions.ncols()),
            (b, self.action_dim()),
            "actions shape"
        );
        assert_eq!(out.len(), b, "log_prob output length");
        out.fill(0.0);
        for (j, &s) in self.log_std().iter().enumerate() {
            let inv_var = (-2.0 * s).exp();
            let c = s + HALF_LN_2PI as f32;
            for (i, o) in out.iter_mut().enumerate() {
                let d = actions[(i, j)] - mean[(i, j)];
                *o += -0.5 * d * d * inv_var - c;
            }
        }
    }

    /// Entropy of each row's distribution (state-independent).
    pub fn entropy(&self) -> f32 {
        self.log_std()
            .iter()
            .map(|&s| 0.5 + HALF_LN_2PI + s as f64)
            .sum::<f64>() as f32
    }

    /// a = μ + σ·ε with ε ~ N(0, 1), into `out` [B, A].
    pub fn sample<R: Rng + ?Sized>(
        &self,
        mean: MatRef<'_, f32>,
        rng: &mut R,
        mut out: MatMut<'_, f32>,
    ) {
        assert_eq!(
            (out.nrows(), out.ncols()),
            (mean.nrows(), self.action_dim()),
            "sample output shape"
        );
        for i in 0..mean.nrows() {
            for (j, &s) in self.log_std().iter().enumerate() {
                out[(i, j)] = mean[(i, j)] + s.exp() * standard_normal(rng) as f32;
            }
        }
    }

    /// Accumulates the gradient of a loss L(log p, H) into the parameters:
    /// `d_log_prob` \[B\] is ∂L/∂log p per row and `d_entropy` is ∂L/∂H (for
    /// a loss −c·mean(H) it is −c). Uses the mean cached in `ws` by the last
    /// [`GaussianPolicy::forward`].
    pub fn backward(
        &mut self,
        ws: &mut PolicyWorkspace,
        actions: MatRef<'_, f32>,
        d_log_prob: &[f32],
        d_entropy: f32,
    ) {
        let mean = ws.mlp.output();
        let (b, a) = (mean.nrows(), self.action_dim());
        assert_eq!((actions.nrows(), actions.ncols()), (b, a), "actions shape");
        assert_eq!(d_log_prob.len(), b, "d_log_prob length");
        ws.d_mean.resize(b * a, 0.0);
        let off = self.log_std;
        let (values, grads) = self.mlp.params_mut().values_and_grads_mut();
        for j in 0..a {
            let inv_var = (-2.0 * values[off + j]).exp();
            let mut g_s = d_entropy as f64;
            let col = &mut ws.d_mean[j * b..(j + 1) * b];
            for (i, dm) in col.iter_mut().enumerate() {
                let d = actions[(i, j)] - mean[(i, j)];
                *dm = d_log_prob[i] * d * inv_var;
                g_s += (d_log_prob[i] * (d * d * inv_var - 1.0)) as f64;
            }
            grads[off + j] += g_s as f32;
        }
        let d_mean = MatRef::from_column_major_slice(&ws.d_mean, b, a);
        self.mlp.backward(&mut ws.mlp, d_mean);
    }
}
