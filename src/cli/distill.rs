//! `striker train distill` and `striker eval distill` (Stage II).

use super::train::{bar, eval_line, eval_sets, library};
use crate::config::Config;
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use striker_learner::distill::thesis::{StrategyReport, random_strategies};
use striker_learner::distill::{self, DistillOptions, DistillProgress, Teacher, student_tracker};
use striker_learner::tracker::{latest_checkpoint, load_policy, read_trained_clips};
use striker_nn::Checkpoint;
use striker_sim::robot::g1;
use striker_tasks::latent::{LatentModel, LatentPolicy, LatentWorkspace};
use striker_tasks::policy::AcWorkspace;
use striker_tasks::tracker::{EvalReport, evaluate_sets};

#[derive(clap::Args, Debug)]
pub struct DistillArgs {
    /// The teacher: a `striker train tracker` run folder (its `config.toml`
    /// and latest checkpoint), e.g. `models/tracker`.
    #[arg(long)]
    pub teacher: PathBuf,
    /// Latent dimension d (`distill.latent_dim`).
    #[arg(long)]
    pub latent_dim: Option<usize>,
    /// Wall-clock budget.
    #[arg(long, default_value_t = 30.0)]
    pub minutes: f64,
    /// Stop after this many environment steps, if sooner.
    #[arg(long)]
    pub max_steps: Option<u64>,
    /// `builtin` (the clips the teacher's `tracker.train_clips` names) or
    /// LAFAN-style G1 CSVs.
    #[arg(long, default_value = "builtin")]
    pub motions: String,
    /// Clips chained to this length (`MotionLibrary::chained`), e.g. 10.
    #[arg(long)]
    pub clip_seconds: Option<f64>,
    /// Run folder (default runs/distill-dD-SEED).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Iterations between evaluations and checkpoints.
    #[arg(long, default_value_t = 25)]
    pub eval_every: usize,
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args, Debug)]
pub struct EvalDistillArgs {
    /// A `striker train distill` run folder.
    pub run: PathBuf,
    /// `builtin`: the training and held-out splits; or LAFAN-style G1 CSVs.
    #[arg(long, default_value = "builtin")]
    pub motions: String,
    /// Evaluate on clips chained to this length, s.
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Random-start windows per clip besides t = 0.
    #[arg(long)]
    pub windows: Option<usize>,
    /// Longest window, s.
    #[arg(long)]
    pub window_s: Option<f64>,
    /// Episodes per random strategy in the thesis check.
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    /// Horizon of the thesis check, s.
    #[arg(long, default_value_t = 10.0)]
    pub horizon: f64,
    #[arg(long)]
    pub json: bool,
}

/// The teacher a run folder holds, and its configuration with
/// `overrides` (`--set`, `--engine`) on top.
pub fn load_teacher(dir: &Path, overrides: &[String]) -> Result<(Teacher, Config)> {
    let cfg_path = dir.join("config.toml");
    let config = crate::config::load(Some(&cfg_path), overrides)
        .with_context(|| format!("teacher {}: reading {}", dir.display(), cfg_path.display()))?;
    let path = latest_checkpoint(dir)?;
    let tracker = config.tracker_config();
    let (policy, _) = load_policy(&g1(), &tracker, &config.ppo, &path)
        .with_context(|| format!("teacher {}", path.display()))?;
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let teacher = Teacher {
        policy,
        tracker,
        name: dir.display().to_string(),
        digest: format!("{:016x}", striker_tasks::registry::fnv1a(&bytes)),
    };
    Ok((teacher, config))
}

/// `striker train pack`: the run's config, clip list and networks.
pub fn pack(run: &Path, out: &Path) -> Result<()> {
    let ck_dir = out.join("checkpoints");
    std::fs::create_dir_all(&ck_dir).with_context(|| format!("creating {}", ck_dir.display()))?;
    for name in ["config.toml", "clips.json"] {
        let src = run.join(name);
        if src.is_file() {
            std::fs::copy(&src, out.join(name))
                .with_context(|| format!("copying {}", src.display()))?;
        }
    }
    let mut ck = Checkpoint::load(latest_checkpoint(run)?)?;
    ck.retain(|name| !name.starts_with("adam."));
    let dst = ck_dir.join("latest.safetensors");
    ck.save(&dst)?;
    let bytes = std::fs::metadata(&dst).map(|m| m.len()).unwrap_or(0);
    println!(
        "{}: {} tensors, {:.1} MB ({})",
        dst.display(),
        ck.tensor_names().count(),
        bytes as f64 / 1e6,
        ck.tensor_names().collect::<Vec<_>>().join(", ")
    );
    Ok(())
}

/// `striker train distill`: the run's configuration is the teacher's with
/// the command line's overrides on top (`--set distill.*`, `--engine`).
pub fn train(args: DistillArgs, overrides: &[String], seed: u64) -> Result<()> {
    let model = g1();
    let (teacher, mut run_config) = load_teacher(&args.teacher, overrides)?;
    if let Some(d) = args.latent_dim {
        run_config.distill.latent_dim = d;
    }
    run_config.distill.validate()?;
    let d = run_config.distill.latent_dim;
    let run_dir = args
        .out
        .unwrap_or_else(|| PathBuf::from(format!("runs/distill-d{d}-{seed}")));
    std::fs::create_dir_all(&run_dir).with_context(|| format!("creating {}", run_dir.display()))?;
    let cfg_path = run_dir.join("config.toml");
    std::fs::write(&cfg_path, toml::to_string(&run_config)?)
        .with_context(|| format!("writing {}", cfg_path.display()))?;
    let mut lib = library(&args.motions, &model, teacher.tracker.train_clips)?;
    if let Some(s) = args.clip_seconds {
        lib = lib.chained(s)?;
    }
    let opts = DistillOptions {
        run_dir,
        minutes: args.minutes,
        seed,
        eval_every: args.eval_every,
        max_env_steps: args.max_steps,
    };
    let pb = bar((args.minutes * 60.0) as u64, "s");
    let start = std::time::Instant::now();
    let summary = distill::distill(
        &model,
        lib,
        teacher,
        &run_config.distill,
        &opts,
        |p| match p {
            DistillProgress::Iteration(l) => {
                pb.set_position(start.elapsed().as_secs());
                pb.set_message(format!(
                    "it {} | {} steps | recon {:.3} | kl {:.2} | terminated {:.2}",
                    l.iteration, l.env_steps, l.recon, l.kl, l.terminated_fraction
                ));
            }
            DistillProgress::Eval(e) => super::say(&pb, eval_line(e)),
        },
    )?;
    pb.finish_and_clear();
    if args.json {
        return super::print_json(&summary);
    }
    println!(
        "{} iterations, {} env steps in {:.0} s; student MPKPE {:.1} -> {:.1} mm, fall rate {:.2} -> {:.2}; run folder {}",
        summary.iterations,
        summary.env_steps,
        summary.wall_s,
        summary.first_eval.mean_mpkpe_mm,
        summary.last_eval.mean_mpkpe_mm,
        summary.first_eval.fall_rate,
        summary.last_eval.fall_rate,
        summary.run_dir.display()
    );
    Ok(())
}

/// `striker eval distill`'s report.
#[derive(Serialize)]
struct DistillEval {
    latent_dim: usize,
    env_steps: u64,
    student: EvalReport,
    teacher: EvalReport,
    thesis: Vec<StrategyReport>,
}

pub fn eval(args: EvalDistillArgs, _config: Config, overrides: &[String]) -> Result<()> {
    let model = g1();
    let cfg_path = args.run.join("config.toml");
    let mut config = crate::config::load(Some(&cfg_path), overrides)
        .with_context(|| format!("reading {}", cfg_path.display()))?;
    if let Some(n) = args.windows {
        config.tracker.eval.random_windows = n;
    }
    if let Some(s) = args.window_s {
        config.tracker.eval.window_s = s;
    }
    config.tracker.validate()?;
    let ck_path = latest_checkpoint(&args.run)?;
    let ck = Checkpoint::load(&ck_path)?;
    let student = LatentModel::load(&ck).with_context(|| ck_path.display().to_string())?;
    let teacher_dir = PathBuf::from(&student.manifest.teacher);
    if !teacher_dir.is_dir() {
        bail!(
            "{}: its teacher `{}` is not a folder here (the manifest names it)",
            args.run.display(),
            teacher_dir.display()
        );
    }
    let (teacher, _) = load_teacher(&teacher_dir, &[])?;
    // The teacher on this run's engine and evaluation windows.
    let mut teacher_tracker = teacher.tracker.clone();
    teacher_tracker.arena = config.arena.clone();
    teacher_tracker.eval = config.tracker.eval.clone();
    let sets = eval_sets(&model, &args.motions, args.seconds)?;
    let trained = read_trained_clips(&teacher_dir)?;
    let student_cfg = student_tracker(&teacher_tracker);
    let mut ws = LatentWorkspace::default();
    let mut act = |o: &[f32], a: &mut [f32]| student.act_encoded(&mut ws, o, o.len(), a);
    let student_report = evaluate_sets(&model, &sets, &student_cfg, &mut act, trained.as_deref())?;
    let mut tws = AcWorkspace::default();
    let mut tact = |o: &[f32], a: &mut [f32]| teacher.policy.act_deterministic(&mut tws, o, a);
    let teacher_report = evaluate_sets(
        &model,
        &sets,
        &teacher_tracker,
        &mut tact,
        trained.as_deref(),
    )?;
    // PPO's initial action noise (the run's [ppo] is its teacher's).
    let raw_std = f64::from(config.ppo.init_noise_std);
    let mut latent = LatentPolicy::new(Arc::new(student.clone()));
    let thesis = random_strategies(
        &model,
        &config.arena,
        &mut latent,
        raw_std,
        args.episodes,
        args.horizon,
        0,
    )?;
    let env_steps = ck
        .metadata("run.env_steps")
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let report = DistillEval {
        latent_dim: student.latent_dim(),
        env_steps,
        student: student_report,
        teacher: teacher_report,
        thesis,
    };
    if args.json {
        return super::print_json(&report);
    }
    println!(
        "student (d = {}, {} env steps), encoder latents:",
        report.latent_dim, env_steps
    );
    print!("{}", report.student.table());
    println!("teacher `{}`:", teacher_dir.display());
    print!("{}", report.teacher.table());
    println!(
        "random strategies from the standing spawn, {} s, {} episodes each ({:?} engine):",
        args.horizon, args.episodes, config.arena.engine
    );
    println!(
        "{:<8} {:>9} {:>16} {:>13}",
        "strategy", "fall rate", "time to fall (s)", "upright (s)"
    );
    for s in &report.thesis {
        println!(
            "{:<8} {:>9.2} {:>16.2} {:>13.2}",
            s.strategy, s.fall_rate, s.mean_time_to_fall_s, s.mean_upright_s
        );
    }
    Ok(())
}
