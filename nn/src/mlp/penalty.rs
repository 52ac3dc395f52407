//! The input-gradient penalty of an AMP discriminator, ∂/∂θ of
//! P = c · Σ_rows ‖∂D/∂x‖², for a network with one output D.
//!
//! With layers l = 1…L, z_l = h_{l−1} W_lᵀ + b_l, h_l = σ_l(z_l), the input
//! gradient is the backward chain started from a_L = ∂D/∂h_L = 1:
//!
//! ```text
//! e_l = a_l ⊙ σ′(z_l),  a_{l−1} = e_l W_l,  g = a_0 = ∂D/∂x
//! ```
//!
//! Reverse mode through that chain (ascending l) from ā_0 = 2c·g:
//!
//! ```text
//! ē_l = ā_{l−1} W_lᵀ
//! ∂P/∂W_l += e_lᵀ ā_{l−1}
//! ā_l = ē_l ⊙ σ′(z_l)                       (feeds layer l + 1)
//! z̄_l = ē_l ⊙ a_l ⊙ σ″(z_l)                 (through σ′'s argument)
//! ```
//!
//! then an ordinary backward through the forward graph with z̄_l injected at
//! every layer (descending l, h̄_L = 0):
//!
//! ```text
//! t_l = z̄_l + h̄_l ⊙ σ′(z_l);  ∂P/∂W_l += t_lᵀ h_{l−1};  ∂P/∂b_l += Σ t_l;  h̄_{l−1} = t_l W_l
//! ```
//!
//! This is why the forward cache keeps every z_l and the activations give
//! σ′ and σ″. WGAN-GP/AMP use c = λ / (2·B) for the mean over the batch.

use super::Mlp;
use super::workspace::{MlpWorkspace, view, view_mut};
use crate::activation::column_sum;
use faer::{Accum, MatRef};

impl Mlp {
    /// Accumulates ∂P/∂θ of P = `coef` · Σ_rows ‖∂D/∂x‖² into the gradient
    /// buffer, for the batch of the last [`Mlp::forward`] on `ws`, and
    /// returns P. ∂D/∂x is left in the workspace
    /// ([`Mlp::penalty_input_grad`]).
    ///
    /// # Panics
    /// If the network has more than one output or `ws` holds no forward.
    pub fn input_grad_penalty_backward(&mut self, ws: &mut MlpWorkspace, coef: f32) -> f32 {
        assert_eq!(
            self.out_dim(),
            1,
            "the gradient penalty needs a scalar output"
        );
        assert_eq!(
            ws.shaped_for, self.dims,
            "workspace was not filled by this network's forward"
        );
        ws.prepare_penalty();
        let b = ws.batch;
        let rows = b.max(1);
        let Mlp {
            params,
            layers,
            arch,
            threading: par,
            ..
        } = self;
        let (par, n_layers) = (*par, layers.len());
        let act_of = |l: usize| {
            if l + 1 == n_layers {
                arch.output_activation
            } else {
                arch.activation
            }
        };
        let (values, grads) = params.values_and_grads_mut();
        let values = &*values;

        // Input-gradient chain, top down.
        ws.penalty[n_layers - 1].a.fill(1.0);
        for l in (0..n_layers).rev() {
            let (layer, act) = (layers[l], act_of(l));
            let cache = &ws.layers[l];
            let p = &mut ws.penalty[l];
            for (k, e) in p.e.iter_mut().enumerate() {
                *e = p.a[k] * act.d1(cache.z[k], cache.out()[k]);
            }
            let (below, here) = ws.penalty.split_at_mut(l);
            let e = view(&here[0].e, b, layer.out_dim);
            let dst = if l == 0 {
                &mut ws.input_grad[..]
            } else {
                &mut below[l - 1].a[..]
            };
            par.matmul(
                view_mut(dst, b, layer.in_dim),
                Accum::Replace,
                e,
                layer.weight(values),
            );
        }
        let mut sum_sq = 0.0f64;
        for (abar, &g) in ws.g0.iter_mut().zip(&ws.input_grad) {
            sum_sq += (g as f64) * (g as f64);
            *abar = 2.0 * coef * g;
        }

        // Reverse through the chain, bottom up; ā lives in g0, ē in g1.
        for (l, &layer) in layers.iter().enumerate() {
            let act = act_of(l);
            let abar_in = view(&ws.g0, b, layer.in_dim);
            let e = view(&ws.penalty[l].e, b, layer.out_dim);
            par.matmul(
                view_mut(&mut ws.g1, b, layer.out_dim),
                Accum::Replace,
                abar_in,
                layer.weight(values).transpose(),
            );
            layer.backward_weight(grads, abar_in, e, par);
            let cache = &ws.layers[l];
            let p = &mut ws.penalty[l];
            let n = b * layer.out_dim;
            for k in 0..n {
                let (z, h, ebar) = (cache.z[k], cache.out()[k], ws.g1[k]);
                p.zbar[k] = ebar * p.a[k] * act.d2(z, h);
                ws.g0[k] = ebar * act.d1(z, h);
            }
        }

        // Backward through the forward graph with z̄ injected; h̄ lives in g0.
        for l in (0..n_layers).rev() {
            let (layer, act) = (layers[l], act_of(l));
            let cache = &ws.layers[l];
            let t = &mut ws.penalty[l].zbar;
            if l + 1 < n_layers {
                for (k, tk) in t.iter_mut().enumerate() {
                    *tk += ws.g0[k] * act.d1(cache.z[k], cache.out()[k]);
                }
            }
            for (j, col) in t.chunks(rows).enumerate() {
                grads[layer.bias + j] += column_sum(col);
            }
            let t = view(&ws.penalty[l].zbar, b, layer.out_dim);
            let x = view(
                super::net::ws_layer_input(&ws.input, &ws.layers, l),
                b,
                layer.in_dim,
            );
            layer.backward_weight(grads, x, t, par);
            if l > 0 {
                par.matmul(
                    view_mut(&mut ws.g0, b, layer.in_dim),
                    Accum::Replace,
                    t,
                    layer.weight(values),
                );
            }
        }
        (coef as f64 * sum_sq) as f32
    }

    /// ∂D/∂x [batch, in] from the last [`Mlp::input_grad_penalty_backward`].
    pub fn penalty_input_grad<'w>(&self, ws: &'w MlpWorkspace) -> MatRef<'w, f32> {
        view(&ws.input_grad, ws.batch, self.in_dim())
    }
}
