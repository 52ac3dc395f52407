//! `striker train warmup` (Stage IIIa): the red corner against the
//! standing opponent, in one of the paper's four variants.

use super::train::bar;
use crate::config::Config;
use anyhow::{Context, Result, bail};
use std::path::PathBuf;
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
        |p| {
            match p {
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
            WarmupProgress::Eval(e) => pb.println(format!(
                "eval @ {} steps: {} bouts, won {} drawn {} lost {}, hits/min {:.2}, eta_hit {:.3}, falls {}, BOS {:.3}, ER {:.3}",
                e.env_steps,
                e.bouts,
                e.wins,
                e.draws,
                e.losses,
                e.hits_per_minute,
                e.landing_rate,
                e.falls,
                e.base_stability,
                e.engagement_rate
            )),
        }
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
        a.hits_per_minute,
        b.hits_per_minute,
        a.landing_rate,
        b.landing_rate,
        a.falls,
        b.falls,
        b.bouts,
        summary.run_dir.display()
    );
    Ok(())
}

#[derive(clap::Args, Debug)]
pub struct EvalBoutArgs {
    /// The red corner: a `striker train warmup` run folder (its
    /// `config.toml` and latest checkpoint).
    #[arg(long)]
    pub red: PathBuf,
    /// The blue corner: `standing` (the high-stiffness standing controller).
    #[arg(long, default_value = "standing", value_parser = ["standing"])]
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

/// `striker eval bout`: a warmup policy's bouts against the standing opponent.
pub fn eval_bout(args: EvalBoutArgs, overrides: &[String]) -> Result<()> {
    let cfg_path = args.red.join("config.toml");
    let config = crate::config::load(Some(&cfg_path), overrides).with_context(|| {
        format!(
            "--red {}: reading {}",
            args.red.display(),
            cfg_path.display()
        )
    })?;
    let path = latest_checkpoint(&args.red)?;
    let model = g1();
    let boxing = config.boxing_config();
    let (policy, variant, corner) = warmup::load_warmup(&model, &boxing, &config.warmup.ppo, &path)
        .with_context(|| format!("--red {}", args.red.display()))?;
    if args.bouts == 0 {
        bail!("--bouts must be at least 1");
    }
    let e = warmup::evaluate_bouts(
        &model,
        &boxing,
        &corner,
        &policy,
        args.bouts,
        args.record.as_deref(),
    )?;
    if args.json {
        return super::print_json(&e);
    }
    let n = e.bouts as f64;
    println!(
        "red: {} ({}) vs blue: {}",
        args.red.display(),
        variant.name(),
        args.blue
    );
    println!(
        "| bouts | win | draw | loss | hits/min | eta_hit | ER | BOS | TS_tau (N m) | red falls | mean bout (s) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    println!(
        "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} | {:.3} | {:.2} | {:.2} | {:.1} |",
        e.bouts,
        e.wins as f64 / n,
        e.draws as f64 / n,
        e.losses as f64 / n,
        e.hits_per_minute,
        e.landing_rate,
        e.engagement_rate,
        e.base_stability,
        e.torque_smoothness,
        e.falls as f64 / n,
        e.mean_bout_s
    );
    if let Some(r) = &args.record {
        println!("first bout recorded to {}", r.display());
    }
    Ok(())
}
