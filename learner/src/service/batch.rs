//! Chunks ↔ rollouts. An actor cuts its [`Collector`](crate::ppo::Collector)
//! output into a [`TrajectoryChunk`] ([`chunk_from_rollout`]); the learner
//! joins accepted chunks of the same `T` into one step-major [`Rollout`]
//! `[T, ΣN]` ([`assemble`]) and computes returns over it with the same
//! [`compute_returns`] the local trainer uses.
//!
//! Sample `t·ΣN + o_c + e` of the batch is sample `t·N_c + e` of chunk `c`,
//! `o_c` the envs of the chunks before it. Rewards are rebuilt exactly as
//! the collector builds them: `r + γ·V(final)` on truncated steps (the
//! same f32 operations), `done = terminated ∨ truncated`. So a rollout cut
//! into chunks and joined again gives bit-identical advantages and returns.

use crate::ppo::{PpoConfig, Rollout, Segment, compute_returns};
use std::ops::Range;
use striker_proto::TrajectoryChunk;

/// The envs `envs` of a collected rollout as a chunk. Identity fields
/// (`actor_id`, `run_id`, `seq`, `policy_version`) are left 0 and
/// `env_ids` are the env indices, for the caller to set.
pub fn chunk_from_rollout(ro: &Rollout, seg: &Segment, envs: Range<usize>) -> TrajectoryChunk {
    let mut c = TrajectoryChunk::default();
    fill_chunk(ro, seg, envs, &mut c);
    c
}

/// [`chunk_from_rollout`] into an existing chunk (buffers reused).
pub fn fill_chunk(ro: &Rollout, seg: &Segment, envs: Range<usize>, c: &mut TrajectoryChunk) {
    let t_len = seg.steps;
    let n_all = seg.last_values.len();
    assert!(
        envs.end <= n_all && !envs.is_empty(),
        "envs {envs:?} of {n_all}"
    );
    let (d, a, p) = (ro.obs_dim, ro.action_width, ro.dist_width);
    let n = envs.len();
    c.steps = t_len as u32;
    c.env_ids = envs.clone().map(|e| e as u32).collect();
    (c.obs_dim, c.action_dim, c.dist_dim) = (d as u32, a as u32, p as u32);
    for b in [
        &mut c.obs,
        &mut c.actions,
        &mut c.dist,
        &mut c.log_probs,
        &mut c.values,
        &mut c.rewards,
        &mut c.truncation_values,
    ] {
        b.clear();
    }
    c.terminated.clear();
    c.truncated.clear();
    for t in 0..t_len {
        let rows = t * n_all + envs.start..t * n_all + envs.end;
        c.obs
            .extend_from_slice(&ro.obs[rows.start * d..rows.end * d]);
        c.actions
            .extend_from_slice(&ro.act[rows.start * a..rows.end * a]);
        c.dist
            .extend_from_slice(&ro.dist[rows.start * p..rows.end * p]);
        c.log_probs.extend_from_slice(&ro.logp[rows.clone()]);
        c.values.extend_from_slice(&ro.val[rows.clone()]);
        c.rewards.extend_from_slice(&seg.rewards[rows.clone()]);
        c.truncation_values
            .extend_from_slice(&seg.truncation_values[rows.clone()]);
        c.terminated
            .extend_from_slice(&seg.terminated[rows.clone()]);
        c.truncated.extend_from_slice(&seg.truncated[rows]);
    }
    c.log_std.clear();
    c.log_std.extend_from_slice(&ro.old_log_std);
    c.last_values.clear();
    c.last_values
        .extend_from_slice(&seg.last_values[envs.clone()]);
    c.episodes.clear();
    c.episodes.extend(
        seg.episodes
            .iter()
            .filter(|e| envs.contains(&e.env))
            .map(|e| (e.ret as f32, e.len as u32)),
    );
    debug_assert_eq!(c.samples(), n * t_len);
}

/// Joins `chunks` (all of the same `steps`, obs/action/dist widths, each
/// internally consistent: [`LearnerCore::offer`](super::LearnerCore::offer) checks that) into `ro`
/// `[T, ΣN]`, bootstrapping truncated steps with `gamma`; `last_values`
/// becomes `V(s_T)` `[ΣN]`. The Gaussian behaviour log-std is kept as one
/// `[A]` when every chunk has the same, else per sample `[T·ΣN, A]`.
pub fn assemble(
    chunks: &[&TrajectoryChunk],
    gamma: f32,
    ro: &mut Rollout,
    last_values: &mut Vec<f32>,
) {
    let first = chunks.first().expect("assemble needs at least one chunk");
    let t_len = first.steps as usize;
    let (d, a, p) = (
        first.obs_dim as usize,
        first.action_dim as usize,
        first.dist_dim as usize,
    );
    let n_all: usize = chunks.iter().map(|c| c.num_envs()).sum();
    let total = t_len * n_all;
    ro.resize(total, d, a, p);
    last_values.clear();
    let mut offset = 0;
    for c in chunks {
        assert_eq!(c.steps as usize, t_len, "chunks of one batch share T");
        let n = c.num_envs();
        for t in 0..t_len {
            let src = t * n..(t + 1) * n;
            let dst = t * n_all + offset..t * n_all + offset + n;
            ro.obs[dst.start * d..dst.end * d].copy_from_slice(&c.obs[src.start * d..src.end * d]);
            ro.act[dst.start * a..dst.end * a]
                .copy_from_slice(&c.actions[src.start * a..src.end * a]);
            ro.dist[dst.start * p..dst.end * p]
                .copy_from_slice(&c.dist[src.start * p..src.end * p]);
            ro.logp[dst.clone()].copy_from_slice(&c.log_probs[src.clone()]);
            ro.val[dst.clone()].copy_from_slice(&c.values[src.clone()]);
            for (k, j) in dst.zip(src) {
                ro.rew[k] = c.rewards[j];
                if c.truncated[j] {
                    ro.rew[k] += gamma * c.truncation_values[j];
                }
                ro.done[k] = c.terminated[j] || c.truncated[j];
            }
        }
        last_values.extend_from_slice(&c.last_values);
        offset += n;
    }
    ro.old_log_std.clear();
    if !first.log_std.is_empty() {
        if chunks.iter().all(|c| c.log_std == first.log_std) {
            ro.old_log_std.extend_from_slice(&first.log_std);
        } else {
            ro.old_log_std.resize(total * a, 0.0);
            let mut offset = 0;
            for c in chunks {
                let n = c.num_envs();
                for t in 0..t_len {
                    for e in 0..n {
                        let k = t * n_all + offset + e;
                        ro.old_log_std[k * a..(k + 1) * a].copy_from_slice(&c.log_std);
                    }
                }
                offset += n;
            }
        }
    }
}

/// [`assemble`] then [`compute_returns`]; returns the explained variance.
pub fn batch_returns(
    chunks: &[&TrajectoryChunk],
    c: &PpoConfig,
    ro: &mut Rollout,
    last_values: &mut Vec<f32>,
) -> f64 {
    assemble(chunks, c.gamma, ro, last_values);
    compute_returns(ro, last_values, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classic::Classic;
    use crate::ppo::{ActorCritic, Collector, IterationLog, VecEnv};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn bits(x: &[f32]) -> Vec<u32> {
        x.iter().map(|v| v.to_bits()).collect()
    }

    /// One 8-env rollout, cut into chunks of 3 and 5 envs and joined again,
    /// gives the local trainer's returns and advantages bit for bit
    /// (Pendulum: time-limit truncations inside the rollout; CartPole:
    /// terminations).
    #[test]
    fn chunked_rollout_gives_the_local_returns_bit_for_bit() {
        for task in [Classic::Pendulum, Classic::CartPole] {
            let ppo = PpoConfig {
                num_envs: 8,
                steps_per_env: 230,
                ..task.preset()
            };
            let envs = (0..8).map(|i| task.env(3, i)).collect();
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            let env = VecEnv::new(envs, 1);
            let mut ac = ActorCritic::new(&ppo, env.obs_dim(), env.action_space(), &mut rng);
            let mut col = Collector::new(env, rng);
            let (mut ro, mut seg) = (Rollout::default(), Segment::default());
            let mut log = IterationLog::default();
            col.collect(&mut ac, 230, ppo.gamma, &mut ro, &mut seg, &mut log)
                .unwrap();
            assert!(seg.truncated.iter().any(|&t| t) || task == Classic::CartPole);
            assert!(seg.terminated.iter().any(|&t| t) || task == Classic::Pendulum);
            let a = chunk_from_rollout(&ro, &seg, 0..3);
            let b = chunk_from_rollout(&ro, &seg, 3..8);
            assert_eq!(a.episodes.len() + b.episodes.len(), seg.episodes.len());
            let mut local = ro.clone();
            let ev_local = compute_returns(&mut local, &seg.last_values, &ppo);
            let (mut joined, mut last) = (Rollout::default(), Vec::new());
            let ev = batch_returns(&[&a, &b], &ppo, &mut joined, &mut last);
            assert_eq!(ev.to_bits(), ev_local.to_bits(), "{task:?}");
            for (x, y) in [
                (&joined.obs, &local.obs),
                (&joined.act, &local.act),
                (&joined.dist, &local.dist),
                (&joined.logp, &local.logp),
                (&joined.val, &local.val),
                (&joined.rew, &local.rew),
                (&joined.adv, &local.adv),
                (&joined.ret, &local.ret),
                (&joined.old_log_std, &local.old_log_std),
            ] {
                assert_eq!(bits(x), bits(y), "{task:?}");
            }
            assert_eq!(joined.done, local.done);
        }
    }

    #[test]
    fn chunks_of_different_behaviour_std_get_per_sample_log_std() {
        let mut a = TrajectoryChunk {
            steps: 2,
            env_ids: vec![0],
            obs_dim: 1,
            action_dim: 1,
            dist_dim: 1,
            obs: vec![0.0; 2],
            actions: vec![0.0; 2],
            dist: vec![0.0; 2],
            log_std: vec![0.5],
            log_probs: vec![0.0; 2],
            values: vec![0.0; 2],
            rewards: vec![1.0; 2],
            truncation_values: vec![0.0, 4.0],
            terminated: vec![false; 2],
            truncated: vec![false, true],
            last_values: vec![0.0],
            ..Default::default()
        };
        let mut b = a.clone();
        b.log_std = vec![-0.5];
        a.env_ids = vec![1];
        let (mut ro, mut last) = (Rollout::default(), Vec::new());
        assemble(&[&a, &b], 0.5, &mut ro, &mut last);
        assert_eq!(ro.old_log_std, vec![0.5, -0.5, 0.5, -0.5]);
        assert_eq!(ro.rew, vec![1.0, 1.0, 3.0, 3.0]);
        assert_eq!(ro.done, vec![false, false, true, true]);
    }
}
