//! Restoring objects from a [`Checkpoint`], with validation of every tensor.

use super::Checkpoint;
use super::file::Stored;
use crate::error::CheckpointError;
use crate::mlp::{Mlp, MlpArch};
use crate::norm::RunningNorm;
use crate::optim::{Adam, AdamConfig};
use crate::params::{Params, TensorInfo, check_finite};
use safetensors::tensor::Dtype;

impl Checkpoint {
    /// The stored tensor `name`, checked for dtype and shape.
    fn get(&self, name: &str, dtype: Dtype, shape: &[usize]) -> Result<&Stored, CheckpointError> {
        let s = self
            .tensors
            .get(name)
            .ok_or_else(|| CheckpointError::Missing {
                path: self.path.clone(),
                tensor: name.into(),
            })?;
        if s.dtype != dtype {
            return Err(CheckpointError::Dtype {
                path: self.path.clone(),
                tensor: name.into(),
                expected: format!("{dtype:?}"),
                found: format!("{:?}", s.dtype),
            });
        }
        if s.shape != shape {
            return Err(CheckpointError::Shape {
                path: self.path.clone(),
                tensor: name.into(),
                expected: shape.to_vec(),
                found: s.shape.clone(),
            });
        }
        Ok(s)
    }

    /// Reads a finite F32 tensor of the given shape into `out`.
    fn read_f32(
        &self,
        name: &str,
        shape: &[usize],
        out: &mut [f32],
    ) -> Result<(), CheckpointError> {
        let s = self.get(name, Dtype::F32, shape)?;
        for (o, b) in out.iter_mut().zip(s.bytes.chunks_exact(4)) {
            *o = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
        let info = TensorInfo {
            name: name.into(),
            offset: 0,
            shape: shape.to_vec(),
        };
        check_finite(std::slice::from_ref(&info), out, "").map_err(|source| {
            CheckpointError::NonFinite {
                path: self.path.clone(),
                source,
            }
        })
    }

    /// Fails if `values` of tensor `name` has a negative entry.
    fn non_negative(&self, name: &str, values: &[f32]) -> Result<(), CheckpointError> {
        match values.iter().position(|&v| v < 0.0) {
            None => Ok(()),
            Some(i) => Err(CheckpointError::Invalid {
                path: self.path.clone(),
                tensor: name.into(),
                problem: format!("negative value {} at index {i}", values[i]),
            }),
        }
    }

    /// Reads a non-negative I64 scalar.
    fn read_count(&self, name: &str) -> Result<u64, CheckpointError> {
        let s = self.get(name, Dtype::I64, &[])?;
        let v = i64::from_le_bytes(s.bytes[..8].try_into().expect("8 bytes by dtype and shape"));
        u64::try_from(v).map_err(|_| CheckpointError::Invalid {
            path: self.path.clone(),
            tensor: name.into(),
            problem: format!("negative count {v}"),
        })
    }

    /// Decodes a JSON metadata entry.
    fn json<T: serde::de::DeserializeOwned>(&self, key: &str) -> Result<T, CheckpointError> {
        let problem = |p: String| CheckpointError::Metadata {
            path: self.path.clone(),
            key: key.into(),
            problem: p,
        };
        let raw = self
            .metadata(key)
            .ok_or_else(|| problem("missing".into()))?;
        serde_json::from_str(raw).map_err(|e| problem(format!("invalid JSON: {e}")))
    }

    /// Overwrites every tensor of `params` from the tensors of the same names.
    /// Nothing is changed unless all of them load.
    pub fn load_params(&self, params: &mut Params) -> Result<(), CheckpointError> {
        let mut values = vec![0.0f32; params.len()];
        for t in params.tensors() {
            self.read_f32(&t.name, &t.shape, &mut values[t.range()])?;
        }
        params.values_mut().copy_from_slice(&values);
        Ok(())
    }

    /// The architecture stored by [`Checkpoint::add_mlp`] for network `net`.
    pub fn mlp_arch(&self, net: &str) -> Result<MlpArch, CheckpointError> {
        self.json(&format!("arch.{net}"))
    }

    /// [`Checkpoint::load_params`] for an MLP, after checking its
    /// architecture against `arch.{net}`.
    pub fn load_mlp(&self, mlp: &mut Mlp) -> Result<(), CheckpointError> {
        let net = mlp.params().name().to_string();
        let stored = self.mlp_arch(&net)?;
        if &stored != mlp.arch() {
            return Err(CheckpointError::Metadata {
                path: self.path.clone(),
                key: format!("arch.{net}"),
                problem: format!("stored {stored:?}, the network is {:?}", mlp.arch()),
            });
        }
        self.load_params(mlp.params_mut())
    }

    /// Restores the Adam state (moments, step, hyper-parameters) of `params`
    /// stored under `prefix`.
    pub fn load_adam(
        &self,
        prefix: &str,
        adam: &mut Adam,
        params: &Params,
    ) -> Result<(), CheckpointError> {
        let mut m = vec![0.0f32; params.len()];
        let mut v = vec![0.0f32; params.len()];
        for t in params.tensors() {
            self.read_f32(
                &format!("{prefix}.{}.m", t.name),
                &t.shape,
                &mut m[t.range()],
            )?;
            self.read_f32(
                &format!("{prefix}.{}.v", t.name),
                &t.shape,
                &mut v[t.range()],
            )?;
        }
        let key = format!("{prefix}.{}", params.name());
        let step = self.read_count(&format!("{key}.step"))?;
        let config: AdamConfig = self.json(&key)?;
        *adam = Adam { config, step, m, v };
        Ok(())
    }

    /// Restores a normaliser stored under `name`; its `eps`, `update` and
    /// `until` settings are kept.
    pub fn load_norm(&self, name: &str, norm: &mut RunningNorm) -> Result<(), CheckpointError> {
        let d = norm.dim();
        let mut mean = vec![0.0; d];
        let mut var = vec![0.0; d];
        self.read_f32(&format!("{name}.mean"), &[d], &mut mean)?;
        self.read_f32(&format!("{name}.var"), &[d], &mut var)?;
        self.non_negative(&format!("{name}.var"), &var)?;
        let count = self.read_count(&format!("{name}.count"))?;
        norm.mean = mean;
        norm.var = var;
        norm.count = count;
        Ok(())
    }
}
