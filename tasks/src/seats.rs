//! Seats "controlled elsewhere": a scripted controller or a frozen policy
//! bound to some seats of an environment, so that a learner sees only the
//! seats it trains.
//!
//! [`Controlled`] wraps any [`Env`]: each bound seat gets its observation
//! from the env, its controller writes its action, and the wrapper exposes
//! the remaining (free) seats in their order. Rewards of bound seats are
//! kept ([`Controlled::bound_steps`]) for whoever scores the game (the
//! league), not passed to the learner.

use crate::env::{Env, Seat, Step};
use crate::policy::{AcWorkspace, Policy};

/// Something that acts for one seat: a script, a frozen checkpoint, a
/// replayed clip.
pub trait SeatController: Send {
    /// What drives the seat, for logs and bout records (e.g. `"frozen v12"`).
    fn describe(&self) -> String;
    /// A new episode begins (scripts rewind, recurrent state clears).
    fn reset(&mut self) {}
    /// Writes the seat's action for its observation.
    fn act(&mut self, obs: &[f32], action: &mut [f32]);
}

/// A frozen policy's deterministic action (Gaussian mean, most likely choice).
pub struct FrozenPolicy {
    name: String,
    policy: Policy,
    ws: AcWorkspace,
}

impl FrozenPolicy {
    /// `name` says which policy it is (e.g. a snapshot version).
    pub fn new(name: &str, policy: Policy) -> Self {
        FrozenPolicy {
            name: name.to_string(),
            policy,
            ws: AcWorkspace::default(),
        }
    }
}

impl SeatController for FrozenPolicy {
    fn describe(&self) -> String {
        format!("frozen policy {}", self.name)
    }
    fn act(&mut self, obs: &[f32], action: &mut [f32]) {
        self.policy.act_deterministic(&mut self.ws, obs, action);
    }
}

/// The same action every step (e.g. a zero action: hold the default pose).
pub struct ConstantAction(pub Vec<f32>);

impl SeatController for ConstantAction {
    fn describe(&self) -> String {
        format!("constant action {:?}", self.0)
    }
    fn act(&mut self, _obs: &[f32], action: &mut [f32]) {
        action.copy_from_slice(&self.0);
    }
}

/// An env whose bound seats are driven by their controllers; the free seats
/// are the wrapper's seats.
pub struct Controlled {
    env: Box<dyn Env>,
    controllers: Vec<Option<Box<dyn SeatController>>>,
    free: Vec<Seat>,
    /// Offsets of every inner seat in the inner obs / action buffers.
    obs_at: Vec<usize>,
    act_at: Vec<usize>,
    obs: Vec<f32>,
    actions: Vec<f32>,
    steps: Vec<Step>,
}

impl Controlled {
    /// Binds `controllers[i]` (when `Some`) to seat `i` of `env`.
    ///
    /// # Panics
    /// If `controllers` does not have one entry per seat of `env`.
    pub fn new(env: Box<dyn Env>, controllers: Vec<Option<Box<dyn SeatController>>>) -> Self {
        let seats = env.seats().to_vec();
        assert_eq!(
            controllers.len(),
            seats.len(),
            "one controller slot per seat"
        );
        let mut obs_at = vec![0];
        let mut act_at = vec![0];
        for s in &seats {
            obs_at.push(obs_at.last().unwrap() + s.obs_dim);
            act_at.push(act_at.last().unwrap() + s.action_space.dim());
        }
        let free = seats
            .iter()
            .zip(&controllers)
            .filter(|(_, c)| c.is_none())
            .map(|(s, _)| s.clone())
            .collect();
        Controlled {
            obs: vec![0.0; obs_at[seats.len()]],
            actions: vec![0.0; act_at[seats.len()]],
            steps: vec![Step::default(); seats.len()],
            env,
            controllers,
            free,
            obs_at,
            act_at,
        }
    }

    /// The inner seat of free seat `seat`.
    fn inner_seat(&self, seat: usize) -> usize {
        (0..self.controllers.len())
            .filter(|&i| self.controllers[i].is_none())
            .nth(seat)
            .expect("a free seat")
    }

    /// The wrapped env.
    pub fn inner(&self) -> &dyn Env {
        self.env.as_ref()
    }

    /// The last step of every inner seat, bound ones included.
    pub fn bound_steps(&self) -> &[Step] {
        &self.steps
    }

    /// Copies the free seats' parts of the inner observation into `obs`.
    fn export_obs(&self, obs: &mut [f32]) {
        let mut at = 0;
        for (i, c) in self.controllers.iter().enumerate() {
            if c.is_none() {
                let src = &self.obs[self.obs_at[i]..self.obs_at[i + 1]];
                obs[at..at + src.len()].copy_from_slice(src);
                at += src.len();
            }
        }
    }
}

impl Env for Controlled {
    fn seats(&self) -> &[Seat] {
        &self.free
    }

    fn reset(&mut self, obs: &mut [f32]) {
        self.env.reset(&mut self.obs);
        for c in self.controllers.iter_mut().flatten() {
            c.reset();
        }
        self.export_obs(obs);
    }

    fn step(&mut self, actions: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        crate::env::check_steps("Controlled", steps, self.free.len());
        let mut at = 0;
        for (i, c) in self.controllers.iter_mut().enumerate() {
            let dst = &mut self.actions[self.act_at[i]..self.act_at[i + 1]];
            match c {
                Some(c) => c.act(&self.obs[self.obs_at[i]..self.obs_at[i + 1]], dst),
                None => {
                    dst.copy_from_slice(&actions[at..at + dst.len()]);
                    at += dst.len();
                }
            }
        }
        self.env.step(&self.actions, &mut self.obs, &mut self.steps);
        let free = self
            .controllers
            .iter()
            .zip(&self.steps)
            .filter(|(c, _)| c.is_none());
        for (out, (_, s)) in steps.iter_mut().zip(free) {
            *out = *s;
        }
        self.export_obs(obs);
    }

    fn diagnostics(&self, seat: usize, out: &mut Vec<f64>) {
        self.env.diagnostics(self.inner_seat(seat), out);
    }

    fn extras(&self, seat: usize, out: &mut [f32]) {
        self.env.extras(self.inner_seat(seat), out);
    }
}
