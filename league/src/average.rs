//! NFSP's average policy `π̄`, trained by supervised learning on an
//! agent's reservoir ([`crate::reservoir`]).

use rand::Rng;
use striker_nn::{Activation, Adam, AdamConfig, Init, Mlp, MlpBuilder, MlpWorkspace};

/// The average policy `π̄`: a Gaussian whose mean `μ(o)` (an MLP) takes
/// the paper's loss `‖μ(o) − z‖²` and whose spread, the same for every
/// observation, is the likelihood's given that mean: `σ_j² =
/// E[(z_j − μ_j(o))²]` over the reservoir, refit after each fit of the
/// mean. A Gaussian can hold an averaged mixed strategy (on the circle, a
/// wide one centred near 0 projects to nearly uniform moves), which the
/// mean alone cannot.
#[derive(Clone, Debug)]
pub struct AveragePolicy {
    mean: Mlp,
    ws: MlpWorkspace,
    adam: Adam,
    /// Per action dimension.
    pub std: Vec<f32>,
    obs_dim: usize,
}

impl AveragePolicy {
    pub fn new<R: Rng + ?Sized>(obs_dim: usize, action_dim: usize, lr: f64, rng: &mut R) -> Self {
        let mean = MlpBuilder::new(obs_dim)
            .name("average")
            .hidden(&[32])
            .activation(Activation::Tanh)
            .output(action_dim)
            .init(Init::Orthogonal { gain: 2f32.sqrt() })
            .output_init(Init::Orthogonal { gain: 0.01 })
            .build(rng);
        let adam = Adam::new(AdamConfig::adam().with_lr(lr), mean.params());
        AveragePolicy {
            mean,
            ws: MlpWorkspace::new(),
            adam,
            std: vec![1.0; action_dim],
            obs_dim,
        }
    }

    /// `steps` Adam steps of the mean on minibatches of `batch` drawn from
    /// `samples` (each the observation, then the move), then the spread;
    /// returns the last minibatch's mean squared error.
    pub fn fit<R: Rng + ?Sized>(
        &mut self,
        samples: &[Vec<f32>],
        steps: usize,
        batch: usize,
        rng: &mut R,
    ) -> f64 {
        let (d, a) = (self.obs_dim, self.std.len());
        if samples.is_empty() {
            return 0.0;
        }
        let mut mse = 0.0;
        let mut x = vec![0.0f32; batch * d];
        let mut z = vec![0.0f32; batch * a];
        let mut grad = vec![0.0f32; batch * a];
        for _ in 0..steps {
            for i in 0..batch {
                let s = &samples[rng.random_range(0..samples.len())];
                x[i * d..(i + 1) * d].copy_from_slice(&s[..d]);
                z[i * a..(i + 1) * a].copy_from_slice(&s[d..]);
            }
            let out = self.mean.forward(
                &mut self.ws,
                faer::MatRef::from_row_major_slice(&x, batch, d),
            );
            mse = 0.0;
            for i in 0..batch {
                for j in 0..a {
                    let e = out[(i, j)] - z[i * a + j];
                    mse += (e * e) as f64;
                    grad[i * a + j] = 2.0 * e / batch as f32;
                }
            }
            mse /= batch as f64;
            self.mean.params_mut().zero_grad();
            self.mean.backward(
                &mut self.ws,
                faer::MatRef::from_row_major_slice(&grad, batch, a),
            );
            self.adam.step(self.mean.params_mut());
        }
        // The spread given the mean, over the whole reservoir.
        let mut sq = vec![0.0f64; a];
        for chunk in samples.chunks(1024) {
            let x: Vec<f32> = chunk.iter().flat_map(|s| s[..d].iter().copied()).collect();
            let out = self.mean.forward(
                &mut self.ws,
                faer::MatRef::from_row_major_slice(&x, chunk.len(), d),
            );
            for (i, s) in chunk.iter().enumerate() {
                for j in 0..a {
                    sq[j] += ((s[d + j] - out[(i, j)]) as f64).powi(2);
                }
            }
        }
        self.std = sq
            .iter()
            .map(|v| ((v / samples.len() as f64).sqrt() as f32).max(1e-3))
            .collect();
        mse
    }

    /// `μ(o)`.
    pub fn mean_of(&mut self, obs: &[f32]) -> Vec<f32> {
        let out = self.mean.forward(
            &mut self.ws,
            faer::MatRef::from_row_major_slice(obs, 1, self.obs_dim),
        );
        (0..self.std.len()).map(|j| out[(0, j)]).collect()
    }

    /// A draw from `N(μ(o), σ²)`.
    pub fn sample<R: Rng + ?Sized>(&mut self, obs: &[f32], rng: &mut R, out: &mut [f32]) {
        let m = self.mean_of(obs);
        for (j, o) in out.iter_mut().enumerate() {
            *o = m[j] + self.std[j] * striker_nn::init::standard_normal(rng) as f32;
        }
    }
}
