//! The learner service.
//!
//! - [`LearnerCore`]: the learner as a pure state machine: offer chunks,
//!   hellos and heartbeats; [`LearnerCore::update`] when a batch is ready;
//!   every chunk applied or rejected with a counted [`RejectReason`]
//!   ([`Accounting`]); [`LearnerCore::save`] / [`LearnerCore::load`] resume
//!   bit-identically.
//! - [`run`]: the service around it: ingest threads per transport into a
//!   bounded queue, snapshots on the policy channel, checkpoints, logs and
//!   a [`StatusReport`].
//! - [`batch`]: chunks → step-major rollouts, GAE exactly as the local trainer.
//! - [`Trainer`]: PPO, or online DAgger for the `distill` task (the
//!   actors run the teacher; labels ride in the chunks).
//! - [`LearnerServiceConfig`] (the task as a spec of the `striker-tasks`
//!   registry), [`task_preset`].

mod accounting;
pub mod batch;
mod checkpoint;
mod config;
mod core;
mod returns;
mod run;
mod status;
mod trainer;

pub use accounting::{
    Accounting, ControlCounts, Counters, EpisodeCounts, Partial, RejectCounts, RejectReason,
    RunAccounting, RunState, RunTotals,
};
pub use checkpoint::ResumeError;
pub use config::{LearnerConfigError, LearnerServiceConfig, task_preset};
pub use core::{
    Accepted, ControlReject, CoreError, EXPIRE_SWEEP_S, LagStats, LearnerCore, MAX_HELLO_STRING,
    RETIRED_LINES, Reject, UpdateReport,
};
pub use run::{LearnerReport, ServiceError, StopReason, run};
pub use status::{ActorStatus, Phase, StatusBoard, StatusReport};
pub use trainer::{PpoTrainer, Trainer};
