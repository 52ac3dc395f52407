//! The learner core on structs: batches from in-process actors, every
//! reject reason counted, the accounting identities, and checkpoint /
//! resume continuing bit-identically.

use striker_actor::RolloutWorker;
use striker_learner::service::{LearnerCore, LearnerServiceConfig, RejectReason, task_preset};
use striker_nn::Checkpoint;
use striker_proto::{Heartbeat, Hello, PolicySnapshot, TrajectoryChunk};

fn config(task: &str, max_policy_lag: u64) -> LearnerServiceConfig {
    LearnerServiceConfig {
        ppo: task_preset(task).unwrap(),
        task: task.into(),
        max_policy_lag,
        seed: 11,
        ..LearnerServiceConfig::default()
    }
}

/// Two actors of `ppo.num_envs / 2` envs each, given the core's snapshot.
fn workers(core: &LearnerCore, task: &str) -> Vec<RolloutWorker> {
    let n = core.config().ppo.num_envs / 2;
    (0..2)
        .map(|a| {
            let mut w = RolloutWorker::new(core.envs(), task, a, 100 + a as u64, n, 1, 5);
            w.set_policy(&core.snapshot()).unwrap();
            w
        })
        .collect()
}

fn all_bits(core: &LearnerCore) -> Vec<u32> {
    let ac = core.trainer().actor_critic().expect("a PPO learner");
    let mut v: Vec<u32> = ac
        .policy
        .actor
        .params()
        .values()
        .iter()
        .chain(ac.policy.critic.params().values())
        .map(|x| x.to_bits())
        .collect();
    v.extend(
        ac.actor_opt
            .m()
            .iter()
            .chain(ac.critic_opt.v())
            .map(|x| x.to_bits()),
    );
    if let Some(n) = &ac.policy.obs_norm {
        v.extend(n.mean().iter().chain(n.var()).map(|x| x.to_bits()));
    }
    v
}

#[test]
fn two_actors_fill_a_batch_and_the_update_publishes_version_1() {
    for task in ["cartpole", "pendulum"] {
        let mut core = LearnerCore::new(config(task, 2), 7).unwrap();
        let mut ws = workers(&core, task);
        let a = core
            .offer(ws[0].collect_chunk().unwrap().clone(), Some(0))
            .unwrap();
        assert!(!a.ready, "{task}: one actor's half is not a batch");
        assert!(core.update().unwrap().is_none());
        let b = core
            .offer(ws[1].collect_chunk().unwrap().clone(), Some(1))
            .unwrap();
        assert!(b.ready);
        let r = core.update().unwrap().unwrap();
        assert_eq!(
            (r.version, r.chunks, r.envs),
            (1, 2, core.config().ppo.num_envs)
        );
        assert_eq!(r.samples, core.config().ppo.batch_size());
        assert_eq!((r.lag.min, r.lag.max), (0, 0));
        assert!(
            r.log.policy_loss.is_finite() && r.log.approx_kl >= 0.0,
            "{task}: {:?}",
            r.log
        );
        let snap = core.snapshot();
        assert_eq!(snap.version, 1);
        assert_eq!(snap.learner_run_id, 7);
        // Actor 0 moves to v1, actor 1 stays on v0: a batch of two
        // versions (per-sample behaviour log-std for the Gaussian).
        ws[0].set_policy(&snap).unwrap();
        for w in &mut ws {
            core.offer(w.collect_chunk().unwrap().clone(), None)
                .unwrap();
        }
        let r = core.update().unwrap().unwrap();
        assert_eq!((r.lag.min, r.lag.max, r.lag.mean), (0, 1, 0.5), "{task}");
        // Before the actors' counts, the chunks are unannounced.
        assert_eq!(core.accounting().unannounced, 4);
        for w in &ws {
            core.heartbeat(&goodbye(w, w.next_seq), None).unwrap();
        }
        let acc = core.accounting();
        acc.check().unwrap();
        assert_eq!(
            (acc.sent, acc.applied, acc.rejected, acc.pending),
            (4, 4, 0, 0)
        );
        assert_eq!((acc.unaccounted, acc.unannounced), (0, 0));
    }
}

fn chunk(w: &mut RolloutWorker) -> TrajectoryChunk {
    w.collect_chunk().unwrap().clone()
}

/// The final heartbeat of `w`'s run, counting `sent` chunks.
fn goodbye(w: &RolloutWorker, sent: u64) -> Heartbeat {
    Heartbeat {
        actor_id: w.actor_id,
        run_id: w.run_id,
        chunks_sent: sent,
        last: true,
        ..Heartbeat::default()
    }
}

#[test]
fn every_rejected_chunk_is_counted_with_its_reason() {
    let mut core = LearnerCore::new(config("cartpole", 0), 1).unwrap();
    let mut ws = workers(&core, "cartpole");
    let reason =
        |core: &mut LearnerCore, c: TrajectoryChunk, from| core.offer(c, from).unwrap_err().reason;

    // Forged actor id (the transport says actor 1).
    let c = chunk(&mut ws[0]);
    assert_eq!(
        reason(&mut core, c.clone(), Some(1)),
        RejectReason::ActorMismatch
    );
    // The same chunk from the right key is fine; again is a duplicate.
    core.offer(c.clone(), Some(0)).unwrap();
    assert_eq!(reason(&mut core, c, Some(0)), RejectReason::Duplicate);
    // Wrong T, a NaN, a non-choice action, a version not yet published.
    let mut c = chunk(&mut ws[0]);
    c.steps -= 1;
    assert_eq!(reason(&mut core, c, None), RejectReason::WrongShape);
    let mut c = chunk(&mut ws[0]);
    c.rewards[3] = f32::NAN;
    assert_eq!(reason(&mut core, c, None), RejectReason::NonFinite);
    let mut c = chunk(&mut ws[0]);
    c.actions[0] = 7.0;
    assert_eq!(reason(&mut core, c, None), RejectReason::WrongShape);
    let mut c = chunk(&mut ws[0]);
    c.policy_version = 5;
    assert_eq!(reason(&mut core, c, None), RejectReason::FutureVersion);
    // Skip two seqs: counted lost, the chunk itself accepted.
    chunk(&mut ws[0]);
    chunk(&mut ws[0]);
    core.offer(chunk(&mut ws[0]), None).unwrap();
    assert_eq!(core.counters().lost, 2);
    // Actor 1's chunk makes 12 pending envs: the batch takes the first 8
    // (actor 0's two chunks), update to v1; with lag 0 allowed, actor 1's
    // v0 chunk left waiting is now stale.
    core.offer(chunk(&mut ws[1]), None).unwrap();
    let r = core.update().unwrap().unwrap();
    assert_eq!((r.version, r.chunks), (1, 2));
    assert_eq!(r.dropped_stale, 1);
    // A v0 chunk arriving now is stale too.
    assert_eq!(
        reason(&mut core, chunk(&mut ws[1]), None),
        RejectReason::Stale
    );
    // Malformed bytes are counted by the caller.
    core.count_malformed();

    // Actor 1 restarts: its queued chunk of the old run is dropped, later
    // old-run chunks are rejected.
    let snap = core.snapshot();
    ws[1].set_policy(&snap).unwrap();
    core.offer(chunk(&mut ws[1]), None).unwrap();
    assert_eq!(core.pending_chunks(), 1);
    let hello = Hello {
        actor_id: 1,
        run_id: 999,
        envs: 4,
        task: "pendulum".into(),
        ..Hello::default()
    };
    // Another task's hello changes nothing.
    assert!(core.hello(&hello, Some(1)).is_err());
    assert_eq!(core.pending_chunks(), 1);
    // Nor does one of this task with another spec (config, engine, version).
    let hello = Hello {
        task: "cartpole".into(),
        task_hash: core.spec().hash() ^ 1,
        ..hello
    };
    let e = core.hello(&hello, Some(1)).unwrap_err().to_string();
    assert!(e.contains(&format!("{:016x}", core.spec().hash())), "{e}");
    assert_eq!(core.pending_chunks(), 1);
    let hello = Hello {
        task_hash: core.spec().hash(),
        ..hello
    };
    // Nor does one from another actor's key.
    assert!(core.hello(&hello, Some(0)).is_err());
    core.hello(&hello, Some(1)).unwrap();
    assert_eq!(core.pending_chunks(), 0);
    assert_eq!(
        reason(&mut core, chunk(&mut ws[1]), None),
        RejectReason::StaleRun
    );
    // The old run's last heartbeat says it sent one more than arrived;
    // actor 0's says 8 (seqs 0..=7, two of them skipped).
    core.heartbeat(&goodbye(&ws[1], ws[1].next_seq + 1), None)
        .unwrap();
    core.heartbeat(&goodbye(&ws[0], 8), Some(0)).unwrap();

    let rej = &core.counters().rejected;
    for (r, n) in [
        (RejectReason::ActorMismatch, 1),
        (RejectReason::Duplicate, 1),
        (RejectReason::WrongShape, 2),
        (RejectReason::NonFinite, 1),
        (RejectReason::FutureVersion, 1),
        (RejectReason::Stale, 2),
        (RejectReason::StaleRun, 2),
        (RejectReason::Malformed, 1),
    ] {
        assert_eq!(rej.get(r), n, "{r:?}: {rej:?}");
    }
    let acc = core.accounting();
    acc.check_consistent().unwrap();
    let old_run = acc.runs.iter().find(|r| r.run_id == ws[1].run_id).unwrap();
    assert!(old_run.superseded && old_run.finished);
    assert_eq!(old_run.unaccounted, 1);
    assert_eq!((acc.received, acc.applied, acc.pending), (13, 2, 0));
    // Σ sent, by the actors' counts: actor 0 seqs 0..=7; actor 1's old run
    // 0..=3 plus one that never arrived. Charged to runs: actor 0's two
    // wrong shapes, NaN and future version; the old run's 2 stale and 2
    // stale_run.
    assert_eq!(acc.sent, 8 + 5);
    assert_eq!(acc.rejected, 4 + 4);
    // Unaccounted: actor 0's two skipped seqs and the old run's last.
    assert_eq!((acc.lost, acc.unaccounted, acc.unannounced), (2, 3, 0));
    let e = acc.check().unwrap_err();
    assert!(e.contains("3 chunks"), "{e}");
}

/// One round: both actors collect a chunk, the core takes both and
/// updates. Actors take the newest snapshot every other round (lag 0/1).
/// Returns the snapshot at the start of the round and the update report.
fn round(
    core: &mut LearnerCore,
    ws: &mut [RolloutWorker],
    k: usize,
    fed: &mut Vec<TrajectoryChunk>,
) -> (PolicySnapshot, String) {
    let snap = core.snapshot();
    if k.is_multiple_of(2) {
        for w in ws.iter_mut() {
            w.set_policy(&snap).unwrap();
        }
    }
    for w in ws.iter_mut() {
        let c = w.collect_chunk().unwrap().clone();
        fed.push(c.clone());
        core.offer(c, None).unwrap();
    }
    (snap, format!("{:?}", core.update().unwrap().unwrap()))
}

/// Checkpoint after update 4, continue to 7; a core loaded from the
/// checkpoint and fed the same chunks publishes the same snapshots,
/// reports the same updates and ends with the same bits (parameters,
/// Adam moments, normaliser), for both action spaces.
#[test]
fn resume_is_bit_identical() {
    for task in ["cartpole", "pendulum"] {
        let cfg = LearnerServiceConfig {
            ppo: striker_learner::ppo::PpoConfig {
                steps_per_env: 32,
                normalize_observations: true,
                ..task_preset(task).unwrap()
            },
            ..config(task, 2)
        };
        let mut core = LearnerCore::new(cfg.clone(), 3).unwrap();
        let mut ws = workers(&core, task);
        let mut fed = Vec::new();
        for k in 0..4 {
            round(&mut core, &mut ws, k, &mut fed);
        }
        let bytes = core.save().to_bytes().unwrap();
        let mut after = Vec::new();
        fed.clear();
        for k in 4..7 {
            after.push(round(&mut core, &mut ws, k, &mut fed));
        }
        assert!(
            after.iter().any(|(_, r)| r.contains("max: 1")),
            "lag 1 batches"
        );

        let ck = Checkpoint::from_bytes(&bytes, "mem").unwrap();
        let mut resumed = LearnerCore::load(cfg.clone(), &ck).unwrap();
        assert_eq!((resumed.version(), resumed.learner_run_id()), (4, 3));
        for (pair, (snap, report)) in fed.chunks(2).zip(&after) {
            assert_eq!(&resumed.snapshot(), snap, "{task}");
            for c in pair {
                resumed.offer(c.clone(), None).unwrap();
            }
            assert_eq!(&format!("{:?}", resumed.update().unwrap().unwrap()), report);
        }
        assert_eq!(
            all_bits(&resumed),
            all_bits(&core),
            "{task}: identical bits"
        );
        assert_eq!(resumed.snapshot(), core.snapshot());
        assert_eq!(resumed.accounting(), core.accounting());
        resumed.accounting().check().unwrap();
    }
}

/// Actor 0's live run started in front of this learner; a chunk from a
/// run never seen, arriving mid-stream (seq 3), is a straggler of an
/// older run: dropped, and the live run's queued chunk stays.
#[test]
fn a_straggler_of_an_unseen_older_run_does_not_supersede_the_live_run() {
    let mut core = LearnerCore::new(config("cartpole", 2), 1).unwrap();
    let mut ws = workers(&core, "cartpole");
    core.offer(chunk(&mut ws[0]), Some(0)).unwrap();
    let mut old = chunk(&mut ws[0]);
    (old.run_id, old.seq) = (77, 3);
    let r = core.offer(old, Some(0)).unwrap_err();
    assert_eq!(r.reason, RejectReason::StaleRun);
    assert_eq!(core.pending_chunks(), 1);
    let acc = core.accounting();
    acc.check().unwrap();
    let straggler = acc.runs.iter().find(|l| l.run_id == 77).unwrap();
    assert!(straggler.superseded);
    // Seqs 0..=2 of the straggler never arrived: lost; seq 3 rejected.
    assert_eq!(
        (straggler.next_seq, straggler.lost, straggler.rejected),
        (4, 3, 1)
    );
    // A genuine restart (seq 0) does supersede.
    let mut fresh = chunk(&mut ws[0]);
    (fresh.run_id, fresh.seq) = (78, 0);
    core.offer(fresh, Some(0)).unwrap();
    assert_eq!(core.counters().rejected.stale_run, 2);
}
