//! The league server and its actors as processes: a round robin of three
//! scripted participants played by two `striker league actor`s over
//! Zenoh, one actor SIGKILLed (its bout is lent again), the server
//! SIGKILLed and started again on the same store (it resumes), a third
//! actor joining; in the end every scheduled bout is stored exactly once
//! and none is missing, the standings answer over a Zenoh query, and a
//! stored bout re-simulates bit for bit into an MCAP. Also: hostile
//! requests refused and counted, a gauntlet's SPRT stop, and the server
//! behind TLS and passwords (an actor with a wrong password gets nothing).

mod common;
#[path = "../proto/tests/zenoh_support/pki.rs"]
mod pki;

use common::league::{TestLeague, ask, client, striker, striker_json};
use common::{ChildGuard, all_logs, wait_for};
use std::path::Path;
use std::time::Duration;
use striker_league::Store;
use striker_league::tournament::{Manifest, pending};

const MANIFEST: &str = r#"
name = "serve-test"
participants = ["standing", "idle", "boxer"]
format = "round-robin"
bouts_per_pairing = 12
seed = 5
engine = "rapier"

[bout]
seconds = 3.0
spawn_distance = [0.7, 0.9]
"#;

/// The three scripted participants of these tests.
/// A gauntlet with an SPRT stop.
const GAUNTLET: &str = r#"
name = "sprt-test"
participants = ["boxer", "standing", "guard"]
format = "gauntlet"
challenger = "boxer"
bouts_per_pairing = 400
seed = 9
engine = "rapier"

[bout]
seconds = 4.0
spawn_distance = [0.6, 0.7]

[sprt]
elo0 = 0.0
elo1 = 50.0
"#;

const SCRIPTED: [(&str, &str); 3] = [
    ("standing", "standing"),
    ("idle", "idle"),
    ("boxer", "clip:guard,jab,cross"),
];

fn stored(db: &Path) -> usize {
    Store::open(db)
        .and_then(|s| s.count_bouts("serve-test"))
        .unwrap_or(0) as usize
}

#[test]
fn a_tournament_survives_a_killed_actor_and_a_killed_server_and_replays_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let league = TestLeague::new(dir.path(), &SCRIPTED, MANIFEST, "league-serve");
    let (d, db, dbs) = (dir.path(), &league.db, league.db_str());
    let (endpoint, prefix) = (&league.endpoint, &league.prefix);
    let server = |name: &str| league.server(name, &["--exit-when-done", "--resamples", "50"]);
    let actor = |name: &str| league.actor(name);
    let total = 3 * 12;
    let mut s1 = server("server-1");
    let a0 = actor("a0");
    let mut a1 = actor("a1");
    let logs = |extra: &[&ChildGuard]| all_logs(extra);

    // One actor killed mid-tournament.
    wait_for(
        "4 bouts stored",
        Duration::from_secs(120),
        || logs(&[&s1, &a0, &a1]),
        || (stored(db) >= 4).then_some(()),
    );
    a1.kill9();
    wait_for(
        "the server to lend the killed actor's bouts again",
        Duration::from_secs(30),
        || logs(&[&s1, &a0]),
        || {
            let err = std::fs::read_to_string(&s1.stderr).unwrap_or_default();
            err.contains("actor a1 is gone").then_some(())
        },
    );
    // Standings over Zenoh from the running server.
    let v = striker_json(&[
        "league",
        "standings",
        "--connect",
        endpoint,
        "--prefix",
        prefix,
        "--json",
    ]);
    assert_eq!(v["tournament"], "serve-test");
    assert!(v["bouts"].as_u64().unwrap() >= 4, "{v}");
    assert_eq!(v["progress"]["scheduled"], total);
    assert!(v["server"]["reassigned"].as_u64().unwrap() >= 1, "{v}");

    // The server killed, and started again on the same store.
    let before = wait_for(
        "8 bouts stored",
        Duration::from_secs(120),
        || logs(&[&s1, &a0]),
        || {
            let n = stored(db);
            (n >= 8).then_some(n)
        },
    );
    s1.kill9();
    assert!(before < total, "the server was killed before the end");
    std::thread::sleep(Duration::from_millis(500));
    let mut s2 = server("server-2");
    let a2 = actor("a2");
    s2.wait_success(Duration::from_secs(300));
    let out = s2.stdout_text();
    assert!(
        out.contains("tournament `serve-test` complete"),
        "{}",
        logs(&[&s2, &a0, &a2])
    );
    assert!(
        out.contains("| row vs column | standing | idle | boxer |"),
        "Table I: {out}"
    );

    // Every scheduled bout stored exactly once, none missing.
    let store = Store::open(db).unwrap();
    let m = Manifest::parse(MANIFEST).unwrap();
    let ids: Vec<String> = store
        .bouts("serve-test")
        .unwrap()
        .iter()
        .map(|b| b.id())
        .collect();
    let mut expected: Vec<String> = m.schedule().into_iter().map(|s| s.id).collect();
    expected.sort();
    let mut got = ids.clone();
    got.sort();
    assert_eq!(got, expected, "every bout once, none missing");
    assert!(pending(&m, &store).unwrap().is_empty());
    assert_eq!(store.integrity_check().unwrap(), "ok");
    let actors: std::collections::BTreeSet<String> = store
        .bouts("serve-test")
        .unwrap()
        .into_iter()
        .map(|b| b.actor)
        .collect();
    assert!(actors.contains("a0") && actors.contains("a2"), "{actors:?}");

    // A stored bout, re-simulated: identical bit for bit, and an MCAP.
    let mcap = d.join("replay.mcap");
    let v = striker_json(&[
        "bout",
        "resim",
        "serve-test/2/3/1",
        "--db",
        dbs,
        "--out",
        mcap.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["identical"], true, "{v}");
    let bytes = std::fs::read(&mcap).unwrap();
    assert!(bytes.starts_with(b"\x89MCAP0\r\n"), "an MCAP file");
    let out = striker(&["replay", mcap.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn hostile_requests_are_refused_counted_and_change_nothing() {
    use striker_league::wire::{PROTOCOL_VERSION, ResultSubmit, WorkReply};
    let dir = tempfile::tempdir().unwrap();
    let league = TestLeague::new(dir.path(), &SCRIPTED, MANIFEST, "league-hostile");
    let (db, endpoint, prefix) = (&league.db, &league.endpoint, &league.prefix);
    let server = league.server("server", &["--resamples", "10"]);
    let t = client(endpoint, prefix);
    let work = |actor: &str, v: u32| {
        serde_json::to_vec(&serde_json::json!({ "v": v, "actor": actor, "engines": ["rapier"] }))
            .unwrap()
    };
    let refused = |reply: serde_json::Value, says: &str| {
        assert_eq!(reply["reply"], "refused", "{reply}");
        let e = reply["error"].as_str().unwrap();
        assert!(e.contains(says), "`{e}` should name `{says}`");
    };
    refused(
        ask(&t, "league/work", b"{not json".to_vec()),
        "work request",
    );
    refused(ask(&t, "league/work", work("x", 99)), "protocol version 99");
    refused(
        ask(&t, "league/work", work("a/*", PROTOCOL_VERSION)),
        "actor name",
    );
    refused(ask(&t, "league/work", vec![b' '; 100_000]), "more than");
    refused(
        ask(
            &t,
            "league/work",
            serde_json::to_vec(&serde_json::json!({
            "v": PROTOCOL_VERSION, "actor": "old", "engines": ["mujoco"] }))
            .unwrap(),
        ),
        "runs on rapier",
    );
    // An honest request gets a bout; forged results of it are refused.
    let reply: WorkReply =
        serde_json::from_value(ask(&t, "league/work", work("probe", PROTOCOL_VERSION))).unwrap();
    let WorkReply::Bout { bout: a, .. } = reply else {
        panic!("{reply:?}")
    };
    let record = |seed: u64, round: u32| striker_league::BoutRecord {
        tournament: a.tournament.clone(),
        pairing: a.pairing,
        round,
        corner: a.corner,
        red: a.red.id,
        blue: a.blue.id,
        seed,
        engine: a.engine.clone(),
        config_hash: a.config_hash.clone(),
        binary_version: "forged".into(),
        outcome: striker_league::Outcome::Red,
        fallen: [false, true],
        metrics: Default::default(),
        duration_s: 1.0,
        actor: "probe".into(),
    };
    let submit = |r| {
        serde_json::to_vec(&ResultSubmit {
            v: PROTOCOL_VERSION,
            record: r,
        })
        .unwrap()
    };
    refused(
        ask(&t, "league/result", submit(record(a.seed + 1, a.round))),
        "differ from the schedule",
    );
    refused(
        ask(&t, "league/result", submit(record(a.seed, 999))),
        "not a bout of tournament",
    );
    let mut nan = record(a.seed, a.round);
    nan.duration_s = f64::NAN;
    refused(ask(&t, "league/result", submit(nan)), "bout result");
    let mut out_of_range = record(a.seed, a.round);
    out_of_range.metrics[0].base_stability = 7.0;
    refused(
        ask(&t, "league/result", submit(out_of_range)),
        "base_stability",
    );
    // Nothing stored, every refusal counted.
    assert_eq!(stored(db), 0, "{}", server.logs());
    let v = ask(&t, "league/standings", Vec::new());
    assert_eq!(v["server"]["refused"], 9, "{v}");
    assert_eq!(v["server"]["lent"], 1, "{v}");
}

#[test]
fn a_gauntlets_sprt_stops_its_pairings_and_tournament_run_reports_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let boxer = [("boxer", "clip:guard,jab,cross,hook,uppercut,slip")];
    let scripted = [SCRIPTED[0], ("guard", "clip:guard"), boxer[0]];
    // Pairs on short bouts at close range: the pairings are lopsided, and
    // the test stops each of them early.
    let league = TestLeague::new(d, &scripted, GAUNTLET, "league-sprt");
    let (db, dbs, manifest) = (&league.db, league.db_str(), &league.manifest);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_striker"))
        .args([
            "tournament",
            "run",
            manifest.to_str().unwrap(),
            "--db",
            dbs,
            "--actors",
            "2",
            "--run-dir",
            d.join("run").to_str().unwrap(),
            "--resamples",
            "20",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}\n{err}");
    assert!(text.contains("tournament `sprt-test` complete"), "{text}");
    let store = Store::open(db).unwrap();
    let decisions = store.decisions("sprt-test").unwrap();
    assert_eq!(
        decisions.len(),
        2,
        "both pairings stopped: {decisions:?}\n{err}"
    );
    let (lower, upper) = striker_league::sprt::Sprt {
        elo1: 50.0,
        ..Default::default()
    }
    .bounds();
    let bouts = store.bouts("sprt-test").unwrap();
    for dec in &decisions {
        // The decision agrees with its LLR and with the pairs it saw: H1
        // (the challenger 50 nElo stronger) only on a winning score.
        let of: Vec<_> = bouts
            .iter()
            .filter(|b| b.pairing == dec.pairing)
            .cloned()
            .collect();
        let n = striker_league::tournament::pair_counts(&of);
        assert!(n.iter().sum::<u64>() >= dec.pairs, "{dec:?} {n:?}");
        match dec.decision.as_str() {
            "H0" => assert!(dec.llr <= lower, "{dec:?}"),
            "H1" => {
                assert!(dec.llr >= upper, "{dec:?}");
                let score: f64 = n
                    .iter()
                    .enumerate()
                    .map(|(k, c)| k as f64 / 4.0 * *c as f64)
                    .sum::<f64>()
                    / n.iter().sum::<u64>() as f64;
                assert!(score > 0.5, "{dec:?}: score {score}");
            }
            other => panic!("decision {other}"),
        }
        assert!(
            err.contains(&format!(
                "pairing {}: SPRT accepts {}",
                dec.pairing, dec.decision
            )),
            "{err}"
        );
    }
    assert!(
        bouts.len() < 800,
        "stopped early: {} of 800 bouts",
        bouts.len()
    );
    // The report shows the decisions.
    let v = striker_json(&[
        "tournament",
        "report",
        "sprt-test",
        "--db",
        dbs,
        "--format",
        "json",
        "--resamples",
        "10",
    ]);
    assert_eq!(
        v["progress"]["decisions"].as_array().unwrap().len(),
        2,
        "{v}"
    );
}

#[test]
fn the_server_takes_the_learners_tls_and_password_options() {
    let pki = pki::Pki::new(&["actor-0"]);
    let d = pki.dir.path();
    std::fs::write(d.join("right.password"), "right-horse-battery\n").unwrap();
    std::fs::write(d.join("wrong.password"), "wrong-horse-battery\n").unwrap();
    pki.users_file(&[("actor-0", "right-horse-battery")]);
    let p = |f: &str| d.join(f).to_str().unwrap().to_string();
    let short = MANIFEST.replace("bouts_per_pairing = 12", "bouts_per_pairing = 2");
    let league = TestLeague::new(d, &SCRIPTED, &short, "league-tls");
    let tls = league.endpoint.replace("tcp/", "tls/");
    let server = common::spawn_striker(
        d,
        "server",
        &[
            "league",
            "serve",
            "--db",
            league.db_str(),
            "--tournament",
            league.manifest.to_str().unwrap(),
            "--listen",
            &tls,
            "--prefix",
            &league.prefix,
            "--tls-cert",
            &p("learner.pem"),
            "--tls-key",
            &p("learner.key"),
            "--tls-ca",
            &p("ca.pem"),
            "--users-file",
            &p("users.txt"),
            "--exit-when-done",
            "--resamples",
            "10",
        ],
    );
    let actor = |name: &str, password: &str| {
        common::spawn_striker(
            d,
            name,
            &[
                "league",
                "actor",
                "--connect",
                &tls,
                "--prefix",
                &league.prefix,
                "--tls-ca",
                &p("ca.pem"),
                "--user",
                "actor-0",
                "--password-file",
                &p(password),
                "--name",
                name,
            ],
        )
    };
    let intruder = actor("intruder", "wrong.password");
    wait_for(
        "the intruder to be refused",
        Duration::from_secs(60),
        || all_logs(&[&server, &intruder]),
        || {
            let err = std::fs::read_to_string(&intruder.stderr).unwrap_or_default();
            err.contains("cannot reach the league server").then_some(())
        },
    );
    assert_eq!(stored(&league.db), 0);
    let mut server = server;
    let _member = actor("member", "right.password");
    server.wait_success(Duration::from_secs(120));
    let store = Store::open(&league.db).unwrap();
    let bouts = store.bouts("serve-test").unwrap();
    assert_eq!(bouts.len(), 6);
    assert!(bouts.iter().all(|b| b.actor == "member"));
}
