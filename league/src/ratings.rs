//! Bradley–Terry ratings by maximum likelihood, on the Elo scale, with
//! bootstrap intervals.
//!
//! **Model.** Participant `i` has a log-strength `θ_i`; in a bout between
//! `i` and `j`, `P(i beats j) = 1 / (1 + exp(θ_j − θ_i))`. A draw counts as
//! half a win for each side (the likelihood of a draw is that of half a
//! win and half a loss, so the fit weighs it like a split pair). The
//! log-likelihood over games `(a, b, s)`, `s` a's score in {1, ½, 0}:
//!
//! ```text
//! ℓ(θ) = Σ s log σ(θ_a − θ_b) + (1 − s) log σ(θ_b − θ_a)
//! ```
//!
//! is maximised by Hunter's (2004) minorise–maximise iteration on
//! `π = exp θ`: `π_i ← W_i / Σ_j N_ij / (π_i + π_j)` (`W_i` i's total
//! score, `N_ij` the games between i and j), then the mean of `θ` is set to
//! 0. The maximum exists and is unique exactly when the digraph with an
//! edge `i → j` whenever i scored against j is strongly connected (Zermelo,
//! Ford); [`bradley_terry`] checks that first and names a participant
//! that breaks it.
//!
//! **Elo scale**: `400 / ln 10 · (θ_i − θ_anchor)`, so the anchor has 0 and
//! a 100-point gap is a 64 % expected score. **Intervals**: the 2.5th and
//! 97.5th percentiles of the anchored ratings refitted on bootstrap
//! resamples of the games (with replacement; resamples without a finite
//! maximum are redrawn, at most [`MAX_REDRAWS`] times in all).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One bout between `a` and `b`; `score` is a's: 1 win, 0.5 draw, 0 loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Game {
    pub a: usize,
    pub b: usize,
    pub score: f64,
}

/// Elo points per unit of log-strength.
pub const ELO_PER_NAT: f64 = 400.0 / std::f64::consts::LN_10;

/// The iteration stops when no `θ` moves more than this.
pub const TOLERANCE: f64 = 1e-12;
/// At most this many iterations.
pub const MAX_ITERATIONS: usize = 100_000;
/// Bootstrap resamples without a finite maximum redrawn, in all.
pub const MAX_REDRAWS: usize = 1000;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RatingError {
    #[error("game {index}: participants {a} and {b} for {n} participants")]
    BadParticipant {
        index: usize,
        a: usize,
        b: usize,
        n: usize,
    },
    #[error("game {index}: score {score} is not 0, 0.5 or 1")]
    BadScore { index: usize, score: f64 },
    #[error(
        "no finite maximum-likelihood rating: participant {0} {1} (every participant needs a path of wins or draws to and from every other)"
    )]
    NoMaximum(usize, &'static str),
    #[error("the iteration did not converge in {MAX_ITERATIONS} steps")]
    NoConvergence,
    #[error("{redraws} bootstrap resamples had no finite maximum")]
    Bootstrap { redraws: usize },
}

/// The maximum-likelihood log-strengths of `n` participants (mean 0).
pub fn bradley_terry(n: usize, games: &[Game]) -> Result<Vec<f64>, RatingError> {
    check(n, games)?;
    let records: Vec<Record> = games
        .iter()
        .map(|g| Record {
            a: g.a,
            b: g.b,
            score: g.score,
            count: 1.0,
        })
        .collect();
    bradley_terry_records(n, &records)
}

/// `count` games of `a` against `b` in which `a` scored `score` in all
/// (draws as half): a pairing's record, as self-play's aggregated
/// matches and continuous payoffs give them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    pub a: usize,
    pub b: usize,
    pub score: f64,
    pub count: f64,
}

/// [`bradley_terry`] on records (scores anywhere in `[0, count]`); needs,
/// as there, a path of positive scores to and from every participant.
pub fn bradley_terry_records(n: usize, records: &[Record]) -> Result<Vec<f64>, RatingError> {
    for (index, r) in records.iter().enumerate() {
        if r.a >= n || r.b >= n || r.a == r.b {
            return Err(RatingError::BadParticipant {
                index,
                a: r.a,
                b: r.b,
                n,
            });
        }
        if !(r.count > 0.0 && (0.0..=r.count).contains(&r.score)) {
            return Err(RatingError::BadScore {
                index,
                score: r.score,
            });
        }
    }
    reachable(
        n,
        records
            .iter()
            .flat_map(|r| {
                let fwd = (r.score > 0.0).then_some((r.a, r.b));
                let back = (r.score < r.count).then_some((r.b, r.a));
                fwd.into_iter().chain(back)
            })
            .collect(),
    )?;
    let mut wins = vec![0.0; n];
    let mut count = vec![0.0; n * n];
    for r in records {
        wins[r.a] += r.score;
        wins[r.b] += r.count - r.score;
        count[r.a * n + r.b] += r.count;
        count[r.b * n + r.a] += r.count;
    }
    let mut pi = vec![1.0; n];
    for _ in 0..MAX_ITERATIONS {
        let mut next: Vec<f64> = (0..n)
            .map(|i| {
                let den: f64 = (0..n)
                    .filter(|&j| j != i && count[i * n + j] > 0.0)
                    .map(|j| count[i * n + j] / (pi[i] + pi[j]))
                    .sum();
                wins[i] / den
            })
            .collect();
        let mean = next.iter().map(|p| p.ln()).sum::<f64>() / n as f64;
        next.iter_mut().for_each(|p| *p = (p.ln() - mean).exp());
        let moved = next
            .iter()
            .zip(&pi)
            .map(|(a, b)| (a.ln() - b.ln()).abs())
            .fold(0.0, f64::max);
        pi = next;
        if moved < TOLERANCE {
            return Ok(pi.iter().map(|p| p.ln()).collect());
        }
    }
    Err(RatingError::NoConvergence)
}

/// Validates the games and the existence of a finite maximum.
fn check(n: usize, games: &[Game]) -> Result<(), RatingError> {
    for (index, g) in games.iter().enumerate() {
        if g.a >= n || g.b >= n || g.a == g.b {
            return Err(RatingError::BadParticipant {
                index,
                a: g.a,
                b: g.b,
                n,
            });
        }
        if ![0.0, 0.5, 1.0].contains(&g.score) {
            return Err(RatingError::BadScore {
                index,
                score: g.score,
            });
        }
    }
    let mut edges = Vec::new();
    for g in games {
        if g.score > 0.0 {
            edges.push((g.a, g.b));
        }
        if g.score < 1.0 {
            edges.push((g.b, g.a));
        }
    }
    reachable(n, edges)
}

/// With an edge `i → j` for every `i` that scored against `j`: fails
/// unless every participant is reachable from participant 0 and reaches it.
fn reachable(n: usize, edges: Vec<(usize, usize)>) -> Result<(), RatingError> {
    // `scored[i]` lists the j that i scored against (an edge i → j).
    let mut scored = vec![Vec::new(); n];
    let mut conceded = vec![Vec::new(); n];
    for (i, j) in edges {
        scored[i].push(j);
        conceded[j].push(i);
    }
    for (edges, what) in [
        (
            &scored,
            "cannot be reached from participant 0 through wins or draws",
        ),
        (&conceded, "has no path of wins or draws to participant 0"),
    ] {
        let mut seen = vec![false; n];
        let mut stack = vec![0];
        seen[0] = n > 0;
        while let Some(i) = stack.pop() {
            for &j in &edges[i] {
                if !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(RatingError::NoMaximum(i, what));
        }
    }
    Ok(())
}

/// Log-strengths on the Elo scale with `anchor` at 0.
pub fn elo(theta: &[f64], anchor: usize) -> Vec<f64> {
    theta
        .iter()
        .map(|t| ELO_PER_NAT * (t - theta[anchor]))
        .collect()
}

/// Per participant: (anchored Elo, 2.5th, 97.5th percentile over
/// `resamples` bootstrap refits, seeded).
pub fn elo_with_intervals(
    n: usize,
    games: &[Game],
    anchor: usize,
    resamples: usize,
    seed: u64,
) -> Result<Vec<(f64, f64, f64)>, RatingError> {
    let point = elo(&bradley_terry(n, games)?, anchor);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draws: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); n];
    let mut redraws = 0;
    let mut sample = Vec::with_capacity(games.len());
    while draws[0].len() < resamples {
        sample.clear();
        sample.extend((0..games.len()).map(|_| games[rng.random_range(0..games.len())]));
        match bradley_terry(n, &sample) {
            Ok(theta) => {
                for (d, e) in draws.iter_mut().zip(elo(&theta, anchor)) {
                    d.push(e);
                }
            }
            Err(RatingError::NoMaximum(..)) if redraws < MAX_REDRAWS => redraws += 1,
            Err(RatingError::NoMaximum(..)) => return Err(RatingError::Bootstrap { redraws }),
            Err(e) => return Err(e),
        }
    }
    Ok(point
        .into_iter()
        .zip(draws)
        .map(|(p, mut d)| {
            d.sort_by(f64::total_cmp);
            (p, percentile(&d, 0.025), percentile(&d, 0.975))
        })
        .collect())
}

/// Linear interpolation between order statistics of sorted `x`.
fn percentile(x: &[f64], q: f64) -> f64 {
    let pos = q * (x.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos.fract());
    if i + 1 < x.len() {
        x[i] * (1.0 - f) + x[i + 1] * f
    } else {
        x[i]
    }
}
