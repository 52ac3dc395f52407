//! [`MlpBuilder`]: architecture, initialisation and threading of an [`Mlp`].

use super::Mlp;
use crate::activation::Activation;
use crate::init::Init;
use crate::linear::Linear;
use crate::par::Threading;
use crate::params::Params;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The architecture of an [`Mlp`], as stored in checkpoint metadata.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MlpArch {
    /// Input features.
    pub in_dim: usize,
    /// Hidden widths, in order.
    pub hidden: Vec<usize>,
    /// Output features.
    pub out_dim: usize,
    /// Non-linearity after each hidden layer.
    pub activation: Activation,
    /// Non-linearity after the output layer (usually `Identity`).
    pub output_activation: Activation,
}

/// Builds an [`Mlp`] by value:
/// `MlpBuilder::new(220).name("actor").hidden(&[512, 256, 128]).output(29).build(&mut rng)`.
#[derive(Clone, Debug)]
pub struct MlpBuilder {
    name: String,
    arch: MlpArch,
    init: Init,
    output_init: Option<Init>,
    threading: Threading,
}

impl MlpBuilder {
    /// An MLP reading `in_dim` features. Defaults: name `mlp`, no hidden
    /// layer, ELU, one output, identity output activation, PyTorch's default
    /// init, [`Threading::default`].
    pub fn new(in_dim: usize) -> Self {
        MlpBuilder {
            name: "mlp".into(),
            arch: MlpArch {
                in_dim,
                hidden: Vec::new(),
                out_dim: 1,
                activation: Activation::Elu,
                output_activation: Activation::Identity,
            },
            init: Init::Default,
            output_init: None,
            threading: Threading::default(),
        }
    }
    /// Network name, the prefix of its tensor names (`actor` → `actor.0.weight`).
    pub fn name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }
    /// Hidden widths.
    pub fn hidden(mut self, widths: &[usize]) -> Self {
        self.arch.hidden = widths.to_vec();
        self
    }
    /// Hidden activation.
    pub fn activation(mut self, activation: Activation) -> Self {
        self.arch.activation = activation;
        self
    }
    /// Output features.
    pub fn output(mut self, out_dim: usize) -> Self {
        self.arch.out_dim = out_dim;
        self
    }
    /// Activation after the last layer (default `Identity`).
    pub fn output_activation(mut self, activation: Activation) -> Self {
        self.arch.output_activation = activation;
        self
    }
    /// Initialisation of every layer (and of the output layer unless
    /// [`MlpBuilder::output_init`] is set).
    pub fn init(mut self, init: Init) -> Self {
        self.init = init;
        self
    }
    /// Initialisation of the output layer only (cleanrl: orthogonal 0.01
    /// for a policy mean, 1.0 for a value).
    pub fn output_init(mut self, init: Init) -> Self {
        self.output_init = Some(init);
        self
    }
    /// Threading of the batched products.
    pub fn threading(mut self, threading: Threading) -> Self {
        self.threading = threading;
        self
    }

    /// Samples the initial parameters. Layer `l` is named `2l` like the
    /// Linear modules of a PyTorch `nn.Sequential` that interleaves
    /// activations: `actor.0`, `actor.2`, ...
    pub fn build<R: Rng + ?Sized>(self, rng: &mut R) -> Mlp {
        let mut params = Params::new(self.name);
        let mut dims = vec![self.arch.in_dim];
        dims.extend_from_slice(&self.arch.hidden);
        dims.push(self.arch.out_dim);
        let n = dims.len() - 1;
        let layers = (0..n)
            .map(|l| {
                let init = if l + 1 == n {
                    self.output_init.unwrap_or(self.init)
                } else {
                    self.init
                };
                Linear::new(
                    &mut params,
                    &(2 * l).to_string(),
                    dims[l],
                    dims[l + 1],
                    init,
                    rng,
                )
            })
            .collect();
        Mlp {
            params,
            layers,
            dims,
            arch: self.arch,
            threading: self.threading,
        }
    }
}
