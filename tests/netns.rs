//! Two "hosts" on one machine: network namespaces joined by a veth pair
//! (see `harness::NetnsPair`). Needs root and iproute2, as CI has
//! (`.ci/run`); set `STRIKER_SKIP_NETNS=1` to skip these tests explicitly
//! elsewhere (they fail otherwise, naming what is missing).

mod harness;

use harness::{NetnsPair, in_netns};
use std::io::{ErrorKind, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::time::Duration;

/// Bound on one TCP connect attempt between the namespaces.
const CONNECT: Duration = Duration::from_secs(2);

/// The namespace pair, or `None` when the run opted out with
/// `STRIKER_SKIP_NETNS`.
fn netns_pair() -> Option<NetnsPair> {
    if std::env::var_os("STRIKER_SKIP_NETNS").is_some() {
        eprintln!("STRIKER_SKIP_NETNS is set: skipping a network-namespace test");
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
