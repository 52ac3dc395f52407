//! Checkpoints: named networks, optimiser states and normalisers in one
//! safetensors file, named like a PyTorch `state_dict`.
//!
//! | tensor | dtype | shape |
//! |---|---|---|
//! | `{net}.{2l}.weight` (e.g. `actor.0.weight`) | F32 | [out, in] |
//! | `{net}.{2l}.bias` | F32 | \[out\] |
//! | `{net}.log_std` ([`GaussianPolicy`](crate::GaussianPolicy)) | F32 | \[action_dim\] |
//! | `{prefix}.{tensor}.m`, `.v` (e.g. `adam.actor.0.weight.m`) | F32 | as the tensor |
//! | `{prefix}.{net}.step` (e.g. `adam.actor.step`) | I64 | [] |
//! | `{norm}.mean`, `{norm}.var` (e.g. `obs_norm.mean`) | F32 | \[dim\] |
//! | `{norm}.count` | I64 | [] |
//!
//! `__metadata__` holds `format` = `striker-nn`, `format_version` = `1`,
//! `data_fnv1a64` (a hash of every tensor's bytes in name order, so flipped
//! bits are caught), `arch.{net}` (the [`MlpArch`](crate::MlpArch) as JSON),
//! `{prefix}.{net}` (the [`AdamConfig`](crate::AdamConfig) as JSON) and any user keys.
//!
//! Loading checks the header, the hash, and for every tensor its presence,
//! dtype, shape and finiteness; each error names the tensor and the file.

mod file;
mod restore;

pub use file::{Checkpoint, FORMAT_VERSION};
