//! [`PolicySnapshot`]: a fixed [`PolicyHeader`], the weights (first, so
//! they sit 8-aligned at a fixed offset), then the metadata strings and the
//! manifest entries (layout table in [`crate::codec`]).

use bytemuck::{Pod, Zeroable};

use super::error::{DecodeError, DecodeErrorKind};
use super::header::{DecodeLimits, HEADER_LEN, check_header};
use super::wire::{Encode, Reader, Writer, pad8, to_vec};
use crate::messages::{MessageKind, PolicySnapshot, TensorEntry};

/// The fixed part of a snapshot's body (message offsets 16..48).
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy, Debug, PartialEq, Eq)]
pub struct PolicyHeader {
    pub version: u64,
    pub learner_run_id: u64,
    /// Floats of `weights`.
    pub num_weights: u64,
    pub num_metadata: u32,
    pub num_tensors: u32,
}

/// Size of [`PolicyHeader`].
pub const POLICY_HEADER_LEN: usize = size_of::<PolicyHeader>();
const _: () = assert!(POLICY_HEADER_LEN == 32);

/// A metadata entry's lengths; the key then the value follow, each padded.
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy)]
struct MetadataHeader {
    key_len: u32,
    value_len: u32,
}

/// A manifest entry's fixed part; `rank` u32 dims then the name follow,
/// each padded.
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy)]
struct TensorHeader {
    name_len: u32,
    rank: u32,
    offset: u64,
}

fn len_u32(n: usize, what: &str) -> u32 {
    u32::try_from(n).unwrap_or_else(|_| panic!("PolicySnapshot: {what} of {n} exceeds u32"))
}

impl Encode for PolicySnapshot {
    fn encoded_len(&self) -> usize {
        let meta: usize = (self.metadata.iter())
            .map(|(k, v)| 8 + pad8(k.len()) + pad8(v.len()))
            .sum();
        let manifest: usize = (self.manifest.iter())
            .map(|t| 16 + pad8(4 * t.shape.len()) + pad8(t.name.len()))
            .sum();
        HEADER_LEN + POLICY_HEADER_LEN + pad8(4 * self.weights.len()) + meta + manifest
    }

    fn encode_into(&self, buf: &mut [u8]) {
        let mut w = Writer::new(buf, MessageKind::PolicySnapshot, self.encoded_len());
        w.pod(&PolicyHeader {
            version: self.version,
            learner_run_id: self.learner_run_id,
            num_weights: self.weights.len() as u64,
            num_metadata: len_u32(self.metadata.len(), "metadata count"),
            num_tensors: len_u32(self.manifest.len(), "tensor count"),
        });
        w.padded(&self.weights);
        for (key, value) in &self.metadata {
            w.pod(&MetadataHeader {
                key_len: len_u32(key.len(), "metadata key"),
                value_len: len_u32(value.len(), "metadata value"),
            });
            w.padded(key.as_bytes());
            w.padded(value.as_bytes());
        }
        for t in &self.manifest {
            w.pod(&TensorHeader {
                name_len: len_u32(t.name.len(), "tensor name"),
                rank: len_u32(t.shape.len(), "tensor rank"),
                offset: t.offset,
            });
            w.padded(&t.shape);
            w.padded(t.name.as_bytes());
        }
        w.finish();
    }
}

/// Decodes a snapshot under [`DecodeLimits::default`].
pub fn decode_policy(bytes: &[u8]) -> Result<PolicySnapshot, DecodeError> {
    decode_policy_with(bytes, &DecodeLimits::default())
}

/// Decodes a snapshot under `limits`: sizes, UTF-8, finite weights, and a
/// manifest whose tensors lie inside the weights, do not overlap and have
/// distinct names.
pub fn decode_policy_with(
    bytes: &[u8],
    limits: &DecodeLimits,
) -> Result<PolicySnapshot, DecodeError> {
    check_header(bytes, MessageKind::PolicySnapshot, limits)?;
    let mut r = Reader::new(bytes, MessageKind::PolicySnapshot);
    let h: PolicyHeader = r.pod("policy_header")?;
    for (field, offset, count) in [
        ("policy_header.num_metadata", 40, h.num_metadata),
        ("policy_header.num_tensors", 44, h.num_tensors),
    ] {
        check_limit(&r, count as u64, limits.max_entries as u64, field, offset)?;
    }
    // The least the header's counts need, before anything is allocated.
    let least = (h.num_weights.checked_mul(4))
        .and_then(|w| w.checked_add(8 * h.num_metadata as u64 + 16 * h.num_tensors as u64))
        .ok_or_else(|| r.overflow("policy_header.num_weights"))?;
    if least > r.remaining() {
        return Err(r.truncated(least, "policy_header"));
    }
    let weights = to_vec(r.floats(h.num_weights, "weights")?);
    let mut metadata = Vec::with_capacity(h.num_metadata as usize);
    for _ in 0..h.num_metadata {
        let m: MetadataHeader = r.pod("metadata")?;
        let key = string(&mut r, m.key_len, limits, "metadata.key")?;
        let value = string(&mut r, m.value_len, limits, "metadata.value")?;
        metadata.push((key, value));
    }
    let mut manifest = Vec::with_capacity(h.num_tensors as usize);
    let mut entry_offsets = Vec::with_capacity(h.num_tensors as usize);
    for _ in 0..h.num_tensors {
        entry_offsets.push(r.pos());
        let t: TensorHeader = r.pod("manifest")?;
        let rank_at = r.pos() - 12;
        check_limit(
            &r,
            t.rank as u64,
            limits.max_rank as u64,
            "manifest.rank",
            rank_at,
        )?;
        let shape = to_vec(r.padded(4 * t.rank as u64, "manifest.shape")?);
        let name = string(&mut r, t.name_len, limits, "manifest.name")?;
        manifest.push(TensorEntry {
            name,
            shape,
            offset: t.offset,
        });
    }
    r.finish()?;
    check_manifest(&r, &manifest, &entry_offsets, h.num_weights)?;
    Ok(PolicySnapshot {
        version: h.version,
        learner_run_id: h.learner_run_id,
        metadata,
        manifest,
        weights,
    })
}

fn check_limit(
    r: &Reader<'_>,
    claimed: u64,
    limit: u64,
    field: &'static str,
    offset: usize,
) -> Result<(), DecodeError> {
    if claimed > limit {
        let kind = DecodeErrorKind::AbsurdLength { claimed, limit };
        return Err(r.err(kind, field, offset));
    }
    Ok(())
}

fn string(
    r: &mut Reader<'_>,
    len: u32,
    limits: &DecodeLimits,
    field: &'static str,
) -> Result<String, DecodeError> {
    let at = r.pos();
    check_limit(r, len as u64, limits.max_string_bytes as u64, field, at)?;
    r.string(len, field).map(str::to_owned)
}

/// Each tensor inside the `num_weights` floats, no two sharing a float or a
/// name; `at[i]` is the byte offset of entry `i` for the errors.
fn check_manifest(
    r: &Reader<'_>,
    manifest: &[TensorEntry],
    at: &[usize],
    num_weights: u64,
) -> Result<(), DecodeError> {
    let mut spans = Vec::with_capacity(manifest.len());
    for (index, t) in manifest.iter().enumerate() {
        let numel = (t.shape.iter()).try_fold(1u64, |n, &d| n.checked_mul(d as u64));
        let end = numel.and_then(|n| t.offset.checked_add(n));
        let Some(end) = end else {
            return Err(r.err(DecodeErrorKind::Overflow, "manifest.shape", at[index]));
        };
        if end > num_weights {
            let kind = DecodeErrorKind::OutOfBounds {
                index,
                start: t.offset,
                end,
                len: num_weights,
            };
            return Err(r.err(kind, "manifest.offset", at[index] + 8));
        }
        if end > t.offset {
            spans.push((t.offset, end, index));
        }
    }
    spans.sort_unstable();
    for pair in spans.windows(2) {
        let ((_, end_a, a), (start_b, _, b)) = (pair[0], pair[1]);
        if start_b < end_a {
            let (index, other) = (a.max(b), a.min(b));
            let kind = DecodeErrorKind::Overlap { index, other };
            return Err(r.err(kind, "manifest.offset", at[index] + 8));
        }
    }
    let mut by_name: Vec<usize> = (0..manifest.len()).collect();
    by_name.sort_unstable_by(|&a, &b| manifest[a].name.cmp(&manifest[b].name).then(a.cmp(&b)));
    for pair in by_name.windows(2) {
        if manifest[pair[0]].name == manifest[pair[1]].name {
            let (index, other) = (pair[1], pair[0]);
            let kind = DecodeErrorKind::DuplicateName { index, other };
            return Err(r.err(kind, "manifest.name", at[index]));
        }
    }
    Ok(())
}
