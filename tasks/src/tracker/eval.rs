//! Evaluation: every clip from its start, randomisation off, deterministic,
//! with per-clip statistics and a per-step hook for recordings.

use super::config::TrackerConfig;
use super::env::{TrackerEnv, TrackerError};
use super::reward::{RewardTerms, Termination};
use crate::env::Env;
use nalgebra::Isometry3;
use serde::Serialize;
use std::sync::Arc;
use striker_sim::motion::MotionLibrary;
use striker_sim::physics::RobotState;
use striker_sim::robot::{RobotModel, RobotPose};

/// Seed of the evaluation env (nothing random is drawn with randomisation
/// off and clips started at 0, but the arena wants one).
const EVAL_SEED: u64 = 0;

/// One clip's evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClipEval {
    pub clip: String,
    /// Length of the clip, s.
    pub clip_duration_s: f64,
    /// Control steps the episode lasted.
    pub steps: u32,
    /// Episode length, s.
    pub seconds: f64,
    /// The episode terminated early (fell or lost the reference).
    pub fell: bool,
    /// Which rule ended it, if one did.
    pub termination: Option<Termination>,
    /// Mean over steps of the world-frame MPKPE over all links, mm.
    pub mpkpe_mm: f64,
    /// Mean over steps of the root-relative (heading-frame) MPKPE, mm.
    pub mpkpe_local_mm: f64,
    /// Mean reward per step.
    pub mean_reward: f64,
}

/// What the observer of [`evaluate`] sees: the start state (`step` 0) and
/// the state after every step. For an MCAP replay with a ghost reference,
/// open a `sim::record::Recorder` with two robots per clip (`time_s`
/// restarts at 0 on every clip's step 0) and call
/// `write_frame(time_s, &[links, reference_links])`.
pub struct EvalStep<'a> {
    pub clip: &'a str,
    pub step: u32,
    /// Episode time, s.
    pub time_s: f64,
    pub state: &'a RobotState,
    /// World poses of the robot's links.
    pub links: &'a [Isometry3<f64>],
    pub reference: &'a RobotPose,
    /// World poses of the reference's links.
    pub reference_links: &'a [Isometry3<f64>],
    /// Unweighted reward terms of the step (start state: zero action).
    pub terms: &'a RewardTerms,
    /// `[world, root-relative]` MPKPE now, mm.
    pub mpkpe_mm: [f64; 2],
}

impl<'a> EvalStep<'a> {
    fn of(env: &'a TrackerEnv) -> Self {
        EvalStep {
            clip: env.clip_name(),
            step: env.steps(),
            time_s: env.steps() as f64 * env.control_dt(),
            state: env.state(),
            links: env.link_poses(),
            reference: env.reference_pose(),
            reference_links: env.reference_link_poses(),
            terms: env.last_reward_terms(),
            mpkpe_mm: env.mpkpe_mm(),
        }
    }
}

/// Runs `policy(obs, action)` on every clip of `library` from its start,
/// for at most `config.max_episode_s` (or to the clip's end), with
/// randomisation off; `observer` sees every step (write MCAP replays
/// there). Deterministic for a deterministic policy.
pub fn evaluate(
    model: &RobotModel,
    library: impl Into<Arc<MotionLibrary>>,
    config: &TrackerConfig,
    policy: &mut dyn FnMut(&[f32], &mut [f32]),
    mut observer: Option<&mut dyn FnMut(&EvalStep)>,
) -> Result<Vec<ClipEval>, TrackerError> {
    let mut env = TrackerEnv::new(model, library, config.evaluation(), EVAL_SEED)?;
    let mut obs = vec![0.0; env.obs_dim()];
    let mut action = vec![0.0; env.action_space().dim()];
    let mut results = Vec::with_capacity(env.library().clips.len());
    for clip in 0..env.library().clips.len() {
        env.reset_to_clip(clip, 0.0, &mut obs);
        if let Some(f) = observer.as_mut() {
            f(&EvalStep::of(&env));
        }
        let (mut sums, mut reward) = ([0.0; 2], 0.0);
        let step = loop {
            policy(&obs, &mut action);
            let step = env.step_one(&action, &mut obs);
            let m = env.mpkpe_mm();
            sums[0] += m[0];
            sums[1] += m[1];
            reward += f64::from(step.reward);
            if let Some(f) = observer.as_mut() {
                f(&EvalStep::of(&env));
            }
            if step.done() {
                break step;
            }
        };
        let n = f64::from(env.steps().max(1));
        results.push(ClipEval {
            clip: env.clip_name().to_string(),
            clip_duration_s: env.library().clips[clip].duration(),
            steps: env.steps(),
            seconds: env.steps() as f64 * env.control_dt(),
            fell: step.terminated,
            termination: env.last_termination(),
            mpkpe_mm: sums[0] / n,
            mpkpe_local_mm: sums[1] / n,
            mean_reward: reward / n,
        });
    }
    Ok(results)
}
