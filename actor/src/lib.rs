//! # striker-actor
//!
//! The actor service: hosts `N` environments of a task (stepped on
//! threads), acts with the newest policy snapshot the learner published,
//! and streams `T`-step [`TrajectoryChunk`](striker_proto::TrajectoryChunk)s
//! to the learner over any [`Transport`](striker_proto::transport::Transport),
//! with heartbeats, backpressure retries and reconnects.
//!
//! - [`ActorConfig`]: actor id, envs, threads, task, seed, heartbeat period.
//! - [`run`]: the loop, until a [`Shutdown`](striker_proto::Shutdown);
//!   returns an [`ActorReport`].
//! - [`RolloutWorker`]: the deterministic part (envs, sampling, chunk numbering).
//! - [`LeagueLink`]: for tasks whose opponents a league server assigns
//!   (self-play): the opponent mixture, the best response's samples for
//!   NFSP's reservoir and every episode's result ([`run_with_league`]).
//!
//! The actor builds its environments from the task spec the learner
//! publishes with its policy (`striker_tasks::registry`): it needs no task
//! settings of its own. Given some (`ActorConfig::task`), it refuses a
//! learner whose spec differs.
//!
//! Crash-only: an actor keeps no state on disk; every start draws a new
//! random run id from OS entropy, and the learner drops what an earlier
//! run of the same actor id left behind (SEED RL). The deterministic part
//! (envs, sampling, chunk numbering) is [`RolloutWorker`]: for a given
//! seed, actor id and sequence of snapshots the chunks are the same.
//!
//! ```no_run
//! use std::sync::Arc;
//! use striker_actor::{ActorConfig, run};
//! use striker_proto::Shutdown;
//! use striker_proto::transport::{InProcConfig, InProcTransport};
//!
//! let transport = Arc::new(InProcTransport::new(InProcConfig::default()).unwrap());
//! let shutdown = Shutdown::new();
//! // (a learner on the same transport publishes the policy)
//! let report = run(ActorConfig { actor_id: 3, envs: 4, ..ActorConfig::default() },
//!                  transport, &shutdown).unwrap();
//! println!("sent {} chunks", report.chunks_sent);
//! ```

mod config;
pub mod league;
mod run;
mod worker;

pub use config::{ActorConfig, ActorConfigError};
pub use league::LeagueLink;
pub use run::{ActorError, ActorReport, ActorStop, rss_bytes, run, run_with_league};
pub use worker::{RolloutWorker, WorkerError};
