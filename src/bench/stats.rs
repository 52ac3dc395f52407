//! Order statistics of measured durations, and the aligned scratch buffer
//! the receivers copy misaligned messages into.

use serde::{Deserialize, Serialize};
use std::time::Duration;

/// Median, 99th percentile and extremes of a set of durations, µs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LatencyStats {
    pub median_us: f64,
    /// The nearest-rank 99th percentile (the largest sample below 100).
    pub p99_us: f64,
    pub min_us: f64,
    pub max_us: f64,
    /// Durations measured.
    pub samples: usize,
}

impl LatencyStats {
    /// `None` for no samples.
    pub fn of(samples: &mut [Duration]) -> Option<LatencyStats> {
        if samples.is_empty() {
            return None;
        }
        samples.sort_unstable();
        let n = samples.len();
        let us = |d: Duration| d.as_secs_f64() * 1e6;
        let rank = |q: f64| ((q * n as f64).ceil() as usize).clamp(1, n) - 1;
        let median = if n % 2 == 1 {
            us(samples[n / 2])
        } else {
            (us(samples[n / 2 - 1]) + us(samples[n / 2])) / 2.0
        };
        Some(LatencyStats {
            median_us: median,
            p99_us: us(samples[rank(0.99)]),
            min_us: us(samples[0]),
            max_us: us(samples[n - 1]),
            samples: n,
        })
    }
}

/// A byte buffer whose start is 8-aligned (backed by `u64`s).
pub(crate) struct AlignedBuf {
    words: Vec<u64>,
    len: usize,
}

impl AlignedBuf {
    pub(crate) fn new(len: usize) -> AlignedBuf {
        AlignedBuf {
            // Written once so that no first-touch page fault is timed.
            words: vec![1; len.div_ceil(8)],
            len,
        }
    }

    /// The first `len` bytes, growing the buffer if needed.
    pub(crate) fn bytes_mut(&mut self, len: usize) -> &mut [u8] {
        if len > self.words.len() * 8 {
            self.words.resize(len.div_ceil(8), 1);
        }
        self.len = len;
        &mut bytemuck::cast_slice_mut(&mut self.words)[..len]
    }

    pub(crate) fn bytes(&self) -> &[u8] {
        &bytemuck::cast_slice(&self.words)[..self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_one_to_a_hundred() {
        let mut d: Vec<Duration> = (1..=100).map(Duration::from_micros).collect();
        d.reverse();
        let s = LatencyStats::of(&mut d).unwrap();
        assert_eq!(s.samples, 100);
        assert!((s.median_us - 50.5).abs() < 1e-9, "{s:?}");
        assert!((s.p99_us - 99.0).abs() < 1e-9, "{s:?}");
        assert!((s.min_us - 1.0).abs() < 1e-9 && (s.max_us - 100.0).abs() < 1e-9);
    }

    #[test]
    fn one_sample_is_every_statistic() {
        let s = LatencyStats::of(&mut [Duration::from_micros(7)]).unwrap();
        assert_eq!((s.median_us, s.p99_us, s.samples), (7.0, 7.0, 1));
        assert!(LatencyStats::of(&mut []).is_none());
    }

    #[test]
    fn aligned_buffers_start_on_eight_bytes() {
        let mut b = AlignedBuf::new(10);
        assert_eq!(b.bytes_mut(10).as_ptr() as usize % 8, 0);
        assert_eq!(b.bytes_mut(100).len(), 100);
        assert_eq!(b.bytes().len(), 100);
    }
}
