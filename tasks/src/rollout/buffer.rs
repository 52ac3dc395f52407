//! Rollout storage: `T·N` samples, step-major (sample `t·N + e`), each a
//! row of the buffers below.

/// One iteration's samples.
#[derive(Clone, Debug, Default)]
pub struct Rollout {
    pub obs_dim: usize,
    pub action_width: usize,
    pub dist_width: usize,
    /// Raw observations `[T·N, obs]` (normalised at use).
    pub obs: Vec<f32>,
    /// Actions `[T·N, A]` as sampled (before any env clipping).
    pub act: Vec<f32>,
    /// Distribution parameters at collection `[T·N, P]` (for the KL).
    pub dist: Vec<f32>,
    pub logp: Vec<f32>,
    pub val: Vec<f32>,
    /// Rewards, with γ·V(final observation) added on truncated steps.
    pub rew: Vec<f32>,
    /// The episode ended after this step (terminated or truncated).
    pub done: Vec<bool>,
    /// Floats of extras per sample, and the extras `[T·N, extras_dim]`
    /// (the env's [`Env::extras`](crate::Env::extras) of each step).
    pub extras_dim: usize,
    pub extras: Vec<f32>,
    pub adv: Vec<f32>,
    pub ret: Vec<f32>,
    /// Gaussian log-std at collection (state-independent): `[A]` for the
    /// whole rollout, or `[T·N, A]` per sample when the rollout mixes
    /// policy versions (the learner's batches of actor chunks).
    pub old_log_std: Vec<f32>,
}

impl Rollout {
    /// Sizes every buffer for `total` samples.
    pub fn resize(&mut self, total: usize, obs_dim: usize, action_width: usize, dist_width: usize) {
        (self.obs_dim, self.action_width, self.dist_width) = (obs_dim, action_width, dist_width);
        self.obs.resize(total * obs_dim, 0.0);
        self.act.resize(total * action_width, 0.0);
        self.dist.resize(total * dist_width, 0.0);
        for b in [
            &mut self.logp,
            &mut self.val,
            &mut self.rew,
            &mut self.adv,
            &mut self.ret,
        ] {
            b.resize(total, 0.0);
        }
        self.done.resize(total, false);
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.logp.len()
    }
    pub fn is_empty(&self) -> bool {
        self.logp.is_empty()
    }
}
