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
        self.serve("status", move |_| f())
    }

    /// Answers queries on `{prefix}/{name}` with `f(payload)` (an empty
    /// payload for a query without one) until the returned server is
    /// dropped. `f` runs on zenoh's thread, one query at a time per
    /// server.
    pub fn serve(
        &self,
        name: &str,
        f: impl Fn(&[u8]) -> Vec<u8> + Send + Sync + 'static,
    ) -> Result<QueryServer, TransportError> {
        let key = format!("{}/{name}", self.keys.prefix);
        let failed = Arc::new(AtomicU64::new(0));
        let counter = failed.clone();
        let reply_key = key.clone();
        let serial = std::sync::Mutex::new(());
        let queryable = self
            .session
            .declare_queryable(key.clone())
            .callback(move |query| {
                let reply = {
                    let _one = serial.lock().unwrap_or_else(|e| e.into_inner());
                    let payload = query.payload().map(|p| p.to_bytes().into_owned());
                    f(payload.as_deref().unwrap_or(&[]))
                };
                if query.reply(reply_key.clone(), reply).wait().is_err() {
                    counter.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map_err(|e| session_error(&format!("queryable on `{key}`"), e))?;
        Ok(QueryServer {
            _queryable: queryable,
            failed,
        })
    }

    /// One query on `{prefix}/{name}` carrying `payload`: the first reply
    /// within `timeout`, or `None` when nothing answered in time.
    pub fn request(
        &self,
        name: &str,
        payload: Vec<u8>,
        timeout: Duration,
    ) -> Result<Option<Vec<u8>>, TransportError> {
        let key = format!("{}/{name}", self.keys.prefix);
        let replies = self
            .session
            .get(key.clone())
            .payload(payload)
            .consolidation(ConsolidationMode::None)
            .timeout(timeout)
            .wait()
            .map_err(|e| session_error(&format!("query on `{key}`"), e))?;
        match replies.recv() {
            Ok(reply) => match reply.result() {
                Ok(sample) => Ok(Some(sample.payload().to_bytes().into_owned())),
                Err(e) => Err(session_error(
                    &format!("query on `{key}`"),
                    format!("error reply: {}", e.payload().to_bytes().escape_ascii()),
                )),
            },
            // The channel closes when the query is over (timed out).
            Err(_) => Ok(None),
        }
    }

    /// Declares the liveliness token `{prefix}/{name}`: others see it
    /// while the returned token lives and this session's link does.
    pub fn live_token(&self, name: &str) -> Result<LiveToken, TransportError> {
        let key = format!("{}/{name}", self.keys.prefix);
        let token = self
            .session
            .liveliness()
            .declare_token(key.clone())
            .wait()
            .map_err(|e| session_error(&format!("liveliness token `{key}`"), e))?;
        Ok(LiveToken { _token: token })
    }

    /// Calls `f(name, alive)` for every liveliness token `{prefix}/{dir}/NAME`
    /// there already (alive) and every one that appears or vanishes
    /// afterwards, until the returned watch is dropped.
    pub fn watch_tokens(
        &self,
        dir: &str,
        f: impl Fn(&str, bool) + Send + Sync + 'static,
    ) -> Result<TokenWatch, TransportError> {
        let base = format!("{}/{dir}/", self.keys.prefix);
        let strip = base.clone();
        let subscriber = self
            .session
            .liveliness()
            .declare_subscriber(format!("{base}*"))
            .history(true)
            .callback(move |sample| {
                let key = sample.key_expr().as_str();
                let name = key.strip_prefix(&strip).unwrap_or(key);
                f(name, sample.kind() == ::zenoh::sample::SampleKind::Put);
            })
            .wait()
            .map_err(|e| session_error(&format!("liveliness subscriber on `{base}*`"), e))?;
        Ok(TokenWatch {
            _subscriber: subscriber,
        })
    }
}

/// The learner's status queryable ([`ZenohTransport::serve_status`]).
pub type StatusServer = QueryServer;

/// Answers queries while alive ([`ZenohTransport::serve`]).
pub struct QueryServer {
    _queryable: ::zenoh::query::Queryable<()>,
    failed: Arc<AtomicU64>,
}

impl QueryServer {
    /// Replies that could not be sent (the querier had gone).
    pub fn failed_replies(&self) -> u64 {
        self.failed.load(Ordering::Relaxed)
    }
}

/// A liveliness token ([`ZenohTransport::live_token`]).
pub struct LiveToken {
    _token: ::zenoh::liveliness::LivelinessToken,
}

/// A liveliness watch ([`ZenohTransport::watch_tokens`]).
pub struct TokenWatch {
    _subscriber: ::zenoh::pubsub::Subscriber<()>,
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
