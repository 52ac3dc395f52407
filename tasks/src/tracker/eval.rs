//! Evaluation, randomisation off, deterministic.
//!
//! - [`evaluate`]: every clip from its start, per-clip statistics and a
//!   per-step hook for recordings (the training job's progress signal, on
//!   the clips it trains on).
//! - [`evaluate_windows`] and [`evaluate_sets`] (`striker eval tracker`):
//!   per clip, one window from t = 0 and [`EvalConfig::random_windows`]
//!   from seeded random start times, for the policy and for the zero
//!   action (with `action_offset = "reference"` it replays the clip's
//!   joint targets: the trivial baseline), on labelled sets of clips
//!   ([`ClipSet`]: train, held-out, given).
//!
//! **Figures** ([`EvalFigures`]) over a set of windows `w`, each asking for
//! `N_w` control steps (the window's length, or to the clip's end) and
//! lasting `n_w ≤ N_w` (`n_w < N_w` only when it terminated early, a
//! "fall": any termination rule), with world-frame MPKPE `e_{w,i}` after
//! step `i`:
//!
//! | figure | definition |
//! |---|---|
//! | `fall_rate` | windows that terminated early / windows |
//! | `completed` | mean over windows of `n_w / N_w` |
//! | `mpkpe_pre_fall_mm` | `Σ_w Σ_{i≤n_w} e_{w,i} / Σ_w n_w`: only the steps before the fall (flatters a policy that falls) |
//! | `mpkpe_all_mm` | `Σ_w (Σ_{i≤n_w} e_{w,i} + (N_w − n_w) · max(P, e_{w,n_w})) / Σ_w N_w`, `P` = [`EvalConfig::fall_penalty_mm`]: every step after a fall counts at the penalty (or at the error at the fall, if larger) |
//! | `mpkpe_local_pre_fall_mm` | as `mpkpe_pre_fall_mm`, root-relative in the heading frame |
//! | `mean_reward` | reward per step run |

use super::config::{ActionOffset, EvalConfig, TrackerConfig};
use super::env::{TrackerEnv, TrackerError};
use super::reward::{RewardTerms, Termination};
use crate::env::Env;
use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::fmt::Write as _;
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
        let r = rollout(
            &mut env,
            clip,
            0.0,
            &mut obs,
            &mut action,
            policy,
            observer.as_deref_mut(),
        );
        let n = f64::from(r.steps.max(1));
        results.push(ClipEval {
            clip: env.clip_name().to_string(),
            clip_duration_s: env.library().clips[clip].duration(),
            steps: r.steps,
            seconds: f64::from(r.steps) * env.control_dt(),
            fell: r.terminated,
            termination: r.termination,
            mpkpe_mm: r.mpkpe_sum[0] / n,
            mpkpe_local_mm: r.mpkpe_sum[1] / n,
            mean_reward: r.reward_sum / n,
        });
    }
    Ok(results)
}

/// What one episode of [`rollout`] adds up.
struct Rollout {
    /// Control steps run (a rejected non-finite action is not one).
    steps: u32,
    terminated: bool,
    termination: Option<Termination>,
    /// `[world, root-relative]` MPKPE summed over the steps run, mm.
    mpkpe_sum: [f64; 2],
    /// World MPKPE after the last step run, mm.
    last_mpkpe: f64,
    reward_sum: f64,
}

/// One episode on `clip` from `start_s` until it terminates or is truncated.
fn rollout<'o>(
    env: &mut TrackerEnv,
    clip: usize,
    start_s: f64,
    obs: &mut [f32],
    action: &mut [f32],
    policy: &mut dyn FnMut(&[f32], &mut [f32]),
    mut observer: Option<&mut (dyn FnMut(&EvalStep) + 'o)>,
) -> Rollout {
    env.reset_to_clip(clip, start_s, obs);
    if let Some(f) = observer.as_mut() {
        f(&EvalStep::of(env));
    }
    let mut r = Rollout {
        steps: 0,
        terminated: false,
        termination: None,
        mpkpe_sum: [0.0; 2],
        last_mpkpe: env.mpkpe_mm()[0],
        reward_sum: 0.0,
    };
    loop {
        policy(obs, action);
        let step = env.step_one(action, obs);
        if env.steps() > r.steps {
            r.steps = env.steps();
            let m = env.mpkpe_mm();
            r.mpkpe_sum[0] += m[0];
            r.mpkpe_sum[1] += m[1];
            r.last_mpkpe = m[0];
            r.reward_sum += f64::from(step.reward);
        }
        if let Some(f) = observer.as_mut() {
            f(&EvalStep::of(env));
        }
        if step.done() {
            r.terminated = step.terminated;
            r.termination = env.last_termination();
            return r;
        }
    }
}

/// Which clips a clip belongs to in an evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClipSet {
    /// Clips the run trained on (the built-in training split).
    Train,
    /// Clips the run never trained on (the built-in held-out split).
    HeldOut,
    /// Clips from a user-given source (`--motions`); held out unless the
    /// run's record says it trained on them ([`ClipReport::trained_on`]).
    Given,
}

impl ClipSet {
    /// The set's name in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            ClipSet::Train => "train",
            ClipSet::HeldOut => "held_out",
            ClipSet::Given => "given",
        }
    }
}

/// One evaluation window of one clip under one policy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowEval {
    /// Where in the clip the window starts, s.
    pub start_s: f64,
    /// Control steps the window asks for, `N`: its length
    /// ([`EvalConfig::window_s`]) or to the clip's end, whichever is first.
    pub window_steps: u32,
    /// Control steps run, `n ≤ N` (`n < N` only after a fall).
    pub steps: u32,
    /// The episode terminated early (any termination rule).
    pub fell: bool,
    /// Which rule ended it, if one did.
    pub termination: Option<Termination>,
    /// Sum of world MPKPE over the steps run, mm.
    pub mpkpe_sum_mm: f64,
    /// Sum over the window's `N` steps with the fall counted (module
    /// docs), mm.
    pub mpkpe_all_sum_mm: f64,
    /// Sum of root-relative MPKPE over the steps run, mm.
    pub mpkpe_local_sum_mm: f64,
    /// Sum of rewards over the steps run.
    pub reward_sum: f64,
}

/// Fall rate, completed fraction and MPKPEs over a set of windows (module
/// docs for the definitions).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct EvalFigures {
    pub windows: usize,
    pub fall_rate: f64,
    pub completed: f64,
    pub mpkpe_pre_fall_mm: f64,
    pub mpkpe_all_mm: f64,
    pub mpkpe_local_pre_fall_mm: f64,
    pub mean_reward: f64,
}

impl EvalFigures {
    /// The figures of `windows` (all zero for none).
    pub fn of<'a>(windows: impl IntoIterator<Item = &'a WindowEval>) -> EvalFigures {
        let (mut n, mut falls, mut completed) = (0usize, 0usize, 0.0);
        let (mut run, mut asked) = (0u64, 0u64);
        let (mut pre, mut all, mut local, mut reward) = (0.0, 0.0, 0.0, 0.0);
        for w in windows {
            n += 1;
            falls += usize::from(w.fell);
            completed += f64::from(w.steps) / f64::from(w.window_steps.max(1));
            run += u64::from(w.steps);
            asked += u64::from(w.window_steps);
            pre += w.mpkpe_sum_mm;
            all += w.mpkpe_all_sum_mm;
            local += w.mpkpe_local_sum_mm;
            reward += w.reward_sum;
        }
        if n == 0 {
            return EvalFigures::default();
        }
        let per = |sum: f64, count: u64| sum / count.max(1) as f64;
        EvalFigures {
            windows: n,
            fall_rate: falls as f64 / n as f64,
            completed: completed / n as f64,
            mpkpe_pre_fall_mm: per(pre, run),
            mpkpe_all_mm: per(all, asked),
            mpkpe_local_pre_fall_mm: per(local, run),
            mean_reward: per(reward, run),
        }
    }
}

/// One clip's windows under one policy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClipWindows {
    pub clip: String,
    /// Length of the clip, s.
    pub clip_duration_s: f64,
    pub windows: Vec<WindowEval>,
}

/// The window start times of a clip: 0, then `eval.random_windows` times
/// uniform in `[0, max(0, duration − eval.start_margin_s)]` from a ChaCha8
/// RNG seeded with `eval.seed` mixed with the clip's name (FNV-1a), so a
/// clip gets the same windows in whatever library or order it comes.
pub fn window_starts(eval: &EvalConfig, clip_name: &str, duration_s: f64) -> Vec<f64> {
    let name_hash = clip_name.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    let mut rng = ChaCha8Rng::seed_from_u64(eval.seed ^ name_hash);
    let span = duration_s - eval.start_margin_s;
    std::iter::once(0.0)
        .chain((0..eval.random_windows).map(|_| {
            if span > 0.0 {
                rng.random_range(0.0..span)
            } else {
                0.0
            }
        }))
        .collect()
}

/// Runs `policy` on the windows of [`window_starts`] of every clip of
/// `library`, randomisation off, each window as an episode truncated after
/// `config.eval.window_s` or at the clip's end. Deterministic for a
/// deterministic policy and a seed.
pub fn evaluate_windows(
    model: &RobotModel,
    library: impl Into<Arc<MotionLibrary>>,
    config: &TrackerConfig,
    policy: &mut dyn FnMut(&[f32], &mut [f32]),
) -> Result<Vec<ClipWindows>, TrackerError> {
    let eval = config.eval.clone();
    let cfg = TrackerConfig {
        max_episode_s: eval.window_s,
        ..config.evaluation()
    };
    let mut env = TrackerEnv::new(model, library, cfg, EVAL_SEED)?;
    let mut obs = vec![0.0; env.obs_dim()];
    let mut action = vec![0.0; env.action_space().dim()];
    let (dt, horizon) = (env.control_dt(), env.horizon_steps());
    let mut out = Vec::with_capacity(env.library().clips.len());
    for clip in 0..env.library().clips.len() {
        let (name, duration) = {
            let c = &env.library().clips[clip];
            (c.name.clone(), c.duration())
        };
        let mut windows = Vec::new();
        for start in window_starts(&eval, &name, duration) {
            let r = rollout(&mut env, clip, start, &mut obs, &mut action, policy, None);
            // Steps to the clip's end: the env's own truncation test.
            let t0 = env.start_time();
            let mut to_end = 1;
            while t0 + f64::from(to_end) * dt < duration - 1e-9 && to_end < horizon {
                to_end += 1;
            }
            let asked = if r.terminated {
                horizon.min(to_end).max(r.steps)
            } else {
                r.steps
            };
            let missed = f64::from(asked - r.steps);
            windows.push(WindowEval {
                start_s: t0,
                window_steps: asked,
                steps: r.steps,
                fell: r.terminated,
                termination: r.termination,
                mpkpe_sum_mm: r.mpkpe_sum[0],
                mpkpe_all_sum_mm: r.mpkpe_sum[0] + missed * eval.fall_penalty_mm.max(r.last_mpkpe),
                mpkpe_local_sum_mm: r.mpkpe_sum[1],
                reward_sum: r.reward_sum,
            });
        }
        out.push(ClipWindows {
            clip: name,
            clip_duration_s: duration,
            windows,
        });
    }
    Ok(out)
}

/// One clip in [`EvalReport`]: the policy's windows and the zero action's
/// on the same start times.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClipReport {
    pub clip: String,
    pub set: ClipSet,
    /// Length of the clip, s.
    pub clip_duration_s: f64,
    /// Whether the run's record of its training clips names this clip
    /// (`None`: the run keeps no record).
    pub trained_on: Option<bool>,
    pub policy: EvalFigures,
    pub zero_action: EvalFigures,
    pub policy_windows: Vec<WindowEval>,
    pub zero_action_windows: Vec<WindowEval>,
}

/// The figures of one set of clips (or of all of them, `set` None).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SetReport {
    pub set: Option<ClipSet>,
    pub clips: usize,
    pub policy: EvalFigures,
    pub zero_action: EvalFigures,
}

/// What `striker eval tracker` reports: per clip and per set, the policy
/// beside the zero-action baseline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalReport {
    /// What a zero action commands: "reference" (replays the clip's joint
    /// targets) or "default" (holds the spawn keyframe).
    pub action_offset: ActionOffset,
    /// Windows, seed and fall penalty.
    pub eval: EvalConfig,
    /// Per set, in the order given, then `set: None` over every clip.
    pub sets: Vec<SetReport>,
    pub clips: Vec<ClipReport>,
    /// Clips a held-out or given set names that the run's record says it
    /// trained on.
    pub leaked: Vec<String>,
}

/// Evaluates `policy` and the zero action on the windows of every clip of
/// each labelled library. `trained`: the names of the clips the run trained
/// on, if it keeps a record; a held-out or given clip it names is listed
/// in [`EvalReport::leaked`].
pub fn evaluate_sets(
    model: &RobotModel,
    sets: &[(ClipSet, MotionLibrary)],
    config: &TrackerConfig,
    policy: &mut dyn FnMut(&[f32], &mut [f32]),
    trained: Option<&[String]>,
) -> Result<EvalReport, TrackerError> {
    let mut clips = Vec::new();
    let mut zero = |_: &[f32], a: &mut [f32]| a.fill(0.0);
    for (set, library) in sets {
        let library = Arc::new(library.clone());
        let by_policy = evaluate_windows(model, library.clone(), config, policy)?;
        let by_zero = evaluate_windows(model, library, config, &mut zero)?;
        for (p, z) in by_policy.into_iter().zip(by_zero) {
            clips.push(ClipReport {
                trained_on: trained.map(|t| t.contains(&p.clip)),
                set: *set,
                policy: EvalFigures::of(&p.windows),
                zero_action: EvalFigures::of(&z.windows),
                clip: p.clip,
                clip_duration_s: p.clip_duration_s,
                policy_windows: p.windows,
                zero_action_windows: z.windows,
            });
        }
    }
    let summary = |set: Option<ClipSet>| {
        let of = |c: &&ClipReport| set.is_none_or(|s| c.set == s);
        SetReport {
            set,
            clips: clips.iter().filter(of).count(),
            policy: EvalFigures::of(clips.iter().filter(of).flat_map(|c| &c.policy_windows)),
            zero_action: EvalFigures::of(
                clips.iter().filter(of).flat_map(|c| &c.zero_action_windows),
            ),
        }
    };
    let mut order: Vec<ClipSet> = Vec::new();
    for (s, _) in sets {
        if !order.contains(s) {
            order.push(*s);
        }
    }
    let mut summaries: Vec<SetReport> = order.into_iter().map(|s| summary(Some(s))).collect();
    summaries.push(summary(None));
    let leaked = clips
        .iter()
        .filter(|c| c.set != ClipSet::Train && c.trained_on == Some(true))
        .map(|c| c.clip.clone())
        .collect();
    Ok(EvalReport {
        action_offset: config.action_offset,
        eval: config.eval.clone(),
        sets: summaries,
        clips,
        leaked,
    })
}

impl EvalReport {
    /// The report as a text table: one row per clip, then one per set and
    /// one over all clips, policy beside the zero action, and a legend
    /// with the definitions.
    pub fn table(&self) -> String {
        let mut t = String::new();
        let block = format!(
            "{:>5} {:>5} {:>9} {:>9}",
            "fall", "done", "pre-fall", "all-steps"
        );
        let over = format!(
            "{:8} {:24} {:>7} {:>4} | {:^31} | {:^31}",
            "", "", "", "", "policy", "zero action"
        );
        let _ = writeln!(t, "{}", over.trim_end());
        let _ = writeln!(
            t,
            "{:8} {:24} {:>7} {:>4} | {block} | {block}",
            "set", "clip", "trained", "win"
        );
        let row = |t: &mut String, cells: [&str; 3], n: usize, p: &EvalFigures, z: &EvalFigures| {
            let f = |e: &EvalFigures| {
                format!(
                    "{:5.2} {:5.2} {:9.1} {:9.1}",
                    e.fall_rate, e.completed, e.mpkpe_pre_fall_mm, e.mpkpe_all_mm
                )
            };
            let [set, clip, trained] = cells;
            let _ = writeln!(
                t,
                "{set:8} {clip:24} {trained:>7} {n:>4} | {} | {}",
                f(p),
                f(z)
            );
        };
        for c in &self.clips {
            let trained = match c.trained_on {
                Some(true) => "yes",
                Some(false) => "no",
                None => "?",
            };
            let cells = [c.set.name(), c.clip.as_str(), trained];
            row(&mut t, cells, c.policy.windows, &c.policy, &c.zero_action);
        }
        for s in &self.sets {
            let set = s.set.map_or("all", ClipSet::name);
            let clips = format!("({} clips)", s.clips);
            row(
                &mut t,
                [set, &clips, ""],
                s.policy.windows,
                &s.policy,
                &s.zero_action,
            );
        }
        let e = &self.eval;
        let zero = match self.action_offset {
            ActionOffset::Reference => {
                "replays the clip's joint targets (action_offset = reference)"
            }
            ActionOffset::Default => "holds the spawn keyframe (action_offset = default)",
        };
        let legend = [
            format!(
                "windows per clip: t = 0 and {} random starts in [0, duration - {} s] (seed {}), \
                 each up to {} s or to the clip's end; randomisation off",
                e.random_windows, e.start_margin_s, e.seed, e.window_s
            ),
            "fall: windows that terminated early (any rule); done: mean fraction of the window \
             run; trained: the run's clips.json names the clip (?: no record)"
                .to_string(),
            format!(
                "MPKPE (world frame, mm) pre-fall: over the steps before the fall only; all-steps: \
                 over every step of the windows, each step after a fall counted at max({} mm, MPKPE \
                 at the fall)",
                e.fall_penalty_mm
            ),
            format!("zero action: {zero}"),
        ];
        for line in legend {
            let _ = writeln!(t, "{line}");
        }
        if !self.leaked.is_empty() {
            let _ = writeln!(
                t,
                "WARNING: the run trained on held-out/given clips: {}",
                self.leaked.join(", ")
            );
        }
        t
    }
}
