//! A fully connected layer over a flat parameter buffer.
//!
//! PyTorch layout: `weight` \[out, in\] row-major, `bias` \[out\]. A batch is
//! batch-major, x: [batch, in] → z: [batch, out]:
//!
//! - forward: z = x Wᵀ + b
//! - backward, given dz = ∂L/∂z: ∂L/∂W += dzᵀ x, ∂L/∂b += Σ_batch dz,
//!   ∂L/∂x = dz W
//!
//! All three products are faer matmuls ([`Threading::matmul`]).

use crate::activation::column_sum;
use crate::init::Init;
use crate::par::Threading;
use crate::params::Params;
use faer::reborrow::ReborrowMut;
use faer::{Accum, MatMut, MatRef};
use rand::Rng;

/// Shapes and offsets of one layer; the numbers live in a [`Params`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Linear {
    /// Input features.
    pub in_dim: usize,
    /// Output features.
    pub out_dim: usize,
    /// Offset of `weight` [out, in] in the flat buffer.
    pub weight: usize,
    /// Offset of `bias` \[out\] in the flat buffer.
    pub bias: usize,
}

impl Linear {
    /// Appends `{local}.weight` and `{local}.bias` to `params`.
    pub fn new<R: Rng + ?Sized>(
        params: &mut Params,
        local: &str,
        in_dim: usize,
        out_dim: usize,
        init: Init,
        rng: &mut R,
    ) -> Self {
        let (w, b) = init.sample(in_dim, out_dim, rng);
        let weight = params.push(&format!("{local}.weight"), &[out_dim, in_dim], &w);
        let bias = params.push(&format!("{local}.bias"), &[out_dim], &b);
        Linear {
            in_dim,
            out_dim,
            weight,
            bias,
        }
    }

    /// W as a [out, in] view.
    pub fn weight<'a>(&self, values: &'a [f32]) -> MatRef<'a, f32> {
        let n = self.in_dim * self.out_dim;
        MatRef::from_row_major_slice(
            &values[self.weight..self.weight + n],
            self.out_dim,
            self.in_dim,
        )
    }

    /// ∂L/∂W as a mutable [out, in] view.
    pub fn weight_mut<'a>(&self, values: &'a mut [f32]) -> MatMut<'a, f32> {
        let n = self.in_dim * self.out_dim;
        MatMut::from_row_major_slice_mut(
            &mut values[self.weight..self.weight + n],
            self.out_dim,
            self.in_dim,
        )
    }

    /// The bias \[out\].
    pub fn bias<'a>(&self, values: &'a [f32]) -> &'a [f32] {
        &values[self.bias..self.bias + self.out_dim]
    }

    /// z = x Wᵀ, *without* the bias (the caller fuses it with the activation).
    pub fn matmul(&self, values: &[f32], x: MatRef<'_, f32>, z: MatMut<'_, f32>, par: Threading) {
        par.matmul(z, Accum::Replace, x, self.weight(values).transpose());
    }

    /// z = x Wᵀ + b.
    pub fn forward(
        &self,
        values: &[f32],
        x: MatRef<'_, f32>,
        mut z: MatMut<'_, f32>,
        par: Threading,
    ) {
        self.matmul(values, x, z.rb_mut(), par);
        for (j, &b) in self.bias(values).iter().enumerate() {
            z.rb_mut().col_mut(j).iter_mut().for_each(|v| *v += b);
        }
    }

    /// Accumulates ∂L/∂W and ∂L/∂b into `grads` and writes ∂L/∂x into `dx`
    /// (if given).
    pub fn backward(
        &self,
        values: &[f32],
        grads: &mut [f32],
        x: MatRef<'_, f32>,
        dz: MatRef<'_, f32>,
        dx: Option<MatMut<'_, f32>>,
        par: Threading,
    ) {
        for j in 0..self.out_dim {
            let c = dz.col(j);
            grads[self.bias + j] += match c.try_as_col_major() {
                Some(c) => column_sum(c.as_slice()),
                None => c.iter().sum(),
            };
        }
        self.backward_weight(grads, x, dz, par);
        if let Some(dx) = dx {
            par.matmul(dx, Accum::Replace, dz, self.weight(values));
        }
    }

    /// ∂L/∂W += dzᵀ x only (the bias gradient is summed elsewhere).
    pub(crate) fn backward_weight(
        &self,
        grads: &mut [f32],
        x: MatRef<'_, f32>,
        dz: MatRef<'_, f32>,
        par: Threading,
    ) {
        // dWᵀ [in, out] is column-major in the row-major buffer: xᵀ dz.
        par.matmul(
            self.weight_mut(grads).transpose_mut(),
            Accum::Add,
            x.transpose(),
            dz,
        );
    }
}
