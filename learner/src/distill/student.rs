//! The student's loss and its gradient step (Stage II, RoboStriker eq. 2):
//!
//! ```text
//! z = μ_E(o) + σ_E(o) ⊙ ε,  ε ~ N(0, I)      (reparameterised)
//! â = D(s, z / ‖z‖)
//! L = mean_b ‖a* − â‖²  +  λ · mean_b KL(E(·|o) ‖ P(·|s))
//! ```
//!
//! with `a*` the teacher's label. The gradient flows from the decoder
//! through the sphere projection into the encoder; the KL's into encoder
//! and prior. Log σ outside the clamp gets no gradient. Then the three
//! networks' gradients are clipped together to `max_grad_norm` and each
//! takes an Adam step.

use faer::{Mat, MatRef};
use rand::Rng;
use striker_nn::{
    Adam, AdamConfig, Checkpoint, CheckpointError, DiagGaussian, DiagGaussianGrad, clip_grad_norm,
    init::standard_normal, kl_diag, kl_diag_backward, normalize_rows_backward,
};
use striker_tasks::latent::{LOG_STD_MAX, LOG_STD_MIN, LatentModel, LatentWorkspace};

const OPT_NAMES: [&str; 3] = ["adam.encoder", "adam.decoder", "adam.prior"];

/// A [`LatentModel`] with its three optimisers.
pub struct Student {
    pub model: LatentModel,
    pub opt: [Adam; 3],
    ws: LatentWorkspace,
    eps: Mat<f32>,
    d_out: Mat<f32>,
    d_prior: Mat<f32>,
}

/// One gradient step's figures.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepLog {
    /// `mean_b ‖a* − â‖²`, action units².
    pub recon: f64,
    /// `mean_b KL(E ‖ P)`, nats.
    pub kl: f64,
    /// Gradient norm before clipping.
    pub grad_norm: f64,
}

impl Student {
    pub fn new(model: LatentModel, learning_rate: f64) -> Self {
        let adam = AdamConfig::adam().with_lr(learning_rate);
        let opt = [
            Adam::new(adam, model.encoder.params()),
            Adam::new(adam, model.decoder.params()),
            Adam::new(adam, model.prior.params()),
        ];
        Student {
            model,
            opt,
            ws: LatentWorkspace::default(),
            eps: Mat::new(),
            d_out: Mat::new(),
            d_prior: Mat::new(),
        }
    }

    /// The loss of `obs` `[B, O]` (raw) against `labels` `[B, A]` with
    /// fresh noise from `rng`, without a step (`recon`, `kl` only); leaves
    /// the pass in the workspace for the backward.
    pub fn loss<R: Rng + ?Sized>(
        &mut self,
        obs: MatRef<'_, f32>,
        labels: MatRef<'_, f32>,
        rng: &mut R,
    ) -> StepLog {
        let (m, ws) = (&self.model, &mut self.ws);
        let (b, d) = (obs.nrows(), m.latent_dim());
        m.load_obs(ws, obs);
        m.encode_loaded(ws);
        m.prior_loaded(ws);
        self.eps = Mat::from_fn(b, d, |_, _| standard_normal(rng) as f32);
        ws.z = Mat::from_fn(b, d, |i, j| {
            ws.enc_mean[(i, j)] + ws.enc_log_std[(i, j)].exp() * self.eps[(i, j)]
        });
        let out = m.decode_loaded(ws);
        let a = out.ncols();
        self.d_out.resize_with(b, a, |_, _| 0.0);
        let mut recon = 0.0f64;
        for j in 0..a {
            for i in 0..b {
                let e = out[(i, j)] - labels[(i, j)];
                recon += (e * e) as f64;
                self.d_out[(i, j)] = 2.0 * e / b as f32;
            }
        }
        let mut kl = vec![0.0f32; b];
        let (enc, prior) = gaussians(ws);
        kl_diag(enc, prior, &mut kl);
        StepLog {
            recon: recon / b as f64,
            kl: kl.iter().map(|&k| k as f64).sum::<f64>() / b as f64,
            grad_norm: 0.0,
        }
    }

    /// One gradient step on a minibatch: loss, backward, clip, Adam.
    pub fn step<R: Rng + ?Sized>(
        &mut self,
        obs: MatRef<'_, f32>,
        labels: MatRef<'_, f32>,
        kl_weight: f32,
        max_grad_norm: f32,
        rng: &mut R,
    ) -> StepLog {
        let mut log = self.gradient(obs, labels, kl_weight, rng);
        let m = &mut self.model;
        let norm = clip_grad_norm(
            &mut [
                m.encoder.params_mut().grads_mut(),
                m.decoder.params_mut().grads_mut(),
                m.prior.params_mut().grads_mut(),
            ],
            max_grad_norm,
        );
        log.grad_norm = norm as f64;
        if norm.is_finite() {
            self.opt[0].step(m.encoder.params_mut());
            self.opt[1].step(m.decoder.params_mut());
            self.opt[2].step(m.prior.params_mut());
        }
        log
    }

    /// The loss (`recon + kl_weight · kl`) and its gradient in the three
    /// networks' gradient buffers (overwritten), without a step.
    pub fn gradient<R: Rng + ?Sized>(
        &mut self,
        obs: MatRef<'_, f32>,
        labels: MatRef<'_, f32>,
        kl_weight: f32,
        rng: &mut R,
    ) -> StepLog {
        let log = self.loss(obs, labels, rng);
        let (m, ws) = (&mut self.model, &mut self.ws);
        let (b, d, p) = (obs.nrows(), m.latent_dim(), m.manifest.prop_dim);
        for net in [&mut m.encoder, &mut m.decoder, &mut m.prior] {
            net.params_mut().zero_grad();
        }
        let d_in = m
            .decoder
            .backward_with_input_grad(&mut ws.decoder, self.d_out.as_ref());
        let mut d_z = Mat::zeros(b, d);
        normalize_rows_backward(
            ws.z_hat.as_ref(),
            &ws.norms,
            d_in.subcols(p, d),
            d_z.as_mut(),
        );
        // Encoder output gradient [mean | log σ]; prior's likewise.
        let mut d_enc = Mat::<f32>::zeros(b, 2 * d);
        self.d_prior = Mat::zeros(b, 2 * d);
        {
            let (mut em, mut el) = d_enc.as_mut().split_at_col_mut(d);
            em.copy_from(d_z.as_ref());
            for j in 0..d {
                for i in 0..b {
                    el[(i, j)] = d_z[(i, j)] * self.eps[(i, j)] * ws.enc_log_std[(i, j)].exp();
                }
            }
            let (pm, pl) = self.d_prior.as_mut().split_at_col_mut(d);
            let scale = vec![kl_weight / b as f32; b];
            let (enc, prior) = gaussians(ws);
            kl_diag_backward(
                enc,
                prior,
                &scale,
                DiagGaussianGrad {
                    mean: em,
                    log_std: el,
                },
                DiagGaussianGrad {
                    mean: pm,
                    log_std: pl,
                },
            );
        }
        mask_clamped(ws.encoder.output(), d, &mut d_enc);
        mask_clamped(ws.prior.output(), d, &mut self.d_prior);
        m.encoder.backward(&mut ws.encoder, d_enc.as_ref());
        m.prior.backward(&mut ws.prior, self.d_prior.as_ref());
        log
    }

    /// Model (with its manifest) and optimiser states.
    pub fn save(&self, ck: &mut Checkpoint) {
        let m = &self.model;
        m.save(ck);
        let nets = [m.encoder.params(), m.decoder.params(), m.prior.params()];
        for ((name, opt), p) in OPT_NAMES.iter().zip(&self.opt).zip(nets) {
            ck.add_adam(name, opt, p);
        }
    }

    /// Restores what [`save`](Self::save) wrote into a student of the same shapes.
    pub fn load(&mut self, ck: &Checkpoint) -> Result<(), CheckpointError> {
        let m = &mut self.model;
        ck.load_params(m.encoder.params_mut())?;
        ck.load_params(m.decoder.params_mut())?;
        ck.load_params(m.prior.params_mut())?;
        ck.load_norm("obs_norm", &mut m.obs_norm)?;
        let nets = [m.encoder.params(), m.decoder.params(), m.prior.params()];
        for ((name, opt), p) in OPT_NAMES.iter().zip(&mut self.opt).zip(nets) {
            ck.load_adam(name, opt, p)?;
        }
        Ok(())
    }
}

/// The encoder's and the prior's Gaussians of the last pass.
fn gaussians(ws: &LatentWorkspace) -> (DiagGaussian<'_>, DiagGaussian<'_>) {
    (
        DiagGaussian {
            mean: ws.enc_mean.as_ref(),
            log_std: ws.enc_log_std.as_ref(),
        },
        DiagGaussian {
            mean: ws.prior_mean.as_ref(),
            log_std: ws.prior_log_std.as_ref(),
        },
    )
}

/// Zeroes the log-σ gradient (columns `d..2d`) where the raw output was
/// outside the clamp.
fn mask_clamped(raw: MatRef<'_, f32>, d: usize, grad: &mut Mat<f32>) {
    for j in 0..d {
        for i in 0..raw.nrows() {
            let v = raw[(i, d + j)];
            if !(LOG_STD_MIN..=LOG_STD_MAX).contains(&v) {
                grad[(i, d + j)] = 0.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use striker_tasks::latent::LatentManifest;

    /// The gradient of `recon + λ·kl` through decoder, sphere projection,
    /// reparameterisation and KL matches central differences of the loss
    /// (same noise: the generator is reseeded for every evaluation).
    #[test]
    fn the_students_gradient_matches_finite_differences() {
        let manifest = LatentManifest {
            latent_dim: 3,
            obs_dim: 7,
            prop_dim: 4,
            action_dim: 2,
            encoder_hidden: vec![5],
            decoder_hidden: vec![6],
            prior_hidden: vec![4],
            activation: "tanh".into(),
            action_scale: 0.25,
            teacher: "t".into(),
            teacher_digest: "0".into(),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut s = Student::new(LatentModel::new(manifest, &mut rng), 1e-3);
        let obs = Mat::from_fn(5, 7, |i, j| ((i * 7 + j) as f32 * 0.61).sin());
        let labels = Mat::from_fn(5, 2, |i, j| ((i + 3 * j) as f32 * 0.37).cos());
        let lambda = 0.3f32;
        let loss = |s: &mut Student| {
            let l = s.loss(
                obs.as_ref(),
                labels.as_ref(),
                &mut ChaCha8Rng::seed_from_u64(9),
            );
            l.recon + lambda as f64 * l.kl
        };
        s.gradient(
            obs.as_ref(),
            labels.as_ref(),
            lambda,
            &mut ChaCha8Rng::seed_from_u64(9),
        );
        let h = 1e-2f32;
        for net in 0..3 {
            fn pick(s: &mut Student, net: usize) -> &mut striker_nn::Mlp {
                match net {
                    0 => &mut s.model.encoder,
                    1 => &mut s.model.decoder,
                    _ => &mut s.model.prior,
                }
            }
            let n = pick(&mut s, net).params().len();
            for k in 0..n {
                let g = pick(&mut s, net).params().grads()[k] as f64;
                let x = pick(&mut s, net).params().values()[k];
                pick(&mut s, net).params_mut().values_mut()[k] = x + h;
                let up = loss(&mut s);
                pick(&mut s, net).params_mut().values_mut()[k] = x - h;
                let down = loss(&mut s);
                pick(&mut s, net).params_mut().values_mut()[k] = x;
                let fd = (up - down) / (2.0 * h as f64);
                assert!(
                    (fd - g).abs() < 2e-3 * (1.0 + fd.abs()),
                    "net {net} param {k}: {g} vs {fd}"
                );
            }
        }
    }
}
