//! Regression: an actor over Zenoh lost its final heartbeat (`last`) about
//! every other run. `run` dropped the transport, closing the zenoh
//! session, before its publishers, whose drop waits for the last message
//! to be handed to zenoh; the goodbye still in the publisher's slot then
//! went nowhere, and the learner's drain waited `drain_s` for it in vain.
//! Now the ports go first. Five rounds, each a fresh actor run sending one
//! chunk and its goodbye to a raw learner-side session on loopback.

use std::sync::Arc;
use std::time::{Duration, Instant};
use striker_actor::{ActorConfig, ActorStop};
use striker_learner::service::{LearnerCore, LearnerServiceConfig};
use striker_proto::Shutdown;
use striker_proto::codec::{Encode, Message, decode};
use striker_proto::transport::zenoh::{ZenohConfig, ZenohTransport};
use striker_proto::transport::{Channel, Subscriber, Transport};

const WAIT: Duration = Duration::from_secs(30);

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .unwrap()
        .port()
}

/// Messages of `sub` until `done` says stop or `WAIT` passes.
fn receive_until(sub: &mut dyn Subscriber, mut done: impl FnMut(Message) -> bool) -> bool {
    let deadline = Instant::now() + WAIT;
    while Instant::now() < deadline {
        let mut stop = false;
        sub.recv(Duration::from_millis(100), &mut |r| {
            if let Ok(m) = decode(r.bytes) {
                stop = done(m);
            }
        })
        .unwrap();
        if stop {
            return true;
        }
    }
    false
}

#[test]
fn the_final_heartbeat_reaches_the_learner_before_the_session_closes() {
    for round in 0..5 {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let learner = ZenohTransport::open(ZenohConfig {
            listen: vec![endpoint.clone()],
            ..ZenohConfig::default()
        })
        .unwrap();
        let mut control = learner.subscriber(Channel::Control).unwrap();
        let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
        let snap = LearnerCore::new(LearnerServiceConfig::default(), 1)
            .unwrap()
            .snapshot();
        let bytes = snap.encode_to_vec();
        let mut policy = learner.publisher(Channel::Policy, None).unwrap();
        policy
            .publish(bytes.len(), &mut |b| b.copy_from_slice(&bytes))
            .unwrap();

        let actor_side = ZenohTransport::open(ZenohConfig {
            connect: vec![endpoint],
            ..ZenohConfig::default()
        })
        .unwrap();
        let config = ActorConfig {
            envs: 8,
            max_chunks: 1,
            ..ActorConfig::default()
        };
        let report = striker_actor::run(config, Arc::new(actor_side), &Shutdown::new()).unwrap();
        assert_eq!(report.stop, ActorStop::MaxChunks);
        assert!(report.said_goodbye);
        assert!(
            receive_until(traj.as_mut(), |m| matches!(m, Message::Chunk(_))),
            "round {round}: the chunk"
        );
        let got = receive_until(
            control.as_mut(),
            |m| matches!(m, Message::Heartbeat(h) if h.last && h.run_id == report.run_id),
        );
        assert!(got, "round {round}: the final heartbeat never arrived");
    }
}
