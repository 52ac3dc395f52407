//! # striker-tasks
//!
//! Environments and what acts in them, shared by the learner and the
//! actors (neither depends on the other):
//!
//! - [`Env`]: the multi-seat environment interface: seats with their own
//!   observation and action spaces ([`Seat`]), one [`Step`] per seat, a
//!   joint episode end. Every existing task has one seat; [`Duel`] has two.
//! - [`amp`]: the AMP discriminator's features of a robot state, from the
//!   arena or from clips replayed kinematically.
//! - [`boxing`]: the two-seat boxing bout over the arena (raw, latent,
//!   scripted or standing corners), per-seat reward terms and outcomes;
//!   [`bout`]: bouts played between two seat controllers, and their figures.
//! - [`latent`]: Stage II's latent motion space (encoder, decoder, prior), the
//!   [`latent::LatentPolicy`] seam and the teacher-labelled tracker.
//! - [`Controlled`]: seats driven elsewhere (a [`SeatController`]: a script,
//!   a [`FrozenPolicy`], the [`ClipReplayer`]), hidden from the learner.
//! - [`classic`]: Gymnasium's CartPole-v1 and Pendulum-v1, step for step.
//! - [`tracker`]: Stage I motion tracking on the G1 arena.
//! - [`registry`]: tasks by name, the versioned, hashed [`TaskSpec`] the
//!   learner publishes and actors build from, and the [`Task`] trait to add one.
//! - [`policy`]: the acting side of a policy (distribution, critic,
//!   normaliser) and its snapshots.
//! - [`rollout`]: lockstep env vectors, the rollout collector, chunks.
//!
//! ```
//! use striker_tasks::{Env, TaskRegistry};
//! use striker_sim::arena::EngineKind;
//! let registry = TaskRegistry::builtin();
//! let spec = registry.spec("cartpole", &toml::Table::new(), EngineKind::Rapier).unwrap();
//! let mut env = registry.build(&spec).unwrap().env(7, 0);
//! let mut obs = vec![0.0; env.obs_dim()];
//! env.reset(&mut obs);
//! let mut total = 0.0;
//! loop {
//!     let step = env.step_one(&[1.0], &mut obs); // always push right
//!     total += step.reward;
//!     if step.done() {
//!         assert!(step.terminated, "the pole falls long before the time limit");
//!         break;
//!     }
//! }
//! assert!(total >= 1.0 && total < 100.0);
//! ```

pub mod amp;
pub mod bout;
pub mod boxing;
pub mod circle;
pub mod classic;
mod duel;
mod env;
pub mod latent;
pub mod policy;
pub mod registry;
pub mod rollout;
mod seats;
pub mod tracker;

pub use circle::Circle;
pub use classic::{CartPole, Classic, Pendulum};
pub use duel::{CATCH_DISTANCE, DUEL_STEPS, Duel};
pub use env::{
    ActionSpace, Env, Outcome, Seat, StateError, Step, check_len, check_state, check_steps,
};
pub use registry::{EnvMaker, Task, TaskError, TaskRegistry, TaskSpec};
pub use seats::{
    ANKLE_GAIN, ClipReplayer, ConstantAction, Controlled, FrozenPolicy, OpponentPool, PoolOpponent,
    ScriptError, SeatController,
};
