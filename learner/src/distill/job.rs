//! `striker train distill`: online DAgger of a frozen tracker (the
//! teacher) into a [`LatentModel`], for a wall-clock budget. Each
//! iteration, `num_envs` [`TeacherLabelled`] trackers step
//! `steps_per_env` times with the student's actions (the teacher's during
//! the teacher-forcing warm start), and [`Dagger::learn`] takes the
//! visited observations with the teacher's labels (buffer, normaliser,
//! `updates_per_iteration` gradient steps).
//!
//! The student acts with its encoder's mean latent. Run folder:
//!
//! | file | content |
//! |---|---|
//! | `config.toml` | the effective configuration (written by the caller) |
//! | `train.csv` | per iteration: steps, wall, reconstruction, KL, KL weight, gradient norm, episodes and their termination fraction, mean episode length, teacher acting, the on-policy error before the update |
//! | `eval.csv`, `eval_{iteration}.json` | the student tracking every training clip from its start (as `striker train tracker`'s) |
//! | `curves.png` | reconstruction, KL, evaluation MPKPE and fall rate against env steps |
//! | `checkpoints/latest.safetensors` | the model (manifest, encoder, decoder, prior, normaliser) and Adam states |
//! | `replays/{clip}.mcap` | the final evaluation: the student (`g1`), the reference and the teacher's own rollout of the clip (`teacher`) |

use super::config::DistillConfig;
use super::dagger::Dagger;
use super::student::Student;
use crate::tracker::{
    Chart, EvalSummary, JobError, Recording, csv_file, eval_summary, io, plot_run, rollout_poses,
    write_checkpoint, write_eval,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use striker_nn::Checkpoint;
use striker_sim::motion::MotionLibrary;
use striker_sim::record::RobotVisual;
use striker_sim::robot::RobotModel;
use striker_tasks::Env;
use striker_tasks::latent::{LatentManifest, LatentModel, LatentWorkspace, TeacherLabelled};
use striker_tasks::policy::AcWorkspace;
use striker_tasks::policy::Policy;
use striker_tasks::rollout::{VecEnv, VecStep};
use striker_tasks::tracker::{ActionOffset, TrackerConfig};

/// The frozen teacher: its policy, the tracker config it was trained
/// with, and what to call it in the manifest.
pub struct Teacher {
    pub policy: Policy,
    pub tracker: TrackerConfig,
    /// A run folder or model name.
    pub name: String,
    /// FNV-1a 64 of its checkpoint file, hex.
    pub digest: String,
}

/// What a distillation job is told.
#[derive(Clone, Debug)]
pub struct DistillOptions {
    pub run_dir: PathBuf,
    pub minutes: f64,
    pub seed: u64,
    /// Iterations between evaluations and checkpoints.
    pub eval_every: usize,
    /// Stop after this many environment steps, if sooner than `minutes`.
    pub max_env_steps: Option<u64>,
}

/// One iteration's log.
#[derive(Clone, Debug, Default)]
pub struct DistillLog {
    pub iteration: usize,
    pub env_steps: u64,
    pub wall_s: f64,
    pub recon: f64,
    pub kl: f64,
    pub kl_weight: f64,
    pub grad_norm: f64,
    /// The student's deterministic error on this iteration's states
    /// before learning from them ([`super::DaggerLog::on_policy_error`]).
    pub on_policy_error: f64,
    /// Episodes that ended this iteration and the fraction of them terminated early.
    pub episodes: usize,
    pub terminated_fraction: f64,
    pub mean_episode_s: f64,
    pub teacher_acting: bool,
}

/// Progress callback payload.
pub enum DistillProgress<'a> {
    Iteration(&'a DistillLog),
    Eval(&'a EvalSummary),
}

/// The job's report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DistillSummary {
    pub run_dir: PathBuf,
    pub iterations: usize,
    pub env_steps: u64,
    pub wall_s: f64,
    pub first_eval: EvalSummary,
    pub last_eval: EvalSummary,
}

/// The tracker config the student runs in: the teacher's with the default
/// action offset (the decoder's actions need no reference).
pub fn student_tracker(teacher: &TrackerConfig) -> TrackerConfig {
    TrackerConfig {
        action_offset: ActionOffset::Default,
        ..teacher.clone()
    }
}

/// The student's manifest under `config` for a teacher (`teacher`: a run
/// folder or model name, `digest` its checkpoint's) whose policy reads
/// `obs_dim` observations and acts on `action_dim` joints at `action_scale`.
pub fn manifest(
    config: &DistillConfig,
    obs_dim: usize,
    action_dim: usize,
    action_scale: f64,
    teacher: &str,
    digest: &str,
) -> LatentManifest {
    LatentManifest {
        latent_dim: config.latent_dim,
        obs_dim,
        prop_dim: striker_sim::obs::ObsLayout::proprio(action_dim).size(),
        action_dim,
        encoder_hidden: config.encoder_hidden.clone(),
        decoder_hidden: config.decoder_hidden.clone(),
        prior_hidden: config.prior_hidden.clone(),
        activation: config.activation.clone(),
        action_scale,
        teacher: teacher.to_string(),
        teacher_digest: digest.to_string(),
    }
}

/// Distils `teacher` on `library` until `minutes` pass (whole iterations,
/// at least one).
pub fn distill(
    model: &RobotModel,
    library: MotionLibrary,
    teacher: Teacher,
    config: &DistillConfig,
    opts: &DistillOptions,
    mut progress: impl FnMut(DistillProgress<'_>),
) -> Result<DistillSummary, JobError> {
    config
        .validate()
        .map_err(|e| JobError::Config(e.to_string()))?;
    let start = Instant::now();
    let library = Arc::new(library);
    let ck_dir = opts.run_dir.join("checkpoints");
    std::fs::create_dir_all(&ck_dir).map_err(io(&ck_dir))?;
    let student_cfg = student_tracker(&teacher.tracker);
    let teacher_tracker = teacher.tracker.clone();
    let action_dim = model.num_joints();
    let manifest = manifest(
        config,
        teacher.policy.actor_obs_dim(),
        action_dim,
        teacher.tracker.action_scale,
        &teacher.name,
        &teacher.digest,
    );
    let shared = Arc::new(teacher.policy);
    let envs = (0..config.num_envs)
        .map(|i| {
            let seed = striker_tasks::registry::env_seed(opts.seed, i);
            TeacherLabelled::new(
                model,
                library.clone(),
                &teacher_tracker,
                shared.clone(),
                seed,
            )
            .map(|e| Box::new(e) as Box<dyn Env>)
            .map_err(|e| JobError::Config(e.to_string()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut vec = VecEnv::new(envs, config.env_threads);
    let (n, width) = (vec.num_lanes(), vec.obs_dim());
    let label_at = width - action_dim;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut dagger = Dagger::new(LatentModel::new(manifest, &mut rng), config.clone());
    let mut obs = vec![0.0f32; n * width];
    let mut act = vec![0.0f32; n * action_dim];
    let mut step = VecStep::default();
    let mut ws = LatentWorkspace::default();
    let mut rows = Vec::with_capacity(n * config.steps_per_env * width);
    vec.reset(&mut obs);
    let csv_path = opts.run_dir.join("train.csv");
    let mut csv = csv_file(
        &csv_path,
        false,
        "iteration,env_steps,wall_s,recon,kl,kl_weight,grad_norm,episodes,terminated_fraction,\
         mean_episode_s,teacher_acting,on_policy_error",
    )?;
    let mut eval_csv = csv_file(
        &opts.run_dir.join("eval.csv"),
        false,
        "iteration,env_steps,mean_mpkpe_mm,fall_rate,mean_episode_s",
    )?;
    let control_dt = student_cfg.arena.physics_dt * student_cfg.arena.decimation as f64;
    let eval_now = |m: &LatentModel, it: usize, steps: u64, record: Option<Recording<'_>>| {
        let mut ews = LatentWorkspace::default();
        let mut policy = |ob: &[f32], a: &mut [f32]| m.act_encoded(&mut ews, ob, ob.len(), a);
        eval_summary(
            model,
            library.clone(),
            &student_cfg,
            &mut policy,
            it,
            steps,
            record,
        )
    };
    let first_eval = eval_now(dagger.model(), 0, 0, None)?;
    progress(DistillProgress::Eval(&first_eval));
    write_eval(&opts.run_dir, &mut eval_csv, &first_eval)?;
    let (mut iteration, mut env_steps) = (0usize, 0u64);
    loop {
        let teacher_acting = dagger.teacher_acting();
        rows.clear();
        let (mut episodes, mut terminated, mut ep_steps) = (0usize, 0usize, 0usize);
        for _ in 0..config.steps_per_env {
            if teacher_acting {
                for (row, a) in obs.chunks(width).zip(act.chunks_mut(action_dim)) {
                    a.copy_from_slice(&row[label_at..]);
                }
            } else {
                dagger.model().act_encoded(&mut ws, &obs, width, &mut act);
            }
            rows.extend_from_slice(&obs);
            vec.step(&act, &mut obs, &mut step);
            for e in &step.episodes {
                episodes += 1;
                terminated += e.terminated as usize;
                ep_steps += e.len;
            }
        }
        env_steps += (n * config.steps_per_env) as u64;
        let d = dagger.learn(&rows, width, &mut rng)?;
        iteration += 1;
        let log = DistillLog {
            iteration,
            env_steps,
            wall_s: start.elapsed().as_secs_f64(),
            recon: d.recon,
            kl: d.kl,
            kl_weight: d.kl_weight,
            grad_norm: d.grad_norm,
            on_policy_error: d.on_policy_error,
            episodes,
            terminated_fraction: terminated as f64 / episodes.max(1) as f64,
            mean_episode_s: ep_steps as f64 * control_dt / episodes.max(1) as f64,
            teacher_acting,
        };
        writeln!(
            csv,
            "{},{},{:.3},{},{},{},{},{},{},{},{},{}",
            log.iteration,
            log.env_steps,
            log.wall_s,
            log.recon,
            log.kl,
            log.kl_weight,
            log.grad_norm,
            log.episodes,
            log.terminated_fraction,
            log.mean_episode_s,
            log.teacher_acting as u8,
            log.on_policy_error
        )
        .and_then(|_| csv.flush())
        .map_err(io(&csv_path))?;
        progress(DistillProgress::Iteration(&log));
        let out_of_time = start.elapsed().as_secs_f64() >= opts.minutes * 60.0
            || opts.max_env_steps.is_some_and(|m| env_steps >= m);
        if out_of_time {
            break;
        }
        if iteration % opts.eval_every.max(1) == 0 {
            let e = eval_now(dagger.model(), iteration, env_steps, None)?;
            progress(DistillProgress::Eval(&e));
            write_eval(&opts.run_dir, &mut eval_csv, &e)?;
            save(&dagger.student, &ck_dir, iteration, env_steps)?;
        }
    }
    let replays = opts.run_dir.join("replays");
    std::fs::create_dir_all(&replays).map_err(io(&replays))?;
    // The replays show the student, the reference and the teacher's own
    // rollout of each clip.
    let mut tws = AcWorkspace::default();
    let mut teacher_act = |o: &[f32], a: &mut [f32]| shared.act_deterministic(&mut tws, o, a);
    let teacher_cfg = teacher_tracker.evaluation();
    let poses = rollout_poses(model, library.clone(), &teacher_cfg, &mut teacher_act)?;
    let teacher_visual = RobotVisual {
        name: "teacher".into(),
        color: [0.2, 0.45, 0.9, 0.5],
    };
    let record = Recording {
        dir: &replays,
        companion: Some((teacher_visual, &poses)),
    };
    let last_eval = eval_now(dagger.model(), iteration, env_steps, Some(record))?;
    progress(DistillProgress::Eval(&last_eval));
    write_eval(&opts.run_dir, &mut eval_csv, &last_eval)?;
    save(&dagger.student, &ck_dir, iteration, env_steps)?;
    plot(&opts.run_dir)?;
    Ok(DistillSummary {
        run_dir: opts.run_dir.clone(),
        iterations: iteration,
        env_steps,
        wall_s: start.elapsed().as_secs_f64(),
        first_eval,
        last_eval,
    })
}

fn save(student: &Student, dir: &Path, iteration: usize, env_steps: u64) -> Result<(), JobError> {
    let mut ck = Checkpoint::new();
    student.save(&mut ck);
    ck.set_metadata("run.iteration", iteration.to_string());
    ck.set_metadata("run.env_steps", env_steps.to_string());
    write_checkpoint(&ck, dir, iteration)
}

/// Redraws `curves.png` from the CSV files.
pub fn plot(dir: &Path) -> Result<(), JobError> {
    plot_run(
        dir,
        &[
            Chart::train("reconstruction |a* - a|^2 (action units^2)", 3, 1),
            Chart::train("KL(encoder || prior) (nats)", 4, 1),
            Chart::eval("evaluation MPKPE (mm)", 2),
            Chart::eval("evaluation fall rate", 3),
        ],
    )
}
