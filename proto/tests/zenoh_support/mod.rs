//! Shared by the Zenoh test files: free loopback ports, a learner that
//! listens on one, bounded receives, and a throwaway CA made with the
//! `openssl` CLI.
#![allow(dead_code)]

use std::net::TcpListener;
use std::time::{Duration, Instant};

use striker_proto::transport::zenoh::{ZenohConfig, ZenohTransport};
use striker_proto::transport::{Channel, Publisher, Subscriber, Transport, TransportError};

/// Long enough for any loopback delivery on a loaded 2-core machine; only
/// ever waited in full when a test fails.
pub const WAIT: Duration = Duration::from_secs(20);

/// A port nobody listens on right now (the OS picks it).
pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("bind 127.0.0.1:0")
        .port()
}

/// Opens a learner listening on `{proto}/127.0.0.1:<free port>` with
/// `config` for everything else; returns it and its endpoint. A port taken
/// between picking and binding is retried with another.
pub fn open_learner(proto: &str, config: ZenohConfig) -> (ZenohTransport, String) {
    let mut last = None;
    for _ in 0..5 {
        let endpoint = format!("{proto}/127.0.0.1:{}", free_port());
        let c = ZenohConfig {
            listen: vec![endpoint.clone()],
            ..config.clone()
        };
        match ZenohTransport::open(c) {
            Ok(t) => return (t, endpoint),
            Err(e) => last = Some(e),
        }
    }
    panic!("learner did not open on any free port: {last:?}");
}

/// A config connecting to `endpoint`.
pub fn connecting(endpoint: &str, base: ZenohConfig) -> ZenohConfig {
    ZenohConfig {
        connect: vec![endpoint.to_string()],
        ..base
    }
}

/// A received message: its bytes and the actor id the transport vouches for.
pub type Msg = (Vec<u8>, Option<u32>);

/// One message within `timeout`, or `None`.
pub fn recv(sub: &mut dyn Subscriber, timeout: Duration) -> Result<Option<Msg>, TransportError> {
    let mut got = None;
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if sub.recv(left, &mut |r| got = Some((r.bytes.to_vec(), r.from_actor)))? {
            return Ok(got);
        }
        if left.is_zero() {
            return Ok(None);
        }
    }
}

/// Like [`recv`], panicking if nothing comes.
pub fn expect_msg(sub: &mut dyn Subscriber) -> Msg {
    recv(sub, WAIT)
        .expect("recv")
        .expect("a message within the wait")
}

mod pki;
#[allow(unused_imports)] // the security tests use it, the transport tests do not
pub use pki::Pki;

/// A learner listening on loopback and an actor session connected to it,
/// seen as one [`Transport`]: trajectory/control publishers and the policy
/// subscriber are the actor's, the rest the learner's, so every message
/// crosses the TCP link. For the generic transport tests.
pub struct ZenohPair {
    pub learner: ZenohTransport,
    pub actor: ZenohTransport,
}

impl ZenohPair {
    pub fn open(learner: ZenohConfig, actor: ZenohConfig) -> Self {
        let (learner, endpoint) = open_learner("tcp", learner);
        let actor = ZenohTransport::open(connecting(&endpoint, actor)).expect("actor opens");
        Self { learner, actor }
    }
}

impl Transport for ZenohPair {
    fn publisher(
        &self,
        channel: Channel,
        actor_id: Option<u32>,
    ) -> Result<Box<dyn Publisher>, TransportError> {
        match channel {
            Channel::Policy => self.learner.publisher(channel, actor_id),
            Channel::Trajectory | Channel::Control => self.actor.publisher(channel, actor_id),
        }
    }

    fn subscriber(&self, channel: Channel) -> Result<Box<dyn Subscriber>, TransportError> {
        match channel {
            Channel::Policy => self.actor.subscriber(channel),
            Channel::Trajectory | Channel::Control => self.learner.subscriber(channel),
        }
    }
}
