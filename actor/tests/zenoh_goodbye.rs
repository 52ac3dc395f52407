//! Regression: an actor on Zenoh lost its final heartbeat (`last`) about
//! one time in three when it ended. `run` dropped the transport (the Zenoh
//! session) before its publishers, so the goodbye could still sit in the
//! control publisher's hand-off slot when the session closed; the learner
//! then waited out its drain for an actor that had left (`drained: false`).
//! The ports now close before the transport.

use std::net::TcpListener;
use std::sync::Arc;
use std::time::{Duration, Instant};
use striker_actor::{ActorConfig, ActorStop};
use striker_learner::service::{LearnerCore, LearnerServiceConfig, Shutdown};
use striker_proto::Heartbeat;
use striker_proto::codec::{Encode, Message, decode};
use striker_proto::transport::zenoh::{ZenohConfig, ZenohTransport};
use striker_proto::transport::{Channel, Transport};

/// Bounds on waits; they end a broken run, they never pace one.
const WAIT: Duration = Duration::from_secs(30);
/// Actor runs, each ending with a goodbye: the loss was ~1 in 3.
const RUNS: usize = 8;

#[test]
fn every_goodbye_reaches_a_zenoh_learner() {
    let port = TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .unwrap()
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let learner = ZenohTransport::open(ZenohConfig {
        listen: vec![endpoint.clone()],
        ..ZenohConfig::default()
    })
    .unwrap();
    let mut control = learner.subscriber(Channel::Control).unwrap();
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    let snap = LearnerCore::new(LearnerServiceConfig::default(), 7)
        .unwrap()
        .snapshot();
    let mut policy = learner.publisher(Channel::Policy, None).unwrap();
    policy
        .publish(snap.encoded_len(), &mut |b| snap.encode_into(b))
        .unwrap();

    for run in 0..RUNS {
        let actor: Arc<dyn Transport> = Arc::new(
            ZenohTransport::open(ZenohConfig {
                connect: vec![endpoint.clone()],
                ..ZenohConfig::default()
            })
            .unwrap(),
        );
        let config = ActorConfig {
            actor_id: 1,
            envs: 2,
            max_chunks: 1,
            ..ActorConfig::default()
        };
        let report = striker_actor::run(config, actor, &Shutdown::new()).unwrap();
        assert_eq!(report.stop, ActorStop::MaxChunks);
        assert!(report.said_goodbye, "run {run}: {report:?}");
        // The chunk, then the goodbye of this run.
        let deadline = Instant::now() + WAIT;
        let mut goodbye: Option<Heartbeat> = None;
        while goodbye.is_none() {
            assert!(
                Instant::now() < deadline,
                "run {run}: no final heartbeat from run {:016x}",
                report.run_id
            );
            traj.recv(Duration::ZERO, &mut |_| {}).unwrap();
            control
                .recv(Duration::from_millis(50), &mut |r| {
                    if let Ok(Message::Heartbeat(h)) = decode(r.bytes)
                        && h.last
                        && h.run_id == report.run_id
                    {
                        goodbye = Some(h);
                    }
                })
                .unwrap();
        }
        assert_eq!(goodbye.unwrap().chunks_sent, 1, "run {run}");
    }
}
