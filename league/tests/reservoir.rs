//! NFSP's reservoir: algorithm R keeps a uniform sample of the stream (a
//! χ² test over the stream's positions), the store makes it durable and
//! deterministic across reopening (a reservoir closed and reopened midway
//! ends bit for bit where an uninterrupted one does), a refused batch
//! changes nothing, and a capacity beyond its memory budget is a clear
//! error.

use striker_league::Store;
use striker_league::reservoir::{DEFAULT_CAPACITY, ReservoirError, ReservoirSpec};

fn spec(agent: &str, capacity: u64, seed: u64) -> ReservoirSpec {
    ReservoirSpec {
        agent: agent.into(),
        capacity,
        obs_dim: 2,
        action_dim: 1,
        seed,
    }
}

/// Sample `i` of a stream: its index, then two values derived from it.
fn sample(i: u64) -> Vec<f32> {
    vec![i as f32, (i % 7) as f32, -(i as f32) / 3.0]
}

const BUDGET: u64 = 1 << 30;

#[test]
fn retained_samples_are_uniform_over_the_stream() {
    let dir = tempfile::tempdir().unwrap();
    let mut store = Store::open(&dir.path().join("league.db")).unwrap();
    let (n, k, bins, seeds) = (20_000u64, 500u64, 20usize, 20u64);
    let mut counts = vec![0u64; bins];
    for seed in 0..seeds {
        let mut r = store
            .open_reservoir(&spec(&format!("agent-{seed}"), k, seed), BUDGET)
            .unwrap();
        // Batches of uneven sizes.
        let mut i = 0;
        let mut size = 1;
        while i < n {
            let batch: Vec<Vec<f32>> = (i..(i + size).min(n)).map(sample).collect();
            i += batch.len() as u64;
            store.reservoir_add(&mut r, &batch).unwrap();
            size = size * 3 % 997 + 1;
        }
        assert_eq!((r.seen, r.len()), (n, k));
        let held = store.reservoir_samples(&r).unwrap();
        assert_eq!(held.len() as u64, k);
        for (_, s) in held {
            assert_eq!(s, sample(s[0] as u64), "samples are kept whole");
            counts[(s[0] as u64 * bins as u64 / n) as usize] += 1;
        }
    }
    let expected = (seeds * k) as f64 / bins as f64;
    let chi2: f64 = counts
        .iter()
        .map(|&c| (c as f64 - expected).powi(2) / expected)
        .sum();
    // χ² with 19 degrees of freedom: 43.82 is its 0.999 quantile.
    eprintln!("χ² = {chi2:.2} over {bins} bins: {counts:?}");
    assert!(chi2 < 43.82, "χ² = {chi2:.2}: {counts:?}");
    // A reservoir that kept only the first K would be far off.
    assert!(counts.iter().all(|&c| c > 0));
}

#[test]
fn a_reopened_reservoir_continues_exactly_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("league.db");
    let feed = |store: &mut Store, r: &mut _, from: u64, to: u64| {
        for chunk in (from..to).collect::<Vec<_>>().chunks(64) {
            let batch: Vec<Vec<f32>> = chunk.iter().map(|&i| sample(i)).collect();
            store.reservoir_add(r, &batch).unwrap();
        }
    };
    let (k, n) = (100u64, 3000u64);
    // Uninterrupted.
    let mut a_store = Store::open(&dir.path().join("a.db")).unwrap();
    let mut a = a_store.open_reservoir(&spec("a", k, 9), BUDGET).unwrap();
    feed(&mut a_store, &mut a, 0, n);
    // Closed and reopened halfway.
    {
        let mut s = Store::open(&path).unwrap();
        let mut b = s.open_reservoir(&spec("a", k, 9), BUDGET).unwrap();
        feed(&mut s, &mut b, 0, n / 2);
    }
    let mut s = Store::open(&path).unwrap();
    let mut b = s.open_reservoir(&spec("a", k, 9), BUDGET).unwrap();
    assert_eq!(b.seen, n / 2, "the count survives");
    feed(&mut s, &mut b, n / 2, n);
    assert_eq!(b.seen, a.seen);
    assert_eq!(
        s.reservoir_samples(&b).unwrap(),
        a_store.reservoir_samples(&a).unwrap(),
        "the same slots, bit for bit"
    );
    // The slots in memory (what the average policy trains on) are the
    // store's, for the reopened reservoir too.
    for (r, store) in [(&a, &a_store), (&b, &s)] {
        let stored: Vec<Vec<f32>> = store
            .reservoir_samples(r)
            .unwrap()
            .into_iter()
            .map(|(_, v)| v)
            .collect();
        assert_eq!(r.held(), &stored[..]);
    }
}

#[test]
fn a_refused_batch_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = Store::open(&dir.path().join("league.db")).unwrap();
    let mut r = s.open_reservoir(&spec("a", 10, 1), BUDGET).unwrap();
    let good: Vec<Vec<f32>> = (0..50).map(sample).collect();
    s.reservoir_add(&mut r, &good).unwrap();
    let before = s.reservoir_samples(&r).unwrap();
    let mut bad = good.clone();
    bad[7][1] = f32::NAN;
    let e = s.reservoir_add(&mut r, &bad).unwrap_err().to_string();
    assert!(e.contains("sample 7") && e.contains("NaN"), "{e}");
    let short = vec![vec![1.0, 2.0]];
    let e = s.reservoir_add(&mut r, &short).unwrap_err().to_string();
    assert!(e.contains("2 floats, not 3"), "{e}");
    assert_eq!(r.seen, 50);
    assert_eq!(s.reservoir_samples(&r).unwrap(), before);
    // Its stream did not move: the next batch lands as it would have.
    let mut twin_store = Store::open(&dir.path().join("twin.db")).unwrap();
    let mut twin = twin_store
        .open_reservoir(&spec("a", 10, 1), BUDGET)
        .unwrap();
    twin_store.reservoir_add(&mut twin, &good).unwrap();
    let more: Vec<Vec<f32>> = (50..80).map(sample).collect();
    s.reservoir_add(&mut r, &more).unwrap();
    twin_store.reservoir_add(&mut twin, &more).unwrap();
    assert_eq!(
        s.reservoir_samples(&r).unwrap(),
        twin_store.reservoir_samples(&twin).unwrap()
    );
}

#[test]
fn a_reservoir_beyond_its_memory_is_a_configuration_error() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = Store::open(&dir.path().join("league.db")).unwrap();
    // The paper's K = 10^6 of a boxer's 113 observations + 32 latents.
    let big = ReservoirSpec {
        agent: "boxer".into(),
        capacity: DEFAULT_CAPACITY,
        obs_dim: 113,
        action_dim: 32,
        seed: 0,
    };
    assert_eq!(big.bytes(), 580_000_000);
    match s.open_reservoir(&big, 256 << 20) {
        Err(ReservoirError::TooLarge {
            need_mib,
            budget_mib,
            ..
        }) => {
            assert_eq!((need_mib, budget_mib), (553, 256));
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("opened a reservoir beyond its budget"),
    }
    assert!(s.open_reservoir(&big, 1 << 30).is_ok(), "fits in 1 GiB");
    // Reopened with other dimensions: refused, naming both.
    let e = s
        .open_reservoir(
            &ReservoirSpec {
                obs_dim: 100,
                ..big
            },
            1 << 30,
        )
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("113 + 32") && e.contains("100 + 32"), "{e}");
}

#[test]
fn numbered_batches_are_stored_once_and_in_order() {
    use striker_league::Stored;
    let dir = tempfile::tempdir().unwrap();
    let mut s = Store::open(&dir.path().join("league.db")).unwrap();
    let mut r = s.open_reservoir(&spec("a", 10, 1), BUDGET).unwrap();
    let b = |from: u64| -> Vec<Vec<f32>> { (from..from + 5).map(sample).collect() };
    assert_eq!(
        s.reservoir_add_batch(&mut r, "x", 1, &b(0)).unwrap(),
        Stored::New
    );
    assert_eq!(
        s.reservoir_add_batch(&mut r, "x", 2, &b(5)).unwrap(),
        Stored::New
    );
    let held = s.reservoir_samples(&r).unwrap();
    // Re-delivered: nothing changes.
    assert_eq!(
        s.reservoir_add_batch(&mut r, "x", 2, &b(5)).unwrap(),
        Stored::Duplicate
    );
    assert_eq!(
        s.reservoir_add_batch(&mut r, "x", 1, &b(0)).unwrap(),
        Stored::Duplicate
    );
    assert_eq!((r.seen, s.reservoir_samples(&r).unwrap()), (10, held));
    // A gap is refused; another sender counts on its own.
    let e = s
        .reservoir_add_batch(&mut r, "x", 4, &b(10))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("batch 4") && e.contains("after its batch 2"),
        "{e}"
    );
    assert_eq!(
        s.reservoir_add_batch(&mut r, "y", 1, &b(10)).unwrap(),
        Stored::New
    );
    assert_eq!(r.seen, 15);
    assert!(
        s.reservoir_add_batch(&mut r, "y", 0, &b(10)).is_err(),
        "numbers start at 1"
    );
}
