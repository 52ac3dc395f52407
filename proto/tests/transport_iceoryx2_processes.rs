//! iceoryx2 across processes: the test re-executes its own binary as the
//! publishing child (`child_process`, which does nothing unless
//! `STRIKER_IOX_CHILD` names a mode), then
//!
//! 1. an echo child answers 8 B and 1 MiB pings: cross-process round
//!    trips work and their latency is printed;
//! 2. a streaming child is killed with SIGKILL mid-stream: its node shows
//!    as dead, [`cleanup_dead_nodes`] removes it, its shared-memory files
//!    are gone and the parent's subscriber keeps working;
//! 3. a restarted child (same actor, crash-only) publishes again and every
//!    message arrives in order;
//! 4. once all are closed, no file of the prefix is left.
#![cfg(feature = "iceoryx2")]

use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use striker_proto::transport::iceoryx2::{dead_node_count, resource_files};
use striker_proto::transport::{
    Channel, Iceoryx2Config, Iceoryx2Transport, Subscriber, Transport, TransportError,
};

const CHILD_ENV: &str = "STRIKER_IOX_CHILD";
const PREFIX_ENV: &str = "STRIKER_IOX_PREFIX";
const RUN_ENV: &str = "STRIKER_IOX_RUN";
/// Bounds every wait that a working transport ends much sooner.
const LONG: Duration = Duration::from_secs(30);
const PING_BYTES: usize = 1 << 20;
const STREAM_BYTES: usize = 64 << 10;
/// The ping that tells the echo child to exit.
const STOP: u32 = u32::MAX;

/// Parent and children must agree on every limit.
fn config(prefix: &str) -> Iceoryx2Config {
    Iceoryx2Config {
        prefix: prefix.into(),
        max_actors: 4,
        publish_timeout_ms: 500,
        ..Iceoryx2Config::default()
    }
}

/// A message: `[run, seq]` as little-endian u32, then bytes of a value
/// derived from both (a memset: the latency figures measure the
/// transport, not a byte loop).
fn fill(run: u32, seq: u32) -> impl FnMut(&mut [u8]) {
    move |b: &mut [u8]| {
        b[..4].copy_from_slice(&run.to_le_bytes());
        b[4..8].copy_from_slice(&seq.to_le_bytes());
        b[8..].fill(body_byte(run, seq));
    }
}

fn body_byte(run: u32, seq: u32) -> u8 {
    (run.wrapping_mul(31) ^ seq) as u8 | 1
}

/// `[run, seq]` of a message `fill` wrote, after checking every 1024th
/// byte of its body and its last one (the conformance suite checks every
/// byte of such sizes).
fn check(bytes: &[u8]) -> (u32, u32) {
    let run = u32::from_le_bytes(bytes[..4].try_into().unwrap());
    let seq = u32::from_le_bytes(bytes[4..8].try_into().unwrap());
    let body = &bytes[8..];
    let v = body_byte(run, seq);
    let sampled = body.iter().step_by(1024).chain(body.last());
    assert!(
        sampled.into_iter().all(|&x| x == v),
        "message [{run}, {seq}] is corrupt"
    );
    (run, seq)
}

fn recv_tag(sub: &mut dyn Subscriber, timeout: Duration) -> Option<(u32, u32)> {
    let mut got = None;
    sub.recv(timeout, &mut |m| got = Some(check(m.bytes)))
        .expect("recv");
    got
}

fn publish_retrying(
    p: &mut dyn striker_proto::transport::Publisher,
    len: usize,
    run: u32,
    seq: u32,
) {
    let start = Instant::now();
    loop {
        match p.publish(len, &mut fill(run, seq)) {
            Ok(()) => return,
            Err(TransportError::Backpressure { .. }) if start.elapsed() < LONG => {}
            Err(e) => panic!("child publish: {e}"),
        }
    }
}

/// The child's side; a no-op in an ordinary test run.
#[test]
#[ignore = "the child process of the multi-process test; does nothing on its own"]
fn child_process() {
    let Ok(mode) = std::env::var(CHILD_ENV) else {
        return;
    };
    let prefix = std::env::var(PREFIX_ENV).expect("prefix");
    let run: u32 = std::env::var(RUN_ENV).expect("run").parse().unwrap();
    let t = Iceoryx2Transport::open(config(&prefix)).unwrap();
    let mut policy = t.subscriber(Channel::Policy).unwrap();
    let mut trajectory = t.publisher(Channel::Trajectory, Some(1)).unwrap();
    match mode.as_str() {
        "echo" => loop {
            let mut ping = None;
            policy
                .recv(LONG, &mut |m| {
                    ping = Some((check(m.bytes).1, m.bytes.len()))
                })
                .unwrap();
            let (seq, len) = ping.expect("ping");
            if seq == STOP {
                return;
            }
            publish_retrying(trajectory.as_mut(), len, run, seq);
        },
        // Until killed (bounded, should the parent die first).
        "stream" => {
            let start = Instant::now();
            for seq in 0.. {
                if start.elapsed() > LONG {
                    return;
                }
                publish_retrying(trajectory.as_mut(), STREAM_BYTES, run, seq);
            }
        }
        count => {
            let n: u32 = count.parse().expect("a message count");
            for seq in 0..n {
                publish_retrying(trajectory.as_mut(), STREAM_BYTES, run, seq);
            }
            // Stay until the parent has everything (it sends [run, n]).
            while recv_tag(policy.as_mut(), LONG).expect("parent's ack") != (run, n) {}
        }
    }
}

fn spawn_child(mode: &str, prefix: &str, run: u32) -> Child {
    Command::new(std::env::current_exe().unwrap())
        .args(["child_process", "--exact", "--ignored", "--nocapture"])
        .args(["--test-threads", "1"])
        .env(CHILD_ENV, mode)
        .env(PREFIX_ENV, prefix)
        .env(RUN_ENV, run.to_string())
        .stdout(Stdio::null())
        .spawn()
        .expect("re-executing the test binary")
}

/// Waits for the child to exit, at most [`LONG`].
fn wait_exit(mut child: Child) -> ExitStatus {
    let (tx, rx) = mpsc::channel();
    let id = child.id();
    let waiter = std::thread::spawn(move || {
        let status = child.wait();
        let _ = tx.send(());
        (child, status)
    });
    if rx.recv_timeout(LONG).is_err() {
        // Killing by pid: the waiter thread owns the handle.
        let _ = Command::new("kill").args(["-9", &id.to_string()]).status();
        panic!("child {id} did not exit within {LONG:?}");
    }
    waiter.join().unwrap().1.unwrap()
}

#[test]
fn processes_exchange_messages_and_a_killed_one_is_cleaned_up() {
    let prefix = format!("proc-{}", std::process::id());
    let config = config(&prefix);
    let t = Iceoryx2Transport::open(config.clone()).unwrap();
    let mut trajectory = t.subscriber(Channel::Trajectory).unwrap();
    let mut policy = t.publisher(Channel::Policy, None).unwrap();

    // 1. Echo: 1 MiB ping on policy, 1 MiB pong on trajectory.
    let child = spawn_child("echo", &prefix, 1);
    let mut first = None;
    let deadline = Instant::now() + LONG;
    while first.is_none() {
        assert!(Instant::now() < deadline, "the echo child never answered");
        // Until the child is up: the latest ping waits for it.
        policy.publish(PING_BYTES, &mut fill(0, 0)).unwrap();
        first = recv_tag(trajectory.as_mut(), Duration::from_millis(500));
    }
    assert_eq!(first, Some((1, 0)));
    let mut seq = 0;
    for len in [8, PING_BYTES] {
        let mut round_trips = Vec::new();
        for _ in 0..200 {
            seq += 1;
            let start = Instant::now();
            policy.publish(len, &mut fill(0, seq)).unwrap();
            loop {
                let (run, got) = recv_tag(trajectory.as_mut(), LONG).expect("pong");
                assert_eq!(run, 1);
                if got == seq {
                    break;
                }
                assert!(got < seq, "pong {got} before ping {seq}");
            }
            round_trips.push(start.elapsed());
        }
        round_trips.sort();
        let at = |q: usize| round_trips[round_trips.len() * q / 100];
        println!(
            "{len} B ping-pong across processes: round trip median {:?} (p10 {:?}, p90 {:?})",
            at(50),
            at(10),
            at(90)
        );
    }
    policy.publish(8, &mut fill(0, STOP)).unwrap();
    assert!(wait_exit(child).success());
    while recv_tag(trajectory.as_mut(), Duration::from_millis(100)).is_some() {}
    // A publisher drops its connection to a departed subscriber when it
    // next sends: only then are the parent's files its own.
    policy.publish(8, &mut fill(0, STOP)).unwrap();
    let baseline = resource_files(&config);

    // 2. Stream, then SIGKILL mid-stream.
    let mut child = spawn_child("stream", &prefix, 2);
    for seq in 0..20 {
        assert_eq!(recv_tag(trajectory.as_mut(), LONG), Some((2, seq)));
    }
    child.kill().unwrap();
    assert!(!child.wait().unwrap().success());
    assert_eq!(
        dead_node_count(&config).unwrap(),
        1,
        "the killed child's node"
    );
    let stale = resource_files(&config);
    assert!(
        stale.len() > baseline.len(),
        "the killed child left no files?"
    );
    let stale_bytes: u64 = stale
        .iter()
        .filter(|f| !baseline.contains(f))
        .filter_map(|f| std::fs::metadata(f).ok().map(|m| m.len()))
        .sum();
    assert_eq!(t.cleanup_dead_nodes().unwrap(), 1);
    assert_eq!(dead_node_count(&config).unwrap(), 0);
    // What the child had sent before it died may still be read, in order.
    let mut next = 20;
    while let Some((run, seq)) = recv_tag(trajectory.as_mut(), Duration::from_millis(200)) {
        assert_eq!((run, seq), (2, next));
        next += 1;
    }
    policy.publish(8, &mut fill(0, STOP)).unwrap();
    assert_eq!(
        resource_files(&config),
        baseline,
        "files of the dead node remain"
    );
    println!(
        "killed child: {} files ({} bytes of them the child's) before cleanup, {} after \
         (the parent's own)",
        stale.len(),
        stale_bytes,
        baseline.len()
    );

    // 3. Crash-only restart: the same actor publishes again.
    let child = spawn_child("100", &prefix, 3);
    for seq in 0..100 {
        assert_eq!(recv_tag(trajectory.as_mut(), LONG), Some((3, seq)));
    }
    policy.publish(8, &mut fill(3, 100)).unwrap();
    assert!(wait_exit(child).success());

    // 4. Nothing of the prefix is left once every node has closed.
    drop((trajectory, policy, t));
    assert_eq!(dead_node_count(&config).unwrap(), 0);
    assert_eq!(resource_files(&config), Vec::<std::path::PathBuf>::new());
}
