//! The [`Encode`] trait and the cursor types the per-message codecs share:
//! a [`Writer`] that lays fields out 8-byte padded, and a [`Reader`] that
//! takes them back, checking every claimed length against the bytes that
//! are really there before touching (or allocating) anything.

use bytemuck::Pod;

use super::error::{DecodeError, DecodeErrorKind};
use super::header::{HEADER_LEN, MessageHeader};
use crate::messages::MessageKind;

/// A message that can be written in the byte layout of [`crate::codec`].
pub trait Encode {
    /// Bytes of the encoded message, header included; a multiple of 8.
    fn encoded_len(&self) -> usize;

    /// Writes the message into `buf`, every byte of it (padding is zeroed,
    /// so a reused buffer is fine). Any alignment works.
    ///
    /// # Panics
    /// If `buf.len() != self.encoded_len()`, or (chunks) if an array's length
    /// disagrees with the shape the chunk's fields give it.
    fn encode_into(&self, buf: &mut [u8]);

    /// The encoded message in a new buffer.
    fn encode_to_vec(&self) -> Vec<u8> {
        let mut buf = vec![0; self.encoded_len()];
        self.encode_into(&mut buf);
        buf
    }
}

/// Rounds `n` up to a multiple of 8.
pub(crate) const fn pad8(n: usize) -> usize {
    n.div_ceil(8) * 8
}

/// Writes a message front to back into a buffer of exactly its length.
pub(crate) struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
}

impl<'a> Writer<'a> {
    /// Starts a `kind` message whose encoded length is `buf.len()`, writing
    /// its header.
    pub fn new(buf: &'a mut [u8], kind: MessageKind, encoded_len: usize) -> Self {
        assert_eq!(
            buf.len(),
            encoded_len,
            "encode_into: buffer of {} bytes for a {kind:?} message of {encoded_len}",
            buf.len()
        );
        let mut w = Self { buf, pos: 0 };
        let body_len = (encoded_len - HEADER_LEN) as u64;
        w.pod(&MessageHeader::new(kind, body_len));
        w
    }

    pub fn bytes(&mut self, b: &[u8]) {
        self.buf[self.pos..self.pos + b.len()].copy_from_slice(b);
        self.pos += b.len();
    }

    pub fn pod<T: Pod>(&mut self, v: &T) {
        self.bytes(bytemuck::bytes_of(v));
    }

    pub fn slice<T: Pod>(&mut self, v: &[T]) {
        self.bytes(bytemuck::cast_slice(v));
    }

    /// Zeroes up to the next multiple of 8.
    pub fn pad(&mut self) {
        let end = pad8(self.pos);
        self.buf[self.pos..end].fill(0);
        self.pos = end;
    }

    /// An array then its padding.
    pub fn padded<T: Pod>(&mut self, v: &[T]) {
        self.slice(v);
        self.pad();
    }

    /// Checks that the message filled the buffer exactly.
    pub fn finish(self) {
        assert_eq!(self.pos, self.buf.len(), "encoder wrote a wrong length");
    }
}

/// Reads the body of a message whose header [`super::header::check_header`]
/// has accepted (so the input is exactly the message).
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    message: MessageKind,
}

impl<'a> Reader<'a> {
    /// A reader positioned after the header.
    pub fn new(bytes: &'a [u8], message: MessageKind) -> Self {
        Self {
            bytes,
            pos: HEADER_LEN,
            message,
        }
    }

    pub fn pos(&self) -> usize {
        self.pos
    }

    pub fn remaining(&self) -> u64 {
        (self.bytes.len() - self.pos) as u64
    }

    pub fn err(&self, kind: DecodeErrorKind, field: &'static str, offset: usize) -> DecodeError {
        DecodeError::new(kind, Some(self.message), field, offset)
    }

    /// The error of a field that needs `needed` more bytes from here than
    /// are left.
    pub fn truncated(&self, needed: u64, field: &'static str) -> DecodeError {
        let kind = DecodeErrorKind::Truncated {
            needed: (self.pos as u64).saturating_add(needed),
            have: self.bytes.len() as u64,
        };
        self.err(kind, field, self.pos)
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: u64, field: &'static str) -> Result<&'a [u8], DecodeError> {
        if n > self.remaining() {
            return Err(self.truncated(n, field));
        }
        let b = &self.bytes[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(b)
    }

    /// A plain struct, copied out (any alignment).
    pub fn pod<T: Pod>(&mut self, field: &'static str) -> Result<T, DecodeError> {
        let b = self.take(size_of::<T>() as u64, field)?;
        Ok(bytemuck::pod_read_unaligned(b))
    }

    /// Skips to the next multiple of 8, checking the padding is zero.
    pub fn pad(&mut self, field: &'static str) -> Result<(), DecodeError> {
        let start = self.pos;
        let pad = self.take((pad8(start) - start) as u64, field)?;
        check_zero(self, pad, field, start)
    }

    /// `n` bytes then their padding.
    pub fn padded(&mut self, n: u64, field: &'static str) -> Result<&'a [u8], DecodeError> {
        let b = self.take(n, field)?;
        self.pad(field)?;
        Ok(b)
    }

    /// `count` finite f32s (returned as their bytes) then their padding.
    pub fn floats(&mut self, count: u64, field: &'static str) -> Result<&'a [u8], DecodeError> {
        let start = self.pos;
        let len = count.checked_mul(4).ok_or_else(|| self.overflow(field))?;
        let b = self.padded(len, field)?;
        check_finite(self, b, 4, field, start)?;
        Ok(b)
    }

    /// A UTF-8 string of `len` bytes then its padding.
    pub fn string(&mut self, len: u32, field: &'static str) -> Result<&'a str, DecodeError> {
        let start = self.pos;
        let b = self.padded(len as u64, field)?;
        std::str::from_utf8(b).map_err(|e| {
            let valid_up_to = e.valid_up_to();
            let kind = DecodeErrorKind::BadUtf8 { valid_up_to };
            self.err(kind, field, start + valid_up_to)
        })
    }

    pub fn overflow(&self, field: &'static str) -> DecodeError {
        self.err(DecodeErrorKind::Overflow, field, self.pos)
    }

    /// Checks the whole message was read.
    pub fn finish(&self) -> Result<(), DecodeError> {
        match self.remaining() {
            0 => Ok(()),
            extra => {
                let kind = DecodeErrorKind::TrailingBytes { extra };
                Err(self.err(kind, "body", self.pos))
            }
        }
    }
}

/// Fails on the first non-zero byte of `b` (which starts at `offset`).
pub(crate) fn check_zero(
    r: &Reader<'_>,
    b: &[u8],
    field: &'static str,
    offset: usize,
) -> Result<(), DecodeError> {
    match b.iter().position(|&v| v != 0) {
        None => Ok(()),
        Some(i) => {
            let kind = DecodeErrorKind::NonZeroPadding { value: b[i] };
            Err(r.err(kind, field, offset + i))
        }
    }
}

/// Fails on the first NaN/Inf among the f32s in `b`, which starts at
/// `offset`; the f32s sit every `stride` bytes (4: a plain array; 8: the
/// returns of episode records).
pub(crate) fn check_finite(
    r: &Reader<'_>,
    b: &[u8],
    stride: usize,
    field: &'static str,
    offset: usize,
) -> Result<(), DecodeError> {
    let value = |c: &[u8]| f32::from_ne_bytes([c[0], c[1], c[2], c[3]]);
    let chunks = b.chunks_exact(stride);
    if chunks.clone().all(|c| value(c).is_finite()) {
        return Ok(());
    }
    let (index, value) = chunks
        .map(value)
        .enumerate()
        .find(|(_, v)| !v.is_finite())
        .expect("a non-finite element");
    let kind = DecodeErrorKind::NonFinite { index, value };
    Err(r.err(kind, field, offset + index * stride))
}

/// Copies f32s (or any plain values) out of bytes of any alignment.
pub(crate) fn to_vec<T: Pod>(b: &[u8]) -> Vec<T> {
    let mut v = vec![T::zeroed(); b.len() / size_of::<T>()];
    bytemuck::cast_slice_mut::<T, u8>(&mut v).copy_from_slice(b);
    v
}
