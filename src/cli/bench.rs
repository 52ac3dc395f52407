//! `striker bench ppo`: throughput of the learner's PPO update.
//! `striker bench transport`: chunk hand-off latency and throughput over
//! iceoryx2 and Zenoh against a memcpy bound (`crate::bench`).

use crate::bench::{
    BenchTransport, Placement, TransportBenchConfig, parse_size, run_child, run_transport_bench,
};
use anyhow::{Context, Result};
use clap::Subcommand;
use std::process::Command;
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
    /// One-way latency (ping-pong / 2, median and p99) and streaming
    /// throughput of a TrajectoryChunk hand-off, per payload size, over
    /// iceoryx2 and Zenoh on loopback (actor end in a child process by
    /// default), next to a memcpy bound.
    Transport {
        /// Payload sizes, comma-separated (K, M: binary units).
        #[arg(long, value_delimiter = ',', value_parser = parse_size, default_value = "64K,1M,8M")]
        sizes: Vec<usize>,
        /// Seconds of each measurement (per size: 2 bounds, then a latency
        /// and a streaming phase per transport and placement).
        #[arg(long, default_value_t = TransportBenchConfig::default().seconds)]
        seconds: f64,
        /// Round trips / streamed chunks measured at least per phase.
        #[arg(long, default_value_t = TransportBenchConfig::default().min_round_trips)]
        min_round_trips: usize,
        /// Untimed round trips before each latency phase.
        #[arg(long, default_value_t = TransportBenchConfig::default().warmup)]
        warmup: usize,
        /// Transports, comma-separated: iceoryx2, zenoh.
        #[arg(long, value_delimiter = ',', default_value = "iceoryx2,zenoh")]
        transports: Vec<BenchTransport>,
        /// Where the actor end runs, comma-separated: processes, threads.
        #[arg(long, value_delimiter = ',', default_value = "processes")]
        placement: Vec<Placement>,
        #[arg(long)]
        json: bool,
        /// Internal: run as the actor end of a process pair (the spec is
        /// the parent's JSON) and print its figures.
        #[arg(long, hide = true)]
        child: Option<String>,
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
        BenchCmd::Transport {
            sizes,
            seconds,
            min_round_trips,
            warmup,
            transports,
            placement,
            json,
            child,
        } => {
            if let Some(spec) = child {
                println!("{}", run_child(&spec)?);
                return Ok(());
            }
            let config = TransportBenchConfig {
                sizes,
                seconds,
                min_round_trips,
                warmup,
                transports,
                placements: placement,
                ..TransportBenchConfig::default()
            };
            let exe = std::env::current_exe().context("locating the striker binary")?;
            let launcher = move |spec: &str| {
                let mut c = Command::new(&exe);
                c.args(["bench", "transport", "--child", spec]);
                c
            };
            let report = run_transport_bench(&config, Some(&launcher))?;
            if json {
                return super::print_json(&report);
            }
            print!("{report}");
            Ok(())
        }
    }
}
