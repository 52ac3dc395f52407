//! Gymnasium's classic-control environments, one seat each.
//!
//! Every environment implements [`Env`](crate::Env): `reset` writes the first
//! observation (`obs: [obs_dim] f32`), `step` takes one action
//! (`[1] f32` holding the index for [`ActionSpace::Discrete`](crate::ActionSpace::Discrete), `[n] f32`
//! for [`ActionSpace::Box`](crate::ActionSpace::Box)) and writes the next observation. Episodes end
//! the Gymnasium way: [`Step::terminated`](crate::Step::terminated) when the task itself ends (the
//! value of the next state is zero), [`Step::truncated`](crate::Step::truncated) when the time
//! limit cuts it (the learner must bootstrap from the next state).
//!
//! The classic-control environments reproduce Gymnasium 1.x step for step
//! (state in `f64`, the same operation order); `tasks/tests/gym_crosscheck.rs`
//! checks 1,000 steps of each against Gymnasium itself.
//!
//! | env | Gymnasium id | obs | action | time limit |
//! |---|---|---|---|---|
//! | [`CartPole`] | `CartPole-v1` | `[x, ẋ, θ, θ̇]` | `Discrete(2)` | 500 |
//! | [`Pendulum`] | `Pendulum-v1` | `[cos θ, sin θ, θ̇]` | `Box([-2], [2])` | 200 |

mod cartpole;
mod pendulum;

pub use cartpole::CartPole;
pub use pendulum::Pendulum;

use crate::env::Env;
use serde::{Deserialize, Serialize};

/// A classic-control task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Classic {
    CartPole,
    Pendulum,
}

impl Classic {
    /// `cartpole` or `pendulum`.
    pub fn name(self) -> &'static str {
        match self {
            Classic::CartPole => "cartpole",
            Classic::Pendulum => "pendulum",
        }
    }

    /// The environment for env index `i` of a run seeded `seed`.
    pub fn env(self, seed: u64, i: usize) -> Box<dyn Env> {
        let s = crate::registry::env_seed(seed, i);
        match self {
            Classic::CartPole => Box::new(CartPole::new(s)),
            Classic::Pendulum => Box::new(Pendulum::new(s)),
        }
    }
}
