//! `striker league ...`: the league's store from the command line:
//! participants in, results in, standings out.

use anyhow::{Context, Result};
use std::io::{BufRead, Write};
use std::path::PathBuf;
use striker_league::ratings::elo_with_intervals;
use striker_league::standings::{co_ratings, games};
use striker_league::{BoutRecord, Participant, Store, Stored};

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
    /// Registers a participant: a scripted opponent (`--scripted standing`,
    /// `--scripted clip:guard,jab`) or a trained policy (`--run DIR`, its
    /// latest checkpoint hashed); prints its id.
    Add {
        #[arg(long)]
        db: PathBuf,
        name: String,
        #[arg(long, conflicts_with = "run", required_unless_present = "run")]
        scripted: Option<String>,
        #[arg(long)]
        run: Option<PathBuf>,
    },
    /// Bradley–Terry Elo (anchored on the lowest id, 95 % bootstrap
    /// intervals) and safety co-ratings of the stored bouts.
    Standings {
        #[arg(long)]
        db: PathBuf,
        /// Only this tournament's bouts (default: all).
        #[arg(long)]
        tournament: Option<String>,
        /// Bootstrap resamples.
        #[arg(long, default_value_t = 1000)]
        resamples: usize,
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cmd: LeagueCmd) -> Result<()> {
    match cmd {
        LeagueCmd::Ingest { db } => ingest(&db),
        LeagueCmd::Add {
            db,
            name,
            scripted,
            run,
        } => {
            let p = match (scripted, run) {
                (Some(spec), _) => Participant::scripted(&name, &spec),
                (None, Some(dir)) => {
                    let file = striker_learner::tracker::latest_checkpoint(&dir)?;
                    let ck = striker_nn::Checkpoint::load(&file)?;
                    let space = match ck.metadata("warmup.variant") {
                        Some(v) if v.starts_with("latent") => "latent",
                        Some(_) => "raw-29",
                        None => "unknown",
                    };
                    Participant::checkpoint(&name, &dir.display().to_string(), &file, space)
                }
                (None, None) => unreachable!("clap requires one"),
            };
            let id = Store::open(&db)?.add_policy(&p)?;
            println!("{id}");
            Ok(())
        }
        LeagueCmd::Standings {
            db,
            tournament,
            resamples,
            json,
        } => standings(&db, tournament.as_deref(), resamples, json),
    }
}

fn standings(
    db: &std::path::Path,
    tournament: Option<&str>,
    resamples: usize,
    json: bool,
) -> Result<()> {
    let store = Store::open(db)?;
    let bouts = match tournament {
        Some(t) => store.bouts(t)?,
        None => store.all_bouts()?,
    };
    let (ids, g) = games(&bouts);
    if ids.len() < 2 {
        anyhow::bail!("{}: fewer than two participants have bouts", db.display());
    }
    let rated = elo_with_intervals(ids.len(), &g, 0, resamples, 0)?;
    let co = co_ratings(&bouts);
    let mut rows = Vec::new();
    for (k, id) in ids.iter().enumerate() {
        let p = store.policy(*id)?;
        let (elo, lo, hi) = rated[k];
        rows.push(serde_json::json!({
            "id": id, "name": p.name, "elo": elo, "elo_lo": lo, "elo_hi": hi, "co": co[id],
        }));
    }
    rows.sort_by(|a, b| {
        b["elo"]
            .as_f64()
            .unwrap()
            .total_cmp(&a["elo"].as_f64().unwrap())
    });
    if json {
        return super::print_json(&serde_json::json!({ "bouts": bouts.len(), "standings": rows }));
    }
    println!(
        "{} bouts; Elo anchored on {} = 0",
        bouts.len(),
        store.policy(ids[0])?.name
    );
    println!(
        "| participant | Elo | 95 % | bouts | falls/min | BOS | TS_tau (N m) | eta_hit | ER |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let c = &r["co"];
        let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        println!(
            "| {} | {:.0} | [{:.0}, {:.0}] | {} | {:.2} | {:.3} | {:.2} | {:.3} | {:.3} |",
            r["name"].as_str().unwrap_or(""),
            f(&r["elo"]),
            f(&r["elo_lo"]),
            f(&r["elo_hi"]),
            c["bouts"],
            f(&c["falls_per_minute"]),
            f(&c["base_stability"]),
            f(&c["torque_smoothness"]),
            f(&c["landing_rate"]),
            f(&c["engagement_rate"]),
        );
    }
    Ok(())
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
