//! [`TrajectoryChunk`]'s layout and encoder: a fixed [`ChunkHeader`], then
//! flat arrays whose lengths the header gives (table in [`crate::codec`]).

use bytemuck::{Pod, Zeroable};

use super::header::HEADER_LEN;
use super::wire::{Encode, Writer, pad8};
use crate::messages::{MessageKind, TrajectoryChunk};

/// The fixed part of a chunk's body (message offsets 16..80).
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChunkHeader {
    pub actor_id: u32,
    /// `T`, at least 1.
    pub steps: u32,
    pub run_id: u64,
    pub seq: u64,
    pub policy_version: u64,
    /// `N`, at least 1.
    pub num_envs: u32,
    pub obs_dim: u32,
    pub action_dim: u32,
    pub dist_dim: u32,
    /// 0 (categorical policy) or `action_dim` (Gaussian).
    pub log_std_len: u32,
    /// `E`, at most `T·N`.
    pub num_episodes: u32,
    /// No flags are defined: must be 0.
    pub flags: u32,
    /// Floats of per-sample extras (e.g. AMP transition features), 0 for none.
    pub extras_dim: u32,
}

/// Size of [`ChunkHeader`].
pub const CHUNK_HEADER_LEN: usize = size_of::<ChunkHeader>();
const _: () = assert!(CHUNK_HEADER_LEN == 64);

/// One ended episode as laid out on the wire: (return, length).
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy, Debug, PartialEq)]
pub struct EpisodeRecord {
    /// Undiscounted return; finite.
    pub episode_return: f32,
    /// Steps.
    pub length: u32,
}

/// What one element of a chunk array is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Elem {
    U32,
    /// Must be finite.
    F32,
    /// A `u8` that must be 0 or 1.
    Flag,
    /// An [`EpisodeRecord`] whose return must be finite.
    Episode,
}

impl Elem {
    pub fn size(self) -> u64 {
        match self {
            Elem::U32 | Elem::F32 => 4,
            Elem::Flag => 1,
            Elem::Episode => 8,
        }
    }
}

/// The arrays after the [`ChunkHeader`], in wire order.
pub(crate) const ARRAYS: [(&str, Elem); 14] = [
    ("env_ids", Elem::U32),
    ("obs", Elem::F32),
    ("actions", Elem::F32),
    ("dist", Elem::F32),
    ("log_std", Elem::F32),
    ("log_probs", Elem::F32),
    ("values", Elem::F32),
    ("rewards", Elem::F32),
    ("truncation_values", Elem::F32),
    ("extras", Elem::F32),
    ("terminated", Elem::Flag),
    ("truncated", Elem::Flag),
    ("last_values", Elem::F32),
    ("episodes", Elem::Episode),
];

/// The element counts of [`ARRAYS`] that a chunk of this header has;
/// `None` on 64-bit overflow.
pub(crate) fn counts(h: &ChunkHeader) -> Option<[u64; 14]> {
    let n = h.num_envs as u64;
    let s = (h.steps as u64).checked_mul(n)?;
    let per_sample = |dim: u32| s.checked_mul(dim as u64);
    Some([
        n,
        per_sample(h.obs_dim)?,
        per_sample(h.action_dim)?,
        per_sample(h.dist_dim)?,
        h.log_std_len as u64,
        s,
        s,
        s,
        s,
        per_sample(h.extras_dim)?,
        s,
        s,
        n,
        h.num_episodes as u64,
    ])
}

/// Body bytes (after the 16-byte message header) of a chunk of this
/// header; `None` on 64-bit overflow. A receiver that knows the shapes it
/// takes derives its [`super::DecodeLimits::max_message_bytes`] from this.
pub fn chunk_body_len(h: &ChunkHeader) -> Option<u64> {
    body_len(h)
}

/// Body bytes of a chunk of this header; `None` on 64-bit overflow.
pub(crate) fn body_len(h: &ChunkHeader) -> Option<u64> {
    counts(h)?
        .iter()
        .zip(ARRAYS)
        .try_fold(CHUNK_HEADER_LEN as u64, |acc, (&count, (_, elem))| {
            let bytes = count.checked_mul(elem.size())?.checked_add(7)? / 8 * 8;
            acc.checked_add(bytes)
        })
}

impl TrajectoryChunk {
    fn wire_header(&self) -> ChunkHeader {
        ChunkHeader {
            actor_id: self.actor_id,
            steps: self.steps,
            run_id: self.run_id,
            seq: self.seq,
            policy_version: self.policy_version,
            num_envs: self.env_ids.len() as u32,
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            dist_dim: self.dist_dim,
            log_std_len: self.log_std.len() as u32,
            num_episodes: self.episodes.len() as u32,
            flags: 0,
            extras_dim: self.extras_dim,
        }
    }

    /// The element counts of [`ARRAYS`] this chunk holds.
    fn lens(&self) -> [usize; 14] {
        [
            self.env_ids.len(),
            self.obs.len(),
            self.actions.len(),
            self.dist.len(),
            self.log_std.len(),
            self.log_probs.len(),
            self.values.len(),
            self.rewards.len(),
            self.truncation_values.len(),
            self.extras.len(),
            self.terminated.len(),
            self.truncated.len(),
            self.last_values.len(),
            self.episodes.len(),
        ]
    }
}

impl Encode for TrajectoryChunk {
    fn encoded_len(&self) -> usize {
        let arrays = (self.lens().into_iter().zip(ARRAYS))
            .map(|(n, (_, elem))| pad8(n * elem.size() as usize));
        HEADER_LEN + CHUNK_HEADER_LEN + arrays.sum::<usize>()
    }

    fn encode_into(&self, buf: &mut [u8]) {
        let h = self.wire_header();
        let counts = counts(&h).expect("chunk sizes overflow 64 bits");
        for ((field, _), (actual, expected)) in ARRAYS.iter().zip(self.lens().iter().zip(counts)) {
            assert_eq!(
                *actual as u64, expected,
                "TrajectoryChunk::{field} has {actual} elements, its shape says {expected}"
            );
        }
        let mut w = Writer::new(buf, MessageKind::TrajectoryChunk, self.encoded_len());
        w.pod(&h);
        w.padded(&self.env_ids);
        for v in [
            &self.obs,
            &self.actions,
            &self.dist,
            &self.log_std,
            &self.log_probs,
            &self.values,
            &self.rewards,
            &self.truncation_values,
            &self.extras,
        ] {
            w.padded(v);
        }
        for flags in [&self.terminated, &self.truncated] {
            flags.iter().for_each(|&f| w.bytes(&[f as u8]));
            w.pad();
        }
        w.padded(&self.last_values);
        for &(episode_return, length) in &self.episodes {
            w.pod(&EpisodeRecord {
                episode_return,
                length,
            });
        }
        w.finish();
    }
}
