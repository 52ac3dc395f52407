//! [`LatentModel`]: the Stage II student, an encoder, a decoder and a
//! state-conditioned prior over a `d`-dimensional latent on the unit
//! hypersphere, with the observation normaliser they share.
//!
//! Shapes (`O` the tracker's policy observation, `P` its proprioceptive
//! head, `A` actions, `d` the latent dimension; inputs normalised):
//!
//! | net | input | output |
//! |---|---|---|
//! | encoder `E(z \| o)` | `o` `[B, O]` | `[B, 2d]`: mean, log σ |
//! | prior `P(z \| s)` | `s = o[.., ..P]` `[B, P]` | `[B, 2d]`: mean, log σ |
//! | decoder `D(a \| s, ẑ)` | `[s \| ẑ]` `[B, P + d]`, `ẑ = z / ‖z‖` | `[B, A]` |
//!
//! Log standard deviations are clamped to `[LOG_STD_MIN, LOG_STD_MAX]`.
//! The decoder's action is the tracker's with `action_offset = "default"`:
//! joint targets `q* = q_default + action_scale · a`, so it needs no
//! reference motion (later stages have none).
//!
//! Checkpoint tensors: `encoder.*`, `decoder.*`, `prior.*`,
//! `obs_norm.{mean,var,count}`; metadata [`LatentManifest`] under
//! `latent.*` keys.

use faer::{Mat, MatRef};
use rand::Rng;
use serde::{Deserialize, Serialize};
use striker_nn::{
    Activation, Checkpoint, CheckpointError, Init, Mlp, MlpBuilder, MlpWorkspace, RunningNorm,
    normalize_rows,
};

/// Clamp of every log standard deviation (σ from 6.7e-3 to 7.4).
pub const LOG_STD_MIN: f32 = -5.0;
pub const LOG_STD_MAX: f32 = 2.0;

/// The shapes of a [`LatentModel`] and where it came from; stored in its
/// checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatentManifest {
    /// Latent dimension `d`.
    pub latent_dim: usize,
    /// The encoder's observation `O` (the tracker's policy observation).
    pub obs_dim: usize,
    /// The proprioceptive head `P` of that observation (prior and decoder input).
    pub prop_dim: usize,
    /// Actions `A`.
    pub action_dim: usize,
    pub encoder_hidden: Vec<usize>,
    pub decoder_hidden: Vec<usize>,
    pub prior_hidden: Vec<usize>,
    /// `elu`, `tanh` or `relu`.
    pub activation: String,
    /// Joint target per action unit, rad (the tracker's `action_scale`).
    pub action_scale: f64,
    /// The teacher it was distilled from (a run folder or model name) and
    /// that teacher's checkpoint digest (FNV-1a 64 of the file, hex).
    pub teacher: String,
    pub teacher_digest: String,
}

const MANIFEST_KEY: &str = "latent.manifest";

/// The hidden activation `name` names (ELU for any other name).
fn activation(name: &str) -> Activation {
    Activation::from_name(name).unwrap_or(Activation::Elu)
}

/// Encoder, decoder, prior and normaliser (see the module docs).
#[derive(Clone, Debug)]
pub struct LatentModel {
    pub manifest: LatentManifest,
    pub encoder: Mlp,
    pub decoder: Mlp,
    pub prior: Mlp,
    pub obs_norm: RunningNorm,
}

/// Scratch space of [`LatentModel`] passes; after a pass it holds every
/// intermediate the learner's backward needs.
#[derive(Clone, Debug)]
pub struct LatentWorkspace {
    /// Normalised observations `[B, O]`.
    pub obs: Mat<f32>,
    pub encoder: MlpWorkspace,
    pub prior: MlpWorkspace,
    pub decoder: MlpWorkspace,
    /// Encoder / prior means and clamped log σ, `[B, d]` each.
    pub enc_mean: Mat<f32>,
    pub enc_log_std: Mat<f32>,
    pub prior_mean: Mat<f32>,
    pub prior_log_std: Mat<f32>,
    /// The latent before and after normalisation `[B, d]`, and its norms.
    pub z: Mat<f32>,
    pub z_hat: Mat<f32>,
    pub norms: Vec<f32>,
    /// The decoder's input `[B, P + d]`.
    pub dec_in: Mat<f32>,
}

impl Default for LatentWorkspace {
    fn default() -> Self {
        LatentWorkspace {
            obs: Mat::new(),
            encoder: MlpWorkspace::new(),
            prior: MlpWorkspace::new(),
            decoder: MlpWorkspace::new(),
            enc_mean: Mat::new(),
            enc_log_std: Mat::new(),
            prior_mean: Mat::new(),
            prior_log_std: Mat::new(),
            z: Mat::new(),
            z_hat: Mat::new(),
            norms: Vec::new(),
            dec_in: Mat::new(),
        }
    }
}

impl LatentModel {
    /// Fresh networks (encoder, prior, decoder drawn from `rng` in that order).
    pub fn new<R: Rng + ?Sized>(manifest: LatentManifest, rng: &mut R) -> Self {
        let act = activation(&manifest.activation);
        let d = manifest.latent_dim;
        let build =
            |name: &str, input: usize, hidden: &[usize], out: usize, gain: f32, rng: &mut R| {
                MlpBuilder::new(input)
                    .name(name)
                    .hidden(hidden)
                    .activation(act)
                    .output(out)
                    .init(Init::Orthogonal { gain: 2f32.sqrt() })
                    .output_init(Init::Orthogonal { gain })
                    .build(rng)
            };
        let encoder = build(
            "encoder",
            manifest.obs_dim,
            &manifest.encoder_hidden,
            2 * d,
            1.0,
            rng,
        );
        let prior = build(
            "prior",
            manifest.prop_dim,
            &manifest.prior_hidden,
            2 * d,
            1.0,
            rng,
        );
        let decoder = build(
            "decoder",
            manifest.prop_dim + d,
            &manifest.decoder_hidden,
            manifest.action_dim,
            0.01,
            rng,
        );
        LatentModel {
            obs_norm: RunningNorm::new(manifest.obs_dim),
            manifest,
            encoder,
            decoder,
            prior,
        }
    }

    pub fn latent_dim(&self) -> usize {
        self.manifest.latent_dim
    }

    /// Copies `obs` `[B, O]` into the workspace, normalised.
    pub fn load_obs(&self, ws: &mut LatentWorkspace, obs: MatRef<'_, f32>) {
        ws.obs.resize_with(obs.nrows(), obs.ncols(), |_, _| 0.0);
        ws.obs.copy_from(obs);
        self.obs_norm.normalize(ws.obs.as_mut());
    }

    /// Copies proprioception `s` `[B, P]` into the workspace, normalised
    /// (for [`Self::prior_loaded`] and [`Self::decode_loaded`] only).
    pub fn load_prop(&self, ws: &mut LatentWorkspace, s: MatRef<'_, f32>) {
        assert_eq!(s.ncols(), self.manifest.prop_dim, "proprioception width");
        ws.obs.resize_with(s.nrows(), s.ncols(), |_, _| 0.0);
        ws.obs.copy_from(s);
        self.obs_norm.normalize_leading(ws.obs.as_mut());
    }

    /// Encoder on the loaded observations: its mean and clamped log σ.
    pub fn encode_loaded(&self, ws: &mut LatentWorkspace) {
        let out = self.encoder.forward(&mut ws.encoder, ws.obs.as_ref());
        split(
            out,
            self.latent_dim(),
            &mut ws.enc_mean,
            &mut ws.enc_log_std,
        );
    }

    /// Prior on the loaded observations' proprioception: its mean and clamped log σ.
    pub fn prior_loaded(&self, ws: &mut LatentWorkspace) {
        let p = self.manifest.prop_dim;
        let out = self
            .prior
            .forward(&mut ws.prior, ws.obs.as_ref().subcols(0, p));
        split(
            out,
            self.latent_dim(),
            &mut ws.prior_mean,
            &mut ws.prior_log_std,
        );
    }

    /// Normalises `ws.z` onto the sphere and decodes it with the loaded
    /// observations' proprioception; returns the actions `[B, A]`.
    pub fn decode_loaded<'w>(&self, ws: &'w mut LatentWorkspace) -> MatRef<'w, f32> {
        let (b, d, p) = (ws.z.nrows(), self.latent_dim(), self.manifest.prop_dim);
        ws.z_hat.resize_with(b, d, |_, _| 0.0);
        ws.norms.resize(b, 0.0);
        normalize_rows(ws.z.as_ref(), ws.z_hat.as_mut(), &mut ws.norms);
        ws.dec_in.resize_with(b, p + d, |_, _| 0.0);
        ws.dec_in
            .as_mut()
            .subcols_mut(0, p)
            .copy_from(ws.obs.as_ref().subcols(0, p));
        ws.dec_in
            .as_mut()
            .subcols_mut(p, d)
            .copy_from(ws.z_hat.as_ref());
        self.decoder.forward(&mut ws.decoder, ws.dec_in.as_ref())
    }

    /// Tracking with encoder latents: `a = D(s, E's mean / ‖·‖)` for
    /// row-major observations `[B, ≥ O]` (extra columns, such as a
    /// tracker's privileged part, are ignored), written row-major `[B, A]`.
    pub fn act_encoded(
        &self,
        ws: &mut LatentWorkspace,
        obs: &[f32],
        width: usize,
        actions: &mut [f32],
    ) {
        let b = obs.len() / width;
        let o = self.manifest.obs_dim;
        let view = MatRef::from_row_major_slice(obs, b, width).subcols(0, o);
        self.load_obs(ws, view);
        self.encode_loaded(ws);
        ws.z = ws.enc_mean.clone();
        let out = self.decode_loaded(ws);
        write_rows(out, actions);
    }

    /// Writes networks, normaliser and manifest into a checkpoint.
    pub fn save(&self, ck: &mut Checkpoint) {
        ck.add_params(self.encoder.params());
        ck.add_params(self.decoder.params());
        ck.add_params(self.prior.params());
        ck.add_norm("obs_norm", &self.obs_norm);
        let text = toml::to_string(&self.manifest).expect("manifest serialises");
        ck.set_metadata(MANIFEST_KEY, text);
    }

    /// The model a checkpoint holds (manifest, then every tensor checked).
    pub fn load(ck: &Checkpoint) -> Result<Self, LatentLoadError> {
        let text = ck
            .metadata(MANIFEST_KEY)
            .ok_or(LatentLoadError::NoManifest)?;
        let manifest: LatentManifest =
            toml::from_str(text).map_err(|e| LatentLoadError::Manifest(e.to_string()))?;
        manifest.validate()?;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let mut m = LatentModel::new(manifest, &mut rng);
        ck.load_params(m.encoder.params_mut())?;
        ck.load_params(m.decoder.params_mut())?;
        ck.load_params(m.prior.params_mut())?;
        ck.load_norm("obs_norm", &mut m.obs_norm)?;
        Ok(m)
    }
}

impl LatentManifest {
    /// Sizes within reason (a manifest read from a file is input: at most
    /// 4096 inputs and widths, 8 hidden layers, so that building the
    /// networks it describes allocates at most ~64 MB a layer).
    pub fn validate(&self) -> Result<(), LatentLoadError> {
        let bad = |what: &str, v: usize| {
            LatentLoadError::Manifest(format!("{what} = {v} is out of range"))
        };
        for (what, v, max) in [
            ("latent_dim", self.latent_dim, 1024),
            ("obs_dim", self.obs_dim, 4096),
            ("prop_dim", self.prop_dim, self.obs_dim),
            ("action_dim", self.action_dim, 1024),
        ] {
            if v == 0 || v > max {
                return Err(bad(what, v));
            }
        }
        for (what, h) in [
            ("encoder_hidden", &self.encoder_hidden),
            ("decoder_hidden", &self.decoder_hidden),
            ("prior_hidden", &self.prior_hidden),
        ] {
            if h.len() > 8 || h.iter().any(|&w| w == 0 || w > 4096) {
                return Err(LatentLoadError::Manifest(format!(
                    "{what} = {h:?} is out of range"
                )));
            }
        }
        if !["elu", "tanh", "relu"].contains(&self.activation.as_str()) {
            return Err(LatentLoadError::Manifest(format!(
                "activation `{}`",
                self.activation
            )));
        }
        if !(self.action_scale > 0.0 && self.action_scale.is_finite()) {
            return Err(LatentLoadError::Manifest(format!(
                "action_scale = {}",
                self.action_scale
            )));
        }
        Ok(())
    }
}

/// Why a latent checkpoint does not load.
#[derive(Debug, thiserror::Error)]
pub enum LatentLoadError {
    #[error(
        "latent model: the checkpoint has no `latent.manifest` metadata (not a Stage II model?)"
    )]
    NoManifest,
    #[error("latent model: manifest: {0}")]
    Manifest(String),
    #[error("latent model: {0}")]
    Checkpoint(#[from] CheckpointError),
}

/// Splits `[B, 2d]` into mean `[B, d]` and clamped log σ `[B, d]`.
fn split(out: MatRef<'_, f32>, d: usize, mean: &mut Mat<f32>, log_std: &mut Mat<f32>) {
    let b = out.nrows();
    mean.resize_with(b, d, |_, _| 0.0);
    log_std.resize_with(b, d, |_, _| 0.0);
    mean.copy_from(out.subcols(0, d));
    for j in 0..d {
        for i in 0..b {
            log_std[(i, j)] = out[(i, d + j)].clamp(LOG_STD_MIN, LOG_STD_MAX);
        }
    }
}

/// `[B, A]` into a row-major slice.
pub(crate) fn write_rows(m: MatRef<'_, f32>, out: &mut [f32]) {
    let a = m.ncols();
    assert_eq!(out.len(), m.nrows() * a, "output length");
    for i in 0..m.nrows() {
        for j in 0..a {
            out[i * a + j] = m[(i, j)];
        }
    }
}
