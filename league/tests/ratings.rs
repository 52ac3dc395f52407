//! Bradley–Terry ratings: the maximum-likelihood fit equals PyPI `choix`'s
//! on the same synthetic results (draws included), recovers known
//! strengths within its bootstrap intervals (nominal 95 %; the percentile
//! bootstrap covers 90 % here, 144 of 160 intervals: it runs a little
//! narrow on 500-bout samples), puts a 64 % score 100 Elo apart, and refuses results without
//! a finite maximum, naming the participant.
//!
//! The `choix` check needs `python3 -m pip install choix` (scripts/test
//! does it); `STRIKER_SKIP_PYTHON=1` skips it.

mod common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use striker_league::ratings::{
    ELO_PER_NAT, Game, RatingError, bradley_terry, elo, elo_with_intervals,
};

/// `games` bouts between random pairs of participants of log-strengths
/// `theta`; a draw with probability `draw`, else a Bradley–Terry win.
fn synthetic(theta: &[f64], games: usize, draw: f64, seed: u64) -> Vec<Game> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = theta.len();
    (0..games)
        .map(|_| {
            let a = rng.random_range(0..n);
            let b = (a + rng.random_range(1..n)) % n;
            let p = 1.0 / (1.0 + (theta[b] - theta[a]).exp());
            let score = if rng.random::<f64>() < draw {
                0.5
            } else if rng.random::<f64>() < p {
                1.0
            } else {
                0.0
            };
            Game { a, b, score }
        })
        .collect()
}

#[test]
fn the_fit_matches_choix_maximum_likelihood() {
    if common::skip_python("the choix cross-check") {
        return;
    }
    let theta = [0.0, 0.5, -0.3, 1.0, -1.0, 0.2];
    let games = synthetic(&theta, 900, 0.15, 7);
    let ours = bradley_terry(theta.len(), &games).unwrap();
    // choix takes (winner, loser) pairs: a win is two of them, a draw one
    // each way (the same likelihood, doubled).
    let mut pairs = Vec::new();
    for g in &games {
        match g.score {
            1.0 => pairs.extend([(g.a, g.b), (g.a, g.b)]),
            0.0 => pairs.extend([(g.b, g.a), (g.b, g.a)]),
            _ => pairs.extend([(g.a, g.b), (g.b, g.a)]),
        }
    }
    let script = format!(
        "import choix, json\nprint(json.dumps(list(choix.ilsr_pairwise({}, {:?}, alpha=0.0, max_iter=100000, tol=1e-13))))",
        theta.len(),
        pairs
    );
    let theirs = common::python_floats(&script, "choix");
    let mean = theirs.iter().sum::<f64>() / theirs.len() as f64;
    let worst = ours
        .iter()
        .zip(&theirs)
        .map(|(a, b)| (a - (b - mean)).abs())
        .fold(0.0, f64::max);
    eprintln!("ours {ours:.4?}\nchoix {theirs:.4?}\nlargest difference {worst:.2e}");
    assert!(worst < 1e-6, "largest difference {worst}");
}

#[test]
fn bootstrap_intervals_cover_known_strengths() {
    let elo_true = [0.0, 150.0, -100.0, 60.0, -220.0];
    let theta: Vec<f64> = elo_true.iter().map(|e| e / ELO_PER_NAT).collect();
    let (reps, mut inside, mut total) = (40, 0, 0);
    for rep in 0..reps {
        let games = synthetic(&theta, 500, 0.1, 100 + rep);
        let rated = elo_with_intervals(theta.len(), &games, 0, 200, rep).unwrap();
        assert_eq!(rated[0], (0.0, 0.0, 0.0), "the anchor");
        for (i, &(e, lo, hi)) in rated.iter().enumerate().skip(1) {
            assert!(lo <= e && e <= hi, "{i}: {lo} {e} {hi}");
            inside += (lo <= elo_true[i] && elo_true[i] <= hi) as usize;
            total += 1;
        }
    }
    let coverage = inside as f64 / total as f64;
    eprintln!("95 % intervals cover the true rating in {inside} of {total} ({coverage:.3})");
    assert!((0.88..=1.0).contains(&coverage), "coverage {coverage}");
}

#[test]
fn a_64_percent_score_is_100_elo() {
    let mut games = vec![
        Game {
            a: 0,
            b: 1,
            score: 1.0
        };
        64
    ];
    games.extend(vec![
        Game {
            a: 0,
            b: 1,
            score: 0.0
        };
        36
    ]);
    let e = elo(&bradley_terry(2, &games).unwrap(), 1);
    assert!(
        (e[0] - ELO_PER_NAT * (64.0f64 / 36.0).ln()).abs() < 1e-9,
        "{e:?}"
    );
    assert!((e[0] - 99.95).abs() < 0.01, "{e:?}");
    // Draws count half: 50 draws and 14 + 36 decisive games give the same.
    let mut drawn = vec![
        Game {
            a: 0,
            b: 1,
            score: 0.5
        };
        56
    ];
    drawn.extend(vec![
        Game {
            a: 0,
            b: 1,
            score: 1.0
        };
        36
    ]);
    drawn.extend(vec![
        Game {
            a: 0,
            b: 1,
            score: 0.0
        };
        8
    ]);
    let d = elo(&bradley_terry(2, &drawn).unwrap(), 1);
    assert!((d[0] - e[0]).abs() < 1e-9, "{d:?} vs {e:?}");
}

#[test]
fn results_without_a_finite_maximum_name_the_participant() {
    // 2 never scores: no finite rating.
    let games = [
        Game {
            a: 0,
            b: 1,
            score: 1.0,
        },
        Game {
            a: 1,
            b: 0,
            score: 1.0,
        },
        Game {
            a: 2,
            b: 0,
            score: 0.0,
        },
        Game {
            a: 1,
            b: 2,
            score: 1.0,
        },
    ];
    let e = bradley_terry(3, &games).unwrap_err();
    assert!(matches!(e, RatingError::NoMaximum(2, _)), "{e}");
    assert!(e.to_string().contains("participant 2"), "{e}");
    let bad = [Game {
        a: 0,
        b: 3,
        score: 1.0,
    }];
    assert!(matches!(
        bradley_terry(3, &bad),
        Err(RatingError::BadParticipant { index: 0, .. })
    ));
    let bad = [Game {
        a: 0,
        b: 1,
        score: 0.7,
    }];
    assert!(matches!(
        bradley_terry(2, &bad),
        Err(RatingError::BadScore { index: 0, .. })
    ));
    let bad = [Game {
        a: 1,
        b: 1,
        score: 1.0,
    }];
    assert!(matches!(
        bradley_terry(2, &bad),
        Err(RatingError::BadParticipant { .. })
    ));
}

#[test]
fn the_payoff_matrix_is_zero_sum_and_its_cycles_are_found() {
    use striker_league::payoff::{cycles, payoff, wilson};
    // Rock (0) beats scissors (2) beats paper (1) beats rock, 7 of 10 each,
    // and 3 loses 6 of 10 to everyone.
    let mut games = Vec::new();
    for (w, l) in [(0, 2), (2, 1), (1, 0)] {
        games.extend(vec![
            Game {
                a: w,
                b: l,
                score: 1.0
            };
            7
        ]);
        games.extend(vec![
            Game {
                a: l,
                b: w,
                score: 1.0
            };
            3
        ]);
    }
    for i in 0..3 {
        games.extend(vec![
            Game {
                a: i,
                b: 3,
                score: 1.0
            };
            6
        ]);
        games.extend(vec![
            Game {
                a: 3,
                b: i,
                score: 0.5
            };
            8
        ]);
    }
    let m = payoff(4, &games);
    for i in 0..4 {
        for j in 0..4 {
            let (c, d) = (m[i * 4 + j], m[j * 4 + i]);
            assert_eq!(c.games, d.games);
            if i != j {
                assert!((c.score + d.score - 1.0).abs() < 1e-12, "{i} {j}");
                assert!(c.lo <= c.score && c.score <= c.hi);
            }
        }
    }
    let cell = |i: usize, j: usize| m[i * 4 + j];
    assert_eq!(cell(0, 2).score, 0.7);
    assert_eq!(cell(3, 1).score, 4.0 / 14.0);
    assert_eq!(cycles(4, &m), [[0, 2, 1]]);
    // Without the cycle (rock also beats paper), none.
    games.extend(vec![
        Game {
            a: 0,
            b: 1,
            score: 1.0
        };
        10
    ]);
    assert!(cycles(4, &payoff(4, &games)).is_empty());
    // Wilson 95 % for 8 of 10: [0.490, 0.943].
    let (lo, hi) = wilson(8.0, 10);
    assert!(
        (lo - 0.4902).abs() < 1e-4 && (hi - 0.9433).abs() < 1e-4,
        "{lo} {hi}"
    );
    assert_eq!(wilson(0.0, 0), (0.0, 1.0));
}

#[test]
fn records_rate_as_the_games_they_sum_and_take_continuous_scores() {
    use striker_league::ratings::{Record, bradley_terry_records};
    // 0 beats 1 three times in four, 1 beats 2 twice in four (one draw
    // each way), 2 beats 0 once in two.
    let games = [
        (0, 1, 1.0),
        (0, 1, 1.0),
        (0, 1, 1.0),
        (0, 1, 0.0),
        (1, 2, 1.0),
        (1, 2, 0.5),
        (1, 2, 0.5),
        (1, 2, 0.0),
        (2, 0, 1.0),
        (2, 0, 0.0),
    ]
    .map(|(a, b, score)| Game { a, b, score });
    let records = [
        Record {
            a: 0,
            b: 1,
            score: 3.0,
            count: 4.0,
        },
        Record {
            a: 1,
            b: 2,
            score: 2.0,
            count: 4.0,
        },
        Record {
            a: 2,
            b: 0,
            score: 1.0,
            count: 2.0,
        },
    ];
    let g = bradley_terry(3, &games).unwrap();
    let r = bradley_terry_records(3, &records).unwrap();
    for (x, y) in g.iter().zip(&r) {
        assert!((x - y).abs() < 1e-9, "{g:?} vs {r:?}");
    }
    // A continuous score (the circle's (1 + payoff) / 2 summed) is fine.
    let cont = [
        Record {
            a: 0,
            b: 1,
            score: 0.7,
            count: 1.0,
        },
        Record {
            a: 1,
            b: 0,
            score: 0.4,
            count: 1.0,
        },
    ];
    let t = bradley_terry_records(2, &cont).unwrap();
    assert!(t[0] > t[1]);
    // Scores outside [0, count] are refused.
    let bad = [Record {
        a: 0,
        b: 1,
        score: 2.0,
        count: 1.0,
    }];
    assert!(bradley_terry_records(2, &bad).is_err());
    // No path of positive scores back to 0: no finite maximum.
    let one_way = [Record {
        a: 0,
        b: 1,
        score: 3.0,
        count: 3.0,
    }];
    assert!(bradley_terry_records(2, &one_way).is_err());
}
