//! Pendulum-v1, as Gymnasium 1.x defines it
//! (`gymnasium/envs/classic_control/pendulum.py` under `TimeLimit(200)`).
//!
//! State `[θ, θ̇]` in `f64` (θ = 0 upright, not wrapped); the observation is
//! `[cos θ, sin θ, θ̇]` cast to `f32`. One step with torque
//! `u = clip(a, −2, 2)`:
//!
//! ```text
//! cost  = norm(θ)² + 0.1 θ̇² + 0.001 u²        norm(θ) = ((θ + π) mod 2π) − π
//! θ̇'    = clip(θ̇ + (3g/(2l) sin θ + 3/(m l²) u) dt, −8, 8)
//! θ'    = θ + θ̇' dt
//! ```
//!
//! with `g = 10`, `m = l = 1`, `dt = 0.05`; the reward is `−cost` of the
//! state *before* the step. The episode never terminates; it is truncated
//! after 200 steps. Start state: `θ ~ U[−π, π)`, `θ̇ ~ U[−1, 1)`.
//!
//! As in Gymnasium under NumPy 2, the torque stays `f32` where it enters
//! alone (`0.001 u²` and `3 u` are `f32` products, added to the `f64`
//! terms); everything else is `f64`.

use std::f64::consts::PI;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::env::{ActionSpace, Env, Seat, StateError, Step, check_len, check_state, check_steps};
use std::sync::LazyLock;

/// The one seat: the agent.
static SEATS: LazyLock<[Seat; 1]> = LazyLock::new(|| {
    [Seat::new(
        "agent",
        3,
        ActionSpace::Box {
            low: vec![-Pendulum::MAX_TORQUE],
            high: vec![Pendulum::MAX_TORQUE],
        },
    )]
});

const NAME: &str = "Pendulum";
const STATE_NAMES: [&str; 2] = ["theta", "theta_dot"];

/// Gymnasium's Pendulum-v1: swing a torque-limited pendulum up and hold it.
///
/// `obs: [3] f32 = [cos θ, sin θ, θ̇]`, action `Box([-2], [2])` (torque,
/// N·m; values outside are clipped).
#[derive(Debug, Clone)]
pub struct Pendulum {
    /// `[θ, θ̇]` in rad, rad/s.
    state: [f64; 2],
    rng: ChaCha8Rng,
    /// Steps since the episode started (Gymnasium's `TimeLimit._elapsed_steps`).
    elapsed: u32,
    started: bool,
}

impl Pendulum {
    /// `|θ̇|` is clipped to this after each update, rad/s.
    pub const MAX_SPEED: f64 = 8.0;
    /// Actions are clipped to `[−MAX_TORQUE, MAX_TORQUE]`, N·m.
    pub const MAX_TORQUE: f32 = 2.0;
    /// Time step, s.
    pub const DT: f64 = 0.05;
    /// Gravity, m/s² (Gymnasium's default `g`).
    pub const GRAVITY: f64 = 10.0;
    /// Mass, kg.
    pub const MASS: f64 = 1.0;
    /// Length, m.
    pub const LENGTH: f64 = 1.0;
    /// The start angle is uniform in `[−RESET_THETA, RESET_THETA)`, rad.
    pub const RESET_THETA: f64 = PI;
    /// The start speed is uniform in `[−RESET_THETA_DOT, RESET_THETA_DOT)`, rad/s.
    pub const RESET_THETA_DOT: f64 = 1.0;
    /// Gymnasium's registered time limit for Pendulum-v1.
    pub const MAX_EPISODE_STEPS: u32 = 200;

    /// A Pendulum whose episodes are drawn from `seed`. Call
    /// [`Env::reset`] (or [`Pendulum::set_state`]) before stepping.
    pub fn new(seed: u64) -> Self {
        Self {
            state: [0.0; 2],
            rng: ChaCha8Rng::seed_from_u64(seed),
            elapsed: 0,
            started: false,
        }
    }

    /// The exact internal state `[θ, θ̇]`.
    pub fn state(&self) -> [f64; 2] {
        self.state
    }

    /// Starts a new episode from `state` (`[θ, θ̇]`), as `reset` does but
    /// without drawing from the RNG: the time limit starts over.
    pub fn set_state(&mut self, state: &[f64]) -> Result<(), StateError> {
        check_state(NAME, &STATE_NAMES, state)?;
        self.state.copy_from_slice(state);
        self.elapsed = 0;
        self.started = true;
        Ok(())
    }

    /// Steps taken in the current episode.
    pub fn elapsed_steps(&self) -> u32 {
        self.elapsed
    }

    /// Writes the observation of the current state.
    ///
    /// # Panics
    /// If `obs.len() != 3`.
    pub fn observe(&self, obs: &mut [f32]) {
        check_len(NAME, "observation", obs, 3);
        let [theta, theta_dot] = self.state;
        obs[0] = theta.cos() as f32;
        obs[1] = theta.sin() as f32;
        obs[2] = theta_dot as f32;
    }
}

/// Gymnasium's `angle_normalize`: `θ` wrapped into `[−π, π)` with a floor
/// modulo, as NumPy's `%` computes it.
pub(crate) fn angle_normalize(theta: f64) -> f64 {
    (theta + PI).rem_euclid(2.0 * PI) - PI
}

impl Env for Pendulum {
    fn seats(&self) -> &[Seat] {
        &*SEATS
    }

    fn reset(&mut self, obs: &mut [f32]) {
        let theta = self.rng.random_range(-Self::RESET_THETA..Self::RESET_THETA);
        let theta_dot = self
            .rng
            .random_range(-Self::RESET_THETA_DOT..Self::RESET_THETA_DOT);
        self.state = [theta, theta_dot];
        self.elapsed = 0;
        self.started = true;
        self.observe(obs);
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        check_steps(NAME, steps, 1);
        steps[0] = self.advance(action, obs);
    }
}

impl Pendulum {
    fn advance(&mut self, action: &[f32], obs: &mut [f32]) -> Step {
        assert!(self.started, "{NAME}: step called before reset");
        check_len(NAME, "action", action, 1);
        check_len(NAME, "observation", obs, 3);
        assert!(
            action[0].is_finite(),
            "{NAME}: action {} is not finite (NaN in the policy output?)",
            action[0]
        );
        let u = action[0].clamp(-Self::MAX_TORQUE, Self::MAX_TORQUE);
        let [theta, theta_dot] = self.state;
        let th_n = angle_normalize(theta);
        let cost = th_n * th_n + 0.1 * (theta_dot * theta_dot) + f64::from(0.001f32 * (u * u));

        let gravity_term = 3.0 * Self::GRAVITY / (2.0 * Self::LENGTH) * theta.sin();
        let torque_term = (3.0 / (Self::MASS * Self::LENGTH * Self::LENGTH)) as f32 * u;
        let new_theta_dot = (theta_dot + (gravity_term + f64::from(torque_term)) * Self::DT)
            .clamp(-Self::MAX_SPEED, Self::MAX_SPEED);
        let new_theta = theta + new_theta_dot * Self::DT;
        self.state = [new_theta, new_theta_dot];

        self.elapsed = self.elapsed.saturating_add(1);
        self.observe(obs);
        Step {
            reward: -cost as f32,
            terminated: false,
            truncated: self.elapsed >= Self::MAX_EPISODE_STEPS,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Matches `((x + np.pi) % (2 * np.pi)) - np.pi` on the edges.
    #[test]
    fn angle_normalize_is_a_floor_modulo() {
        assert_eq!(angle_normalize(0.0), 0.0);
        assert_eq!(angle_normalize(PI), -PI);
        assert_eq!(angle_normalize(-PI), -PI);
        assert!((angle_normalize(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((angle_normalize(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-15);
        assert!((angle_normalize(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-15);
    }
}
