//! Argument definitions and dispatch.

mod motion;
mod robot;
mod sim;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "striker",
    version,
    about = "Humanoid boxing: arena, motions, training"
)]
pub struct Cli {
    /// TOML configuration merged over the embedded default.
    #[arg(long, global = true)]
    pub config: Option<PathBuf>,
    /// Override a configuration value by key path, e.g. `--set arena.start_distance=0.8`.
    #[arg(long = "set", global = true, value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Random seed.
    #[arg(long, global = true, default_value_t = 0)]
    pub seed: u64,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Robot model: info and forward kinematics.
    #[command(subcommand)]
    Robot(robot::RobotCmd),
    /// Arena: standing check, benchmark, demo bout.
    #[command(subcommand)]
    Sim(sim::SimCmd),
    /// Motion library: inspect, play, built-in clips.
    #[command(subcommand)]
    Motion(motion::MotionCmd),
    /// Summarise an MCAP recording.
    Replay {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Print the effective configuration (defaults, file and overrides) as TOML.
    Config,
}

pub fn run(cli: Cli) -> Result<()> {
    let config = crate::config::load(cli.config.as_deref(), &cli.overrides)?;
    match cli.command {
        Command::Robot(c) => robot::run(c),
        Command::Sim(c) => sim::run(c, config, cli.seed),
        Command::Motion(c) => motion::run(c, config),
        Command::Replay { file, json } => {
            let summary = striker_sim::record::summarize(&file)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            } else {
                println!("{summary}");
            }
            Ok(())
        }
        Command::Config => {
            print!("{}", toml::to_string(&config)?);
            Ok(())
        }
    }
}

/// Prints a value as pretty JSON.
pub fn print_json<T: serde::Serialize>(value: &T) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}
