//! [`ActorCritic`]: the [`Policy`] being trained and its two Adam
//! optimisers.
//!
//! Checkpoint tensor names: the policy's (`actor.*`, `critic.*`,
//! `obs_norm.*`, see [`Policy`]), the optimiser states under
//! `adam.actor.*` / `adam.critic.*`; metadata `ppo.lr` (the adaptive
//! learning rate) and the caller's own keys.

use super::config::PpoConfig;
use rand::Rng;
use striker_nn::{Adam, AdamConfig, Checkpoint, CheckpointError};
use striker_tasks::Seat;
use striker_tasks::policy::Policy;

/// The policy and its optimisers.
#[derive(Clone, Debug)]
pub struct ActorCritic {
    pub policy: Policy,
    pub actor_opt: Adam,
    pub critic_opt: Adam,
}

impl ActorCritic {
    /// Fresh networks for `seat` ([`Policy::new`]).
    pub fn new<R: Rng + ?Sized>(config: &PpoConfig, seat: &Seat, rng: &mut R) -> Self {
        let policy = Policy::new(&config.net(), seat, rng);
        let adam = AdamConfig::adam().with_lr(config.learning_rate);
        ActorCritic {
            actor_opt: Adam::new(adam, policy.actor.params()),
            critic_opt: Adam::new(adam, policy.critic.params()),
            policy,
        }
    }

    /// Writes networks, normaliser and optimiser states into a checkpoint.
    pub fn save(&self, ck: &mut Checkpoint) {
        self.policy.save(ck);
        let p = &self.policy;
        ck.add_adam("adam.actor", &self.actor_opt, p.actor.params());
        ck.add_adam("adam.critic", &self.critic_opt, p.critic.params());
        ck.set_metadata("ppo.lr", format!("{:e}", self.actor_opt.lr()));
    }

    /// Restores what [`save`](Self::save) wrote into networks of the same
    /// architecture (names, shapes and finiteness are checked).
    pub fn load(&mut self, ck: &Checkpoint) -> Result<(), CheckpointError> {
        self.policy.load(ck)?;
        let p = &self.policy;
        ck.load_adam("adam.actor", &mut self.actor_opt, p.actor.params())?;
        ck.load_adam("adam.critic", &mut self.critic_opt, p.critic.params())?;
        if let Some(lr) = ck.metadata("ppo.lr").and_then(|s| s.parse::<f64>().ok()) {
            self.actor_opt.set_lr(lr);
            self.critic_opt.set_lr(lr);
        }
        Ok(())
    }
}
