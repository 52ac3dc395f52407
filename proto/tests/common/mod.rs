//! Sample messages shared by the codec tests and the fuzz seed writer:
//! odd sizes everywhere, so every array and string needs padding.

#![allow(dead_code)]

use striker_proto::{Heartbeat, Hello, PolicySnapshot, TensorEntry, TrajectoryChunk};

/// `n` distinct finite floats, negative zero and subnormals included.
pub fn floats(n: usize, seed: f32) -> Vec<f32> {
    (0..n)
        .map(|i| match i % 7 {
            0 => -0.0,
            1 => f32::MIN_POSITIVE / 4.0,
            _ => seed + i as f32 * 0.37 - 2.0,
        })
        .collect()
}

/// A Gaussian-policy chunk: T = 3, N = 3, obs 5, actions 2, two episodes.
pub fn chunk() -> TrajectoryChunk {
    chunk_of(3, &[7, 11, 13], 5, 2, 2)
}

/// A categorical chunk (one action index, four logits, no log-std).
pub fn categorical_chunk() -> TrajectoryChunk {
    let mut c = chunk_of(2, &[0], 4, 1, 4);
    c.log_std.clear();
    c.episodes.clear();
    c
}

pub fn chunk_of(
    steps: u32,
    env_ids: &[u32],
    obs_dim: u32,
    action_dim: u32,
    dist_dim: u32,
) -> TrajectoryChunk {
    let s = steps as usize * env_ids.len();
    TrajectoryChunk {
        actor_id: 42,
        run_id: 0xDEAD_BEEF_0123_4567,
        seq: 9,
        policy_version: 17,
        steps,
        env_ids: env_ids.to_vec(),
        obs_dim,
        action_dim,
        dist_dim,
        obs: floats(s * obs_dim as usize, 0.5),
        actions: floats(s * action_dim as usize, 1.5),
        dist: floats(s * dist_dim as usize, 2.5),
        log_std: floats(action_dim as usize, -1.0),
        log_probs: floats(s, -3.0),
        values: floats(s, 4.0),
        rewards: floats(s, 0.1),
        truncation_values: floats(s, 0.2),
        extras_dim: 2,
        extras: floats(s * 2, 0.7),
        terminated: (0..s).map(|i| i % 4 == 1).collect(),
        truncated: (0..s).map(|i| i % 5 == 3).collect(),
        last_values: floats(env_ids.len(), 3.3),
        episodes: [(12.5, 200), (-3.25, 7)]
            .into_iter()
            .take(s.min(2))
            .collect(),
    }
}

/// 15 weights: `w` [3, 4] at 0, `b` [2] at 12, `empty` [2, 0], `s` [] at 14.
pub fn policy() -> PolicySnapshot {
    let t = |name: &str, shape: &[u32], offset| TensorEntry {
        name: name.into(),
        shape: shape.to_vec(),
        offset,
    };
    PolicySnapshot {
        version: 5,
        learner_run_id: 0x1234_5678_9ABC_DEF0,
        metadata: vec![
            ("arch".into(), "mlp 64x64 tanh".into()),
            ("note".into(), String::new()),
            ("τ".into(), "0.95".into()),
        ],
        manifest: vec![
            t("w", &[3, 4], 0),
            t("b", &[2], 12),
            t("empty", &[2, 0], 3),
            t("s", &[], 14),
        ],
        weights: floats(15, 0.0),
    }
}

/// The smallest snapshot: no weights, metadata or tensors.
pub fn empty_policy() -> PolicySnapshot {
    PolicySnapshot::default()
}

pub fn hello() -> Hello {
    Hello {
        actor_id: 42,
        run_id: 77,
        envs: 64,
        threads: 3,
        task: "cartpole".into(),
        task_hash: 0x0123_4567_89ab_cdef,
        hostname: "node-07.rack3".into(),
        software: String::new(),
    }
}

pub fn heartbeat() -> Heartbeat {
    Heartbeat {
        actor_id: 42,
        run_id: 77,
        chunks_sent: 1234,
        env_steps: 987_654,
        policy_version: 17,
        steps_per_s: 4321.5,
        rss_bytes: 512 << 20,
        last: true,
    }
}
