//! Rollouts → chunks: the lanes of a [`Collector`](super::Collector)'s
//! output as one [`TrajectoryChunk`], what an actor publishes. The learner
//! joins chunks back (`striker_learner::service::batch`) into the same
//! step-major layout, bit for bit.

use super::buffer::Rollout;
use super::collector::Segment;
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
    c.extras.clear();
    let x = ro.extras_dim;
    c.extras_dim = x as u32;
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
        c.extras
            .extend_from_slice(&ro.extras[rows.start * x..rows.end * x]);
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
