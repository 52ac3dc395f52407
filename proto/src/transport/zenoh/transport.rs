//! [`ZenohTransport`]: one zenoh session, the [`Transport`] over it, and the
//! status query.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use ::zenoh::Wait;
use ::zenoh::query::ConsolidationMode;

use super::config::{ZenohConfig, ZenohMode};
use super::publisher::{PublisherParams, ZenohPublisher};
use super::subscriber::{FifoSubscriber, LatestSubscriber};
use crate::transport::{Channel, Publisher, Subscriber, Transport, TransportError};

/// The keys under one prefix.
#[derive(Clone, Debug)]
pub(crate) struct Keys {
    prefix: String,
}

impl Keys {
    fn actor_base(&self, channel: Channel) -> String {
        match channel {
            Channel::Trajectory => format!("{}/traj/", self.prefix),
            Channel::Control => format!("{}/control/", self.prefix),
            Channel::Policy => unreachable!("the policy key has no actor id"),
        }
    }
    fn policy(&self) -> String {
        format!("{}/policy", self.prefix)
    }
    fn status(&self) -> String {
        format!("{}/status", self.prefix)
    }
}

fn session_error(what: &str, e: impl std::fmt::Display) -> TransportError {
    TransportError::Setup {
        reason: format!("zenoh {what}: {e}"),
    }
}

/// A zenoh session carrying Striker's channels (see the module docs).
/// Keep it alive as long as its publishers and subscribers: dropping it
/// closes the session.
pub struct ZenohTransport {
    session: ::zenoh::Session,
    keys: Keys,
    publish_timeout: Duration,
    connect_timeout: Duration,
    receive_queue: usize,
    max_message_bytes: usize,
}

impl ZenohTransport {
    /// Validates `config` and opens the session: listens on
    /// `config.listen`, connects to `config.connect` (failing after
    /// `connect_timeout_ms` if one cannot be reached or refuses the
    /// credentials).
    pub fn open(config: ZenohConfig) -> Result<Self, TransportError> {
        let zc = config.zenoh_config()?;
        let session = ::zenoh::open(zc).wait().map_err(|e| {
            session_error(
                &format!(
                    "open (listen {:?}, connect {:?})",
                    config.listen, config.connect
                ),
                e,
            )
        })?;
        Ok(Self {
            session,
            keys: Keys {
                prefix: config.prefix.clone(),
            },
            publish_timeout: Duration::from_millis(config.publish_timeout_ms),
            connect_timeout: Duration::from_millis(config.connect_timeout_ms),
            receive_queue: config.receive_queue,
            max_message_bytes: config.max_message_bytes,
        })
    }

    /// The zenoh ids of the peers and routers this session has a link to.
    pub fn connected(&self) -> Vec<String> {
        let info = self.session.info();
        info.peers_zid()
            .wait()
            .chain(info.routers_zid().wait())
            .map(|z| z.to_string())
            .collect()
    }

    /// Answers `{prefix}/status` queries with `f()` (the learner's status
    /// JSON) until the returned server is dropped.
    pub fn serve_status(
        &self,
        f: impl Fn() -> Vec<u8> + Send + Sync + 'static,
    ) -> Result<StatusServer, TransportError> {
        let key = self.keys.status();
        let failed = Arc::new(AtomicU64::new(0));
        let counter = failed.clone();
        let reply_key = key.clone();
        let queryable = self
            .session
            .declare_queryable(key.clone())
            .callback(move |query| {
                if query.reply(reply_key.clone(), f()).wait().is_err() {
                    counter.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map_err(|e| session_error(&format!("status queryable on `{key}`"), e))?;
        Ok(StatusServer {
            _queryable: queryable,
            failed,
        })
    }
}

/// Answers status queries while alive ([`ZenohTransport::serve_status`]).
pub struct StatusServer {
    _queryable: ::zenoh::query::Queryable<()>,
    failed: Arc<AtomicU64>,
}

impl StatusServer {
    /// Replies that could not be sent (the querier had gone).
    pub fn failed_replies(&self) -> u64 {
        self.failed.load(Ordering::Relaxed)
    }
}

/// Queries `{prefix}/status` through a client session built from `config`
/// (its `connect`, TLS and credentials; forced to client mode, listening
/// nowhere) and returns every reply's payload received within `timeout`.
pub fn query_status(
    config: &ZenohConfig,
    timeout: Duration,
) -> Result<Vec<Vec<u8>>, TransportError> {
    let config = ZenohConfig {
        mode: ZenohMode::Client,
        listen: Vec::new(),
        users_file: None,
        acl: None,
        ..config.clone()
    };
    let transport = ZenohTransport::open(config)?;
    let key = transport.keys.status();
    let replies = transport
        .session
        .get(key.clone())
        .consolidation(ConsolidationMode::None)
        .timeout(timeout)
        .wait()
        .map_err(|e| session_error(&format!("status query on `{key}`"), e))?;
    let mut out = Vec::new();
    // Ends when every answering queryable is done or `timeout` passed.
    while let Ok(reply) = replies.recv() {
        match reply.result() {
            Ok(sample) => out.push(sample.payload().to_bytes().into_owned()),
            Err(e) => {
                return Err(session_error(
                    &format!("status query on `{key}`"),
                    format!("error reply: {}", e.payload().to_bytes().escape_ascii()),
                ));
            }
        }
    }
    Ok(out)
}

impl Transport for ZenohTransport {
    fn publisher(
        &self,
        channel: Channel,
        actor_id: Option<u32>,
    ) -> Result<Box<dyn Publisher>, TransportError> {
        let params = |key: String| PublisherParams {
            channel,
            key,
            publish_timeout: self.publish_timeout,
            max_message_bytes: self.max_message_bytes,
        };
        Ok(match channel {
            Channel::Trajectory | Channel::Control => {
                let id = actor_id.ok_or_else(|| TransportError::Open {
                    channel,
                    reason: "a publisher here needs the actor id of its key".to_string(),
                })?;
                let key = format!("{}{id}", self.keys.actor_base(channel));
                Box::new(ZenohPublisher::reliable(&self.session, params(key))?)
            }
            // The policy key is the same for any actor_id.
            Channel::Policy => Box::new(ZenohPublisher::latest(
                &self.session,
                params(self.keys.policy()),
            )?),
        })
    }

    fn subscriber(&self, channel: Channel) -> Result<Box<dyn Subscriber>, TransportError> {
        Ok(match channel {
            Channel::Trajectory | Channel::Control => Box::new(FifoSubscriber::open(
                &self.session,
                channel,
                self.keys.actor_base(channel),
                self.receive_queue,
            )?),
            Channel::Policy => Box::new(LatestSubscriber::open(
                &self.session,
                self.keys.policy(),
                self.connect_timeout,
            )?),
        })
    }
}
