//! The transport conformance suite, written once and instantiated per
//! implementation with [`transport_conformance!`]:
//!
//! ```ignore
//! #[macro_use]
//! mod conformance;
//! use std::sync::Arc;
//! use striker_proto::transport::Transport;
//! transport_conformance!(inproc, || -> Arc<dyn Transport> { Arc::new(make()) });
//! // Publishers and subscribers in sessions of different hosts:
//! transport_conformance!(zenoh, || -> Arc<dyn Transport> { Arc::new(pair()) }, networked);
//! ```
//!
//! The factory gives a fresh transport isolated from every other one (its
//! own channels: a unique prefix, session or port) on each call; every
//! test uses one transport for its publishers and subscribers. Its
//! transports should have a publish timeout well under a second (the
//! backpressure tests wait it out) and accept messages of 8 MiB.
//!
//! Waits that succeed in a correct transport have generous timeouts
//! ([`LONG`]): they only bound how long a broken one takes to fail. No
//! test asserts a maximum duration.

#![allow(dead_code)]

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};
use striker_proto::transport::{Channel, Publisher, Subscriber, Transport, TransportError};

/// Expands to a module `$name` of `#[test]`s running the whole suite
/// against the transports `$factory` (an `Fn() -> Arc<dyn Transport>`)
/// makes. Items of the invoking file are in scope (`use super::*`).
macro_rules! transport_conformance {
    ($name:ident, $factory:expr) => {
        transport_conformance!(@suite $name, $factory, false);
    };
    // Publishers and subscribers on different hosts' sessions: a new
    // subscriber may first get older messages still in flight (see
    // `dropped_subscriber_does_not_block_publishers`).
    ($name:ident, $factory:expr, networked) => {
        transport_conformance!(@suite $name, $factory, true);
    };
    (@suite $name:ident, $factory:expr, $networked:expr) => {
        mod $name {
            #[allow(unused_imports)]
            use super::*;
            use $crate::conformance as c;

            fn factory() -> impl Fn() -> std::sync::Arc<dyn striker_proto::transport::Transport> {
                $factory
            }

            #[test]
            fn round_trip_of_several_sizes() {
                c::round_trip_of_several_sizes(&factory());
            }
            #[test]
            fn trajectory_two_publishers_fifo_exactly_once() {
                c::two_publishers_fifo_exactly_once(
                    &factory(),
                    striker_proto::transport::Channel::Trajectory,
                );
            }
            #[test]
            fn control_two_publishers_fifo_exactly_once() {
                c::two_publishers_fifo_exactly_once(
                    &factory(),
                    striker_proto::transport::Channel::Control,
                );
            }
            #[test]
            fn policy_gives_slow_and_late_subscribers_the_latest() {
                c::policy_gives_slow_and_late_subscribers_the_latest(&factory());
            }
            #[test]
            fn recv_times_out_without_a_message() {
                c::recv_times_out_without_a_message(&factory());
            }
            #[test]
            fn trajectory_backpressure_then_drain_loses_nothing() {
                c::backpressure_then_drain_loses_nothing(
                    &factory(),
                    striker_proto::transport::Channel::Trajectory,
                );
            }
            #[test]
            fn control_backpressure_then_drain_loses_nothing() {
                c::backpressure_then_drain_loses_nothing(
                    &factory(),
                    striker_proto::transport::Channel::Control,
                );
            }
            #[test]
            fn dropped_subscriber_does_not_block_publishers() {
                c::dropped_subscriber_does_not_block_publishers(&factory(), $networked);
            }
            #[test]
            fn waiting_uses_no_cpu() {
                c::waiting_uses_no_cpu(&factory());
            }
            #[test]
            fn ports_work_from_other_threads() {
                c::ports_work_from_other_threads(&factory());
            }
        }
    };
}

pub type Factory<'a> = &'a dyn Fn() -> Arc<dyn Transport>;

/// Bounds waits that a correct transport ends much sooner.
pub const LONG: Duration = Duration::from_secs(20);
/// How long a test waits to show that nothing (more) arrives.
pub const SHORT: Duration = Duration::from_millis(150);

/// Byte `i` of test message `seed`: cheap, and differs between positions
/// and messages.
pub fn pattern_byte(seed: u32, i: usize) -> u8 {
    let x = (i as u32).wrapping_mul(0x9E37_79B1) ^ seed.wrapping_mul(0x85EB_CA77);
    (x >> 24) as u8 ^ (x as u8)
}

pub fn fill_pattern(seed: u32) -> impl FnMut(&mut [u8]) {
    move |b: &mut [u8]| {
        for (i, v) in b.iter_mut().enumerate() {
            *v = pattern_byte(seed, i);
        }
    }
}

/// A message naming its publisher and sequence number.
pub fn fill_tagged(actor: u32, seq: u32) -> impl FnMut(&mut [u8]) {
    move |b: &mut [u8]| {
        b[..4].copy_from_slice(&actor.to_le_bytes());
        b[4..8].copy_from_slice(&seq.to_le_bytes());
    }
}

pub fn tag(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(bytes.len(), 8, "a tagged message is 8 bytes");
    (
        u32::from_le_bytes(bytes[..4].try_into().unwrap()),
        u32::from_le_bytes(bytes[4..8].try_into().unwrap()),
    )
}

/// An actor publishes trajectory and control, the learner (no id) policy.
pub fn actor_id(channel: Channel, id: u32) -> Option<u32> {
    (channel != Channel::Policy).then_some(id)
}

/// The next message as an owned copy, `None` after `timeout`.
pub fn recv_copy(sub: &mut dyn Subscriber, timeout: Duration) -> Option<Vec<u8>> {
    let mut got = None;
    let arrived = sub
        .recv(timeout, &mut |m| got = Some(m.bytes.to_vec()))
        .expect("recv failed");
    assert_eq!(
        arrived,
        got.is_some(),
        "recv's result and its callback disagree"
    );
    got
}

/// Publishes, retrying while the transport reports backpressure (bounded).
pub fn publish_retrying(
    publisher: &mut dyn Publisher,
    len: usize,
    fill: &mut dyn FnMut(&mut [u8]),
) {
    let start = Instant::now();
    loop {
        match publisher.publish(len, fill) {
            Ok(()) => return,
            Err(TransportError::Backpressure { .. }) if start.elapsed() < LONG => {}
            Err(e) => panic!("publish failed: {e}"),
        }
    }
}

pub fn round_trip_of_several_sizes(factory: Factory) {
    let t = factory();
    let sizes = [0usize, 1, 7, 64 << 10, 1 << 20, 8 << 20];
    for channel in [Channel::Trajectory, Channel::Control, Channel::Policy] {
        let mut sub = t.subscriber(channel).unwrap();
        let mut publisher = t.publisher(channel, actor_id(channel, 3)).unwrap();
        for (seed, &len) in sizes.iter().enumerate() {
            let seed = seed as u32;
            publisher.publish(len, &mut fill_pattern(seed)).unwrap();
            let got = recv_copy(sub.as_mut(), LONG)
                .unwrap_or_else(|| panic!("{channel:?}: {len} B message did not arrive"));
            assert_eq!(got.len(), len, "{channel:?}: length");
            if let Some(i) = (0..len).find(|&i| got[i] != pattern_byte(seed, i)) {
                panic!("{channel:?}: {len} B message differs at byte {i}");
            }
        }
    }
}

pub fn two_publishers_fifo_exactly_once(factory: Factory, channel: Channel) {
    const PER_PUBLISHER: u32 = 400;
    let t = factory();
    let mut sub = t.subscriber(channel).unwrap();
    let publishers: Vec<_> = (0..2u32)
        .map(|actor| {
            let t = t.clone();
            std::thread::spawn(move || {
                let mut publisher = t.publisher(channel, Some(actor)).unwrap();
                for seq in 0..PER_PUBLISHER {
                    publish_retrying(publisher.as_mut(), 8, &mut fill_tagged(actor, seq));
                }
            })
        })
        .collect();
    let mut next: HashMap<u32, u32> = HashMap::new();
    for _ in 0..2 * PER_PUBLISHER {
        let bytes = recv_copy(sub.as_mut(), LONG).expect("a message was lost");
        let (actor, seq) = tag(&bytes);
        let expected = next.entry(actor).or_insert(0);
        assert_eq!(
            seq, *expected,
            "{channel:?}: actor {actor} out of order or duplicated"
        );
        *expected += 1;
    }
    for p in publishers {
        p.join().unwrap();
    }
    assert_eq!(next.len(), 2);
    assert!(next.values().all(|&n| n == PER_PUBLISHER));
    assert!(
        recv_copy(sub.as_mut(), SHORT).is_none(),
        "an extra message arrived"
    );
}

pub fn policy_gives_slow_and_late_subscribers_the_latest(factory: Factory) {
    let t = factory();
    let mut slow = t.subscriber(Channel::Policy).unwrap();
    let mut publisher = t.publisher(Channel::Policy, None).unwrap();
    // Never waits, however many snapshots the subscriber leaves unread.
    for version in 1..=50u32 {
        publisher.publish(8, &mut fill_tagged(0, version)).unwrap();
    }
    let got = recv_copy(slow.as_mut(), LONG).expect("slow subscriber got nothing");
    assert_eq!(tag(&got).1, 50, "slow subscriber must get the newest");
    assert!(
        recv_copy(slow.as_mut(), SHORT).is_none(),
        "an old snapshot came after the newest"
    );

    let mut late = t.subscriber(Channel::Policy).unwrap();
    let got = recv_copy(late.as_mut(), LONG).expect("late subscriber got nothing");
    assert_eq!(tag(&got).1, 50, "late subscriber must get the latest");
    assert!(recv_copy(late.as_mut(), SHORT).is_none());

    publisher.publish(8, &mut fill_tagged(0, 51)).unwrap();
    for sub in [&mut slow, &mut late] {
        let got = recv_copy(sub.as_mut(), LONG).expect("next snapshot");
        assert_eq!(tag(&got).1, 51);
    }
}

pub fn recv_times_out_without_a_message(factory: Factory) {
    let t = factory();
    for channel in [Channel::Trajectory, Channel::Control, Channel::Policy] {
        let mut sub = t.subscriber(channel).unwrap();
        let _publisher = t.publisher(channel, actor_id(channel, 1)).unwrap();
        let start = Instant::now();
        let arrived = sub
            .recv(SHORT, &mut |_| panic!("no message was sent"))
            .unwrap();
        assert!(!arrived);
        assert!(
            start.elapsed() >= SHORT,
            "{channel:?}: returned before the timeout"
        );
    }
}

/// Publishes tagged messages from `*next` on until the transport refuses
/// one; checks the refusal and returns how many it accepted.
pub fn fill_until_backpressure(
    publisher: &mut dyn Publisher,
    channel: Channel,
    actor: u32,
    next: &mut u32,
) -> (u32, Duration) {
    const MAX_TRIES: u32 = 10_000;
    let first = *next;
    let err = loop {
        assert!(
            *next - first < MAX_TRIES,
            "{channel:?}: no backpressure after {MAX_TRIES} messages"
        );
        match publisher.publish(8, &mut fill_tagged(actor, *next)) {
            Ok(()) => *next += 1,
            Err(e) => break e,
        }
    };
    match err {
        TransportError::Backpressure { channel: c, waited } => {
            assert_eq!(c, channel);
            assert!(waited > Duration::ZERO);
            (*next - first, waited)
        }
        e => panic!("{channel:?}: expected backpressure, got {e}"),
    }
}

/// Receives exactly the tagged messages `from..to` of `actor`, then
/// nothing more.
pub fn drain_exactly(sub: &mut dyn Subscriber, actor: u32, from: u32, to: u32) {
    for seq in from..to {
        let bytes = recv_copy(sub, LONG).expect("an accepted message was lost");
        assert_eq!(tag(&bytes), (actor, seq));
    }
    assert!(recv_copy(sub, SHORT).is_none(), "a refused message arrived");
}

pub fn backpressure_then_drain_loses_nothing(factory: Factory, channel: Channel) {
    let t = factory();
    let mut sub = t.subscriber(channel).unwrap();
    let mut publisher = t.publisher(channel, Some(9)).unwrap();
    let mut next = 0;
    // A subscriber that has not read yet, then one that read and stopped.
    for round in 0..2 {
        let from = next;
        let (accepted, _) = fill_until_backpressure(publisher.as_mut(), channel, 9, &mut next);
        assert!(
            accepted > 0,
            "{channel:?} round {round}: not even one message fitted"
        );
        drain_exactly(sub.as_mut(), 9, from, next);
    }
    publisher.publish(8, &mut fill_tagged(9, next)).unwrap();
    drain_exactly(sub.as_mut(), 9, next, next + 1);
}

/// `networked`: the subscriber's side learns of the subscription only a
/// moment later, so messages published before it existed (in flight, or
/// kept for the next subscriber) may reach it first; they must still be
/// this publisher's older messages, in order.
pub fn dropped_subscriber_does_not_block_publishers(factory: Factory, networked: bool) {
    let t = factory();
    let sub = t.subscriber(Channel::Trajectory).unwrap();
    let mut publisher = t.publisher(Channel::Trajectory, Some(2)).unwrap();
    let mut seq = 0;
    while publisher.publish(8, &mut fill_tagged(2, seq)).is_ok() {
        seq += 1;
        assert!(seq < 10_000, "no backpressure");
    }
    drop(sub);
    for more in 0..3 * seq {
        publisher
            .publish(8, &mut fill_tagged(2, seq + more))
            .expect("a publisher waited for a subscriber that is gone");
    }
    // A new subscriber gets what is published after it exists.
    let mut sub = t.subscriber(Channel::Trajectory).unwrap();
    publisher.publish(8, &mut fill_tagged(2, 77_777)).unwrap();
    let mut earlier: Option<u32> = None;
    loop {
        let bytes = recv_copy(sub.as_mut(), LONG).expect("new subscriber");
        match tag(&bytes) {
            (2, 77_777) => break,
            (2, s) if networked && s < 4 * seq && earlier.is_none_or(|e| s > e) => {
                earlier = Some(s)
            }
            other => panic!("new subscriber got {other:?} before (2, 77777)"),
        }
    }
}

pub fn ports_work_from_other_threads(factory: Factory) {
    const ROUNDS: u32 = 50;
    let t = factory();
    // Ports made here, used elsewhere: they are `Send`.
    let mut trajectory_sub = t.subscriber(Channel::Trajectory).unwrap();
    let mut policy_pub = t.publisher(Channel::Policy, None).unwrap();
    let mut trajectory_pub = t.publisher(Channel::Trajectory, Some(5)).unwrap();
    let mut policy_sub = t.subscriber(Channel::Policy).unwrap();
    let actor = std::thread::spawn(move || {
        for round in 0..ROUNDS {
            let bytes = recv_copy(policy_sub.as_mut(), LONG).expect("policy in the actor thread");
            assert_eq!(tag(&bytes), (0, round));
            trajectory_pub
                .publish(8, &mut fill_tagged(5, round))
                .unwrap();
        }
    });
    let learner = std::thread::spawn(move || {
        for round in 0..ROUNDS {
            policy_pub.publish(8, &mut fill_tagged(0, round)).unwrap();
            let bytes = recv_copy(trajectory_sub.as_mut(), LONG).expect("reply in the learner");
            assert_eq!(tag(&bytes), (5, round));
        }
    });
    actor.join().unwrap();
    learner.join().unwrap();
}

/// CPU time the calling thread has used, in clock ticks (Linux
/// `/proc/thread-self/stat`, `utime + stime`).
pub fn thread_cpu_ticks() -> u64 {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").expect("Linux /proc");
    // Fields after the command name's ')': state is field 3, utime 14, stime 15.
    let fields: Vec<&str> = stat[stat.rfind(')').unwrap() + 2..].split(' ').collect();
    fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap()
}

pub fn waiting_uses_no_cpu(factory: Factory) {
    let t = factory();
    let mut sub = t.subscriber(Channel::Trajectory).unwrap();
    let mut publisher = t.publisher(Channel::Trajectory, Some(4)).unwrap();
    let mut next = 0;
    publisher.publish(8, &mut fill_tagged(4, next)).unwrap();
    next += 1;
    drain_exactly(sub.as_mut(), 4, 0, 1);
    let (before, start) = (thread_cpu_ticks(), Instant::now());
    // An idle receive, then a publish blocked by a full subscriber.
    assert!(recv_copy(sub.as_mut(), Duration::from_secs(1)).is_none());
    fill_until_backpressure(publisher.as_mut(), Channel::Trajectory, 4, &mut next);
    let used = thread_cpu_ticks() - before;
    let waited = start.elapsed();
    // At 100 ticks/s a spinning wait would use about 100 ticks a second.
    assert!(
        (used as f64) < 0.2 * 100.0 * waited.as_secs_f64(),
        "{used} ticks of CPU in {waited:?} of waiting"
    );
    drain_exactly(sub.as_mut(), 4, 1, next);
}
