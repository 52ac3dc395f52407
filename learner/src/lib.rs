//! # striker-learner
//!
//! The training side of Striker. Environments, policy inference and
//! rollout collection are `striker-tasks`', shared with the actors; this
//! crate trains on what they produce.
//!
//! - [`ppo`]: PPO (GAE, the update, the local trainer, [`ppo::ActorCritic`]).
//! - [`classic`]: PPO presets and runs on CartPole-v1 and Pendulum-v1.
//! - [`tracker`]: the Stage I training job (`striker train tracker`):
//!   progress, evaluations, checkpoints, curves, replays.
//! - [`distill`]: Stage II, DAgger of the tracker into the latent model
//!   (`striker train distill`).
//! - [`amp`]: the AMP discriminator (LSGAN targets, gradient penalty) and
//!   its style reward (Stage IIIa).
//! - [`warmup`]: Stage IIIa, the warmup against the standing opponent
//!   (`striker train warmup`), four variants.
//! - [`nfsp`]: Stage IIIb's self-play loops (NFSP with a PPO best
//!   response, naive self-play) on the test game with a known answer.
//! - [`service`]: the distributed learner ([`service::LearnerCore`],
//!   [`service::run`]).
//!
//! ```
//! use striker_learner::classic::{preset, train_classic};
//! use striker_tasks::Classic;
//! let (report, _) = train_classic(Classic::CartPole, preset(Classic::CartPole), 2048, 1, |_| {})
//!     .unwrap();
//! assert_eq!(report.env_steps, 2048);
//! assert!(report.eval.mean_return.is_finite());
//! ```

pub mod amp;
pub mod classic;
pub mod distill;
pub mod nfsp;
pub mod plot;
pub mod ppo;
pub mod service;
pub mod tracker;
pub mod warmup;
