//! # striker-learner
//!
//! The reinforcement-learning side of Striker. For now it holds the
//! environments that on-policy training is checked against before it meets
//! the humanoid arena.
//!
//! - [`envs`]: the [`envs::Env`] trait (flat `f32` observations and
//!   actions, Gymnasium's terminated/truncated split) and two classic-control
//!   environments that reproduce Gymnasium step for step:
//!   [`envs::CartPole`] (CartPole-v1) and [`envs::Pendulum`] (Pendulum-v1).
//! - [`ppo`]: PPO (collector, GAE, update, the local trainer).
//! - [`service`]: the distributed learner ([`service::LearnerCore`],
//!   [`service::run`]) and the actor's deterministic part
//!   ([`service::RolloutWorker`]).
//! - [`tasks`]: environments on the G1 arena; [`tasks::tracker::TrackerEnv`]
//!   tracks motion clips with reference state initialisation (Stage I).
//!
//! ```
//! use striker_learner::envs::{CartPole, Env};
//! let mut env = CartPole::new(7);
//! let mut obs = vec![0.0; env.obs_dim()];
//! env.reset(&mut obs);
//! let mut total = 0.0;
//! loop {
//!     let step = env.step(&[1.0], &mut obs); // always push right
//!     total += step.reward;
//!     if step.done() {
//!         assert!(step.terminated, "the pole falls long before the time limit");
//!         break;
//!     }
//! }
//! assert!(total >= 1.0 && total < 100.0);
//! ```

pub mod classic;
pub mod envs;
pub mod plot;
pub mod ppo;
pub mod service;
pub mod tasks;
