//! [`Dagger`]: the learning half of online DAgger, shared by the local
//! job ([`super::distill`]) and the learner service (task `distill`).
//! It takes the observations the student visited, each row ending with the
//! teacher's label (a [`TeacherLabelled`](striker_tasks::latent::TeacherLabelled)
//! env's layout, as rollouts and chunks carry them), and per call:
//!
//! 1. measures the student's on-policy error on them before learning from
//!    them: `mean ‖a* − D(s, E's mean latent)‖²` (its own evaluation of
//!    the states it visited);
//! 2. appends (observation, label) pairs to the aggregation buffer (a ring
//!    of `distill.buffer` pairs);
//! 3. folds the new observations into the normaliser;
//! 4. takes `updates_per_iteration` gradient steps on minibatches drawn
//!    uniformly from the buffer, with the KL weight of the iteration.

use super::config::DistillConfig;
use super::student::{StepLog, Student};
use crate::ppo::TrainError;
use faer::{Mat, MatRef};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use striker_tasks::latent::{LatentModel, LatentWorkspace};

/// Aggregated (observation, label) pairs: a ring of fixed capacity.
struct Buffer {
    obs: Vec<f32>,
    labels: Vec<f32>,
    o: usize,
    a: usize,
    cap: usize,
    len: usize,
    head: usize,
}

impl Buffer {
    fn new(cap: usize, o: usize, a: usize) -> Self {
        Buffer {
            obs: vec![0.0; cap * o],
            labels: vec![0.0; cap * a],
            o,
            a,
            cap,
            len: 0,
            head: 0,
        }
    }

    fn push(&mut self, obs: &[f32], label: &[f32]) {
        let (o, a, h) = (self.o, self.a, self.head);
        self.obs[h * o..(h + 1) * o].copy_from_slice(obs);
        self.labels[h * a..(h + 1) * a].copy_from_slice(label);
        self.head = (h + 1) % self.cap;
        self.len = (self.len + 1).min(self.cap);
    }

    fn sample(&self, rng: &mut ChaCha8Rng, n: usize, obs: &mut Mat<f32>, labels: &mut Mat<f32>) {
        obs.resize_with(n, self.o, |_, _| 0.0);
        labels.resize_with(n, self.a, |_, _| 0.0);
        for r in 0..n {
            let i = rng.random_range(0..self.len);
            for j in 0..self.o {
                obs[(r, j)] = self.obs[i * self.o + j];
            }
            for j in 0..self.a {
                labels[(r, j)] = self.labels[i * self.a + j];
            }
        }
    }
}

/// What one [`Dagger::learn`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct DaggerLog {
    /// Iterations so far, this one included.
    pub iteration: usize,
    /// Rows taken in.
    pub samples: usize,
    /// The student's deterministic on-policy error on the new rows before
    /// the update, action units².
    pub on_policy_error: f64,
    /// Means over the update's gradient steps.
    pub recon: f64,
    pub kl: f64,
    pub grad_norm: f64,
    pub kl_weight: f64,
    /// Pairs held after the update.
    pub buffer: usize,
}

/// The student, its aggregation buffer and the schedule (module docs).
pub struct Dagger {
    pub student: Student,
    pub config: DistillConfig,
    buffer: Buffer,
    /// Iterations done (the KL anneal's clock).
    pub iteration: usize,
    ws: LatentWorkspace,
    act: Vec<f32>,
    fresh: Vec<f32>,
    mb_obs: Mat<f32>,
    mb_lab: Mat<f32>,
}

impl Dagger {
    /// `model` trained with `config`'s optimiser settings and buffer.
    pub fn new(model: LatentModel, config: DistillConfig) -> Self {
        let (o, a) = (model.manifest.obs_dim, model.manifest.action_dim);
        Dagger {
            buffer: Buffer::new(config.buffer, o, a),
            student: Student::new(model, config.learning_rate),
            config,
            iteration: 0,
            ws: LatentWorkspace::default(),
            act: Vec::new(),
            fresh: Vec::new(),
            mb_obs: Mat::new(),
            mb_lab: Mat::new(),
        }
    }

    pub fn model(&self) -> &LatentModel {
        &self.student.model
    }

    /// Pairs held.
    pub fn buffered(&self) -> usize {
        self.buffer.len
    }

    /// Does the teacher act in this iteration (the teacher-forcing warm start)?
    pub fn teacher_acting(&self) -> bool {
        self.iteration < self.config.teacher_forcing_iterations
    }

    /// One iteration on `rows` (row-major `[B, width]`, the student's
    /// observation first, the label in the last `action_dim` columns).
    pub fn learn(
        &mut self,
        rows: &[f32],
        width: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<DaggerLog, TrainError> {
        let m = &self.student.model.manifest;
        let (o, a) = (m.obs_dim, m.action_dim);
        assert!(
            width >= o + a && rows.len().is_multiple_of(width),
            "rows of width {width}"
        );
        let b = rows.len() / width;
        let label_at = width - a;
        self.act.resize(b * a, 0.0);
        self.student
            .model
            .act_encoded(&mut self.ws, rows, width, &mut self.act);
        let mut err = 0.0f64;
        self.fresh.clear();
        for (row, act) in rows.chunks(width).zip(self.act.chunks(a)) {
            let label = &row[label_at..];
            err += act
                .iter()
                .zip(label)
                .map(|(x, y)| ((x - y) as f64).powi(2))
                .sum::<f64>();
            self.buffer.push(&row[..o], label);
            self.fresh.extend_from_slice(&row[..o]);
        }
        self.student
            .model
            .obs_norm
            .observe(MatRef::from_row_major_slice(&self.fresh, b, o));
        let kl_weight = self.config.kl_weight_at(self.iteration);
        let mut sum = StepLog::default();
        let c = &self.config;
        for _ in 0..c.updates_per_iteration {
            self.buffer
                .sample(rng, c.minibatch, &mut self.mb_obs, &mut self.mb_lab);
            let s = self.student.step(
                self.mb_obs.as_ref(),
                self.mb_lab.as_ref(),
                kl_weight as f32,
                c.max_grad_norm,
                rng,
            );
            if !(s.recon.is_finite() && s.grad_norm.is_finite()) {
                return Err(TrainError::Update(format!(
                    "distill iteration {}: reconstruction {} / gradient norm {} not finite",
                    self.iteration, s.recon, s.grad_norm
                )));
            }
            sum.recon += s.recon;
            sum.kl += s.kl;
            sum.grad_norm += s.grad_norm;
        }
        self.iteration += 1;
        let u = c.updates_per_iteration as f64;
        Ok(DaggerLog {
            iteration: self.iteration,
            samples: b,
            on_policy_error: err / b.max(1) as f64,
            recon: sum.recon / u,
            kl: sum.kl / u,
            grad_norm: sum.grad_norm / u,
            kl_weight,
            buffer: self.buffer.len,
        })
    }
}
