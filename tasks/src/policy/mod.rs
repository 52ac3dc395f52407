//! The acting side of a policy, shared by the learner (which trains it),
//! the actors (which run its snapshots) and frozen seats.
//!
//! - [`Actor`]: the action distribution over an MLP's outputs, a diagonal
//!   Gaussian (continuous) or a categorical (discrete), with the
//!   log-probability, entropy and KL terms PPO differentiates.
//! - [`Policy`]: actor, critic `V(s)` and observation normaliser;
//!   [`NetSpec`] its shape.
//! - [`snapshot`]: [`Policy`] ↔ [`PolicySnapshot`](striker_proto::PolicySnapshot),
//!   what the learner broadcasts; [`PolicyArch`] the shape a snapshot names.
//! - [`evaluate`]: mean return of the deterministic policy over episodes.

mod distribution;
mod eval;
mod net;
pub mod snapshot;

pub use distribution::{Actor, ActorWorkspace, gather};
pub use eval::{EvalReport, evaluate, evaluate_with};
pub use net::{AcWorkspace, NetSpec, Policy};
pub use snapshot::{
    PolicyArch, SnapshotError, TASK_SPEC_KEY, apply_snapshot, meta, policy_from_snapshot,
    snapshot_of, snapshot_task,
};
