//! The 16-byte header every message starts with, and the limits a decoder
//! holds claimed sizes to.

use bytemuck::{Pod, Zeroable};

use super::error::{DecodeError, DecodeErrorKind};
use crate::messages::{MessageKind, SCHEMA_VERSION};

/// The first four bytes of every message.
pub const MAGIC: [u8; 4] = *b"STRK";

/// The first bytes of every message (offsets 0..16, native = little
/// endian). The whole message is `HEADER_LEN + body_len` bytes.
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy, Debug, PartialEq, Eq)]
pub struct MessageHeader {
    /// [`MAGIC`], `b"STRK"`.
    pub magic: [u8; 4],
    /// [`SCHEMA_VERSION`].
    pub schema_version: u16,
    /// A [`MessageKind`] as `u16`.
    pub kind: u16,
    /// Bytes after the header; a multiple of 8.
    pub body_len: u64,
}

/// Size of [`MessageHeader`].
pub const HEADER_LEN: usize = size_of::<MessageHeader>();

const _: () = assert!(HEADER_LEN == 16);

impl MessageHeader {
    /// The header of a `kind` message with `body_len` bytes of body, at the
    /// current schema version.
    pub fn new(kind: MessageKind, body_len: u64) -> Self {
        Self {
            magic: MAGIC,
            schema_version: SCHEMA_VERSION,
            kind: kind as u16,
            body_len,
        }
    }
}

/// Bounds on what a decoder accepts, whatever the input claims. Every size
/// is also checked against the input's actual length before anything is
/// allocated, so the limits bound the work a valid-looking message can ask
/// for, not memory safety.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DecodeLimits {
    /// Whole message, header included. Default 256 MiB.
    pub max_message_bytes: u64,
    /// Environments `N` of a chunk. Default 2^20.
    pub max_envs: u32,
    /// Steps `T` of a chunk. Default 2^20.
    pub max_steps: u32,
    /// Each of a chunk's `obs_dim`, `action_dim`, `dist_dim`,
    /// `log_std_len`. Default 2^20.
    pub max_dims: u32,
    /// Metadata entries and manifest entries of a snapshot, each. Default
    /// 2^16.
    pub max_entries: u32,
    /// Bytes of any one string. Default 2^16.
    pub max_string_bytes: u32,
    /// Dimensions of a tensor's shape. Default 8.
    pub max_rank: u32,
}

impl Default for DecodeLimits {
    fn default() -> Self {
        Self {
            max_message_bytes: 256 << 20,
            max_envs: 1 << 20,
            max_steps: 1 << 20,
            max_dims: 1 << 20,
            max_entries: 1 << 16,
            max_string_bytes: 1 << 16,
            max_rank: 8,
        }
    }
}

/// Reads and checks the header only (magic, version, known kind) and
/// returns the kind; a league kind without a layout yet is returned as is.
pub fn peek_kind(bytes: &[u8]) -> Result<MessageKind, DecodeError> {
    read_header(bytes).map(|(_, kind)| kind)
}

fn read_header(bytes: &[u8]) -> Result<(MessageHeader, MessageKind), DecodeError> {
    let err = |kind, field, offset| DecodeError::new(kind, None, field, offset);
    let Some(head) = bytes.get(..HEADER_LEN) else {
        let kind = DecodeErrorKind::Truncated {
            needed: HEADER_LEN as u64,
            have: bytes.len() as u64,
        };
        return Err(err(kind, "header", 0));
    };
    let header: MessageHeader = bytemuck::pod_read_unaligned(head);
    if header.magic != MAGIC {
        let found = header.magic;
        return Err(err(DecodeErrorKind::BadMagic { found }, "header.magic", 0));
    }
    if header.schema_version != SCHEMA_VERSION {
        let kind = DecodeErrorKind::WrongVersion {
            found: header.schema_version,
            expected: SCHEMA_VERSION,
        };
        return Err(err(kind, "header.schema_version", 4));
    }
    let Some(kind) = MessageKind::from_u16(header.kind) else {
        let kind = DecodeErrorKind::UnknownKind(header.kind);
        return Err(err(kind, "header.kind", 6));
    };
    Ok((header, kind))
}

/// Checks the header of a message the caller expects to be `expected` and
/// that the input is exactly the message's length.
pub(crate) fn check_header(
    bytes: &[u8],
    expected: MessageKind,
    limits: &DecodeLimits,
) -> Result<(), DecodeError> {
    let (header, found) = read_header(bytes)?;
    if expected != found {
        let kind = DecodeErrorKind::WrongKind { expected, found };
        return Err(DecodeError::new(kind, Some(expected), "header.kind", 6));
    }
    let err = |kind, field, offset| DecodeError::new(kind, Some(found), field, offset);
    let total = header.body_len.checked_add(HEADER_LEN as u64);
    let limit = limits.max_message_bytes;
    let total = match total {
        Some(total) if total <= limit => total,
        _ => {
            let claimed = total.unwrap_or(u64::MAX);
            let kind = DecodeErrorKind::AbsurdLength { claimed, limit };
            return Err(err(kind, "header.body_len", 8));
        }
    };
    let have = bytes.len() as u64;
    if have < total {
        let kind = DecodeErrorKind::Truncated {
            needed: total,
            have,
        };
        return Err(err(kind, "body", HEADER_LEN));
    }
    if have > total {
        let kind = DecodeErrorKind::TrailingBytes {
            extra: have - total,
        };
        return Err(err(kind, "body", total as usize));
    }
    Ok(())
}
