//! [`Checkpoint`]: building, writing and parsing the file.

use crate::error::CheckpointError;
use crate::mlp::Mlp;
use crate::norm::RunningNorm;
use crate::optim::Adam;
use crate::params::Params;
use safetensors::SafeTensors;
use safetensors::tensor::{Dtype, TensorView};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// The value of the `format_version` metadata key this crate writes and reads.
pub const FORMAT_VERSION: &str = "1";

/// One stored tensor: dtype, shape (row-major) and little-endian bytes.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Stored {
    pub(super) dtype: Dtype,
    pub(super) shape: Vec<usize>,
    pub(super) bytes: Vec<u8>,
}

/// An in-memory checkpoint; build it with the `add_*` methods and
/// [`Checkpoint::save`], or [`Checkpoint::load`] one and restore objects
/// with the `load_*` methods.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Checkpoint {
    pub(super) tensors: BTreeMap<String, Stored>,
    pub(super) metadata: BTreeMap<String, String>,
    /// File it was read from (for error messages); empty when built here.
    pub(super) path: PathBuf,
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn fnv1a64<'a>(chunks: impl Iterator<Item = &'a [u8]>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in chunks.flatten() {
        h = (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3);
    }
    h
}

impl Checkpoint {
    /// An empty checkpoint.
    pub fn new() -> Self {
        Self::default()
    }

    /// Keeps only the tensors whose name `keep` accepts (e.g. drops the
    /// optimiser states of a model to ship).
    pub fn retain(&mut self, mut keep: impl FnMut(&str) -> bool) {
        self.tensors.retain(|name, _| keep(name));
    }

    /// The names of the tensors held, sorted.
    pub fn tensor_names(&self) -> impl Iterator<Item = &str> {
        self.tensors.keys().map(String::as_str)
    }

    fn put(&mut self, name: String, dtype: Dtype, shape: Vec<usize>, bytes: Vec<u8>) {
        self.tensors.insert(
            name,
            Stored {
                dtype,
                shape,
                bytes,
            },
        );
    }

    /// Adds every tensor of `params` under its own name.
    pub fn add_params(&mut self, params: &Params) {
        for t in params.tensors() {
            self.put(
                t.name.clone(),
                Dtype::F32,
                t.shape.clone(),
                f32_bytes(params.tensor(t)),
            );
        }
    }

    /// Adds an MLP's parameters and its architecture (`arch.{net}`).
    pub fn add_mlp(&mut self, mlp: &Mlp) {
        self.add_params(mlp.params());
        let arch = serde_json::to_string(mlp.arch()).expect("MlpArch serialises");
        self.set_metadata(format!("arch.{}", mlp.params().name()), arch);
    }

    /// Adds the Adam state of `params` under `prefix` (`adam` →
    /// `adam.actor.0.weight.m`, `adam.actor.step`, metadata `adam.actor`).
    pub fn add_adam(&mut self, prefix: &str, adam: &Adam, params: &Params) {
        for t in params.tensors() {
            self.put(
                format!("{prefix}.{}.m", t.name),
                Dtype::F32,
                t.shape.clone(),
                f32_bytes(&adam.m[t.range()]),
            );
            self.put(
                format!("{prefix}.{}.v", t.name),
                Dtype::F32,
                t.shape.clone(),
                f32_bytes(&adam.v[t.range()]),
            );
        }
        let key = format!("{prefix}.{}", params.name());
        self.put(
            format!("{key}.step"),
            Dtype::I64,
            vec![],
            (adam.step as i64).to_le_bytes().to_vec(),
        );
        self.set_metadata(
            key,
            serde_json::to_string(&adam.config).expect("AdamConfig serialises"),
        );
    }

    /// Adds a normaliser under `name` (`obs_norm.mean`, `.var`, `.count`).
    pub fn add_norm(&mut self, name: &str, norm: &RunningNorm) {
        self.put(
            format!("{name}.mean"),
            Dtype::F32,
            vec![norm.dim()],
            f32_bytes(&norm.mean),
        );
        self.put(
            format!("{name}.var"),
            Dtype::F32,
            vec![norm.dim()],
            f32_bytes(&norm.var),
        );
        self.put(
            format!("{name}.count"),
            Dtype::I64,
            vec![],
            (norm.count as i64).to_le_bytes().to_vec(),
        );
    }

    /// Sets a `__metadata__` entry (reserved: `format`, `format_version`,
    /// `data_fnv1a64`, which [`Checkpoint::to_bytes`] overwrites).
    pub fn set_metadata(&mut self, key: impl Into<String>, value: impl Into<String>) {
        self.metadata.insert(key.into(), value.into());
    }
    /// A `__metadata__` entry.
    pub fn metadata(&self, key: &str) -> Option<&str> {
        self.metadata.get(key).map(String::as_str)
    }
    /// Tensor names, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.tensors.keys().map(String::as_str)
    }

    /// The file as bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, CheckpointError> {
        let mut meta: HashMap<String, String> = self.metadata.clone().into_iter().collect();
        meta.insert("format".into(), "striker-nn".into());
        meta.insert("format_version".into(), FORMAT_VERSION.into());
        let hash = fnv1a64(self.tensors.values().map(|s| &s.bytes[..]));
        meta.insert("data_fnv1a64".into(), format!("{hash:016x}"));
        let views = self.tensors.iter().map(|(n, s)| {
            let view = TensorView::new(s.dtype, s.shape.clone(), &s.bytes)
                .expect("sizes match by construction");
            (n.as_str(), view)
        });
        safetensors::serialize(views, Some(meta)).map_err(|source| CheckpointError::Format {
            path: self.path.clone(),
            source,
        })
    }

    /// Writes the file (to `path.tmp`, then renamed over `path`).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), CheckpointError> {
        let path = path.as_ref();
        let bytes = self.to_bytes()?;
        let tmp = path.with_extension("tmp");
        let io = |source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        };
        std::fs::write(&tmp, bytes).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Reads and checks a file written by [`Checkpoint::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, CheckpointError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses checkpoint bytes; `path` only labels errors.
    pub fn from_bytes(bytes: &[u8], path: impl AsRef<Path>) -> Result<Self, CheckpointError> {
        let path = path.as_ref().to_path_buf();
        let format = |source| CheckpointError::Format {
            path: path.clone(),
            source,
        };
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(format)?;
        let st = SafeTensors::deserialize(bytes).map_err(format)?;
        let meta_err = |key: &str, problem: String| CheckpointError::Metadata {
            path: path.clone(),
            key: key.into(),
            problem,
        };
        let metadata: BTreeMap<String, String> = header
            .metadata()
            .clone()
            .unwrap_or_default()
            .into_iter()
            .collect();
        match metadata.get("format_version") {
            Some(v) if v == FORMAT_VERSION => {}
            Some(v) => {
                return Err(meta_err(
                    "format_version",
                    format!("is {v}, this build reads {FORMAT_VERSION}"),
                ));
            }
            None => {
                return Err(meta_err(
                    "format_version",
                    "missing (not a striker-nn checkpoint)".into(),
                ));
            }
        }
        let mut ck = Checkpoint {
            tensors: BTreeMap::new(),
            metadata,
            path: path.clone(),
        };
        for (name, view) in st.iter() {
            ck.put(
                name.to_string(),
                view.dtype(),
                view.shape().to_vec(),
                view.data().to_vec(),
            );
        }
        let hash = format!(
            "{:016x}",
            fnv1a64(ck.tensors.values().map(|s| &s.bytes[..]))
        );
        match ck.metadata.get("data_fnv1a64") {
            Some(h) if *h == hash => Ok(ck),
            Some(h) => Err(meta_err(
                "data_fnv1a64",
                format!("is {h}, the data hashes to {hash} (corrupted)"),
            )),
            None => Err(meta_err("data_fnv1a64", "missing".into())),
        }
    }
}
