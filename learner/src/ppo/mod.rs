//! Proximal policy optimisation (Schulman et al. 2017) as rsl_rl runs it
//! for G1 tracking, on the `striker-nn` networks.
//!
//! The acting side (distribution, policy, vector envs, the rollout
//! collector) is `striker-tasks`', shared with the actors; this module
//! trains.
//!
//! - [`PpoConfig`]: hyperparameters (rsl_rl's defaults).
//! - [`gae`]: advantages and returns, a pure function; [`compute_returns`]:
//!   GAE over a collected rollout.
//! - [`ActorCritic`]: the policy, its optimisers, checkpoints.
//! - [`Trainer`]: collect → returns → update, one [`IterationLog`] per iteration.
//! - [`bench_update`]: samples/s of [`ppo_update`] on synthetic data of a given shape.

mod bench;
mod config;
mod gae;
mod policy;
mod trainer;
mod update;

pub use bench::{UpdateBench, UpdateBenchConfig, bench_update};
pub use config::{PpoConfig, PpoConfigError, Schedule};
pub use gae::gae;
pub use policy::ActorCritic;
pub use trainer::{
    IterationLog, TrainError, Trainer, compute_returns, explained_variance, observe_rollout,
};
pub use update::ppo_update;
