//! Environments for on-policy RL on flat `f32` vectors.
//!
//! Every environment implements [`Env`]: `reset` writes the first
//! observation (`obs: [obs_dim] f32`), `step` takes one action
//! (`[1] f32` holding the index for [`ActionSpace::Discrete`], `[n] f32`
//! for [`ActionSpace::Box`]) and writes the next observation. Episodes end
//! the Gymnasium way: [`Step::terminated`] when the task itself ends (the
//! value of the next state is zero), [`Step::truncated`] when the time
//! limit cuts it (the learner must bootstrap from the next state).
//!
//! The classic-control environments reproduce Gymnasium 1.x step for step
//! (state in `f64`, the same operation order); `learner/tests/gym_crosscheck.rs`
//! checks 1,000 steps of each against Gymnasium itself.
//!
//! | env | Gymnasium id | obs | action | time limit |
//! |---|---|---|---|---|
//! | [`CartPole`] | `CartPole-v1` | `[x, ẋ, θ, θ̇]` | `Discrete(2)` | 500 |
//! | [`Pendulum`] | `Pendulum-v1` | `[cos θ, sin θ, θ̇]` | `Box([-2], [2])` | 200 |

mod cartpole;
mod env;
mod pendulum;

pub use cartpole::CartPole;
pub(crate) use env::check_len;
pub use env::{ActionSpace, Env, StateError, Step};
pub use pendulum::Pendulum;
