//! The message types: plain data, separate from their byte layout
//! ([`crate::codec`]). Every encoded message starts with the same
//! [`crate::codec::MessageHeader`], which carries [`SCHEMA_VERSION`] and the
//! [`MessageKind`].
//!
//! Who sends what to whom:
//!
//! | message | sender → receiver | key (Zenoh) / service (iceoryx2) |
//! |---|---|---|
//! | [`TrajectoryChunk`] | actor → learner | `striker/traj/<actor_id>` |
//! | [`PolicySnapshot`] | learner → actors | `striker/policy` (latest value) |
//! | [`Hello`] | actor → learner, once per run | `striker/control/<actor_id>` |
//! | [`Heartbeat`] | actor → learner, every second | `striker/control/<actor_id>` |
//! | [`MatchResult`] | actor → league server | `striker/league/match` (a query, acknowledged) |
//! | [`ReservoirSamples`] | actor → league server | `striker/league/reservoir` (a query, acknowledged) |

/// Version of the byte layout. A decoder refuses any other version.
pub const SCHEMA_VERSION: u16 = 3;

/// What a message is; the `kind` field of every header.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u16)]
pub enum MessageKind {
    TrajectoryChunk = 1,
    PolicySnapshot = 2,
    Hello = 3,
    Heartbeat = 4,
    /// The league: one episode's outcome between a learning seat and a
    /// league opponent.
    MatchResult = 16,
    /// The league: best-response samples for an agent's NFSP reservoir.
    ReservoirSamples = 17,
}

impl MessageKind {
    pub fn from_u16(v: u16) -> Option<Self> {
        Some(match v {
            1 => MessageKind::TrajectoryChunk,
            2 => MessageKind::PolicySnapshot,
            3 => MessageKind::Hello,
            4 => MessageKind::Heartbeat,
            16 => MessageKind::MatchResult,
            17 => MessageKind::ReservoirSamples,
            _ => return None,
        })
    }
}

/// `T` steps of `N` environments collected by one actor under one policy
/// version. All per-sample arrays are step-major: sample `t·N + e` is step
/// `t` of the chunk's `e`-th environment (`env_ids[e]`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrajectoryChunk {
    /// The actor process's stable id (the `<actor_id>` of its keys).
    pub actor_id: u32,
    /// Random per process start: data of an earlier run of the same actor
    /// is recognised (and dropped) after a crash.
    pub run_id: u64,
    /// Chunk number within the run, from 0, no gaps.
    pub seq: u64,
    /// The [`PolicySnapshot::version`] that produced the actions.
    pub policy_version: u64,
    /// Steps per environment `T`.
    pub steps: u32,
    /// Global ids of the `N` environments, `[N]`.
    pub env_ids: Vec<u32>,
    pub obs_dim: u32,
    /// Floats per action (1 for a discrete choice stored as its index).
    pub action_dim: u32,
    /// Floats of distribution parameters per sample (Gaussian mean or
    /// categorical logits), for the learner's KL.
    pub dist_dim: u32,
    /// Raw observations `[T·N, obs_dim]`.
    pub obs: Vec<f32>,
    /// Actions as sampled `[T·N, action_dim]`.
    pub actions: Vec<f32>,
    /// Behaviour distribution parameters `[T·N, dist_dim]`.
    pub dist: Vec<f32>,
    /// Gaussian log-std of the behaviour policy `[action_dim]` (empty for
    /// a categorical policy).
    pub log_std: Vec<f32>,
    /// Log-probabilities of the actions `[T·N]`.
    pub log_probs: Vec<f32>,
    /// Critic values `V(s_t)` `[T·N]`.
    pub values: Vec<f32>,
    /// Rewards `[T·N]`.
    pub rewards: Vec<f32>,
    /// `V(final observation)` on truncated steps, 0 elsewhere `[T·N]`.
    pub truncation_values: Vec<f32>,
    /// Floats of extras per sample (0: none).
    pub extras_dim: u32,
    /// Per-sample values of the transition that the learner uses besides
    /// the observation (the task's, e.g. AMP features of `(s_t, s_t+1)`)
    /// `[T·N, extras_dim]`.
    pub extras: Vec<f32>,
    /// The episode ended by a terminal state after this step `[T·N]`.
    pub terminated: Vec<bool>,
    /// The episode was cut by a time limit after this step `[T·N]`.
    pub truncated: Vec<bool>,
    /// `V(s_T)` of the observation after the last step `[N]`.
    pub last_values: Vec<f32>,
    /// Episodes that ended in this chunk: (undiscounted return, length).
    pub episodes: Vec<(f32, u32)>,
}

impl TrajectoryChunk {
    /// Number of environments `N`.
    pub fn num_envs(&self) -> usize {
        self.env_ids.len()
    }
    /// Samples `T·N`.
    pub fn samples(&self) -> usize {
        self.steps as usize * self.env_ids.len()
    }
}

/// One named tensor of a snapshot: `numel(shape)` floats of
/// [`PolicySnapshot::weights`] from `offset`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TensorEntry {
    pub name: String,
    pub shape: Vec<u32>,
    pub offset: u64,
}

/// The learner's current policy, broadcast after every update.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolicySnapshot {
    /// Increases by one per update; 0 is the initial policy.
    pub version: u64,
    /// The learner run that made it (random per learner start; a resumed
    /// learner keeps its checkpoint's id).
    pub learner_run_id: u64,
    /// Free-form `key=value` facts about the policy (architecture, task).
    pub metadata: Vec<(String, String)>,
    /// Where each tensor lies in `weights`.
    pub manifest: Vec<TensorEntry>,
    /// All tensors back to back.
    pub weights: Vec<f32>,
}

/// What an actor process can do; sent once per run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hello {
    pub actor_id: u32,
    pub run_id: u64,
    /// Environments hosted and the threads stepping them.
    pub envs: u32,
    pub threads: u32,
    /// The task, e.g. `cartpole`.
    pub task: String,
    /// The hash of the full task spec the actor built its environments
    /// from (name, version, engine, config; `striker_tasks::TaskSpec::hash`):
    /// the learner refuses a run whose hash is not its own.
    pub task_hash: u64,
    pub hostname: String,
    /// The binary's version.
    pub software: String,
}

/// Liveness and load; an actor sends one every heartbeat period.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Heartbeat {
    pub actor_id: u32,
    pub run_id: u64,
    /// Chunks published so far in this run (the learner's accounting).
    pub chunks_sent: u64,
    /// Environment steps so far in this run.
    pub env_steps: u64,
    /// The policy version the actor is running.
    pub policy_version: u64,
    /// Environment steps per second over the last period.
    pub steps_per_s: f32,
    /// Resident memory of the actor process, bytes.
    pub rss_bytes: u64,
    /// The actor is shutting down; no more chunks follow.
    pub last: bool,
}

/// Episodes between a learning seat and the opponent the league assigned
/// it, as the actor saw them end: one, or several in a row against the
/// same opponent under the same learner version (the actor aggregates
/// between chunks, so a one-step game does not send a message a step).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MatchResult {
    pub actor_id: u32,
    pub run_id: u64,
    /// Per actor run, from 1, no gaps: the league stores each once.
    pub seq: u64,
    /// The learning agent.
    pub agent: String,
    /// The learner's policy version that played the learning seat.
    pub learner_version: u64,
    /// The learning seat (0 red, 1 blue).
    pub learner_seat: u32,
    /// The opponent's population id.
    pub opponent: String,
    /// Episodes aggregated, at least 1.
    pub episodes: u32,
    /// The learning seat's mean score over them, in `[0, 1]` (1 win, ½
    /// draw, 0 loss).
    pub score: f32,
    /// Control steps they lasted, in all.
    pub steps: u32,
    /// The task's figures summed over them: name, then (learning seat,
    /// opponent).
    pub figures: Vec<(String, [f32; 2])>,
}

/// A batch of an agent's best-response samples for its NFSP reservoir:
/// `n` (observation, action) pairs, row-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReservoirSamples {
    pub actor_id: u32,
    pub run_id: u64,
    /// Per actor run, from 1, no gaps: the league stores each once.
    pub seq: u64,
    pub agent: String,
    /// The policy version that acted.
    pub policy_version: u64,
    pub obs_dim: u32,
    pub action_dim: u32,
    /// `[n, obs_dim]`.
    pub obs: Vec<f32>,
    /// `[n, action_dim]`.
    pub actions: Vec<f32>,
}

impl ReservoirSamples {
    /// Samples `n`.
    pub fn len(&self) -> usize {
        self.obs.len() / (self.obs_dim.max(1) as usize)
    }
    pub fn is_empty(&self) -> bool {
        self.obs.is_empty()
    }
}
