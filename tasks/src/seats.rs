//! Seats "controlled elsewhere": a scripted controller or a frozen policy
//! bound to some seats of an environment, so that a learner sees only the
//! seats it trains.
//!
//! [`Controlled`] wraps any [`Env`]: each bound seat gets its observation
//! from the env, its controller writes its action, and the wrapper exposes
//! the remaining (free) seats in their order. Rewards of bound seats are
//! kept ([`Controlled::bound_steps`]) for whoever scores the game (the
//! league), not passed to the learner.

use crate::env::{Env, Outcome, Seat, Step};
use crate::policy::{AcWorkspace, Policy};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use striker_sim::motion::{MotionClip, MotionLibrary};
use striker_sim::obs::ObsLayout;
use striker_sim::robot::RobotModel;

/// Something that acts for one seat: a script, a frozen checkpoint, a
/// replayed clip.
pub trait SeatController: Send {
    /// What drives the seat, for logs and bout records (e.g. `"frozen v12"`).
    fn describe(&self) -> String;
    /// A new episode begins (scripts rewind, recurrent state clears).
    fn reset(&mut self) {}
    /// Writes the seat's action for its observation.
    fn act(&mut self, obs: &[f32], action: &mut [f32]);
    /// The episode ended; the controller sits in seat `seat` and the env
    /// scored it `outcome` (seat 0's side; `None` if the task keeps no
    /// score).
    fn episode_end(&mut self, _seat: usize, _outcome: Option<&Outcome>) {}
}

/// Where league-assigned opponents come from: the population an actor's
/// league client keeps, with the mixture its method's matchmaking gives.
pub trait OpponentPool: Send + Sync {
    /// This episode's opponent for a draw `u` uniform in `[0, 1)`: its
    /// population id and policy; `None` while the pool is empty.
    fn draw(&self, u: f64) -> Option<(Arc<str>, Arc<Policy>)>;
    /// An episode against `opponent`, who sat in seat `seat`, ended so.
    fn finished(&self, opponent: &str, seat: usize, outcome: &Outcome);
}

/// A seat played by the league: each episode an opponent drawn from the
/// pool (its own seeded stream of draws), playing its policy's mixed
/// strategy (sampled actions); zero actions while the pool is empty.
pub struct PoolOpponent {
    pool: Arc<dyn OpponentPool>,
    rng: ChaCha8Rng,
    current: Option<(Arc<str>, Arc<Policy>)>,
    ws: AcWorkspace,
}

impl PoolOpponent {
    pub fn new(pool: Arc<dyn OpponentPool>, seed: u64) -> Self {
        PoolOpponent {
            pool,
            rng: ChaCha8Rng::seed_from_u64(seed),
            current: None,
            ws: AcWorkspace::default(),
        }
    }
}

impl SeatController for PoolOpponent {
    fn describe(&self) -> String {
        match &self.current {
            Some((id, _)) => format!("league opponent {id}"),
            None => "league opponent (none yet)".into(),
        }
    }
    fn reset(&mut self) {
        self.current = self.pool.draw(self.rng.random());
    }
    fn act(&mut self, obs: &[f32], action: &mut [f32]) {
        match &self.current {
            Some((_, p)) => p.act_sampled(&mut self.ws, obs, &mut self.rng, action),
            None => action.fill(0.0),
        }
    }
    fn episode_end(&mut self, seat: usize, outcome: Option<&Outcome>) {
        if let (Some((id, _)), Some(o)) = (&self.current, outcome) {
            self.pool.finished(id, seat, o);
        }
    }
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

/// Gain of the [`ClipReplayer`]'s ankle stabiliser, rad/rad: each ankle's
/// pitch (roll) target is offset by it times the base's pitch (roll) tilt.
/// The kinematic clips carry no balance; a sweep found 0 falls within 2 s
/// in guard at 2.
pub const ANKLE_GAIN: f64 = 2.0;

/// Why a [`ClipReplayer`] could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("the motion library has no clip `{0}`")]
    MissingClip(String),
    #[error("the robot model has no joint `{0}`")]
    MissingJoint(String),
    #[error("a clip replayer needs at least one clip")]
    NoClips,
    #[error(transparent)]
    Arena(#[from] striker_sim::arena::ArenaError),
}

/// The scripted boxer: plays motion-library clips one after another, looping,
/// as joint targets for a stiff-PD seat (the boxing task's `Scripted`
/// corner), with an ankle stabiliser ([`ANKLE_GAIN`]) on the base tilt.
/// As a [`SeatController`] it reads the tilt from the seat's projected
/// gravity and writes action units `(q* − offset) / scale`: the targets
/// themselves unless [`in_action_units`](Self::in_action_units) says
/// otherwise.
pub struct ClipReplayer {
    clips: Vec<MotionClip>,
    offset: Vec<f64>,
    scale: f64,
    control_dt: f64,
    gravity_at: usize,
    /// (pitch, roll) joint index of each ankle.
    ankles: [(usize, usize); 2],
    /// Clip index and time in it.
    cursor: (usize, f64),
    targets: Vec<f64>,
}

impl ClipReplayer {
    /// Plays `names` (clips of `library`) in order at `control_dt` per step.
    pub fn new(
        model: &RobotModel,
        library: &MotionLibrary,
        names: &[&str],
        control_dt: f64,
    ) -> Result<Self, ScriptError> {
        if names.is_empty() {
            return Err(ScriptError::NoClips);
        }
        let clips = names
            .iter()
            .map(|n| {
                library
                    .get(n)
                    .cloned()
                    .ok_or_else(|| ScriptError::MissingClip(n.to_string()))
            })
            .collect::<Result<_, _>>()?;
        let joint = |n: &str| {
            model
                .joint_index(n)
                .ok_or_else(|| ScriptError::MissingJoint(n.to_string()))
        };
        let ankles = [
            (
                joint("left_ankle_pitch_joint")?,
                joint("left_ankle_roll_joint")?,
            ),
            (
                joint("right_ankle_pitch_joint")?,
                joint("right_ankle_roll_joint")?,
            ),
        ];
        let layout = ObsLayout::proprio(model.num_joints());
        let gravity_at = layout
            .fields
            .iter()
            .find(|f| f.name == "projected_gravity")
            .expect("proprioception has the projected gravity")
            .offset;
        Ok(ClipReplayer {
            clips,
            offset: vec![0.0; model.num_joints()],
            scale: 1.0,
            control_dt,
            gravity_at,
            ankles,
            cursor: (0, 0.0),
            targets: Vec::new(),
        })
    }

    /// Acts in the units of a seat whose targets are `offset + scale · a`
    /// (the boxing task's `q_default` and `action_scale`).
    pub fn in_action_units(mut self, offset: &[f64], scale: f64) -> Self {
        self.offset = offset.to_vec();
        self.scale = scale;
        self
    }

    /// The clip being played.
    pub fn clip(&self) -> &MotionClip {
        &self.clips[self.cursor.0]
    }

    /// This step's joint targets for a base whose projected gravity (root
    /// frame) is `g`, then one control step on.
    pub fn targets(&mut self, g: &Vector3<f64>) -> &[f64] {
        let (i, t) = &mut self.cursor;
        let clip = &self.clips[*i];
        self.targets = clip.sample(*t).joints;
        let (pitch, roll) = (g.x.atan2(-g.z), (-g.y).atan2(-g.z));
        for &(p, r) in &self.ankles {
            self.targets[p] += ANKLE_GAIN * pitch;
            self.targets[r] += ANKLE_GAIN * roll;
        }
        *t += self.control_dt;
        if *t > clip.duration() {
            *i = (*i + 1) % self.clips.len();
            *t = 0.0;
        }
        &self.targets
    }
}

impl SeatController for ClipReplayer {
    fn describe(&self) -> String {
        let names: Vec<&str> = self.clips.iter().map(|c| c.name.as_str()).collect();
        format!("clip replayer {}", names.join(","))
    }

    fn reset(&mut self) {
        self.cursor = (0, 0.0);
    }

    fn act(&mut self, obs: &[f32], action: &mut [f32]) {
        let g = &obs[self.gravity_at..self.gravity_at + 3];
        let g = Vector3::new(g[0] as f64, g[1] as f64, g[2] as f64);
        let scale = self.scale;
        self.targets(&g);
        for ((a, t), o) in action.iter_mut().zip(&self.targets).zip(&self.offset) {
            *a = ((t - o) / scale) as f32;
        }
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
        if self.steps.iter().any(Step::done) {
            let outcome = self.env.outcome();
            for (seat, c) in self.controllers.iter_mut().enumerate() {
                if let Some(c) = c {
                    c.episode_end(seat, outcome.as_ref());
                }
            }
        }
        self.export_obs(obs);
    }

    fn outcome(&self) -> Option<Outcome> {
        self.env.outcome()
    }

    fn diagnostics(&self, seat: usize, out: &mut Vec<f64>) {
        self.env.diagnostics(self.inner_seat(seat), out);
    }

    fn extras(&self, seat: usize, out: &mut [f32]) {
        self.env.extras(self.inner_seat(seat), out);
    }
}
