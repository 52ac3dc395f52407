//! The learner against a hostile peer on its own network (issue 11): a
//! chunk with `seq = u64::MAX`, a heartbeat claiming 2^64 chunks, 100,000
//! fake runs, a chunk of the wrong shape sized to the generic decode
//! limit, and forged episode returns aimed at `target_return`. Each is
//! refused and counted; memory stays bounded (measured by a counting
//! allocator); real actors keep training beside it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;
use std::time::Duration;
use striker_actor::RolloutWorker;
use striker_learner::service::{
    LearnerCore, LearnerServiceConfig, RETIRED_LINES, RejectReason, StopReason, task_preset,
};
use striker_proto::codec::{
    ChunkHeader, DecodeErrorKind, Encode, Message, chunk_body_len, decode, decode_with, view_chunk,
};
use striker_proto::transport::{Channel, InProcConfig, InProcTransport, Publisher, Transport};
use striker_proto::{Heartbeat, Hello, PolicySnapshot, TrajectoryChunk};

mod support {
    pub mod spawn;
}

struct Counting;

thread_local! {
    /// Bytes this thread allocated, and freed.
    static ALLOCATED: Cell<(usize, usize)> = const { Cell::new((0, 0)) };
}

// SAFETY: forwards to the system allocator; only counts the bytes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATED.try_with(|a| a.set((a.get().0 + layout.size(), a.get().1)));
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATED.try_with(|a| a.set((a.get().0 + layout.size(), a.get().1)));
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        let _ = ALLOCATED.try_with(|a| a.set((a.get().0, a.get().1 + layout.size())));
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Bytes this thread allocated, and its live-heap growth, while running `f`.
fn allocated_by<R>(f: impl FnOnce() -> R) -> (usize, isize, R) {
    let (a0, f0) = ALLOCATED.with(Cell::get);
    let r = f();
    let (a1, f1) = ALLOCATED.with(Cell::get);
    let live = (a1 - a0) as isize - (f1 - f0) as isize;
    (a1 - a0, live, r)
}

fn config() -> LearnerServiceConfig {
    LearnerServiceConfig {
        ppo: task_preset("cartpole").unwrap(),
        task: "cartpole".into(),
        seed: 5,
        ..LearnerServiceConfig::default()
    }
}

/// Two real actors of `ppo.num_envs / 2` envs each, on the core's policy.
fn workers(core: &LearnerCore) -> Vec<RolloutWorker> {
    let n = core.config().ppo.num_envs / 2;
    (0..2)
        .map(|a| {
            let mut w = RolloutWorker::new(core.envs(), "cartpole", a, 100 + a as u64, n, 1, 9);
            w.set_policy(&core.snapshot()).unwrap();
            w
        })
        .collect()
}

/// Both real actors send a chunk on the newest policy; the core updates.
fn train_round(core: &mut LearnerCore, ws: &mut [RolloutWorker]) {
    let snap = core.snapshot();
    for w in ws.iter_mut() {
        w.set_policy(&snap).unwrap();
        let c = w.collect_chunk().unwrap().clone();
        let from = Some(c.actor_id);
        core.offer(c, from).unwrap();
    }
    core.update()
        .unwrap()
        .expect("two real chunks make a batch");
}

fn heartbeat(actor_id: u32, run_id: u64, chunks_sent: u64, last: bool) -> Heartbeat {
    Heartbeat {
        actor_id,
        run_id,
        chunks_sent,
        last,
        ..Heartbeat::default()
    }
}

#[test]
fn a_chunk_with_seq_u64_max_is_rejected_not_booked_as_2_pow_64_lost() {
    let mut core = LearnerCore::new(config(), 1).unwrap();
    let mut ws = workers(&core);
    // A captured chunk replayed with seq u64::MAX, of a run not held:
    // refused, and nothing is stored about the run.
    let mut forged = ws[0].collect_chunk().unwrap().clone();
    forged.seq = u64::MAX;
    let r = core.offer(forged.clone(), Some(0)).unwrap_err();
    assert_eq!(r.reason, RejectReason::OutOfWindow, "{r}");
    assert_eq!(core.runs_held(), 0);
    // The run exists now (seq 1 onwards: seq 0 went into `forged`, so
    // seq 0 is one skipped seq); the same replay is refused again.
    let real = ws[0].collect_chunk().unwrap().clone();
    core.offer(real, Some(0)).unwrap();
    let r = core.offer(forged.clone(), Some(0)).unwrap_err();
    assert_eq!(r.reason, RejectReason::OutOfWindow, "{r}");
    // Just inside and just outside the window.
    let window = core.config().seq_window;
    let mut jump = forged.clone();
    jump.seq = 2 + window;
    assert_eq!(
        core.offer(jump, Some(0)).unwrap_err().reason,
        RejectReason::OutOfWindow
    );
    // A heartbeat claiming 2^64 - 1 chunks sent is refused too.
    assert!(
        core.heartbeat(&heartbeat(0, 100, u64::MAX, false), Some(0))
            .is_err()
    );
    let acc = core.accounting();
    acc.check_consistent().unwrap();
    assert_eq!(acc.lost, 1, "seq 0 of the real run, not 2^64");
    assert_eq!(acc.reasons.out_of_window, 3);
    assert_eq!(acc.control.out_of_window, 1);
    assert_eq!(acc.sent, 0);
    // The real run goes on; its goodbye counts 3 chunks sent (seqs
    // 0..=2), seq 0 never arrived: one unaccounted, and the identity says so.
    let next = ws[0].collect_chunk().unwrap().clone();
    core.offer(next, Some(0)).unwrap();
    core.heartbeat(&heartbeat(0, 100, 3, true), Some(0))
        .unwrap();
    let acc = core.accounting();
    assert_eq!((acc.sent, acc.unaccounted, acc.unannounced), (3, 1, 0));
    let e = acc.check().unwrap_err();
    assert!(
        e.contains("1 chunks") && e.contains("1 of them skipped"),
        "{e}"
    );
    train_round(&mut core, &mut ws);
}

#[test]
fn a_hundred_thousand_fake_runs_stay_bounded_while_real_actors_train() {
    let cfg = LearnerServiceConfig {
        max_actors: 64,
        max_runs_per_actor: 4,
        run_idle_s: 10.0,
        ..config()
    };
    let mut core = LearnerCore::new(cfg, 1).unwrap();
    let mut ws = workers(&core);
    train_round(&mut core, &mut ws);
    let held = core.runs_held();
    assert_eq!(held, 2);
    const FAKES: u64 = 100_000;
    // Heartbeats only: each of a distinct (actor id, run id), each from
    // the key of the actor id it claims; between every 10,000 the real
    // actors train a round.
    let (_, live, ()) = allocated_by(|| {
        for i in 0..FAKES {
            let a = 1000 + (i % 50_000) as u32;
            assert!(core.heartbeat(&heartbeat(a, i, 1, false), Some(a)).is_err());
            if i % 10_000 == 0 {
                train_round(&mut core, &mut ws);
            }
        }
    });
    println!(
        "{FAKES} fake heartbeats: live heap {live:+} bytes, {} runs held",
        core.runs_held()
    );
    assert_eq!(core.runs_held(), held, "a heartbeat creates nothing");
    assert_eq!(core.counters().control.unknown_run, FAKES);
    // Heartbeats of fake runs allocate nothing that stays; the real
    // actors' rounds allocate and free their batches. Live growth is the
    // returns window and partial episodes at most, far below 100,000 runs.
    assert!(live < 256 << 10, "live heap grew by {live} bytes");
    // Hellos, each of a new (actor id, run id): bounded by max_actors ×
    // max_runs_per_actor.
    let (_, live, ()) = allocated_by(|| {
        for i in 0..FAKES {
            let a = 1000 + (i % 512) as u32;
            let h = Hello {
                actor_id: a,
                run_id: i,
                envs: 4,
                threads: 1,
                task: "cartpole".into(),
                task_hash: core.spec().hash(),
                hostname: "x".repeat(200),
                software: String::new(),
            };
            let _ = core.hello(&h, Some(a));
            if i % 10_000 == 0 {
                train_round(&mut core, &mut ws);
            }
        }
    });
    println!(
        "{FAKES} fake hellos: live heap {live:+} bytes, {} actor ids and {} runs held",
        core.actors_held(),
        core.runs_held()
    );
    let bound = 64 * 4;
    assert!(core.actors_held() <= 64, "{} actor ids", core.actors_held());
    assert!(core.runs_held() <= bound, "{} runs", core.runs_held());
    let c = &core.counters().control;
    assert_eq!(c.hellos + c.table_full, FAKES);
    assert!(c.table_full > 0 && c.hellos > 0);
    // A held run costs a few hundred bytes; 100,000 held would be >= 20 MB.
    assert!(
        live < 2 << 20,
        "live heap grew by {live} bytes for {} runs",
        core.runs_held()
    );
    let acc = core.accounting();
    acc.check_consistent().unwrap();
    assert!(acc.retired.runs > 0, "superseded fakes were let go");
    // Their lines wait for the service's runs.jsonl, at most RETIRED_LINES.
    let lines = core.take_retired();
    assert_eq!(
        lines.len() as u64,
        acc.retired.runs.min(RETIRED_LINES as u64)
    );
    assert!(core.take_retired().is_empty());
    // The fakes go quiet; the real actors keep talking and training: once
    // run_idle_s has passed, only the real runs are held.
    for s in 1..=12 {
        core.set_clock(s as f64);
        train_round(&mut core, &mut ws);
    }
    assert_eq!(
        core.runs_held(),
        2,
        "{:?}",
        core.runs().iter().map(|r| r.actor_id).collect::<Vec<_>>()
    );
    let updates = core.counters().updates;
    assert!(updates >= 1 + 10 + 10 + 12, "{updates} updates");
    for w in &ws {
        let r = core.run(w.actor_id, w.run_id).unwrap();
        assert_eq!(r.applied, w.next_seq, "every real chunk applied");
    }
    core.accounting().check().unwrap();
}

/// A chunk message of the right kind, `steps`, widths of `obs_dim`, one
/// env, all zeros (so valid under the generic limits), as one buffer.
fn zero_chunk_message(steps: u32, obs_dim: u32) -> Vec<u8> {
    let small = TrajectoryChunk {
        steps,
        env_ids: vec![0],
        obs_dim: 1,
        action_dim: 1,
        dist_dim: 2,
        obs: vec![0.0; steps as usize],
        actions: vec![0.0; steps as usize],
        dist: vec![0.0; 2 * steps as usize],
        log_probs: vec![0.0; steps as usize],
        values: vec![0.0; steps as usize],
        rewards: vec![0.0; steps as usize],
        truncation_values: vec![0.0; steps as usize],
        terminated: vec![false; steps as usize],
        truncated: vec![false; steps as usize],
        last_values: vec![0.0],
        ..TrajectoryChunk::default()
    };
    let head = small.encode_to_vec()[..80].to_vec();
    let header = ChunkHeader {
        steps,
        num_envs: 1,
        obs_dim,
        action_dim: 1,
        dist_dim: 2,
        ..ChunkHeader::default()
    };
    let body = chunk_body_len(&header).unwrap();
    let mut b = vec![0u8; 16 + body as usize];
    b[..80].copy_from_slice(&head);
    b[8..16].copy_from_slice(&body.to_le_bytes());
    b[52..56].copy_from_slice(&obs_dim.to_le_bytes());
    b
}

#[test]
fn a_wrong_shape_chunk_sized_to_the_generic_limit_is_refused_before_allocation() {
    let core = LearnerCore::new(config(), 1).unwrap();
    let limits = core.decode_limits();
    // CartPole's T = 128, one env, but 500,000 floats per observation:
    // 244 MiB, under the generic 256 MiB limit.
    let big = zero_chunk_message(128, 500_000);
    assert!(
        big.len() > 240 << 20 && big.len() < 256 << 20,
        "{}",
        big.len()
    );
    assert_eq!(big.as_ptr() as usize % 4, 0);
    let view = view_chunk(&big).expect("valid under the generic limits");
    assert_eq!(view.obs.len(), 128 * 500_000);
    let (bytes, _, r) = allocated_by(|| decode_with(&big, &limits));
    let e = r.unwrap_err();
    assert!(
        matches!(e.kind, DecodeErrorKind::AbsurdLength { .. }) && e.field == "header.body_len",
        "{e}"
    );
    assert_eq!(bytes, 0, "refused before allocating");
    assert!(limits.max_message_bytes < 8 << 20, "{limits:?}");
    // The limits still take what this learner takes: a real chunk, and the
    // largest one (max_chunk_envs envs, an episode ending on every step).
    let mut ws = workers(&core);
    let real = ws[0].collect_chunk().unwrap().clone();
    decode_with(&real.encode_to_vec(), &limits).unwrap();
    let (t, n) = (128, core.config().max_chunk_envs as usize);
    let s = t * n;
    let largest = TrajectoryChunk {
        steps: t as u32,
        env_ids: (0..n as u32).collect(),
        obs_dim: 4,
        action_dim: 1,
        dist_dim: 2,
        obs: vec![0.0; 4 * s],
        actions: vec![0.0; s],
        dist: vec![0.0; 2 * s],
        log_probs: vec![0.0; s],
        values: vec![0.0; s],
        rewards: vec![0.0; s],
        truncation_values: vec![0.0; s],
        terminated: vec![true; s],
        truncated: vec![false; s],
        last_values: vec![0.0; n],
        episodes: vec![(1.0, 1); s],
        ..TrajectoryChunk::default()
    };
    decode_with(&largest.encode_to_vec(), &limits).unwrap();
    // One env more is refused.
    let mut over = zero_chunk_message(128, 4);
    over[48..52].copy_from_slice(&(n as u32 + 1).to_le_bytes());
    let e = decode_with(&over, &limits).unwrap_err();
    assert_eq!(e.field, "chunk_header.num_envs", "{e}");
}

/// Real chunks whose `episodes` claim CartPole's maximum (500 over 500
/// steps) every time.
fn forge(mut c: TrajectoryChunk) -> TrajectoryChunk {
    let n = c.episodes.len().max(1);
    c.episodes = vec![(500.0, 500); n];
    c
}

#[test]
fn forged_episode_returns_do_not_move_the_reported_returns() {
    let mut core = LearnerCore::new(config(), 1).unwrap();
    let mut ws = workers(&core);
    for _ in 0..4 {
        let snap = core.snapshot();
        for w in ws.iter_mut() {
            w.set_policy(&snap).unwrap();
            let c = forge(w.collect_chunk().unwrap().clone());
            let from = Some(c.actor_id);
            core.offer(c, from).unwrap();
        }
        core.update().unwrap();
    }
    let e = &core.counters().episodes;
    assert!(core.recent_episodes() == 100 && e.verified >= 100, "{e:?}");
    assert_eq!(
        e.mismatched_chunks, 8,
        "every forged chunk is noticed: {e:?}"
    );
    let (mean, len) = core.recent_means();
    // An untrained CartPole policy: episodes of a few dozen steps, one
    // reward per step (return == length).
    assert!(
        mean < 100.0 && (mean - len).abs() < 1e-9,
        "mean return {mean}, length {len}"
    );
}

fn send(p: &mut Box<dyn Publisher>, msg: &dyn Encode) {
    p.publish(msg.encoded_len(), &mut |b| msg.encode_into(b))
        .unwrap();
}

#[test]
fn forged_episode_returns_do_not_trip_target_return() {
    let wait = Duration::from_secs(60);
    let dir = tempfile::tempdir().unwrap();
    let config = LearnerServiceConfig {
        target_return: Some(400.0),
        max_updates: 4,
        run_dir: dir.path().to_path_buf(),
        drain_s: 0.0,
        eval_episodes: 10,
        ..config()
    };
    let t: Arc<dyn Transport> = Arc::new(InProcTransport::new(InProcConfig::default()).unwrap());
    let (handle, _shutdown, board) = support::spawn::start_learner(config.clone(), &t, wait);
    let core = LearnerCore::new(config, 1).unwrap();
    let mut ws = workers(&core);
    let mut pubs: Vec<_> = ws
        .iter()
        .map(|w| t.publisher(Channel::Trajectory, Some(w.actor_id)).unwrap())
        .collect();
    let mut policy = t.subscriber(Channel::Policy).unwrap();
    for v in 0..4 {
        // The newest snapshot (at least v), so no chunk is stale.
        let deadline = std::time::Instant::now() + wait;
        let mut snap: Option<PolicySnapshot> = None;
        while snap.as_ref().is_none_or(|s| s.version < v) {
            assert!(std::time::Instant::now() < deadline, "no snapshot v{v}");
            policy
                .recv(Duration::from_millis(200), &mut |r| {
                    if let Ok(Message::Policy(p)) = decode(r.bytes) {
                        snap = Some(p);
                    }
                })
                .unwrap();
        }
        let snap = snap.unwrap();
        for (w, p) in ws.iter_mut().zip(&mut pubs) {
            w.set_policy(&snap).unwrap();
            send(p, &forge(w.collect_chunk().unwrap().clone()));
        }
        board
            .wait_until(wait, |s| s.policy_version > v)
            .expect("an update");
    }
    let r = handle.join().unwrap();
    assert_eq!(
        r.stop,
        StopReason::MaxUpdates,
        "mean return {}",
        r.mean_return
    );
    assert!(r.mean_return < 100.0, "{}", r.mean_return);
    let e = &r.accounting.episodes;
    assert!(e.verified >= 100 && e.mismatched_chunks == 8, "{e:?}");
    // What the forged claims would have made the window's mean.
    assert!(e.claimed > 0);
    let eval = r.final_eval.expect("eval_episodes = 10");
    assert!(eval.mean_return < 400.0, "{eval:?}");
}
