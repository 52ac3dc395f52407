//! Environments stepped in lockstep, optionally on several threads, with
//! automatic resets and episode bookkeeping. Every seat of every env is a
//! *lane*: `N` = envs × seats, lane `env · seats + seat`.
//!
//! Buffers are row-major over lanes: observations `[N, obs]`, actions
//! `[N, A]` (an env's seats are adjacent rows, as [`Env`] lays them out). When
//! an episode ends its env is reset at once, so the observation written for
//! it is the next episode's first; the observation the episode ended on is
//! kept in [`VecStep::final_obs`] (PPO bootstraps truncated episodes from
//! it). Each env owns its RNG, so results do not depend on the thread
//! count.

use crate::env::{ActionSpace, Env, Seat, Step};

/// One finished episode of one lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Episode {
    /// The lane (`env · seats + seat`).
    pub env: usize,
    /// Undiscounted return of the lane's seat.
    pub ret: f64,
    /// Steps.
    pub len: usize,
    pub terminated: bool,
}

/// What one lockstep step produced, per lane.
#[derive(Clone, Debug, Default)]
pub struct VecStep {
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// `[N, obs]`: the last observation of lanes whose episode ended.
    pub final_obs: Vec<f32>,
    /// `[N, extras_dim]`: each lane's extras of this step ([`Env::extras`]).
    pub extras: Vec<f32>,
    pub episodes: Vec<Episode>,
}

struct Slot {
    env: Box<dyn Env>,
    /// Per seat: return and length of the running episode, and the last step.
    ret: Vec<f64>,
    len: usize,
    steps: Vec<Step>,
    /// The episode that ended on the last step: (return per seat, length).
    ended: Option<(Vec<f64>, usize)>,
}

/// Lockstep vector of environments, one lane per seat.
pub struct VecEnv {
    slots: Vec<Slot>,
    threads: usize,
    seats: usize,
    obs_dim: usize,
    action_width: usize,
    seat: Seat,
}

impl VecEnv {
    /// Wraps `envs`: all with the same number of seats, and every seat of
    /// one observation size and action space (one policy acts in all of
    /// them; bind other seats with [`Controlled`](crate::Controlled)).
    pub fn new(envs: Vec<Box<dyn Env>>, threads: usize) -> Self {
        assert!(!envs.is_empty(), "VecEnv needs at least one env");
        let first = envs[0].seats()[0].clone();
        let seats = envs[0].seats().len();
        for (i, e) in envs.iter().enumerate() {
            assert_eq!(e.seats().len(), seats, "env {i}: seat count");
            for (k, s) in e.seats().iter().enumerate() {
                assert_eq!(
                    s.obs_dim, first.obs_dim,
                    "env {i} seat {k}: observation size"
                );
                assert_eq!(
                    s.actor_obs_dim, first.actor_obs_dim,
                    "env {i} seat {k}: actor observation size"
                );
                assert_eq!(
                    s.action_space, first.action_space,
                    "env {i} seat {k}: action space"
                );
                assert_eq!(s.extras_dim, first.extras_dim, "env {i} seat {k}: extras");
            }
        }
        VecEnv {
            slots: envs
                .into_iter()
                .map(|env| Slot {
                    env,
                    ret: vec![0.0; seats],
                    len: 0,
                    steps: vec![Step::default(); seats],
                    ended: None,
                })
                .collect(),
            threads: threads.max(1),
            seats,
            obs_dim: first.obs_dim,
            action_width: first.action_space.dim(),
            seat: first,
        }
    }

    /// Lanes `N`: one per seat of every env (lane `env · seats + seat`).
    pub fn num_lanes(&self) -> usize {
        self.slots.len() * self.seats
    }
    /// Seats per env.
    pub fn seats(&self) -> usize {
        self.seats
    }
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// Values per action row (1 for a discrete choice).
    pub fn action_width(&self) -> usize {
        self.action_width
    }
    pub fn action_space(&self) -> &ActionSpace {
        &self.seat.action_space
    }
    /// Seat 0 of env 0: the shape every lane shares.
    pub fn seat(&self) -> &Seat {
        &self.seat
    }
    /// Env `i`, e.g. to read task-specific statistics.
    pub fn env(&self, i: usize) -> &dyn Env {
        self.slots[i].env.as_ref()
    }

    /// Resets every env; writes `[N, obs]`.
    pub fn reset(&mut self, obs: &mut [f32]) {
        let d = self.obs_dim * self.seats;
        for (slot, o) in self.slots.iter_mut().zip(obs.chunks_mut(d)) {
            slot.env.reset(o);
            slot.ret.fill(0.0);
            slot.len = 0;
        }
    }

    /// Steps every env with its lanes' action rows; writes the next
    /// observations.
    ///
    /// # Panics
    /// If an env ends the episode for some of its seats but not all (the
    /// [`Env`] contract).
    pub fn step(&mut self, actions: &[f32], obs: &mut [f32], out: &mut VecStep) {
        let (n, s) = (self.num_lanes(), self.seats);
        let (d, a) = (self.obs_dim * s, self.action_width * s);
        assert_eq!(actions.len(), n * self.action_width, "actions: [N, A]");
        assert_eq!(obs.len(), n * self.obs_dim, "observations: [N, obs]");
        out.rewards.resize(n, 0.0);
        out.terminated.resize(n, false);
        out.truncated.resize(n, false);
        out.final_obs.resize(n * self.obs_dim, 0.0);
        let x = self.seat.extras_dim;
        out.extras.resize(n * x, 0.0);
        let per = self.slots.len().div_ceil(self.threads);
        let work = |slots: &mut [Slot],
                    acts: &[f32],
                    obs: &mut [f32],
                    fin: &mut [f32],
                    extras: &mut [f32]| {
            for (k, slot) in slots.iter_mut().enumerate() {
                let o = &mut obs[k * d..(k + 1) * d];
                slot.env.step(&acts[k * a..(k + 1) * a], o, &mut slot.steps);
                if x > 0 {
                    for (i, e) in extras[k * s * x..(k + 1) * s * x].chunks_mut(x).enumerate() {
                        slot.env.extras(i, e);
                    }
                }
                let done = slot.steps[0].done();
                assert!(
                    slot.steps.iter().all(|st| st.done() == done),
                    "an env ended the episode for some of its seats only: {:?}",
                    slot.steps
                );
                slot.len += 1;
                for (ret, st) in slot.ret.iter_mut().zip(&slot.steps) {
                    *ret += st.reward as f64;
                }
                slot.ended = None;
                if done {
                    fin[k * d..(k + 1) * d].copy_from_slice(o);
                    slot.ended = Some((slot.ret.clone(), slot.len));
                    slot.env.reset(o);
                    slot.ret.fill(0.0);
                    slot.len = 0;
                }
            }
        };
        if self.threads == 1 || self.slots.len() == 1 {
            work(
                &mut self.slots,
                actions,
                obs,
                &mut out.final_obs,
                &mut out.extras,
            );
        } else {
            let parts = self.slots.len().div_ceil(per);
            let extras: Vec<&mut [f32]> = if x > 0 {
                out.extras.chunks_mut(per * s * x).collect()
            } else {
                (0..parts).map(|_| <&mut [f32]>::default()).collect()
            };
            std::thread::scope(|scope| {
                let chunks = self
                    .slots
                    .chunks_mut(per)
                    .zip(actions.chunks(per * a))
                    .zip(obs.chunks_mut(per * d))
                    .zip(out.final_obs.chunks_mut(per * d))
                    .zip(extras);
                for ((((slots, acts), o), fin), ex) in chunks {
                    scope.spawn(move || work(slots, acts, o, fin, ex));
                }
            });
        }
        out.episodes.clear();
        for (e, slot) in self.slots.iter().enumerate() {
            for (seat, st) in slot.steps.iter().enumerate() {
                let i = e * s + seat;
                out.rewards[i] = st.reward;
                out.terminated[i] = st.terminated;
                out.truncated[i] = st.truncated && !st.terminated;
            }
            if let Some((ret, len)) = &slot.ended {
                for (seat, st) in slot.steps.iter().enumerate() {
                    out.episodes.push(Episode {
                        env: e * s + seat,
                        ret: ret[seat],
                        len: *len,
                        terminated: st.terminated,
                    });
                }
            }
        }
    }
}
