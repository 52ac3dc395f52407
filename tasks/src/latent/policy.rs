//! [`LatentPolicy`]: the seam every stage after Stage II acts through. A
//! strategy outputs a latent command; the frozen decoder turns it, with
//! the robot's proprioception, into 29 joint targets
//! `q* = q_default + action_scale · D(s, z / ‖z‖)`.
//!
//! Commands are either a latent `z` (any nonzero vector; it is projected
//! onto the sphere) or a residual `Δz` on a prior sample, `z = μ_P(s) +
//! σ_P(s) ⊙ ε + Δz` (the warmup's residual policy). Rows are samples,
//! slices row-major: `s` `[B, P]`, `z`, `Δz`, `ε` `[B, d]`, actions `[B, A]`.

use super::model::{LatentModel, LatentWorkspace, write_rows};
use faer::MatRef;
use rand::Rng;
use std::sync::Arc;

/// A frozen [`LatentModel`]'s decoder and prior, with scratch space.
#[derive(Clone, Debug)]
pub struct LatentPolicy {
    model: Arc<LatentModel>,
    ws: LatentWorkspace,
}

impl LatentPolicy {
    pub fn new(model: Arc<LatentModel>) -> Self {
        LatentPolicy {
            model,
            ws: LatentWorkspace::default(),
        }
    }

    pub fn model(&self) -> &LatentModel {
        &self.model
    }
    /// `P`: the proprioceptive observation the decoder reads.
    pub fn prop_dim(&self) -> usize {
        self.model.manifest.prop_dim
    }
    /// `d`.
    pub fn latent_dim(&self) -> usize {
        self.model.latent_dim()
    }
    /// `A`.
    pub fn action_dim(&self) -> usize {
        self.model.manifest.action_dim
    }

    fn rows(&self, s_prop: &[f32]) -> usize {
        let p = self.prop_dim();
        assert_eq!(
            s_prop.len() % p,
            0,
            "proprioception: {} values, rows of {p}",
            s_prop.len()
        );
        s_prop.len() / p
    }

    fn load(&mut self, s_prop: &[f32]) -> usize {
        let b = self.rows(s_prop);
        let s = MatRef::from_row_major_slice(s_prop, b, self.prop_dim());
        self.model.load_prop(&mut self.ws, s);
        b
    }

    /// Joint-target actions for latents `z` (projected onto the sphere).
    pub fn decode(&mut self, s_prop: &[f32], z: &[f32], actions: &mut [f32]) {
        let b = self.load(s_prop);
        let d = self.latent_dim();
        assert_eq!(z.len(), b * d, "latents: want [{b}, {d}]");
        self.ws.z = faer::Mat::from_fn(b, d, |i, j| z[i * d + j]);
        let out = self.model.decode_loaded(&mut self.ws);
        write_rows(out, actions);
    }

    /// The prior's mean and log σ for `s_prop`, `[B, d]` each.
    pub fn prior(&mut self, s_prop: &[f32], mean: &mut [f32], log_std: &mut [f32]) {
        self.load(s_prop);
        self.model.prior_loaded(&mut self.ws);
        write_rows(self.ws.prior_mean.as_ref(), mean);
        write_rows(self.ws.prior_log_std.as_ref(), log_std);
    }

    /// `z = μ_P(s) + σ_P(s) ⊙ ε + Δz` into `z` (`dz` empty: no residual).
    pub fn residual_latent(&mut self, s_prop: &[f32], eps: &[f32], dz: &[f32], z: &mut [f32]) {
        let b = self.rows(s_prop);
        let d = self.latent_dim();
        let mut log_std = vec![0.0; b * d];
        self.prior(s_prop, z, &mut log_std);
        assert_eq!(eps.len(), b * d, "ε: want [{b}, {d}]");
        for (k, zk) in z.iter_mut().enumerate() {
            *zk += log_std[k].exp() * eps[k] + dz.get(k).copied().unwrap_or(0.0);
        }
    }

    /// A prior sample for `s_prop` into `z` (`ε` from `rng`).
    pub fn sample_prior<R: Rng + ?Sized>(&mut self, s_prop: &[f32], rng: &mut R, z: &mut [f32]) {
        let n = self.rows(s_prop) * self.latent_dim();
        let eps: Vec<f32> = (0..n)
            .map(|_| striker_nn::init::standard_normal(rng) as f32)
            .collect();
        self.residual_latent(s_prop, &eps, &[], z);
    }
}
