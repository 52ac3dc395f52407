//! `striker status`: a running learner's `StatusReport`, through a Zenoh
//! query on `{prefix}/status` (`--connect`), or read from a local run
//! folder's status.json (`--run-dir`, e.g. an iceoryx2-only learner);
//! printed as a table or, with `--json`, as the JSON the learner sent.

use super::transports::{self, ClientSecurityArgs};
use crate::config::Config;
use anyhow::{Context, Result};
use clap::Args;
use serde_json::Value;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Args, Debug)]
pub struct StatusArgs {
    /// The learner's Zenoh endpoint.
    #[arg(long, value_name = "ENDPOINT", default_value = "tcp/127.0.0.1:7447")]
    pub connect: String,
    /// Zenoh key prefix (default "striker").
    #[arg(long)]
    pub prefix: Option<String>,
    /// Read RUN_DIR/status.json instead of querying over Zenoh.
    #[arg(long, conflicts_with = "connect")]
    pub run_dir: Option<PathBuf>,
    #[command(flatten)]
    pub security: ClientSecurityArgs,
    /// How long to wait for the learner's answer.
    #[arg(long, default_value_t = 3000)]
    pub timeout_ms: u64,
    /// Print the status JSON as it came.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: StatusArgs, mut config: Config) -> Result<()> {
    let status: Value = match &args.run_dir {
        Some(dir) => {
            let path = dir.join("status.json");
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?
        }
        None => {
            let timeout = Duration::from_millis(args.timeout_ms);
            let bytes = transports::query_status(&mut config, &args, timeout)?;
            serde_json::from_slice(&bytes).context("the learner's status reply is not JSON")?
        }
    };
    if args.json {
        return super::print_json(&status);
    }
    print!("{}", table(&status));
    Ok(())
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// A JSON value as table text (strings unquoted), so widths apply.
fn txt(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "-".into(),
        v => v.to_string(),
    }
}

/// The report for humans: the learner, then one line per actor run.
pub fn table(s: &Value) -> String {
    let mut out = String::new();
    let mean = match s["mean_return"].as_f64() {
        Some(m) => format!("{m:.1}"),
        None => "-".into(),
    };
    let c = &s["counters"];
    out += &format!(
        "learner {}  phase {}  policy v{}  mean return {} ({} episodes)  {:.0} samples/s  queue {}\n",
        s["learner_run_id"].as_str().unwrap_or("?"),
        s["phase"].as_str().unwrap_or("?"),
        s["policy_version"],
        mean,
        s["episodes_in_window"],
        num(&s["samples_per_s"]),
        s["queue_depth"],
    );
    out += &format!(
        "lag of the last update min/mean/max {}/{:.2}/{}  updates {}\n",
        s["lag"]["min"],
        num(&s["lag"]["mean"]),
        s["lag"]["max"],
        c["updates"],
    );
    let mut rejects: Vec<String> = Vec::new();
    if let Some(r) = c["rejected"].as_object() {
        for (reason, n) in r {
            if n.as_u64().unwrap_or(0) > 0 {
                rejects.push(format!("{reason} {n}"));
            }
        }
    }
    out += &format!(
        "chunks received {}  applied {}  rejected: {}\n",
        c["received"],
        c["applied"],
        if rejects.is_empty() {
            "none".to_string()
        } else {
            rejects.join(", ")
        }
    );
    out += &format!(
        "{:>5}  {:16}  {:12}  {:>4}  {:>8}  {:>6}  {:>6}  {:>6}  {:>7}  {:>7}  {:>9}  state\n",
        "actor",
        "run",
        "host",
        "envs",
        "steps/s",
        "policy",
        "sent",
        "recv",
        "applied",
        "rss MiB",
        "last seen"
    );
    for a in s["actors"].as_array().into_iter().flatten() {
        let state = if a["superseded"] == Value::Bool(true) {
            "superseded"
        } else if a["finished"] == Value::Bool(true) {
            "finished"
        } else {
            "live"
        };
        let seen = match a["last_seen_s"].as_f64() {
            Some(t) => format!("{t:.1} s"),
            None => "-".into(),
        };
        out += &format!(
            "{:>5}  {:16}  {:12}  {:>4}  {:>8.0}  {:>6}  {:>6}  {:>6}  {:>7}  {:>7.1}  {:>9}  {state}\n",
            txt(&a["actor_id"]),
            txt(&a["run_id"]),
            txt(&a["hostname"]),
            txt(&a["envs"]),
            num(&a["steps_per_s"]),
            txt(&a["policy_version"]),
            txt(&a["chunks_sent"]),
            txt(&a["chunks_received"]),
            txt(&a["applied"]),
            num(&a["rss_bytes"]) / (1024.0 * 1024.0),
            seen,
        );
    }
    out
}
