//! Why a decoder refused its input: what was wrong ([`DecodeErrorKind`]),
//! in which message, which field and at which byte offset.

use std::fmt;

use crate::messages::MessageKind;

/// A refused input. `Display` reads like
/// `TrajectoryChunk: field obs at byte 96: element 3 is not finite (NaN)`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}: field {field} at byte {offset}: {kind}", MessageName(*.message))]
pub struct DecodeError {
    pub kind: DecodeErrorKind,
    /// The message being decoded; `None` while its header is not yet known
    /// to be valid.
    pub message: Option<MessageKind>,
    /// The field at fault, as the layout table of [`crate::codec`] names it
    /// (`header.magic`, `obs`, `manifest.shape`, ...).
    pub field: &'static str,
    /// Byte offset of the field (or of the bad element) from the start of
    /// the message.
    pub offset: usize,
}

/// What was wrong. Lengths are in bytes unless the variant says otherwise.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeErrorKind {
    /// The input ends before the field does.
    #[error("truncated: needs {needed} bytes, the input has {have}")]
    Truncated { needed: u64, have: u64 },
    /// The first four bytes are not `STRK`.
    #[error("bad magic {found:?}, expected \"STRK\"")]
    BadMagic { found: [u8; 4] },
    #[error("schema version {found}, this decoder reads version {expected}")]
    WrongVersion { found: u16, expected: u16 },
    #[error("unknown message kind {0}")]
    UnknownKind(u16),
    /// A valid message of another kind than the decoder reads.
    #[error("expected a {expected:?} message, found {found:?}")]
    WrongKind {
        expected: MessageKind,
        found: MessageKind,
    },
    /// A count or length beyond its [`crate::codec::DecodeLimits`] (or
    /// beyond what the rest of the message allows).
    #[error("claims {claimed}, more than the limit of {limit}")]
    AbsurdLength { claimed: u64, limit: u64 },
    /// Sizes computed from the header overflow 64 bits.
    #[error("sizes overflow 64 bits")]
    Overflow,
    /// A count that must be at least 1 is 0 (a chunk's steps or envs).
    #[error("is 0, must be at least 1")]
    Zero,
    /// An array's length disagrees with the shape the header gives it.
    #[error("has {found} elements, expected {expected}")]
    ShapeMismatch { found: u64, expected: u64 },
    /// Bytes after the end of the message.
    #[error("{extra} bytes after the end of the message")]
    TrailingBytes { extra: u64 },
    /// NaN or ±Inf in a float field; `index` counts elements of the field.
    #[error("element {index} is not finite ({value})")]
    NonFinite { index: usize, value: f32 },
    #[error("string is not UTF-8 (valid up to byte {valid_up_to} of it)")]
    BadUtf8 { valid_up_to: usize },
    /// A flag byte/word other than 0 or 1, or a flags word with unknown bits.
    #[error("invalid flag value {value}")]
    InvalidFlag { value: u32 },
    /// Padding or a reserved field is not zero.
    #[error("padding byte is {value:#04x}, must be 0")]
    NonZeroPadding { value: u8 },
    /// A tensor's floats lie outside the weights.
    #[error("tensor {index} spans floats {start}..{end} of {len} weights")]
    OutOfBounds {
        index: usize,
        start: u64,
        end: u64,
        len: u64,
    },
    /// Two tensors share weights.
    #[error("tensor {index} overlaps tensor {other}")]
    Overlap { index: usize, other: usize },
    /// Two tensors have the same name.
    #[error("tensor {index} has the same name as tensor {other}")]
    DuplicateName { index: usize, other: usize },
    /// A value outside the range its field allows.
    #[error("{value} is outside {range}")]
    OutOfRange { value: f64, range: &'static str },
    /// A zero-copy view needs the input aligned to `required` bytes.
    #[error("input at address {address:#x} is not {required}-byte aligned (use the owned decoder)")]
    Misaligned { address: usize, required: usize },
}

impl DecodeError {
    pub(crate) fn new(
        kind: DecodeErrorKind,
        message: Option<MessageKind>,
        field: &'static str,
        offset: usize,
    ) -> Self {
        Self {
            kind,
            message,
            field,
            offset,
        }
    }
}

/// Formats the message name of an error, "message" while unknown.
struct MessageName(Option<MessageKind>);

impl fmt::Display for MessageName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(kind) => write!(f, "{kind:?}"),
            None => f.write_str("message"),
        }
    }
}
