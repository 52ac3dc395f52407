//! The thesis check of the latent space: random strategies that act
//! through the frozen decoder keep the robot upright far more often than
//! random joint targets do.
//!
//! From the arena's standing spawn (one robot, randomisation off), each
//! strategy acts for `seconds`:
//!
//! | strategy | action |
//! |---|---|
//! | `prior` | `D(s, z)`, `z ~ P(·\|s)` drawn every control step (PULSE's random prior policy) |
//! | `prior_mean` | `D(s, μ_P(s))`, the prior's mean every step |
//! | `sphere` | `D(s, z)`, `z` uniform on the unit sphere, redrawn every 0.2–1 s (uniform) and held |
//! | `raw` | `a ~ N(0, σ²)` per joint and step: PPO's initial policy on raw joint targets |
//!
//! with `q* = q_default + action_scale · a` in every case. An episode
//! falls when the arena's fall rule fires (a non-foot link on the ground).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use striker_nn::init::standard_normal;
use striker_sim::arena::{Arena, ArenaConfig, ArenaError, Controller, EndReason};
use striker_sim::robot::RobotModel;
use striker_tasks::latent::LatentPolicy;

/// One strategy's figures.
#[derive(Clone, Debug, Serialize)]
pub struct StrategyReport {
    pub strategy: String,
    pub episodes: usize,
    pub fall_rate: f64,
    /// Mean time to fall over the episodes that fell, s (NaN if none fell).
    pub mean_time_to_fall_s: f64,
    /// Mean time upright over all episodes (capped at the horizon), s.
    pub mean_upright_s: f64,
}

/// Runs the three strategies for `episodes` episodes of `seconds` each.
pub fn random_strategies(
    model: &RobotModel,
    arena: &ArenaConfig,
    latent: &mut LatentPolicy,
    raw_std: f64,
    episodes: usize,
    seconds: f64,
    seed: u64,
) -> Result<Vec<StrategyReport>, ArenaError> {
    let mut cfg = arena.clone();
    cfg.robots = 1;
    cfg.randomization.enabled = false;
    let scale = latent.model().manifest.action_scale;
    let mut out = Vec::new();
    for (k, name) in ["prior", "prior_mean", "sphere", "raw"]
        .into_iter()
        .enumerate()
    {
        let mut env = Arena::new(model, cfg.clone(), seed)?;
        env.set_controller(0, Controller::Policy);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (k as u64 + 1).wrapping_mul(0x9E37_79B9));
        let steps = (seconds / env.control_dt()).round() as usize;
        let (mut falls, mut fall_time, mut upright) = (0usize, 0.0, 0.0);
        let n = model.num_joints();
        let d = latent.latent_dim();
        let q_d = env.default_joint_pos().to_vec();
        for _ in 0..episodes {
            env.reset();
            let mut prev = vec![0.0f64; n];
            let (mut z, mut hold) = (vec![0.0f32; d], 0usize);
            let mut action = vec![0.0f32; n];
            let mut s = Vec::new();
            let mut t_end = seconds;
            for step in 0..steps {
                s.clear();
                env.observe(0, &prev, &mut s);
                s.truncate(latent.prop_dim());
                match name {
                    "raw" => action
                        .iter_mut()
                        .for_each(|a| *a = (raw_std * standard_normal(&mut rng)) as f32),
                    "prior" => {
                        latent.sample_prior(&s, &mut rng, &mut z);
                        latent.decode(&s, &z, &mut action);
                    }
                    "prior_mean" => {
                        latent.residual_latent(&s, &vec![0.0; d], &[], &mut z);
                        latent.decode(&s, &z, &mut action);
                    }
                    _ => {
                        if hold == 0 {
                            z.iter_mut()
                                .for_each(|x| *x = standard_normal(&mut rng) as f32);
                            let held: f64 = rng.random_range(0.2..1.0);
                            hold = (held / env.control_dt()).round().max(1.0) as usize;
                        }
                        hold -= 1;
                        latent.decode(&s, &z, &mut action);
                    }
                }
                let targets: Vec<f64> = action
                    .iter()
                    .zip(&q_d)
                    .map(|(a, q)| q + scale * f64::from(*a))
                    .collect();
                prev.iter_mut()
                    .zip(&action)
                    .for_each(|(p, a)| *p = f64::from(*a));
                let info = env.step(&[&targets])?;
                if info.end.is_some_and(|e| e.reason == EndReason::Fall) {
                    t_end = (step + 1) as f64 * env.control_dt();
                    falls += 1;
                    fall_time += t_end;
                    break;
                }
            }
            upright += t_end;
        }
        let e = episodes.max(1) as f64;
        out.push(StrategyReport {
            strategy: name.to_string(),
            episodes,
            fall_rate: falls as f64 / e,
            mean_time_to_fall_s: if falls > 0 {
                fall_time / falls as f64
            } else {
                f64::NAN
            },
            mean_upright_s: upright / e,
        });
    }
    Ok(out)
}
