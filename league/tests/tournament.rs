//! Tournament manifests: a round robin of six schedules every pairing's
//! corner-swapped pairs on shared seeds under unique ids, a gauntlet
//! pairs its challenger with the rest, bad manifests are refused naming
//! the problem, and the store is the tournament's progress.

use striker_league::store::{BoutRecord, Outcome, Participant, Store};
use striker_league::tournament::{Format, Manifest, pending};

const RR: &str = r#"
name = "warmup-rr"
participants = ["latent", "latent-no-amp", "raw", "raw-amp", "standing", "boxer"]
format = "round-robin"
bouts_per_pairing = 100
seed = 1
engine = "mujoco"
"#;

#[test]
fn a_round_robin_schedules_corner_swapped_pairs_under_unique_ids() {
    let m = Manifest::parse(RR).unwrap();
    assert_eq!(m.format, Format::RoundRobin);
    assert_eq!(m.pairings().len(), 15);
    let s = m.schedule();
    assert_eq!(s.len(), 15 * 100);
    let ids: std::collections::BTreeSet<_> = s.iter().map(|b| &b.id).collect();
    assert_eq!(ids.len(), s.len(), "unique ids");
    let seeds: std::collections::BTreeSet<_> = s.iter().map(|b| b.seed).collect();
    assert_eq!(seeds.len(), 15 * 50, "one seed per pair");
    for pair in s.chunks(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert_eq!((a.pairing, a.round, a.seed), (b.pairing, b.round, b.seed));
        assert_eq!((a.corner, b.corner), (0, 1));
        assert_eq!((&a.red, &a.blue), (&b.blue, &b.red));
    }
    let per: Vec<usize> = m
        .participants
        .iter()
        .map(|p| s.iter().filter(|b| &b.red == p || &b.blue == p).count())
        .collect();
    assert_eq!(per, [500; 6], "each meets the five others 100 times");
    assert_eq!(Manifest::parse(RR).unwrap().schedule(), s, "deterministic");
}

#[test]
fn a_gauntlet_pairs_the_challenger_with_every_other() {
    let text = RR.replace(
        "format = \"round-robin\"",
        "format = \"gauntlet\"\nchallenger = \"raw\"",
    );
    let m = Manifest::parse(&text).unwrap();
    let names: Vec<_> = m
        .pairings()
        .iter()
        .map(|&(i, j)| (m.participants[i].as_str(), m.participants[j].as_str()))
        .collect();
    assert_eq!(
        names,
        [
            ("raw", "latent"),
            ("raw", "latent-no-amp"),
            ("raw", "raw-amp"),
            ("raw", "standing"),
            ("raw", "boxer")
        ]
    );
}

#[test]
fn bad_manifests_are_refused_naming_the_problem() {
    for (from, to, says) in [
        (
            "bouts_per_pairing = 100",
            "bouts_per_pairing = 7",
            "bouts_per_pairing = 7",
        ),
        (
            "bouts_per_pairing = 100",
            "bouts_per_pairing = 4000000000",
            "bouts_per_pairing",
        ),
        ("\"boxer\"]", "\"latent\"]", "listed twice"),
        (
            "format = \"round-robin\"",
            "format = \"gauntlet\"",
            "challenger",
        ),
        ("format = \"round-robin\"", "format = \"swiss\"", "swiss"),
        ("seed = 1", "seed = 1\nbogus = 2", "bogus"),
        ("name = \"warmup-rr\"", "name = \"a/b\"", "without `/`"),
        (
            "engine = \"mujoco\"",
            "engine = \"bullet\"",
            "engine `bullet`",
        ),
        (
            "engine = \"mujoco\"",
            "engine = \"mujoco\"\n[bout]\nspawn_distance = [1.5, 0.6]",
            "spawn_distance",
        ),
        (
            "engine = \"mujoco\"",
            "engine = \"mujoco\"\n[bout]\nseconds = nan",
            "bout.seconds",
        ),
        (
            "engine = \"mujoco\"",
            "engine = \"mujoco\"\n[sprt]\nelo1 = 5.0",
            "gauntlet",
        ),
    ] {
        let text = RR.replace(from, to);
        let e = Manifest::parse(&text).unwrap_err().to_string();
        assert!(e.contains(says), "{to}: {e}");
    }
}

#[test]
fn the_store_is_the_progress() {
    let m = Manifest::parse(RR).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut store = Store::open(&dir.path().join("league.db")).unwrap();
    let ids: Vec<i64> = m
        .participants
        .iter()
        .map(|p| store.add_policy(&Participant::scripted(p, p)).unwrap())
        .collect();
    let id_of = |name: &str| ids[m.participants.iter().position(|p| p == name).unwrap()];
    let all = pending(&m, &store).unwrap();
    assert_eq!(all.len(), 1500);
    for s in all.iter().step_by(3) {
        store
            .record_bout(&BoutRecord {
                tournament: m.name.clone(),
                pairing: s.pairing,
                round: s.round,
                corner: s.corner,
                red: id_of(&s.red),
                blue: id_of(&s.blue),
                seed: s.seed,
                engine: m.engine.clone(),
                config_hash: "0".into(),
                binary_version: "0.1.0".into(),
                outcome: Outcome::Draw,
                fallen: [false, false],
                metrics: Default::default(),
                duration_s: 20.0,
                actor: "actor-0".into(),
            })
            .unwrap();
    }
    let left = pending(&m, &store).unwrap();
    assert_eq!(left.len(), 1000);
    assert!(left.iter().all(|s| store.bout(&s.id).unwrap().is_none()));
}

#[test]
fn bout_settings_and_a_gauntlets_sprt_are_read() {
    let text = RR.replace(
        "format = \"round-robin\"",
        "format = \"gauntlet\"\nchallenger = \"raw\"",
    ) + "[bout]\nseconds = 12.5\nrandomization = true\n[sprt]\nelo1 = 10.0\n";
    let m = Manifest::parse(&text).unwrap();
    assert_eq!(m.bout.seconds, Some(12.5));
    assert_eq!(m.bout.randomization, Some(true));
    assert_eq!(m.bout.spawn_distance, None);
    let s = m.sprt.unwrap();
    assert_eq!((s.elo0, s.elo1, s.alpha, s.beta), (0.0, 10.0, 0.05, 0.05));
    for bad in ["alpha = 0.7", "elo0 = 20.0"] {
        let e = Manifest::parse(&(text.clone() + bad))
            .unwrap_err()
            .to_string();
        assert!(e.contains("sprt"), "{bad}: {e}");
    }
}

#[test]
fn complete_pairs_are_counted_for_the_first_participant() {
    use striker_league::tournament::pair_counts;
    let b = |round: u32, corner: u8, outcome| BoutRecord {
        tournament: "g".into(),
        pairing: 0,
        round,
        corner,
        red: 1,
        blue: 2,
        seed: round as u64,
        engine: "rapier".into(),
        config_hash: "0".into(),
        binary_version: "0".into(),
        outcome,
        fallen: [false, false],
        metrics: Default::default(),
        duration_s: 1.0,
        actor: "a".into(),
    };
    use Outcome::{Blue, Draw, Red};
    let bouts = [
        // Round 0: the first wins as red and as blue: 4 half-points.
        b(0, 0, Red),
        b(0, 1, Blue),
        // Round 1: wins as red, loses as blue: 2.
        b(1, 0, Red),
        b(1, 1, Red),
        // Round 2: a draw and a win as blue: 3.
        b(2, 0, Draw),
        b(2, 1, Blue),
        // Round 3: only one corner stored: not a pair yet.
        b(3, 0, Red),
        // Round 4: two losses: 0.
        b(4, 0, Blue),
        b(4, 1, Red),
    ];
    assert_eq!(pair_counts(&bouts), [1, 0, 1, 1, 1]);
}
