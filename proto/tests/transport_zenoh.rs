//! The Zenoh transport across two sessions on loopback (plain TCP): a
//! learner that listens and actors that connect, as peers or clients.
//! Delivery order and actor ids, 8 MiB messages, latest-value policy with
//! late joiners, backpressure when the learner stops draining, the status
//! query.
#![cfg(feature = "zenoh")]

#[macro_use]
mod conformance;
mod zenoh_support;

use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::json;
use striker_proto::transport::zenoh::{ZenohConfig, ZenohMode, ZenohTransport, query_status};
use striker_proto::transport::{Channel, Publisher, Transport, TransportError};
use zenoh_support::*;

/// For the conformance suite: a short publish timeout, and small link
/// buffers (1 KiB batches, one batch queued, 4 KiB socket buffers) so its
/// 8-byte messages reach backpressure within its 10 000 tries, as
/// multi-megabyte trajectory chunks do with the defaults.
fn conformance_config() -> ZenohConfig {
    ZenohConfig {
        publish_timeout_ms: 200,
        extra: [
            ("transport/link/tx/batch_size", json!(1024)),
            ("transport/link/tx/queue/size/data", json!(1)),
            ("transport/link/tcp/so_sndbuf", json!(4096)),
            ("transport/link/tcp/so_rcvbuf", json!(4096)),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect(),
        ..Default::default()
    }
}

// Every message crosses the loopback TCP link between two sessions.
transport_conformance!(
    zenoh_pair,
    || -> Arc<dyn Transport> {
        Arc::new(ZenohPair::open(conformance_config(), conformance_config()))
    },
    networked
);

/// Message `seq` of `len` bytes: the seq, then a pattern depending on it.
fn fill_msg(seq: u64, buf: &mut [u8]) {
    let n = buf.len().min(8);
    buf[..n].copy_from_slice(&seq.to_le_bytes()[..n]);
    for (i, b) in buf.iter_mut().enumerate().skip(8) {
        *b = ((i as u64 + seq) % 251) as u8;
    }
}

fn check_msg(bytes: &[u8]) -> u64 {
    let seq = u64::from_le_bytes(bytes[..8].try_into().unwrap());
    let bad = bytes
        .iter()
        .enumerate()
        .skip(8)
        .position(|(i, b)| *b != ((i as u64 + seq) % 251) as u8);
    assert_eq!(
        bad,
        None,
        "message {seq} of {} bytes corrupted",
        bytes.len()
    );
    seq
}

fn send(p: &mut dyn Publisher, seq: u64, len: usize) -> Result<(), TransportError> {
    p.publish(len, &mut |buf| fill_msg(seq, buf))
}

fn learner() -> (ZenohTransport, String) {
    open_learner("tcp", ZenohConfig::default())
}

fn actor(endpoint: &str, mode: ZenohMode) -> ZenohTransport {
    ZenohTransport::open(connecting(
        endpoint,
        ZenohConfig {
            mode,
            ..Default::default()
        },
    ))
    .expect("actor opens")
}

/// An actor whose publishes give up after `timeout_ms` (backpressure).
fn impatient_actor(endpoint: &str, timeout_ms: u64) -> ZenohTransport {
    ZenohTransport::open(connecting(
        endpoint,
        ZenohConfig {
            publish_timeout_ms: timeout_ms,
            ..Default::default()
        },
    ))
    .expect("actor opens")
}

#[test]
fn trajectories_arrive_in_order_per_actor_with_their_ids() {
    let (learner, endpoint) = learner();
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    let mut control = learner.subscriber(Channel::Control).unwrap();
    let peer = actor(&endpoint, ZenohMode::Peer);
    let client = actor(&endpoint, ZenohMode::Client);
    let mut p1 = peer.publisher(Channel::Trajectory, Some(1)).unwrap();
    let mut p2 = client.publisher(Channel::Trajectory, Some(2)).unwrap();
    let mut c2 = client.publisher(Channel::Control, Some(2)).unwrap();
    const N: u64 = 200;
    for seq in 0..N {
        send(&mut *p1, seq, 100 + seq as usize).unwrap();
        send(&mut *p2, seq, 4096).unwrap();
    }
    send(&mut *c2, 7, 64).unwrap();
    let mut next = [0u64; 3];
    for _ in 0..2 * N {
        let (bytes, from) = expect_msg(&mut *traj);
        let id = from.expect("actor id from the key") as usize;
        assert_eq!(check_msg(&bytes), next[id], "actor {id} out of order");
        next[id] += 1;
    }
    assert_eq!(next, [0, N, N]);
    let (bytes, from) = expect_msg(&mut *control);
    assert_eq!((check_msg(&bytes), from), (7, Some(2)));
}

#[test]
fn eight_mib_messages_arrive_intact_on_trajectory_and_policy() {
    const LEN: usize = 8 << 20;
    let (learner, endpoint) = learner();
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    let mut policy = learner.publisher(Channel::Policy, None).unwrap();
    let actor = actor(&endpoint, ZenohMode::Peer);
    let mut pub_traj = actor.publisher(Channel::Trajectory, Some(3)).unwrap();
    let mut sub_policy = actor.subscriber(Channel::Policy).unwrap();

    let t = Instant::now();
    for seq in 0..3 {
        send(&mut *pub_traj, seq, LEN).unwrap();
    }
    for seq in 0..3 {
        let (bytes, from) = expect_msg(&mut *traj);
        assert_eq!((bytes.len(), check_msg(&bytes), from), (LEN, seq, Some(3)));
    }
    eprintln!("3 x 8 MiB trajectory put->receive: {:?}", t.elapsed());

    // The subscription may reach the learner after a put; the snapshot
    // query or the next put delivers then. Publish until one arrives.
    let t = Instant::now();
    let mut got = None;
    for seq in 100..200 {
        send(&mut *policy, seq, LEN).unwrap();
        if let Some(m) = recv(&mut *sub_policy, Duration::from_millis(500)).unwrap() {
            got = Some(m);
            break;
        }
    }
    let (bytes, from) = got.expect("an 8 MiB policy arrives");
    assert_eq!((bytes.len(), from), (LEN, None));
    check_msg(&bytes);
    eprintln!("8 MiB policy put->receive: {:?}", t.elapsed());
}

#[test]
fn policy_keeps_the_newest_and_late_joiners_get_the_current_one() {
    let (learner, endpoint) = learner();
    let mut policy = learner.publisher(Channel::Policy, None).unwrap();
    for version in 1..=5 {
        send(&mut *policy, version, 1000).unwrap();
    }
    // Joins after version 5: the snapshot query answers with it.
    let late = actor(&endpoint, ZenohMode::Client);
    let mut sub = late.subscriber(Channel::Policy).unwrap();
    let (bytes, _) = expect_msg(&mut *sub);
    assert_eq!(
        check_msg(&bytes),
        5,
        "late joiner gets the current snapshot"
    );

    // A burst while the actor does not read: it then sees increasing
    // versions only, ending with the newest.
    for version in 6..=50 {
        send(&mut *policy, version, 1000).unwrap();
    }
    let mut seen = Vec::new();
    while seen.last() != Some(&50) {
        let (bytes, _) = expect_msg(&mut *sub);
        seen.push(check_msg(&bytes));
    }
    assert!(seen.windows(2).all(|w| w[0] < w[1]), "versions {seen:?}");
    // Nothing older comes after the newest.
    assert!(
        recv(&mut *sub, Duration::from_millis(300))
            .unwrap()
            .is_none()
    );
}

#[test]
fn a_learner_that_stops_draining_backpressures_the_actor_and_loses_nothing() {
    const LEN: usize = 1 << 20;
    let (learner, endpoint) = open_learner(
        "tcp",
        ZenohConfig {
            receive_queue: 2,
            ..Default::default()
        },
    );
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    let actor = impatient_actor(&endpoint, 300);
    let mut publisher = actor.publisher(Channel::Trajectory, Some(1)).unwrap();
    const LIMIT: u64 = 1000; // 1 GiB: far beyond every buffer on the way
    let mut sent = 0;
    let blocked = loop {
        assert!(sent < LIMIT, "{LIMIT} MiB published without backpressure");
        match send(&mut *publisher, sent, LEN) {
            Ok(()) => sent += 1,
            Err(TransportError::Backpressure { channel, waited }) => {
                assert_eq!(channel, Channel::Trajectory);
                assert!(waited >= Duration::from_millis(300));
                break sent;
            }
            Err(e) => panic!("unexpected {e}"),
        }
    };
    eprintln!("backpressure after {blocked} MiB in flight");
    // Draining delivers every accepted message, in order, then nothing.
    for seq in 0..blocked {
        let (bytes, _) = expect_msg(&mut *traj);
        assert_eq!(check_msg(&bytes), seq);
    }
    send(&mut *publisher, blocked, LEN).expect("room again after draining");
    let (bytes, _) = expect_msg(&mut *traj);
    assert_eq!(check_msg(&bytes), blocked);
}

#[test]
fn an_actor_started_before_the_learner_subscribes_loses_nothing() {
    let (learner, endpoint) = learner();
    let actor = impatient_actor(&endpoint, 200);
    let mut publisher = actor.publisher(Channel::Trajectory, Some(4)).unwrap();
    send(&mut *publisher, 0, 32).unwrap();
    // No subscriber yet: the first message waits, so the slot is full.
    assert!(matches!(
        send(&mut *publisher, 1, 32),
        Err(TransportError::Backpressure { .. })
    ));
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    let (bytes, from) = expect_msg(&mut *traj);
    assert_eq!((check_msg(&bytes), from), (0, Some(4)));
}

#[test]
fn after_the_learner_left_publish_never_waits_and_the_next_learner_gets_the_newest() {
    let (learner, endpoint) = learner();
    let actor = impatient_actor(&endpoint, 200);
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    let mut publisher = actor.publisher(Channel::Trajectory, Some(5)).unwrap();
    send(&mut *publisher, 0, 32).unwrap();
    assert_eq!(check_msg(&expect_msg(&mut *traj).0), 0);
    drop(traj);
    // Many more than the slot and the link's buffers hold: none waits.
    for seq in 1..=2000 {
        send(&mut *publisher, seq, 32).expect("no wait for a subscriber that is gone");
    }
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    send(&mut *publisher, 9999, 32).unwrap();
    // Messages still in flight when it subscribed may come first, in order.
    let mut before = Vec::new();
    loop {
        let seq = check_msg(&expect_msg(&mut *traj).0);
        if seq == 9999 {
            break;
        }
        before.push(seq);
    }
    assert!(before.windows(2).all(|w| w[0] < w[1]), "{before:?}");
    assert!(before.iter().all(|s| (1..=2000).contains(s)), "{before:?}");
    assert!(
        recv(&mut *traj, Duration::from_millis(300))
            .unwrap()
            .is_none()
    );
}

#[test]
fn messages_over_the_limit_and_publishers_without_ids_are_refused() {
    let t = ZenohTransport::open(ZenohConfig {
        max_message_bytes: 1000,
        ..Default::default()
    })
    .unwrap();
    let mut p = t.publisher(Channel::Trajectory, Some(1)).unwrap();
    match send(&mut *p, 0, 1001) {
        Err(TransportError::TooLarge { len, max, .. }) => assert_eq!((len, max), (1001, 1000)),
        other => panic!("expected TooLarge, got {other:?}"),
    }
    assert!(matches!(
        t.publisher(Channel::Control, None),
        Err(TransportError::Open {
            channel: Channel::Control,
            ..
        })
    ));
}

#[test]
fn opening_fails_when_nothing_listens() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let r = ZenohTransport::open(connecting(
        &endpoint,
        ZenohConfig {
            connect_timeout_ms: 500,
            ..Default::default()
        },
    ));
    assert!(
        matches!(r, Err(TransportError::Setup { .. })),
        "{:?}",
        r.err()
    );
}

#[test]
fn status_query_returns_the_learners_payload() {
    let (learner, endpoint) = learner();
    let _server = learner
        .serve_status(|| br#"{"actors":2,"policy_version":7}"#.to_vec())
        .unwrap();
    let replies = query_status(&connecting(&endpoint, ZenohConfig::default()), WAIT).unwrap();
    assert_eq!(
        replies,
        vec![br#"{"actors":2,"policy_version":7}"#.to_vec()]
    );
}

#[test]
fn a_pair_carries_every_channel_across_the_link() {
    let pair = ZenohPair::open(ZenohConfig::default(), ZenohConfig::default());
    for channel in [Channel::Trajectory, Channel::Control, Channel::Policy] {
        let mut sub = pair.subscriber(channel).unwrap();
        let mut publisher = pair.publisher(channel, Some(9)).unwrap();
        // The policy subscription may reach the learner after a put: the
        // next put (or the snapshot query) delivers then.
        let mut got = None;
        for seq in 0..100 {
            send(&mut *publisher, seq, 64).unwrap();
            got = recv(&mut *sub, Duration::from_millis(200)).unwrap();
            if got.is_some() {
                break;
            }
        }
        let (bytes, from) = got.unwrap_or_else(|| panic!("{channel:?}: nothing arrived"));
        check_msg(&bytes);
        let want = if channel == Channel::Policy {
            None
        } else {
            Some(9)
        };
        assert_eq!(from, want, "{channel:?}");
    }
}
