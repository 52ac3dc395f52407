//! `striker league ...`: the league's store from the command line.

use anyhow::{Context, Result};
use std::io::{BufRead, Write};
use std::path::PathBuf;
use striker_league::{BoutRecord, Store, Stored};

#[derive(clap::Subcommand, Debug)]
pub enum LeagueCmd {
    /// Stores bout results, one JSON `BoutRecord` per line of standard
    /// input; after each line's commit prints `{"ack": ID, "stored":
    /// "new"|"duplicate"}`, or `{"refused": LINE, "error": ...}` for a
    /// result the store refuses (the rest go on). Prints the counts at the
    /// end of the input.
    Ingest {
        /// The store (created if absent).
        #[arg(long)]
        db: PathBuf,
    },
}

pub fn run(cmd: LeagueCmd) -> Result<()> {
    match cmd {
        LeagueCmd::Ingest { db } => ingest(&db),
    }
}

fn ingest(db: &std::path::Path) -> Result<()> {
    let mut store = Store::open(db)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let (mut new, mut duplicate, mut refused) = (0u64, 0u64, 0u64);
    for (i, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.context("reading standard input")?;
        if line.trim().is_empty() {
            continue;
        }
        let reply = match serde_json::from_str::<BoutRecord>(&line)
            .map_err(|e| e.to_string())
            .and_then(|b| {
                store
                    .record_bout(&b)
                    .map(|s| (b.id(), s))
                    .map_err(|e| e.to_string())
            }) {
            Ok((id, s)) => {
                let what = match s {
                    Stored::New => {
                        new += 1;
                        "new"
                    }
                    Stored::Duplicate => {
                        duplicate += 1;
                        "duplicate"
                    }
                };
                serde_json::json!({ "ack": id, "stored": what })
            }
            Err(error) => {
                refused += 1;
                serde_json::json!({ "refused": i + 1, "error": error })
            }
        };
        writeln!(out, "{reply}")?;
        out.flush()?;
    }
    writeln!(
        out,
        "{}",
        serde_json::json!({ "new": new, "duplicate": duplicate, "refused": refused })
    )?;
    Ok(())
}
