//! Decoding a [`TrajectoryChunk`]: the whole size is computed from the
//! header with checked arithmetic and compared with the input's length
//! before any array is read; then every array is checked (finite floats,
//! 0/1 flags, zero padding) and borrowed by [`super::view_chunk`], whose
//! view [`decode_chunk`] copies out.

use super::chunk::{ARRAYS, ChunkHeader, Elem, body_len, counts};
use super::error::{DecodeError, DecodeErrorKind};
use super::header::{DecodeLimits, HEADER_LEN, check_header};
use super::view::{VIEW_ALIGN, view_chunk_with};
use super::wire::{Reader, check_finite};
use crate::messages::{MessageKind, TrajectoryChunk};

/// A validated chunk's header and the bytes of each of its [`ARRAYS`]
/// (any alignment).
pub(crate) struct ChunkParts<'a> {
    pub header: ChunkHeader,
    pub arrays: [&'a [u8]; 14],
}

/// Validates a whole chunk message.
pub(crate) fn parse_chunk<'a>(
    bytes: &'a [u8],
    limits: &DecodeLimits,
) -> Result<ChunkParts<'a>, DecodeError> {
    check_header(bytes, MessageKind::TrajectoryChunk, limits)?;
    let mut r = Reader::new(bytes, MessageKind::TrajectoryChunk);
    let h: ChunkHeader = r.pod("chunk_header")?;
    check_chunk_header(&r, &h, limits)?;
    let needed =
        body_len(&h).ok_or_else(|| r.err(DecodeErrorKind::Overflow, "chunk_header", 16))?;
    let have = (bytes.len() - HEADER_LEN) as u64;
    if needed > have {
        let kind = DecodeErrorKind::Truncated {
            needed: HEADER_LEN as u64 + needed,
            have: bytes.len() as u64,
        };
        return Err(r.err(kind, "chunk_header", HEADER_LEN));
    }
    if needed < have {
        let kind = DecodeErrorKind::TrailingBytes {
            extra: have - needed,
        };
        return Err(r.err(kind, "body", HEADER_LEN + needed as usize));
    }
    let counts = counts(&h).expect("checked by body_len");
    let mut arrays = [&[][..]; 14];
    for (out, ((field, elem), count)) in arrays.iter_mut().zip(ARRAYS.into_iter().zip(counts)) {
        let start = r.pos();
        *out = match elem {
            Elem::U32 => r.padded(4 * count, field)?,
            Elem::F32 => r.floats(count, field)?,
            Elem::Flag => flags(&mut r, count, field)?,
            Elem::Episode => {
                let b = r.padded(8 * count, field)?;
                check_finite(&r, b, 8, field, start)?;
                b
            }
        };
    }
    r.finish()?;
    Ok(ChunkParts { header: h, arrays })
}

fn check_chunk_header(
    r: &Reader<'_>,
    h: &ChunkHeader,
    limits: &DecodeLimits,
) -> Result<(), DecodeError> {
    let at = |field_offset: usize| HEADER_LEN + field_offset;
    if h.flags != 0 {
        let kind = DecodeErrorKind::InvalidFlag { value: h.flags };
        return Err(r.err(kind, "chunk_header.flags", at(56)));
    }
    let counts = [
        ("chunk_header.steps", at(4), h.steps, limits.max_steps, true),
        (
            "chunk_header.num_envs",
            at(32),
            h.num_envs,
            limits.max_envs,
            true,
        ),
        (
            "chunk_header.obs_dim",
            at(36),
            h.obs_dim,
            limits.max_dims,
            false,
        ),
        (
            "chunk_header.action_dim",
            at(40),
            h.action_dim,
            limits.max_dims,
            false,
        ),
        (
            "chunk_header.dist_dim",
            at(44),
            h.dist_dim,
            limits.max_dims,
            false,
        ),
        (
            "chunk_header.extras_dim",
            at(60),
            h.extras_dim,
            limits.max_dims,
            false,
        ),
    ];
    for (field, offset, value, limit, nonzero) in counts {
        if nonzero && value == 0 {
            return Err(r.err(DecodeErrorKind::Zero, field, offset));
        }
        if value > limit {
            let kind = DecodeErrorKind::AbsurdLength {
                claimed: value as u64,
                limit: limit as u64,
            };
            return Err(r.err(kind, field, offset));
        }
    }
    if h.log_std_len != 0 && h.log_std_len != h.action_dim {
        let kind = DecodeErrorKind::ShapeMismatch {
            found: h.log_std_len as u64,
            expected: h.action_dim as u64,
        };
        return Err(r.err(kind, "chunk_header.log_std_len", at(48)));
    }
    let samples = h.steps as u64 * h.num_envs as u64;
    if h.num_episodes as u64 > samples {
        let kind = DecodeErrorKind::AbsurdLength {
            claimed: h.num_episodes as u64,
            limit: samples,
        };
        return Err(r.err(kind, "chunk_header.num_episodes", at(52)));
    }
    Ok(())
}

/// `count` flag bytes, each 0 or 1, then their padding.
fn flags<'a>(r: &mut Reader<'a>, count: u64, field: &'static str) -> Result<&'a [u8], DecodeError> {
    let start = r.pos();
    let b = r.padded(count, field)?;
    if let Some(i) = b.iter().position(|&v| v > 1) {
        let kind = DecodeErrorKind::InvalidFlag { value: b[i] as u32 };
        return Err(r.err(kind, field, start + i));
    }
    Ok(b)
}

/// Decodes a chunk under [`DecodeLimits::default`]; any alignment.
pub fn decode_chunk(bytes: &[u8]) -> Result<TrajectoryChunk, DecodeError> {
    decode_chunk_with(bytes, &DecodeLimits::default())
}

/// Decodes a chunk under `limits`; any alignment. The validated view of
/// the input is copied out; an input not aligned for the view is first
/// validated in place (so a refused one allocates nothing), then copied to
/// an aligned buffer.
pub fn decode_chunk_with(
    bytes: &[u8],
    limits: &DecodeLimits,
) -> Result<TrajectoryChunk, DecodeError> {
    if (bytes.as_ptr() as usize).is_multiple_of(VIEW_ALIGN) {
        return view_chunk_with(bytes, limits).map(|v| v.to_owned());
    }
    parse_chunk(bytes, limits)?;
    let mut words = vec![0u32; bytes.len().div_ceil(4)];
    let aligned = &mut bytemuck::cast_slice_mut::<u32, u8>(&mut words)[..bytes.len()];
    aligned.copy_from_slice(bytes);
    view_chunk_with(aligned, limits).map(|v| v.to_owned())
}
