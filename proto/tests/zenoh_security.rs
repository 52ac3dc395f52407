//! Security of the Zenoh transport on loopback, with certificates made by
//! the `openssl` CLI in a temporary directory: TLS + user/password
//! deliver; a wrong or missing password, plain TCP to the TLS port, and a
//! connector without (or with a foreign) client certificate under mTLS are
//! refused; the ACL keeps each actor to its own keys (a spoofed trajectory
//! or policy never reaches anyone, while the same spoof gets through with
//! the ACL off); the status query works through all of it.
#![cfg(feature = "zenoh")]

mod zenoh_support;

use std::time::Duration;

use striker_proto::transport::zenoh::{
    AclConfig, AclIdentity, TlsConfig, ZenohConfig, ZenohMode, ZenohTransport, query_status,
};
use striker_proto::transport::{Channel, Subscriber, Transport, TransportError};
use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::Sample;
use zenoh_support::*;

const USERS: &[(&str, &str)] = &[
    ("learner", "learner-pw"),
    ("actor-1", "actor-1-pw"),
    ("actor-2", "actor-2-pw"),
    ("operator", "operator-pw"),
];

fn password(user: &str) -> String {
    USERS
        .iter()
        .find(|(u, _)| *u == user)
        .unwrap()
        .1
        .to_string()
}

struct Setup {
    pki: Pki,
}

impl Setup {
    fn new() -> Self {
        let pki = Pki::new(&["actor-1", "actor-2"]);
        pki.users_file(USERS);
        Self { pki }
    }

    fn learner_tls(&self, mtls: bool) -> TlsConfig {
        TlsConfig {
            root_ca: self.pki.path("ca.pem"),
            cert: Some(self.pki.path("learner.pem")),
            key: Some(self.pki.path("learner.key")),
            mtls,
        }
    }

    /// TLS as client `name` (its certificate only with `mtls`).
    fn client_tls(&self, name: &str, mtls: bool) -> TlsConfig {
        TlsConfig {
            root_ca: self.pki.path("ca.pem"),
            cert: mtls.then(|| self.pki.path(&format!("{name}.pem"))),
            key: mtls.then(|| self.pki.path(&format!("{name}.key"))),
            mtls,
        }
    }

    /// A learner on TLS with the users file, optionally mTLS and the ACL.
    fn learner(&self, mtls: bool, acl: Option<AclConfig>) -> (ZenohTransport, String) {
        open_learner(
            "tls",
            ZenohConfig {
                tls: Some(self.learner_tls(mtls)),
                users_file: Some(self.pki.path("users.txt")),
                acl,
                ..Default::default()
            },
        )
    }

    /// An actor connecting as `user` with `pw` over TLS.
    fn actor_config(&self, endpoint: &str, user: &str, pw: &str, mtls: bool) -> ZenohConfig {
        connecting(
            endpoint,
            ZenohConfig {
                mode: ZenohMode::Client,
                tls: Some(self.client_tls(user, mtls)),
                user: Some(user.to_string()),
                password: Some(pw.to_string()),
                connect_timeout_ms: 2000,
                publish_timeout_ms: 5000,
                ..Default::default()
            },
        )
    }
}

/// Nothing arrives on `sub` within a short, bounded wait.
fn assert_silent(sub: &mut dyn Subscriber, what: &str) {
    if let Some((bytes, from)) = recv(sub, Duration::from_millis(500)).unwrap() {
        panic!("{what}: received {} bytes from {from:?}", bytes.len());
    }
}

fn assert_refused(r: Result<ZenohTransport, TransportError>, what: &str) {
    match r {
        Err(TransportError::Setup { reason }) => eprintln!("{what}: refused ({reason})"),
        Err(e) => panic!("{what}: unexpected error {e}"),
        Ok(_) => panic!("{what}: the session opened"),
    }
}

fn put(t: &ZenohTransport, channel: Channel, actor: Option<u32>, payload: &[u8]) {
    // Dropping the publisher hands its message to zenoh before returning,
    // so messages put this way leave in call order.
    let mut p = t.publisher(channel, actor).unwrap();
    p.publish(payload.len(), &mut |b| b.copy_from_slice(payload))
        .unwrap();
}

#[test]
fn tls_with_the_right_password_delivers_both_ways() {
    let s = Setup::new();
    let (learner, endpoint) = s.learner(false, None);
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    let mut policy = learner.publisher(Channel::Policy, None).unwrap();
    policy
        .publish(3, &mut |b| b.copy_from_slice(b"v42"))
        .unwrap();

    let actor = ZenohTransport::open(s.actor_config(&endpoint, "actor-1", "actor-1-pw", false))
        .expect("authenticated actor opens");
    put(&actor, Channel::Trajectory, Some(1), b"chunk");
    assert_eq!(expect_msg(&mut *traj), (b"chunk".to_vec(), Some(1)));
    let mut sub = actor.subscriber(Channel::Policy).unwrap();
    assert_eq!(expect_msg(&mut *sub).0, b"v42");
}

#[test]
fn wrong_or_missing_password_is_refused_and_nothing_arrives() {
    let s = Setup::new();
    let (learner, endpoint) = s.learner(false, None);
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    assert_refused(
        ZenohTransport::open(s.actor_config(&endpoint, "actor-1", "wrong", false)),
        "wrong password",
    );
    assert_refused(
        ZenohTransport::open(s.actor_config(&endpoint, "mallory", "actor-1-pw", false)),
        "unknown user",
    );
    let anonymous = ZenohConfig {
        user: None,
        password: None,
        ..s.actor_config(&endpoint, "actor-1", "", false)
    };
    assert_refused(ZenohTransport::open(anonymous), "no credentials");
    assert_silent(&mut *traj, "learner after refused actors");
    assert!(learner.connected().is_empty(), "{:?}", learner.connected());
}

#[test]
fn plain_tcp_to_the_tls_port_is_refused() {
    let s = Setup::new();
    let (_learner, endpoint) = s.learner(false, None);
    let tcp = endpoint.replacen("tls/", "tcp/", 1);
    let plain = ZenohConfig {
        tls: None,
        ..s.actor_config(&tcp, "actor-1", "actor-1-pw", false)
    };
    assert_refused(ZenohTransport::open(plain), "plain TCP");
}

#[test]
fn mtls_refuses_clients_without_a_certificate_from_the_ca() {
    let s = Setup::new();
    let (learner, endpoint) = s.learner(true, None);
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    assert_refused(
        ZenohTransport::open(s.actor_config(&endpoint, "actor-1", "actor-1-pw", false)),
        "mTLS, no client certificate",
    );
    let mut rogue = s.actor_config(&endpoint, "actor-1", "actor-1-pw", true);
    rogue.tls = Some(TlsConfig {
        cert: Some(s.pki.path("rogue.pem")),
        key: Some(s.pki.path("rogue.key")),
        ..s.client_tls("actor-1", true)
    });
    assert_refused(
        ZenohTransport::open(rogue),
        "mTLS, certificate of another CA",
    );
    assert_silent(&mut *traj, "learner after refused actors");

    let actor = ZenohTransport::open(s.actor_config(&endpoint, "actor-1", "actor-1-pw", true))
        .expect("mTLS actor with its certificate opens");
    put(&actor, Channel::Trajectory, Some(1), b"ok");
    assert_eq!(expect_msg(&mut *traj), (b"ok".to_vec(), Some(1)));
}

type RawSub = zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>;

/// Raw zenoh subscribers in one session as actor 2 (one link, so what the
/// learner routes to them keeps its order): they see whatever reaches it.
fn eavesdrop(c: &ZenohConfig, keys: [&str; 2]) -> (zenoh::Session, [RawSub; 2]) {
    let session = zenoh::open(c.zenoh_config().unwrap()).wait().unwrap();
    let subs = keys.map(|k| session.declare_subscriber(k.to_string()).wait().unwrap());
    (session, subs)
}

/// What got through in [`spoof_scenario`].
struct Spoofed {
    /// Trajectory messages the learner got before actor 1's marker.
    learner_got: Vec<Msg>,
    /// Policy payloads actor 2 got before the learner's own policy.
    a2_got: Vec<Vec<u8>>,
    /// Trajectory messages actor 2 overheard.
    overheard: usize,
}

/// Actor 1 spoofs actor 2's trajectory key and the policy, then sends a
/// marker on its own key; the learner then publishes its policy.
fn spoof_scenario(acl: Option<AclConfig>) -> Spoofed {
    let s = Setup::new();
    let (learner, endpoint) = s.learner(false, acl);
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    let mut policy = learner.publisher(Channel::Policy, None).unwrap();

    let a2 = s.actor_config(&endpoint, "actor-2", &password("actor-2"), false);
    let (_a2, [a2_policy, a2_traj]) = eavesdrop(&a2, ["striker/policy", "striker/traj/*"]);
    // And actor 2 as the transport sees it (its snapshot queries pass the
    // ACL too).
    let a2_transport = ZenohTransport::open(a2.clone()).unwrap();
    let mut a2_sub = a2_transport.subscriber(Channel::Policy).unwrap();
    let actor1 =
        ZenohTransport::open(s.actor_config(&endpoint, "actor-1", &password("actor-1"), false))
            .unwrap();
    // Actor 1's publishers see the learner's subscriber: the matching wait
    // of its own key passes, so put() returns only once the spoofs queue.
    put(&actor1, Channel::Policy, None, b"spoofed-policy");
    put(&actor1, Channel::Trajectory, Some(2), b"spoofed-traj");
    put(&actor1, Channel::Trajectory, Some(1), b"marker");

    // Same link, same priority: anything not dropped came before the marker.
    let mut learner_got = Vec::new();
    loop {
        let m = expect_msg(&mut *traj);
        if m.0 == b"marker" {
            break;
        }
        learner_got.push(m);
    }
    // The learner's own policy comes after whatever it routed before.
    policy
        .publish(4, &mut |b| b.copy_from_slice(b"real"))
        .unwrap();
    let mut a2_got = Vec::new();
    loop {
        let sample = a2_policy
            .recv_timeout(WAIT)
            .unwrap()
            .expect("actor 2 gets the learner's policy");
        let bytes = sample.payload().to_bytes().into_owned();
        if bytes == b"real" {
            break;
        }
        a2_got.push(bytes);
    }
    let overheard = a2_traj.drain().count();
    while expect_msg(&mut *a2_sub).0 != b"real" {}
    Spoofed {
        learner_got,
        a2_got,
        overheard,
    }
}

#[test]
fn acl_keeps_each_actor_to_its_own_keys() {
    let acl = AclConfig::for_actor_ids("learner", [1, 2]);
    let Spoofed {
        learner_got,
        a2_got,
        overheard,
    } = spoof_scenario(Some(acl));
    assert_eq!(
        learner_got,
        vec![],
        "spoofed trajectory reached the learner"
    );
    assert_eq!(
        a2_got,
        Vec::<Vec<u8>>::new(),
        "spoofed policy reached actor 2"
    );
    assert_eq!(overheard, 0, "actor 2 overheard trajectories");
}

#[test]
fn without_the_acl_the_same_spoofs_get_through() {
    // The control for the test above: the scenario can detect a spoof.
    let Spoofed {
        learner_got,
        a2_got,
        overheard,
    } = spoof_scenario(None);
    assert_eq!(learner_got, vec![(b"spoofed-traj".to_vec(), Some(2))]);
    assert_eq!(a2_got, vec![b"spoofed-policy".to_vec()]);
    assert!(overheard >= 1, "actor 2 overheard {overheard}");
}

#[test]
fn status_query_with_credentials_and_acl() {
    let s = Setup::new();
    let acl = AclConfig::for_actor_ids("learner", [1]);
    let (learner, endpoint) = s.learner(false, Some(acl));
    let _server = learner.serve_status(|| b"{\"actors\":1}".to_vec()).unwrap();
    let operator = s.actor_config(&endpoint, "operator", "operator-pw", false);
    assert_eq!(
        query_status(&operator, WAIT).unwrap(),
        vec![b"{\"actors\":1}".to_vec()]
    );
    let wrong = s.actor_config(&endpoint, "operator", "nope", false);
    assert!(matches!(
        query_status(&wrong, WAIT),
        Err(TransportError::Setup { .. })
    ));
}

#[test]
fn acl_by_certificate_common_name_under_mtls() {
    let s = Setup::new();
    let acl = AclConfig {
        identity: AclIdentity::CertCommonName,
        ..AclConfig::for_actor_ids("learner", [1, 2])
    };
    let (learner, endpoint) = open_learner(
        "tls",
        ZenohConfig {
            tls: Some(s.learner_tls(true)),
            acl: Some(acl),
            ..Default::default()
        },
    );
    let mut traj = learner.subscriber(Channel::Trajectory).unwrap();
    // No password: the certificate (CN=actor-1) is the identity.
    let c = ZenohConfig {
        user: None,
        password: None,
        ..s.actor_config(&endpoint, "actor-1", "", true)
    };
    let actor1 = ZenohTransport::open(c).unwrap();
    put(&actor1, Channel::Trajectory, Some(2), b"spoofed-traj");
    put(&actor1, Channel::Trajectory, Some(1), b"marker");
    assert_eq!(expect_msg(&mut *traj), (b"marker".to_vec(), Some(1)));
}
