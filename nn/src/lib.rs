//! # striker-nn
//!
//! Small dense neural networks on [faer] for reinforcement learning: MLP
//! policies, critics, encoders, decoders, priors and AMP discriminators,
//! trained on the CPU. Not a tensor library: every network is a stack of
//! [`Linear`] layers whose parameters live in one flat `Vec<f32>`.
//!
//! - [`Params`]: a network's flat parameter and gradient buffers with a table
//!   of PyTorch-style tensor names (`actor.0.weight` [out, in]).
//! - [`MlpBuilder`] → [`Mlp`]: batched forward/backward over column-major
//!   faer matrices [batch, features], caching pre-activations in a reusable
//!   [`MlpWorkspace`]; [`Mlp::input_grad_penalty_backward`] for the AMP
//!   gradient penalty.
//! - [`GaussianPolicy`]: MLP mean + state-independent log-std; log-prob,
//!   entropy, sampling and their backward.
//! - [`Adam`] / [`AdamConfig`] (Adam and AdamW as PyTorch), [`clip_grad_norm`],
//!   [`Params::check_finite`].
//! - [`RunningNorm`]: rsl_rl's empirical observation normalisation.
//! - [`latent`]: KL of diagonal Gaussians and the unit-hypersphere
//!   projection of latents, with their backward passes (Stage II).
//! - [`Checkpoint`]: networks, optimiser states and normalisers in one
//!   safetensors file.
//! - [`Threading`]: how products and loops use the cores (deterministic).
//!
//! ```
//! use faer::Mat;
//! use rand::SeedableRng;
//! use striker_nn::{Activation, Adam, AdamConfig, MlpBuilder, MlpWorkspace};
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let mut critic = MlpBuilder::new(4).name("critic").hidden(&[32, 32])
//!     .activation(Activation::Elu).output(1).build(&mut rng);
//! let mut adam = Adam::new(AdamConfig::adam(), critic.params());
//! let mut ws = MlpWorkspace::new();
//! let obs = Mat::from_fn(8, 4, |i, j| (i + j) as f32 * 0.1); // [batch, features]
//! let target = 1.0;
//! let v = critic.forward(&mut ws, obs.as_ref()); // [8, 1]
//! let d_v = Mat::from_fn(8, 1, |i, _| 2.0 * (v[(i, 0)] - target) / 8.0);
//! critic.params_mut().zero_grad();
//! critic.backward(&mut ws, d_v.as_ref());
//! adam.step(critic.params_mut());
//! assert_eq!(critic.params().find("critic.2.weight").unwrap().shape, vec![32, 32]);
//! ```

pub mod activation;
pub mod checkpoint;
pub mod error;
pub mod gaussian;
pub mod init;
pub mod latent;
pub mod linear;
pub mod mlp;
pub mod norm;
pub mod optim;
pub mod par;
pub mod params;

pub use activation::Activation;
pub use checkpoint::Checkpoint;
pub use error::{CheckpointError, NonFiniteError};
pub use gaussian::{GaussianPolicy, PolicyWorkspace};
pub use init::Init;
pub use latent::{
    DiagGaussian, DiagGaussianGrad, kl_diag, kl_diag_backward, normalize_rows,
    normalize_rows_backward,
};
pub use linear::Linear;
pub use mlp::{Mlp, MlpArch, MlpBuilder, MlpWorkspace};
pub use norm::RunningNorm;
pub use optim::{Adam, AdamConfig, clip_grad_norm};
pub use par::Threading;
pub use params::{Params, TensorInfo};
