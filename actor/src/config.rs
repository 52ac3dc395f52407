//! [`ActorConfig`]: one actor process's settings.

use serde::{Deserialize, Serialize};
use striker_sim::arena::EngineKind;
use striker_tasks::{TaskError, TaskRegistry, TaskSpec};

/// Everything an actor needs; every field documents its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActorConfig {
    /// This actor's stable id (its transport keys; env ids
    /// `actor_id·envs ..`). Default 0.
    pub actor_id: u32,
    /// Environments hosted. Default 4.
    pub envs: usize,
    /// Threads stepping them (1 = inline). Default 1.
    pub threads: usize,
    /// The task to insist on (`cartpole`, `pendulum`, `tracker`, ...), with
    /// `task_config` and `engine`: its spec's hash must equal the spec the
    /// learner publishes, or the actor refuses to run. Empty: build the
    /// learner's spec as published. Default empty.
    pub task: String,
    /// The insisted task's settings (see the learner's `task_config`).
    /// Default empty.
    pub task_config: toml::Table,
    /// The insisted task's physics engine. Default `rapier`.
    pub engine: EngineKind,
    /// Seeds the envs and the action sampling (with the actor id). Default 0.
    pub seed: u64,
    /// Heartbeat period, ms. Before the first snapshot the Hello is
    /// repeated at this period too. Default 1000.
    pub heartbeat_ms: u64,
    /// Pause between attempts to reopen a failed transport, ms. Default 200.
    pub reconnect_backoff_ms: u64,
    /// How long the final heartbeat may wait for room, ms. Default 2000.
    pub final_heartbeat_ms: u64,
    /// Pacing: an actor publishes one chunk per policy snapshot it
    /// receives, plus this many ahead (collected with the policy it has
    /// while the learner updates). 1 keeps the learner busy with lag-1
    /// data and no chunk wasted when actors are faster than the learner;
    /// 0 is lock-step (lag 0). Default 1.
    pub chunks_ahead: u64,
    /// The longest wait for a newer snapshot when the actor has used its
    /// chunks, ms; then it goes on with the policy it has (a learner that
    /// lost chunks must not stall it). Default 2000.
    pub policy_wait_ms: u64,
    /// Stop after this many chunks (0: until shutdown). Default 0.
    pub max_chunks: u64,
}

impl Default for ActorConfig {
    fn default() -> Self {
        ActorConfig {
            actor_id: 0,
            envs: 4,
            threads: 1,
            task: String::new(),
            task_config: toml::Table::new(),
            engine: EngineKind::Rapier,
            seed: 0,
            heartbeat_ms: 1000,
            reconnect_backoff_ms: 200,
            final_heartbeat_ms: 2000,
            chunks_ahead: 1,
            policy_wait_ms: 2000,
            max_chunks: 0,
        }
    }
}

/// An actor setting out of range; names the key and the value.
#[derive(Debug, thiserror::Error)]
pub enum ActorConfigError {
    #[error("actor config: `task`: {0}")]
    Task(#[from] TaskError),
    #[error("actor config: `{key}` = {value}: must be >= 1")]
    Zero { key: &'static str, value: u64 },
}

impl ActorConfig {
    /// Checks ranges and the insisted task; run after parsing and
    /// overrides. Returns the insisted task's spec, if any.
    pub fn validate(&self, registry: &TaskRegistry) -> Result<Option<TaskSpec>, ActorConfigError> {
        let spec = match self.task.as_str() {
            "" => None,
            name => Some(registry.spec(name, &self.task_config, self.engine)?),
        };
        for (key, value) in [
            ("envs", self.envs as u64),
            ("threads", self.threads as u64),
            ("heartbeat_ms", self.heartbeat_ms),
        ] {
            if value == 0 {
                return Err(ActorConfigError::Zero { key, value });
            }
        }
        Ok(spec)
    }
}
