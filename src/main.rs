//! `striker`: the command-line front of Striker. It parses arguments, loads
//! the configuration and calls into the library crates.

mod cli;
mod config;
mod signals;

use clap::Parser;

fn main() {
    let args = cli::Cli::parse();
    if let Err(e) = cli::run(args) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
