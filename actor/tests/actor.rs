//! One actor against a test learner over the in-process transport: it
//! waits for a snapshot, streams contiguous chunks, survives losing its
//! connection (reopens and resends the same chunk), heartbeats, says
//! goodbye, and starts every run with a new run id.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use striker_actor::{ActorConfig, ActorStop};
use striker_learner::service::{LearnerCore, LearnerServiceConfig};
use striker_proto::Shutdown;
use striker_proto::codec::{Encode, Message, decode};
use striker_proto::transport::{
    Channel, InProcConfig, InProcTransport, Publisher, Subscriber, Transport, TransportError,
};
use striker_proto::{Heartbeat, TrajectoryChunk};

const WAIT: Duration = Duration::from_secs(60);

/// The in-process transport with scripted network loss: trajectory
/// publish number `cut_at` (counting from 1 over all publishers) fails
/// with `Closed`, and the next `refuse` attempts to open anything fail.
struct Flaky {
    inner: InProcTransport,
    publishes: Arc<AtomicU64>,
    cut_at: u64,
    refusals_left: Arc<Mutex<u64>>,
    opens: AtomicU64,
}

struct FlakyPublisher {
    inner: Box<dyn Publisher>,
    channel: Channel,
    publishes: Arc<AtomicU64>,
    cut_at: u64,
    refusals_left: Arc<Mutex<u64>>,
    refuse: u64,
}

impl Publisher for FlakyPublisher {
    fn publish(
        &mut self,
        len: usize,
        fill: &mut dyn FnMut(&mut [u8]),
    ) -> Result<(), TransportError> {
        if self.channel == Channel::Trajectory
            && self.publishes.fetch_add(1, Ordering::SeqCst) + 1 == self.cut_at
        {
            *self.refusals_left.lock().unwrap() = self.refuse;
            return Err(TransportError::Closed {
                channel: self.channel,
            });
        }
        self.inner.publish(len, fill)
    }
}

impl Flaky {
    fn refuse(&self, channel: Channel) -> Result<(), TransportError> {
        self.opens.fetch_add(1, Ordering::SeqCst);
        let mut left = self.refusals_left.lock().unwrap();
        if *left > 0 {
            *left -= 1;
            return Err(TransportError::Open {
                channel,
                reason: "network down (scripted)".into(),
            });
        }
        Ok(())
    }
}

const REFUSE: u64 = 2;

impl Transport for Flaky {
    fn publisher(
        &self,
        channel: Channel,
        actor_id: Option<u32>,
    ) -> Result<Box<dyn Publisher>, TransportError> {
        self.refuse(channel)?;
        Ok(Box::new(FlakyPublisher {
            inner: self.inner.publisher(channel, actor_id)?,
            channel,
            publishes: self.publishes.clone(),
            cut_at: self.cut_at,
            refusals_left: self.refusals_left.clone(),
            refuse: REFUSE,
        }))
    }
    fn subscriber(&self, channel: Channel) -> Result<Box<dyn Subscriber>, TransportError> {
        self.refuse(channel)?;
        self.inner.subscriber(channel)
    }
}

/// Receives until `n` chunks and a final heartbeat arrived.
fn collect(
    traj: &mut Box<dyn Subscriber>,
    control: &mut Box<dyn Subscriber>,
    n: usize,
) -> (Vec<TrajectoryChunk>, Vec<Heartbeat>) {
    let deadline = Instant::now() + WAIT;
    let (mut chunks, mut beats) = (Vec::new(), Vec::new());
    while chunks.len() < n || !beats.iter().any(|h: &Heartbeat| h.last) {
        assert!(
            Instant::now() < deadline,
            "{} chunks, {beats:?}",
            chunks.len()
        );
        traj.recv(Duration::from_millis(20), &mut |r| {
            if let Ok(Message::Chunk(c)) = decode(r.bytes) {
                chunks.push(c);
            }
        })
        .unwrap();
        control
            .recv(Duration::ZERO, &mut |r| {
                if let Ok(Message::Heartbeat(h)) = decode(r.bytes) {
                    beats.push(h);
                }
            })
            .unwrap();
    }
    (chunks, beats)
}

fn test_learner_snapshot(inner: &InProcTransport) {
    let core = LearnerCore::new(LearnerServiceConfig::default(), 42).unwrap();
    let snap = core.snapshot();
    inner
        .publisher(Channel::Policy, None)
        .unwrap()
        .publish(snap.encoded_len(), &mut |b| snap.encode_into(b))
        .unwrap();
}

#[test]
fn actor_reconnects_after_losing_its_connection_and_resends_the_chunk() {
    let inner = InProcTransport::new(InProcConfig::default()).unwrap();
    let mut traj = inner.subscriber(Channel::Trajectory).unwrap();
    let mut control = inner.subscriber(Channel::Control).unwrap();
    test_learner_snapshot(&inner);
    let flaky = Arc::new(Flaky {
        inner,
        publishes: Arc::new(AtomicU64::new(0)),
        cut_at: 3,
        refusals_left: Arc::new(Mutex::new(0)),
        opens: AtomicU64::new(0),
    });
    let config = ActorConfig {
        actor_id: 5,
        envs: 2,
        max_chunks: 6,
        // The test learner publishes one snapshot: no pacing waits.
        chunks_ahead: 6,
        heartbeat_ms: 50,
        reconnect_backoff_ms: 1,
        ..ActorConfig::default()
    };
    let t: Arc<dyn Transport> = flaky.clone();
    let shutdown = Shutdown::new();
    let h = std::thread::spawn(move || striker_actor::run(config, t, &shutdown).unwrap());
    let (chunks, beats) = collect(&mut traj, &mut control, 6);
    let r = h.join().unwrap();
    assert_eq!(r.stop, ActorStop::MaxChunks);
    assert_eq!(r.chunks_sent, 6);
    assert!(r.reconnects >= 1, "{r:?}");
    assert_eq!(r.policy_waits, 0);
    // 3 opens at start, 2 refused, 3 on the reconnect.
    assert!(flaky.opens.load(Ordering::SeqCst) >= 8);
    let seqs: Vec<u64> = chunks.iter().map(|c| c.seq).collect();
    assert_eq!(seqs, (0..6).collect::<Vec<_>>(), "no gap, no duplicate");
    assert!(
        chunks
            .iter()
            .all(|c| c.actor_id == 5 && c.run_id == r.run_id)
    );
    assert_eq!(chunks[0].env_ids, vec![10, 11]);
    let last = beats.iter().find(|h| h.last).unwrap();
    assert_eq!((last.chunks_sent, last.run_id), (6, r.run_id));
    assert!(last.rss_bytes > 0);
    assert!(r.said_goodbye);
}

#[test]
fn every_run_has_a_new_run_id_and_the_same_trajectory() {
    let run = || {
        let inner = InProcTransport::new(InProcConfig::default()).unwrap();
        let mut traj = inner.subscriber(Channel::Trajectory).unwrap();
        let mut control = inner.subscriber(Channel::Control).unwrap();
        test_learner_snapshot(&inner);
        let config = ActorConfig {
            actor_id: 1,
            envs: 3,
            max_chunks: 2,
            seed: 8,
            ..ActorConfig::default()
        };
        let t: Arc<dyn Transport> = Arc::new(inner);
        let h =
            std::thread::spawn(move || striker_actor::run(config, t, &Shutdown::new()).unwrap());
        let (chunks, _) = collect(&mut traj, &mut control, 2);
        (h.join().unwrap().run_id, chunks)
    };
    let (id_a, a) = run();
    let (id_b, b) = run();
    assert_ne!(id_a, id_b, "a restart is a new run");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            (&x.obs, &x.actions, &x.rewards),
            (&y.obs, &y.actions, &y.rewards)
        );
    }
}

#[test]
fn an_actor_without_a_learner_stops_on_shutdown() {
    let t: Arc<dyn Transport> = Arc::new(InProcTransport::new(InProcConfig::default()).unwrap());
    let shutdown = Shutdown::new();
    let s = shutdown.clone();
    let config = ActorConfig {
        heartbeat_ms: 20,
        final_heartbeat_ms: 10,
        ..ActorConfig::default()
    };
    let h = std::thread::spawn(move || striker_actor::run(config, t, &s).unwrap());
    shutdown.trigger();
    let r = h.join().unwrap();
    assert_eq!(
        (r.stop, r.chunks_sent, r.policy_version),
        (ActorStop::Shutdown, 0, None)
    );
}

#[test]
fn actor_paces_itself_one_chunk_per_snapshot_plus_chunks_ahead() {
    let inner = InProcTransport::new(InProcConfig::default()).unwrap();
    let mut traj = inner.subscriber(Channel::Trajectory).unwrap();
    let mut control = inner.subscriber(Channel::Control).unwrap();
    let mut core = LearnerCore::new(LearnerServiceConfig::default(), 42).unwrap();
    let mut policy = inner.publisher(Channel::Policy, None).unwrap();
    let snap = core.snapshot();
    policy
        .publish(snap.encoded_len(), &mut |b| snap.encode_into(b))
        .unwrap();
    let config = ActorConfig {
        envs: 8,
        max_chunks: 3,
        chunks_ahead: 1,
        policy_wait_ms: 600_000,
        ..ActorConfig::default()
    };
    let t: Arc<dyn Transport> = Arc::new(inner);
    let h = std::thread::spawn(move || striker_actor::run(config, t, &Shutdown::new()).unwrap());
    // Two chunks on v0 (one for the snapshot, one ahead), then it waits.
    let mut first = Vec::new();
    let deadline = Instant::now() + WAIT;
    while first.len() < 2 {
        assert!(Instant::now() < deadline);
        traj.recv(Duration::from_millis(50), &mut |r| {
            if let Ok(Message::Chunk(c)) = decode(r.bytes) {
                first.push(c);
            }
        })
        .unwrap();
    }
    core.offer(first[0].clone(), None).unwrap();
    core.update().unwrap().unwrap();
    let v1 = core.snapshot();
    policy
        .publish(v1.encoded_len(), &mut |b| v1.encode_into(b))
        .unwrap();
    let (rest, _) = collect(&mut traj, &mut control, 1);
    let r = h.join().unwrap();
    let versions: Vec<u64> = first
        .iter()
        .chain(&rest)
        .map(|c| c.policy_version)
        .collect();
    assert_eq!(versions, vec![0, 0, 1]);
    assert_eq!((r.policy_waits, r.policy_wait_timeouts), (1, 0));
}
