//! The transport bench with its two ends in two threads of this process
//! (the `striker` binary's tests run it across processes): tiny settings,
//! every row present and every figure finite and positive, every
//! transported chunk validated. No speed is asserted.
use super::{BenchTransport, Placement, TransportBenchConfig, run_transport_bench};

#[test]
fn threads_bench_gives_every_row_with_finite_figures() {
    let config = TransportBenchConfig {
        sizes: vec![4 << 10, 300_000],
        seconds: 0.02,
        min_round_trips: 5,
        warmup: 1,
        transports: vec![BenchTransport::Iceoryx2, BenchTransport::Zenoh],
        placements: vec![Placement::Threads],
        ..Default::default()
    };
    let report = run_transport_bench(&config, None).expect("bench runs");
    let names: Vec<(&str, &str, usize)> = report
        .rows
        .iter()
        .map(|r| (r.transport.as_str(), r.placement.as_str(), r.size))
        .collect();
    let mut expected = Vec::new();
    for size in [4 << 10, 300_000] {
        expected.push(("memcpy", "in-process", size));
        expected.push(("encode+view", "in-process", size));
        expected.push(("iceoryx2", "threads", size));
        expected.push(("zenoh", "threads", size));
    }
    assert_eq!(names, expected);
    for r in &report.rows {
        let figures = [
            r.latency.median_us,
            r.latency.p99_us,
            r.latency.min_us,
            r.throughput.messages_per_s,
            r.throughput.gb_per_s,
            r.latency_vs_memcpy,
            r.throughput_vs_memcpy,
        ];
        assert!(figures.iter().all(|v| v.is_finite() && *v > 0.0), "{r:?}");
        assert!(r.latency.p99_us >= r.latency.median_us, "{r:?}");
        assert!(r.bytes <= r.size && r.size - r.bytes < 8, "{r:?}");
        if r.placement == "threads" {
            assert!(
                r.latency.samples >= 5 && r.throughput.messages >= 5,
                "{r:?}"
            );
            // Both ends validated every ping, pong and streamed chunk.
            let least = 2 * (r.latency.samples as u64 + 1) + r.throughput.messages;
            assert!(r.validated >= least, "{r:?}");
        }
    }
    assert!(format!("{report}").contains("zenoh"));
}
