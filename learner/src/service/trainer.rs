//! [`Trainer`]: what a [`super::LearnerCore`] trains from the chunks it
//! accepts. The core's checks, accounting and batching are the same for
//! both; the trainer sets the chunk widths, the batch, the update, the
//! snapshot the actors act with and the checkpoint's networks.
//!
//! | task | trainer | chunk `T`, batch envs | snapshot | chunks' `dist`, `log_std`, values |
//! |---|---|---|---|---|
//! | any but `distill` | PPO ([`ActorCritic`]) | `ppo.steps_per_env`, `ppo.num_envs` | actor-critic | the behaviour policy's |
//! | `distill` | online DAgger ([`Dagger`]) | `distill.steps_per_env`, `distill.num_envs` | latent model ([`latent_snapshot`]) | none (`dist_dim` 0), values 0 |
//!
//! For `distill` the actors run the frozen teacher beside their envs (the
//! task's `TeacherLabelled` trackers) and the labels ride in the chunks'
//! observations; the learner only learns.

use super::batch::{batch_returns, batch_returns_with_style};
use crate::amp::{AmpConfig, AmpShaper, ShapeLog};
use crate::distill::{Dagger, DaggerLog, DistillConfig, manifest};
use crate::ppo::{ActorCritic, IterationLog, PpoConfig, TrainError, observe_rollout, ppo_update};
use rand_chacha::ChaCha8Rng;
use striker_nn::{Checkpoint, CheckpointError};
use striker_proto::{PolicySnapshot, TrajectoryChunk};
use striker_tasks::latent::{LatentModel, latent_snapshot};
use striker_tasks::policy::{
    AcWorkspace, EvalReport, PolicyArch, evaluate, evaluate_with, snapshot_of,
};
use striker_tasks::rollout::Rollout;
use striker_tasks::{ActionSpace, Env, TaskError, TaskSpec};

/// PPO's state beside the policy (and the AMP discriminator when the
/// learner shapes a style reward from the chunks' extras).
pub struct PpoTrainer {
    pub ac: ActorCritic,
    pub amp: Option<AmpShaper>,
    ws: AcWorkspace,
    ro: Rollout,
    last_values: Vec<f32>,
}

/// What an update reports besides PPO's figures.
#[derive(Clone, Copy, Debug, Default)]
pub struct Trained {
    pub distill: Option<DaggerLog>,
    pub amp: Option<ShapeLog>,
}

/// The two trainers (module docs).
pub enum Trainer {
    Ppo(Box<PpoTrainer>),
    Dagger(Box<Dagger>),
}

impl Trainer {
    /// PPO of a fresh actor-critic for `arch`; with `amp`, the style
    /// reward of a discriminator on the G1's transitions (the seat's
    /// extras must be them).
    pub fn ppo(
        ppo: &PpoConfig,
        arch: &PolicyArch,
        amp: Option<&AmpConfig>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self, String> {
        let ac = ActorCritic::new(ppo, &arch.seat(), rng);
        let amp = match amp {
            None => None,
            Some(cfg) => {
                let shaper = AmpShaper::new(&striker_sim::robot::g1(), cfg.clone(), rng)?;
                if shaper.dim() != arch.extras_dim {
                    return Err(format!(
                        "the task `{}` reports {} extras a step, the discriminator reads {} (AMP transitions)",
                        arch.task,
                        arch.extras_dim,
                        shaper.dim()
                    ));
                }
                Some(shaper)
            }
        };
        Ok(Trainer::Ppo(Box::new(PpoTrainer {
            ac,
            amp,
            ws: AcWorkspace::default(),
            ro: Rollout::default(),
            last_values: Vec::new(),
        })))
    }

    /// DAgger of a fresh student for the `distill` task of `spec`, whose
    /// envs have `env`'s seat (the teacher's observation, then the label).
    pub fn dagger(
        config: &DistillConfig,
        spec: &TaskSpec,
        env: &dyn Env,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self, TaskError> {
        let (tracker, teacher) = striker_tasks::registry::distill_parts(spec)?;
        let seat = &env.seats()[0];
        let action_dim = seat.action_space.dim();
        let digest = teacher.digest.clone().unwrap_or_default();
        let m = manifest(
            config,
            seat.actor_obs_dim,
            action_dim,
            tracker.action_scale,
            &teacher.checkpoint,
            &digest,
        );
        let model = LatentModel::new(m, rng);
        Ok(Trainer::Dagger(Box::new(Dagger::new(
            model,
            config.clone(),
        ))))
    }

    /// The actor-critic, if PPO trains one.
    pub fn actor_critic(&self) -> Option<&ActorCritic> {
        match self {
            Trainer::Ppo(p) => Some(&p.ac),
            Trainer::Dagger(_) => None,
        }
    }

    /// The student, if DAgger trains one.
    pub fn dagger_state(&self) -> Option<&Dagger> {
        match self {
            Trainer::Ppo(_) => None,
            Trainer::Dagger(d) => Some(d),
        }
    }

    /// Floats of behaviour-distribution parameters per sample.
    pub fn dist_width(&self) -> usize {
        match self {
            Trainer::Ppo(p) => p.ac.policy.actor.dist_width(),
            Trainer::Dagger(_) => 0,
        }
    }

    /// The chunks' `log_std` length for `space`.
    pub fn log_std_len(&self, space: &ActionSpace) -> usize {
        match (self, space) {
            (Trainer::Ppo(_), ActionSpace::Box { low, .. }) => low.len(),
            _ => 0,
        }
    }

    /// The current policy as version `version` of learner run `run_id`.
    pub fn snapshot(&self, arch: &PolicyArch, version: u64, run_id: u64) -> PolicySnapshot {
        match self {
            Trainer::Ppo(p) => snapshot_of(&p.ac.policy, arch, version, run_id),
            Trainer::Dagger(d) => {
                let (task, t) = (&arch.task, arch.steps_per_env);
                let acting = d.teacher_acting();
                latent_snapshot(d.model(), task, t, acting, version, run_id)
            }
        }
    }

    /// One update over `batch` (`envs` environments in all); fills `log`
    /// (PPO's losses, or the DAgger figures returned beside it).
    pub fn update(
        &mut self,
        batch: &[TrajectoryChunk],
        envs: usize,
        ppo: &PpoConfig,
        rng: &mut ChaCha8Rng,
        log: &mut IterationLog,
    ) -> Result<Trained, TrainError> {
        match self {
            Trainer::Ppo(p) => {
                let refs: Vec<&TrajectoryChunk> = batch.iter().collect();
                let ppo = PpoConfig {
                    num_envs: envs,
                    ..ppo.clone()
                };
                let (ro, lv) = (&mut p.ro, &mut p.last_values);
                let amp_log = match &mut p.amp {
                    None => {
                        log.explained_variance = batch_returns(&refs, &ppo, ro, lv);
                        None
                    }
                    Some(a) => {
                        let (ev, l) = batch_returns_with_style(&refs, &ppo, ro, lv, a, rng)?;
                        log.explained_variance = ev;
                        Some(l)
                    }
                };
                ppo_update(&mut p.ac, &mut p.ws, &p.ro, &ppo, rng, log)?;
                // As the local trainer: the normaliser holds still over the
                // batch and its update, and takes the batch in afterwards.
                observe_rollout(&mut p.ac, &p.ro);
                log.learning_rate = p.ac.actor_opt.lr();
                Ok(Trained {
                    amp: amp_log,
                    ..Trained::default()
                })
            }
            Trainer::Dagger(d) => {
                let width = batch[0].obs_dim as usize;
                let rows: Vec<f32> = batch.iter().flat_map(|c| c.obs.iter().copied()).collect();
                let dl = d.learn(&rows, width, rng)?;
                log.learning_rate = d.config.learning_rate;
                Ok(Trained {
                    distill: Some(dl),
                    ..Trained::default()
                })
            }
        }
    }

    /// Networks and optimiser states into `ck`.
    pub fn save(&self, ck: &mut Checkpoint) {
        match self {
            Trainer::Ppo(p) => {
                p.ac.save(ck);
                if let Some(a) = &p.amp {
                    a.disc.save(ck);
                }
            }
            Trainer::Dagger(d) => {
                d.student.save(ck);
                ck.set_metadata("learner.dagger_iteration", d.iteration.to_string());
            }
        }
    }

    /// Restores what [`save`](Self::save) wrote. A DAgger learner's
    /// aggregation buffer is not in the checkpoint: a resumed one starts
    /// it empty.
    pub fn load(&mut self, ck: &Checkpoint) -> Result<(), CheckpointError> {
        match self {
            Trainer::Ppo(p) => {
                p.ac.load(ck)?;
                match &mut p.amp {
                    Some(a) => a.disc.restore(ck),
                    None => Ok(()),
                }
            }
            Trainer::Dagger(d) => {
                d.student.load(ck)?;
                d.iteration = ck
                    .metadata("learner.dagger_iteration")
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(0);
                Ok(())
            }
        }
    }

    /// The networks of a checkpoint without their optimiser states (a
    /// packed model under `models/`): PPO's policy (and a discriminator
    /// if the checkpoint has one), the optimisers fresh.
    pub fn load_networks(&mut self, ck: &Checkpoint) -> Result<(), CheckpointError> {
        match self {
            Trainer::Ppo(p) => {
                p.ac.policy.load(ck)?;
                match &mut p.amp {
                    Some(a) if ck.names().any(|n| n.starts_with("adam.disc")) => a.disc.restore(ck),
                    _ => Ok(()),
                }
            }
            Trainer::Dagger(_) => self.load(ck),
        }
    }

    /// The current policy's deterministic actions over `episodes` episodes of `env`.
    pub fn evaluate(&self, env: &mut dyn Env, episodes: usize) -> EvalReport {
        match self {
            Trainer::Ppo(p) => evaluate(&p.ac.policy, env, episodes),
            Trainer::Dagger(d) => {
                let model = d.model();
                let width = env.obs_dim();
                let mut ws = Default::default();
                let mut act = |o: &[f32], a: &mut [f32]| model.act_encoded(&mut ws, o, width, a);
                evaluate_with(&mut act, env, episodes)
            }
        }
    }
}
