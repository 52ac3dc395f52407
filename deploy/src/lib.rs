//! # striker-deploy
//!
//! Trained policies out of the training service and onto a robot:
//!
//! - [`DeployPolicy`]: the whole deployable graph of a policy (observation
//!   normaliser, networks, for a latent boxer the residual policy, the
//!   Stage II prior and decoder, action clip, scale and offset) as plain
//!   data with its own forward pass; [`export`] builds one from a trained
//!   tracker or boxer.
//! - [`onnx`]: the ONNX file (IR 8, opset 17, hand-written protobuf
//!   messages encoded with prost); [`DeployPolicy::to_onnx`] writes it,
//!   [`DeployPolicy::from_onnx`] reads it back and refuses any file that
//!   is not exactly what the exporter writes for its metadata
//!   ([`DeployMeta`]).
//! - [`tract`]: the same file run by tract-onnx, the independent check.
//! - [`runtime`]: the 50 Hz loop on a [`runtime::Robot`] (the simulated
//!   robot first): soft start, watchdog, command envelope, deadline
//!   monitoring and the artefact gate.
//! - [`g1`]: the real G1 behind the same [`runtime::Robot`]: Unitree's
//!   `rt/lowcmd` / `rt/lowstate` messages with their CRC over DDS
//!   (RustDDS), motion capture as a pose source, and a fake robot process
//!   for tests.
//!
//! ```no_run
//! let bytes = std::fs::read("tracker.onnx").unwrap();
//! let policy = striker_deploy::DeployPolicy::from_onnx(&bytes).unwrap();
//! let mut ws = striker_deploy::DeployWorkspace::default();
//! let obs = vec![0.0; policy.obs_dim()];
//! let reference = vec![0.0; policy.action_dim()];
//! let (mut action, mut targets) = (vec![0.0; 29], vec![0.0; 29]);
//! policy.forward(&mut ws, &obs, &reference, &mut action, &mut targets);
//! ```

pub mod export;
pub mod g1;
pub mod meta;
pub mod onnx;
pub mod policy;
pub mod runtime;
pub mod tract;

pub use meta::{DeployMeta, PolicyKind};
pub use policy::{DeployPolicy, DeployWorkspace, ImportError};
