//! The byte layout of every message: the same bytes are an iceoryx2
//! shared-memory sample and a Zenoh payload.
//!
//! A message is a 16-byte [`MessageHeader`] then a body of `body_len`
//! bytes. Every field is little-endian (the hosts' native order: the crate
//! refuses to build for big-endian targets), every array starts at a
//! multiple of 8 bytes from the message start and is zero-padded to the
//! next multiple of 8, so a message whose first byte is 4-aligned can be
//! borrowed in place ([`view_chunk`]); [`decode`] and the `decode_*`
//! functions copy out and take any alignment.
//!
//! Decoders validate everything: magic, [`crate::SCHEMA_VERSION`], kind,
//! exact length (no trailing bytes), every count against [`DecodeLimits`]
//! and against the bytes actually present *before* allocating, finiteness
//! of every float, flag bytes 0/1, zero padding, UTF-8. A valid encoding is
//! canonical: `encode(decode(b)?) == b`.
//!
//! ## Header (every message)
//!
//! | offset | type | field |
//! |---|---|---|
//! | 0 | `[u8; 4]` | magic `b"STRK"` |
//! | 4 | u16 | schema_version |
//! | 6 | u16 | kind ([`crate::MessageKind`]) |
//! | 8 | u64 | body_len (message = 16 + body_len bytes) |
//!
//! ## Trajectory chunk (kind 1)
//!
//! [`ChunkHeader`] at 16..80: `actor_id` u32, `steps` T u32, `run_id` u64,
//! `seq` u64, `policy_version` u64, `num_envs` N u32, `obs_dim` u32,
//! `action_dim` u32, `dist_dim` u32, `log_std_len` u32 (0 or
//! `action_dim`), `num_episodes` E u32 (≤ T·N), `flags` u32 (0),
//! `extras_dim` u32. T, N ≥ 1. Then, with S = T·N, each array padded to 8:
//!
//! | array | type | elements |
//! |---|---|---|
//! | env_ids | u32 | N |
//! | obs | f32 | S·obs_dim |
//! | actions | f32 | S·action_dim |
//! | dist | f32 | S·dist_dim |
//! | log_std | f32 | log_std_len |
//! | log_probs, values, rewards, truncation_values | f32 | S each |
//! | extras | f32 | S·extras_dim |
//! | terminated, truncated | u8 (0/1) | S each |
//! | last_values | f32 | N |
//! | episodes | ([`EpisodeRecord`]: f32 return, u32 length) | E |
//!
//! ## Policy snapshot (kind 2)
//!
//! [`PolicyHeader`] at 16..48: `version` u64, `learner_run_id` u64,
//! `num_weights` W u64, `num_metadata` u32, `num_tensors` u32. Then:
//!
//! | part | layout |
//! |---|---|
//! | weights | f32 × W at offset 48, padded |
//! | metadata × num_metadata | `key_len` u32, `value_len` u32, key bytes (padded), value bytes (padded) |
//! | manifest × num_tensors | `name_len` u32, `rank` u32, `offset` u64 (in floats), `shape` u32 × rank (padded), name bytes (padded) |
//!
//! Each tensor's `offset + numel(shape)` must lie within W; tensors may not
//! share floats or names. Strings are UTF-8, empty allowed.
//!
//! ## Hello (kind 3), heartbeat (kind 4)
//!
//! [`HelloHeader`] at 16..56: `actor_id` u32, `envs` u32, `run_id` u64,
//! `threads` u32, `task_len`, `hostname_len`, `software_len` u32,
//! `task_hash` u64; then the three strings, each padded. [`HeartbeatBody`] at 16..72: `actor_id` u32,
//! `steps_per_s` f32 (finite), `run_id`, `chunks_sent`, `env_steps`,
//! `policy_version`, `rss_bytes` u64, `last` u32 (0/1), reserved u32 (0).
//!
//! ## Match result (kind 16)
//!
//! [`MatchHeader`] at 16..72: `actor_id` u32, `steps` u32, `run_id` u64,
//! `seq` u64, `learner_version` u64, `score` f32 (finite, in `[0, 1]`),
//! `learner_seat` u32 (0/1), `agent_len`, `opponent_len`, `num_figures`
//! (≤ [`MAX_FIGURES`]) u32, `episodes` u32 (≥ 1); then the agent and opponent
//! strings, each padded; then per figure a [`FigureHeader`] (`name_len`
//! u32, reserved u32, two finite f32: the learning seat's value and the
//! opponent's) and its name, padded.
//!
//! ## Reservoir samples (kind 17)
//!
//! [`SamplesHeader`] at 16..64: `actor_id` u32, `num_samples` n u32,
//! `run_id` u64, `seq` u64, `policy_version` u64, `obs_dim` u32,
//! `action_dim` u32 (each ≥ 1), `agent_len` u32, reserved u32 (0); then the
//! agent string, observations f32 × n·obs_dim and actions f32 ×
//! n·action_dim (finite), each padded.
//!
//! ## Fuzzing
//!
//! `proto/fuzz` holds one `cargo fuzz` target per decoder; see its README.

#[cfg(not(target_endian = "little"))]
compile_error!(
    "the Striker wire format is little-endian and is cast in place: big-endian hosts are not supported"
);

mod chunk;
mod chunk_decode;
mod control;
mod error;
mod header;
mod league;
mod message;
mod policy;
mod view;
mod wire;

pub use chunk::{CHUNK_HEADER_LEN, ChunkHeader, EpisodeRecord, chunk_body_len};
pub use chunk_decode::{decode_chunk, decode_chunk_with};
pub use control::{
    HeartbeatBody, HelloHeader, decode_heartbeat, decode_heartbeat_with, decode_hello,
    decode_hello_with,
};
pub use error::{DecodeError, DecodeErrorKind};
pub use header::{DecodeLimits, HEADER_LEN, MAGIC, MessageHeader, peek_kind};
pub use league::{
    FigureHeader, MAX_FIGURES, MatchHeader, SamplesHeader, decode_match, decode_match_with,
    decode_samples, decode_samples_with,
};
pub use message::{Message, decode, decode_with};
pub use policy::{POLICY_HEADER_LEN, PolicyHeader, decode_policy, decode_policy_with};
pub use view::{ChunkView, VIEW_ALIGN, view_chunk, view_chunk_with};
pub use wire::Encode;
