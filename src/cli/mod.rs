//! Argument definitions and dispatch.

mod actor;
mod bench;
mod bout;
mod deploy;
mod distill;
mod league;
mod league_serve;
mod learner;
mod local;
mod motion;
mod robot;
mod selfplay;
mod selfplay_run;
mod sim;
mod status;
mod supervise;
mod tournament;
mod train;
mod transports;
mod warmup;
mod web;

use anyhow::{Context, Result};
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
    /// Random seed (default 0; for `learner`/`actor`, `learner.seed` /
    /// `actor.seed`).
    #[arg(long, global = true)]
    pub seed: Option<u64>,
    /// Physics engine, shorthand for `--set arena.engine=...` (mujoco needs
    /// a build with `--features mujoco`).
    #[arg(long, global = true, value_parser = ["rapier", "mujoco"])]
    pub engine: Option<String>,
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
    /// Benchmarks: PPO update throughput, transport hand-offs.
    #[command(subcommand)]
    Bench(bench::BenchCmd),
    /// The league: participants and results in the store, the server that
    /// hands tournaments' bouts to actors, its actors, standings out.
    #[command(subcommand)]
    League(league::LeagueCmd),
    /// Stage IIIb on this host: a learner, a self-play league server and
    /// supervised actors; the curves of a self-play league store.
    #[command(subcommand)]
    Selfplay(selfplay_run::SelfPlayCmd),
    /// Tournaments: run a manifest with local actors, print its Table I.
    #[command(subcommand)]
    Tournament(tournament::TournamentCmd),
    /// Stored league bouts: re-simulate one bit for bit.
    #[command(subcommand)]
    Bout(bout::BoutCmd),
    /// Motion library: inspect, play, built-in clips.
    #[command(subcommand)]
    Motion(motion::MotionCmd),
    /// A bout with metrics and an optional replay: two league boxers (the
    /// committed LS-NFSP average policy, models/ls-nfsp, in both corners),
    /// else the committed warmup policy (models/warmup-latent) against the
    /// scripted boxer on the built-in clips, else two scripted boxers.
    Demo {
        #[arg(long, default_value_t = 12.0)]
        seconds: f64,
        /// The red corner: a warmup or learner run folder or model
        /// (default models/ls-nfsp, else models/warmup-latent, when present).
        #[arg(long, conflicts_with = "scripted")]
        red: Option<PathBuf>,
        /// The blue corner: a run folder or model (default models/ls-nfsp
        /// when present, else the scripted boxer).
        #[arg(long, conflicts_with = "scripted")]
        blue: Option<PathBuf>,
        /// Both corners scripted (the clip replayer), even with trained models.
        #[arg(long)]
        scripted: bool,
        /// Write a Foxglove-ready MCAP replay here.
        #[arg(long)]
        record: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Summarise an MCAP recording.
    Replay {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Training: PPO on the classic-control checks, the Stage I tracker.
    #[command(subcommand)]
    Train(train::TrainCmd),
    /// Evaluation of trained runs.
    #[command(subcommand)]
    Eval(train::EvalCmd),
    /// Print the effective configuration (defaults, file and overrides) as TOML.
    Config,
    /// The learner service: trains on chunks from actor processes (Zenoh
    /// with --listen, iceoryx2 on this host).
    Learner(learner::LearnerArgs),
    /// One actor process: environments and the latest policy, streaming
    /// chunks to the learner.
    Actor(actor::ActorArgs),
    /// A running learner's status: actors, rates, policy version, lag, rejects.
    Status(status::StatusArgs),
    /// Export trained policies for deployment (ONNX).
    #[command(subcommand)]
    Export(deploy::ExportCmd),
    /// The deployment runtime: a policy's ONNX file at 50 Hz on a robot
    /// (the simulated G1), and its forward pass's timing.
    #[command(subcommand)]
    Deploy(deploy::DeployCmd),
}

/// The global flags, as given (the all-in-one trainer passes them on to
/// its actor processes).
#[derive(Clone, Debug)]
pub struct Globals {
    pub config: Option<PathBuf>,
    pub overrides: Vec<String>,
    pub seed: Option<u64>,
}

impl Command {
    /// Overrides a command's flags imply before the configuration loads:
    /// the task picks `[learner.ppo]`'s preset.
    fn implied_overrides(&self) -> Vec<String> {
        let task = |t: &str| format!("learner.task=\"{t}\"");
        let actor_task = |t: &str| format!("actor.task=\"{t}\"");
        match self {
            Command::Learner(a) => a.task.iter().map(|t| task(t)).collect(),
            Command::Actor(a) => a.task.iter().map(|t| actor_task(t)).collect(),
            Command::Train(c) => match c.distributed_task() {
                Some(t) => vec![task(t), actor_task(t)],
                None => Vec::new(),
            },
            _ => Vec::new(),
        }
    }
}

pub fn run(cli: Cli) -> Result<()> {
    let mut overrides = cli.overrides;
    if let Some(engine) = &cli.engine {
        overrides.push(format!("arena.engine={engine}"));
    }
    overrides.extend(cli.command.implied_overrides());
    let config = crate::config::load(cli.config.as_deref(), &overrides)?;
    let globals = Globals {
        config: cli.config.clone(),
        overrides: overrides.clone(),
        seed: cli.seed,
    };
    let seed = cli.seed.unwrap_or(0);
    match cli.command {
        Command::Robot(c) => robot::run(c),
        Command::Sim(c) => sim::run(c, config, seed),
        Command::Train(c) => train::run(c, config, &globals),
        Command::Eval(c) => train::eval(c, config, &overrides),
        Command::Bench(c) => bench::run(c, seed),
        Command::League(c) => league::run(c, config),
        Command::Tournament(c) => tournament::run(c, config, &globals),
        Command::Selfplay(c) => selfplay_run::run(c, &globals),
        Command::Bout(c) => bout::run(c),
        Command::Learner(a) => learner::run(a, config, cli.seed),
        Command::Actor(a) => actor::run(a, config, cli.seed),
        Command::Status(a) => status::run(a, config),
        Command::Motion(c) => motion::run(c, config),
        Command::Export(c) => deploy::export_run(c, &config, &overrides, seed),
        Command::Deploy(c) => deploy::deploy_run(c, &config, seed),
        Command::Demo {
            seconds,
            red,
            blue,
            scripted,
            record,
            json,
        } => {
            let found = |models: &[&str]| {
                models
                    .iter()
                    .map(PathBuf::from)
                    .find(|d| !scripted && d.is_dir())
            };
            let red = red.or_else(|| found(&[DEMO_LEAGUE, DEMO_WARMUP]));
            let blue = blue.or_else(|| found(&[DEMO_LEAGUE]));
            demo(config, &overrides, seed, seconds, [red, blue], record, json)
        }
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

/// A log line above a progress bar, or on stderr when the bar is hidden
/// (not a terminal, e.g. under nohup: indicatif then drops its own
/// `println`, and the line would be lost).
pub fn say(pb: &indicatif::ProgressBar, line: String) {
    if pb.is_hidden() {
        eprintln!("{line}");
    } else {
        pb.println(line);
    }
}

/// Prints a value as pretty JSON.
pub fn print_json<T: serde::Serialize>(value: &T) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// The league boxer the demo puts in both corners when it is there.
const DEMO_LEAGUE: &str = "models/ls-nfsp";
/// The warmup model the demo puts in the red corner otherwise.
const DEMO_WARMUP: &str = "models/warmup-latent";

fn demo(
    config: crate::config::Config,
    overrides: &[String],
    seed: u64,
    seconds: f64,
    corners: [Option<PathBuf>; 2],
    record: Option<PathBuf>,
    json: bool,
) -> Result<()> {
    use striker_sim::record::{Recorder, RobotVisual};
    let model = striker_sim::robot::g1();
    let library = striker_sim::motion::MotionLibrary::builtin(&model);
    // The bout is this command's configuration (engine included); a
    // policy's run folder gives only its networks.
    let boxing = config.boxing_config();
    let corner = |seat: usize| -> Result<crate::jobs::CornerSpec> {
        Ok(match &corners[seat] {
            Some(dir) => {
                crate::bouts::frozen_policy(dir, None, overrides)
                    .with_context(|| {
                        format!("demo {} corner {}", ["red", "blue"][seat], dir.display())
                    })?
                    .0
            }
            None => crate::jobs::scripted_boxer(&model, &boxing, &library, seat)?,
        })
    };
    let (red, blue) = (corner(0)?, corner(1)?);
    let recorder = match &record {
        Some(path) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)?;
            }
            let robots = RobotVisual::bout_pair();
            Some(Recorder::create_with_config(
                path,
                &model,
                &robots,
                config.record.clone(),
            )?)
        }
        None => None,
    };
    let report = crate::jobs::demo(&model, boxing, [red, blue], seconds, seed, recorder)?;
    if json {
        return print_json(&report);
    }
    let e = &report.end;
    println!(
        "red: {}\nblue: {}\nbout ended at {:.2} s: {:?}, winner {:?}",
        report.corners[0], report.corners[1], e.time, e.reason, e.winner
    );
    for (r, m) in report.metrics.iter().enumerate() {
        println!(
            "robot {r} ({}): hits {}, attempts {}, landing rate {:.2}, ER {:.2}, BOS {:.3}, TS {:.2} N·m",
            report.results[r],
            m.hits,
            m.attempts,
            m.landing_rate,
            m.engagement_rate,
            m.base_stability,
            m.torque_smoothness
        );
    }
    if let Some(p) = record {
        println!(
            "replay written to {} (open it in Foxglove, or `striker replay {}`)",
            p.display(),
            p.display()
        );
    }
    Ok(())
}
