//! Proximal policy optimisation (Schulman et al. 2017) as rsl_rl runs it
//! for G1 tracking, on the `striker-nn` networks.
//!
//! - [`PpoConfig`]: hyperparameters (rsl_rl's defaults).
//! - [`gae`]: advantages and returns, a pure function.
//! - [`Actor`]: Gaussian (continuous) or categorical (discrete) policy.
//! - [`ActorCritic`]: actor, critic, observation normaliser, optimisers, checkpoints.
//! - [`VecEnv`]: lockstep environments on threads with auto-reset.
//! - [`Collector`]: steps a [`VecEnv`] under a policy into a [`Rollout`] and a
//!   [`Segment`] (what a trajectory chunk carries); [`compute_returns`]: GAE over it.
//! - [`Trainer`]: collect → returns → update, one [`IterationLog`] per iteration.
//! - [`evaluate`]: mean return of a deterministic policy over episodes.
//! - [`bench_update`]: samples/s of [`ppo_update`] on synthetic data of a given shape.

mod actor;
mod bench;
mod collector;
mod config;
mod eval;
mod gae;
mod policy;
mod rollout;
mod trainer;
mod update;
mod vec_env;

pub use actor::{Actor, ActorWorkspace};
pub use bench::{UpdateBench, UpdateBenchConfig, bench_update};
pub use collector::{
    Collector, RECENT_EPISODES, Segment, compute_returns, push_recent, recent_means,
};
pub use config::{PpoConfig, PpoConfigError, Schedule};
pub use eval::{EvalReport, evaluate};
pub use gae::gae;
pub use policy::{AcWorkspace, ActorCritic};
pub use rollout::Rollout;
pub use trainer::{IterationLog, TrainError, Trainer, explained_variance, observe_rollout};
pub use update::ppo_update;
pub use vec_env::{Episode, VecEnv, VecStep};
