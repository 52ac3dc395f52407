//! The transport benchmark: how fast a [`striker_proto::TrajectoryChunk`] gets
//! from an actor to the learner, per payload size, over iceoryx2 shared
//! memory and Zenoh on loopback, next to the copy every hand-off makes
//! (features `iceoryx2` and `zenoh`).
//!
//! [`run_transport_bench`] measures, for every size of
//! [`TransportBenchConfig::sizes`] (64 KiB, 1 MiB, 8 MiB by default):
//!
//! | row | latency | throughput |
//! |---|---|---|
//! | `memcpy` (in-process) | one copy of the encoded chunk into a preallocated buffer | copies/s of the same loop |
//! | `encode+view` (in-process) | encode into a preallocated buffer, then [`striker_proto::codec::view_chunk`] | iterations/s |
//! | `iceoryx2`, `zenoh` (threads or processes) | one-way = ping-pong round trip / 2, both ways a chunk of the size on a reliable channel | chunks/s streamed actor → learner, each validated by the learner |
//!
//! The transports' two ends are a learner end (trajectory subscriber,
//! control publisher for its answers; for Zenoh a session listening on
//! `127.0.0.1` at a free port) and an actor end (trajectory publisher,
//! control subscriber; for Zenoh a second session connecting to it), either in two threads of this
//! process or in this process and a child process started through a
//! [`ChildLauncher`] (what actors and the learner do). The protocol is in
//! [`pingpong`]'s docs; the payloads in [`payload`]. Each row also gives
//! its latency and throughput against the same size's `memcpy` row.
//!
//! ```no_run
//! use striker_proto::bench::{Placement, TransportBenchConfig, run_transport_bench};
//!
//! let config = TransportBenchConfig {
//!     sizes: vec![64 << 10],
//!     seconds: 0.2,
//!     placements: vec![Placement::Threads],
//!     ..Default::default()
//! };
//! let report = run_transport_bench(&config, None)?;
//! for row in &report.rows {
//!     println!("{} {}: {:.1} µs, {:.2} GB/s", row.transport, row.size, row.latency.median_us, row.throughput.gb_per_s);
//! }
//! # Ok::<(), striker_proto::bench::BenchError>(())
//! ```

mod bounds;
pub mod payload;
mod peers;
pub mod pingpong;
mod stats;

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

pub use payload::ChunkShape;
pub use peers::{ChildLauncher, run_child};
pub use stats::LatencyStats;
use striker_proto::transport::TransportError;

/// A transport the bench measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BenchTransport {
    Iceoryx2,
    Zenoh,
}

impl BenchTransport {
    pub fn name(self) -> &'static str {
        match self {
            BenchTransport::Iceoryx2 => "iceoryx2",
            BenchTransport::Zenoh => "zenoh",
        }
    }
}

/// Where a transport's actor end runs, relative to the learner end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// A second thread of this process.
    Threads,
    /// A child process (needs a [`ChildLauncher`]).
    Processes,
}

impl Placement {
    pub fn name(self) -> &'static str {
        match self {
            Placement::Threads => "threads",
            Placement::Processes => "processes",
        }
    }
}

impl FromStr for BenchTransport {
    type Err = BenchError;
    fn from_str(s: &str) -> Result<Self, BenchError> {
        match s {
            "iceoryx2" => Ok(BenchTransport::Iceoryx2),
            "zenoh" => Ok(BenchTransport::Zenoh),
            _ => Err(BenchError::Config {
                key: "transports",
                value: s.into(),
                reason: "expected iceoryx2 or zenoh",
            }),
        }
    }
}

impl FromStr for Placement {
    type Err = BenchError;
    fn from_str(s: &str) -> Result<Self, BenchError> {
        match s {
            "threads" => Ok(Placement::Threads),
            "processes" => Ok(Placement::Processes),
            _ => Err(BenchError::Config {
                key: "placements",
                value: s.into(),
                reason: "expected threads or processes",
            }),
        }
    }
}

/// What to measure and for how long.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransportBenchConfig {
    /// Payload sizes, bytes: each chunk's encoding is the size rounded down
    /// to 8 bytes ([`ChunkShape::for_bytes`]). 1 KiB to 64 MiB. Default
    /// 64 KiB, 1 MiB, 8 MiB.
    pub sizes: Vec<usize>,
    /// Seconds of each measurement: every latency phase, every streaming
    /// phase, every bound, per size (the total is about
    /// `seconds × sizes × (2 + 2 × transports × placements)`). Default 1.
    pub seconds: f64,
    /// Round trips (and streamed chunks, and bound iterations) measured at
    /// least, however long they take. Default 100 (a p99 of a hundred).
    pub min_round_trips: usize,
    /// Untimed round trips before each latency phase. Default 10.
    pub warmup: usize,
    /// Transports measured. Default iceoryx2, zenoh.
    pub transports: Vec<BenchTransport>,
    /// Placements of each transport's actor end. Default processes.
    pub placements: Vec<Placement>,
    /// Longest any one wait may take (an answer, the child's figures)
    /// before the bench fails, ms. Default 30000.
    pub timeout_ms: u64,
}

impl Default for TransportBenchConfig {
    fn default() -> Self {
        TransportBenchConfig {
            sizes: vec![64 << 10, 1 << 20, 8 << 20],
            seconds: 1.0,
            min_round_trips: 100,
            warmup: 10,
            transports: vec![BenchTransport::Iceoryx2, BenchTransport::Zenoh],
            placements: vec![Placement::Processes],
            timeout_ms: 30_000,
        }
    }
}

/// Smallest and largest payload sizes.
const MIN_SIZE: usize = 1 << 10;
const MAX_SIZE: usize = 64 << 20;

impl TransportBenchConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), BenchError> {
        let err = |key, value: String, reason| Err(BenchError::Config { key, value, reason });
        if self.sizes.is_empty() {
            return err("sizes", "[]".into(), "needs at least one size");
        }
        if let Some(s) = self
            .sizes
            .iter()
            .find(|&&s| !(MIN_SIZE..=MAX_SIZE).contains(&s))
        {
            return err("sizes", s.to_string(), "each size must be 1 KiB to 64 MiB");
        }
        if !(self.seconds > 0.0 && self.seconds <= 3600.0) {
            return err("seconds", self.seconds.to_string(), "must be in (0, 3600]");
        }
        if self.min_round_trips == 0 {
            return err("min_round_trips", "0".into(), "must be at least 1");
        }
        if self.timeout_ms == 0 {
            return err("timeout_ms", "0".into(), "must be at least 1");
        }
        Ok(())
    }
}

/// Messages over time.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Throughput {
    pub messages: u64,
    pub seconds: f64,
    pub messages_per_s: f64,
    /// Payload bytes per second / 1e9.
    pub gb_per_s: f64,
}

impl Throughput {
    pub(crate) fn of(messages: u64, bytes: usize, seconds: f64) -> Throughput {
        let rate = messages as f64 / seconds;
        Throughput {
            messages,
            seconds,
            messages_per_s: rate,
            gb_per_s: rate * bytes as f64 / 1e9,
        }
    }
}

/// One measured row: a transport (or bound) at one size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchRow {
    /// `memcpy`, `encode+view`, `iceoryx2` or `zenoh`.
    pub transport: String,
    /// `in-process` (the bounds), `threads` or `processes`.
    pub placement: String,
    /// The size asked for, bytes.
    pub size: usize,
    /// The encoded chunk's bytes.
    pub bytes: usize,
    /// Samples `T·N` in the chunk.
    pub samples: usize,
    /// One-way hand-off (round trip / 2) for transports; one iteration for
    /// the bounds.
    pub latency: LatencyStats,
    pub throughput: Throughput,
    /// Median latency / the `memcpy` row's (≥ 1: times slower).
    pub latency_vs_memcpy: f64,
    /// GB/s / the `memcpy` row's (≤ 1: the fraction of the bound reached).
    pub throughput_vs_memcpy: f64,
    /// Chunks both ends validated in place with `view_chunk` (0 for the
    /// bounds, which validate all their iterations but do not count them).
    pub validated: u64,
    /// Of those, chunks that arrived misaligned and were copied first.
    pub realigned: u64,
}

/// Everything one run measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransportBenchReport {
    /// `release` or `debug` (the build of this library).
    pub profile: String,
    /// Cores this process may use.
    pub cpus: usize,
    /// 1, 5 and 15 minute load averages when the run started (Linux).
    pub load_average: Option<[f64; 3]>,
    pub config: TransportBenchConfig,
    /// Sizes in the configured order; per size the bounds, then each
    /// transport × placement.
    pub rows: Vec<BenchRow>,
}

/// Why a bench run failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("bench config: {key} = {value}: {reason}")]
    Config {
        key: &'static str,
        value: String,
        reason: &'static str,
    },
    #[error("{transport}: {what}: {source}")]
    Transport {
        transport: &'static str,
        what: String,
        #[source]
        source: TransportError,
    },
    #[error("{transport}: invalid bench message: {reason}")]
    Invalid {
        transport: &'static str,
        reason: String,
    },
    #[error("{transport}: no {what} within the bench timeout")]
    Timeout {
        transport: &'static str,
        what: String,
    },
    #[error(
        "{transport}: {sent} chunks of {bytes} bytes streamed, the learner validated {validated}"
    )]
    Lost {
        transport: &'static str,
        bytes: usize,
        sent: u64,
        validated: u64,
    },
    #[error("{transport}: the actor end stopped before the end of the bench")]
    PeerGone { transport: &'static str },
    #[error("{transport}: actor process: {reason}")]
    Child {
        transport: &'static str,
        reason: String,
    },
}

/// Parses a size: bytes, or a number with `K`, `M` or `G` (binary: `64K` =
/// 65536), e.g. `64K`, `1M`, `8M`, `4096`.
pub fn parse_size(s: &str) -> Result<usize, BenchError> {
    let t = s.trim();
    let (digits, unit) = match t.char_indices().find(|(_, c)| !c.is_ascii_digit()) {
        Some((i, _)) => t.split_at(i),
        None => (t, ""),
    };
    let shift = match unit.to_ascii_uppercase().as_str() {
        "" | "B" => 0,
        "K" | "KB" | "KIB" => 10,
        "M" | "MB" | "MIB" => 20,
        "G" | "GB" | "GIB" => 30,
        _ => 64,
    };
    let n: Option<usize> = digits.parse().ok();
    match n.and_then(|n| {
        if shift < 64 {
            n.checked_mul(1 << shift)
        } else {
            None
        }
    }) {
        Some(v) if !digits.is_empty() => Ok(v),
        _ => Err(BenchError::Config {
            key: "sizes",
            value: s.into(),
            reason: "expected bytes or a number with K, M or G (e.g. 64K, 1M)",
        }),
    }
}

fn load_average() -> Option<[f64; 3]> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = s.split_whitespace().map(|v| v.parse::<f64>().ok());
    Some([it.next()??, it.next()??, it.next()??])
}

/// Runs the bench. `launcher` starts the child process of the
/// [`Placement::Processes`] rows (required for them).
pub fn run_transport_bench(
    config: &TransportBenchConfig,
    launcher: Option<ChildLauncher<'_>>,
) -> Result<TransportBenchReport, BenchError> {
    config.validate()?;
    let load = load_average();
    let shapes: Vec<ChunkShape> = config
        .sizes
        .iter()
        .map(|&s| ChunkShape::for_bytes(s))
        .collect();
    let plan = pingpong::Plan {
        shapes: shapes.clone(),
        seconds: config.seconds,
        min_round_trips: config.min_round_trips,
        warmup: config.warmup,
        timeout_ms: config.timeout_ms,
    };
    // Per size: the bounds' rows, then the transports' rows.
    let mut per_size: Vec<Vec<BenchRow>> = vec![Vec::new(); shapes.len()];
    for (rows, (&size, &shape)) in per_size.iter_mut().zip(config.sizes.iter().zip(&shapes)) {
        let bytes = shape.encoded_len();
        let memcpy = bounds::memcpy(shape, config.seconds, config.min_round_trips);
        let view = bounds::encode_view(shape, config.seconds, config.min_round_trips)?;
        for (name, f) in [("memcpy", memcpy), ("encode+view", view)] {
            rows.push(row(
                name,
                "in-process",
                size,
                shape,
                bytes,
                f.latency,
                f.throughput,
                0,
                0,
            ));
        }
    }
    for &transport in &config.transports {
        for &placement in &config.placements {
            let pair = peers::run_pair(transport, placement, &plan, launcher)?;
            for (i, rows) in per_size.iter_mut().enumerate() {
                let (actor, learner) = (&pair.actor[i], &pair.learner[i]);
                let shape = shapes[i];
                rows.push(row(
                    transport.name(),
                    placement.name(),
                    config.sizes[i],
                    shape,
                    shape.encoded_len(),
                    actor.one_way.clone(),
                    actor.stream.clone(),
                    actor.counts.validated + learner.validated,
                    actor.counts.realigned + learner.realigned,
                ));
            }
        }
    }
    for rows in &mut per_size {
        let (lat, gbs) = (rows[0].latency.median_us, rows[0].throughput.gb_per_s);
        for r in rows.iter_mut() {
            r.latency_vs_memcpy = r.latency.median_us / lat;
            r.throughput_vs_memcpy = r.throughput.gb_per_s / gbs;
        }
    }
    Ok(TransportBenchReport {
        profile: if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        }
        .into(),
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
        load_average: load,
        config: config.clone(),
        rows: per_size.into_iter().flatten().collect(),
    })
}

#[allow(clippy::too_many_arguments)]
fn row(
    transport: &str,
    placement: &str,
    size: usize,
    shape: ChunkShape,
    bytes: usize,
    latency: LatencyStats,
    throughput: Throughput,
    validated: u64,
    realigned: u64,
) -> BenchRow {
    BenchRow {
        transport: transport.into(),
        placement: placement.into(),
        size,
        bytes,
        samples: shape.samples(),
        latency,
        throughput,
        latency_vs_memcpy: f64::NAN,
        throughput_vs_memcpy: f64::NAN,
        validated,
        realigned,
    }
}

impl fmt::Display for TransportBenchReport {
    /// The human table.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "transport bench ({} build, {} cpus, load {}), {} s per phase",
            self.profile,
            self.cpus,
            self.load_average
                .map(|l| format!("{:.2} {:.2} {:.2}", l[0], l[1], l[2]))
                .unwrap_or_else(|| "?".into()),
            self.config.seconds
        )?;
        writeln!(
            f,
            "{:<12} {:<10} {:>9} {:>11} {:>11} {:>8} {:>10} {:>8} {:>8}",
            "transport",
            "placement",
            "size",
            "lat p50 µs",
            "lat p99 µs",
            "×memcpy",
            "msgs/s",
            "GB/s",
            "of bound"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "{:<12} {:<10} {:>9} {:>11.1} {:>11.1} {:>8.1} {:>10.0} {:>8.2} {:>7.0}%",
                r.transport,
                r.placement,
                human_size(r.size),
                r.latency.median_us,
                r.latency.p99_us,
                r.latency_vs_memcpy,
                r.throughput.messages_per_s,
                r.throughput.gb_per_s,
                100.0 * r.throughput_vs_memcpy
            )?;
        }
        Ok(())
    }
}

/// `65536` → `64K`, `1048576` → `1M`, else bytes.
pub fn human_size(bytes: usize) -> String {
    for (shift, unit) in [(30, "G"), (20, "M"), (10, "K")] {
        if bytes >= 1 << shift && bytes.is_multiple_of(1 << shift) {
            return format!("{}{unit}", bytes >> shift);
        }
    }
    bytes.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_units() {
        assert_eq!(parse_size("64K").unwrap(), 65536);
        assert_eq!(parse_size("1M").unwrap(), 1 << 20);
        assert_eq!(parse_size("8mib").unwrap(), 8 << 20);
        assert_eq!(parse_size("4096").unwrap(), 4096);
        for bad in ["", "K", "1X", "-1", "1.5M", "99999999999999999999G"] {
            let e = parse_size(bad).unwrap_err();
            assert!(e.to_string().contains("sizes"), "{bad}: {e}");
        }
        assert_eq!(human_size(65536), "64K");
        assert_eq!(human_size(8 << 20), "8M");
        assert_eq!(human_size(1000), "1000");
    }

    #[test]
    fn config_rejects_what_cannot_be_measured() {
        assert!(TransportBenchConfig::default().validate().is_ok());
        let bad = [
            TransportBenchConfig {
                sizes: vec![],
                ..Default::default()
            },
            TransportBenchConfig {
                sizes: vec![100],
                ..Default::default()
            },
            TransportBenchConfig {
                sizes: vec![128 << 20],
                ..Default::default()
            },
            TransportBenchConfig {
                seconds: 0.0,
                ..Default::default()
            },
            TransportBenchConfig {
                seconds: f64::NAN,
                ..Default::default()
            },
            TransportBenchConfig {
                min_round_trips: 0,
                ..Default::default()
            },
            TransportBenchConfig {
                timeout_ms: 0,
                ..Default::default()
            },
        ];
        for c in bad {
            assert!(
                matches!(c.validate(), Err(BenchError::Config { .. })),
                "{c:?}"
            );
        }
        assert!("udp".parse::<BenchTransport>().is_err());
        assert_eq!("threads".parse::<Placement>().unwrap(), Placement::Threads);
    }

    #[test]
    fn processes_without_a_launcher_is_a_config_error() {
        let config = TransportBenchConfig {
            sizes: vec![4 << 10],
            seconds: 0.01,
            min_round_trips: 2,
            warmup: 0,
            transports: vec![BenchTransport::Iceoryx2],
            placements: vec![Placement::Processes],
            ..Default::default()
        };
        let e = run_transport_bench(&config, None).unwrap_err();
        assert!(
            matches!(
                e,
                BenchError::Config {
                    key: "placements",
                    ..
                }
            ),
            "{e}"
        );
    }
}

#[cfg(test)]
mod threads_test;
