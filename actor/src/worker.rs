//! [`RolloutWorker`]: an actor's deterministic part, without threads or a
//! transport: `N` envs of a task, the latest policy, and the chunk
//! numbering of one run. The actor service (`striker-actor`) wraps it
//! with publishing, heartbeats and reconnects; tests drive it directly.
//!
//! Env `e` of actor `a` hosting `N` envs has the global index `a·N + e`
//! (its `env_ids` entry) and is seeded from `(seed, a·N + e)` by the
//! task's [`EnvMaker`]; actions are sampled from a ChaCha8 stream
//! seeded from `(seed, a)`. So an actor's trajectory is a function of its
//! seed, its id and the policy snapshots it is given, not of its run id.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use striker_proto::{PolicySnapshot, TrajectoryChunk};
use striker_tasks::latent::{
    LatentArch, LatentModel, LatentWorkspace, apply_latent_snapshot, is_latent,
    latent_from_snapshot,
};
use striker_tasks::policy::{
    Policy, PolicyArch, SnapshotError, apply_snapshot, policy_from_snapshot,
};
use striker_tasks::rollout::{Collector, Rollout, RolloutError, Segment, VecEnv, fill_chunk};
use striker_tasks::{ActionSpace, EnvMaker};

/// Why a worker cannot act.
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    #[error("actor {actor_id}: no policy snapshot yet")]
    NoPolicy { actor_id: u32 },
    #[error(transparent)]
    Snapshot(#[from] SnapshotError),
    #[error("actor {actor_id}: policy v{version} is for {what} {policy}, the envs have {envs}")]
    Mismatch {
        actor_id: u32,
        version: u64,
        what: &'static str,
        policy: String,
        envs: String,
    },
    #[error(transparent)]
    Env(#[from] RolloutError),
}

/// What the worker acts with: an actor-critic (PPO's snapshots) or a
/// latent model (a distillation learner's student, acting with its
/// encoder's mean latent, or with the observations' teacher labels while
/// the snapshot says `teacher_acting`).
// One per worker: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum Acting {
    Ppo(Policy, PolicyArch),
    Latent(Box<(LatentModel, LatentWorkspace)>, LatentArch),
}

impl Acting {
    fn steps_per_env(&self) -> usize {
        match self {
            Acting::Ppo(_, a) => a.steps_per_env,
            Acting::Latent(_, a) => a.steps_per_env,
        }
    }
}

/// One actor run's envs, policy and chunk counter.
pub struct RolloutWorker {
    pub actor_id: u32,
    pub run_id: u64,
    /// The seq of the next chunk.
    pub next_seq: u64,
    task_name: String,
    collector: Collector,
    policy: Option<(Acting, u64)>,
    ro: Rollout,
    seg: Segment,
    chunk: TrajectoryChunk,
    env_ids: Vec<u32>,
}

/// Mixes a seed with an actor id (splitmix64 of their combination).
fn mix(seed: u64, actor_id: u32) -> u64 {
    let mut z = seed ^ (actor_id as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl RolloutWorker {
    /// `envs` envs made by `task` stepped on `threads` threads.
    pub fn new(
        task: &dyn EnvMaker,
        task_name: &str,
        actor_id: u32,
        run_id: u64,
        envs: usize,
        threads: usize,
        seed: u64,
    ) -> Self {
        let first = actor_id as usize * envs;
        let env_ids: Vec<u32> = (first..first + envs).map(|i| i as u32).collect();
        let vec_env = VecEnv::new(
            env_ids
                .iter()
                .map(|&i| task.env(seed, i as usize))
                .collect(),
            threads,
        );
        RolloutWorker {
            actor_id,
            run_id,
            next_seq: 0,
            task_name: task_name.to_string(),
            collector: Collector::new(vec_env, ChaCha8Rng::seed_from_u64(mix(seed, actor_id))),
            policy: None,
            ro: Rollout::default(),
            seg: Segment::default(),
            chunk: TrajectoryChunk::default(),
            env_ids,
        }
    }

    /// The version of the policy in use (`None` before the first snapshot).
    pub fn policy_version(&self) -> Option<u64> {
        self.policy.as_ref().map(|p| p.1)
    }

    /// Environment steps so far.
    pub fn env_steps(&self) -> u64 {
        self.collector.env_steps
    }

    /// Envs hosted.
    pub fn num_envs(&self) -> usize {
        self.env_ids.len()
    }

    /// Switches to the snapshot's policy, after checking that it fits
    /// the envs (task, observation size, action space). On error the
    /// previous policy stays.
    pub fn set_policy(&mut self, snap: &PolicySnapshot) -> Result<(), WorkerError> {
        if is_latent(snap) {
            return self.set_latent(snap);
        }
        let arch = PolicyArch::from_snapshot(snap)?;
        let env = &self.collector.env;
        self.check_task(snap.version, &arch.task)?;
        if arch.obs_dim != env.obs_dim() {
            let (p, e) = (arch.obs_dim.to_string(), env.obs_dim().to_string());
            return Err(self.mismatch(snap.version, "obs_dim", p, e));
        }
        if &arch.action_space != env.action_space() {
            return Err(self.mismatch(
                snap.version,
                "action space",
                format!("{:?}", arch.action_space),
                format!("{:?}", env.action_space()),
            ));
        }
        if arch.extras_dim != env.seat().extras_dim {
            let (p, e) = (
                arch.extras_dim.to_string(),
                env.seat().extras_dim.to_string(),
            );
            return Err(self.mismatch(snap.version, "extras_dim", p, e));
        }
        match &mut self.policy {
            Some((Acting::Ppo(ac, old), version)) if *old == arch => {
                apply_snapshot(ac, snap)?;
                *version = snap.version;
            }
            _ => {
                let (ac, arch) = policy_from_snapshot(snap)?;
                self.policy = Some((Acting::Ppo(ac, arch), snap.version));
            }
        }
        Ok(())
    }

    /// [`set_policy`](Self::set_policy) for a latent model: it reads the
    /// leading `obs_dim` observations and writes every action.
    fn set_latent(&mut self, snap: &PolicySnapshot) -> Result<(), WorkerError> {
        let arch = LatentArch::from_snapshot(snap)?;
        let env = &self.collector.env;
        let m = &arch.manifest;
        // The student reads a leading part of the observation (the
        // teacher's policy observation; labels and privileged values follow).
        self.check_task(snap.version, &arch.task)?;
        if m.obs_dim > env.obs_dim() {
            let (p, e) = (format!("at least {}", m.obs_dim), env.obs_dim().to_string());
            return Err(self.mismatch(snap.version, "obs_dim", p, e));
        }
        let discrete = matches!(env.action_space(), ActionSpace::Discrete(_));
        if m.action_dim != env.action_width() || discrete {
            return Err(self.mismatch(
                snap.version,
                "action space",
                format!("{} continuous actions", m.action_dim),
                format!("{:?}", env.action_space()),
            ));
        }
        match &mut self.policy {
            Some((Acting::Latent(m, old), version)) if *old == arch => {
                apply_latent_snapshot(&mut m.0, snap)?;
                *version = snap.version;
            }
            _ => {
                let (model, arch) = latent_from_snapshot(snap)?;
                let acting = Acting::Latent(Box::new((model, LatentWorkspace::default())), arch);
                self.policy = Some((acting, snap.version));
            }
        }
        Ok(())
    }

    fn mismatch(
        &self,
        version: u64,
        what: &'static str,
        policy: String,
        envs: String,
    ) -> WorkerError {
        WorkerError::Mismatch {
            actor_id: self.actor_id,
            version,
            what,
            policy,
            envs,
        }
    }

    fn check_task(&self, version: u64, task: &str) -> Result<(), WorkerError> {
        if task != self.task_name {
            return Err(self.mismatch(version, "task", task.to_string(), self.task_name.clone()));
        }
        Ok(())
    }

    /// Steps every env `T` times (`T` from the snapshot) under the current
    /// policy and returns the chunk, numbered with the next seq.
    pub fn collect_chunk(&mut self) -> Result<&TrajectoryChunk, WorkerError> {
        let Some((acting, version)) = &mut self.policy else {
            return Err(WorkerError::NoPolicy {
                actor_id: self.actor_id,
            });
        };
        let steps = acting.steps_per_env();
        match acting {
            // γ only scales the bootstrap inside the collector's rollout;
            // the chunk carries the raw rewards and V(final) (the learner
            // applies γ).
            Acting::Ppo(ac, _) => {
                self.collector
                    .collect(ac, steps, 1.0, &mut self.ro, &mut self.seg)?;
            }
            Acting::Latent(m, arch) => {
                let (model, ws) = (&m.0, &mut m.1);
                let width = self.collector.env.obs_dim();
                let label_at = width - model.manifest.action_dim;
                let forced = arch.teacher_acting;
                let mut act = |obs: &[f32], a: &mut [f32]| {
                    if forced {
                        for (row, a) in obs.chunks(width).zip(a.chunks_mut(width - label_at)) {
                            a.copy_from_slice(&row[label_at..]);
                        }
                    } else {
                        model.act_encoded(ws, obs, width, a)
                    }
                };
                self.collector.collect_deterministic(
                    &mut act,
                    steps,
                    &mut self.ro,
                    &mut self.seg,
                )?;
            }
        }
        let n = self.env_ids.len();
        fill_chunk(&self.ro, &self.seg, 0..n, &mut self.chunk);
        let c = &mut self.chunk;
        c.env_ids.clone_from(&self.env_ids);
        c.actor_id = self.actor_id;
        c.run_id = self.run_id;
        c.seq = self.next_seq;
        c.policy_version = *version;
        self.next_seq += 1;
        Ok(&self.chunk)
    }

    /// The last collected chunk.
    pub fn last_chunk(&self) -> &TrajectoryChunk {
        &self.chunk
    }
}
