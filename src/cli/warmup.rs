//! `striker train warmup` (Stage IIIa): the red corner against the
//! standing opponent, in one of the paper's four variants.

use super::train::bar;
use crate::config::Config;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use striker_learner::tracker::latest_checkpoint;
use striker_learner::warmup::{self, Variant, WarmupOptions, WarmupProgress};
use striker_nn::Checkpoint;
use striker_sim::robot::g1;
use striker_tasks::latent::LatentModel;

#[derive(clap::Args, Debug)]
pub struct WarmupArgs {
    /// `latent` (residual on the Stage II prior, AMP style reward),
    /// `latent-no-amp`, `raw` (29 PD targets) or `raw-amp`.
    #[arg(long, default_value = "latent", value_parser = ["latent", "latent-no-amp", "raw", "raw-amp"])]
    pub variant: String,
    /// The Stage II model of the latent variants (a `striker train
    /// distill` run folder or model).
    #[arg(long, default_value = "models/latent-d32")]
    pub latent: PathBuf,
    /// Wall-clock budget.
    #[arg(long, default_value_t = 30.0)]
    pub minutes: f64,
    /// Stop after this many environment steps, if sooner.
    #[arg(long)]
    pub max_steps: Option<u64>,
    /// Iterations between evaluations and checkpoints.
    #[arg(long, default_value_t = 25)]
    pub eval_every: usize,
    /// Run folder (default runs/warmup-VARIANT-SEED).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

pub fn train(args: WarmupArgs, config: Config, seed: u64) -> Result<()> {
    let variant = Variant::parse(&args.variant).expect("clap checked the name");
    let model = g1();
    let latent = if variant.latent() {
        let path = latest_checkpoint(&args.latent)
            .with_context(|| format!("--latent {}", args.latent.display()))?;
        let ck = Checkpoint::load(&path)?;
        let m = LatentModel::load(&ck).with_context(|| format!("{}", path.display()))?;
        Some(Arc::new(m))
    } else {
        None
    };
    let run_dir = args
        .out
        .unwrap_or_else(|| PathBuf::from(format!("runs/warmup-{}-{seed}", variant.name())));
    std::fs::create_dir_all(&run_dir).with_context(|| format!("creating {}", run_dir.display()))?;
    let cfg_path = run_dir.join("config.toml");
    std::fs::write(&cfg_path, toml::to_string(&config)?)
        .with_context(|| format!("writing {}", cfg_path.display()))?;
    if args.eval_every == 0 {
        bail!("--eval-every must be at least 1");
    }
    let opts = WarmupOptions {
        run_dir,
        minutes: args.minutes,
        max_env_steps: args.max_steps,
        seed,
        eval_every: args.eval_every,
        latent_source: Some(args.latent.display().to_string()),
    };
    let pb = bar((args.minutes * 60.0) as u64, "s");
    let start = std::time::Instant::now();
    let summary = warmup::train(
        &model,
        &config.boxing_config(),
        &config.warmup,
        variant,
        latent,
        &opts,
        |p| match p {
            WarmupProgress::Iteration(l) => {
                pb.set_position(start.elapsed().as_secs());
                pb.set_message(format!(
                    "it {} | {} steps | return {:.1} | hits/min {:.2} | falls/min {:.2} | style {:.2} | {:.0} steps/s",
                    l.iteration,
                    l.env_steps,
                    l.mean_return,
                    l.hits_per_minute,
                    l.falls_per_minute,
                    l.style_reward,
                    l.steps_per_s
                ));
            }
            WarmupProgress::Eval(e) => super::say(
                &pb,
                format!(
                    "eval @ {} steps: {} bouts, won {} drawn {} lost {}, hits/min {:.2}, eta_hit {:.3}, falls {}, BOS {:.3}, ER {:.3}",
                    e.env_steps,
                    e.bouts,
                    e.red.wins,
                    e.red.draws,
                    e.red.losses,
                    e.red.hits_per_minute,
                    e.red.landing_rate,
                    e.red.falls,
                    e.red.base_stability,
                    e.red.engagement_rate
                ),
            ),
        },
    )?;
    pb.finish_and_clear();
    if args.json {
        return super::print_json(&summary);
    }
    let (a, b) = (&summary.first_eval, &summary.last_eval);
    println!(
        "{}: {} iterations, {} env steps in {:.0} s; hits/min {:.2} -> {:.2}, eta_hit {:.3} -> {:.3}, falls {} -> {} of {} bouts; run folder {}",
        variant.name(),
        summary.iterations,
        summary.env_steps,
        summary.wall_s,
        a.red.hits_per_minute,
        b.red.hits_per_minute,
        a.red.landing_rate,
        b.red.landing_rate,
        a.red.falls,
        b.red.falls,
        b.bouts,
        summary.run_dir.display()
    );
    Ok(())
}

#[derive(clap::Args, Debug)]
pub struct EvalBoutArgs {
    /// The red corner: a `striker train warmup` run folder or model (its
    /// `config.toml` and latest checkpoint).
    #[arg(long)]
    pub red: PathBuf,
    /// The blue corner: `standing` (the high-stiffness standing
    /// controller), `idle` (the idle latent policy: Δz = 0 on
    /// models/latent-d32's prior), `clip:NAME[,NAME...]` (the scripted
    /// boxer replaying built-in clips in a loop, e.g.
    /// `clip:guard,jab,cross`), or a warmup or `learner --task boxing` run
    /// folder (a frozen policy).
    #[arg(long, default_value = "standing")]
    pub blue: String,
    /// Bouts (seeded spawns, no domain randomisation).
    #[arg(long, default_value_t = 20)]
    pub bouts: usize,
    /// An MCAP of the first bout (Foxglove).
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

/// `striker eval bout`: a warmup policy's bouts against the blue corner.
pub fn eval_bout(args: EvalBoutArgs, overrides: &[String]) -> Result<()> {
    if args.bouts == 0 {
        bail!("--bouts must be at least 1");
    }
    let (mut red, config) = crate::bouts::frozen_policy(&args.red, None, overrides)
        .with_context(|| format!("--red {}", args.red.display()))?;
    let boxing = config.boxing_config();
    let mut blue = crate::bouts::corner_spec(&args.blue, &boxing, overrides)
        .with_context(|| format!("--blue {}", args.blue))?;
    let e = warmup::evaluate_bouts(
        &g1(),
        &boxing,
        [red.corner.clone(), blue.corner.clone()],
        [red.controller.as_mut(), blue.controller.as_mut()],
        args.bouts,
        args.record.as_deref(),
    )?;
    if args.json {
        return super::print_json(&e);
    }
    println!(
        "red: {} vs blue: {}; {} bouts, mean {:.1} s",
        red.name, blue.name, e.bouts, e.mean_bout_s
    );
    println!(
        "| corner | win | draw | loss | hits/min | eta_hit | ER | BOS | TS_tau (N m) | falls |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let n = e.bouts as f64;
    for (corner, f) in [("red", &e.red), ("blue", &e.blue)] {
        println!(
            "| {corner} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} | {:.3} | {:.2} | {:.2} |",
            f.wins as f64 / n,
            f.draws as f64 / n,
            f.losses as f64 / n,
            f.hits_per_minute,
            f.landing_rate,
            f.engagement_rate,
            f.base_stability,
            f.torque_smoothness,
            f.falls as f64 / n,
        );
    }
    if let Some(r) = &args.record {
        println!("first bout recorded to {}", r.display());
    }
    Ok(())
}

/// `striker eval warmup-curves`: the runs' curves in one PNG.
pub fn curves(runs: &[PathBuf], out: &Path) -> Result<()> {
    let labelled: Vec<(String, &Path)> = runs
        .iter()
        .map(|r| {
            let name = r.file_name().unwrap_or(r.as_os_str());
            (name.to_string_lossy().into_owned(), r.as_path())
        })
        .collect();
    warmup::plot_compared(&labelled, out)?;
    println!("{} runs drawn to {}", runs.len(), out.display());
    Ok(())
}
