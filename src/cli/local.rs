//! `striker train cartpole|pendulum --actors N`: everything on this host.
//! The learner runs in this process on iceoryx2 under a prefix unique to
//! the run; `N` child processes `striker actor --transport iceoryx2 ...`
//! (this same executable) are supervised, restarted when they die
//! ([`super::supervise`]), and stopped with SIGTERM once training stops so
//! that the learner's drain sees their final heartbeats.
//!
//! Training stops at the target return (`learner.target_return`, else 475
//! for CartPole, -200 for Pendulum) or after `--steps` samples
//! (`learner.max_updates` when set). Each actor hosts
//! `ceil(learner.ppo.num_envs / N)` environments. The run folder is the
//! learner's (see [`super::learner`]) plus `actors.json` (the supervisor's
//! roster) and `actors/actor-<id>.log` (each child's output); report.json
//! gets a `supervisor` section (`restarts`, `killed_at_stop`, `actors`).

use super::Globals;
use super::learner::{self, Serve};
use super::supervise::{ChildSpec, Supervisor};
use crate::config::Config;
use anyhow::{Context, Result};
use std::ffi::OsString;
use std::path::PathBuf;
use std::time::Duration;
use striker_learner::service::StatusBoard;
use striker_proto::Shutdown;
use striker_proto::transport::iceoryx2::cleanup_dead_nodes;

/// How long stopped actors get to send their final heartbeat and exit.
const ACTOR_GRACE: Duration = Duration::from_secs(10);

/// The options of `striker train TASK --actors N`.
pub struct LocalRun {
    pub task: &'static str,
    pub actors: usize,
    pub steps: u64,
    pub prefix: Option<String>,
    pub run_dir: Option<PathBuf>,
    pub json: bool,
}

/// The mean return that counts as solved.
fn default_target(task: &str) -> f64 {
    match task {
        "pendulum" => -200.0,
        _ => 475.0,
    }
}

pub fn run(opts: LocalRun, mut config: Config, g: &Globals) -> Result<()> {
    anyhow::ensure!(opts.actors >= 1, "--actors must be at least 1");
    let lc = &mut config.learner;
    if let Some(d) = &opts.run_dir {
        lc.run_dir = d.clone();
    }
    if let Some(s) = g.seed {
        lc.seed = s;
    }
    lc.target_return = lc.target_return.or(Some(default_target(opts.task)));
    if lc.max_updates == 0 {
        let batch = (lc.ppo.num_envs * lc.ppo.steps_per_env) as u64;
        lc.max_updates = opts.steps.div_ceil(batch).max(1);
    }
    let prefix = opts
        .prefix
        .clone()
        .unwrap_or_else(|| format!("train-{}", std::process::id()));
    config.transport.iceoryx2.prefix = prefix.clone();
    config.validate()?;
    let envs = lc_envs(&config, opts.actors);

    let shutdown = Shutdown::new();
    crate::signals::stop_on_signals(&shutdown, "striker train")?;
    let run_dir = config.learner.run_dir.clone();
    learner::prepare_run_dir(&run_dir, &config)?;
    let logs = run_dir.join("actors");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    // The learner's node first: it cleans dead nodes a crashed earlier run
    // of this prefix left.
    let transport = super::transports::iceoryx2(&config)?;

    let exe = std::env::current_exe().context("the path of this executable")?;
    let specs = (0..opts.actors as u32)
        .map(|id| ChildSpec {
            actor_id: id,
            program: exe.clone(),
            args: actor_args(g, &prefix, envs, id, opts.task),
            log: logs.join(format!("actor-{id}.log")),
        })
        .collect();
    let bar = learner::progress_bar(opts.json);
    let events = bar.clone();
    let mut supervisor = Supervisor::start(
        specs,
        &run_dir.join("actors.json"),
        &shutdown,
        Box::new(move |line| super::say(&events, line)),
    )?;
    let result = learner::serve(Serve {
        config: config.learner.clone(),
        transports: vec![transport.clone()],
        shutdown,
        board: StatusBoard::new(),
        bar,
        on_stop_training: Some(Box::new(supervisor.stopper())),
    });
    let sup = supervisor.finish(ACTOR_GRACE);
    if sup.killed_at_stop > 0 {
        // Killed actors leave shared memory behind; the prefix is ours.
        cleanup_dead_nodes(&config.transport.iceoryx2)?;
    }
    drop(transport);
    let report = result?;
    let mut value = serde_json::to_value(&report)?;
    value["supervisor"] = serde_json::to_value(&sup)?;
    value["prefix"] = prefix.into();
    learner::finish(&run_dir, &value, &report, opts.json)?;
    if !opts.json && sup.restarts > 0 {
        println!("actors restarted {} times", sup.restarts);
    }
    Ok(())
}

/// Environments per actor: the update's `num_envs` spread over the actors.
fn lc_envs(config: &Config, actors: usize) -> usize {
    config.learner.ppo.num_envs.div_ceil(actors)
}

/// `striker [globals] actor --transport iceoryx2 ...` for actor `id`.
fn actor_args(g: &Globals, prefix: &str, envs: usize, id: u32, task: &str) -> Vec<OsString> {
    let mut a: Vec<OsString> = Vec::new();
    if let Some(c) = &g.config {
        a.push("--config".into());
        a.push(c.into());
    }
    for o in &g.overrides {
        a.push("--set".into());
        a.push(o.into());
    }
    if let Some(s) = g.seed {
        a.push("--seed".into());
        a.push(s.to_string().into());
    }
    for s in [
        "actor",
        "--transport",
        "iceoryx2",
        "--prefix",
        prefix,
        "--envs",
        &envs.to_string(),
        "--id",
        &id.to_string(),
        "--task",
        task,
    ] {
        a.push(s.into());
    }
    a
}
