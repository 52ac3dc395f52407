//! Two "hosts" on one machine: network namespaces A and B joined by a
//! veth pair (see `harness::NetnsPair`).
//!
//! - `two_hosts_network_namespaces`: `striker learner` in A listens on
//!   Zenoh at A's veth address only; two `striker actor` processes in B
//!   connect to that address and train CartPole to mean return ≥ 475. From
//!   B, a TCP connection to the learner's port on 127.0.0.1 is refused and
//!   `striker status` through 127.0.0.1 fails, while both work through A's
//!   address: the actors reached the learner over the veth, as from
//!   another host.
//! - `self_play_across_two_network_namespaces`: the learner and a self-play
//!   league server in A, two `striker actor --league` in B through A's
//!   address only, one of them SIGKILLed and restarted (circle game).
//! - The guard itself: B reaches A over the veth only; the namespaces are
//!   deleted on drop and on panic.
//!
//! Needs root and iproute2, as CI has (`.ci/run`); set
//! `STRIKER_SKIP_NETNS=1` to skip these tests explicitly elsewhere (they
//! fail otherwise, naming what is missing).

mod common;
mod harness;

use common::{spawn_command, unique_prefix};
use harness::{Fleet, NetnsPair, RunDir, finish, in_netns, runs_with_chunks, wait_status};
use serde_json::Value;
use std::io::{ErrorKind, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::time::{Duration, Instant};

/// The learner comes up and the actors' first chunks arrive.
const START: Duration = Duration::from_secs(60);
/// Training reaches the target (a bound, not a pace).
const TRAIN: Duration = Duration::from_secs(240);
/// CartPole-v1's "solved" mean return over the last 100 episodes.
const TARGET: f64 = 475.0;
/// `striker status --timeout-ms` of the reachability checks.
const STATUS_TIMEOUT_MS: &str = "3000";

/// Bound on one TCP connect attempt between the namespaces.
const CONNECT: Duration = Duration::from_secs(2);

/// The namespace pair, or `None` when the run opted out with
/// `STRIKER_SKIP_NETNS`.
fn netns_pair() -> Option<NetnsPair> {
    if std::env::var("STRIKER_SKIP_NETNS").as_deref() == Ok("1") {
        eprintln!("STRIKER_SKIP_NETNS=1: skipping a network-namespace test");
        return None;
    }
    Some(NetnsPair::create().unwrap_or_else(|e| {
        panic!("{e} (these tests need root and iproute2; STRIKER_SKIP_NETNS=1 skips them)")
    }))
}

fn listed_namespaces() -> String {
    let out = std::process::Command::new("ip")
        .args(["netns", "list"])
        .output()
        .expect("ip netns list");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Connects from the calling thread's namespace; the error kind on failure.
fn connect(addr: SocketAddr) -> Result<TcpStream, ErrorKind> {
    TcpStream::connect_timeout(&addr, CONNECT).map_err(|e| e.kind())
}

#[test]
fn namespaces_reach_each_other_only_over_the_veth_and_are_deleted() {
    let Some(pair) = netns_pair() else { return };
    let (a, b, addr_a) = (pair.a.clone(), pair.b.clone(), pair.addr_a);
    // In A: one listener on the veth address and one on A's loopback,
    // same port.
    let (veth, lo) = in_netns(&a, || {
        let veth = TcpListener::bind((addr_a, 0)).unwrap();
        let port = veth.local_addr().unwrap().port();
        let lo = TcpListener::bind((Ipv4Addr::LOCALHOST, port)).unwrap();
        (veth, lo)
    });
    let port = veth.local_addr().unwrap().port();
    let server = std::thread::spawn(move || {
        let (mut s, peer) = veth.accept().unwrap();
        s.write_all(b"A").unwrap();
        peer
    });
    let (over_veth, over_lo, peer_seen) = in_netns(&b, || {
        let mut s = connect(SocketAddr::from((addr_a, port))).expect("B → A over the veth");
        let mut byte = [0u8; 1];
        s.read_exact(&mut byte).unwrap();
        let lo = connect(SocketAddr::from((Ipv4Addr::LOCALHOST, port)));
        (byte, lo.err(), s.local_addr().unwrap())
    });
    assert_eq!(&over_veth, b"A");
    assert_eq!(
        over_lo,
        Some(ErrorKind::ConnectionRefused),
        "127.0.0.1 in B is B's own loopback, not A's"
    );
    assert_eq!(server.join().unwrap(), peer_seen, "A saw B's veth address");
    assert_eq!(peer_seen.ip(), std::net::IpAddr::V4(pair.addr_b));
    drop(lo);

    drop(pair);
    let listed = listed_namespaces();
    assert!(
        !listed.contains(&a) && !listed.contains(&b),
        "namespaces left after drop: {listed}"
    );
}

#[test]
fn namespaces_are_deleted_when_the_test_panics() {
    let Some(pair) = netns_pair() else { return };
    let (a, b) = (pair.a.clone(), pair.b.clone());
    let unwound = std::panic::catch_unwind(move || {
        let _pair = pair;
        panic!("a failing test");
    });
    assert!(unwound.is_err());
    let listed = listed_namespaces();
    assert!(
        !listed.contains(&a) && !listed.contains(&b),
        "namespaces left after a panic: {listed}"
    );
}

/// `striker status --json --connect ENDPOINT` run in namespace `ns`.
fn status_from(pair: &NetnsPair, ns: &str, endpoint: &str, prefix: &str) -> std::process::Output {
    let mut c = pair.command(ns, harness::BIN);
    c.args([
        "status",
        "--connect",
        endpoint,
        "--prefix",
        prefix,
        "--json",
        "--timeout-ms",
        STATUS_TIMEOUT_MS,
    ]);
    c.output().expect("running striker status")
}

#[test]
fn two_hosts_network_namespaces() {
    let Some(pair) = netns_pair() else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = RunDir::new(dir.path().join("run"));
    let prefix = unique_prefix("netns");
    let addr_a = pair.addr_a;
    // A free port on A's veth address (a fresh namespace has nothing else).
    let port = in_netns(&pair.a, || {
        TcpListener::bind((addr_a, 0))
            .unwrap()
            .local_addr()
            .unwrap()
            .port()
    });
    let endpoint = format!("tcp/{addr_a}:{port}");
    let target = TARGET.to_string();
    let mut learner_cmd = pair.command(&pair.a, harness::BIN);
    learner_cmd.args([
        "learner",
        "--listen",
        &endpoint,
        "--prefix",
        &prefix,
        "--run-dir",
        run.path.to_str().unwrap(),
        "--task",
        "cartpole",
        "--target-return",
        &target,
        "--json",
        "--set",
        "learner.drain_s=20",
    ]);
    let mut learner = spawn_command(dir.path(), "learner", &mut learner_cmd);
    wait_status(&run, &mut learner, "the learner training", START, |st| {
        st["phase"] == "training"
    });
    let launch = {
        let ns_b = pair.b.clone();
        let (endpoint, prefix) = (endpoint.clone(), prefix.clone());
        Box::new(move |id: u32, generation: u32| {
            let mut c = std::process::Command::new("ip");
            c.args(["netns", "exec", &ns_b, harness::BIN]);
            c.args([
                "actor",
                "--connect",
                &endpoint,
                "--prefix",
                &prefix,
                "--envs",
                "4",
                "--task",
                "cartpole",
                "--json",
            ]);
            c.args(["--id", &id.to_string()]);
            c.args(["--seed", &(1000 * id + generation).to_string()]);
            c
        })
    };
    let started = Instant::now();
    let mut fleet = Fleet::start(2, dir.path(), launch);
    wait_status(&run, &mut learner, "both actors' chunks", START, |st| {
        (0..2).all(|id| !runs_with_chunks(st, id).is_empty())
    });

    // From B: A's address reaches the learner, B's loopback does not.
    let (veth, lo) = in_netns(&pair.b, || {
        (
            connect(SocketAddr::from((addr_a, port))).map(|_| ()),
            connect(SocketAddr::from((Ipv4Addr::LOCALHOST, port))).map(|_| ()),
        )
    });
    assert_eq!(veth, Ok(()), "B → A's veth address");
    assert_eq!(
        lo,
        Err(ErrorKind::ConnectionRefused),
        "B's 127.0.0.1 has no learner"
    );
    let over_lo = status_from(&pair, &pair.b, &format!("tcp/127.0.0.1:{port}"), &prefix);
    assert!(
        !over_lo.status.success(),
        "striker status through B's loopback must fail: {}",
        String::from_utf8_lossy(&over_lo.stdout)
    );
    let over_veth = status_from(&pair, &pair.b, &endpoint, &prefix);
    assert!(
        over_veth.status.success(),
        "striker status from B through A's address: {}",
        String::from_utf8_lossy(&over_veth.stderr)
    );
    let remote: Value = serde_json::from_slice(&over_veth.stdout).expect("status JSON");
    let local = run.status().expect("status.json");
    assert_eq!(
        remote["learner_run_id"], local["learner_run_id"],
        "{remote}"
    );
    assert!(
        (0..2).all(|id| !runs_with_chunks(&remote, id).is_empty()),
        "the remote status lists both actors: {remote}"
    );

    let report = finish(&run, &mut learner, &mut fleet, TRAIN);
    eprintln!(
        "two_hosts_network_namespaces: {} updates, mean return {}, final eval {}, {:.1} s",
        report["updates"],
        report["mean_return"],
        report["final_eval"]["mean_return"],
        started.elapsed().as_secs_f64()
    );
    assert_eq!(report["stop_reason"], "target_return", "{report}");
    assert!(report["mean_return"].as_f64().unwrap() >= TARGET);
    assert_eq!(
        report["identity_holds"], true,
        "{}",
        report["identity_error"]
    );
    assert_eq!(
        report["drained"],
        true,
        "accounting {}\nactors {}\n{}",
        report["accounting"],
        report["status"]["actors"],
        fleet.logs() + &learner.logs()
    );
    let runs = report["accounting"]["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "one run per actor: {runs:?}");
    for p in &fleet.procs {
        let actor = p.stdout_json();
        assert_eq!(actor["said_goodbye"], true, "{actor}");
        let line = runs
            .iter()
            .find(|r| r["run_id"] == actor["run_id"])
            .unwrap_or_else(|| panic!("{} missing from {runs:?}", actor["run_id"]));
        assert_eq!(line["sent"], actor["chunks_sent"]);
    }
    // Processes first, then the namespaces (the drop order on a panic too:
    // `pair` is declared first).
    drop(fleet);
    drop(learner);
    drop(pair);
}

/// Self-play across "hosts": `striker learner` and `striker league serve
/// --selfplay` in A, listening on A's veth address only; two `striker
/// actor --league` in B reach both through it. One actor is SIGKILLed
/// mid-run and started again: the learner drops its partial chunk, the
/// restarted run (a new run id) plays on, and the league keeps the results
/// of all three actor runs and goes on fitting average policies. The circle game, so that
/// it is quick.
#[test]
fn self_play_across_two_network_namespaces() {
    let Some(pair) = netns_pair() else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = RunDir::new(dir.path().join("run"));
    let prefix = unique_prefix("netns-selfplay");
    let addr_a = pair.addr_a;
    let port = || {
        in_netns(&pair.a, || {
            TcpListener::bind((addr_a, 0))
                .unwrap()
                .local_addr()
                .unwrap()
                .port()
        })
    };
    let (learner_ep, league_ep) = (
        format!("tcp/{addr_a}:{}", port()),
        format!("tcp/{addr_a}:{}", port()),
    );
    let mut learner_cmd = pair.command(&pair.a, harness::BIN);
    learner_cmd.args([
        "learner",
        "--task",
        "circle",
        "--opponent",
        "league",
        "--listen",
        &learner_ep,
        "--prefix",
        &prefix,
        "--run-dir",
        run.path.to_str().unwrap(),
        "--max-updates",
        "1500",
        "--json",
    ]);
    let mut learner = spawn_command(dir.path(), "learner", &mut learner_cmd);
    let db = dir.path().join("league.db");
    let mut server_cmd = pair.command(&pair.a, harness::BIN);
    server_cmd.args([
        "--set",
        "selfplay.sl_samples_per_fit=128",
        "--set",
        "selfplay.reservoir_capacity=4000",
        "league",
        "serve",
        "--db",
        db.to_str().unwrap(),
        "--listen",
        &league_ep,
        "--learner",
        &learner_ep,
        "--prefix",
        &prefix,
        "--selfplay",
    ]);
    let mut server = spawn_command(dir.path(), "league", &mut server_cmd);
    let launch = {
        let ns_b = pair.b.clone();
        let (learner_ep, league_ep, prefix) =
            (learner_ep.clone(), league_ep.clone(), prefix.clone());
        Box::new(move |id: u32, _generation: u32| {
            let mut c = std::process::Command::new("ip");
            c.args(["netns", "exec", &ns_b, harness::BIN]);
            c.args([
                "actor",
                "--connect",
                &learner_ep,
                "--league",
                &league_ep,
                "--prefix",
                &prefix,
                "--envs",
                "8",
            ]);
            c.args(["--id", &id.to_string()]);
            c
        })
    };
    let mut fleet = Fleet::start(2, dir.path(), launch);
    wait_status(&run, &mut learner, "both actors' chunks", START, |st| {
        (0..2).all(|id| !runs_with_chunks(st, id).is_empty())
    });
    // From B the league server's port answers on A's address, not on B's loopback.
    let league_port: u16 = league_ep.rsplit(':').next().unwrap().parse().unwrap();
    let (veth, lo) = in_netns(&pair.b, || {
        (
            connect(SocketAddr::from((addr_a, league_port))).map(|_| ()),
            connect(SocketAddr::from((Ipv4Addr::LOCALHOST, league_port))).map(|_| ()),
        )
    });
    assert_eq!(veth, Ok(()), "B → the league server at A's veth address");
    assert_eq!(
        lo,
        Err(ErrorKind::ConnectionRefused),
        "B's 127.0.0.1 has no league server"
    );
    fleet.kill_and_restart(1);
    let report = finish(&run, &mut learner, &mut fleet, TRAIN);
    assert_eq!(report["stop_reason"], "max_updates", "{report}");
    assert_eq!(
        report["identity_holds"], true,
        "{}",
        report["identity_error"]
    );
    std::thread::sleep(Duration::from_secs(2));
    server.signal(libc::SIGTERM);
    server.wait(Duration::from_secs(30));
    let store = striker_league::Store::open(&db).unwrap();
    let matches = store.matches("agent").unwrap();
    let senders: std::collections::BTreeSet<&str> =
        matches.iter().map(|m| m.sender.as_str()).collect();
    let averages = store
        .entries("agent")
        .unwrap()
        .iter()
        .filter(|e| e.kind == striker_league::population::EntryKind::Average)
        .count();
    eprintln!(
        "self_play_across_two_network_namespaces: {} updates, {} actor runs with results {senders:?}, {averages} average policies",
        report["updates"],
        senders.len()
    );
    assert_eq!(senders.len(), 3, "two actors and the restarted one");
    assert!(averages >= 10, "{averages} average policies");
}
