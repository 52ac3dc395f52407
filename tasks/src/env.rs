//! The environment interface shared by every Striker environment: seats,
//! their spaces, and one [`Step`] per seat.

/// The set of valid actions of an environment.
#[derive(Debug, Clone, PartialEq)]
pub enum ActionSpace {
    /// `n` choices `0..n`. The action is `[1] f32` holding the index
    /// (`0.0`, `1.0`, ...).
    Discrete(usize),
    /// A box of `low.len()` continuous values. Actions outside
    /// `[low, high]` are clipped by the environment, as Gymnasium does.
    Box {
        /// Lower bound of each action component.
        low: Vec<f32>,
        /// Upper bound of each action component.
        high: Vec<f32>,
    },
}

impl ActionSpace {
    /// Length of the action slice `step` expects: 1 for `Discrete`, the
    /// box dimension otherwise.
    pub fn dim(&self) -> usize {
        match self {
            ActionSpace::Discrete(_) => 1,
            ActionSpace::Box { low, .. } => low.len(),
        }
    }
}

/// One seat's outcome of an [`Env::step`], besides its next observation.
///
/// `terminated` and `truncated` follow Gymnasium exactly and may both be
/// true (the task ends on the time limit's last step): a learner should
/// treat `terminated` as "next value is zero" and bootstrap otherwise.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Step {
    /// Reward of this seat for this transition.
    pub reward: f32,
    /// The episode reached a terminal state of the task for this seat
    /// (pole fallen, knocked down, ...).
    pub terminated: bool,
    /// The time limit was reached (`elapsed >= max_episode_steps`), as
    /// Gymnasium's `TimeLimit` wrapper reports it.
    pub truncated: bool,
}

impl Step {
    /// The episode is over either way: reset before the next step.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// How the episode that ended at the last step went, for whoever keeps
/// the score (the league's ratings and curves), from seat 0's side.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outcome {
    /// Seat 0's score in `[0, 1]`: 1 a win, ½ a draw, 0 a loss (a game
    /// with a continuous payoff maps it onto the interval).
    pub score: f64,
    /// Figures of the episode, per seat (e.g. hits landed).
    pub figures: Vec<(&'static str, [f64; 2])>,
}

/// One seat of an environment: a player with its own observation and
/// action space (a robot in a boxing bout, the single agent of CartPole).
#[derive(Debug, Clone, PartialEq)]
pub struct Seat {
    /// What the seat is, e.g. `"agent"`, `"red"`, `"blue"`.
    pub name: String,
    /// Length of this seat's observation.
    pub obs_dim: usize,
    /// How much of the observation a policy may act on: the first
    /// `actor_obs_dim` values. The rest (`obs_dim − actor_obs_dim`) is
    /// privileged information for training only (an asymmetric critic
    /// reads all `obs_dim`). Equal to `obs_dim` unless the env says
    /// otherwise ([`Seat::with_actor_obs_dim`]).
    pub actor_obs_dim: usize,
    /// This seat's valid actions.
    pub action_space: ActionSpace,
    /// Floats of per-step extras the env reports for this seat
    /// ([`Env::extras`], e.g. AMP transition features); 0 for none.
    pub extras_dim: usize,
}

impl Seat {
    /// A seat named `name`; the policy sees the whole observation.
    pub fn new(name: &str, obs_dim: usize, action_space: ActionSpace) -> Self {
        Seat {
            name: name.to_string(),
            obs_dim,
            actor_obs_dim: obs_dim,
            action_space,
            extras_dim: 0,
        }
    }

    /// The same seat with `dim` floats of per-step extras ([`Env::extras`]).
    pub fn with_extras_dim(mut self, dim: usize) -> Self {
        self.extras_dim = dim;
        self
    }

    /// The same seat whose policy acts on the first `dim` observation
    /// values only (the rest is privileged).
    ///
    /// # Panics
    /// If `dim` is 0 or above `obs_dim`.
    pub fn with_actor_obs_dim(mut self, dim: usize) -> Self {
        assert!(
            dim > 0 && dim <= self.obs_dim,
            "seat `{}`: actor observation size {dim} outside 1..={}",
            self.name,
            self.obs_dim
        );
        self.actor_obs_dim = dim;
        self
    }
}

/// A reinforcement-learning environment with one or more seats, on flat
/// `f32` vectors.
///
/// **Seats.** [`Env::seats`] lists them, fixed for the env's life. Buffers
/// hold every seat back to back in seat order: observations
/// `[Σ obs_dim]` (seat `i` at `Σ_{j<i} obs_dim_j`), actions
/// `[Σ action_dim]`, and one [`Step`] per seat. A seat driven by a
/// scripted controller or a frozen policy is bound with
/// [`Controlled`](crate::Controlled), which hides it from the caller.
///
/// **Episodes** are the env's, not a seat's: on the step that ends one,
/// every seat's [`Step::done`] is true (each with its own reward and
/// terminated/truncated reason), and the caller resets.
///
/// Each implementation owns a seeded RNG: the same constructor seed gives
/// the same sequence of episodes for the same actions.
pub trait Env: Send {
    /// The seats, in buffer order.
    fn seats(&self) -> &[Seat];
    /// Starts an episode with the env's own seeded RNG; writes every
    /// seat's first observation.
    ///
    /// # Panics
    /// If `obs.len() != self.obs_dim()`.
    fn reset(&mut self, obs: &mut [f32]);
    /// Applies one action per seat (`Discrete`: the index as `f32`;
    /// `Box`: the raw action, clipped by the env as Gymnasium does),
    /// writes the next observations and one [`Step`] per seat.
    ///
    /// # Panics
    /// Before the first `reset`, on buffers of the wrong length, on a
    /// discrete index out of range and on a non-finite action (unless the
    /// env documents that it rejects and counts those): these are bugs in
    /// the caller (usually NaN in the policy output), not data.
    fn step(&mut self, actions: &[f32], obs: &mut [f32], steps: &mut [Step]);

    /// Appends per-step diagnostics of the last step for `seat` (for
    /// logs, e.g. the tracker's unweighted reward terms); none by default.
    fn diagnostics(&self, _seat: usize, _out: &mut Vec<f64>) {}

    /// Writes seat `seat`'s extras of the last step (`extras_dim` floats:
    /// values of the transition the learner uses besides the observation,
    /// e.g. AMP features of `(s_t, s_t+1)`). Called after `step`, before
    /// any reset; nothing by default (`extras_dim` 0).
    fn extras(&self, _seat: usize, _out: &mut [f32]) {}

    /// How the episode that the last step ended went ([`Outcome`]); `None`
    /// for a task without a score (by default) or mid-episode.
    fn outcome(&self) -> Option<Outcome> {
        None
    }

    /// Length of the observation buffer: the seats' sizes summed.
    fn obs_dim(&self) -> usize {
        self.seats().iter().map(|s| s.obs_dim).sum()
    }
    /// Length of the action buffer: the seats' action widths summed.
    fn action_dim(&self) -> usize {
        self.seats().iter().map(|s| s.action_space.dim()).sum()
    }
    /// The action space of a one-seat env.
    ///
    /// # Panics
    /// If the env has more than one seat.
    fn action_space(&self) -> ActionSpace {
        one_seat(self.seats()).action_space.clone()
    }
    /// One-seat shorthand for [`Env::step`]: returns the seat's [`Step`].
    ///
    /// # Panics
    /// If the env has more than one seat.
    fn step_one(&mut self, action: &[f32], obs: &mut [f32]) -> Step {
        one_seat(self.seats());
        let mut out = [Step::default()];
        self.step(action, obs, &mut out);
        out[0]
    }
}

fn one_seat(seats: &[Seat]) -> &Seat {
    assert!(
        seats.len() == 1,
        "a one-seat call on an env with {} seats",
        seats.len()
    );
    &seats[0]
}

/// A state given to `set_state` that the environment cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    /// The state has the wrong number of components.
    #[error("{env}: a state has {expected} components, got {got}")]
    Length {
        /// The environment, e.g. `"CartPole"`.
        env: &'static str,
        /// Components the environment's state has.
        expected: usize,
        /// Components given.
        got: usize,
    },
    /// A component is NaN or infinite.
    #[error("{env}: state component {index} ({name}) is not finite: {value}")]
    NotFinite {
        /// The environment, e.g. `"CartPole"`.
        env: &'static str,
        /// Index of the component in the state.
        index: usize,
        /// What the component is, e.g. `"theta_dot"`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

/// Checks a state given to `set_state` against the component names.
pub fn check_state(
    env: &'static str,
    names: &[&'static str],
    state: &[f64],
) -> Result<(), StateError> {
    if state.len() != names.len() {
        return Err(StateError::Length {
            env,
            expected: names.len(),
            got: state.len(),
        });
    }
    match state.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(StateError::NotFinite {
            env,
            index,
            name: names[index],
            value: state[index],
        }),
        None => Ok(()),
    }
}

/// Panics unless `slice` has `expected` elements; `what` names it.
pub fn check_len(env: &str, what: &str, slice: &[f32], expected: usize) {
    assert!(
        slice.len() == expected,
        "{env}: the {what} slice has {} elements, expected {expected}",
        slice.len()
    );
}

/// Panics unless `steps` has one entry per seat (`seats` of them).
pub fn check_steps(env: &str, steps: &[Step], seats: usize) {
    assert!(
        steps.len() == seats,
        "{env}: the steps slice has {} entries, expected {seats} (one per seat)",
        steps.len()
    );
}
