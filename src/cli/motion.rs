//! `striker motion inspect|play|builtin`.

use crate::config::Config;
use anyhow::Result;
use clap::Subcommand;

#[derive(Subcommand, Debug)]
pub enum MotionCmd {}

pub fn run(cmd: MotionCmd, _config: Config) -> Result<()> {
    match cmd {}
}
