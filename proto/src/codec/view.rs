//! [`ChunkView`]: a validated chunk borrowed in place from the bytes it
//! arrived in (an iceoryx2 shared-memory sample, a Zenoh buffer): the
//! arrays are `&[f32]`/`&[u32]` casts of the input, nothing is copied.

use super::chunk::EpisodeRecord;
use super::chunk_decode::{ChunkParts, parse_chunk};
use super::error::{DecodeError, DecodeErrorKind};
use super::header::DecodeLimits;
use crate::messages::{MessageKind, TrajectoryChunk};

/// Alignment a [`view_chunk`] input needs: that of `f32`/`u32` (the headers
/// are copied out, so 8 is not needed; every array starts at a multiple of
/// 8 from the message start).
pub const VIEW_ALIGN: usize = 4;

/// A [`TrajectoryChunk`] borrowed from its encoding, validated exactly as
/// [`super::decode_chunk`] validates (sizes, finiteness, flags).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChunkView<'a> {
    pub actor_id: u32,
    pub run_id: u64,
    pub seq: u64,
    pub policy_version: u64,
    /// `T`.
    pub steps: u32,
    pub obs_dim: u32,
    pub action_dim: u32,
    pub dist_dim: u32,
    pub extras_dim: u32,
    /// `[N]`.
    pub env_ids: &'a [u32],
    /// `[T·N, obs_dim]`.
    pub obs: &'a [f32],
    /// `[T·N, action_dim]`.
    pub actions: &'a [f32],
    /// `[T·N, dist_dim]`.
    pub dist: &'a [f32],
    /// `[action_dim]` or empty.
    pub log_std: &'a [f32],
    /// `[T·N]` each.
    pub log_probs: &'a [f32],
    pub values: &'a [f32],
    pub rewards: &'a [f32],
    pub truncation_values: &'a [f32],
    /// `[T·N, extras_dim]`.
    pub extras: &'a [f32],
    /// `[T·N]`, each 0 or 1.
    pub terminated: &'a [u8],
    pub truncated: &'a [u8],
    /// `[N]`.
    pub last_values: &'a [f32],
    /// `[E]`.
    pub episodes: &'a [EpisodeRecord],
}

impl ChunkView<'_> {
    /// Environments `N`.
    pub fn num_envs(&self) -> usize {
        self.env_ids.len()
    }

    /// Samples `T·N`.
    pub fn samples(&self) -> usize {
        self.log_probs.len()
    }

    /// Copies the chunk out.
    pub fn to_owned(&self) -> TrajectoryChunk {
        let flags = |b: &[u8]| b.iter().map(|&v| v == 1).collect();
        TrajectoryChunk {
            actor_id: self.actor_id,
            run_id: self.run_id,
            seq: self.seq,
            policy_version: self.policy_version,
            steps: self.steps,
            env_ids: self.env_ids.to_vec(),
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            dist_dim: self.dist_dim,
            extras_dim: self.extras_dim,
            obs: self.obs.to_vec(),
            actions: self.actions.to_vec(),
            dist: self.dist.to_vec(),
            log_std: self.log_std.to_vec(),
            log_probs: self.log_probs.to_vec(),
            values: self.values.to_vec(),
            rewards: self.rewards.to_vec(),
            truncation_values: self.truncation_values.to_vec(),
            extras: self.extras.to_vec(),
            terminated: flags(self.terminated),
            truncated: flags(self.truncated),
            last_values: self.last_values.to_vec(),
            episodes: self
                .episodes
                .iter()
                .map(|e| (e.episode_return, e.length))
                .collect(),
        }
    }
}

/// Views a chunk in place under [`DecodeLimits::default`]. The input must
/// start at a multiple of [`VIEW_ALIGN`] bytes, else
/// [`DecodeErrorKind::Misaligned`] (use [`super::decode_chunk`], which takes
/// any alignment).
pub fn view_chunk(bytes: &[u8]) -> Result<ChunkView<'_>, DecodeError> {
    view_chunk_with(bytes, &DecodeLimits::default())
}

/// [`view_chunk`] under `limits`.
pub fn view_chunk_with<'a>(
    bytes: &'a [u8],
    limits: &DecodeLimits,
) -> Result<ChunkView<'a>, DecodeError> {
    let misaligned = |address: usize| {
        let kind = DecodeErrorKind::Misaligned {
            address,
            required: VIEW_ALIGN,
        };
        DecodeError::new(kind, Some(MessageKind::TrajectoryChunk), "message", 0)
    };
    let address = bytes.as_ptr() as usize;
    if !address.is_multiple_of(VIEW_ALIGN) {
        return Err(misaligned(address));
    }
    let ChunkParts { header: h, arrays } = parse_chunk(bytes, limits)?;
    let [
        env_ids,
        obs,
        actions,
        dist,
        log_std,
        log_probs,
        values,
        rewards,
        truncation_values,
        extras,
        terminated,
        truncated,
        last_values,
        episodes,
    ] = arrays;
    // Every array starts at a multiple of 8 from an aligned start and holds
    // whole elements, so these casts cannot fail.
    let cast = |b| bytemuck::try_cast_slice(b).map_err(|_| misaligned(address));
    Ok(ChunkView {
        actor_id: h.actor_id,
        run_id: h.run_id,
        seq: h.seq,
        policy_version: h.policy_version,
        steps: h.steps,
        obs_dim: h.obs_dim,
        action_dim: h.action_dim,
        dist_dim: h.dist_dim,
        extras_dim: h.extras_dim,
        env_ids: bytemuck::try_cast_slice(env_ids).map_err(|_| misaligned(address))?,
        obs: cast(obs)?,
        actions: cast(actions)?,
        dist: cast(dist)?,
        log_std: cast(log_std)?,
        log_probs: cast(log_probs)?,
        values: cast(values)?,
        rewards: cast(rewards)?,
        truncation_values: cast(truncation_values)?,
        extras: cast(extras)?,
        terminated,
        truncated,
        last_values: cast(last_values)?,
        episodes: bytemuck::try_cast_slice(episodes).map_err(|_| misaligned(address))?,
    })
}
