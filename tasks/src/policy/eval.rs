//! Evaluation: run a policy's deterministic actions for a number of
//! episodes and report the returns.

use super::net::{AcWorkspace, Policy};
use crate::env::Env;
use serde::Serialize;

/// Returns of complete evaluation episodes.
#[derive(Clone, Debug, Serialize)]
pub struct EvalReport {
    pub episodes: usize,
    pub mean_return: f64,
    pub std_return: f64,
    pub min_return: f64,
    pub mean_length: f64,
}

/// Runs `episodes` episodes of `env` with the policy's deterministic action
/// (Gaussian mean, most likely choice) and reports the undiscounted returns.
pub fn evaluate(ac: &Policy, env: &mut dyn Env, episodes: usize) -> EvalReport {
    let mut ws = AcWorkspace::default();
    let mut act = |o: &[f32], a: &mut [f32]| ac.act_deterministic(&mut ws, o, a);
    evaluate_with(&mut act, env, episodes)
}

/// [`evaluate`] with any deterministic policy (`act`: observation → action).
pub fn evaluate_with(
    act: &mut dyn FnMut(&[f32], &mut [f32]),
    env: &mut dyn Env,
    episodes: usize,
) -> EvalReport {
    let mut obs = vec![0.0; env.obs_dim()];
    let mut action = vec![0.0; env.action_space().dim()];
    let (mut returns, mut lengths) = (Vec::new(), Vec::new());
    for _ in 0..episodes {
        env.reset(&mut obs);
        let (mut ret, mut len) = (0.0f64, 0usize);
        loop {
            act(&obs, &mut action);
            let s = env.step_one(&action, &mut obs);
            ret += s.reward as f64;
            len += 1;
            if s.done() {
                break;
            }
        }
        returns.push(ret);
        lengths.push(len as f64);
    }
    let n = returns.len().max(1) as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let var = returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n;
    EvalReport {
        episodes,
        mean_return: mean,
        std_return: var.sqrt(),
        min_return: returns.iter().copied().fold(f64::INFINITY, f64::min),
        mean_length: lengths.iter().sum::<f64>() / n,
    }
}
