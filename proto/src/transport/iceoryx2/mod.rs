//! The iceoryx2 transport: processes of one host exchange messages through
//! shared memory. A publisher loans a slice of its own shared-memory
//! segment (`loan_slice_uninit`), `fill` writes the message into it, the
//! sample is sent, and the subscriber reads the same bytes in place:
//! nothing is copied after `fill`. Payloads start at an
//! 8-byte boundary ([`PAYLOAD_ALIGNMENT`]) on both sides, so the codec can
//! borrow `f32`/`u64` slices in place.
//!
//! Each channel is three iceoryx2 services under the run's prefix:
//!
//! | channel | data: publish-subscribe of `[u8]` | `…/sent` event | back event |
//! |---|---|---|---|
//! | Trajectory, Control | no overflow; `subscriber_buffer` messages per publisher→subscriber connection | publisher → subscribers after each send | `…/taken`: subscriber → publishers after each receive |
//! | Policy | overflow; buffer 1, history 1 | publisher → subscribers | `…/joined`: a new subscriber → publishers |
//!
//! Delivery:
//!
//! | channel | publish | receive |
//! |---|---|---|
//! | Trajectory, Control | reliable while the subscriber lives: on a full buffer the publisher sleeps on `…/taken` and retries; after about `publish_timeout_ms` it fails with [`TransportError::Backpressure`] and the message reached no subscriber (with one subscriber, the learner, a retry never duplicates) | per publisher in order, each message once |
//! | Policy | never waits: a full buffer drops its older snapshot | the newest snapshot not yet seen; a late subscriber gets the latest (its `…/joined` notice makes the publisher's helper thread connect it and hand over iceoryx2's history) |
//!
//! How the bounded wait is built from iceoryx2 0.10: the publisher's
//! `BackpressureStrategy::DiscardData` plus a backpressure handler, which iceoryx2
//! calls while a *connected* subscriber's buffer is full; it sleeps on
//! `…/taken` for the rest of the timeout and answers `Retry`, then
//! `DiscardDataAndFail`. (iceoryx2's own `RetryUntilDelivered` polls with
//! a yield/sleep loop and never gives up on a frozen or dead subscriber.)
//! A subscriber connects its end only when it next receives; until then
//! iceoryx2 silently skips it once its buffer is full, so the publisher
//! compares the subscribers reached with those registered and, short of
//! one, waits on `…/taken` and sends again (`fill` runs again).
//!
//! Nothing spins or polls: a receiver sleeps in its `…/sent` listener
//! until a notification or its timeout (a listener's own timed wait; a
//! WaitSet would add two `epoll_ctl` calls per wait to multiplex one
//! listener), a blocked publisher in the `…/taken` listener.
//!
//! [`Received::from_actor`](super::Received) is always `None`: any process
//! of the host may open any port, so the transport cannot vouch for ids.
//!
//! Shared memory per trajectory/control publisher: `max_learners ×
//! (subscriber_buffer + 1) + 1` slots of the largest message so far
//! (`initial_message_bytes`, grown by powers of two); per policy publisher
//! `max_actors × 2 + 2` slots. Pages are committed only when written.
//!
//! Dead nodes: a process killed with `kill -9` leaves its shared-memory
//! segments and state files behind, and its ports still count against the
//! services' limits. [`Iceoryx2Transport::open`] removes those of the
//! prefix's dead nodes (iceoryx2 does so whenever a node is created);
//! [`cleanup_dead_nodes`], [`dead_node_count`] and [`resource_files`] do
//! and check it on demand. The last transport of a prefix to close leaves
//! no file behind ([`remove_unused_domain`]).
//!
//! Measured on the 2-vCPU development VM (debug build, `tests/transport_iceoryx2*.rs`):
//!
//! | what | figure |
//! |---|---|
//! | round trip between two processes (ping on policy, pong on trajectory), 8 B | median 8–10 µs |
//! | the same with 1 MiB each way (a 1 MiB memset on each side included) | median 73–107 µs |
//! | subscriber that read once, then stops | exactly `subscriber_buffer` more messages accepted, the next publish fails after `publish_timeout_ms` |
//! | CPU of a thread in a 1 s idle `recv` plus a backpressured publish | 1 tick (10 ms) in 1.3 s |
//! | `kill -9` of a publisher streaming 64 KiB messages | 26 files, 10.0 MB left; after [`cleanup_dead_nodes`] the prefix's files are exactly the survivors' |

mod ports;

use super::{Channel, Iceoryx2Config, Publisher, Subscriber, Transport, TransportError};
use ::iceoryx2::config::Config;
use ::iceoryx2::node::NodeState;
use ::iceoryx2::prelude::{
    Alignment, CallbackProgression, FileName, LogLevel, Node, NodeBuilder, SemanticString,
    ServiceName, ipc_threadsafe, set_log_level_from_env_or,
};
use ::iceoryx2::service::port_factory::{event, publish_subscribe};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// Every port of this transport is thread-safe (`Send + Sync`).
type Ipc = ipc_threadsafe::Service;
type DataService = publish_subscribe::PortFactory<Ipc, [u8], ()>;
type EventService = event::PortFactory<Ipc>;

/// Alignment of every payload: the codec borrows `f32`/`u64` slices in place.
pub const PAYLOAD_ALIGNMENT: usize = 8;

/// How long a cleanup waits for another process that is cleaning the same
/// dead node.
const CLEANUP_WAIT: Duration = Duration::from_secs(1);

/// One host's shared-memory channels, opened under a prefix.
pub struct Iceoryx2Transport {
    config: Iceoryx2Config,
    /// `Some` until dropped.
    inner: Option<Inner>,
}

struct Inner {
    // Ports share their channel's services; the node goes last.
    trajectory: Arc<ChannelServices>,
    control: Arc<ChannelServices>,
    policy: Arc<ChannelServices>,
    _node: Node<Ipc>,
}

/// The three services of one channel.
struct ChannelServices {
    channel: Channel,
    data: DataService,
    /// Publishers → subscribers: a message was sent.
    sent: EventService,
    /// Subscribers → publishers: a message was taken (trajectory, control)
    /// or a subscriber joined (policy).
    back: EventService,
}

impl Iceoryx2Transport {
    /// Creates this process's node (cleaning the dead nodes of the prefix)
    /// and opens or creates the channels' services.
    pub fn open(config: Iceoryx2Config) -> Result<Self, TransportError> {
        config.validate()?;
        quiet_logs();
        let iox = iceoryx2_config(&config)?;
        let node = NodeBuilder::new()
            .config(&iox)
            .create::<Ipc>()
            .map_err(|e| TransportError::Setup {
                reason: format!("iceoryx2 node for prefix {:?}: {e:?}", config.prefix),
            })?;
        let actors = config.max_actors;
        let learners = config.max_learners;
        let trajectory =
            ChannelServices::open(&node, &config, Channel::Trajectory, actors, learners)?;
        let control = ChannelServices::open(&node, &config, Channel::Control, actors, learners)?;
        let policy = ChannelServices::open(&node, &config, Channel::Policy, learners, actors)?;
        Ok(Iceoryx2Transport {
            config,
            inner: Some(Inner {
                trajectory,
                control,
                policy,
                _node: node,
            }),
        })
    }

    /// The configuration it was opened with.
    pub fn config(&self) -> &Iceoryx2Config {
        &self.config
    }

    /// Removes the stale resources of this prefix's dead nodes; the number
    /// removed. See [`cleanup_dead_nodes`].
    pub fn cleanup_dead_nodes(&self) -> Result<usize, TransportError> {
        cleanup_dead_nodes(&self.config)
    }

    fn services(&self, channel: Channel) -> &Arc<ChannelServices> {
        let inner = self.inner.as_ref().expect("present until dropped");
        match channel {
            Channel::Trajectory => &inner.trajectory,
            Channel::Control => &inner.control,
            Channel::Policy => &inner.policy,
        }
    }
}

impl Drop for Iceoryx2Transport {
    /// Closes the node; the last node of the prefix to go also removes the
    /// prefix's last file (see [`remove_unused_domain`]). Ports still open
    /// keep the node alive and the file in place.
    fn drop(&mut self) {
        drop(self.inner.take());
        let _ = remove_unused_domain(&self.config);
    }
}

impl Transport for Iceoryx2Transport {
    fn publisher(
        &self,
        channel: Channel,
        _actor_id: Option<u32>,
    ) -> Result<Box<dyn Publisher>, TransportError> {
        let services = self.services(channel);
        Ok(match channel {
            Channel::Policy => Box::new(ports::PolicyPublisher::new(services, &self.config)?),
            _ => Box::new(ports::ReliablePublisher::new(services, &self.config)?),
        })
    }

    fn subscriber(&self, channel: Channel) -> Result<Box<dyn Subscriber>, TransportError> {
        Ok(Box::new(ports::IoxSubscriber::new(
            self.services(channel),
            &self.config,
        )?))
    }
}

impl ChannelServices {
    /// `senders`/`receivers`: how many publishers/subscribers the data
    /// service admits.
    fn open(
        node: &Node<Ipc>,
        config: &Iceoryx2Config,
        channel: Channel,
        senders: usize,
        receivers: usize,
    ) -> Result<Arc<Self>, TransportError> {
        let base = match channel {
            Channel::Trajectory => "trajectory",
            Channel::Control => "control",
            Channel::Policy => "policy",
        };
        let back = match channel {
            Channel::Policy => "joined",
            _ => "taken",
        };
        let nodes = config.max_actors + config.max_learners;
        let open_err = |what: &str, e: &dyn std::fmt::Debug| TransportError::Open {
            channel,
            reason: format!(
                "iceoryx2 service {what:?} (prefix {:?}): {e:?}",
                config.prefix
            ),
        };
        let name = |what: &str| ServiceName::new(what).map_err(|e| open_err(what, &e));

        let policy = channel == Channel::Policy;
        let data = node
            .service_builder(&name(base)?)
            .publish_subscribe::<[u8]>()
            .payload_alignment(Alignment::new(PAYLOAD_ALIGNMENT).expect("a power of two"))
            .max_publishers(senders)
            .max_subscribers(receivers)
            .max_nodes(nodes)
            .subscriber_max_borrowed_samples(1)
            .subscriber_max_buffer_size(if policy { 1 } else { config.subscriber_buffer })
            .history_size(if policy { 1 } else { 0 })
            .enable_safe_overflow(policy)
            .open_or_create()
            .map_err(|e| open_err(base, &e))?;

        let event = |what: String| {
            node.service_builder(&name(&what)?)
                .event()
                .max_notifiers(nodes)
                .max_listeners(nodes)
                .max_nodes(nodes)
                .open_or_create()
                .map_err(|e| open_err(&what, &e))
        };
        Ok(Arc::new(ChannelServices {
            channel,
            data,
            sent: event(format!("{base}/sent"))?,
            back: event(format!("{base}/{back}"))?,
        }))
    }
}

/// iceoryx2 warns on stderr for every process that has no iceoryx2 config
/// file ("No config file was loaded"); only errors are worth printing.
/// `IOX2_LOG_LEVEL` still overrides this.
fn quiet_logs() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| set_log_level_from_env_or(LogLevel::Error));
}

/// iceoryx2's file prefix for our prefix.
fn file_prefix(config: &Iceoryx2Config) -> String {
    format!("iox2_{}_", config.prefix)
}

/// iceoryx2's defaults with the prefix applied.
fn iceoryx2_config(config: &Iceoryx2Config) -> Result<Config, TransportError> {
    let mut iox = Config::default();
    iox.global.prefix =
        FileName::new(file_prefix(config).as_bytes()).map_err(|e| TransportError::Setup {
            reason: format!(
                "transport.iceoryx2.prefix = {:?}: not a file name prefix ({e:?})",
                config.prefix
            ),
        })?;
    Ok(iox)
}

/// Visits the state of every node of the prefix.
fn for_each_node(
    config: &Iceoryx2Config,
    mut visit: impl FnMut(NodeState<Ipc>),
) -> Result<(), TransportError> {
    config.validate()?;
    quiet_logs();
    let iox = iceoryx2_config(config)?;
    Node::<Ipc>::list(&iox, |state| {
        visit(state);
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Setup {
        reason: format!(
            "listing iceoryx2 nodes of prefix {:?}: {e:?}",
            config.prefix
        ),
    })
}

/// Nodes of the prefix whose process is gone without cleaning up (killed,
/// crashed).
pub fn dead_node_count(config: &Iceoryx2Config) -> Result<usize, TransportError> {
    let mut dead = 0;
    for_each_node(config, |state| {
        if let NodeState::Dead(_) = state {
            dead += 1;
        }
    })?;
    Ok(dead)
}

/// Removes the shared memory, state files and port registrations that the
/// dead nodes of the prefix left behind; the number of nodes removed.
/// Fails naming the first node it could not remove (e.g. no permission).
pub fn cleanup_dead_nodes(config: &Iceoryx2Config) -> Result<usize, TransportError> {
    let mut dead = Vec::new();
    for_each_node(config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
    })?;
    let mut removed = 0;
    for view in dead {
        let id = format!("{:?}", ::iceoryx2::node::NodeView::id(&view));
        view.blocking_remove_stale_resources(CLEANUP_WAIT)
            .map_err(|e| TransportError::Setup {
                reason: format!(
                    "removing dead iceoryx2 node {id} of prefix {:?}: {e:?}",
                    config.prefix
                ),
            })?;
        removed += 1;
    }
    Ok(removed)
}

/// Removes the one file iceoryx2 keeps for a prefix after its last node
/// has gone (`/dev/shm/iox2_<prefix>_…node….global_mgmt`, 16 bytes: the
/// counter that seeds node ids, which also hold the process id and
/// creation time, so a process that raced with the removal still gets a
/// unique id). Does nothing, returning `false`, while any node of the
/// prefix exists, dead ones included.
pub fn remove_unused_domain(config: &Iceoryx2Config) -> Result<bool, TransportError> {
    let mut nodes = 0;
    for_each_node(config, |_| nodes += 1)?;
    if nodes > 0 {
        return Ok(false);
    }
    let iox = iceoryx2_config(config)?;
    // iceoryx2 0.10 offers this removal only in its (hidden) `testing`
    // module. SAFETY: no node of this prefix exists, so no process uses the
    // segment; one that opens it concurrently only loses uniqueness of the
    // counter part of its node id (see above).
    unsafe { ::iceoryx2::testing::remove_global_mgmt_segment::<Ipc>(&iox) }.map_err(|e| {
        TransportError::Setup {
            reason: format!(
                "removing the iceoryx2 domain file of prefix {:?}: {e:?}",
                config.prefix
            ),
        }
    })
}

/// The files of the prefix's iceoryx2 resources: shared-memory segments in
/// `/dev/shm` and state files and sockets under iceoryx2's root path
/// (`/tmp/iceoryx2`). Empty once every node of the prefix has closed or
/// been cleaned up (Linux).
pub fn resource_files(config: &Iceoryx2Config) -> Vec<PathBuf> {
    let prefix = file_prefix(config);
    let root = Config::default().global.root_path().to_string();
    let mut found = Vec::new();
    for dir in ["/dev/shm", root.as_str()] {
        collect_prefixed(Path::new(dir), &prefix, &mut found);
    }
    found.sort();
    found
}

fn collect_prefixed(dir: &Path, prefix: &str, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            collect_prefixed(&path, prefix, found);
        } else if entry.file_name().to_string_lossy().starts_with(prefix) {
            found.push(path);
        }
    }
}
