//! The learner service and the pieces the actor service shares with it.
//!
//! - [`LearnerCore`]: the learner as a pure state machine: offer chunks,
//!   hellos and heartbeats; [`LearnerCore::update`] when a batch is ready;
//!   every chunk applied or rejected with a counted [`RejectReason`]
//!   ([`Accounting`]); [`LearnerCore::save`] / [`LearnerCore::load`] resume
//!   bit-identically.
//! - [`run`]: the service around it: ingest threads per transport into a
//!   bounded queue, snapshots on the policy channel, checkpoints, logs and
//!   a [`StatusReport`].
//! - [`snapshot`]: `ActorCritic` ↔ `PolicySnapshot` ([`apply_snapshot`]).
//! - [`batch`]: chunks ↔ step-major rollouts, GAE exactly as the local trainer.
//! - [`RolloutWorker`]: an actor's deterministic part (envs, policy, seq).
//! - [`LearnerServiceConfig`], [`ServiceTask`], [`Shutdown`].

mod accounting;
pub mod batch;
mod checkpoint;
mod config;
mod core;
mod returns;
mod run;
mod shutdown;
pub mod snapshot;
mod status;
mod worker;

pub use accounting::{
    Accounting, ControlCounts, Counters, EpisodeCounts, Partial, RejectCounts, RejectReason,
    RunAccounting, RunState, RunTotals,
};
pub use checkpoint::ResumeError;
pub use config::{LearnerConfigError, LearnerServiceConfig, ServiceTask, UnknownTask};
pub use core::{
    Accepted, ControlReject, CoreError, EXPIRE_SWEEP_S, LagStats, LearnerCore, MAX_HELLO_STRING,
    RETIRED_LINES, Reject, UpdateReport,
};
pub use run::{LearnerReport, ServiceError, StopReason, run};
pub use shutdown::Shutdown;
pub use snapshot::{PolicyArch, SnapshotError, apply_snapshot, policy_from_snapshot, snapshot_of};
pub use status::{ActorStatus, Phase, StatusBoard, StatusReport};
pub use worker::{RolloutWorker, WorkerError};
