//! `striker motion inspect|play|builtin|cache`.

use crate::config::Config;
use anyhow::{Context, Result};
use clap::Subcommand;
use std::path::{Path, PathBuf};
use striker_sim::motion::{MotionLibrary, builtin_names, inspect, write_cache};
use striker_sim::record::{Recorder, RobotVisual};
use striker_sim::robot::{RobotModel, g1};

#[derive(Subcommand, Debug)]
pub enum MotionCmd {
    /// Summarise each clip of a LAFAN-style G1 CSV (or a folder, a cache, `builtin`).
    Inspect {
        source: String,
        #[arg(long)]
        json: bool,
    },
    /// Kinematic playback of a clip into an MCAP recording.
    Play {
        source: String,
        /// Clip name (default: the first clip of the source).
        #[arg(long)]
        clip: Option<String>,
        #[arg(long)]
        record: PathBuf,
    },
    /// The built-in boxing clips.
    Builtin {
        #[arg(long)]
        list: bool,
        #[arg(long)]
        json: bool,
    },
    /// Write a compact binary cache of a motion source.
    Cache {
        source: String,
        #[arg(long)]
        out: PathBuf,
    },
}

/// `builtin`, a CSV file, a folder of CSVs or a cache file.
pub fn load_library(source: &str, model: &RobotModel) -> Result<MotionLibrary> {
    if source == "builtin" {
        return Ok(MotionLibrary::builtin(model));
    }
    Ok(MotionLibrary::load(Path::new(source), model)?)
}

pub fn run(cmd: MotionCmd, config: Config) -> Result<()> {
    let model = g1();
    match cmd {
        MotionCmd::Inspect { source, json } => {
            let lib = load_library(&source, &model)?;
            let summaries: Vec<_> = lib.clips.iter().map(|c| inspect(c, &model)).collect();
            if json {
                return super::print_json(&summaries);
            }
            for s in &summaries {
                println!(
                    "{}: {} frames at {} Hz ({:.2} s), root path {:.2} m, max |q̇| {:.2} rad/s ({}), {} frames near limits",
                    s.name,
                    s.frames,
                    s.fps,
                    s.duration_s,
                    s.root_path_length_m,
                    s.max_joint_velocity,
                    s.max_joint_velocity_joint,
                    s.frames_near_limits
                );
            }
            Ok(())
        }
        MotionCmd::Play {
            source,
            clip,
            record,
        } => {
            let lib = load_library(&source, &model)?;
            let c = match &clip {
                Some(name) => lib
                    .get(name)
                    .with_context(|| format!("{source} has no clip `{name}`"))?,
                None => lib
                    .clips
                    .first()
                    .with_context(|| format!("{source} has no clips"))?,
            };
            let rec = Recorder::create_with_config(
                &record,
                &model,
                &[RobotVisual {
                    name: "g1".into(),
                    color: [0.85, 0.2, 0.15, 1.0],
                }],
                config.record,
            )?;
            let frames = crate::jobs::play(&model, c, rec)?;
            println!(
                "{}: {frames} frames ({:.2} s) written to {}",
                c.name,
                c.duration(),
                record.display()
            );
            Ok(())
        }
        MotionCmd::Builtin { list: _, json } => {
            let names = builtin_names();
            if json {
                return super::print_json(&names);
            }
            for n in names {
                println!("{n}");
            }
            Ok(())
        }
        MotionCmd::Cache { source, out } => {
            let lib = load_library(&source, &model)?;
            write_cache(&lib, &out)?;
            let frames: usize = lib.clips.iter().map(|c| c.frames.len()).sum();
            println!(
                "{} clips, {frames} frames written to {}",
                lib.clips.len(),
                out.display()
            );
            Ok(())
        }
    }
}
