//! [`TeacherLabelled`]: a tracker whose observation carries a frozen
//! teacher's action for it, so that online DAgger needs nothing but
//! rollouts: whoever steps the env (a local loop or an actor process)
//! runs the teacher's forward pass, and the labels travel with the
//! observations (in chunks, too).
//!
//! The env is the teacher's tracker with `action_offset = "default"`
//! (`q* = q_default + action_scale · a`: what a decoder without a
//! reference outputs). Observation `[O_full + A]`: the tracker's
//! observation (policy part, privileged part), then the label
//! `a* = a_teacher + (q_ref − q_default) / action_scale`, the teacher's
//! reference-offset action (`q* = q_ref + action_scale · a_teacher`, what
//! it was trained for) as a default-offset action: the same joint
//! targets. The teacher sees the observation it was trained on: its
//! `prev_action` is the applied action less the offset it had then. The
//! seat's policy part is the tracker's.

use crate::env::{Env, Seat, Step};
use crate::policy::{AcWorkspace, Policy};
use crate::tracker::{ActionOffset, TrackerConfig, TrackerEnv, TrackerError};
use std::sync::Arc;
use striker_sim::motion::MotionLibrary;
use striker_sim::robot::RobotModel;

/// A [`TrackerEnv`] labelled by a frozen teacher (module docs).
pub struct TeacherLabelled {
    inner: TrackerEnv,
    teacher: Arc<Policy>,
    ws: AcWorkspace,
    seat: [Seat; 1],
    scale: f64,
    prev_action: std::ops::Range<usize>,
    /// `(q_ref − q_default) / scale` at the current step and at the last applied one.
    base: Vec<f32>,
    base_prev: Vec<f32>,
    inner_obs: Vec<f32>,
    teacher_obs: Vec<f32>,
    label: Vec<f32>,
}

/// A teacher that does not fit the tracker it should label.
#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    #[error("{0}")]
    Tracker(#[from] TrackerError),
    #[error(
        "teacher: it reads {got} observations ({got_actor} of them the policy's), \
         the tracker writes {want} ({want_actor}); was it trained with another [tracker] config?"
    )]
    Shape {
        got: usize,
        got_actor: usize,
        want: usize,
        want_actor: usize,
    },
    #[error(
        "teacher: it was trained with action_offset = \"default\"; labels assume \"reference\""
    )]
    Offset,
}

impl TeacherLabelled {
    /// The teacher's tracker (`config`, its training config) with the
    /// default action offset, labelled by `teacher`.
    pub fn new(
        model: &RobotModel,
        library: impl Into<Arc<MotionLibrary>>,
        config: &TrackerConfig,
        teacher: Arc<Policy>,
        seed: u64,
    ) -> Result<Self, LabelError> {
        if config.action_offset != ActionOffset::Reference {
            return Err(LabelError::Offset);
        }
        let inner = TrackerEnv::new(
            model,
            library,
            TrackerConfig {
                action_offset: ActionOffset::Default,
                ..config.clone()
            },
            seed,
        )?;
        let (want, want_actor) = (inner.obs_dim(), inner.actor_obs_dim());
        if teacher.obs_dim() != want || teacher.actor_obs_dim() != want_actor {
            return Err(LabelError::Shape {
                got: teacher.obs_dim(),
                got_actor: teacher.actor_obs_dim(),
                want,
                want_actor,
            });
        }
        let n = inner.action_dim();
        let field = inner
            .obs_layout()
            .fields
            .iter()
            .find(|f| f.name == "prev_action")
            .expect("the tracker observes its previous action");
        let prev_action = field.offset..field.offset + field.len;
        let seat =
            Seat::new("robot", want + n, inner.action_space()).with_actor_obs_dim(want_actor);
        Ok(TeacherLabelled {
            scale: config.action_scale,
            teacher,
            ws: AcWorkspace::default(),
            seat: [seat],
            prev_action,
            base: vec![0.0; n],
            base_prev: vec![0.0; n],
            inner_obs: vec![0.0; want],
            teacher_obs: vec![0.0; want],
            label: vec![0.0; n],
            inner,
        })
    }

    /// The tracker underneath (default action offset).
    pub fn tracker(&self) -> &TrackerEnv {
        &self.inner
    }

    /// The tracker's observation size; the label follows it.
    pub fn label_offset(&self) -> usize {
        self.inner_obs.len()
    }

    fn update_base(&mut self) {
        let q_ref = &self.inner.reference_frame().joints;
        let q_d = self.inner.default_joint_pos();
        for ((b, r), d) in self.base.iter_mut().zip(q_ref).zip(q_d) {
            *b = ((r - d) / self.scale) as f32;
        }
    }

    fn write(&mut self, obs: &mut [f32]) {
        crate::env::check_len("TeacherLabelled", "observation", obs, self.seat[0].obs_dim);
        self.update_base();
        self.teacher_obs.copy_from_slice(&self.inner_obs);
        for (o, b) in self.teacher_obs[self.prev_action.clone()]
            .iter_mut()
            .zip(&self.base_prev)
        {
            *o -= b;
        }
        self.teacher
            .act_deterministic(&mut self.ws, &self.teacher_obs, &mut self.label);
        for (l, b) in self.label.iter_mut().zip(&self.base) {
            *l += b;
        }
        let k = self.inner_obs.len();
        obs[..k].copy_from_slice(&self.inner_obs);
        obs[k..].copy_from_slice(&self.label);
    }
}

impl Env for TeacherLabelled {
    fn seats(&self) -> &[Seat] {
        &self.seat
    }

    fn reset(&mut self, obs: &mut [f32]) {
        self.inner.reset(&mut self.inner_obs);
        self.update_base();
        self.base_prev.copy_from_slice(&self.base);
        self.write(obs);
    }

    fn step(&mut self, actions: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        self.base_prev.copy_from_slice(&self.base);
        self.inner.step(actions, &mut self.inner_obs, steps);
        self.write(obs);
    }

    fn diagnostics(&self, seat: usize, out: &mut Vec<f64>) {
        self.inner.diagnostics(seat, out);
    }
}
