//! The Zenoh transport: Striker's channels across hosts, with TLS,
//! user/password authentication and access control (cargo feature `zenoh`).
//!
//! # Keys and delivery
//!
//! | channel | key | delivery |
//! |---|---|---|
//! | trajectory | `{prefix}/traj/{actor_id}` | reliable, in order per actor, bounded (backpressure) |
//! | control | `{prefix}/control/{actor_id}` | reliable, in order per actor, bounded |
//! | policy | `{prefix}/policy` | latest value; late joiners get the current snapshot |
//! | status | `{prefix}/status` | query: [`ZenohTransport::serve_status`] / [`query_status`] |
//! | any service | `{prefix}/{name}` | query: [`ZenohTransport::serve`] / [`ZenohTransport::request`] (the league server's) |
//! | liveliness | `{prefix}/{dir}/{name}` | token: [`ZenohTransport::live_token`] / [`ZenohTransport::watch_tokens`] |
//!
//! The learner's subscribers cover every actor (`{prefix}/traj/*`);
//! [`crate::transport::Received::from_actor`] is the id in the key the
//! message arrived on, which the ACL restricts to that actor's own user.
//! All puts use `CongestionControl::Block`, so nothing is dropped under
//! load; messages of any size up to [`ZenohConfig::max_message_bytes`]
//! (64 MiB by default) are fragmented into zenoh's 64 KiB batches and
//! reassembled. How a learner that stops draining slows its actors down is
//! in [`publisher`] and [`subscriber`]:
//!
//! - `publish` on trajectory/control waits up to
//!   [`ZenohConfig::publish_timeout_ms`] for the previous message to be
//!   handed to zenoh, then fails with
//!   [`crate::transport::TransportError::Backpressure`] (nothing sent,
//!   retry is safe). Memory stays bounded: ≤ 2 messages per publisher,
//!   zenoh's fixed link queues, the kernel's socket buffers,
//!   `receive_queue` messages at the subscriber.
//! - Delivery is reliable while a link lives. A message blocked for
//!   [`ZenohConfig::blocked_close_ms`] (10 min by default; zenoh's own
//!   default of 5 s would disconnect actors whenever the learner pauses)
//!   makes zenoh close the link and reconnect: measured with 3 s, the
//!   messages in flight and every put of the next ~2 s (until zenoh drops
//!   the route; those `publish` calls succeed) were lost, then delivery
//!   resumed on the new link. A dead learner is noticed by the link lease
//!   (10 s without keep-alives) or the closed socket, with the same kind
//!   of loss. Receivers detect such gaps from the messages' own sequence
//!   numbers ([`crate::TrajectoryChunk::seq`] has no gaps).
//! - While one publisher is blocked the session stays usable: declaring
//!   publishers and subscribers and receiving policies took < 2 ms.
//!   Dropping a transport whose link is blocked took 4.9 s (zenoh's
//!   close waits for the stuck link).
//! - Without a subscriber: until the first one appears, a trajectory or
//!   control publisher holds its message (`publish` reports backpressure),
//!   so an actor started before the learner loses nothing; once one has
//!   been there and is gone, `publish` never waits and only the newest
//!   message is kept for the next subscriber. (Subscriptions of another
//!   session become known a moment after they are made, so a new
//!   subscriber can still get messages that were in flight before it.)
//! - Dropping a publisher gives its last message `publish_timeout_ms` to
//!   reach zenoh.
//! - Policy: `publish` never waits; each snapshot carries an ordering tag;
//!   a subscriber keeps only the newest, queries the publisher's queryable
//!   whenever one appears (late joiners, subscribers made before the
//!   publisher), and before handing a snapshot over asks whether a newer
//!   one exists (one round trip, skipped by `recv` with a zero timeout).
//!
//! The transport conformance suite runs against a learner session and an
//! actor session connected over loopback TCP (`tests/transport_zenoh.rs`).
//! Open it with [`ZenohTransport::open`], or through
//! [`crate::transport::open`] with `kind = "zenoh"` and a
//! `[transport.zenoh]` section ([`ZenohConfig`]).
//!
//! # Modes and defaults
//!
//! Peer mode (default) for the learner and for actors connecting straight
//! to it; client mode for nodes behind a router and for `striker status`.
//! The defaults listen nowhere, connect nowhere and never scout: the
//! learner is given `listen = ["tcp/0.0.0.0:7447"]` (or `tls/...`), actors
//! `connect = ["tcp/<learner>:7447"]`. Multicast and gossip scouting are on
//! only with `scouting = true`. Opening with an unreachable or refusing
//! `connect` endpoint fails after `connect_timeout_ms` (5 s).
//!
//! # Security
//!
//! Three layers, each optional, set in [`ZenohConfig`]:
//!
//! 1. TLS ([`TlsConfig`]): every endpoint `tls/host:port`; plain TCP is then
//!    refused. The learner presents a certificate whose SAN names the host
//!    actors connect to; actors check it against `root_ca`. With
//!    `mtls = true` on both sides actors also present a certificate signed by
//!    the same CA, and connectors without one are refused.
//! 2. User/password: the learner's `users_file` holds `user:password`
//!    lines; actors set `user` and `password` (or `password_file`). A
//!    connector with no or wrong credentials is refused during the
//!    handshake; its `open` fails after `connect_timeout_ms`.
//! 3. Access control ([`AclConfig`], on the learner): default deny; actor
//!    `n` (user `actor-n`) may put only on `traj/n` and `control/n`, only
//!    the learner's own session publishes the policy, anyone authenticated
//!    may query status ([`acl`] lists every rule).
//!
//! Certificates for a test CA (`openssl` 3):
//!
//! ```text
//! openssl req -x509 -newkey rsa:2048 -nodes -days 365 -subj /CN=striker-ca \
//!     -keyout ca.key -out ca.pem
//! # the learner: SAN = every name/address actors connect to
//! openssl req -newkey rsa:2048 -nodes -subj /CN=learner -keyout learner.key -out learner.csr
//! printf 'subjectAltName=DNS:localhost,DNS:learner-host,IP:127.0.0.1\n' > learner.ext
//! openssl x509 -req -in learner.csr -CA ca.pem -CAkey ca.key -CAcreateserial \
//!     -days 365 -extfile learner.ext -out learner.pem
//! # one per actor (mTLS), CN = its identity; the extensions make it a v3
//! # certificate (rustls/webpki refuse v1 ones, which `x509 -req` makes
//! # without -extfile)
//! printf 'basicConstraints=CA:FALSE\nextendedKeyUsage=clientAuth\n' > client.ext
//! openssl req -newkey rsa:2048 -nodes -subj /CN=actor-1 -keyout actor-1.key -out actor-1.csr
//! openssl x509 -req -in actor-1.csr -CA ca.pem -CAkey ca.key -CAcreateserial \
//!     -days 365 -extfile client.ext -out actor-1.pem
//! ```
//!
//! and the learner's config:
//!
//! ```toml
//! listen = ["tls/0.0.0.0:7447"]
//! users_file = "users.txt"      # lines "actor-1:<password>"
//! tls = { root_ca = "ca.pem", cert = "learner.pem", key = "learner.key", mtls = true }
//! acl = { learner = "learner", actors = [{ id = 1 }] }
//! ```
//!
//! an actor's: `connect = ["tls/learner-host:7447"]`, `user = "actor-1"`,
//! `password_file = "actor-1.pw"`, `tls = { root_ca = "ca.pem", cert =
//! "actor-1.pem", key = "actor-1.key", mtls = true }`.
//!
//! # Measured
//!
//! Loopback, learner and actor sessions in one process, debug profile
//! (opt-level 1), 2 shared vCPUs under other load; put→receive of one
//! message at a time on the trajectory channel (median, min of 20–200), and
//! throughput of a burst with the learner draining concurrently
//! (`cargo run --example zenoh_loopback`):
//!
//! | size | plain TCP | TLS + mTLS + user/password |
//! |---|---|---|
//! | 4 KiB | 23–38 µs (14 µs), 160–200 MB/s | 25 µs (20 µs), 190 MB/s |
//! | 1 MiB | 0.77–1.2 ms (0.53 ms), 1.1 GB/s | 1.2 ms (0.87 ms), 0.72 GB/s |
//! | 8 MiB | 5.6–5.8 ms (5.0 ms), 1.2–1.4 GB/s | 9.0 ms (7.7 ms), 0.77 GB/s |
//!
//! Policy put→receive, including the freshness round trip of `recv`
//! (plain TCP, load average 6 on the 2 vCPUs): 4 KiB 78–167 µs, 1 MiB
//! 0.8–1.0 ms, 8 MiB 6.8 ms (34 ms in one loaded run).
//!
//! Small messages are bound by the hand-off to the sender thread (one
//! wake-up per message), large ones by copies (the fill, zenoh's
//! reassembly, the contiguous copy handed to `recv`). With
//! `receive_queue = 2` and 1 MiB messages the publisher reported
//! backpressure after ~10 MiB in flight. A refused connector (wrong
//! password, plain TCP to TLS, missing client certificate) fails its `open`
//! after `connect_timeout_ms`.

pub mod acl;
pub mod config;
pub mod publisher;
pub mod subscriber;
mod transport;

pub use acl::{AclActor, AclConfig, AclIdentity};
pub use config::{TlsConfig, ZenohConfig, ZenohMode};
pub use transport::{
    LiveToken, QueryServer, StatusServer, TokenWatch, ZenohTransport, query_status,
};
