//! A crash test of the league store: `striker league ingest` is killed
//! with SIGKILL at random points while it stores results, over and over,
//! and the sender resends everything it has no acknowledgement for. In
//! the end every result is stored exactly once, every acknowledged one is
//! there as it was sent, and the file passes `PRAGMA integrity_check`.

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use striker_league::store::{BoutRecord, Outcome, Participant, Store};
use striker_sim::metrics::BoutMetrics;

const RESULTS: u32 = 400;
const KILLS: usize = 25;

fn record(red: i64, blue: i64, k: u32) -> BoutRecord {
    let m = |hits| BoutMetrics {
        steps: 400 + k as u64,
        hits,
        base_stability: 0.9,
        ..BoutMetrics::default()
    };
    BoutRecord {
        tournament: "crash".into(),
        pairing: k / 20,
        round: (k % 20) / 2,
        corner: (k % 2) as u8,
        red,
        blue,
        seed: 1_000 + k as u64,
        engine: "rapier".into(),
        config_hash: "c0ffee".into(),
        binary_version: env!("CARGO_PKG_VERSION").into(),
        outcome: [Outcome::Red, Outcome::Blue, Outcome::Draw][(k % 3) as usize],
        fallen: [k % 3 == 1, k.is_multiple_of(3)],
        metrics: [m(k % 5), m(k % 7)],
        duration_s: 1.0 + k as f64 / 100.0,
        actor: "actor-0".into(),
    }
}

/// xorshift64*: the kill points, seeded.
struct Rng(u64);
impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) % n
    }
}

#[test]
fn no_acknowledged_result_is_lost_or_doubled_across_sigkills() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("league.db");
    let (red, blue) = {
        let mut s = Store::open(&db).unwrap();
        (
            s.add_policy(&Participant::scripted("standing", "standing"))
                .unwrap(),
            s.add_policy(&Participant::scripted("boxer", "clip:guard,jab"))
                .unwrap(),
        )
    };
    let all: Vec<BoutRecord> = (0..RESULTS).map(|k| record(red, blue, k)).collect();
    let mut acked = BTreeSet::new();
    let mut rng = Rng(0x5eed_1234);
    let mut kills = 0;
    while acked.len() < all.len() {
        let mut child = Command::new(env!("CARGO_BIN_EXE_striker"))
            .args(["league", "ingest", "--db"])
            .arg(&db)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Resend everything not acknowledged yet (some may be stored already).
        let pending: Vec<String> = all
            .iter()
            .filter(|b| !acked.contains(&b.id()))
            .map(|b| serde_json::to_string(b).unwrap())
            .collect();
        let mut stdin = child.stdin.take().unwrap();
        let writer = std::thread::spawn(move || {
            for line in pending {
                if writeln!(stdin, "{line}").is_err() {
                    return; // killed
                }
            }
        });
        let stop_after = if kills < KILLS {
            1 + rng.below(16)
        } else {
            u64::MAX
        };
        let mut seen = 0;
        let reader = BufReader::new(child.stdout.take().unwrap());
        for line in reader.lines() {
            let Ok(line) = line else { break };
            let v: serde_json::Value = serde_json::from_str(&line).unwrap();
            if let Some(id) = v["ack"].as_str() {
                acked.insert(id.to_string());
                seen += 1;
            } else if v.get("new").is_some() {
                assert_eq!(v["refused"], 0, "{v}");
                break; // the end of the input
            } else {
                panic!("a valid result was refused: {v}");
            }
            if seen == stop_after {
                child.kill().unwrap(); // SIGKILL, mid-stream
                kills += 1;
                break;
            }
        }
        child.wait().unwrap();
        writer.join().unwrap();
    }
    assert!(kills >= KILLS, "{kills} kills");
    let s = Store::open(&db).unwrap();
    assert_eq!(s.integrity_check().unwrap(), "ok");
    assert_eq!(s.bout_count().unwrap(), RESULTS as u64, "each result once");
    let stored = s.bouts("crash").unwrap();
    for b in &all {
        assert!(acked.contains(&b.id()));
        let mut got = s.bout(&b.id()).unwrap().expect("an acknowledged result");
        got.actor = b.actor.clone();
        assert_eq!(&got, b);
    }
    assert_eq!(stored.len(), all.len());
    eprintln!("{RESULTS} results through {kills} SIGKILLs: each stored once, file sound");
}
