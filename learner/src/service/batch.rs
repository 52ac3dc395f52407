//! Chunks → rollouts. An actor cuts its
//! [`Collector`](striker_tasks::rollout::Collector) output into a
//! [`TrajectoryChunk`] ([`chunk_from_rollout`](striker_tasks::rollout::chunk_from_rollout)); the learner
//! joins accepted chunks of the same `T` into one step-major [`Rollout`]
//! `[T, ΣN]` ([`assemble`]) and computes returns over it with the same
//! [`compute_returns`] the local trainer uses.
//!
//! Sample `t·ΣN + o_c + e` of the batch is sample `t·N_c + e` of chunk `c`,
//! `o_c` the envs of the chunks before it. Rewards are rebuilt exactly as
//! the collector builds them: `r + γ·V(final)` on truncated steps (the
//! same f32 operations), `done = terminated ∨ truncated`. So a rollout cut
//! into chunks and joined again gives bit-identical advantages and returns.

use crate::amp::{AmpShaper, ShapeLog};
use crate::ppo::{PpoConfig, TrainError, compute_returns};
use rand_chacha::ChaCha8Rng;
use striker_proto::TrajectoryChunk;
use striker_tasks::rollout::Rollout;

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
    let x = first.extras_dim as usize;
    ro.extras_dim = x;
    ro.extras.resize(total * x, 0.0);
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
            ro.extras[dst.start * x..dst.end * x]
                .copy_from_slice(&c.extras[src.start * x..src.end * x]);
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

/// The chunks' raw rewards in [`assemble`]'s sample order `[T·ΣN]` (no
/// bootstrap added).
pub fn raw_rewards(chunks: &[&TrajectoryChunk]) -> Vec<f32> {
    let t_len = chunks.first().map_or(0, |c| c.steps as usize);
    let n_all: usize = chunks.iter().map(|c| c.num_envs()).sum();
    let mut out = vec![0.0; t_len * n_all];
    let mut offset = 0;
    for c in chunks {
        let n = c.num_envs();
        for t in 0..t_len {
            out[t * n_all + offset..t * n_all + offset + n]
                .copy_from_slice(&c.rewards[t * n..(t + 1) * n]);
        }
        offset += n;
    }
    out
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

/// [`batch_returns`] with the style reward of `amp` shaped into the
/// rewards between the two (from the batch's extras; the discriminator
/// then trains on them). Returns the explained variance and what the
/// shaper did.
pub fn batch_returns_with_style(
    chunks: &[&TrajectoryChunk],
    c: &PpoConfig,
    ro: &mut Rollout,
    last_values: &mut Vec<f32>,
    amp: &mut AmpShaper,
    rng: &mut ChaCha8Rng,
) -> Result<(f64, ShapeLog), TrainError> {
    assemble(chunks, c.gamma, ro, last_values);
    let log = amp.shape(&mut ro.rew, &raw_rewards(chunks), &ro.extras, rng)?;
    Ok((compute_returns(ro, last_values, c), log))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classic::preset;
    use crate::ppo::ActorCritic;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use striker_tasks::Classic;
    use striker_tasks::rollout::{Collector, Segment, VecEnv, chunk_from_rollout};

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
                ..preset(task)
            };
            let envs = (0..8).map(|i| task.env(3, i)).collect();
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            let env = VecEnv::new(envs, 1);
            let ac = ActorCritic::new(&ppo, env.seat(), &mut rng);
            let mut col = Collector::new(env, rng);
            let (mut ro, mut seg) = (Rollout::default(), Segment::default());
            col.collect(&ac.policy, 230, ppo.gamma, &mut ro, &mut seg)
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
