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
use anyhow::{Result, bail};
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use striker_learner::service::StatusBoard;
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

    /// Opens the planned transports (and, on Zenoh, the status query).
    pub fn open(&self, config: &Config, _board: &StatusBoard) -> Result<Opened> {
        let mut transports: Vec<Arc<dyn Transport>> = Vec::new();
        if self.zenoh {
            bail!("zenoh: not built into this striker yet");
        }
        if self.iceoryx2 {
            transports.push(iceoryx2(config)?);
        }
        Ok(Opened { transports })
    }
}

/// Open transports; keep alive while they are used.
pub struct Opened {
    pub transports: Vec<Arc<dyn Transport>>,
}

/// Applies the learner's transport flags to `config`; which transports to open.
pub fn learner_plan(config: &mut Config, args: &LearnerArgs) -> Result<LearnerPlan> {
    if let Some(p) = &args.prefix {
        config.transport.iceoryx2.prefix = p.clone();
    }
    let zenoh = !args.listen.is_empty();
    let s = &args.security;
    let any_security = s.users_file.is_some() || s.tls_cert.is_some() || args.acl_actors.is_some();
    if any_security && !zenoh {
        bail!("--users-file, --tls-* and --acl-actors secure Zenoh: give a --listen endpoint");
    }
    Ok(LearnerPlan {
        zenoh,
        iceoryx2: args.iceoryx2 || !zenoh,
    })
}

/// The iceoryx2 transport of `[transport.iceoryx2]`.
pub fn iceoryx2(config: &Config) -> Result<Arc<dyn Transport>> {
    Ok(Arc::new(Iceoryx2Transport::open(
        config.transport.iceoryx2.clone(),
    )?))
}

/// Applies the actor's transport flags to `config`; the transport to use.
pub fn actor_plan(config: &mut Config, args: &ActorArgs) -> Result<ActorTransport> {
    if let Some(p) = &args.prefix {
        config.transport.iceoryx2.prefix = p.clone();
    }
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
        bail!("zenoh: not built into this striker yet");
    }
    Ok(kind)
}

/// Opens the actor's transport.
pub fn actor_transport(config: &Config, kind: ActorTransport) -> Result<Arc<dyn Transport>> {
    match kind {
        ActorTransport::Iceoryx2 => iceoryx2(config),
        ActorTransport::Zenoh => bail!("zenoh: not built into this striker yet"),
    }
}

/// Queries a learner's status over Zenoh; the first reply's bytes.
pub fn query_status(
    _config: &mut Config,
    _args: &StatusArgs,
    _timeout: std::time::Duration,
) -> Result<Vec<u8>> {
    bail!("zenoh: not built into this striker yet")
}
