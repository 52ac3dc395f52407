//! Any sequence of hello, heartbeat, chunk, malformed, clock and stop
//! messages, with arbitrary actor ids, run ids, seqs (u64::MAX included),
//! counts, versions, shapes, rewards, done flags and claimed episodes, fed
//! to a [`LearnerCore`] as the service does (an update whenever a batch is
//! ready). After every message the oracle checks: no panic (the build has
//! debug assertions: any overflow panics), the accounting's bookkeeping
//! identities, the counts of messages taken and refused, and the bounds:
//! actor ids ≤ `max_actors`, runs per actor ≤ `max_runs_per_actor`,
//! pending chunks below one batch, the returns window ≤ 100 and finite,
//! `lost` below `seq_window` per chunk.
#![no_main]

use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;
use std::collections::HashMap;
use striker_learner::ppo::PpoConfig;
use striker_learner::service::{LearnerCore, LearnerServiceConfig, task_preset};
use striker_proto::{Heartbeat, Hello, TrajectoryChunk};

/// Small bounds, so that a short input reaches them.
fn config() -> LearnerServiceConfig {
    LearnerServiceConfig {
        ppo: PpoConfig {
            num_envs: 2,
            steps_per_env: STEPS,
            minibatches: 1,
            epochs: 1,
            actor_hidden: vec![8],
            critic_hidden: vec![8],
            ..task_preset("cartpole").unwrap()
        },
        task: "cartpole".into(),
        max_policy_lag: 1,
        seq_window: WINDOW,
        max_runs_per_actor: RUNS_PER_ACTOR,
        max_actors: ACTORS,
        run_idle_s: 5.0,
        max_chunk_envs: 3,
        eval_episodes: 0,
        ..LearnerServiceConfig::default()
    }
}
const STEPS: usize = 4;
const WINDOW: u64 = 16;
const RUNS_PER_ACTOR: usize = 2;
const ACTORS: usize = 4;

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Actor {
    /// 0..6: more than `ACTORS`, and collisions.
    Small(u8),
    Raw(u32),
}
impl Actor {
    fn id(self) -> u32 {
        match self {
            Actor::Small(a) => (a % 6) as u32,
            Actor::Raw(a) => a,
        }
    }
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Run {
    Small(u8),
    Raw(u64),
}
impl Run {
    fn id(self) -> u64 {
        match self {
            Run::Small(r) => (r % 4) as u64,
            Run::Raw(r) => r,
        }
    }
}

/// A seq or a count, relative to the run's next expected seq.
#[derive(Arbitrary, Debug, Clone, Copy)]
enum Seq {
    Next,
    Ahead(u8),
    Behind(u8),
    Max,
    Raw(u64),
}
impl Seq {
    fn value(self, next: u64) -> u64 {
        match self {
            Seq::Next => next,
            Seq::Ahead(k) => next.saturating_add(k as u64),
            Seq::Behind(k) => next.saturating_sub(k as u64),
            Seq::Max => u64::MAX,
            Seq::Raw(v) => v,
        }
    }
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Version {
    Current,
    Behind(u8),
    Raw(u64),
}

#[derive(Arbitrary, Debug)]
struct ChunkOp {
    actor: Actor,
    run: Run,
    seq: Seq,
    version: Version,
    /// 1..=4 envs (4 is beyond `max_chunk_envs`).
    envs: u8,
    env_base: u8,
    duplicate_env: bool,
    wrong_steps: bool,
    nan: bool,
    bad_action: bool,
    rewards: [i8; 4],
    terminated: u16,
    truncated: u16,
    /// Claimed episode returns (forged or not).
    claims: Vec<(i16, u8)>,
    /// The transport vouches for another actor id.
    forged: bool,
}

#[derive(Arbitrary, Debug)]
enum Op {
    Hello {
        actor: Actor,
        run: Run,
        wrong_task: bool,
        forged: bool,
    },
    Heartbeat {
        actor: Actor,
        run: Run,
        sent: Seq,
        last: bool,
        forged: bool,
    },
    Chunk(ChunkOp),
    Malformed,
    /// Advance the clock by this many tenths of a second.
    Clock(u8),
    /// The service stops: waiting chunks become `unused`.
    Stop,
}

fn chunk(core: &LearnerCore, op: &ChunkOp) -> TrajectoryChunk {
    let (actor_id, run_id) = (op.actor.id(), op.run.id());
    let next = core.run(actor_id, run_id).map_or(0, |r| r.next_seq);
    let n = (op.envs % 4) as usize + 1;
    let t = if op.wrong_steps { STEPS + 1 } else { STEPS };
    let s = t * n;
    let mut env_ids: Vec<u32> = (0..n as u32).map(|e| op.env_base as u32 + e).collect();
    if op.duplicate_env && n > 1 {
        env_ids[1] = env_ids[0];
    }
    let v = core.version();
    let policy_version = match op.version {
        Version::Current => v,
        Version::Behind(k) => v.saturating_sub(k as u64),
        Version::Raw(x) => x,
    };
    let mut rewards: Vec<f32> = (0..s).map(|i| op.rewards[i % 4] as f32 / 16.0).collect();
    if op.nan {
        rewards[0] = f32::NAN;
    }
    let mut actions: Vec<f32> = (0..s).map(|i| (i % 2) as f32).collect();
    if op.bad_action {
        actions[0] = 2.0;
    }
    TrajectoryChunk {
        actor_id,
        run_id,
        seq: op.seq.value(next),
        policy_version,
        steps: t as u32,
        env_ids,
        obs_dim: 4,
        action_dim: 1,
        dist_dim: 2,
        obs: (0..s * 4).map(|i| ((i % 7) as f32 - 3.0) / 10.0).collect(),
        actions,
        dist: vec![0.0; s * 2],
        log_std: vec![],
        log_probs: vec![-std::f32::consts::LN_2; s],
        values: vec![0.0; s],
        rewards,
        truncation_values: vec![0.0; s],
        extras_dim: 0,
        extras: vec![],
        terminated: (0..s).map(|i| op.terminated >> (i % 16) & 1 == 1).collect(),
        truncated: (0..s).map(|i| op.truncated >> (i % 16) & 1 == 1).collect(),
        last_values: vec![0.0; n],
        episodes: op
            .claims
            .iter()
            .take(s)
            .map(|&(r, l)| (r as f32, l as u32))
            .collect(),
    }
}

/// The actor id the transport vouches for.
fn from(actor: u32, forged: bool) -> Option<u32> {
    Some(if forged { actor.wrapping_add(1) } else { actor })
}

fn check(core: &LearnerCore, chunks: u64, control: u64, step: usize) {
    let acc = core.accounting();
    if let Err(e) = acc.check_consistent() {
        panic!("after message {step}: {e}\n{acc:#?}");
    }
    assert_eq!(acc.received, chunks, "chunk messages counted");
    let c = &acc.control;
    assert_eq!(
        c.hellos + c.heartbeats + c.refused(),
        control,
        "control messages counted"
    );
    assert!(
        core.actors_held() <= ACTORS,
        "{} actor ids held",
        core.actors_held()
    );
    let mut per_actor: HashMap<u32, usize> = HashMap::new();
    for r in core.runs() {
        *per_actor.entry(r.actor_id).or_default() += 1;
        assert!(r.next_seq >= r.lost);
        assert!(
            r.partials.len() <= 3,
            "partials of {} envs",
            r.partials.len()
        );
    }
    assert!(
        per_actor.values().all(|&n| n <= RUNS_PER_ACTOR),
        "{per_actor:?}"
    );
    assert_eq!(core.runs_held(), per_actor.values().sum::<usize>());
    assert!(
        core.pending_chunks() < core.config().ppo.num_envs,
        "{} pending",
        core.pending_chunks()
    );
    assert!(acc.lost < chunks.max(1) * WINDOW, "lost {}", acc.lost);
    assert!(core.recent_episodes() <= 100);
    let (mean, len) = core.recent_means();
    assert_eq!(
        mean.is_nan(),
        core.recent_episodes() == 0,
        "mean return {mean}"
    );
    assert!(core.recent_episodes() == 0 || (mean.is_finite() && len >= 1.0));
}

fuzz_target!(|ops: Vec<Op>| {
    let mut core = LearnerCore::new(config(), 1).expect("a valid config");
    let (mut chunks, mut control, mut clock) = (0u64, 0u64, 0.0f64);
    for (step, op) in ops.iter().enumerate() {
        match op {
            Op::Hello {
                actor,
                run,
                wrong_task,
                forged,
            } => {
                control += 1;
                let h = Hello {
                    actor_id: actor.id(),
                    run_id: run.id(),
                    envs: 2,
                    threads: 1,
                    task: if *wrong_task { "pendulum" } else { "cartpole" }.into(),
                    task_hash: if *wrong_task { 0 } else { core.spec().hash() },
                    hostname: "fuzz".into(),
                    software: "0".into(),
                };
                let _ = core.hello(&h, from(h.actor_id, *forged));
            }
            Op::Heartbeat {
                actor,
                run,
                sent,
                last,
                forged,
            } => {
                control += 1;
                let (actor_id, run_id) = (actor.id(), run.id());
                let next = core.run(actor_id, run_id).map_or(0, |r| r.next_seq);
                let hb = Heartbeat {
                    actor_id,
                    run_id,
                    chunks_sent: sent.value(next),
                    env_steps: u64::MAX,
                    policy_version: u64::MAX,
                    steps_per_s: 1.0,
                    rss_bytes: u64::MAX,
                    last: *last,
                };
                let _ = core.heartbeat(&hb, from(actor_id, *forged));
            }
            Op::Chunk(c) => {
                chunks += 1;
                let ch = chunk(&core, c);
                let vouched = from(ch.actor_id, c.forged);
                if let Ok(a) = core.offer(ch, vouched)
                    && a.ready
                {
                    core.update()
                        .expect("an update over checked chunks")
                        .expect("ready");
                }
            }
            Op::Malformed => {
                chunks += 1;
                core.count_malformed();
            }
            Op::Clock(d) => {
                clock += *d as f64 / 10.0;
                core.set_clock(clock);
            }
            Op::Stop => {
                core.reject_unused();
                assert_eq!(core.pending_chunks(), 0);
            }
        }
        check(&core, chunks, control, step);
    }
});
