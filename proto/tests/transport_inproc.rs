//! The transport conformance suite against [`InProcTransport`], plus what
//! only the in-process transport promises (it vouches for actor ids).

#[macro_use]
mod conformance;

use std::sync::Arc;
use std::time::Duration;
use striker_proto::transport::{Channel, InProcConfig, InProcTransport, Transport};

/// Short publish timeout: the backpressure tests wait it out.
fn test_config() -> InProcConfig {
    InProcConfig {
        publish_timeout_ms: 200,
        ..InProcConfig::default()
    }
}

transport_conformance!(inproc, || -> Arc<dyn Transport> {
    Arc::new(InProcTransport::new(test_config()).unwrap())
});

#[test]
fn from_actor_is_the_publishers_actor_id() {
    let t = InProcTransport::new(test_config()).unwrap();
    let mut sub = t.subscriber(Channel::Control).unwrap();
    let mut publisher = t.publisher(Channel::Control, Some(42)).unwrap();
    publisher.publish(3, &mut |b| b.fill(1)).unwrap();
    let mut from = None;
    assert!(
        sub.recv(Duration::from_secs(5), &mut |m| from = m.from_actor)
            .unwrap()
    );
    assert_eq!(from, Some(42));
}

#[test]
fn clones_share_channels_and_new_transports_are_isolated() {
    let a = InProcTransport::new(test_config()).unwrap();
    let b = a.clone();
    let other = InProcTransport::new(test_config()).unwrap();
    let mut sub_b = b.subscriber(Channel::Trajectory).unwrap();
    let mut sub_other = other.subscriber(Channel::Trajectory).unwrap();
    a.publisher(Channel::Trajectory, Some(1))
        .unwrap()
        .publish(1, &mut |x| x[0] = 9)
        .unwrap();
    assert!(
        sub_b
            .recv(Duration::from_secs(5), &mut |m| assert_eq!(m.bytes, [9]))
            .unwrap()
    );
    assert!(
        !sub_other
            .recv(Duration::from_millis(50), &mut |_| {})
            .unwrap()
    );
}
