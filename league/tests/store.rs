//! The league store: durable across reopenings (WAL, full fsync), results
//! stored exactly once by their deterministic ids, conflicting and hostile
//! results refused with the bout and field named, checkpoints hashed, and
//! the schema migrated forward but never from a newer build's file.

use striker_league::store::{
    BoutRecord, Kind, MIGRATIONS, Outcome, Participant, SCHEMA_VERSION, Store, StoreError, Stored,
    bout_id,
};
use striker_sim::metrics::BoutMetrics;

fn metrics(hits: u32) -> BoutMetrics {
    BoutMetrics {
        steps: 500,
        hits,
        attempts: 4,
        landed: 1,
        landing_rate: 0.25,
        engagement_rate: 0.5,
        base_stability: 0.95,
        torque_smoothness: 1.5,
        max_hit_force: 40.0,
    }
}

fn bout(red: i64, blue: i64, round: u32, corner: u8) -> BoutRecord {
    BoutRecord {
        tournament: "rr-1".into(),
        pairing: 3,
        round,
        corner,
        red,
        blue,
        seed: u64::MAX - round as u64,
        engine: "mujoco".into(),
        config_hash: "00ff".into(),
        binary_version: "0.1.0".into(),
        outcome: Outcome::Red,
        fallen: [false, true],
        metrics: [metrics(3), metrics(0)],
        duration_s: 12.5,
        actor: "actor-0/run-7".into(),
    }
}

/// A store with two participants.
fn store(dir: &tempfile::TempDir) -> (Store, i64, i64) {
    let mut s = Store::open(&dir.path().join("league.db")).unwrap();
    let a = s
        .add_policy(&Participant::scripted("standing", "standing"))
        .unwrap();
    let b = s
        .add_policy(&Participant::scripted("boxer", "clip:guard,jab"))
        .unwrap();
    (s, a, b)
}

#[test]
fn results_survive_reopening_and_are_stored_once() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, a, b) = store(&dir);
    // A second connection sees the modes the store set on the file.
    let c = rusqlite::Connection::open(dir.path().join("league.db")).unwrap();
    let journal: String = c
        .pragma_query_value(None, "journal_mode", |r| r.get(0))
        .unwrap();
    assert_eq!(journal, "wal");
    let sync: i64 = s.pragma("synchronous").unwrap();
    assert_eq!(sync, 2, "FULL");
    for r in 0..3 {
        assert_eq!(s.record_bout(&bout(a, b, r, 0)).unwrap(), Stored::New);
        assert_eq!(s.record_bout(&bout(b, a, r, 1)).unwrap(), Stored::New);
    }
    drop(s);
    let mut s = Store::open(&dir.path().join("league.db")).unwrap();
    assert_eq!(s.bout_count().unwrap(), 6);
    // Re-delivered, even by another actor: stored once.
    let mut again = bout(a, b, 1, 0);
    again.actor = "actor-1/run-2".into();
    assert_eq!(s.record_bout(&again).unwrap(), Stored::Duplicate);
    assert_eq!(s.bout_count().unwrap(), 6);
    let stored = s.bouts("rr-1").unwrap();
    assert_eq!(stored.len(), 6);
    assert_eq!(
        stored[2],
        bout(a, b, 1, 0),
        "the first delivery is kept, seed and all"
    );
    assert_eq!(stored[2].seed, u64::MAX - 1);
    assert_eq!(
        stored
            .iter()
            .map(|b| (b.round, b.corner))
            .collect::<Vec<_>>(),
        [(0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1)]
    );
    assert_eq!(
        s.bout(&bout_id("rr-1", 3, 2, 1)).unwrap(),
        Some(bout(b, a, 2, 1))
    );
    assert_eq!(s.integrity_check().unwrap(), "ok");
}

#[test]
fn a_conflicting_result_is_refused_and_the_stored_one_kept() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, a, b) = store(&dir);
    s.record_bout(&bout(a, b, 0, 0)).unwrap();
    let mut other = bout(a, b, 0, 0);
    other.outcome = Outcome::Draw;
    match s.record_bout(&other) {
        Err(StoreError::Conflict { id, field }) => {
            assert_eq!((id.as_str(), field), ("rr-1/3/0/0", "outcome"));
        }
        r => panic!("{r:?}"),
    }
    other = bout(a, b, 0, 0);
    other.metrics[1].hits = 1;
    let e = s.record_bout(&other).unwrap_err().to_string();
    assert!(e.contains("rr-1/3/0/0") && e.contains("metrics"), "{e}");
    assert_eq!(s.bouts("rr-1").unwrap(), [bout(a, b, 0, 0)]);
}

/// What a hostile sender changes in an honest result.
type Spoil = fn(&mut BoutRecord);

#[test]
fn hostile_results_are_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, a, b) = store(&dir);
    let cases: [(&str, Spoil); 8] = [
        ("duration_s", |r| r.duration_s = f64::NAN),
        ("duration_s", |r| r.duration_s = -1.0),
        ("base_stability", |r| {
            r.metrics[0].base_stability = f64::INFINITY
        }),
        ("landing_rate", |r| r.metrics[1].landing_rate = 1.5),
        ("torque_smoothness", |r| {
            r.metrics[1].torque_smoothness = f64::NAN
        }),
        ("corner", |r| r.corner = 2),
        ("tournament", |r| r.tournament = "x".repeat(5000)),
        ("actor", |r| r.actor.clear()),
    ];
    for (field, spoil) in cases {
        let mut r = bout(a, b, 0, 0);
        spoil(&mut r);
        let e = s.record_bout(&r).unwrap_err();
        assert!(
            matches!(&e, StoreError::Invalid { field: f, .. } if *f == field),
            "{field}: {e}"
        );
    }
    let e = s.record_bout(&bout(a, 99, 0, 0)).unwrap_err();
    assert!(matches!(e, StoreError::UnknownPolicy(99)), "{e}");
    assert_eq!(
        s.bout_count().unwrap(),
        0,
        "nothing of a refused result is stored"
    );
}

#[test]
fn checkpoints_are_registered_with_their_sha256_once() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _, _) = store(&dir);
    let file = dir.path().join("policy.safetensors");
    std::fs::write(&file, b"abc").unwrap();
    let p = Participant::checkpoint("warmup-latent", "models/warmup-latent", &file, "latent-32");
    let id = s.add_policy(&p).unwrap();
    assert_eq!(s.add_policy(&p).unwrap(), id, "the same participant again");
    let rec = s.policy(id).unwrap();
    assert_eq!(rec.kind, Kind::Checkpoint);
    assert_eq!(
        rec.sha256.as_deref(),
        Some("ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"),
        "sha256(\"abc\")"
    );
    std::fs::write(&file, b"abd").unwrap();
    let e = s.add_policy(&p).unwrap_err();
    assert!(
        matches!(e, StoreError::NameTaken { id: i, .. } if i == id),
        "{e}"
    );
    let missing = Participant::checkpoint("gone", "x", &dir.path().join("nope"), "raw-29");
    let e = s.add_policy(&missing).unwrap_err().to_string();
    assert!(e.contains("nope"), "{e}");
    assert_eq!(s.policies().unwrap().len(), 3);
}

#[test]
fn the_schema_migrates_forward_and_refuses_a_newer_file() {
    assert_eq!(MIGRATIONS.len() as i64, SCHEMA_VERSION);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("league.db");
    // An empty file at version 0 is migrated; reopening changes nothing.
    std::fs::write(&path, b"").unwrap();
    let s = Store::open(&path).unwrap();
    assert_eq!(s.schema_version().unwrap(), SCHEMA_VERSION);
    drop(s);
    let s = Store::open(&path).unwrap();
    assert_eq!(s.schema_version().unwrap(), SCHEMA_VERSION);
    drop(s);
    // A file from a newer build.
    let newer = dir.path().join("newer.db");
    drop(Store::open(&newer).unwrap());
    let c = rusqlite::Connection::open(&newer).unwrap();
    c.pragma_update(None, "user_version", 99).unwrap();
    drop(c);
    match Store::open(&newer) {
        Err(StoreError::NewerSchema { found: 99, path }) => assert!(path.ends_with("newer.db")),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("a newer schema was opened"),
    }
}

#[test]
fn stored_bouts_become_rating_games_and_co_ratings() {
    use striker_league::ratings::{bradley_terry, elo};
    use striker_league::standings::{co_ratings, games};
    let dir = tempfile::tempdir().unwrap();
    let (mut s, a, b) = store(&dir);
    // a wins 3 of 4 as red, b wins 1; in the one b wins, a goes down.
    for r in 0..4 {
        let mut x = bout(a, b, r, 0);
        if r == 3 {
            x.outcome = Outcome::Blue;
            x.fallen = [true, false];
        }
        x.metrics[0].attempts = 4;
        x.metrics[0].landed = 2;
        s.record_bout(&x).unwrap();
    }
    let stored = s.bouts("rr-1").unwrap();
    let (ids, g) = games(&stored);
    assert_eq!(ids, [a, b]);
    assert_eq!(g.iter().map(|g| g.score).sum::<f64>(), 3.0);
    let e = elo(&bradley_terry(2, &g).unwrap(), 1);
    assert!((e[0] - 400.0 * 3f64.log10()).abs() < 1e-6, "{e:?}");
    let c = co_ratings(&stored);
    let minutes = 4.0 * 12.5 / 60.0;
    assert_eq!(c[&a].bouts, 4);
    assert!((c[&a].falls_per_minute - 1.0 / minutes).abs() < 1e-12);
    assert!((c[&b].falls_per_minute - 3.0 / minutes).abs() < 1e-12);
    assert_eq!(c[&a].landing_rate, 0.5);
    assert_eq!(c[&b].base_stability, 0.95);
}

#[test]
fn a_version_1_file_migrates_to_the_current_version_keeping_its_bouts() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v1.db");
    // What a version-1 build wrote: its schema and a bout.
    let c = rusqlite::Connection::open(&path).unwrap();
    c.execute_batch(MIGRATIONS[0]).unwrap();
    c.pragma_update(None, "user_version", 1).unwrap();
    c.execute_batch(
        "INSERT INTO policies VALUES (1, 'a', 'scripted', 'standing', NULL, NULL, 'scripted', 0);
         INSERT INTO policies VALUES (2, 'b', 'scripted', 'idle', NULL, NULL, 'scripted', 0);",
    )
    .unwrap();
    drop(c);
    let mut s = Store::open(&path).unwrap();
    s.record_bout(&bout(1, 2, 0, 0)).unwrap();
    drop(s);
    let mut s = Store::open(&path).unwrap();
    assert_eq!(s.schema_version().unwrap(), SCHEMA_VERSION);
    assert_eq!(s.bout_count().unwrap(), 1);
    // Version 2's tables work.
    let t = s.register_tournament("t", "manifest", "config").unwrap();
    assert_eq!(t.config_hash.len(), 64);
    assert_eq!(s.integrity_check().unwrap(), "ok");
}

#[test]
fn a_tournament_is_registered_once_and_a_changed_one_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _, _) = store(&dir);
    let t = s.register_tournament("rr", "m1", "c1").unwrap();
    assert_eq!(t.config_hash, striker_league::store::sha256_hex(b"c1"));
    assert_eq!(
        s.register_tournament("rr", "m1", "c1").unwrap(),
        t,
        "the same again"
    );
    for (m, c, what) in [("m2", "c1", "manifest"), ("m1", "c2", "bout configuration")] {
        let e = s.register_tournament("rr", m, c).unwrap_err().to_string();
        assert!(e.contains(what) && e.contains("rr"), "{e}");
    }
    assert_eq!(s.tournament_names().unwrap(), ["rr"]);
    // SPRT decisions: the first stands.
    let d = striker_league::store::SprtDecision {
        pairing: 3,
        decision: "H1".into(),
        llr: 3.1,
        pairs: 40,
    };
    s.record_decision("rr", &d).unwrap();
    s.record_decision(
        "rr",
        &striker_league::store::SprtDecision {
            decision: "H0".into(),
            ..d.clone()
        },
    )
    .unwrap();
    assert_eq!(s.decisions("rr").unwrap(), [d]);
    // Rating snapshots in order.
    s.record_ratings("rr", &serde_json::json!({"bouts": 1}))
        .unwrap();
    s.record_ratings("rr", &serde_json::json!({"bouts": 2}))
        .unwrap();
    let h = s.rating_history("rr").unwrap();
    assert_eq!(
        h.iter()
            .map(|r| r.table["bouts"].clone())
            .collect::<Vec<_>>(),
        [1, 2]
    );
}
