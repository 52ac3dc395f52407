//! `striker actor`: one actor process over Zenoh (`--connect`) or iceoryx2
//! (same host). SIGTERM/SIGINT stop it gracefully: it finishes the chunk
//! in hand, sends its final heartbeat and exits 0.

use super::transports::{self, ClientSecurityArgs};
use crate::config::Config;
use anyhow::Result;
use clap::{Args, ValueEnum};
use serde::Serialize;
use striker_actor::ActorConfig;
use striker_proto::Shutdown;

/// The transport of an actor process.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ActorTransport {
    Zenoh,
    Iceoryx2,
}

#[derive(Args, Debug)]
pub struct ActorArgs {
    /// The learner's Zenoh endpoint, e.g. `tcp/learner-host:7447`;
    /// repeatable.
    #[arg(long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Default: zenoh with --connect, else `transport.kind`.
    #[arg(long, value_enum)]
    pub transport: Option<ActorTransport>,
    /// iceoryx2 service prefix and Zenoh key prefix (default "striker").
    #[arg(long)]
    pub prefix: Option<String>,
    /// Environments hosted (`actor.envs`).
    #[arg(long)]
    pub envs: Option<usize>,
    /// This actor's stable id (`actor.actor_id`).
    #[arg(long)]
    pub id: Option<u32>,
    /// Insist on this task with its default settings (`actor.task`): refuse
    /// a learner whose published task spec differs. Without it the actor
    /// builds whatever the learner publishes.
    #[arg(long, value_parser = ["cartpole", "pendulum", "duel", "tracker"])]
    pub task: Option<String>,
    #[command(flatten)]
    pub security: ClientSecurityArgs,
    /// A league server's Zenoh endpoint (`striker league serve
    /// --selfplay`), for tasks whose opponents the league assigns; it
    /// gets the best response's samples and every episode's result.
    #[arg(long, value_name = "ENDPOINT")]
    pub league: Vec<String>,
    /// Print the actor's report as JSON on stdout when it stops.
    #[arg(long)]
    pub json: bool,
    /// Print the effective configuration and exit.
    #[arg(long)]
    pub dry_run: bool,
}

/// What `--dry-run` prints.
#[derive(Serialize)]
struct Effective<'a> {
    transport_used: ActorTransport,
    actor: &'a ActorConfig,
    transport: &'a striker_proto::transport::TransportConfig,
}

pub fn run(args: ActorArgs, mut config: Config, seed: Option<u64>) -> Result<()> {
    let ac = &mut config.actor;
    if let Some(n) = args.envs {
        ac.envs = n;
    }
    if let Some(id) = args.id {
        ac.actor_id = id;
    }
    if let Some(s) = seed {
        ac.seed = s;
    }
    let kind = transports::actor_plan(&mut config, &args)?;
    config.validate()?;
    if args.dry_run {
        if config.transport.zenoh.password.is_some() {
            config.transport.zenoh.password = Some("<redacted>".into());
        }
        let e = Effective {
            transport_used: kind,
            actor: &config.actor,
            transport: &config.transport,
        };
        print!("{}", toml::to_string(&e)?);
        return Ok(());
    }
    let shutdown = Shutdown::new();
    crate::signals::stop_on_signals(&shutdown, "striker actor")?;
    let Some(transport) = transports::actor_transport(&config, kind, &shutdown)? else {
        anyhow::bail!("stopped before reaching the learner");
    };
    let league = if args.league.is_empty() {
        None
    } else {
        let mut z = config.transport.zenoh.clone();
        z.listen.clear();
        transports::connect_with(&mut z, &args.league, &args.security);
        z.validate()?;
        let t = striker_proto::transport::zenoh::ZenohTransport::open(z)?;
        Some(striker_actor::LeagueLink::new(t))
    };
    let report =
        striker_actor::run_with_league(config.actor.clone(), transport, &shutdown, league.clone())?;
    if let Some(l) = &league {
        let c = l.counts();
        eprintln!(
            "actor {}: league: {} sample batches and {} results acknowledged, {} refused, {} dropped, {} waits for the league, {} policies fetched",
            report.actor_id,
            c.samples_sent,
            c.matches_sent,
            c.refused,
            c.dropped,
            c.waits,
            c.policies_fetched
        );
    }
    if args.json {
        return super::print_json(&report);
    }
    eprintln!(
        "actor {} run {:016x}: {:?} after {} chunks, {} env steps in {:.1} s (policy v{}, {} backpressure retries, {} reconnects, goodbye {})",
        report.actor_id,
        report.run_id,
        report.stop,
        report.chunks_sent,
        report.env_steps,
        report.wall_s,
        report
            .policy_version
            .map_or("-".to_string(), |v| v.to_string()),
        report.backpressure_retries,
        report.reconnects,
        report.said_goodbye
    );
    Ok(())
}
