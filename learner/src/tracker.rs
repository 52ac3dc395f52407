//! `striker train tracker`: PPO on [`TrackerEnv`]s for a wall-clock budget,
//! writing a run folder people and scripts can read:
//!
//! | file | content |
//! |---|---|
//! | `config.toml` | the effective configuration of the run (written by the caller) |
//! | `clips.json` | [`TRAINED_CLIPS_FILE`]: the names of the clips the run trains on, `{"clips": [...]}` |
//! | `train.csv` | one row per PPO iteration ([`IterationLog`] fields + reward terms) |
//! | `eval.csv` | one row per evaluation: env steps, mean MPKPE (mm), fall rate, mean episode length (s) |
//! | `eval_{iteration}.json` | per-clip [`ClipEval`]s of each evaluation |
//! | `curves.png` | return, episode length, MPKPE and fall rate against env steps |
//! | `checkpoints/iter_NNNNNN.safetensors`, `checkpoints/latest.safetensors` | actor, critic, normaliser, Adam states; metadata `run.iteration`, `run.env_steps`, `run.wall_s` |
//! | `replays/{clip}.mcap` | the final evaluation rollouts, robot and reference, for Foxglove |
//!
//! Evaluation (every `eval_every` iterations and at the end) runs every
//! clip of the training library from its start, randomisation off, with
//! the policy's mean action: a progress signal, not the result.
//! [`evaluate_run`] is the honest evaluation ([`evaluate_sets`]: held-out
//! clips, random start times, falls counted, the zero-action baseline).

use crate::plot::{Line, Series, curves_png, moving_mean};
use crate::ppo::{ActorCritic, IterationLog, PpoConfig, TrainError, Trainer};
use nalgebra::Isometry3;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use striker_nn::{Checkpoint, CheckpointError};
use striker_sim::motion::MotionLibrary;
use striker_sim::record::{RecordError, Recorder, RobotVisual};
use striker_sim::robot::RobotModel;
use striker_tasks::Env;
use striker_tasks::policy::{AcWorkspace, Policy};
use striker_tasks::rollout::VecEnv;
use striker_tasks::tracker::{
    ClipEval, ClipSet, EvalReport, EvalStep, TrackerConfig, TrackerEnv, TrackerError, evaluate,
    evaluate_sets,
};

/// What a training job is told.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    pub run_dir: PathBuf,
    pub minutes: f64,
    pub seed: u64,
    /// Iterations between evaluations (and checkpoints).
    pub eval_every: usize,
    /// Continue from `run_dir/checkpoints/latest.safetensors`.
    pub resume: bool,
    /// Stop after this many environment steps, if sooner than `minutes`
    /// (budgets that do not depend on the machine's load).
    pub max_env_steps: Option<u64>,
}

/// Summary of one evaluation over the library.
#[derive(Clone, Debug, Serialize)]
pub struct EvalSummary {
    pub iteration: usize,
    pub env_steps: u64,
    pub mean_mpkpe_mm: f64,
    pub fall_rate: f64,
    pub mean_episode_s: f64,
    pub clips: Vec<ClipEval>,
}

/// The file of a run folder that names the clips the run trains on.
pub const TRAINED_CLIPS_FILE: &str = "clips.json";

#[derive(Serialize, serde::Deserialize)]
struct TrainedClips {
    clips: Vec<String>,
}

/// The clips a run trained on, from its [`TRAINED_CLIPS_FILE`] (`None` if
/// the run has none: runs from before the record).
pub fn read_trained_clips(run_dir: &Path) -> Result<Option<Vec<String>>, JobError> {
    let p = run_dir.join(TRAINED_CLIPS_FILE);
    if !p.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).map_err(io(&p))?;
    let t: TrainedClips = serde_json::from_str(&text).map_err(|e| JobError::Io {
        path: p.clone(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })?;
    Ok(Some(t.clips))
}

/// [`evaluate_run`]'s result: which checkpoint, and the report.
#[derive(Clone, Debug, Serialize)]
pub struct RunEval {
    pub iteration: usize,
    pub env_steps: u64,
    #[serde(flatten)]
    pub report: EvalReport,
}

/// The job's report.
#[derive(Clone, Debug, Serialize)]
pub struct TrainSummary {
    pub run_dir: PathBuf,
    pub iterations: usize,
    pub env_steps: u64,
    pub wall_s: f64,
    pub steps_per_s: f64,
    pub first_eval: EvalSummary,
    pub last_eval: EvalSummary,
}

/// Errors of a training job, naming the file where one is involved.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error("{0}")]
    Tracker(#[from] TrackerError),
    #[error("{0}")]
    Train(#[from] TrainError),
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] CheckpointError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("replay: {0}")]
    Record(#[from] RecordError),
    #[error("{path}: {message}")]
    Plot { path: PathBuf, message: String },
    #[error("--resume: {0} has no checkpoint to resume from")]
    NoCheckpoint(PathBuf),
    #[error("{0}")]
    Config(String),
}

pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> JobError + '_ {
    move |source| JobError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Progress callback payload.
pub enum Progress<'a> {
    Iteration(&'a IterationLog),
    Eval(&'a EvalSummary),
}

/// Trains until `minutes` of wall time have passed (whole iterations, at
/// least one).
pub fn train(
    model: &RobotModel,
    library: MotionLibrary,
    tracker: &TrackerConfig,
    ppo: &PpoConfig,
    opts: &TrainOptions,
    mut progress: impl FnMut(Progress<'_>),
) -> Result<TrainSummary, JobError> {
    let start = Instant::now();
    let library = Arc::new(library);
    let ck_dir = opts.run_dir.join("checkpoints");
    std::fs::create_dir_all(&ck_dir).map_err(io(&ck_dir))?;
    let record = opts.run_dir.join(TRAINED_CLIPS_FILE);
    let names = TrainedClips {
        clips: library.clips.iter().map(|c| c.name.clone()).collect(),
    };
    let text = serde_json::to_string_pretty(&names).expect("names serialise");
    std::fs::write(&record, text).map_err(io(&record))?;
    let envs = (0..ppo.num_envs)
        .map(|i| {
            let seed = striker_tasks::registry::env_seed(opts.seed, i);
            TrackerEnv::new(model, library.clone(), tracker.clone(), seed)
                .map(|e| Box::new(e) as Box<dyn Env>)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut trainer = Trainer::new(ppo.clone(), VecEnv::new(envs, ppo.env_threads), opts.seed)?;
    let latest = ck_dir.join("latest.safetensors");
    let mut wall_before = 0.0;
    if opts.resume {
        if !latest.is_file() {
            return Err(JobError::NoCheckpoint(opts.run_dir.clone()));
        }
        let ck = Checkpoint::load(&latest)?;
        trainer.ac.load(&ck)?;
        let meta = |k: &str| {
            ck.metadata(k)
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or(0.0)
        };
        trainer.iteration = meta("run.iteration") as usize;
        trainer.env_steps = meta("run.env_steps") as u64;
        wall_before = meta("run.wall_s");
    }
    let csv_path = opts.run_dir.join("train.csv");
    let eval_path = opts.run_dir.join("eval.csv");
    let mut csv = csv_file(&csv_path, opts.resume, &train_header())?;
    let mut eval_csv = csv_file(
        &eval_path,
        opts.resume,
        "iteration,env_steps,mean_mpkpe_mm,fall_rate,mean_episode_s",
    )?;
    let eval_now = |ac: &ActorCritic, it: usize, steps: u64, record: Option<&Path>| {
        run_eval(model, library.clone(), tracker, ac, it, steps, record)
    };
    let first_eval = eval_now(&trainer.ac, trainer.iteration, trainer.env_steps, None)?;
    progress(Progress::Eval(&first_eval));
    write_eval(&opts.run_dir, &mut eval_csv, &first_eval)?;
    let budget = opts.minutes * 60.0;
    loop {
        let log = trainer.iterate()?;
        progress(Progress::Iteration(&log));
        let terms = mean_terms(trainer.env());
        writeln!(
            csv,
            "{}",
            train_row(&log, wall_before + start.elapsed().as_secs_f64(), &terms)
        )
        .map_err(io(&csv_path))?;
        if trainer.iteration % opts.eval_every.max(1) == 0 {
            csv.flush().map_err(io(&csv_path))?;
            let e = eval_now(&trainer.ac, trainer.iteration, trainer.env_steps, None)?;
            progress(Progress::Eval(&e));
            write_eval(&opts.run_dir, &mut eval_csv, &e)?;
            save(
                &trainer,
                &ck_dir,
                wall_before + start.elapsed().as_secs_f64(),
            )?;
            plot(&opts.run_dir)?;
        }
        if start.elapsed().as_secs_f64() >= budget
            || opts.max_env_steps.is_some_and(|m| trainer.env_steps >= m)
        {
            break;
        }
    }
    csv.flush().map_err(io(&csv_path))?;
    let replays = opts.run_dir.join("replays");
    std::fs::create_dir_all(&replays).map_err(io(&replays))?;
    let last_eval = eval_now(
        &trainer.ac,
        trainer.iteration,
        trainer.env_steps,
        Some(&replays),
    )?;
    progress(Progress::Eval(&last_eval));
    write_eval(&opts.run_dir, &mut eval_csv, &last_eval)?;
    let wall = start.elapsed().as_secs_f64();
    save(&trainer, &ck_dir, wall_before + wall)?;
    plot(&opts.run_dir)?;
    Ok(TrainSummary {
        run_dir: opts.run_dir.clone(),
        iterations: trainer.iteration,
        env_steps: trainer.env_steps,
        wall_s: wall,
        steps_per_s: (trainer.env_steps as f64) / (wall_before + wall).max(1e-9),
        first_eval,
        last_eval,
    })
}

/// Evaluates a saved run's latest checkpoint and the zero action on the
/// labelled libraries ([`evaluate_sets`]), marking the clips its
/// [`TRAINED_CLIPS_FILE`] names.
pub fn evaluate_run(
    model: &RobotModel,
    sets: &[(ClipSet, MotionLibrary)],
    tracker: &TrackerConfig,
    ppo: &PpoConfig,
    run_dir: &Path,
) -> Result<RunEval, JobError> {
    let (policy, ck) = load_policy(model, tracker, ppo, &latest_checkpoint(run_dir)?)?;
    let meta = |k: &str| {
        ck.metadata(k)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    let trained = read_trained_clips(run_dir)?;
    let mut ws = AcWorkspace::default();
    let mut policy = |o: &[f32], a: &mut [f32]| policy.act_deterministic(&mut ws, o, a);
    let report = evaluate_sets(model, sets, tracker, &mut policy, trained.as_deref())?;
    Ok(RunEval {
        iteration: meta("run.iteration") as usize,
        env_steps: meta("run.env_steps") as u64,
        report,
    })
}

/// A run folder's `checkpoints/latest.safetensors`, if it has one.
pub fn latest_checkpoint(run_dir: &Path) -> Result<PathBuf, JobError> {
    let latest = run_dir.join("checkpoints").join("latest.safetensors");
    if !latest.is_file() {
        return Err(JobError::NoCheckpoint(run_dir.to_path_buf()));
    }
    Ok(latest)
}

/// The tracker policy a checkpoint holds, for networks shaped by `ppo` on
/// `tracker`'s observation, and the checkpoint (its metadata).
pub fn load_policy(
    model: &RobotModel,
    tracker: &TrackerConfig,
    ppo: &PpoConfig,
    path: &Path,
) -> Result<(Policy, Checkpoint), JobError> {
    let ck = Checkpoint::load(path)?;
    let probe = TrackerEnv::new(model, MotionLibrary::builtin(model), tracker.clone(), 0)?;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let mut policy = Policy::new(&ppo.net(), &probe.seats()[0], &mut rng);
    policy.load(&ck)?;
    Ok((policy, ck))
}

fn run_eval(
    model: &RobotModel,
    library: Arc<MotionLibrary>,
    tracker: &TrackerConfig,
    ac: &ActorCritic,
    iteration: usize,
    env_steps: u64,
    record: Option<&Path>,
) -> Result<EvalSummary, JobError> {
    let mut ws = AcWorkspace::default();
    let mut policy = |o: &[f32], a: &mut [f32]| ac.policy.act_deterministic(&mut ws, o, a);
    let record = record.map(|dir| Recording {
        dir,
        companion: None,
    });
    eval_summary(
        model,
        library,
        tracker,
        &mut policy,
        iteration,
        env_steps,
        record,
    )
}

/// Where [`eval_summary`] writes its replays, and another robot to draw
/// beside the policy's and the reference: its link poses per clip and
/// step (e.g. the teacher's own rollout of the clip; it holds its last
/// pose after its episode ends).
pub(crate) struct Recording<'a> {
    pub dir: &'a Path,
    pub companion: Option<(RobotVisual, &'a ClipPoses)>,
}

/// Link poses per clip name and step.
pub(crate) type ClipPoses = std::collections::HashMap<String, Vec<Vec<Isometry3<f64>>>>;

/// The link poses of `policy`'s evaluation rollout of every clip ([`evaluate`]).
pub(crate) fn rollout_poses(
    model: &RobotModel,
    library: Arc<MotionLibrary>,
    tracker: &TrackerConfig,
    policy: &mut dyn FnMut(&[f32], &mut [f32]),
) -> Result<ClipPoses, JobError> {
    let mut poses = ClipPoses::new();
    let mut observer = |s: &EvalStep| {
        poses
            .entry(s.clip.to_string())
            .or_default()
            .push(s.links.to_vec());
    };
    evaluate(model, library, tracker, policy, Some(&mut observer))?;
    Ok(poses)
}

/// Every clip of `library` from its start with `policy` ([`evaluate`]),
/// summarised; with `record`, one MCAP replay per clip (robot and
/// reference) in that folder.
pub(crate) fn eval_summary(
    model: &RobotModel,
    library: Arc<MotionLibrary>,
    tracker: &TrackerConfig,
    policy: &mut dyn FnMut(&[f32], &mut [f32]),
    iteration: usize,
    env_steps: u64,
    record: Option<Recording<'_>>,
) -> Result<EvalSummary, JobError> {
    let clips = match record {
        None => evaluate(model, library, tracker, policy, None)?,
        Some(Recording { dir, companion }) => {
            let mut visuals = RobotVisual::tracking_pair().to_vec();
            if let Some((v, _)) = &companion {
                visuals.push(v.clone());
            }
            let mut current: Option<(String, Recorder)> = None;
            let mut failure: Option<JobError> = None;
            let mut observer = |s: &EvalStep| {
                if current.as_ref().is_none_or(|(c, _)| c != s.clip) {
                    if let Some((_, rec)) = current.take() {
                        if let Err(e) = rec.finish() {
                            failure.get_or_insert(e.into());
                        }
                    }
                    let path = dir.join(format!("{}.mcap", s.clip));
                    match Recorder::create(&path, model, &visuals) {
                        Ok(r) => current = Some((s.clip.to_string(), r)),
                        Err(e) => {
                            failure.get_or_insert(e.into());
                        }
                    }
                }
                if let Some((_, rec)) = current.as_mut() {
                    let other = companion.as_ref().and_then(|(_, poses)| {
                        let steps = poses.get(s.clip)?;
                        steps.get(s.step as usize).or(steps.last())
                    });
                    let frame: Vec<&[Isometry3<f64>]> = [s.links, s.reference_links]
                        .into_iter()
                        .chain(other.map(Vec::as_slice))
                        .collect();
                    if let Err(e) = rec.write_frame(s.time_s, &frame) {
                        failure.get_or_insert(e.into());
                    }
                }
            };
            let clips = evaluate(model, library, tracker, policy, Some(&mut observer))?;
            if let Some((_, rec)) = current.take() {
                rec.finish()?;
            }
            if let Some(e) = failure {
                return Err(e);
            }
            clips
        }
    };
    let n = clips.len().max(1) as f64;
    Ok(EvalSummary {
        iteration,
        env_steps,
        mean_mpkpe_mm: clips.iter().map(|c| c.mpkpe_mm).sum::<f64>() / n,
        fall_rate: clips.iter().filter(|c| c.fell).count() as f64 / n,
        mean_episode_s: clips.iter().map(|c| c.seconds).sum::<f64>() / n,
        clips,
    })
}

fn save(trainer: &Trainer, dir: &Path, wall_s: f64) -> Result<(), JobError> {
    let mut ck = Checkpoint::new();
    trainer.ac.save(&mut ck);
    ck.set_metadata("run.iteration", trainer.iteration.to_string());
    ck.set_metadata("run.env_steps", trainer.env_steps.to_string());
    ck.set_metadata("run.wall_s", format!("{wall_s}"));
    write_checkpoint(&ck, dir, trainer.iteration)
}

/// `dir/iter_NNNNNN.safetensors` and `dir/latest.safetensors`.
pub(crate) fn write_checkpoint(
    ck: &Checkpoint,
    dir: &Path,
    iteration: usize,
) -> Result<(), JobError> {
    ck.save(dir.join(format!("iter_{iteration:06}.safetensors")))?;
    // Written whole, then renamed: a crash never leaves a torn `latest`.
    let tmp = dir.join("latest.safetensors.tmp");
    ck.save(&tmp)?;
    let latest = dir.join("latest.safetensors");
    std::fs::rename(&tmp, &latest).map_err(io(&latest))
}

pub(crate) fn csv_file(
    path: &Path,
    append: bool,
    header: &str,
) -> Result<std::io::BufWriter<std::fs::File>, JobError> {
    let exists = path.is_file();
    let f = std::fs::OpenOptions::new()
        .create(true)
        .append(append)
        .write(true)
        .truncate(!append)
        .open(path)
        .map_err(io(path))?;
    let mut w = std::io::BufWriter::new(f);
    if !(append && exists) {
        writeln!(w, "{header}").map_err(io(path))?;
    }
    Ok(w)
}

const TERM_NAMES: &[&str] = &striker_tasks::tracker::RewardTerms::NAMES;

fn train_header() -> String {
    let mut h = String::from(
        "iteration,env_steps,wall_s,mean_return,mean_episode_length,episodes,policy_loss,value_loss,\
         entropy,approx_kl,clipfrac,explained_variance,learning_rate,grad_norm,steps_per_s,\
         time_sim_s,time_inference_s,time_update_s",
    );
    for n in TERM_NAMES {
        h.push_str(",term_");
        h.push_str(n);
    }
    h
}

fn train_row(l: &IterationLog, wall: f64, terms: &[f64]) -> String {
    let mut r = format!(
        "{},{},{:.3},{},{},{},{},{},{},{},{},{},{:e},{},{:.1},{:.4},{:.4},{:.4}",
        l.iteration,
        l.env_steps,
        wall,
        l.mean_return,
        l.mean_episode_length,
        l.episodes,
        l.policy_loss,
        l.value_loss,
        l.entropy,
        l.approx_kl,
        l.clipfrac,
        l.explained_variance,
        l.learning_rate,
        l.grad_norm,
        l.steps_per_s,
        l.time_sim_s,
        l.time_inference_s,
        l.time_update_s
    );
    for t in terms {
        r.push_str(&format!(",{t}"));
    }
    r
}

/// Mean unweighted reward terms of the envs' last step.
fn mean_terms(env: &VecEnv) -> Vec<f64> {
    let mut sum = vec![0.0; TERM_NAMES.len()];
    let mut d = Vec::new();
    for i in 0..env.num_lanes() {
        d.clear();
        env.env(i / env.seats())
            .diagnostics(i % env.seats(), &mut d);
        for (s, v) in sum.iter_mut().zip(&d) {
            *s += v;
        }
    }
    sum.iter().map(|s| s / env.num_lanes() as f64).collect()
}

pub(crate) fn write_eval(
    dir: &Path,
    csv: &mut impl Write,
    e: &EvalSummary,
) -> Result<(), JobError> {
    let p = dir.join("eval.csv");
    writeln!(
        csv,
        "{},{},{},{},{}",
        e.iteration, e.env_steps, e.mean_mpkpe_mm, e.fall_rate, e.mean_episode_s
    )
    .and_then(|_| csv.flush())
    .map_err(io(&p))?;
    let jp = dir.join(format!("eval_{:06}.json", e.iteration));
    let text = serde_json::to_string_pretty(e).expect("eval summaries serialise");
    std::fs::write(&jp, text).map_err(io(&jp))
}

/// The rows of a run's CSV file `name` (header skipped; unparsable cells NaN).
pub(crate) fn read_csv(dir: &Path, name: &str) -> Result<Vec<Vec<f64>>, JobError> {
    let p = dir.join(name);
    let text = std::fs::read_to_string(&p).map_err(io(&p))?;
    Ok(text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect())
}

/// One chart of a run's curves: column `column` of `train.csv` (with a
/// trailing moving mean over `smooth` iterations) or of `eval.csv`,
/// against column 1 (env steps).
pub(crate) struct Chart {
    pub title: &'static str,
    pub source: Source,
    pub column: usize,
}

#[derive(Clone, Copy)]
pub(crate) enum Source {
    Train { smooth: usize },
    Eval,
}

impl Chart {
    pub const fn train(title: &'static str, column: usize, smooth: usize) -> Self {
        Chart {
            title,
            source: Source::Train { smooth },
            column,
        }
    }
    pub const fn eval(title: &'static str, column: usize) -> Self {
        Chart {
            title,
            source: Source::Eval,
            column,
        }
    }
}

/// A run's curves: its label (the legend's) and the rows of its
/// `train.csv` and `eval.csv` (or tables of the same columns).
pub(crate) struct RunCurves {
    pub label: String,
    pub train: Vec<Vec<f64>>,
    pub eval: Vec<Vec<f64>>,
}

impl RunCurves {
    pub fn read(label: String, dir: &Path) -> Result<Self, JobError> {
        Ok(RunCurves {
            label,
            train: read_csv(dir, "train.csv")?,
            eval: read_csv(dir, "eval.csv")?,
        })
    }
}

/// Draws `charts` for each of `runs` into `out`, one line per run.
pub(crate) fn plot_runs(runs: &[RunCurves], charts: &[Chart], out: &Path) -> Result<(), JobError> {
    let series: Vec<Series> = charts
        .iter()
        .map(|c| Series {
            title: c.title,
            lines: runs
                .iter()
                .map(|run| {
                    let rows = match c.source {
                        Source::Train { .. } => &run.train,
                        Source::Eval => &run.eval,
                    };
                    let points: Vec<(f64, f64)> = rows
                        .iter()
                        .filter(|r| r.len() > c.column.max(1))
                        .map(|r| (r[1], r[c.column]))
                        .collect();
                    let points = match c.source {
                        Source::Train { smooth } => moving_mean(&points, smooth),
                        Source::Eval => points,
                    };
                    Line {
                        label: run.label.clone(),
                        points,
                    }
                })
                .collect(),
        })
        .collect();
    curves_png(out, "environment steps", &series, 2).map_err(|message| JobError::Plot {
        path: out.to_path_buf(),
        message,
    })
}

/// Redraws `dir/curves.png`.
pub(crate) fn plot_run(dir: &Path, charts: &[Chart]) -> Result<(), JobError> {
    let run = RunCurves::read(String::new(), dir)?;
    plot_runs(&[run], charts, &dir.join("curves.png"))
}

/// Redraws `curves.png` from the CSV files.
pub fn plot(dir: &Path) -> Result<(), JobError> {
    plot_run(
        dir,
        &[
            Chart::train("mean return (last 100 episodes)", 3, 1),
            Chart::train("mean episode length (steps)", 4, 1),
            Chart::eval("evaluation MPKPE (mm)", 2),
            Chart::eval("evaluation fall rate", 3),
        ],
    )
}
