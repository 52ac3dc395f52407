//! Typed errors. Each message names the tensor, and for checkpoints the file.

use std::path::PathBuf;

/// A NaN or infinity was found in a named tensor.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("non-finite value {value} in `{tensor}` at flat index {index}")]
pub struct NonFiniteError {
    /// Tensor name, e.g. `actor.2.weight` or `actor.2.weight.grad`.
    pub tensor: String,
    /// Index inside the tensor (row-major).
    pub index: usize,
    /// The offending value.
    pub value: f32,
}

/// Saving or loading a checkpoint failed.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file could not be read or written.
    #[error("checkpoint {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The bytes are not a valid safetensors file (truncated, bad header...).
    #[error("checkpoint {path}: not a valid safetensors file: {source}")]
    Format {
        path: PathBuf,
        #[source]
        source: safetensors::SafeTensorError,
    },
    /// A tensor the loader needs is not in the file.
    #[error("checkpoint {path}: tensor `{tensor}` is missing")]
    Missing { path: PathBuf, tensor: String },
    /// A tensor has another shape than the object it is loaded into.
    #[error("checkpoint {path}: tensor `{tensor}` has shape {found:?}, expected {expected:?}")]
    Shape {
        path: PathBuf,
        tensor: String,
        expected: Vec<usize>,
        found: Vec<usize>,
    },
    /// A tensor has another dtype than expected.
    #[error("checkpoint {path}: tensor `{tensor}` has dtype {found}, expected {expected}")]
    Dtype {
        path: PathBuf,
        tensor: String,
        expected: String,
        found: String,
    },
    /// A tensor holds NaN or infinity.
    #[error("checkpoint {path}: {source}")]
    NonFinite {
        path: PathBuf,
        #[source]
        source: NonFiniteError,
    },
    /// A tensor has values its object cannot hold (a negative variance).
    #[error("checkpoint {path}: tensor `{tensor}`: {problem}")]
    Invalid {
        path: PathBuf,
        tensor: String,
        problem: String,
    },
    /// The `__metadata__` block is missing a key or has a wrong value.
    #[error("checkpoint {path}: metadata `{key}`: {problem}")]
    Metadata {
        path: PathBuf,
        key: String,
        problem: String,
    },
}
