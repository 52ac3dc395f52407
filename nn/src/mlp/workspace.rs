//! [`MlpWorkspace`]: the forward cache and backward scratch of an [`Mlp`].
//!
//! Buffers grow to the largest batch seen and are then reused: once warm,
//! forward and backward allocate nothing. All matrices are column-major
//! [batch, features] (each feature's column is contiguous).

use super::Mlp;
use faer::{MatMut, MatRef};

/// Pre-activations and activations of one layer, [batch, out].
#[derive(Clone, Debug, Default)]
pub(crate) struct LayerCache {
    /// z = x Wᵀ + b.
    pub z: Vec<f32>,
    /// h = σ(z); empty when σ is the identity (h is then `z`).
    pub h: Vec<f32>,
}

impl LayerCache {
    /// The layer's output h.
    pub fn out(&self) -> &[f32] {
        if self.h.is_empty() { &self.z } else { &self.h }
    }
}

/// Reusable memory for [`Mlp::forward`] and the backward passes. One per
/// network and thread; it does not hold parameters.
#[derive(Clone, Debug, Default)]
pub struct MlpWorkspace {
    /// Rows of the last forward batch.
    pub(crate) batch: usize,
    /// Number of layers the cache was last shaped for.
    pub(crate) shaped_for: Vec<usize>,
    /// Copy of the last input, [batch, in].
    pub(crate) input: Vec<f32>,
    pub(crate) layers: Vec<LayerCache>,
    /// Ping-pong gradient buffers, [batch, max width].
    pub(crate) g0: Vec<f32>,
    pub(crate) g1: Vec<f32>,
    /// Extra per-layer buffers of the gradient penalty (empty until used).
    pub(crate) penalty: Vec<PenaltyCache>,
    /// ∂D/∂x of the last penalty pass, [batch, in].
    pub(crate) input_grad: Vec<f32>,
}

/// Per-layer buffers of [`Mlp::input_grad_penalty_backward`], [batch, out].
#[derive(Clone, Debug, Default)]
pub(crate) struct PenaltyCache {
    /// e_l = a_l ⊙ σ′(z_l), the input-gradient chain's pre-activation part.
    pub e: Vec<f32>,
    /// a_l = ∂D/∂h_l.
    pub a: Vec<f32>,
    /// Direct adjoint of z_l from the penalty.
    pub zbar: Vec<f32>,
}

impl MlpWorkspace {
    /// An empty workspace; it grows on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// Rows of the batch currently cached.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// The network output of the last forward, [batch, out].
    ///
    /// # Panics
    /// Before the first forward.
    pub fn output(&self) -> MatRef<'_, f32> {
        let l = self.layers.len();
        assert!(l > 0, "MlpWorkspace::output before any forward");
        view(self.layers[l - 1].out(), self.batch, self.shaped_for[l])
    }

    /// Sizes every buffer for `batch` rows of `mlp` (no allocation when the
    /// capacity suffices).
    pub(crate) fn prepare(&mut self, mlp: &Mlp, batch: usize) {
        let dims = mlp.dims();
        if self.shaped_for != dims {
            self.layers = vec![LayerCache::default(); mlp.layers.len()];
            self.penalty.clear();
            self.shaped_for = dims.to_vec();
        }
        self.batch = batch;
        self.input.resize(batch * dims[0], 0.0);
        for (l, cache) in self.layers.iter_mut().enumerate() {
            let n = batch * dims[l + 1];
            cache.z.resize(n, 0.0);
            if mlp.activation_of(l) == crate::Activation::Identity {
                cache.h.clear();
            } else {
                cache.h.resize(n, 0.0);
            }
        }
        let widest = batch * dims.iter().copied().max().unwrap_or(0);
        self.g0.resize(widest, 0.0);
        self.g1.resize(widest, 0.0);
    }

    /// Sizes the penalty buffers (after [`MlpWorkspace::prepare`]).
    pub(crate) fn prepare_penalty(&mut self) {
        let b = self.batch;
        self.penalty
            .resize(self.layers.len(), PenaltyCache::default());
        for (l, p) in self.penalty.iter_mut().enumerate() {
            let n = b * self.shaped_for[l + 1];
            p.e.resize(n, 0.0);
            p.a.resize(n, 0.0);
            p.zbar.resize(n, 0.0);
        }
        self.input_grad.resize(b * self.shaped_for[0], 0.0);
    }
}

/// A column-major [rows, cols] view of the front of `buf`.
pub(crate) fn view(buf: &[f32], rows: usize, cols: usize) -> MatRef<'_, f32> {
    MatRef::from_column_major_slice(&buf[..rows * cols], rows, cols)
}

/// A mutable column-major [rows, cols] view of the front of `buf`.
pub(crate) fn view_mut(buf: &mut [f32], rows: usize, cols: usize) -> MatMut<'_, f32> {
    MatMut::from_column_major_slice_mut(&mut buf[..rows * cols], rows, cols)
}
