//! The learner service over the in-process transport, the test playing the
//! actors: malformed bytes, a forged actor id, a superseded run and a
//! stale chunk are each counted while training goes on; the accounting
//! balances; a resumed service continues from its checkpoint.

use std::sync::Arc;
use std::time::Duration;
use striker_actor::RolloutWorker;
use striker_learner::service::{LearnerServiceConfig, StatusBoard, StatusReport, StopReason};
use striker_proto::codec::{Encode, Message, decode};
use striker_proto::transport::{Channel, InProcConfig, InProcTransport, Publisher, Transport};
use striker_proto::{Heartbeat, PolicySnapshot, TrajectoryChunk};
use striker_tasks::Classic;

mod support {
    pub mod spawn;
}
use support::spawn::start_learner;

/// Bounds on waits; they end a broken run, they never pace one.
const WAIT: Duration = Duration::from_secs(60);

fn wait(board: &StatusBoard, what: &str, pred: impl FnMut(&StatusReport) -> bool) -> StatusReport {
    board
        .wait_until(WAIT, pred)
        .unwrap_or_else(|| panic!("timed out waiting for {what}: {:?}", board.get()))
}

fn send(p: &mut Box<dyn Publisher>, msg: &dyn Encode) {
    p.publish(msg.encoded_len(), &mut |b| msg.encode_into(b))
        .unwrap();
}

fn send_raw(p: &mut Box<dyn Publisher>, bytes: &[u8]) {
    p.publish(bytes.len(), &mut |b| b.copy_from_slice(bytes))
        .unwrap();
}

/// The newest snapshot on the policy channel of at least `version`.
fn snapshot(t: &Arc<dyn Transport>, version: u64) -> PolicySnapshot {
    let mut sub = t.subscriber(Channel::Policy).unwrap();
    let deadline = std::time::Instant::now() + WAIT;
    loop {
        let mut snap = None;
        sub.recv(Duration::from_millis(200), &mut |r| {
            if let Ok(Message::Policy(p)) = decode(r.bytes) {
                snap = Some(p);
            }
        })
        .unwrap();
        match snap {
            Some(s) if s.version >= version => return s,
            _ => assert!(
                std::time::Instant::now() < deadline,
                "no snapshot v{version}"
            ),
        }
    }
}

fn worker(actor_id: u32, run_id: u64, envs: usize) -> RolloutWorker {
    RolloutWorker::new(&Classic::CartPole, "cartpole", actor_id, run_id, envs, 1, 4)
}

fn chunk(w: &mut RolloutWorker) -> TrajectoryChunk {
    w.collect_chunk().unwrap().clone()
}

#[test]
fn bad_messages_are_counted_and_training_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let config = LearnerServiceConfig {
        max_policy_lag: 0,
        run_dir: dir.path().to_path_buf(),
        drain_s: 0.0,
        ..LearnerServiceConfig::default()
    };
    let t: Arc<dyn Transport> = Arc::new(InProcTransport::new(InProcConfig::default()).unwrap());
    let (handle, shutdown, board) = start_learner(config, &t, WAIT);
    let v0 = snapshot(&t, 0);
    let traj = |id| t.publisher(Channel::Trajectory, Some(id)).unwrap();
    let (mut p0, mut p1, mut p2) = (traj(0), traj(1), traj(2));
    let mut control = t.publisher(Channel::Control, Some(0)).unwrap();

    // Garbage on both channels.
    send_raw(&mut p0, &[7u8; 40]);
    send_raw(&mut control, b"not a message");
    // Actor 1, run 10: one chunk of 4 envs waits in the batch; then run 11
    // of actor 1 appears (a restart): run 10's chunk is dropped, and a
    // later chunk of run 10 is rejected.
    let (mut a, mut b) = (worker(1, 10, 4), worker(1, 11, 4));
    a.set_policy(&v0).unwrap();
    b.set_policy(&v0).unwrap();
    send(&mut p1, &chunk(&mut a));
    send(&mut p1, &chunk(&mut b));
    send(&mut p1, &chunk(&mut a));
    // A chunk claiming actor 1 from actor 2's key.
    send(&mut p2, &chunk(&mut b));
    // Actor 0 (8 envs): with run 11's chunk, a batch. Update to v1.
    let mut c = worker(0, 20, 8);
    c.set_policy(&v0).unwrap();
    send(&mut p0, &chunk(&mut c));
    wait(&board, "update 1", |s| s.policy_version >= 1);
    // With max_policy_lag 0, a chunk of v0 is now stale.
    send(&mut p0, &chunk(&mut c));
    let hb = Heartbeat {
        actor_id: 0,
        run_id: 20,
        chunks_sent: 2,
        last: true,
        ..Heartbeat::default()
    };
    send(&mut control, &hb);
    let s = wait(&board, "every message", |s| {
        s.counters.received == 8 && s.actors.iter().any(|a| a.finished)
    });
    assert_eq!(s.counters.updates, 1);
    shutdown.trigger();
    let r = handle.join().unwrap();
    assert_eq!(r.stop, StopReason::Shutdown);
    let acc = &r.accounting;
    acc.check().unwrap();
    let q = &acc.reasons;
    assert_eq!(
        (q.malformed, q.stale_run, q.actor_mismatch, q.stale),
        (2, 2, 1, 1),
        "{q:?}"
    );
    assert_eq!(acc.applied, 2);
    // Σ sent, by the actors' own counts: only run 20 sent one (2); runs 10
    // and 11 sent no heartbeat, so their 3 chunks taken in order (run 11's
    // second came from the wrong key and belongs to no run) are
    // unannounced, and nothing is unaccounted.
    assert_eq!((acc.sent, acc.unannounced, acc.unaccounted), (2, 3, 0));
    assert_eq!(r.forged_control, 0);
    assert_eq!(r.version, 1);
}

#[test]
fn a_resumed_service_continues_from_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let config = LearnerServiceConfig {
        max_updates: 2,
        checkpoint_every: 1,
        run_dir: dir.path().to_path_buf(),
        drain_s: 0.0,
        ..LearnerServiceConfig::default()
    };
    let t: Arc<dyn Transport> = Arc::new(InProcTransport::new(InProcConfig::default()).unwrap());
    let feed = |t: &Arc<dyn Transport>, w: &mut RolloutWorker, board: &StatusBoard, n| {
        let mut p = t.publisher(Channel::Trajectory, Some(w.actor_id)).unwrap();
        for _ in 0..n {
            let v = board.get().policy_version;
            w.set_policy(&snapshot(t, v)).unwrap();
            send(&mut p, &chunk(w));
            wait(board, "an update", |s| s.policy_version > v);
        }
    };
    let (h, _s, board) = start_learner(config.clone(), &t, WAIT);
    let mut w = worker(0, 1, 8);
    feed(&t, &mut w, &board, 2);
    let first = h.join().unwrap();
    assert_eq!(
        (first.stop, first.version, first.checkpoints),
        (StopReason::MaxUpdates, 2, 3)
    );

    let resumed = LearnerServiceConfig {
        resume: true,
        max_updates: 3,
        ..config
    };
    let t2: Arc<dyn Transport> = Arc::new(InProcTransport::new(InProcConfig::default()).unwrap());
    let (h, _s, board) = start_learner(resumed, &t2, WAIT);
    assert_eq!(
        snapshot(&t2, 0).version,
        2,
        "publishes the checkpoint's version"
    );
    let s = board.get();
    assert_eq!(s.learner_run_id, first.learner_run_id);
    assert_eq!(s.counters.updates, 2);
    feed(&t2, &mut w, &board, 1);
    let r = h.join().unwrap();
    assert_eq!((r.version, r.updates), (3, 3));
    r.accounting.check().unwrap();
    assert_eq!(r.accounting.applied, 3);
}
