//! `striker bench ppo`: throughput of the learner's PPO update.

use anyhow::Result;
use clap::Subcommand;
use striker_learner::ppo::{UpdateBenchConfig, bench_update};

#[derive(Subcommand, Debug)]
pub enum BenchCmd {
    /// Samples/s of the PPO update (epochs × minibatches of forward, losses,
    /// backward, gradient clip and Adam on actor and critic) on synthetic
    /// data; threads: the rayon pool (RAYON_NUM_THREADS, default all cores).
    Ppo {
        /// Observation width (default: the Stage I tracker, 93 + 3 × 38).
        #[arg(long = "obs", default_value_t = UpdateBenchConfig::default().obs_dim)]
        obs_dim: usize,
        /// Action dimension.
        #[arg(long = "act", default_value_t = UpdateBenchConfig::default().act_dim)]
        act_dim: usize,
        /// Samples per rollout.
        #[arg(long, default_value_t = UpdateBenchConfig::default().batch)]
        batch: usize,
        #[arg(long, default_value_t = UpdateBenchConfig::default().epochs)]
        epochs: usize,
        /// Minibatches per epoch (must divide the batch).
        #[arg(long, default_value_t = UpdateBenchConfig::default().minibatches)]
        minibatches: usize,
        /// Hidden widths of actor and critic, comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = UpdateBenchConfig::default().hidden)]
        hidden: Vec<usize>,
        /// Timed updates, after one warm-up.
        #[arg(long, default_value_t = UpdateBenchConfig::default().iterations)]
        iterations: usize,
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cmd: BenchCmd, seed: u64) -> Result<()> {
    match cmd {
        BenchCmd::Ppo {
            obs_dim,
            act_dim,
            batch,
            epochs,
            minibatches,
            hidden,
            iterations,
            json,
        } => {
            let config = UpdateBenchConfig {
                obs_dim,
                act_dim,
                batch,
                epochs,
                minibatches,
                hidden,
                iterations,
                seed,
            };
            let r = bench_update(&config)?;
            if json {
                return super::print_json(&r);
            }
            println!(
                "PPO update, obs {} → hidden {:?} ELU → act {} (actor) / 1 (critic), batch {} = {} × {}, {} epochs, {} threads: {:.0} samples/s ({:.0} ms per update, best {:.0}, over {})",
                r.obs_dim,
                r.hidden,
                r.act_dim,
                r.batch,
                r.minibatches,
                r.minibatch,
                r.epochs,
                r.threads,
                r.samples_per_s,
                r.update_ms,
                r.best_update_ms,
                r.iterations
            );
            Ok(())
        }
    }
}
