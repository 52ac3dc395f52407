//! NFSP's reservoir through the league server, which is SIGKILLed at
//! random moments (and started again on its store) while a sender streams
//! numbered batches of best-response samples, re-sending each until it is
//! acknowledged. In the end the reservoir has seen every sample exactly
//! once, and its slots, count and stream equal, bit for bit, those of a
//! reservoir fed the same batches without a crash: nothing acknowledged
//! was lost, nothing was counted twice, and the random stream continued
//! from where each commit left it.

mod common;

use common::league::{ask, client};
use common::{ChildGuard, free_port, spawn_striker, unique_prefix};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use striker_league::Store;
use striker_league::reservoir::ReservoirSpec;
use striker_league::wire::{PROTOCOL_VERSION, ReservoirSubmit};

const BATCHES: u64 = 400;
const PER_BATCH: u64 = 12;

fn spec() -> ReservoirSpec {
    ReservoirSpec {
        agent: "agent-0".into(),
        capacity: 300,
        obs_dim: 2,
        action_dim: 1,
        seed: 17,
    }
}

fn batch(seq: u64) -> Vec<Vec<f32>> {
    ((seq - 1) * PER_BATCH..seq * PER_BATCH)
        .map(|i| vec![i as f32, (i % 7) as f32, -(i as f32) / 3.0])
        .collect()
}

#[test]
fn the_reservoir_survives_sigkills_of_the_server_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_path_buf();
    let db = d.join("league.db");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let prefix = unique_prefix("league-reservoir");
    let start = {
        let (d, db, endpoint, prefix) = (d.clone(), db.clone(), endpoint.clone(), prefix.clone());
        move |k: usize| -> ChildGuard {
            spawn_striker(
                &d,
                &format!("server-{k}"),
                &[
                    "league",
                    "serve",
                    "--db",
                    db.to_str().unwrap(),
                    "--listen",
                    &endpoint,
                    "--prefix",
                    &prefix,
                ],
            )
        }
    };
    let server = Arc::new(Mutex::new(start(0)));
    let done = Arc::new(AtomicBool::new(false));
    let kills = Arc::new(AtomicUsize::new(0));
    // The killer: SIGKILL at random moments, then a new server.
    let killer = {
        let (server, done, kills) = (server.clone(), done.clone(), kills.clone());
        std::thread::spawn(move || {
            let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
            while !done.load(Ordering::Relaxed) {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                std::thread::sleep(Duration::from_millis(100 + x % 300));
                if done.load(Ordering::Relaxed) {
                    break;
                }
                let mut s = server.lock().unwrap();
                s.kill9();
                let k = kills.fetch_add(1, Ordering::Relaxed) + 1;
                *s = start(k);
            }
        })
    };
    let t = client(&endpoint, &prefix);
    let s = spec();
    let mut duplicates = 0;
    for seq in 1..=BATCHES {
        let body = serde_json::to_vec(&ReservoirSubmit {
            v: PROTOCOL_VERSION,
            agent: s.agent.clone(),
            capacity: s.capacity,
            obs_dim: s.obs_dim,
            action_dim: s.action_dim,
            seed: s.seed,
            sender: "actor-0".into(),
            seq,
            samples: batch(seq),
        })
        .unwrap();
        // Until acknowledged (a reply means committed).
        let reply = ask(&t, "league/reservoir", body);
        assert_eq!(reply["reply"], "stored", "{reply}");
        assert_eq!(reply["seq"], seq);
        assert_eq!(reply["seen"], seq * PER_BATCH, "{reply}");
        duplicates += (reply["stored"] == "duplicate") as u32;
    }
    done.store(true, Ordering::Relaxed);
    killer.join().unwrap();
    let kills = kills.load(Ordering::Relaxed);
    eprintln!(
        "{BATCHES} batches acknowledged across {kills} SIGKILLs ({duplicates} re-deliveries)"
    );
    assert!(kills >= 5, "only {kills} kills");
    server.lock().unwrap().kill9();

    // The crashed reservoir equals one fed without a crash.
    let mut crashed = Store::open(&db).unwrap();
    assert_eq!(crashed.integrity_check().unwrap(), "ok");
    let r = crashed.open_reservoir(&s, 1 << 30).unwrap();
    assert_eq!(r.seen, BATCHES * PER_BATCH, "every sample counted once");
    let mut calm = Store::open(&d.join("calm.db")).unwrap();
    let mut c = calm.open_reservoir(&s, 1 << 30).unwrap();
    for seq in 1..=BATCHES {
        calm.reservoir_add_batch(&mut c, "actor-0", seq, &batch(seq))
            .unwrap();
    }
    assert_eq!(
        crashed.reservoir_samples(&r).unwrap(),
        calm.reservoir_samples(&c).unwrap(),
        "the same slots, bit for bit"
    );
    // And both go on alike.
    let mut r = r;
    let next = batch(BATCHES + 1);
    crashed
        .reservoir_add_batch(&mut r, "actor-0", BATCHES + 1, &next)
        .unwrap();
    calm.reservoir_add_batch(&mut c, "actor-0", BATCHES + 1, &next)
        .unwrap();
    assert_eq!(
        crashed.reservoir_samples(&r).unwrap(),
        calm.reservoir_samples(&c).unwrap()
    );
}
