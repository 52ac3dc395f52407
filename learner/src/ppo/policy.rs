//! The actor-critic: an [`Actor`] (Gaussian or categorical), an MLP critic
//! `V(s)`, and an optional running observation normaliser shared by both.
//!
//! Checkpoint tensor names (safetensors, see `striker_nn::checkpoint`):
//! `actor.{2k}.weight|bias` (and `actor.log_std` for the Gaussian),
//! `critic.{2k}.weight|bias`, `obs_norm.mean|var|count`, the optimiser
//! state under `adam.actor.*` / `adam.critic.*`; metadata `ppo.lr`
//! (the adaptive learning rate) and the caller's own keys.

use super::actor::{Actor, ActorWorkspace};
use super::config::PpoConfig;
use crate::envs::ActionSpace;
use faer::{Mat, MatRef};
use rand::Rng;
use striker_nn::{
    Activation, Adam, AdamConfig, Checkpoint, CheckpointError, GaussianPolicy, Init, Mlp,
    MlpBuilder, MlpWorkspace, RunningNorm,
};

/// Actor, critic, normaliser and their optimisers.
#[derive(Clone, Debug)]
pub struct ActorCritic {
    pub actor: Actor,
    pub critic: Mlp,
    pub obs_norm: Option<RunningNorm>,
    pub actor_opt: Adam,
    pub critic_opt: Adam,
}

/// Scratch space for [`ActorCritic`] passes.
#[derive(Clone, Debug)]
pub struct AcWorkspace {
    pub actor: ActorWorkspace,
    pub critic: MlpWorkspace,
    /// The normalised observations of the last pass.
    pub obs: Mat<f32>,
}

impl Default for AcWorkspace {
    fn default() -> Self {
        AcWorkspace {
            actor: ActorWorkspace::default(),
            critic: MlpWorkspace::new(),
            obs: Mat::new(),
        }
    }
}

fn activation(name: &str) -> Activation {
    match name {
        "tanh" => Activation::Tanh,
        "relu" => Activation::Relu,
        _ => Activation::Elu,
    }
}

impl ActorCritic {
    /// Fresh networks for `obs_dim` observations and `space` actions.
    pub fn new<R: Rng + ?Sized>(
        config: &PpoConfig,
        obs_dim: usize,
        space: &ActionSpace,
        rng: &mut R,
    ) -> Self {
        let act = activation(&config.activation);
        let out = match space {
            ActionSpace::Discrete(n) => *n,
            ActionSpace::Box { low, .. } => low.len(),
        };
        // rsl_rl / cleanrl: orthogonal init, small output gain for the actor.
        let mlp = MlpBuilder::new(obs_dim)
            .name("actor")
            .hidden(&config.actor_hidden)
            .activation(act)
            .output(out)
            .init(Init::Orthogonal { gain: 2f32.sqrt() })
            .output_init(Init::Orthogonal { gain: 0.01 })
            .build(rng);
        let actor = match space {
            ActionSpace::Discrete(_) => Actor::Categorical(mlp),
            ActionSpace::Box { .. } => {
                Actor::Gaussian(GaussianPolicy::new(mlp, config.init_noise_std))
            }
        };
        let critic = MlpBuilder::new(obs_dim)
            .name("critic")
            .hidden(&config.critic_hidden)
            .activation(act)
            .output(1)
            .init(Init::Orthogonal { gain: 2f32.sqrt() })
            .output_init(Init::Orthogonal { gain: 1.0 })
            .build(rng);
        let adam = AdamConfig::adam().with_lr(config.learning_rate);
        ActorCritic {
            actor_opt: Adam::new(adam, actor.params()),
            critic_opt: Adam::new(adam, critic.params()),
            obs_norm: config
                .normalize_observations
                .then(|| RunningNorm::new(obs_dim)),
            actor,
            critic,
        }
    }

    pub fn obs_dim(&self) -> usize {
        self.critic.in_dim()
    }

    /// Copies `obs` `[B, obs]` into the workspace, normalised (and, with
    /// `update`, first folded into the running statistics).
    pub fn load_obs(&mut self, ws: &mut AcWorkspace, obs: MatRef<'_, f32>, update: bool) {
        ws.obs.resize_with(obs.nrows(), obs.ncols(), |_, _| 0.0);
        ws.obs.copy_from(obs);
        if let Some(norm) = &mut self.obs_norm {
            if update {
                norm.observe(obs);
            }
            norm.normalize(ws.obs.as_mut());
        }
    }

    /// Actor and critic forward on the workspace's observations; values into `values`.
    pub fn forward(&self, ws: &mut AcWorkspace, values: &mut [f32]) {
        self.actor.forward(&mut ws.actor, ws.obs.as_ref());
        self.value_of_loaded(ws, values);
    }

    /// Critic forward only.
    pub fn value_of_loaded(&self, ws: &mut AcWorkspace, values: &mut [f32]) {
        let v = self.critic.forward(&mut ws.critic, ws.obs.as_ref());
        for (i, o) in values.iter_mut().enumerate() {
            *o = v[(i, 0)];
        }
    }

    /// Deterministic actions (Gaussian mean / most likely choice) for
    /// row-major observations `[B, obs]`, written row-major `[B, A]`.
    pub fn act_deterministic(&self, ws: &mut AcWorkspace, obs: &[f32], actions: &mut [f32]) {
        let d = self.obs_dim();
        let b = obs.len() / d;
        let m = MatRef::from_row_major_slice(obs, b, d);
        ws.obs.resize_with(b, d, |_, _| 0.0);
        ws.obs.copy_from(m);
        if let Some(norm) = &self.obs_norm {
            norm.normalize(ws.obs.as_mut());
        }
        self.actor.forward(&mut ws.actor, ws.obs.as_ref());
        let mut lp = vec![0.0; b];
        // Deterministic actions draw nothing from the generator.
        let mut unused = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        self.actor
            .act(&ws.actor, &mut unused, true, actions, &mut lp);
    }

    /// Writes networks, normaliser and optimiser states into a checkpoint.
    pub fn save(&self, ck: &mut Checkpoint) {
        ck.add_params(self.actor.params());
        ck.add_params(self.critic.params());
        if let Some(n) = &self.obs_norm {
            ck.add_norm("obs_norm", n);
        }
        ck.add_adam("adam.actor", &self.actor_opt, self.actor.params());
        ck.add_adam("adam.critic", &self.critic_opt, self.critic.params());
        ck.set_metadata("ppo.lr", format!("{:e}", self.actor_opt.lr()));
    }

    /// Restores what [`save`](Self::save) wrote into networks of the same
    /// architecture (names, shapes and finiteness are checked).
    pub fn load(&mut self, ck: &Checkpoint) -> Result<(), CheckpointError> {
        ck.load_params(self.actor.params_mut())?;
        ck.load_params(self.critic.params_mut())?;
        if let Some(n) = &mut self.obs_norm {
            ck.load_norm("obs_norm", n)?;
        }
        ck.load_adam("adam.actor", &mut self.actor_opt, self.actor.params())?;
        ck.load_adam("adam.critic", &mut self.critic_opt, self.critic.params())?;
        if let Some(lr) = ck.metadata("ppo.lr").and_then(|s| s.parse::<f64>().ok()) {
            self.actor_opt.set_lr(lr);
            self.critic_opt.set_lr(lr);
        }
        Ok(())
    }
}
