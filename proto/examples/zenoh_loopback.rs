//! Measures the Zenoh transport on loopback: a learner listening on a free
//! TCP port, an actor peer connecting to it, then for several message sizes
//! the put→receive latency (one message at a time) and the throughput of a
//! burst on the trajectory channel, then the policy channel's latency.
//!
//! ```text
//! cargo run --example zenoh_loopback [--release]
//! ```

use std::net::TcpListener;
use std::time::{Duration, Instant};

use striker_proto::transport::zenoh::{ZenohConfig, ZenohTransport};
use striker_proto::transport::{Channel, Transport};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let port = TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let learner = ZenohTransport::open(ZenohConfig {
        listen: vec![endpoint.clone()],
        ..Default::default()
    })?;
    let mut sub = learner.subscriber(Channel::Trajectory)?;
    let actor = ZenohTransport::open(ZenohConfig {
        connect: vec![endpoint.clone()],
        ..Default::default()
    })?;
    let mut publisher = actor.publisher(Channel::Trajectory, Some(1))?;
    println!("learner listens on {endpoint}, actor connected");
    println!("size      latency median (min)       burst throughput");
    let timeout = Duration::from_secs(10);
    for (size, rounds, burst) in [(4 << 10, 200, 2000), (1 << 20, 50, 200), (8 << 20, 20, 30)] {
        let mut lat = Vec::new();
        for _ in 0..rounds {
            let t = Instant::now();
            publisher.publish(size, &mut |b| b[0] = 1)?;
            let mut got = 0;
            if !sub.recv(timeout, &mut |r| got = r.bytes.len())? || got != size {
                return Err(format!("{size}-byte message lost").into());
            }
            lat.push(t.elapsed());
        }
        lat.sort();
        let t = Instant::now();
        let receiver = std::thread::scope(|s| -> Result<(), String> {
            let h = s.spawn(|| -> Result<(), String> {
                for _ in 0..burst {
                    let ok = sub.recv(timeout, &mut |_| {}).map_err(|e| e.to_string())?;
                    if !ok {
                        return Err("burst message lost".into());
                    }
                }
                Ok(())
            });
            for _ in 0..burst {
                publisher
                    .publish(size, &mut |b| b[0] = 2)
                    .map_err(|e| e.to_string())?;
            }
            h.join().map_err(|_| "receiver panicked".to_string())?
        });
        receiver?;
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{:>5} KiB  {:>9.1?} ({:>9.1?})   {:>7.0} MB/s ({burst} messages)",
            size >> 10,
            lat[lat.len() / 2],
            lat[0],
            (size * burst) as f64 / secs / 1e6,
        );
    }
    // Policy: latest value, each receive confirmed with the publisher.
    let mut policy = learner.publisher(Channel::Policy, None)?;
    let mut sub = actor.subscriber(Channel::Policy)?;
    println!("policy    latency median (min)");
    for (size, rounds) in [(4 << 10, 200), (1 << 20, 50), (8 << 20, 20)] {
        let mut lat = Vec::new();
        for round in 0..rounds {
            let t = Instant::now();
            policy.publish(size, &mut |b| b[0] = round as u8)?;
            let mut got = None;
            // The first snapshot may arrive through the subscriber's query.
            while got != Some(round as u8) {
                if !sub.recv(timeout, &mut |r| got = Some(r.bytes[0]))? {
                    return Err(format!("{size}-byte policy lost").into());
                }
            }
            lat.push(t.elapsed());
        }
        lat.sort();
        println!(
            "{:>5} KiB  {:>9.1?} ({:>9.1?})",
            size >> 10,
            lat[lat.len() / 2],
            lat[0]
        );
    }
    Ok(())
}
