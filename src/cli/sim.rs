//! `striker sim stand|bench|mjcf`.

use crate::config::Config;
use crate::jobs;
use anyhow::{Context, Result};
use clap::Subcommand;
use striker_sim::arena::ArenaConfig;
use striker_sim::robot::g1;

#[derive(Subcommand, Debug)]
pub enum SimCmd {
    /// Hold the robots with the standing controller; report pelvis heights each second.
    Stand {
        #[arg(long, default_value_t = 2)]
        robots: usize,
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        #[arg(long)]
        json: bool,
    },
    /// Physics and control steps per second on one thread, observations and contacts included.
    Bench {
        #[arg(long, default_value_t = 2)]
        robots: usize,
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        #[arg(long)]
        json: bool,
    },
    /// Write the arena scene as MJCF (the model the MuJoCo engine steps).
    Mjcf {
        #[arg(long, default_value_t = 2)]
        robots: usize,
        /// Output file; stdout if absent.
        #[arg(long)]
        out: Option<std::path::PathBuf>,
    },
}

/// The arena config with the command's robot count, validated.
fn with_robots(config: Config, robots: usize) -> Result<ArenaConfig> {
    let arena = ArenaConfig {
        robots,
        ..config.arena
    };
    arena.validate()?;
    Ok(arena)
}

pub fn run(cmd: SimCmd, config: Config, seed: u64) -> Result<()> {
    let model = g1();
    match cmd {
        SimCmd::Stand {
            robots,
            seconds,
            json,
        } => {
            let r = jobs::stand(&model, with_robots(config, robots)?, seconds, seed)?;
            if json {
                return super::print_json(&r);
            }
            for (i, h) in r.pelvis_heights.iter().enumerate() {
                let hs: Vec<String> = h.iter().map(|z| format!("{z:.3}")).collect();
                println!("robot {i} pelvis z (m) per second: {}", hs.join(" "));
            }
            println!("upright: {}", r.upright);
            Ok(())
        }
        SimCmd::Mjcf { robots, out } => {
            let xml = jobs::arena_mjcf(&model, &with_robots(config, robots)?)?;
            match out {
                Some(path) => std::fs::write(&path, xml)
                    .with_context(|| format!("writing {}", path.display()))?,
                None => print!("{xml}"),
            }
            Ok(())
        }
        SimCmd::Bench {
            robots,
            seconds,
            json,
        } => {
            let r = jobs::bench(&model, with_robots(config, robots)?, seconds, seed)?;
            if json {
                return super::print_json(&r);
            }
            println!(
                "{}: {} robot(s), {:.0} s simulated in {:.2} s: {:.0} physics steps/s, {:.0} control steps/s",
                r.engine,
                r.robots,
                r.seconds,
                r.wall_s,
                r.physics_steps_per_s,
                r.control_steps_per_s
            );
            let p = &r.profile;
            println!(
                "time split: physics {:.1}%, read-back {:.1}%, rules+metrics {:.1}%, observations {:.1}%",
                100.0 * p.step.physics_s / r.wall_s,
                100.0 * p.step.readback_s / r.wall_s,
                100.0 * p.step.rules_s / r.wall_s,
                100.0 * p.observations_s / r.wall_s
            );
            Ok(())
        }
    }
}
