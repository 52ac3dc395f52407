//! The transport conformance suite against [`Iceoryx2Transport`] (each
//! transport under its own prefix, so the tests run in parallel), plus
//! iceoryx2-only facts: payload alignment, the size limit, dead-node
//! accounting.
#![cfg(feature = "iceoryx2")]

#[macro_use]
mod conformance;

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;
use striker_proto::transport::iceoryx2::{self as iox, PAYLOAD_ALIGNMENT};
use striker_proto::transport::{
    Channel, Iceoryx2Config, Iceoryx2Transport, Transport, TransportError,
};

/// A prefix no other test (or test process) uses.
fn unique_prefix() -> String {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    format!(
        "test-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    )
}

/// Small limits, a short publish timeout (the backpressure tests wait it
/// out) and room for the suite's 8 MiB messages.
fn test_config() -> Iceoryx2Config {
    Iceoryx2Config {
        prefix: unique_prefix(),
        max_actors: 4,
        max_message_bytes: 16 << 20,
        publish_timeout_ms: 300,
        ..Iceoryx2Config::default()
    }
}

transport_conformance!(iceoryx2, || -> Arc<dyn Transport> {
    Arc::new(Iceoryx2Transport::open(test_config()).unwrap())
});

#[test]
fn payloads_are_aligned_for_in_place_f32_reads() {
    let t = Iceoryx2Transport::open(test_config()).unwrap();
    for channel in [Channel::Trajectory, Channel::Control, Channel::Policy] {
        let mut sub = t.subscriber(channel).unwrap();
        let mut publisher = t.publisher(channel, None).unwrap();
        for len in [1usize, 13, 4096, 1 << 20] {
            publisher
                .publish(len, &mut |b| {
                    assert_eq!(
                        b.as_ptr() as usize % PAYLOAD_ALIGNMENT,
                        0,
                        "loan of {len} B"
                    );
                    b.fill(7);
                })
                .unwrap();
            let arrived = sub
                .recv(Duration::from_secs(10), &mut |m| {
                    assert_eq!(m.bytes.as_ptr() as usize % PAYLOAD_ALIGNMENT, 0);
                    assert_eq!(m.bytes.len(), len);
                    assert!(m.from_actor.is_none());
                })
                .unwrap();
            assert!(arrived);
        }
    }
}

#[test]
fn a_message_over_the_limit_is_refused_before_loaning() {
    let config = Iceoryx2Config {
        max_message_bytes: 1 << 20,
        ..test_config()
    };
    let t = Iceoryx2Transport::open(config).unwrap();
    let mut publisher = t.publisher(Channel::Trajectory, Some(1)).unwrap();
    let err = publisher
        .publish((1 << 20) + 1, &mut |_| panic!("must not be filled"))
        .unwrap_err();
    assert!(
        matches!(err, TransportError::TooLarge { channel: Channel::Trajectory, len, max }
            if len == (1 << 20) + 1 && max == 1 << 20),
        "{err}"
    );
    publisher.publish(1 << 20, &mut |b| b.fill(0)).unwrap();
}

#[test]
fn a_fresh_prefix_has_no_nodes_to_clean_and_leaves_no_files() {
    let config = test_config();
    assert_eq!(iox::dead_node_count(&config).unwrap(), 0);
    {
        let t = Iceoryx2Transport::open(config.clone()).unwrap();
        let _sub = t.subscriber(Channel::Trajectory).unwrap();
        let _publisher = t.publisher(Channel::Policy, None).unwrap();
        assert!(!iox::resource_files(&config).is_empty());
        assert_eq!(t.cleanup_dead_nodes().unwrap(), 0);
    }
    assert_eq!(
        iox::resource_files(&config),
        Vec::<std::path::PathBuf>::new()
    );
}

#[test]
fn an_invalid_prefix_is_refused_by_name() {
    let config = Iceoryx2Config {
        prefix: "has_underscore".into(),
        ..test_config()
    };
    match Iceoryx2Transport::open(config) {
        Err(TransportError::Setup { reason }) => assert!(reason.contains("prefix"), "{reason}"),
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("accepted an invalid prefix"),
    }
}

/// A subscriber that has been reading and stops: exactly its buffer is
/// accepted, the next publish waits the whole publish timeout (sleeping
/// in iceoryx2's backpressure handler) and fails; nothing accepted is
/// lost.
#[test]
fn a_frozen_subscriber_holds_exactly_its_buffer_then_backpressure() {
    let config = test_config();
    let t = Iceoryx2Transport::open(config.clone()).unwrap();
    let mut sub = t.subscriber(Channel::Trajectory).unwrap();
    let mut publisher = t.publisher(Channel::Trajectory, Some(1)).unwrap();
    publisher
        .publish(8, &mut conformance::fill_tagged(1, 0))
        .unwrap();
    conformance::drain_exactly(sub.as_mut(), 1, 0, 1);
    let mut next = 1;
    let (accepted, waited) =
        conformance::fill_until_backpressure(publisher.as_mut(), Channel::Trajectory, 1, &mut next);
    assert_eq!(accepted as usize, config.subscriber_buffer);
    assert!(
        waited >= config.publish_timeout(),
        "gave up after {waited:?}"
    );
    conformance::drain_exactly(sub.as_mut(), 1, 1, next);
}

/// A publish blocked by a full buffer goes on when the subscriber takes a
/// message (woken through `…/taken`, well before its long timeout).
#[test]
fn a_blocked_publish_goes_on_when_the_subscriber_takes_one() {
    let config = Iceoryx2Config {
        publish_timeout_ms: 20_000,
        ..test_config()
    };
    let t = Iceoryx2Transport::open(config.clone()).unwrap();
    let mut sub = t.subscriber(Channel::Trajectory).unwrap();
    let mut publisher = t.publisher(Channel::Trajectory, Some(1)).unwrap();
    publisher
        .publish(8, &mut conformance::fill_tagged(1, 0))
        .unwrap();
    conformance::drain_exactly(sub.as_mut(), 1, 0, 1);
    let n = config.subscriber_buffer as u32;
    let blocked = std::thread::spawn(move || {
        // The buffer takes 1..=n; n + 1 waits for the subscriber.
        for seq in 1..=n + 1 {
            let start = std::time::Instant::now();
            publisher
                .publish(8, &mut conformance::fill_tagged(1, seq))
                .unwrap();
            if seq == n + 1 {
                return start.elapsed();
            }
        }
        unreachable!()
    });
    for seq in 1..=n + 1 {
        let bytes = conformance::recv_copy(sub.as_mut(), conformance::LONG).expect("message");
        assert_eq!(conformance::tag(&bytes), (1, seq));
    }
    let waited = blocked.join().unwrap();
    assert!(waited < config.publish_timeout());
}
