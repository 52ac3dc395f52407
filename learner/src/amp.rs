//! The AMP discriminator `C(o_t, o_t+1)` (Peng et al. 2021, as RoboStriker
//! uses it for style): an MLP on normalised transitions
//! ([`striker_tasks::amp`] features), trained with least-squares GAN
//! targets and a gradient penalty on the real transitions:
//!
//! ```text
//! L = ½ mean_real (C − 1)² + ½ mean_fake (C + 1)² + w_gp · mean_real ‖∂C/∂x‖²
//! r_style = max(0, 1 − ¼ (C − 1)²)
//! ```
//!
//! `x` is the normalised input, clipped to ±[`INPUT_CLIP`] (rl_games'
//! running normaliser does the same: a feature the reference barely moves,
//! a wrist the clips hold still, would otherwise blow up by 1/ε); the
//! normaliser's statistics are the reference transitions' (fixed when the
//! discriminator is made: the real distribution does not move).
//!
//! A feature the reference holds constant (standard deviation under
//! [`HELD_STD`]; the built-in clips hold the wrists, the shoulder yaws and
//! the waist pitch still) is left out (its input is 0): clipping alone
//! leaves it at 0 on every real transition and at ±5 on any policy's, as
//! no PD-driven joint holds exactly still, and the discriminator then
//! separates on it alone (accuracy 0.99 within 2 M steps of warmup, the
//! style reward falling to 0.15) and says nothing about the rest of the
//! motion. With the LAFAN clips every joint moves and none is left out.
//! IsaacGymEnvs' AMP uses w_gp = 5.

use faer::{Mat, MatRef};
use rand::Rng;
use serde::{Deserialize, Serialize};
use striker_nn::{
    Activation, Adam, AdamConfig, Checkpoint, CheckpointError, Init, Mlp, MlpBuilder, MlpWorkspace,
    RunningNorm,
};

/// Normalised inputs are clipped to ±this.
pub const INPUT_CLIP: f32 = 5.0;

/// Reference features with a smaller standard deviation are left out.
pub const HELD_STD: f32 = 1e-3;

/// The discriminator's settings (`[amp]`); every field documents its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AmpConfig {
    /// Hidden widths. Default [256, 128] (IsaacGymEnvs: [1024, 512]).
    pub hidden: Vec<usize>,
    /// Adam learning rate. Default 1e-4.
    pub learning_rate: f64,
    /// w_gp, the gradient penalty's weight. Default 5 (IsaacGymEnvs).
    pub grad_penalty: f64,
    /// Real and fake transitions per gradient step. Default 256 each.
    pub minibatch: usize,
    /// Discriminator steps per PPO iteration. Default 4.
    pub disc_updates: usize,
    /// Reward weights `R = w_task · r_task + w_style · r_style`. Default 0.8 / 0.2.
    pub task_weight: f64,
    pub style_weight: f64,
}

impl Default for AmpConfig {
    fn default() -> Self {
        AmpConfig {
            hidden: vec![256, 128],
            learning_rate: 1e-4,
            grad_penalty: 5.0,
            minibatch: 256,
            disc_updates: 4,
            task_weight: 0.8,
            style_weight: 0.2,
        }
    }
}

/// One gradient step's figures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct AmpLog {
    /// The whole loss and its parts.
    pub loss: f64,
    pub real_loss: f64,
    pub fake_loss: f64,
    pub grad_penalty: f64,
    /// Mean C on real and on fake transitions.
    pub real_mean: f64,
    pub fake_mean: f64,
    /// Fraction classified right (C > 0 real, C < 0 fake).
    pub accuracy: f64,
}

/// The discriminator, its normaliser and optimiser.
pub struct Discriminator {
    pub net: Mlp,
    pub norm: RunningNorm,
    pub opt: Adam,
    pub config: AmpConfig,
    /// Per feature: the reference holds it constant (input left at 0).
    held: Vec<bool>,
    ws_real: MlpWorkspace,
    ws_fake: MlpWorkspace,
    x_real: Mat<f32>,
    x_fake: Mat<f32>,
}

impl Discriminator {
    /// A fresh discriminator on `[B, dim]` transitions whose normaliser
    /// holds the statistics of `reference` (row-major `[R, dim]`).
    pub fn new<R: Rng + ?Sized>(
        dim: usize,
        reference: &[f32],
        config: AmpConfig,
        rng: &mut R,
    ) -> Self {
        let net = MlpBuilder::new(dim)
            .name("disc")
            .hidden(&config.hidden)
            .activation(Activation::Relu)
            .output(1)
            .init(Init::Orthogonal { gain: 2f32.sqrt() })
            .output_init(Init::Orthogonal { gain: 1.0 })
            .build(rng);
        let mut norm = RunningNorm::new(dim);
        let rows = reference.len() / dim;
        norm.observe(MatRef::from_row_major_slice(reference, rows, dim));
        Discriminator {
            opt: Adam::new(
                AdamConfig::adam().with_lr(config.learning_rate),
                net.params(),
            ),
            net,
            held: held(&norm),
            norm,
            config,
            ws_real: MlpWorkspace::new(),
            ws_fake: MlpWorkspace::new(),
            x_real: Mat::new(),
            x_fake: Mat::new(),
        }
    }

    pub fn dim(&self) -> usize {
        self.net.in_dim()
    }

    /// How many features the reference holds constant (left out).
    pub fn held_features(&self) -> usize {
        self.held.iter().filter(|&&h| h).count()
    }

    fn load(&mut self, real: bool, rows: &[f32]) {
        let dim = self.dim();
        let x = if real {
            &mut self.x_real
        } else {
            &mut self.x_fake
        };
        let b = rows.len() / dim;
        x.resize_with(b, dim, |_, _| 0.0);
        x.copy_from(MatRef::from_row_major_slice(rows, b, dim));
        self.norm.normalize(x.as_mut());
        for (j, &held) in self.held.iter().enumerate() {
            for v in x.as_mut().col_mut(j).iter_mut() {
                *v = if held {
                    0.0
                } else {
                    v.clamp(-INPUT_CLIP, INPUT_CLIP)
                };
            }
        }
    }

    /// `C` of each transition (row-major `[B, dim]`).
    pub fn logits(&mut self, rows: &[f32]) -> Vec<f32> {
        self.load(false, rows);
        let out = self.net.forward(&mut self.ws_fake, self.x_fake.as_ref());
        (0..out.nrows()).map(|i| out[(i, 0)]).collect()
    }

    /// `r_style = max(0, 1 − ¼ (C − 1)²)` of each transition.
    pub fn style_reward(&mut self, rows: &[f32]) -> Vec<f32> {
        self.logits(rows)
            .into_iter()
            .map(|c| (1.0 - 0.25 * (c - 1.0).powi(2)).max(0.0))
            .collect()
    }

    /// The loss of `real` against `fake` (row-major `[B, dim]` each) and
    /// its gradient in the network's gradient buffer (overwritten).
    pub fn gradient(&mut self, real: &[f32], fake: &[f32]) -> AmpLog {
        self.load(true, real);
        self.load(false, fake);
        let (br, bf) = (self.x_real.nrows(), self.x_fake.nrows());
        self.net.params_mut().zero_grad();
        let mut log = AmpLog::default();
        let mut correct = 0usize;
        let out = self.net.forward(&mut self.ws_real, self.x_real.as_ref());
        let d_real = Mat::from_fn(br, 1, |i, _| (out[(i, 0)] - 1.0) / br as f32);
        for i in 0..br {
            let c = out[(i, 0)] as f64;
            log.real_loss += 0.5 * (c - 1.0).powi(2) / br as f64;
            log.real_mean += c / br as f64;
            correct += (c > 0.0) as usize;
        }
        let coef = (self.config.grad_penalty / br as f64) as f32;
        log.grad_penalty = self
            .net
            .input_grad_penalty_backward(&mut self.ws_real, coef) as f64;
        self.net.backward(&mut self.ws_real, d_real.as_ref());
        let out = self.net.forward(&mut self.ws_fake, self.x_fake.as_ref());
        let d_fake = Mat::from_fn(bf, 1, |i, _| (out[(i, 0)] + 1.0) / bf as f32);
        for i in 0..bf {
            let c = out[(i, 0)] as f64;
            log.fake_loss += 0.5 * (c + 1.0).powi(2) / bf as f64;
            log.fake_mean += c / bf as f64;
            correct += (c < 0.0) as usize;
        }
        self.net.backward(&mut self.ws_fake, d_fake.as_ref());
        log.loss = log.real_loss + log.fake_loss + log.grad_penalty;
        log.accuracy = correct as f64 / (br + bf) as f64;
        log
    }

    /// One Adam step on the loss of `real` against `fake`.
    pub fn step(&mut self, real: &[f32], fake: &[f32]) -> AmpLog {
        let log = self.gradient(real, fake);
        self.opt.step(self.net.params_mut());
        log
    }

    /// Network, normaliser and optimiser state under `disc.*`, `disc_norm.*`, `adam.disc`.
    pub fn save(&self, ck: &mut Checkpoint) {
        ck.add_params(self.net.params());
        ck.add_norm("disc_norm", &self.norm);
        ck.add_adam("adam.disc", &self.opt, self.net.params());
    }

    /// Restores what [`save`](Self::save) wrote into a discriminator of the same shape.
    pub fn restore(&mut self, ck: &Checkpoint) -> Result<(), CheckpointError> {
        ck.load_params(self.net.params_mut())?;
        ck.load_norm("disc_norm", &mut self.norm)?;
        self.held = held(&self.norm);
        ck.load_adam("adam.disc", &mut self.opt, self.net.params())
    }
}

/// Per feature: the normaliser's standard deviation is under [`HELD_STD`].
fn held(norm: &RunningNorm) -> Vec<bool> {
    norm.var().iter().map(|&v| v.sqrt() < HELD_STD).collect()
}

/// `n` rows drawn uniformly (with replacement) from row-major `[R, dim]` `rows`.
pub fn sample_rows<R: Rng + ?Sized>(rows: &[f32], dim: usize, n: usize, rng: &mut R) -> Vec<f32> {
    let r = rows.len() / dim;
    let mut out = Vec::with_capacity(n * dim);
    for _ in 0..n {
        let i = rng.random_range(0..r);
        out.extend_from_slice(&rows[i * dim..(i + 1) * dim]);
    }
    out
}

/// What one [`AmpShaper::shape`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ShapeLog {
    /// Mean style reward over the rollout's transitions.
    pub style_reward: f64,
    /// Mean discriminator accuracy over the iteration's steps.
    pub disc_accuracy: f64,
    pub disc_loss: f64,
}

/// The style reward of a rollout and the discriminator's training on it:
/// the reference transitions (the built-in clips replayed kinematically)
/// against the rollout's (its extras).
pub struct AmpShaper {
    pub disc: Discriminator,
    reference: Vec<f32>,
}

impl AmpShaper {
    /// A fresh discriminator on `model`'s transitions of the built-in clips.
    pub fn new<R: Rng + ?Sized>(
        model: &striker_sim::robot::RobotModel,
        config: AmpConfig,
        rng: &mut R,
    ) -> Result<Self, String> {
        let links = striker_tasks::amp::AmpLinks::default_for(model)?;
        let lib = striker_sim::motion::MotionLibrary::builtin(model);
        let reference = links.library_transitions(model, &lib);
        let dim = 2 * links.state_dim();
        Ok(AmpShaper {
            disc: Discriminator::new(dim, &reference, config, rng),
            reference,
        })
    }

    /// Transition width.
    pub fn dim(&self) -> usize {
        self.disc.dim()
    }

    /// `rew ← w_task · raw + w_style · r_style + (rew − raw)` (what `rew`
    /// has besides the raw reward, the truncation bootstrap, is kept) for
    /// the rollout's transitions `extras` `[S, dim]`; then
    /// `amp.disc_updates` discriminator steps against them.
    pub fn shape(
        &mut self,
        rew: &mut [f32],
        raw: &[f32],
        extras: &[f32],
        rng: &mut rand_chacha::ChaCha8Rng,
    ) -> Result<ShapeLog, crate::ppo::TrainError> {
        let (wt, ws) = (
            self.disc.config.task_weight as f32,
            self.disc.config.style_weight as f32,
        );
        let style = self.disc.style_reward(extras);
        for ((r, &x), &s) in rew.iter_mut().zip(raw).zip(&style) {
            *r = wt * x + ws * s + (*r - x);
        }
        let mut log = ShapeLog {
            style_reward: style.iter().map(|&s| s as f64).sum::<f64>() / style.len().max(1) as f64,
            ..ShapeLog::default()
        };
        let (d, mb, k) = (
            self.dim(),
            self.disc.config.minibatch,
            self.disc.config.disc_updates,
        );
        for _ in 0..k {
            let real = sample_rows(&self.reference, d, mb, rng);
            let fake = sample_rows(extras, d, mb, rng);
            let l = self.disc.step(&real, &fake);
            if !l.loss.is_finite() {
                return Err(crate::ppo::TrainError::Update(format!(
                    "discriminator loss {}",
                    l.loss
                )));
            }
            log.disc_accuracy += l.accuracy / k as f64;
            log.disc_loss += l.loss / k as f64;
        }
        Ok(log)
    }
}
