//! The bench's messages: real encoded [`TrajectoryChunk`]s sized to a
//! payload, and the few header fields the ping-pong protocol reuses.
//!
//! A chunk of `T` steps × `N` environments ([`BENCH_ENVS`], fewer for
//! small sizes) with [`BENCH_OBS_DIM`]-float observations and
//! [`BENCH_ACTION_DIM`]-float Gaussian actions (mean, log-std); `T` is the
//! largest whose encoding fits the target size, and the bytes left are
//! filled with 8-byte episode records, so from 64 KiB up the encoding is
//! the target size rounded down to 8 bytes (below, within one step).

use serde::{Deserialize, Serialize};

use striker_proto::codec::{CHUNK_HEADER_LEN, Encode, HEADER_LEN};
use striker_proto::messages::TrajectoryChunk;

/// Environments per bench chunk.
pub const BENCH_ENVS: usize = 8;
/// Observation floats per sample (the Stage I tracker's own width).
pub const BENCH_OBS_DIM: usize = 93;
/// Action floats per sample (and distribution floats: the Gaussian mean).
pub const BENCH_ACTION_DIM: usize = 12;

/// The shape of one bench chunk: what both sides need to build it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChunkShape {
    /// Steps `T`.
    pub steps: u32,
    /// Environments `N`.
    pub envs: u32,
    /// Episode records that pad the encoding to the target size.
    pub episodes: u32,
}

impl ChunkShape {
    /// The largest shape whose encoding is at most `bytes` (at least one
    /// step of one environment: small targets give that minimal chunk).
    /// [`BENCH_ENVS`] environments, fewer where the episode records could
    /// not fill the rest (they are at most one per sample).
    pub fn for_bytes(bytes: usize) -> ChunkShape {
        let minimal = ChunkShape {
            steps: 1,
            envs: 1,
            episodes: 0,
        };
        let mut best = minimal;
        for envs in [BENCH_ENVS as u32, 4, 2, 1] {
            let shape = Self::fill(bytes, envs);
            if shape.encoded_len() > best.encoded_len() || best == minimal {
                best = shape;
            }
            if bytes - shape.encoded_len().min(bytes) < 8 {
                return shape;
            }
        }
        best
    }

    /// The most steps of `envs` environments within `bytes`, then episodes.
    fn fill(bytes: usize, envs: u32) -> ChunkShape {
        let minimal = ChunkShape {
            steps: 1,
            envs: 1,
            episodes: 0,
        };
        let len = |steps: u32| {
            ChunkShape {
                steps,
                envs,
                episodes: 0,
            }
            .encoded_len()
        };
        if len(1) > bytes {
            return minimal;
        }
        // encoded_len grows by at least one byte per step: bisect.
        let (mut lo, mut hi) = (1u32, u32::try_from(bytes).unwrap_or(u32::MAX));
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if len(mid) <= bytes {
                lo = mid
            } else {
                hi = mid
            }
        }
        let left = bytes - len(lo);
        let samples = lo as usize * envs as usize;
        ChunkShape {
            steps: lo,
            envs,
            episodes: (left / 8).min(samples) as u32,
        }
    }

    /// The chunk: finite, varied values (a decoder checks every float).
    pub fn chunk(&self) -> TrajectoryChunk {
        let n = self.envs as usize;
        let s = self.steps as usize * n;
        let floats = |len: usize, k: f32| -> Vec<f32> {
            (0..len)
                .map(|i| ((i % 997) as f32 * 0.001 + k).sin())
                .collect()
        };
        TrajectoryChunk {
            actor_id: 0,
            run_id: 0,
            seq: 0,
            policy_version: 0,
            steps: self.steps,
            env_ids: (0..n as u32).collect(),
            obs_dim: BENCH_OBS_DIM as u32,
            action_dim: BENCH_ACTION_DIM as u32,
            dist_dim: BENCH_ACTION_DIM as u32,
            obs: floats(s * BENCH_OBS_DIM, 0.1),
            actions: floats(s * BENCH_ACTION_DIM, 0.2),
            dist: floats(s * BENCH_ACTION_DIM, 0.3),
            log_std: vec![-0.5; BENCH_ACTION_DIM],
            log_probs: floats(s, 0.4),
            values: floats(s, 0.5),
            rewards: floats(s, 0.6),
            truncation_values: vec![0.0; s],
            extras_dim: 0,
            extras: Vec::new(),
            terminated: (0..s).map(|i| i % 101 == 100).collect(),
            truncated: (0..s).map(|i| i % 211 == 210).collect(),
            last_values: floats(n, 0.7),
            episodes: (0..self.episodes).map(|i| (i as f32, i + 1)).collect(),
        }
    }

    /// Bytes of the encoded chunk (the codec's layout, without building
    /// it: header, chunk header, then each array padded to 8 bytes).
    pub fn encoded_len(&self) -> usize {
        let pad8 = |n: usize| n.div_ceil(8) * 8;
        let (n, s) = (self.envs as usize, self.samples());
        let (obs, act) = (BENCH_OBS_DIM, BENCH_ACTION_DIM);
        HEADER_LEN
            + CHUNK_HEADER_LEN
            + 2 * pad8(4 * n) // env_ids, last_values
            + pad8(4 * s * obs)
            + 2 * pad8(4 * s * act) // actions, dist
            + pad8(4 * act) // log_std
            + 4 * pad8(4 * s) // log_probs, values, rewards, truncation_values
            // extras: none
            + 2 * pad8(s) // terminated, truncated
            + 8 * self.episodes as usize
    }

    /// Samples `T·N`.
    pub fn samples(&self) -> usize {
        self.steps as usize * self.envs as usize
    }
}

/// What a bench chunk asks of the other side, carried in the chunk's
/// `policy_version` field (the chunk's `actor_id` is the index of its size
/// in the run's list, its `seq` the round-trip or stream number).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub(crate) enum Op {
    /// The actor is up; the learner answers with a `Hello` of the same seq.
    Hello = 1,
    /// Answered by a chunk of the same size and seq.
    Ping = 2,
    /// Validated and counted, not answered.
    Stream = 3,
    /// Ends a stream; answered with `StreamEnd` whose `seq` is the number
    /// of `Stream` chunks the learner validated since the last end.
    StreamEnd = 4,
    /// The actor is done; the learner returns.
    Stop = 5,
}

impl Op {
    pub(crate) fn from_u64(v: u64) -> Option<Op> {
        Some(match v {
            1 => Op::Hello,
            2 => Op::Ping,
            3 => Op::Stream,
            4 => Op::StreamEnd,
            5 => Op::Stop,
            _ => return None,
        })
    }
}

/// A chunk with its protocol fields set, encoded on demand.
pub(crate) struct Tagged {
    chunk: TrajectoryChunk,
}

impl Tagged {
    pub(crate) fn new(shape: ChunkShape) -> Tagged {
        Tagged {
            chunk: shape.chunk(),
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.chunk.encoded_len()
    }

    /// Sets the protocol fields; then [`Self::encode_into`] writes them.
    pub(crate) fn tag(&mut self, op: Op, size_index: u32, seq: u64) {
        self.chunk.policy_version = op as u64;
        self.chunk.actor_id = size_index;
        self.chunk.seq = seq;
    }

    pub(crate) fn encode_into(&self, buf: &mut [u8]) {
        self.chunk.encode_into(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use striker_proto::codec::view_chunk;

    #[test]
    fn shapes_fill_their_target_to_within_eight_bytes() {
        for bytes in [1 << 10, 4 << 10, 64 << 10, 1 << 20, 8 << 20, 100_003] {
            let shape = ChunkShape::for_bytes(bytes);
            let chunk = shape.chunk();
            let len = chunk.encoded_len();
            assert_eq!(len, shape.encoded_len(), "{shape:?}");
            assert!(len <= bytes, "{bytes}: {len} ({shape:?})");
            if bytes >= 64 << 10 {
                assert!(bytes - len < 8, "{bytes}: {len} ({shape:?})");
            } else {
                let longer = ChunkShape {
                    steps: shape.steps + 1,
                    episodes: 0,
                    ..shape
                };
                assert!(longer.encoded_len() > bytes, "{bytes}: {len} ({shape:?})");
            }
            let encoded = chunk.encode_to_vec();
            let view = view_chunk(&encoded).expect("a bench chunk is valid");
            assert_eq!(view.samples(), shape.samples());
        }
    }

    #[test]
    fn a_tiny_target_gives_the_minimal_chunk() {
        let shape = ChunkShape::for_bytes(16);
        assert_eq!((shape.steps, shape.envs, shape.episodes), (1, 1, 0));
    }

    #[test]
    fn tags_survive_the_encoding() {
        let mut t = Tagged::new(ChunkShape::for_bytes(4096));
        t.tag(Op::StreamEnd, 2, 77);
        let mut buf = vec![0u64; t.len().div_ceil(8)];
        let bytes = &mut bytemuck::cast_slice_mut::<u64, u8>(&mut buf)[..t.len()];
        t.encode_into(bytes);
        let v = view_chunk(bytes).unwrap();
        assert_eq!(Op::from_u64(v.policy_version), Some(Op::StreamEnd));
        assert_eq!((v.actor_id, v.seq), (2, 77));
    }
}
