//! `striker`: the command-line front of Striker. It parses arguments, loads
//! the configuration and calls into the library crates.

mod bench;
mod bouts;
mod cli;
mod config;
mod jobs;
mod signals;

use clap::Parser;

fn main() {
    quiet_on_broken_pipe();
    let args = cli::Cli::parse();
    if let Err(e) = cli::run(args) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// `striker … | head`: when the reader of stdout goes away, `println!`
/// panics on the broken pipe (Rust ignores SIGPIPE). That is not an error
/// of ours: exit 0 without a message or backtrace, as ripgrep does. Every
/// other panic keeps the default report.
fn quiet_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info);
    }));
}
