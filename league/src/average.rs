//! NFSP's average policy `π̄`, trained by supervised learning on an
//! agent's reservoir ([`crate::reservoir`]).

use faer::MatRef;
use rand::Rng;
use striker_nn::{Adam, AdamConfig};
use striker_proto::PolicySnapshot;
use striker_tasks::policy::{AcWorkspace, Policy, PolicyArch, snapshot_of};

/// The average policy `π̄`: a Gaussian [`Policy`] of the best response's
/// architecture (so actors play it exactly as they play a best-response
/// snapshot), fit to the reservoir's (observation, action) pairs by
/// maximum likelihood: mean `μ(o)` and one spread per action dimension
/// (state-independent) together, by Adam on `−mean log π̄(a | o)`.
///
/// For the mean this is the paper's loss `‖μ(o) − a‖²`: the negative log
/// likelihood is `Σ_j (a_j − μ_j)² / 2σ_j² + log σ_j`, whose gradient in
/// `μ` is the squared error's divided by `2σ²`, and its minimiser over `μ`
/// is the same conditional mean for any `σ`. The spread is fit by
/// likelihood, not fixed, so that an averaged mixed strategy can be
/// represented (on the circle, a wide Gaussian about the origin points
/// nearly uniformly), which the mean alone cannot.
///
/// The observation normaliser (when the architecture has one) holds the
/// statistics of every observation the reservoir was offered
/// ([`observe`](Self::observe)), not only those it keeps; the critic is
/// never trained (an average policy has no value).
///
/// For a latent boxer the action is the residual `Δz` on the frozen
/// prior: `z = μ_P(o) + Δz`, with `μ_P` a function of the observation, so
/// fitting `Δz` is fitting the paper's `z` with the prior as a fixed
/// offset of the mean.
#[derive(Clone, Debug)]
pub struct AveragePolicy {
    pub policy: Policy,
    pub arch: PolicyArch,
    adam: Adam,
    ws: AcWorkspace,
    /// Adam steps taken.
    pub steps: u64,
}

/// Why an average policy cannot be made for an architecture.
#[derive(Debug, thiserror::Error)]
#[error("an average policy needs continuous actions (task `{0}` has discrete ones)")]
pub struct DiscreteActions(pub String);

impl AveragePolicy {
    /// A fresh `π̄` of `arch` (unit spread), trained at learning rate `lr`.
    pub fn new<R: Rng + ?Sized>(
        arch: &PolicyArch,
        lr: f64,
        rng: &mut R,
    ) -> Result<Self, DiscreteActions> {
        if matches!(arch.action_space, striker_tasks::ActionSpace::Discrete(_)) {
            return Err(DiscreteActions(arch.task.clone()));
        }
        let net = striker_tasks::policy::NetSpec {
            actor_hidden: arch.actor_hidden.clone(),
            critic_hidden: arch.critic_hidden.clone(),
            activation: arch.activation.clone(),
            normalize_observations: arch.normalize_observations,
            init_noise_std: 1.0,
        };
        let policy = Policy::new(&net, &arch.seat(), rng);
        let adam = Adam::new(AdamConfig::adam().with_lr(lr), policy.actor.params());
        Ok(AveragePolicy {
            policy,
            arch: arch.clone(),
            adam,
            ws: AcWorkspace::default(),
            steps: 0,
        })
    }

    fn dims(&self) -> (usize, usize) {
        (self.arch.obs_dim, self.arch.action_space.dim())
    }

    /// Folds the observations of samples offered to the reservoir (each
    /// the observation, then the action) into the normaliser.
    pub fn observe(&mut self, samples: &[Vec<f32>]) {
        let (d, _) = self.dims();
        let x: Vec<f32> = samples
            .iter()
            .flat_map(|s| s[..d].iter().copied())
            .collect();
        self.policy
            .observe(MatRef::from_row_major_slice(&x, samples.len(), d));
    }

    /// `steps` Adam steps on minibatches of `batch` drawn from `samples`
    /// (each the observation, then the action); returns the last
    /// minibatch's mean squared error of the mean.
    pub fn fit<R: Rng + ?Sized>(
        &mut self,
        samples: &[Vec<f32>],
        steps: usize,
        batch: usize,
        rng: &mut R,
    ) -> f64 {
        let (d, a) = self.dims();
        if samples.is_empty() || batch == 0 {
            return 0.0;
        }
        let mut x = vec![0.0f32; batch * d];
        let mut z = vec![0.0f32; batch * a];
        let d_log_prob = vec![-1.0 / batch as f32; batch];
        let zero = vec![0.0f32; batch];
        let mut mse = 0.0;
        for _ in 0..steps {
            for i in 0..batch {
                let s = &samples[rng.random_range(0..samples.len())];
                x[i * d..(i + 1) * d].copy_from_slice(&s[..d]);
                z[i * a..(i + 1) * a].copy_from_slice(&s[d..]);
            }
            let p = &mut self.policy;
            p.load_obs(&mut self.ws, MatRef::from_row_major_slice(&x, batch, d));
            p.actor_forward(&mut self.ws);
            let mean = p.actor.dist(&self.ws.actor);
            mse = (0..batch)
                .flat_map(|i| (0..a).map(move |j| (i, j)))
                .map(|(i, j)| ((mean[(i, j)] - z[i * a + j]) as f64).powi(2))
                .sum::<f64>()
                / batch as f64;
            p.actor.params_mut().zero_grad();
            let zm = MatRef::from_row_major_slice(&z, batch, a);
            p.actor.backward(&mut self.ws.actor, zm, &d_log_prob, &zero);
            self.adam.step(p.actor.params_mut());
            self.steps += 1;
        }
        mse
    }

    /// The spread σ per action dimension.
    pub fn std(&self) -> Vec<f32> {
        self.policy
            .actor
            .log_std()
            .iter()
            .map(|l| l.exp())
            .collect()
    }

    /// Draws from `π̄(· | o)` for row-major observations into `out`.
    pub fn sample<R: Rng + ?Sized>(&mut self, obs: &[f32], rng: &mut R, out: &mut [f32]) {
        self.policy.act_sampled(&mut self.ws, obs, rng, out);
    }

    /// `π̄` as a snapshot (version `version`, for actors).
    pub fn snapshot(&self, version: u64, run_id: u64) -> PolicySnapshot {
        snapshot_of(&self.policy, &self.arch, version, run_id)
    }
}
