//! [`Policy`]: an [`Actor`] (Gaussian or categorical), an MLP critic
//! `V(s)`, and an optional running observation normaliser shared by both.
//!
//! Checkpoint tensor names (safetensors, see `striker_nn::checkpoint`):
//! `actor.{2k}.weight|bias` (and `actor.log_std` for the Gaussian),
//! `critic.{2k}.weight|bias`, `obs_norm.mean|var|count`; the learner adds
//! its optimiser states beside them.

use super::distribution::{Actor, ActorWorkspace};
use crate::env::{ActionSpace, Seat};
use faer::{Mat, MatRef};
use rand::Rng;
use striker_nn::{
    Activation, Checkpoint, CheckpointError, GaussianPolicy, Init, Mlp, MlpBuilder, MlpWorkspace,
    RunningNorm,
};

/// The networks' shape and initialisation (the learner's `[ppo]` keys of
/// the same names, where their defaults are documented).
#[derive(Clone, Debug, PartialEq)]
pub struct NetSpec {
    /// Hidden widths of the actor MLP.
    pub actor_hidden: Vec<usize>,
    /// Hidden widths of the critic MLP.
    pub critic_hidden: Vec<usize>,
    /// `elu`, `tanh` or `relu`.
    pub activation: String,
    /// A running observation normaliser in front of both networks.
    pub normalize_observations: bool,
    /// Initial Gaussian standard deviation (continuous actions).
    pub init_noise_std: f32,
}

/// The acting side of an actor-critic: the [`Actor`] (Gaussian or
/// categorical), the critic `V(s)` (actors send values with their chunks)
/// and the optional running observation normaliser shared by both. The
/// learner adds its optimisers around it; actors, frozen seats and the
/// deployment take it alone.
#[derive(Clone, Debug)]
pub struct Policy {
    pub actor: Actor,
    pub critic: Mlp,
    pub obs_norm: Option<RunningNorm>,
}

/// Scratch space for [`Policy`] passes.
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

/// The hidden activation `name` names (ELU for any other name).
fn activation(name: &str) -> Activation {
    Activation::from_name(name).unwrap_or(Activation::Elu)
}

impl Policy {
    /// Fresh networks for `seat`: the actor reads its first
    /// `actor_obs_dim` observations, the critic all `obs_dim` (asymmetric
    /// when the seat has privileged observations). The actor is drawn from
    /// `rng` first, then the critic.
    pub fn new<R: Rng + ?Sized>(net: &NetSpec, seat: &Seat, rng: &mut R) -> Self {
        let (obs_dim, space) = (seat.obs_dim, &seat.action_space);
        let act = activation(&net.activation);
        let out = match space {
            ActionSpace::Discrete(n) => *n,
            ActionSpace::Box { low, .. } => low.len(),
        };
        // rsl_rl / cleanrl: orthogonal init, small output gain for the actor.
        let mlp = MlpBuilder::new(seat.actor_obs_dim)
            .name("actor")
            .hidden(&net.actor_hidden)
            .activation(act)
            .output(out)
            .init(Init::Orthogonal { gain: 2f32.sqrt() })
            .output_init(Init::Orthogonal { gain: 0.01 })
            .build(rng);
        let actor = match space {
            ActionSpace::Discrete(_) => Actor::Categorical(mlp),
            ActionSpace::Box { .. } => {
                Actor::Gaussian(GaussianPolicy::new(mlp, net.init_noise_std))
            }
        };
        let critic = MlpBuilder::new(obs_dim)
            .name("critic")
            .hidden(&net.critic_hidden)
            .activation(act)
            .output(1)
            .init(Init::Orthogonal { gain: 2f32.sqrt() })
            .output_init(Init::Orthogonal { gain: 1.0 })
            .build(rng);
        Policy {
            obs_norm: net
                .normalize_observations
                .then(|| RunningNorm::new(obs_dim)),
            actor,
            critic,
        }
    }

    /// The whole observation (the critic's input and the normaliser's size).
    pub fn obs_dim(&self) -> usize {
        self.critic.in_dim()
    }

    /// The leading part of the observation the actor reads.
    pub fn actor_obs_dim(&self) -> usize {
        self.actor.mlp().in_dim()
    }

    /// Actor forward on the workspace's (normalised) observations.
    pub fn actor_forward(&self, ws: &mut AcWorkspace) {
        let x = ws.obs.as_ref().subcols(0, self.actor_obs_dim());
        self.actor.forward(&mut ws.actor, x);
    }

    /// Copies `obs` `[B, obs]` into the workspace, normalised.
    pub fn load_obs(&self, ws: &mut AcWorkspace, obs: MatRef<'_, f32>) {
        ws.obs.resize_with(obs.nrows(), obs.ncols(), |_, _| 0.0);
        ws.obs.copy_from(obs);
        if let Some(norm) = &self.obs_norm {
            norm.normalize(ws.obs.as_mut());
        }
    }

    /// Folds `obs` `[B, obs]` into the normaliser's running statistics (if any).
    pub fn observe(&mut self, obs: MatRef<'_, f32>) {
        if let Some(norm) = &mut self.obs_norm {
            norm.observe(obs);
        }
    }

    /// Actor and critic forward on the workspace's observations; values into `values`.
    pub fn forward(&self, ws: &mut AcWorkspace, values: &mut [f32]) {
        self.actor_forward(ws);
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
        self.load_obs(ws, MatRef::from_row_major_slice(obs, b, d));
        self.actor_forward(ws);
        let mut lp = vec![0.0; b];
        // Deterministic actions draw nothing from the generator.
        let mut unused = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        self.actor
            .act(&ws.actor, &mut unused, true, actions, &mut lp);
    }

    /// Actions sampled from the policy's distribution for row-major
    /// observations `[B, obs]`, written row-major `[B, A]` (a frozen
    /// opponent that plays a mixed strategy, not only its mean).
    pub fn act_sampled<R: Rng + ?Sized>(
        &self,
        ws: &mut AcWorkspace,
        obs: &[f32],
        rng: &mut R,
        actions: &mut [f32],
    ) {
        let d = self.obs_dim();
        let b = obs.len() / d;
        self.load_obs(ws, MatRef::from_row_major_slice(obs, b, d));
        self.actor_forward(ws);
        let mut lp = vec![0.0; b];
        self.actor.act(&ws.actor, rng, false, actions, &mut lp);
    }

    /// Writes the networks and the normaliser into a checkpoint.
    pub fn save(&self, ck: &mut Checkpoint) {
        ck.add_params(self.actor.params());
        ck.add_params(self.critic.params());
        if let Some(n) = &self.obs_norm {
            ck.add_norm("obs_norm", n);
        }
    }

    /// Restores what [`save`](Self::save) wrote into networks of the same
    /// architecture (names, shapes and finiteness are checked).
    pub fn load(&mut self, ck: &Checkpoint) -> Result<(), CheckpointError> {
        ck.load_params(self.actor.params_mut())?;
        ck.load_params(self.critic.params_mut())?;
        if let Some(n) = &mut self.obs_norm {
            ck.load_norm("obs_norm", n)?;
        }
        Ok(())
    }
}
