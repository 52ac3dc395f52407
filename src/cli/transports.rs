//! From command-line flags to the `[transport]` configuration, and the
//! transports the services open.
//!
//! The flags are written into the configuration ([`Config::transport`])
//! before it is validated, so `--dry-run` and `config.toml` show exactly
//! what runs.

use super::actor::{ActorArgs, ActorTransport};
use super::learner::LearnerArgs;
use super::status::StatusArgs;
use crate::config::Config;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use striker_learner::service::StatusBoard;
use striker_proto::transport::zenoh::{
    AclConfig, StatusServer, TlsConfig, ZenohConfig, ZenohTransport,
};
use striker_proto::transport::{Iceoryx2Transport, Transport, TransportKind};

/// The learner side's Zenoh security flags.
#[derive(Args, Debug, Default)]
pub struct SecurityArgs {
    /// Zenoh user/password dictionary (lines `user:password`): every
    /// connecting node must authenticate as one of them.
    #[arg(long, value_name = "FILE")]
    pub users_file: Option<PathBuf>,
    /// TLS: this learner's certificate (PEM); endpoints must be `tls/...`.
    #[arg(long, value_name = "FILE", requires_all = ["tls_key", "tls_ca"])]
    pub tls_cert: Option<PathBuf>,
    /// TLS: the private key of --tls-cert (PEM).
    #[arg(long, value_name = "FILE", requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
    /// TLS: the CA that signed the actors' certificates (PEM).
    #[arg(long, value_name = "FILE", requires = "tls_cert")]
    pub tls_ca: Option<PathBuf>,
    /// Mutual TLS: refuse actors without a certificate signed by --tls-ca.
    #[arg(long, requires = "tls_cert")]
    pub mtls: bool,
}

/// A connecting node's (actor, `striker status`) Zenoh security flags.
#[derive(Args, Debug, Default)]
pub struct ClientSecurityArgs {
    /// User name to authenticate with (the learner's --users-file).
    #[arg(long, requires = "password_file")]
    pub user: Option<String>,
    /// File whose first line is the password of --user.
    #[arg(long, value_name = "FILE", requires = "user")]
    pub password_file: Option<PathBuf>,
    /// TLS: the CA that signed the learner's certificate (PEM); endpoints
    /// must be `tls/...`.
    #[arg(long, value_name = "FILE")]
    pub tls_ca: Option<PathBuf>,
    /// Mutual TLS: this node's certificate (PEM), signed by the learner's CA.
    #[arg(long, value_name = "FILE", requires_all = ["tls_key", "tls_ca"])]
    pub tls_cert: Option<PathBuf>,
    /// Mutual TLS: the private key of --tls-cert (PEM).
    #[arg(long, value_name = "FILE", requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
}

/// Which transports a learner serves.
#[derive(Clone, Copy, Debug)]
pub struct LearnerPlan {
    pub zenoh: bool,
    pub iceoryx2: bool,
}

impl LearnerPlan {
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.zenoh {
            v.push("zenoh");
        }
        if self.iceoryx2 {
            v.push("iceoryx2");
        }
        v
    }

    /// Opens the planned transports; on Zenoh also the status queryable,
    /// answering with `board`'s report as JSON.
    pub fn open(&self, config: &Config, board: &StatusBoard) -> Result<Opened> {
        let mut transports: Vec<Arc<dyn Transport>> = Vec::new();
        let mut status = None;
        if self.zenoh {
            let z = &config.transport.zenoh;
            let zt = Arc::new(ZenohTransport::open(z.clone()).with_context(|| {
                format!("listening on {:?} (transport.zenoh.listen)", z.listen)
            })?);
            let board = board.clone();
            status = Some(zt.serve_status(move || {
                serde_json::to_vec(&board.get()).expect("plain data serialises")
            })?);
            transports.push(zt);
        }
        if self.iceoryx2 {
            transports.push(iceoryx2(config)?);
        }
        Ok(Opened {
            transports,
            _status: status,
        })
    }
}

/// Open transports; keep alive while they are used.
pub struct Opened {
    pub transports: Vec<Arc<dyn Transport>>,
    _status: Option<StatusServer>,
}

/// Applies the learner's transport flags to `config`; which transports to open.
pub fn learner_plan(config: &mut Config, args: &LearnerArgs) -> Result<LearnerPlan> {
    set_prefix(config, args.prefix.as_deref());
    let z = &mut config.transport.zenoh;
    if !args.listen.is_empty() {
        z.listen = args.listen.clone();
    }
    secure_listener(z, &args.security);
    if let Some(n) = args.acl_actors {
        z.acl = Some(AclConfig::for_actor_ids("learner", 0..n));
    }
    let zenoh = !z.listen.is_empty();
    let secured = z.users_file.is_some() || z.tls.is_some() || z.acl.is_some();
    if secured && !zenoh {
        bail!("--users-file, --tls-* and --acl-actors secure Zenoh: give a --listen endpoint");
    }
    if zenoh {
        z.validate()?;
    }
    Ok(LearnerPlan {
        zenoh,
        iceoryx2: args.iceoryx2 || !zenoh,
    })
}

/// A listening side's `--users-file` and `--tls-*` (the learner's, the
/// league server's).
pub fn secure_listener(z: &mut ZenohConfig, s: &SecurityArgs) {
    if let Some(f) = &s.users_file {
        z.users_file = Some(f.clone());
    }
    if let (Some(cert), Some(key), Some(ca)) = (&s.tls_cert, &s.tls_key, &s.tls_ca) {
        z.tls = Some(TlsConfig {
            root_ca: ca.clone(),
            cert: Some(cert.clone()),
            key: Some(key.clone()),
            mtls: s.mtls,
        });
    }
}

/// `--prefix`: the iceoryx2 prefix and the Zenoh key prefix.
fn set_prefix(config: &mut Config, prefix: Option<&str>) {
    if let Some(p) = prefix {
        config.transport.iceoryx2.prefix = p.to_string();
        config.transport.zenoh.prefix = p.to_string();
    }
}

/// A connecting node's endpoints and credentials.
pub fn connect_with(z: &mut ZenohConfig, connect: &[String], s: &ClientSecurityArgs) {
    if !connect.is_empty() {
        z.connect = connect.to_vec();
    }
    if let (Some(user), Some(file)) = (&s.user, &s.password_file) {
        z.user = Some(user.clone());
        z.password_file = Some(file.clone());
        z.password = None;
    }
    if let Some(ca) = &s.tls_ca {
        z.tls = Some(TlsConfig {
            root_ca: ca.clone(),
            cert: s.tls_cert.clone(),
            key: s.tls_key.clone(),
            mtls: s.tls_cert.is_some(),
        });
    }
}

/// The iceoryx2 transport of `[transport.iceoryx2]`.
pub fn iceoryx2(config: &Config) -> Result<Arc<dyn Transport>> {
    Ok(Arc::new(Iceoryx2Transport::open(
        config.transport.iceoryx2.clone(),
    )?))
}

/// Applies the actor's transport flags to `config`; the transport to use.
pub fn actor_plan(config: &mut Config, args: &ActorArgs) -> Result<ActorTransport> {
    set_prefix(config, args.prefix.as_deref());
    let kind = match args.transport {
        Some(k) => k,
        None if !args.connect.is_empty() => ActorTransport::Zenoh,
        None => match config.transport.kind {
            TransportKind::Zenoh => ActorTransport::Zenoh,
            TransportKind::Iceoryx2 => ActorTransport::Iceoryx2,
            TransportKind::InProc => {
                bail!(
                    "transport.kind = \"inproc\" cannot reach another process: use iceoryx2 or zenoh"
                )
            }
        },
    };
    let s = &args.security;
    let any_security = s.user.is_some() || s.tls_ca.is_some();
    if kind == ActorTransport::Iceoryx2 && (!args.connect.is_empty() || any_security) {
        bail!("--connect, --user and --tls-* are Zenoh's: iceoryx2 is same-host shared memory");
    }
    if kind == ActorTransport::Zenoh {
        let z = &mut config.transport.zenoh;
        connect_with(z, &args.connect, s);
        if z.connect.is_empty() && !z.scouting {
            bail!("a Zenoh actor needs the learner's endpoint: --connect tcp/HOST:7447");
        }
        z.validate()?;
    }
    Ok(kind)
}

/// How long an actor waits between attempts to reach the learner.
const CONNECT_RETRY: Duration = Duration::from_secs(1);

/// Opens the actor's transport. A Zenoh session that cannot reach the
/// learner (not up yet, refused) is retried every [`CONNECT_RETRY`] until
/// it opens or `shutdown`; `None` on shutdown.
pub fn actor_transport(
    config: &Config,
    kind: ActorTransport,
    shutdown: &striker_proto::Shutdown,
) -> Result<Option<Arc<dyn Transport>>> {
    match kind {
        ActorTransport::Iceoryx2 => iceoryx2(config).map(Some),
        ActorTransport::Zenoh => {
            let z = &config.transport.zenoh;
            let mut failures = 0u64;
            loop {
                match ZenohTransport::open(z.clone()) {
                    Ok(t) => return Ok(Some(Arc::new(t))),
                    Err(e) => {
                        // The first failure, then one line in ten.
                        if failures.is_multiple_of(10) {
                            eprintln!(
                                "striker actor: cannot reach the learner at {:?} (attempt {}): {e}; retrying",
                                z.connect,
                                failures + 1
                            );
                        }
                        failures += 1;
                    }
                }
                if shutdown.wait_timeout(CONNECT_RETRY) {
                    return Ok(None);
                }
            }
        }
    }
}

/// Queries a learner's status over Zenoh; the first reply's bytes.
/// `timeout` bounds the connection and the query each.
pub fn query_status(config: &mut Config, args: &StatusArgs, timeout: Duration) -> Result<Vec<u8>> {
    set_prefix(config, args.prefix.as_deref());
    let z = &mut config.transport.zenoh;
    connect_with(z, std::slice::from_ref(&args.connect), &args.security);
    z.connect_timeout_ms = timeout.as_millis() as u64;
    let replies = striker_proto::transport::zenoh::query_status(z, timeout)
        .with_context(|| format!("querying {}/status at {}", z.prefix, args.connect))?;
    match replies.into_iter().next() {
        Some(r) => Ok(r),
        None => bail!(
            "no learner answered on {}/status at {} within {timeout:?}",
            z.prefix,
            args.connect
        ),
    }
}
