//! `striker bout resim ID`: a stored league bout played again from what
//! the store kept (its tournament's bout configuration, the seed, the
//! participants' checkpoints, checked by sha256), compared field by field
//! and bit for bit with the stored result, and written to MCAP.

use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use striker_league::wire::Assignment;
use striker_league::{BoutRecord, Store};

#[derive(clap::Subcommand, Debug)]
pub enum BoutCmd {
    /// Re-simulates stored bout ID (`tournament/pairing/round/corner`)
    /// and checks that it reproduces the stored result bit for bit; exits
    /// with an error naming the first differing field if not.
    Resim {
        id: String,
        #[arg(long)]
        db: PathBuf,
        /// The MCAP replay (Foxglove), default ID with `/` as `_`.mcap.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

/// The stored bout `id` and the assignment that plays it again.
pub fn resim_inputs(store: &Store, id: &str) -> Result<(BoutRecord, Assignment)> {
    let b = store
        .bout(id)?
        .with_context(|| format!("no bout `{id}` in the store"))?;
    let t = store
        .tournament(&b.tournament)?
        .with_context(|| format!("bout {id}: its tournament `{}` is not stored", b.tournament))?;
    if t.config_hash != b.config_hash {
        bail!(
            "bout {id}: configuration {} but its tournament's is {}",
            b.config_hash,
            t.config_hash
        );
    }
    let a = Assignment {
        tournament: b.tournament.clone(),
        pairing: b.pairing,
        round: b.round,
        corner: b.corner,
        seed: b.seed,
        engine: b.engine.clone(),
        config: t.config,
        config_hash: t.config_hash,
        red: store.policy(b.red)?,
        blue: store.policy(b.blue)?,
    };
    Ok((b, a))
}

/// The first field in which two results of one bout differ, bits
/// included (the actor and binary that played it aside: the caller
/// compares binaries).
pub fn first_difference(a: &BoutRecord, b: &BoutRecord) -> Option<String> {
    let (mut x, mut y) = (
        serde_json::to_value(a).expect("serialises"),
        serde_json::to_value(b).expect("serialises"),
    );
    for v in [&mut x, &mut y] {
        v["actor"] = serde_json::Value::Null;
        v["binary_version"] = serde_json::Value::Null;
    }
    let (x, y) = (x.as_object().unwrap(), y.as_object().unwrap());
    x.iter()
        .find(|(k, v)| y.get(*k) != Some(v))
        .map(|(k, v)| format!("{k}: stored {v}, replayed {}", y[k]))
}

pub fn run(cmd: BoutCmd) -> Result<()> {
    match cmd {
        BoutCmd::Resim { id, db, out, json } => {
            let store = Store::open(&db)?;
            let (stored, a) = resim_inputs(&store, &id)?;
            let out =
                out.unwrap_or_else(|| PathBuf::from(format!("{}.mcap", id.replace('/', "_"))));
            let ours = crate::bouts::binary_version();
            let replayed = crate::bouts::Roster::default().play(&a, &stored.actor, Some(&out))?;
            let diff = first_difference(&stored, &replayed);
            if json {
                super::print_json(&serde_json::json!({
                    "id": id, "identical": diff.is_none(), "difference": diff,
                    "stored_binary": stored.binary_version, "this_binary": ours,
                    "replay": out, "record": replayed,
                }))?;
            } else {
                println!(
                    "bout {id}: {:?} after {:.2} s, replay written to {}",
                    replayed.outcome,
                    replayed.duration_s,
                    out.display()
                );
            }
            match diff {
                None => {
                    if !json {
                        println!("identical to the stored result, bit for bit");
                    }
                    Ok(())
                }
                Some(d) if stored.binary_version != ours => bail!(
                    "bout {id} differs ({d}); it was played by `{}`, this is `{ours}`: only the same binary and engine promise a bit-exact replay",
                    stored.binary_version
                ),
                Some(d) => bail!("bout {id} differs from the stored result: {d}"),
            }
        }
    }
}
