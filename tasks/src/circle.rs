//! [`Circle`]: a continuous two-player zero-sum game on the unit circle
//! whose equilibrium is mixed and where naive self-play cycles: NFSP's
//! test game with a known answer (issue 15), with latent-like actions
//! (a vector, projected onto the unit circle as the boxers' latents are
//! onto their sphere).
//!
//! One step per episode. Each seat observes the constant `[1]` and acts
//! with its move, an angle `θ` (any finite real, taken modulo 2π: not
//! clipped, since a clipped angle would make ±π sticky). Red's reward is
//! `sin(θ_red − θ_blue)`, blue's the negative: a continuous
//! rock-paper-scissors, where each move beats the half-circle behind it.
//! A move as a latent is the unit vector `(cos θ, sin θ)`; [`angle`] is
//! the way back from any vector (its direction), as the boxers' latents
//! are projected onto their sphere.
//!
//! **The answer.** Against a mixed strategy `π`, a move `θ` earns
//! `E sin(θ − θ') = Im(e^{iθ} · conj(m))` with `m = E_{θ'∼π} e^{iθ'}`, so
//! the best response earns `|m|`: [`exploitability`]`(π) = |m|`, the
//! length of `π`'s mean unit vector. The game's value is 0, its equilibria
//! are exactly the strategies with `m = 0` (the uniform one among them),
//! and any pure strategy is exploitable by 1. The best response to a pure
//! move is the move a quarter turn ahead, to which the best response is a
//! quarter turn further: best responses chase each other round the
//! circle for ever.

use crate::env::{ActionSpace, Env, Outcome, Seat, Step, check_len, check_steps};

/// The one-step game on the circle.
pub struct Circle {
    seats: [Seat; 2],
    started: bool,
    /// Red's payoff of the last step (the episode's).
    payoff: f64,
}

impl Default for Circle {
    fn default() -> Self {
        Self::new()
    }
}

impl Circle {
    pub fn new() -> Self {
        let seat = |name| {
            Seat::new(
                name,
                1,
                ActionSpace::Box {
                    low: vec![-std::f32::consts::PI],
                    high: vec![std::f32::consts::PI],
                },
            )
        };
        Circle {
            seats: [seat("red"), seat("blue")],
            started: false,
            payoff: f64::NAN,
        }
    }
}

/// The move of action `a` (`[x, y]`, clipped to ±1): its angle.
pub fn angle(a: &[f32]) -> f64 {
    let (x, y) = (a[0].clamp(-1.0, 1.0) as f64, a[1].clamp(-1.0, 1.0) as f64);
    if x == 0.0 && y == 0.0 {
        0.0
    } else {
        y.atan2(x)
    }
}

/// Red's payoff for moves `θ_red`, `θ_blue`.
pub fn payoff(red: f64, blue: f64) -> f64 {
    (red - blue).sin()
}

/// What a best response earns against the moves `thetas` (a sample of a
/// strategy): the length of their mean unit vector (module docs).
pub fn exploitability(thetas: &[f64]) -> f64 {
    let n = thetas.len().max(1) as f64;
    let (c, s) = thetas
        .iter()
        .fold((0.0, 0.0), |(c, s), t| (c + t.cos(), s + t.sin()));
    (c / n).hypot(s / n)
}

/// The exploitability of a policy's mixed strategy (its moves sampled at
/// the observation `[1]`, `n` of them from a stream seeded `seed`).
pub fn policy_exploitability(p: &crate::policy::Policy, n: usize, seed: u64) -> f64 {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    exploitability(&policy_moves(p, n, &mut rng))
}

/// `n` moves of a policy at the observation `[1]`.
pub fn policy_moves<R: rand::Rng + ?Sized>(
    p: &crate::policy::Policy,
    n: usize,
    rng: &mut R,
) -> Vec<f64> {
    let obs = vec![1.0f32; n];
    let mut a = vec![0.0f32; n];
    p.act_sampled(
        &mut crate::policy::AcWorkspace::default(),
        &obs,
        rng,
        &mut a,
    );
    a.into_iter().map(|t| t as f64).collect()
}

impl Env for Circle {
    fn seats(&self) -> &[Seat] {
        &self.seats
    }

    fn reset(&mut self, obs: &mut [f32]) {
        check_len("Circle", "observation", obs, 2);
        obs.fill(1.0);
        self.started = true;
    }

    fn step(&mut self, actions: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        assert!(self.started, "Circle: step before reset");
        check_len("Circle", "action", actions, 2);
        check_len("Circle", "observation", obs, 2);
        check_steps("Circle", steps, 2);
        assert!(
            actions.iter().all(|a| a.is_finite()),
            "Circle: an action is not finite"
        );
        self.payoff = payoff(actions[0] as f64, actions[1] as f64);
        let r = self.payoff as f32;
        steps[0] = Step {
            reward: r,
            terminated: true,
            truncated: false,
        };
        steps[1] = Step {
            reward: -r,
            terminated: true,
            truncated: false,
        };
        obs.fill(1.0);
    }

    /// Red's score `(1 + payoff) / 2`.
    fn outcome(&self) -> Option<Outcome> {
        self.payoff.is_finite().then(|| Outcome {
            score: (1.0 + self.payoff) / 2.0,
            figures: vec![("payoff", [self.payoff, -self.payoff])],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_quarter_turn_ahead_wins_most_and_rewards_sum_to_zero() {
        let mut g = Circle::new();
        let mut obs = [0.0; 2];
        let mut steps = [Step::default(); 2];
        g.reset(&mut obs);
        // Red at 90°, blue at 0°: sin(π/2) = 1.
        g.step(&[PI as f32 / 2.0, 0.0], &mut obs, &mut steps);
        assert!((steps[0].reward - 1.0).abs() < 1e-6);
        assert_eq!(steps[0].reward, -steps[1].reward);
        assert!((g.outcome().unwrap().score - 1.0).abs() < 1e-12);
        assert!(steps[0].terminated && steps[1].terminated);
        // Angles wrap: a full turn more is the same move.
        g.reset(&mut obs);
        g.step(
            &[PI as f32 / 2.0 + 2.0 * PI as f32, 0.0],
            &mut obs,
            &mut steps,
        );
        assert!((steps[0].reward - 1.0).abs() < 1e-5);
        // A latent's move is its direction.
        assert_eq!(angle(&[5.0, 0.0]), 0.0);
        assert!((angle(&[-1.0, -1.0]) + 0.75 * PI).abs() < 1e-12);
    }

    #[test]
    fn exploitability_is_one_for_a_pure_move_and_near_zero_for_uniform() {
        assert!((exploitability(&[0.3; 10]) - 1.0).abs() < 1e-12);
        let uniform: Vec<f64> = (0..1000).map(|k| 2.0 * PI * k as f64 / 1000.0).collect();
        assert!(exploitability(&uniform) < 1e-12);
        // Two opposite moves also make an equilibrium.
        assert!(exploitability(&[0.0, PI]) < 1e-12);
        // Brute force: the best move against a sample earns |m|.
        let sample = [0.1, 0.5, 2.0, -1.0];
        let best = (0..100_000)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / 100_000.0;
                sample.iter().map(|s| payoff(t, *s)).sum::<f64>() / 4.0
            })
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((best - exploitability(&sample)).abs() < 1e-8);
    }
}
