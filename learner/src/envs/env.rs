//! The environment interface shared by every Striker environment.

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

/// What one [`Env::step`] returns besides the next observation.
///
/// `terminated` and `truncated` follow Gymnasium exactly and may both be
/// true (the task ends on the time limit's last step): a learner should
/// treat `terminated` as "next value is zero" and bootstrap otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Reward for this transition.
    pub reward: f32,
    /// The episode reached a terminal state of the task (pole fallen,
    /// cart out of bounds, ...).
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

/// A reinforcement-learning environment on flat `f32` vectors.
///
/// Each implementation owns a seeded RNG: the same constructor seed gives
/// the same sequence of episodes for the same actions.
pub trait Env: Send {
    /// Length of the observation slice `reset` and `step` write.
    fn obs_dim(&self) -> usize;
    /// The valid actions.
    fn action_space(&self) -> ActionSpace;
    /// Starts an episode with the env's own seeded RNG; writes the first
    /// observation.
    ///
    /// # Panics
    /// If `obs.len() != self.obs_dim()`.
    fn reset(&mut self, obs: &mut [f32]);
    /// Applies one action (`Discrete`: `action[0]` holds the index as
    /// `f32`; `Box`: the raw action, clipped by the env as Gymnasium does)
    /// and writes the next observation.
    ///
    /// # Panics
    /// Before the first `reset`, on a slice of the wrong length, on a
    /// discrete index out of range and on a non-finite action: these are
    /// bugs in the caller (usually NaN in the policy output), not data.
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Step;

    /// Appends per-step diagnostics of the last step (for logs, e.g. the
    /// tracker's unweighted reward terms); none by default.
    fn diagnostics(&self, _out: &mut Vec<f64>) {}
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
pub(crate) fn check_state(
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
pub(crate) fn check_len(env: &str, what: &str, slice: &[f32], expected: usize) {
    assert!(
        slice.len() == expected,
        "{env}: the {what} slice has {} elements, expected {expected}",
        slice.len()
    );
}
