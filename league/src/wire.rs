//! The league server's messages to and from actors (JSON over Zenoh
//! queries, so every request gets its own reply):
//!
//! | key | request | reply |
//! |---|---|---|
//! | `{prefix}/league/work` | [`WorkRequest`] | [`WorkReply`]: a bout, wait, or done |
//! | `{prefix}/league/result` | [`ResultSubmit`] | [`ResultReply`]: stored (after the commit) or refused |
//! | `{prefix}/league/standings` | (none) | the standings JSON ([`crate::report`]) |
//! | `{prefix}/league/reservoir` | [`ReservoirSubmit`]: a numbered batch of best-response samples | [`ReservoirReply`]: stored (after the commit) or refused |
//!
//! An actor holds a liveliness token `{prefix}/league/actors/{actor}`
//! while it runs; when it vanishes (the process died, its link's lease
//! ran out) the server lends that actor's bouts to others. Every message
//! carries [`PROTOCOL_VERSION`]; another version is refused naming both.

use crate::store::{BoutRecord, PolicyRecord};
use serde::{Deserialize, Serialize};

/// The version of these messages.
pub const PROTOCOL_VERSION: u32 = 1;
/// The largest request a server parses, bytes (a bout result is ~2 KB).
pub const MAX_REQUEST_BYTES: usize = 64 << 10;
/// The largest reservoir batch a server parses, bytes.
pub const MAX_RESERVOIR_BYTES: usize = 16 << 20;
/// The longest actor name.
pub const MAX_ACTOR_NAME: usize = 100;

/// An actor asks for a bout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkRequest {
    pub v: u32,
    /// The actor's name (its liveliness token's last chunk).
    pub actor: String,
    /// The engines its binary has (`rapier`, `mujoco`).
    pub engines: Vec<String>,
}

/// What to play: one scheduled bout with everything needed to play it
/// exactly as any other actor would.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Assignment {
    pub tournament: String,
    pub pairing: u32,
    pub round: u32,
    pub corner: u8,
    pub seed: u64,
    pub engine: String,
    /// The bout configuration (TOML) and its sha256.
    pub config: String,
    pub config_hash: String,
    pub red: PolicyRecord,
    pub blue: PolicyRecord,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case", deny_unknown_fields)]
pub enum WorkReply {
    Bout {
        v: u32,
        bout: Box<Assignment>,
    },
    /// Every remaining bout is lent out: ask again after `retry_ms`.
    Wait {
        v: u32,
        retry_ms: u64,
    },
    /// The tournament is complete.
    Done {
        v: u32,
    },
    Refused {
        v: u32,
        error: String,
    },
}

/// An actor's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResultSubmit {
    pub v: u32,
    pub record: BoutRecord,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case", deny_unknown_fields)]
pub enum ResultReply {
    /// Committed: `stored` is `new` or `duplicate`.
    Stored {
        v: u32,
        id: String,
        stored: String,
    },
    Refused {
        v: u32,
        error: String,
    },
}

/// NFSP: a batch of an agent's best-response samples for its reservoir
/// (opened with these settings on its first batch, checked against them
/// after). A sender numbers its batches 1, 2, ... and sends each until it
/// is acknowledged; the server stores each exactly once.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReservoirSubmit {
    pub v: u32,
    pub agent: String,
    pub capacity: u64,
    pub obs_dim: usize,
    pub action_dim: usize,
    pub seed: u64,
    pub sender: String,
    pub seq: u64,
    /// Each the observation, then the latent action.
    pub samples: Vec<Vec<f32>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReservoirReply {
    /// Committed (`new`) or stored before (`duplicate`); `seen` is the
    /// reservoir's count after it.
    Stored {
        v: u32,
        seq: u64,
        stored: String,
        seen: u64,
    },
    Refused {
        v: u32,
        error: String,
    },
}

/// Parses a request: at most [`MAX_REQUEST_BYTES`], valid JSON of `T`,
/// this [`PROTOCOL_VERSION`]; the error names what is wrong.
pub fn parse_request<T: serde::de::DeserializeOwned>(
    what: &str,
    bytes: &[u8],
    version: impl Fn(&T) -> u32,
) -> Result<T, String> {
    parse_limited(what, bytes, MAX_REQUEST_BYTES, version)
}

/// [`parse_request`] with the size limit `limit`.
pub fn parse_limited<T: serde::de::DeserializeOwned>(
    what: &str,
    bytes: &[u8],
    limit: usize,
    version: impl Fn(&T) -> u32,
) -> Result<T, String> {
    if bytes.len() > limit {
        return Err(format!("{what}: {} bytes, more than {limit}", bytes.len()));
    }
    let t: T = serde_json::from_slice(bytes).map_err(|e| format!("{what}: {e}"))?;
    let v = version(&t);
    if v != PROTOCOL_VERSION {
        return Err(format!(
            "{what}: protocol version {v}, this server speaks {PROTOCOL_VERSION}"
        ));
    }
    Ok(t)
}

/// Whether `name` is a usable actor name: 1 to [`MAX_ACTOR_NAME`]
/// characters of `[A-Za-z0-9_.-]` (one key chunk, no wildcards).
pub fn valid_actor_name(name: &str) -> bool {
    (1..=MAX_ACTOR_NAME).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_.-".contains(&b))
}
