//! [`Mlp`]: forward and backward over a batch.

use super::builder::MlpArch;
use super::workspace::{MlpWorkspace, view, view_mut};
use crate::activation::Activation;
use crate::linear::Linear;
use crate::par::Threading;
use crate::params::Params;
use faer::{Accum, MatRef};
use rayon::prelude::*;

/// Element-wise work below this many values stays on one thread.
const MIN_PARALLEL_ELEMS: usize = 1 << 15;

/// A multi-layer perceptron: Linear → σ → … → Linear (→ σ_out).
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    pub(crate) params: Params,
    pub(crate) layers: Vec<Linear>,
    /// [in, hidden..., out].
    pub(crate) dims: Vec<usize>,
    pub(crate) arch: MlpArch,
    pub(crate) threading: Threading,
}

impl Mlp {
    /// Parameters and gradients.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Parameters and gradients, mutable (optimiser steps, loading).
    pub fn params_mut(&mut self) -> &mut Params {
        &mut self.params
    }
    /// The layers, input first.
    pub fn layers(&self) -> &[Linear] {
        &self.layers
    }
    /// The architecture.
    pub fn arch(&self) -> &MlpArch {
        &self.arch
    }
    /// [in, hidden..., out].
    pub fn dims(&self) -> &[usize] {
        &self.dims
    }
    /// Input features.
    pub fn in_dim(&self) -> usize {
        self.dims[0]
    }
    /// Output features.
    pub fn out_dim(&self) -> usize {
        self.dims[self.dims.len() - 1]
    }
    /// Threading of the batched work.
    pub fn threading(&self) -> Threading {
        self.threading
    }
    /// Changes the threading.
    pub fn set_threading(&mut self, threading: Threading) {
        self.threading = threading;
    }
    /// The activation after layer `l`.
    pub fn activation_of(&self, l: usize) -> Activation {
        if l + 1 == self.layers.len() {
            self.arch.output_activation
        } else {
            self.arch.activation
        }
    }

    /// Runs x: [batch, in] through the network and returns the output
    /// [batch, out] (a view into `ws`, which keeps every z and h for the
    /// backward pass).
    pub fn forward<'w>(&self, ws: &'w mut MlpWorkspace, x: MatRef<'_, f32>) -> MatRef<'w, f32> {
        assert_eq!(
            x.ncols(),
            self.in_dim(),
            "input features of `{}`",
            self.params.name()
        );
        let b = x.nrows();
        let rows = b.max(1); // chunk length; an empty batch has no chunks
        ws.prepare(self, b);
        view_mut(&mut ws.input, b, self.in_dim()).copy_from(x);
        let values = self.params.values();
        for (l, layer) in self.layers.iter().enumerate() {
            let (done, rest) = ws.layers.split_at_mut(l);
            let input = if l == 0 {
                &ws.input[..]
            } else {
                done[l - 1].out()
            };
            let cache = &mut rest[0];
            let x = view(input, b, layer.in_dim);
            layer.matmul(
                values,
                x,
                view_mut(&mut cache.z, b, layer.out_dim),
                self.threading,
            );
            let act = self.activation_of(l);
            let bias = layer.bias(values);
            let par = self.parallel(cache.z.len());
            if act == Activation::Identity {
                let f = |(z, &bb): (&mut [f32], &f32)| z.iter_mut().for_each(|v| *v += bb);
                if par {
                    cache.z.par_chunks_mut(rows).zip(bias).for_each(f);
                } else {
                    cache.z.chunks_mut(rows).zip(bias).for_each(f);
                }
            } else {
                let f =
                    |((z, h), &bb): ((&mut [f32], &mut [f32]), &f32)| act.forward_column(bb, z, h);
                if par {
                    cache
                        .z
                        .par_chunks_mut(rows)
                        .zip(cache.h.par_chunks_mut(rows))
                        .zip(bias)
                        .for_each(f);
                } else {
                    cache
                        .z
                        .chunks_mut(rows)
                        .zip(cache.h.chunks_mut(rows))
                        .zip(bias)
                        .for_each(f);
                }
            }
        }
        view(ws.layers[self.layers.len() - 1].out(), b, self.out_dim())
    }

    /// Given ∂L/∂output [batch, out] for the batch of the last
    /// [`Mlp::forward`] on `ws`, accumulates ∂L/∂θ into the gradient buffer.
    pub fn backward(&mut self, ws: &mut MlpWorkspace, d_out: MatRef<'_, f32>) {
        self.backward_impl(ws, d_out, false);
    }

    /// [`Mlp::backward`], and returns ∂L/∂x [batch, in] (a view into `ws`).
    pub fn backward_with_input_grad<'w>(
        &mut self,
        ws: &'w mut MlpWorkspace,
        d_out: MatRef<'_, f32>,
    ) -> MatRef<'w, f32> {
        let in_g0 = self.backward_impl(ws, d_out, true);
        let buf = if in_g0 { &ws.g0 } else { &ws.g1 };
        view(buf, ws.batch, self.in_dim())
    }

    /// Returns whether the last gradient written is in `g0`.
    fn backward_impl(
        &mut self,
        ws: &mut MlpWorkspace,
        d_out: MatRef<'_, f32>,
        input_grad: bool,
    ) -> bool {
        let b = ws.batch;
        let rows = b.max(1);
        assert_eq!(
            ws.shaped_for, self.dims,
            "workspace was not filled by this network's forward"
        );
        assert_eq!(
            (d_out.nrows(), d_out.ncols()),
            (b, self.out_dim()),
            "d_out shape"
        );
        view_mut(&mut ws.g0, b, self.out_dim()).copy_from(d_out);
        let mut in_g0 = true;
        for l in (0..self.layers.len()).rev() {
            let layer = self.layers[l];
            let act = self.activation_of(l);
            let (cur, next) = if in_g0 {
                (&mut ws.g0, &mut ws.g1)
            } else {
                (&mut ws.g1, &mut ws.g0)
            };
            let cache = &ws.layers[l];
            let n = b * layer.out_dim;
            let par = self.parallel(n);
            let bias_grad = &mut self.params.grads_mut()[layer.bias..layer.bias + layer.out_dim];
            let f = |((dz, bg), j): ((&mut [f32], &mut f32), usize)| {
                let r = j * b..(j + 1) * b;
                let h = if cache.h.is_empty() {
                    &cache.z[r.clone()]
                } else {
                    &cache.h[r.clone()]
                };
                *bg += act.backward_column(&cache.z[r], h, dz);
            };
            if par {
                cur[..n]
                    .par_chunks_mut(rows)
                    .zip(bias_grad.par_iter_mut())
                    .zip(0..layer.out_dim)
                    .for_each(f);
            } else {
                cur[..n]
                    .chunks_mut(rows)
                    .zip(bias_grad.iter_mut())
                    .zip(0..layer.out_dim)
                    .for_each(f);
            }
            let dz = view(cur, b, layer.out_dim);
            let x = view(ws_layer_input(&ws.input, &ws.layers, l), b, layer.in_dim);
            let (values, grads) = self.params.values_and_grads_mut();
            layer.backward_weight(grads, x, dz, self.threading);
            if l > 0 || input_grad {
                let dx = view_mut(next, b, layer.in_dim);
                self.threading
                    .matmul(dx, Accum::Replace, dz, layer.weight(values));
                in_g0 = !in_g0;
            }
        }
        in_g0
    }

    /// Whether element-wise work on `n` values is worth both cores.
    pub(crate) fn parallel(&self, n: usize) -> bool {
        self.threading.threads() > 1 && n >= MIN_PARALLEL_ELEMS
    }
}

/// The input of layer `l`, borrowing only the caches.
pub(crate) fn ws_layer_input<'a>(
    input: &'a [f32],
    layers: &'a [super::workspace::LayerCache],
    l: usize,
) -> &'a [f32] {
    if l == 0 { input } else { layers[l - 1].out() }
}
