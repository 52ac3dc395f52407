//! [`Duel`]: a two-seat pursuit game on a line with exactly known rewards,
//! the reference for the multi-seat [`Env`] contract (seats with different
//! observation and action spaces, zero-sum rewards, a joint episode end).
//!
//! State: positions `p_red = 0` and `p_blue ~ U[1, 2)` at reset (the env's
//! seeded RNG), step counter `t`.
//!
//! | seat | obs | action |
//! |---|---|---|
//! | 0 `red` (pursuer) | `[t/T, p_red, p_blue]` | `Discrete(3)`: move −0.25, 0, +0.25 |
//! | 1 `blue` (evader) | `[t/T, p_blue, p_red, p_blue − p_red]` | `Box([-1], [1])`: move `0.1·a` (clipped) |
//!
//! Both move, then with `g = |p_red − p_blue|`: `r_red = −g`, `r_blue = +g`;
//! if `g < 0.25` the pursuer caught the evader: both seats `terminated`,
//! `r_red += 1`, `r_blue −= 1`. Else at `t = T = 8` both are `truncated`.
//! Rewards always sum to zero.

use crate::env::{ActionSpace, Env, Seat, Step, check_len, check_steps};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Steps per episode `T`.
pub const DUEL_STEPS: u32 = 8;
/// A catch: the gap below this ends the episode.
pub const CATCH_DISTANCE: f32 = 0.25;

/// The two-seat pursuit game.
pub struct Duel {
    seats: [Seat; 2],
    rng: ChaCha8Rng,
    red: f32,
    blue: f32,
    t: u32,
    started: bool,
}

impl Duel {
    pub fn new(seed: u64) -> Self {
        Duel {
            seats: [
                Seat::new("red", 3, ActionSpace::Discrete(3)),
                Seat::new(
                    "blue",
                    4,
                    ActionSpace::Box {
                        low: vec![-1.0],
                        high: vec![1.0],
                    },
                ),
            ],
            rng: ChaCha8Rng::seed_from_u64(seed),
            red: 0.0,
            blue: 0.0,
            t: 0,
            started: false,
        }
    }

    /// `(p_red, p_blue)`.
    pub fn positions(&self) -> (f32, f32) {
        (self.red, self.blue)
    }

    fn observe(&self, obs: &mut [f32]) {
        let tt = self.t as f32 / DUEL_STEPS as f32;
        obs.copy_from_slice(&[
            tt,
            self.red,
            self.blue,
            tt,
            self.blue,
            self.red,
            self.blue - self.red,
        ]);
    }
}

impl Env for Duel {
    fn seats(&self) -> &[Seat] {
        &self.seats
    }

    fn reset(&mut self, obs: &mut [f32]) {
        check_len("Duel", "observation", obs, 7);
        self.red = 0.0;
        self.blue = self.rng.random_range(1.0..2.0);
        self.t = 0;
        self.started = true;
        self.observe(obs);
    }

    fn step(&mut self, actions: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        assert!(self.started, "Duel: step before reset");
        check_len("Duel", "action", actions, 2);
        check_len("Duel", "observation", obs, 7);
        check_steps("Duel", steps, 2);
        let choice = actions[0];
        assert!(
            [0.0, 1.0, 2.0].contains(&choice),
            "Duel: red's action {choice} is not an index of Discrete(3)"
        );
        assert!(actions[1].is_finite(), "Duel: blue's action is not finite");
        self.red += (choice - 1.0) * 0.25;
        self.blue += 0.1 * actions[1].clamp(-1.0, 1.0);
        self.t += 1;
        let gap = (self.red - self.blue).abs();
        let caught = gap < CATCH_DISTANCE;
        let bonus = if caught { 1.0 } else { 0.0 };
        let truncated = !caught && self.t >= DUEL_STEPS;
        steps[0] = Step {
            reward: -gap + bonus,
            terminated: caught,
            truncated,
        };
        steps[1] = Step {
            reward: gap - bonus,
            terminated: caught,
            truncated,
        };
        self.observe(obs);
    }
}
