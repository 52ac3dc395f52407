//! PPO on the classic-control checks: CartPole-v1 and Pendulum-v1 with
//! fixed presets, a step budget and a final evaluation over 100 episodes.
//! `striker train cartpole|pendulum` runs these.

use crate::ppo::{IterationLog, PpoConfig, Schedule, TrainError, Trainer};
use serde::Serialize;
use std::time::Instant;
use striker_tasks::Classic;
use striker_tasks::policy::{EvalReport, evaluate};
use striker_tasks::rollout::VecEnv;

/// PPO settings that solve `task` (rsl_rl's algorithm; sizes and rates
/// chosen for these small problems).
pub fn preset(task: Classic) -> PpoConfig {
    match task {
        Classic::CartPole => PpoConfig {
            num_envs: 8,
            steps_per_env: 128,
            epochs: 4,
            minibatches: 4,
            entropy_coef: 0.01,
            value_coef: 0.5,
            max_grad_norm: 0.5,
            learning_rate: 1e-3,
            schedule: Schedule::Adaptive,
            normalize_observations: false,
            actor_hidden: vec![64, 64],
            critic_hidden: vec![64, 64],
            activation: "tanh".into(),
            ..PpoConfig::default()
        },
        Classic::Pendulum => PpoConfig {
            num_envs: 8,
            steps_per_env: 256,
            epochs: 10,
            minibatches: 8,
            entropy_coef: 0.0,
            value_coef: 0.5,
            max_grad_norm: 0.5,
            learning_rate: 1e-3,
            schedule: Schedule::Adaptive,
            normalize_observations: true,
            init_noise_std: 1.0,
            actor_hidden: vec![64, 64],
            critic_hidden: vec![64, 64],
            activation: "tanh".into(),
            ..PpoConfig::default()
        },
    }
}

/// A finished classic-control run.
#[derive(Clone, Debug, Serialize)]
pub struct ClassicReport {
    pub task: Classic,
    pub seed: u64,
    pub env_steps: u64,
    pub wall_s: f64,
    /// One entry per iteration.
    pub curve: Vec<IterationLog>,
    /// Deterministic policy over 100 fresh episodes.
    pub eval: EvalReport,
}

/// Trains `task` for at least `steps` environment steps (whole
/// iterations), then evaluates over 100 episodes. `on_iter` sees each log.
pub fn train_classic(
    task: Classic,
    config: PpoConfig,
    steps: u64,
    seed: u64,
    mut on_iter: impl FnMut(&IterationLog),
) -> Result<(ClassicReport, Trainer), TrainError> {
    let start = Instant::now();
    let envs = (0..config.num_envs).map(|i| task.env(seed, i)).collect();
    let vec_env = VecEnv::new(envs, config.env_threads);
    let mut trainer = Trainer::new(config, vec_env, seed)?;
    let mut curve = Vec::new();
    while trainer.env_steps < steps {
        let log = trainer.iterate()?;
        on_iter(&log);
        curve.push(log);
    }
    let mut eval_env = task.env(seed ^ 0x5eed_e7a1, usize::MAX);
    let eval = evaluate(&trainer.ac.policy, eval_env.as_mut(), 100);
    Ok((
        ClassicReport {
            task,
            seed,
            env_steps: trainer.env_steps,
            wall_s: start.elapsed().as_secs_f64(),
            curve,
            eval,
        },
        trainer,
    ))
}
