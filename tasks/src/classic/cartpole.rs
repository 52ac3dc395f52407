//! CartPole-v1, as Gymnasium 1.x defines it
//! (`gymnasium/envs/classic_control/cartpole.py` under `TimeLimit(500)`).
//!
//! State `s = [x, ẋ, θ, θ̇]` in `f64`; the observation is `s` cast to `f32`.
//! A push of `F = ±10 N` (action 1: right, 0: left) drives, with
//! `M = m_c + m_p`, half-length `l`:
//!
//! ```text
//! temp = (F + m_p l θ̇² sin θ) / M
//! θ̈    = (g sin θ − cos θ · temp) / (l (4/3 − m_p cos² θ / M))
//! ẍ    = temp − m_p l θ̈ cos θ / M
//! ```
//!
//! integrated by explicit Euler with `τ = 0.02 s`: positions advance with
//! the old velocities, velocities with the accelerations. The episode
//! terminates when `|x| > 2.4` or `|θ| > 12°`; it is truncated after 500
//! steps. The reward is 1 for every step including the terminating one;
//! stepping on after termination gives 0, as Gymnasium does (it calls that
//! undefined behaviour and so should callers). Start state: each component
//! uniform in `[−0.05, 0.05)`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::env::{ActionSpace, Env, Seat, StateError, Step, check_len, check_state, check_steps};
use std::sync::LazyLock;

/// The one seat: the agent.
static SEATS: LazyLock<[Seat; 1]> =
    LazyLock::new(|| [Seat::new("agent", 4, ActionSpace::Discrete(2))]);

const NAME: &str = "CartPole";
const STATE_NAMES: [&str; 4] = ["x", "x_dot", "theta", "theta_dot"];

/// Gymnasium's CartPole-v1: balance a pole on a cart pushed left or right.
///
/// `obs: [4] f32 = [x, ẋ, θ, θ̇]`, action `Discrete(2)` (`[0.0]` pushes
/// left, `[1.0]` right).
#[derive(Debug, Clone)]
pub struct CartPole {
    /// `[x, ẋ, θ, θ̇]` in m, m/s, rad, rad/s.
    state: [f64; 4],
    rng: ChaCha8Rng,
    /// Steps since the episode started (Gymnasium's `TimeLimit._elapsed_steps`).
    elapsed: u32,
    /// Steps taken after the first terminating one (Gymnasium's
    /// `steps_beyond_terminated`).
    steps_beyond_terminated: Option<u32>,
    started: bool,
}

impl CartPole {
    /// Gravity, m/s².
    pub const GRAVITY: f64 = 9.8;
    /// Mass of the cart, kg.
    pub const MASS_CART: f64 = 1.0;
    /// Mass of the pole, kg.
    pub const MASS_POLE: f64 = 0.1;
    /// Half the pole's length, m.
    pub const LENGTH: f64 = 0.5;
    /// Magnitude of the push, N.
    pub const FORCE_MAG: f64 = 10.0;
    /// Time step, s.
    pub const TAU: f64 = 0.02;
    /// The episode terminates when `|θ|` exceeds this: 12°, in rad.
    pub const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
    /// The episode terminates when `|x|` exceeds this, m.
    pub const X_THRESHOLD: f64 = 2.4;
    /// Half-width of the uniform start-state box.
    pub const RESET_BOUND: f64 = 0.05;
    /// Gymnasium's registered time limit for CartPole-v1.
    pub const MAX_EPISODE_STEPS: u32 = 500;

    const TOTAL_MASS: f64 = Self::MASS_POLE + Self::MASS_CART;
    const POLEMASS_LENGTH: f64 = Self::MASS_POLE * Self::LENGTH;

    /// A CartPole whose episodes are drawn from `seed`. Call
    /// [`Env::reset`] (or [`CartPole::set_state`]) before stepping.
    pub fn new(seed: u64) -> Self {
        Self {
            state: [0.0; 4],
            rng: ChaCha8Rng::seed_from_u64(seed),
            elapsed: 0,
            steps_beyond_terminated: None,
            started: false,
        }
    }

    /// The exact internal state `[x, ẋ, θ, θ̇]`.
    pub fn state(&self) -> [f64; 4] {
        self.state
    }

    /// Starts a new episode from `state` (`[x, ẋ, θ, θ̇]`), as `reset` does
    /// but without drawing from the RNG: the time limit and the
    /// termination bookkeeping start over.
    pub fn set_state(&mut self, state: &[f64]) -> Result<(), StateError> {
        check_state(NAME, &STATE_NAMES, state)?;
        self.state.copy_from_slice(state);
        self.begin_episode();
        Ok(())
    }

    /// Steps taken in the current episode.
    pub fn elapsed_steps(&self) -> u32 {
        self.elapsed
    }

    /// Writes the observation of the current state.
    ///
    /// # Panics
    /// If `obs.len() != 4`.
    pub fn observe(&self, obs: &mut [f32]) {
        check_len(NAME, "observation", obs, 4);
        for (o, s) in obs.iter_mut().zip(self.state) {
            *o = s as f32;
        }
    }

    fn begin_episode(&mut self) {
        self.elapsed = 0;
        self.steps_beyond_terminated = None;
        self.started = true;
    }

    /// One Euler step of the cart-pole dynamics under `force`, in
    /// Gymnasium's operation order.
    fn integrate(&mut self, force: f64) {
        let [x, x_dot, theta, theta_dot] = self.state;
        let sintheta = theta.sin();
        let costheta = theta.cos();
        let temp =
            (force + Self::POLEMASS_LENGTH * (theta_dot * theta_dot) * sintheta) / Self::TOTAL_MASS;
        let thetaacc = (Self::GRAVITY * sintheta - costheta * temp)
            / (Self::LENGTH
                * (4.0 / 3.0 - Self::MASS_POLE * (costheta * costheta) / Self::TOTAL_MASS));
        let xacc = temp - Self::POLEMASS_LENGTH * thetaacc * costheta / Self::TOTAL_MASS;
        self.state = [
            x + Self::TAU * x_dot,
            x_dot + Self::TAU * xacc,
            theta + Self::TAU * theta_dot,
            theta_dot + Self::TAU * thetaacc,
        ];
    }

    /// Gymnasium's four comparisons, kept as they are (rather than
    /// `!range.contains`) so that a NaN state compares the same way.
    #[allow(clippy::manual_range_contains)]
    fn is_terminal(&self) -> bool {
        let [x, _, theta, _] = self.state;
        x < -Self::X_THRESHOLD
            || x > Self::X_THRESHOLD
            || theta < -Self::THETA_THRESHOLD
            || theta > Self::THETA_THRESHOLD
    }
}

impl Env for CartPole {
    fn seats(&self) -> &[Seat] {
        &*SEATS
    }

    fn reset(&mut self, obs: &mut [f32]) {
        let b = Self::RESET_BOUND;
        for s in &mut self.state {
            *s = self.rng.random_range(-b..b);
        }
        self.begin_episode();
        self.observe(obs);
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        check_steps(NAME, steps, 1);
        steps[0] = self.advance(action, obs);
    }
}

impl CartPole {
    fn advance(&mut self, action: &[f32], obs: &mut [f32]) -> Step {
        assert!(self.started, "{NAME}: step called before reset");
        check_len(NAME, "action", action, 1);
        check_len(NAME, "observation", obs, 4);
        let force = if action[0] == 1.0 {
            Self::FORCE_MAG
        } else if action[0] == 0.0 {
            -Self::FORCE_MAG
        } else {
            panic!(
                "{NAME}: action {} is not a valid index of Discrete(2) (0.0 or 1.0)",
                action[0]
            )
        };
        self.integrate(force);
        let terminated = self.is_terminal();
        let reward = if !terminated {
            1.0
        } else if let Some(beyond) = &mut self.steps_beyond_terminated {
            *beyond += 1;
            0.0
        } else {
            self.steps_beyond_terminated = Some(0);
            1.0
        };
        self.elapsed = self.elapsed.saturating_add(1);
        self.observe(obs);
        Step {
            reward,
            terminated,
            truncated: self.elapsed >= Self::MAX_EPISODE_STEPS,
        }
    }
}
