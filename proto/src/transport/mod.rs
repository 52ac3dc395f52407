//! Transports: one interface over an in-process channel, iceoryx2 shared
//! memory (same host) and Zenoh (across hosts). A transport moves opaque
//! encoded messages (see [`crate::codec`]) on three channels:
//!
//! | channel | direction | delivery |
//! |---|---|---|
//! | [`Channel::Trajectory`] | actors → learner | reliable, bounded: a slow learner slows the actors down (backpressure), it never makes them buffer without limit |
//! | [`Channel::Policy`] | learner → actors | latest value: a late or slow subscriber gets the newest snapshot, older ones are skipped |
//! | [`Channel::Control`] | actors → learner | reliable (hello, heartbeats) |
//!
//! Publishing writes straight into the transport's buffer (for iceoryx2 a
//! loaned shared-memory slice), receiving lends the bytes to a callback:
//! no copies beyond the one the encoder makes.
//!
//! A subscriber receives the messages published after it was created (the
//! policy channel also hands a new subscriber the latest snapshot published
//! before); a message published while a channel has no subscriber reaches
//! no one. Every subscriber gets every message (fan-out, not a work queue).
//! Across hosts (Zenoh) a publisher learns of a new subscription a moment
//! after it is made; to bridge that, a Zenoh trajectory/control publisher
//! holds its message until its first subscriber is known and, once its
//! subscribers have gone, keeps its newest message for the next one, so a
//! new Zenoh subscriber may first get such older messages ([`zenoh`]).
//!
//! Implementations: [`InProcTransport`] (threads of one process),
//! `Iceoryx2Transport` (feature `iceoryx2`, processes of one host), Zenoh
//! (feature `zenoh`, across hosts). [`open`] builds the one a
//! [`TransportConfig`] names. The same conformance suite
//! (`proto/tests/conformance`) runs against each of them.

use std::time::Duration;

mod config;
mod inproc;

pub use config::{Iceoryx2Config, TransportConfig, TransportKind, open};
pub use inproc::{InProcConfig, InProcTransport};

#[cfg(feature = "iceoryx2")]
pub mod iceoryx2;
#[cfg(feature = "iceoryx2")]
pub use self::iceoryx2::Iceoryx2Transport;

#[cfg(feature = "zenoh")]
pub mod zenoh;
#[cfg(feature = "zenoh")]
pub use self::zenoh::ZenohTransport;

/// The three logical channels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    Trajectory,
    Policy,
    Control,
}

/// A transport failure, naming the channel and what went wrong.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("{channel:?}: could not open: {reason}")]
    Open { channel: Channel, reason: String },
    #[error("{channel:?}: message of {len} bytes exceeds the channel's limit of {max}")]
    TooLarge {
        channel: Channel,
        len: usize,
        max: usize,
    },
    #[error("{channel:?}: no room for {waited:?} (the receiver is not draining)")]
    Backpressure { channel: Channel, waited: Duration },
    #[error("{channel:?}: {reason}")]
    Io { channel: Channel, reason: String },
    #[error("{channel:?}: the other side is gone")]
    Closed { channel: Channel },
    /// The transport itself could not be set up (invalid configuration,
    /// a feature left out of the build, the shared-memory node refused, a
    /// Zenoh session refused or unreachable), or a request to it beyond
    /// the three channels failed (the Zenoh status query).
    #[error("transport setup: {reason}")]
    Setup { reason: String },
}

/// One received message, lent to the callback of [`Subscriber::recv`].
pub struct Received<'a> {
    /// The encoded message.
    pub bytes: &'a [u8],
    /// The actor id the transport itself vouches for (the Zenoh key the
    /// message arrived on, which access control restricts per actor; the
    /// in-process publisher's `actor_id`); `None` where the transport
    /// cannot tell (iceoryx2: any process of the host may open any port).
    pub from_actor: Option<u32>,
}

/// Sends on one channel.
pub trait Publisher: Send {
    /// Publishes one message of `len` bytes that `fill` writes in place.
    /// `fill` must write all `len` bytes: the buffer it gets may hold the
    /// bytes of an earlier message. It may be called more than once for
    /// one publish (iceoryx2 resends to a subscriber that had not yet
    /// connected) and must write the same message each time.
    /// On the trajectory and control channels this waits while a
    /// receiver's buffer is full, up to the transport's publish timeout,
    /// then fails with [`TransportError::Backpressure`] (the message was
    /// not sent; retrying is safe).
    fn publish(
        &mut self,
        len: usize,
        fill: &mut dyn FnMut(&mut [u8]),
    ) -> Result<(), TransportError>;
}

/// Receives on one channel.
pub trait Subscriber: Send {
    /// Waits up to `timeout` for one message (without spinning) and lends
    /// it to `f`. `Ok(false)`: nothing arrived in time.
    fn recv(
        &mut self,
        timeout: Duration,
        f: &mut dyn FnMut(Received<'_>),
    ) -> Result<bool, TransportError>;
}

/// Opens publishers and subscribers; shared by the threads of a service.
pub trait Transport: Send + Sync {
    /// A publisher on `channel`. `actor_id` names the publishing actor on
    /// the trajectory and control channels (its keys); `None` for the
    /// learner's policy publisher.
    fn publisher(
        &self,
        channel: Channel,
        actor_id: Option<u32>,
    ) -> Result<Box<dyn Publisher>, TransportError>;
    /// A subscriber to `channel` (all actors' keys for trajectory/control).
    fn subscriber(&self, channel: Channel) -> Result<Box<dyn Subscriber>, TransportError>;
}
