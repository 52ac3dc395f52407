//! The in-process bounds a hand-off is compared with:
//!
//! - `memcpy`: copying the encoded chunk into a preallocated buffer, the
//!   one copy no hand-off avoids (the sender writes the message once);
//! - `encode+view`: encoding the chunk into a preallocated buffer and
//!   validating it in place with [`view_chunk`], the work both ends of a
//!   hand-off do with no transport between them.
//!
//! Each iteration is timed (its duration is the row's "latency") and the
//! iterations per second of the same loop are its throughput.

use std::hint::black_box;
use std::time::{Duration, Instant};

use super::payload::ChunkShape;
use super::stats::{AlignedBuf, LatencyStats};
use super::{BenchError, Throughput};
use striker_proto::codec::{Encode, view_chunk};

/// One bound at one size: per-iteration durations and the rate of the loop.
pub(crate) struct BoundFigures {
    pub(crate) latency: LatencyStats,
    pub(crate) throughput: Throughput,
}

/// Runs `step` for at least `seconds` and `min_iters` iterations.
fn measure(bytes: usize, seconds: f64, min_iters: usize, mut step: impl FnMut()) -> BoundFigures {
    for _ in 0..3 {
        step();
    }
    let budget = Duration::from_secs_f64(seconds);
    let mut times = Vec::new();
    let start = Instant::now();
    while times.len() < min_iters || start.elapsed() < budget {
        let t = Instant::now();
        step();
        times.push(t.elapsed());
    }
    let total = start.elapsed().as_secs_f64();
    let messages = times.len() as u64;
    BoundFigures {
        latency: LatencyStats::of(&mut times).expect("at least one iteration"),
        throughput: Throughput::of(messages, bytes, total),
    }
}

/// `memcpy` at `shape`'s size.
pub(crate) fn memcpy(shape: ChunkShape, seconds: f64, min_iters: usize) -> BoundFigures {
    let src = shape.chunk().encode_to_vec();
    let mut dst = AlignedBuf::new(src.len());
    let len = src.len();
    measure(len, seconds, min_iters, || {
        let out = dst.bytes_mut(len);
        out.copy_from_slice(black_box(&src));
        black_box(out);
    })
}

/// `encode+view` at `shape`'s size.
pub(crate) fn encode_view(
    shape: ChunkShape,
    seconds: f64,
    min_iters: usize,
) -> Result<BoundFigures, BenchError> {
    let chunk = shape.chunk();
    let len = chunk.encoded_len();
    let mut dst = AlignedBuf::new(len);
    // One checked round first, so the timed loop's views cannot fail.
    chunk.encode_into(dst.bytes_mut(len));
    view_chunk(dst.bytes()).map_err(|e| BenchError::Invalid {
        transport: "encode+view",
        reason: e.to_string(),
    })?;
    Ok(measure(len, seconds, min_iters, || {
        chunk.encode_into(black_box(dst.bytes_mut(len)));
        let view = view_chunk(black_box(dst.bytes()));
        black_box(view.map(|v| v.samples()).unwrap_or(0));
    }))
}
