//! Acting in environments: lockstep vectors of them, rollout buffers, the
//! collector shared by the learner's local trainer and the actors, and
//! chunks cut from its output.
//!
//! - [`VecEnv`]: envs stepped in lockstep on threads, one lane per seat,
//!   automatic resets, episode bookkeeping.
//! - [`Collector`]: steps a [`VecEnv`] under a [`Policy`](crate::policy::Policy)
//!   into a [`Rollout`] and a [`Segment`] (what a trajectory chunk carries).
//! - [`fill_chunk`] / [`chunk_from_rollout`]: lanes of a rollout as a
//!   [`TrajectoryChunk`](striker_proto::TrajectoryChunk).

mod buffer;
mod chunk;
mod collector;
mod vec_env;

pub use buffer::Rollout;
pub use chunk::{chunk_from_rollout, fill_chunk};
pub use collector::{
    CollectStats, Collector, RECENT_EPISODES, RolloutError, Segment, push_recent, recent_means,
};
pub use vec_env::{Episode, VecEnv, VecStep};
