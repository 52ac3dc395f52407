//! The learner service's settings ([`LearnerServiceConfig`]), the task
//! spec it trains ([`LearnerServiceConfig::spec`]) and PPO presets per
//! task ([`task_preset`]).

use crate::amp::AmpConfig;
use crate::classic::preset;
use crate::distill::{DistillConfig, DistillConfigError};
use crate::ppo::{PpoConfig, PpoConfigError};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use striker_sim::arena::EngineKind;
use striker_tasks::{Classic, TaskError, TaskRegistry, TaskSpec};

/// PPO settings known to solve the task `name` (`None`: no preset; the
/// `[ppo]` table applies as it is).
pub fn task_preset(name: &str) -> Option<PpoConfig> {
    match name {
        "cartpole" => Some(preset(Classic::CartPole)),
        "pendulum" => Some(preset(Classic::Pendulum)),
        // The tracker's settings of `striker train tracker` (see
        // config/default.toml [ppo]), one env thread per actor.
        // The warmup's (`[warmup.ppo]`).
        "boxing" => Some(crate::warmup::WarmupConfig::default().ppo),
        // The in-process test game's best responses (`striker train circle`).
        "circle" => Some(crate::nfsp::circle_ppo()),
        "tracker" => Some(PpoConfig {
            num_envs: 32,
            init_noise_std: 0.5,
            ..PpoConfig::default()
        }),
        _ => None,
    }
}

/// Everything the learner service needs; every field documents its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnerServiceConfig {
    /// PPO hyperparameters. `ppo.num_envs` is the number of environments
    /// (summed over actors) one update consumes, `ppo.steps_per_env` the
    /// chunk length `T` every chunk must have. Default: the CartPole preset
    /// ([`Classic::preset`]: 8 envs × 128 steps).
    pub ppo: PpoConfig,
    /// The task's name in the registry (`cartpole`, `pendulum`, `duel`,
    /// `tracker`). Default `cartpole`.
    pub task: String,
    /// The task's settings (for `tracker`: `motions`, `clip_seconds`,
    /// `tracker` = the `[tracker]` table); completed with defaults into
    /// the spec the learner publishes. Default empty.
    pub task_config: toml::Table,
    /// The physics engine of tasks that have one. Default `rapier`.
    pub engine: EngineKind,
    /// Chunks produced by a policy more than this many versions behind the
    /// current one are dropped (counted as `stale`). Default 2.
    pub max_policy_lag: u64,
    /// Decoded messages waiting for the training loop; when full, the ingest
    /// threads stop receiving and the transports push back on the actors.
    /// Default 64.
    pub queue_capacity: usize,
    /// Checkpoint after every this many updates (0: never). Default 10.
    pub checkpoint_every: u64,
    /// Stop after this many updates (0: no limit). Default 0.
    pub max_updates: u64,
    /// Stop once the mean return of the last 100 verified episodes
    /// reaches this (needs 100; returns the learner recomputed from the
    /// chunks' rewards and done flags, not what actors claim). Default none.
    pub target_return: Option<f64>,
    /// Seeds the networks' initialisation and the minibatch shuffles.
    /// Default 0.
    pub seed: u64,
    /// Where `checkpoints/latest.safetensors` and `updates.jsonl` go.
    /// Default `runs/learner`.
    pub run_dir: PathBuf,
    /// Continue from `run_dir/checkpoints/latest.safetensors`. Default false.
    pub resume: bool,
    /// Without `resume`: start the networks (and optimiser states, and a
    /// discriminator) from this checkpoint, at version 0, e.g. the warmup
    /// policy for self-play. Default none.
    pub init: Option<PathBuf>,
    /// After stopping, keep accounting arriving chunks for up to this many
    /// seconds, until every actor run's final heartbeat and chunks are in.
    /// Default 2.
    pub drain_s: f64,
    /// After the drain, evaluate the final policy's deterministic actions
    /// over this many fresh episodes ([`crate::ppo::evaluate`]; 0: skip).
    /// Default 100.
    pub eval_episodes: usize,
    /// A chunk whose seq is this many or more past its run's next expected
    /// seq (for a run not yet held: past 0) is rejected `out_of_window`,
    /// and a heartbeat whose `chunks_sent` is that far ahead is refused;
    /// a smaller jump counts the skipped seqs `lost`. Default 65536.
    pub seq_window: u64,
    /// Runs held per actor id: the current run and the most recent
    /// superseded ones (older ones are folded into the accounting's
    /// `retired` sums). At least 2. Default 4.
    pub max_runs_per_actor: usize,
    /// Actor ids held; a hello or chunk of a new actor id beyond this is
    /// refused (`table_full`) until idle runs expire. Default 1024.
    pub max_actors: usize,
    /// A run with no accepted message for this many seconds is let go
    /// (folded into `retired`; its waiting chunks rejected `expired`).
    /// Default 60.
    pub run_idle_s: f64,
    /// Environments one chunk may hold. With `ppo.steps_per_env` and the
    /// policy's widths it sets the decoder's limits (the largest chunk
    /// message the learner decodes). Default 256.
    pub max_chunk_envs: u32,
    /// Updates kept in memory for the report's `curve` (the last ones;
    /// every update is in `updates.jsonl`). Default 1000.
    pub curve_in_memory: usize,
    /// Online DAgger, for the task `distill` only (which it trains instead
    /// of PPO): the student's shape, λ_prior, buffer and steps;
    /// `distill.num_envs` / `distill.steps_per_env` are the batch and the
    /// chunk length `T` (`env_threads` is the actors' business). Default:
    /// the `[distill]` defaults.
    pub distill: DistillConfig,
    /// The AMP style reward `R = w_task · r + w_style · r_style` from a
    /// discriminator the learner trains on the chunks' extras (the AMP
    /// transitions the `boxing` task reports) against the built-in clips;
    /// none by default.
    pub amp: Option<AmpConfig>,
}

impl Default for LearnerServiceConfig {
    fn default() -> Self {
        LearnerServiceConfig {
            ppo: preset(Classic::CartPole),
            task: "cartpole".into(),
            task_config: toml::Table::new(),
            engine: EngineKind::Rapier,
            max_policy_lag: 2,
            queue_capacity: 64,
            checkpoint_every: 10,
            max_updates: 0,
            target_return: None,
            seed: 0,
            run_dir: PathBuf::from("runs/learner"),
            resume: false,
            init: None,
            drain_s: 2.0,
            eval_episodes: 100,
            seq_window: 1 << 16,
            max_runs_per_actor: 4,
            max_actors: 1024,
            run_idle_s: 60.0,
            max_chunk_envs: 256,
            curve_in_memory: 1000,
            distill: DistillConfig::default(),
            amp: None,
        }
    }
}

/// A learner setting out of range; names the key and the value.
#[derive(Debug, thiserror::Error)]
pub enum LearnerConfigError {
    #[error(transparent)]
    Ppo(#[from] PpoConfigError),
    #[error(transparent)]
    Distill(#[from] DistillConfigError),
    #[error("learner config: `amp`: {0}")]
    Amp(String),
    #[error("learner config: `task`: {0}")]
    Task(#[from] TaskError),
    #[error("learner config: `{key}` = {value}: {reason}")]
    Range {
        key: &'static str,
        value: String,
        reason: &'static str,
    },
}

impl LearnerServiceConfig {
    /// The full spec of the task to train, from `registry`.
    pub fn spec(&self, registry: &TaskRegistry) -> Result<TaskSpec, LearnerConfigError> {
        Ok(registry.spec(&self.task, &self.task_config, self.engine)?)
    }

    /// Checks ranges; run after parsing and overrides (the task's own
    /// settings are checked by [`spec`](Self::spec)).
    pub fn validate(&self) -> Result<(), LearnerConfigError> {
        self.ppo.validate()?;
        if self.is_distill() {
            self.distill.validate()?;
        }
        if self.queue_capacity == 0 {
            return Err(LearnerConfigError::Range {
                key: "queue_capacity",
                value: "0".into(),
                reason: "must be >= 1",
            });
        }
        if !(self.drain_s >= 0.0 && self.drain_s.is_finite()) {
            return Err(LearnerConfigError::Range {
                key: "drain_s",
                value: self.drain_s.to_string(),
                reason: "must be a finite number >= 0",
            });
        }
        let ranges: [(&'static str, u64, u64, &'static str); 4] = [
            ("seq_window", self.seq_window, 1, "must be >= 1"),
            (
                "max_runs_per_actor",
                self.max_runs_per_actor as u64,
                2,
                "must be >= 2 (the current run and one superseded)",
            ),
            ("max_actors", self.max_actors as u64, 1, "must be >= 1"),
            (
                "max_chunk_envs",
                self.max_chunk_envs as u64,
                1,
                "must be >= 1",
            ),
        ];
        for (key, value, min, reason) in ranges {
            if value < min {
                return Err(LearnerConfigError::Range {
                    key,
                    value: value.to_string(),
                    reason,
                });
            }
        }
        if !(self.run_idle_s > 0.0 && self.run_idle_s.is_finite()) {
            return Err(LearnerConfigError::Range {
                key: "run_idle_s",
                value: self.run_idle_s.to_string(),
                reason: "must be a finite number > 0",
            });
        }
        if self.target_return.is_some_and(|t| !t.is_finite()) {
            return Err(LearnerConfigError::Range {
                key: "target_return",
                value: format!("{:?}", self.target_return),
                reason: "must be finite",
            });
        }
        Ok(())
    }

    /// The task is `distill`: trained by online DAgger, not PPO.
    pub fn is_distill(&self) -> bool {
        self.task == "distill"
    }

    /// Steps per chunk `T` the learner takes.
    pub fn steps_per_env(&self) -> usize {
        if self.is_distill() {
            self.distill.steps_per_env
        } else {
            self.ppo.steps_per_env
        }
    }

    /// Environments (summed over chunks) one update takes.
    pub fn batch_envs(&self) -> usize {
        if self.is_distill() {
            self.distill.num_envs
        } else {
            self.ppo.num_envs
        }
    }

    /// `run_dir/checkpoints/latest.safetensors`.
    pub fn checkpoint_path(&self) -> PathBuf {
        self.run_dir.join("checkpoints").join("latest.safetensors")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_toml_and_validate() {
        let c = LearnerServiceConfig::default();
        let text = toml::to_string(&c).unwrap();
        let back: LearnerServiceConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, c);
        c.validate().unwrap();
        let spec = c.spec(&TaskRegistry::builtin()).unwrap();
        assert_eq!(
            (spec.name.as_str(), spec.engine.as_str()),
            ("cartpole", "none")
        );
        let partial: LearnerServiceConfig =
            toml::from_str("task = \"pendulum\"\ntarget_return = -200.0").unwrap();
        assert_eq!(partial.target_return, Some(-200.0));
        assert_eq!(partial.max_policy_lag, 2);
        let bad = LearnerServiceConfig {
            task: "chess".into(),
            ..c
        };
        let err = bad.spec(&TaskRegistry::builtin()).unwrap_err().to_string();
        assert!(err.contains("chess") && err.contains("tracker"), "{err}");
    }
}
