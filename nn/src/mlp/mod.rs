//! Multi-layer perceptrons over one flat parameter buffer.
//!
//! Shapes, for dims = [in, h₁, …, out] and a batch of B rows (column-major
//! faer matrices, [B, features]):
//!
//! - layer l: z_l = h_{l−1} W_lᵀ + b_l, [B, d_l]; h_l = σ(z_l) (σ_out after
//!   the last layer, the identity by default); h₀ = x.
//! - backward from g = ∂L/∂h_L: dz_l = g ⊙ σ′(z_l); ∂L/∂W_l += dz_lᵀ h_{l−1};
//!   ∂L/∂b_l += Σ_rows dz_l; g ← dz_l W_l.
//!
//! The workspace keeps every z_l and h_l, so second-order terms (the AMP
//! gradient penalty, [`Mlp::input_grad_penalty_backward`]) reuse them.

mod builder;
mod net;
mod penalty;
mod workspace;

pub use builder::{MlpArch, MlpBuilder};
pub use net::Mlp;
pub use workspace::MlpWorkspace;
