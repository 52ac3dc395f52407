//! The learner service and actor services in one process over the
//! in-process transport: CartPole trained end to end, every chunk
//! accounted, and an actor restart dropping its previous run's data.

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use striker_actor::{ActorConfig, ActorReport};
use striker_learner::service::{
    LearnerReport, LearnerServiceConfig, Phase, StopReason, task_preset,
};
use striker_proto::Shutdown;
use striker_proto::transport::{InProcConfig, InProcTransport, Transport};

#[path = "../../learner/tests/support/spawn.rs"]
mod spawn;
use spawn::start_learner;

/// Generous bounds on waits; they only end a broken run, they never pace one.
const START: Duration = Duration::from_secs(60);
const TRAIN: Duration = Duration::from_secs(600);

fn transport() -> Arc<dyn Transport> {
    Arc::new(InProcTransport::new(InProcConfig::default()).unwrap())
}

fn start_actor(
    config: ActorConfig,
    t: &Arc<dyn Transport>,
    shutdown: &Shutdown,
) -> JoinHandle<ActorReport> {
    let (t, s) = (t.clone(), shutdown.clone());
    std::thread::spawn(move || striker_actor::run(config, t, &s).unwrap())
}

fn actor(actor_id: u32, envs: usize) -> ActorConfig {
    ActorConfig {
        actor_id,
        envs,
        task: "cartpole".into(),
        seed: 1,
        heartbeat_ms: 200,
        ..ActorConfig::default()
    }
}

/// Runs the learner and `actors` until the learner stops training (or
/// `TRAIN` passes), then stops the actors; `stopped` is false on a timeout.
fn train_until_stopped(
    config: LearnerServiceConfig,
    actors: Vec<ActorConfig>,
) -> (bool, Vec<ActorReport>, LearnerReport) {
    let t = transport();
    let (learner, learner_stop, board) = start_learner(config, &t, START);
    let actors_stop = Shutdown::new();
    let handles: Vec<_> = actors
        .into_iter()
        .map(|a| start_actor(a, &t, &actors_stop))
        .collect();
    let done = board.wait_until(TRAIN, |s| matches!(s.phase, Phase::Draining | Phase::Done));
    actors_stop.trigger();
    if done.is_none() {
        learner_stop.trigger();
    }
    let reports = handles.into_iter().map(|h| h.join().unwrap()).collect();
    (done.is_some(), reports, learner.join().unwrap())
}

#[test]
fn distributed_cartpole_inproc() {
    let dir = tempfile::tempdir().unwrap();
    let config = LearnerServiceConfig {
        ppo: task_preset("cartpole").unwrap(),
        task: "cartpole".into(),
        target_return: Some(475.0),
        max_updates: 600,
        checkpoint_every: 20,
        seed: 1,
        run_dir: dir.path().to_path_buf(),
        drain_s: 30.0,
        ..LearnerServiceConfig::default()
    };
    let per_actor = config.ppo.num_envs / 2;
    let start = Instant::now();
    let (done, reports, r) =
        train_until_stopped(config, (0..2).map(|a| actor(a, per_actor)).collect());
    let wall = start.elapsed().as_secs_f64();
    let acc = &r.accounting;
    println!(
        "CartPole over 2 in-process actors × {per_actor} envs: stop {:?} after {} updates, {} env steps (applied), {:.1} s; mean return {:.1}",
        r.stop, r.updates, r.env_steps, wall, r.mean_return
    );
    println!(
        "lag min/mean/max {}/{:.2}/{}; sent {} = applied {} + pending {} + rejected {} + unaccounted {}; reasons {:?}",
        r.lag.min,
        r.lag.mean,
        r.lag.max,
        acc.sent,
        acc.applied,
        acc.pending,
        acc.rejected,
        acc.unaccounted,
        acc.reasons
    );
    for a in &reports {
        println!(
            "actor {}: {} chunks, {} env steps, {} backpressure retries, {} reconnects",
            a.actor_id, a.chunks_sent, a.env_steps, a.backpressure_retries, a.reconnects
        );
    }
    assert!(done, "the learner did not stop in time");
    assert_eq!(r.stop, StopReason::TargetReturn, "{:?}", r.curve.last());
    assert!(r.mean_return >= 475.0);
    // The learner's own deterministic evaluation, not only the verified
    // training returns: at least CartPole's "solved" line (an untrained
    // policy lasts ~20 steps).
    let eval = r.final_eval.as_ref().expect("eval_episodes = 100");
    assert!(eval.mean_return >= 195.0, "{eval:?}");
    assert_eq!(acc.episodes.mismatched_chunks, 0, "{:?}", acc.episodes);
    acc.check().unwrap();
    assert!(r.drained, "every actor said goodbye and all chunks arrived");
    assert_eq!((acc.unaccounted, acc.unannounced), (0, 0));
    for a in &reports {
        assert!(a.said_goodbye);
        let line = acc.runs.iter().find(|l| l.run_id == a.run_id).unwrap();
        assert_eq!(line.sent, a.chunks_sent, "actor {}", a.actor_id);
    }
    assert_eq!(acc.sent, acc.applied + acc.pending + acc.rejected);
    assert!(r.checkpoints >= 1);
    assert!(dir.path().join("checkpoints/latest.safetensors").exists());
    let lines = std::fs::read_to_string(dir.path().join("updates.jsonl")).unwrap();
    assert_eq!(lines.lines().count() as u64, r.updates);
}

#[test]
fn a_restarted_actor_supersedes_its_previous_run() {
    let dir = tempfile::tempdir().unwrap();
    let config = LearnerServiceConfig {
        max_updates: 1,
        run_dir: dir.path().to_path_buf(),
        drain_s: 10.0,
        ..LearnerServiceConfig::default()
    };
    let t = transport();
    let (learner, learner_stop, board) = start_learner(config, &t, START);
    let never = Shutdown::new();
    // Run 1 of actor 0: one chunk of 4 envs, half a batch: it waits.
    let first = start_actor(
        ActorConfig {
            max_chunks: 1,
            ..actor(0, 4)
        },
        &t,
        &never,
    )
    .join()
    .unwrap();
    board
        .wait_until(START, |s| s.counters.received == 1)
        .expect("the first run's chunk arrived");
    // Run 2 (a restart: new run id): its data supersedes run 1's.
    let second = start_actor(
        ActorConfig {
            max_chunks: 2,
            ..actor(0, 4)
        },
        &t,
        &never,
    )
    .join()
    .unwrap();
    assert_ne!(first.run_id, second.run_id);
    let r = learner.join().unwrap();
    learner_stop.trigger();
    let acc = &r.accounting;
    acc.check().unwrap();
    assert_eq!(r.stop, StopReason::MaxUpdates);
    assert_eq!(acc.reasons.stale_run, 1, "{acc:?}");
    let old = acc.runs.iter().find(|l| l.run_id == first.run_id).unwrap();
    assert!(old.superseded && old.applied == 0 && old.rejected == 1);
    let new = acc.runs.iter().find(|l| l.run_id == second.run_id).unwrap();
    assert_eq!((new.sent, new.applied), (2, 2));
}

/// The arena task through the services: two actors step G1 tracker envs
/// (rapier) and the learner applies their chunks in PPO updates of the
/// tracker's 207-d observations and 29-d actions.
#[test]
fn tracker_on_the_arena_through_the_services() {
    let dir = tempfile::tempdir().unwrap();
    let config = LearnerServiceConfig {
        ppo: striker_learner::ppo::PpoConfig {
            num_envs: 4,
            steps_per_env: 8,
            minibatches: 2,
            epochs: 1,
            actor_hidden: vec![64],
            critic_hidden: vec![64],
            ..task_preset("tracker").unwrap()
        },
        task: "tracker".into(),
        max_updates: 2,
        eval_episodes: 0,
        run_dir: dir.path().to_path_buf(),
        drain_s: 30.0,
        ..LearnerServiceConfig::default()
    };
    let actors = (0..2)
        .map(|a| ActorConfig {
            task: "tracker".into(),
            ..actor(a, 2)
        })
        .collect();
    let (done, reports, r) = train_until_stopped(config, actors);
    assert!(done, "the learner did not stop in time");
    assert_eq!(r.stop, StopReason::MaxUpdates);
    assert_eq!((r.updates, r.version), (2, 2));
    // Two updates of 4 envs × 8 steps, from both actors.
    assert_eq!(r.env_steps, 2 * 4 * 8);
    let acc = &r.accounting;
    acc.check().unwrap();
    assert!(acc.applied >= 4, "{acc:?}");
    assert_eq!(
        acc.sent + acc.unannounced,
        acc.applied + acc.rejected + acc.unaccounted
    );
    for a in &reports {
        assert!(a.chunks_sent >= 1, "actor {} sent nothing", a.actor_id);
    }
    for u in &r.curve {
        assert!(u.log.policy_loss.is_finite() && u.log.value_loss.is_finite());
    }
}

/// An actor that insists on another task (or another spec of the same
/// task) than the learner publishes refuses to train and says why; one
/// without a task of its own builds the learner's and trains.
#[test]
fn an_actor_insisting_on_another_task_spec_refuses_to_train() {
    let dir = tempfile::tempdir().unwrap();
    let config = LearnerServiceConfig {
        ppo: task_preset("cartpole").unwrap(),
        task: "cartpole".into(),
        max_updates: 1,
        eval_episodes: 0,
        run_dir: dir.path().to_path_buf(),
        ..LearnerServiceConfig::default()
    };
    let t = transport();
    let (learner, learner_stop, _board) = start_learner(config, &t, START);
    for task in ["pendulum", "duel"] {
        let c = ActorConfig {
            task: task.into(),
            ..actor(0, 2)
        };
        let err = striker_actor::run(c, t.clone(), &Shutdown::new()).unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, striker_actor::ActorError::TaskMismatch { .. })
                && msg.contains("`cartpole`")
                && msg.contains(&format!("`{task}`")),
            "{msg}"
        );
    }
    learner_stop.trigger();
    learner.join().unwrap();
}
