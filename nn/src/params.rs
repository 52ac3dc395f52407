//! Flat parameter buffers.
//!
//! Every network keeps all of its parameters in one `Vec<f32>` and its
//! gradients in a second one of the same length. A table of named tensors
//! ([`TensorInfo`]: name, offset, shape) says where each tensor lives, so the
//! optimiser, gradient clipping, the NaN check and checkpoints work on plain
//! slices and never need to know the architecture.
//!
//! Names follow PyTorch's `state_dict`: `{network}.{local}`, e.g.
//! `actor.0.weight` (\[out, in\], row-major), `actor.0.bias` (\[out\]),
//! `actor.log_std` (\[action_dim\]).

use crate::error::NonFiniteError;

/// Where one named tensor lives in a [`Params`] buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TensorInfo {
    /// Full PyTorch-style name, e.g. `actor.0.weight`.
    pub name: String,
    /// First element in the flat buffer.
    pub offset: usize,
    /// Shape, row-major (PyTorch order). Empty for a scalar.
    pub shape: Vec<usize>,
}

impl TensorInfo {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }
    /// True for a tensor without elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Element range in the flat buffer.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.len()
    }
}

/// The parameters of one network: values, gradients and the tensor table.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    name: String,
    values: Vec<f32>,
    grads: Vec<f32>,
    tensors: Vec<TensorInfo>,
}

impl Params {
    /// An empty buffer for the network called `name` (`actor`, `critic`...).
    pub fn new(name: impl Into<String>) -> Self {
        Params {
            name: name.into(),
            values: Vec::new(),
            grads: Vec::new(),
            tensors: Vec::new(),
        }
    }

    /// Appends the tensor `{network}.{local}` with the given initial values
    /// (row-major, `shape.product()` of them) and returns its offset.
    ///
    /// # Panics
    /// If `init.len()` does not match `shape` or the name is already taken.
    pub fn push(&mut self, local: &str, shape: &[usize], init: &[f32]) -> usize {
        let name = format!("{}.{local}", self.name);
        let len: usize = shape.iter().product();
        assert_eq!(init.len(), len, "initial values for {name}");
        assert!(self.find(&name).is_none(), "duplicate tensor {name}");
        let offset = self.values.len();
        self.values.extend_from_slice(init);
        self.grads.resize(self.values.len(), 0.0);
        self.tensors.push(TensorInfo {
            name,
            offset,
            shape: shape.to_vec(),
        });
        offset
    }

    /// Network name (the first component of every tensor name).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// All parameters, flat.
    pub fn values(&self) -> &[f32] {
        &self.values
    }
    /// All parameters, flat, mutable.
    pub fn values_mut(&mut self) -> &mut [f32] {
        &mut self.values
    }
    /// All gradients, flat (same layout as [`Params::values`]).
    pub fn grads(&self) -> &[f32] {
        &self.grads
    }
    /// All gradients, flat, mutable.
    pub fn grads_mut(&mut self) -> &mut [f32] {
        &mut self.grads
    }
    /// Values and gradients at once (for an optimiser step).
    pub fn values_and_grads_mut(&mut self) -> (&mut [f32], &mut [f32]) {
        (&mut self.values, &mut self.grads)
    }
    /// Number of scalar parameters.
    pub fn len(&self) -> usize {
        self.values.len()
    }
    /// True when no tensor has been pushed.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
    /// The tensor table, in creation order.
    pub fn tensors(&self) -> &[TensorInfo] {
        &self.tensors
    }
    /// Looks a tensor up by its full name.
    pub fn find(&self, name: &str) -> Option<&TensorInfo> {
        self.tensors.iter().find(|t| t.name == name)
    }
    /// The values of one tensor.
    pub fn tensor(&self, info: &TensorInfo) -> &[f32] {
        &self.values[info.range()]
    }
    /// Sets every gradient to zero (`optimizer.zero_grad()`).
    pub fn zero_grad(&mut self) {
        self.grads.fill(0.0);
    }

    /// Fails with the name of the first tensor whose values hold a NaN/Inf.
    pub fn check_finite(&self) -> Result<(), NonFiniteError> {
        check_finite(&self.tensors, &self.values, "")
    }
    /// Fails with the name of the first tensor whose gradient holds a NaN/Inf.
    pub fn check_grads_finite(&self) -> Result<(), NonFiniteError> {
        check_finite(&self.tensors, &self.grads, ".grad")
    }
}

/// Checks `data` tensor by tensor; `suffix` is appended to the name in the
/// error (`.grad`, `.m`...).
pub(crate) fn check_finite(
    tensors: &[TensorInfo],
    data: &[f32],
    suffix: &str,
) -> Result<(), NonFiniteError> {
    for t in tensors {
        if let Some((i, &v)) = data[t.range()]
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(NonFiniteError {
                tensor: format!("{}{suffix}", t.name),
                index: i,
                value: v,
            });
        }
    }
    Ok(())
}
