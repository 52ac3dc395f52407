//! The payoff matrix of a set of bouts, and the cycles of its majority
//! graph.
//!
//! Cell `(i, j)` is row `i`'s mean score against column `j` (win 1, draw
//! ½, loss 0) over their bouts, with a 95 % Wilson score interval on it
//! (the score treated as a proportion of `games`; with draws the true
//! variance is smaller, so the interval is conservative). The majority
//! graph has an edge `i → j` when `i`'s score against `j` is above ½;
//! [`cycles`] lists its 3-cycles (`a` beats `b` beats `c` beats `a`), each
//! once, starting from its smallest index: a league with such cycles has
//! no ordering that a single rating can express.

use crate::ratings::Game;
use serde::Serialize;

/// z of a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// One cell of the payoff matrix.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Cell {
    pub games: u32,
    /// The row's mean score (NaN without games).
    pub score: f64,
    /// 95 % Wilson interval (0, 1 without games).
    pub lo: f64,
    pub hi: f64,
}

/// The `n × n` payoff matrix of `games` (row-major; the diagonal is empty).
pub fn payoff(n: usize, games: &[Game]) -> Vec<Cell> {
    let mut points = vec![0.0; n * n];
    let mut count = vec![0u32; n * n];
    for g in games {
        points[g.a * n + g.b] += g.score;
        points[g.b * n + g.a] += 1.0 - g.score;
        count[g.a * n + g.b] += 1;
        count[g.b * n + g.a] += 1;
    }
    points
        .iter()
        .zip(&count)
        .map(|(&p, &k)| {
            let (lo, hi) = wilson(p, k);
            Cell {
                games: k,
                score: if k > 0 { p / k as f64 } else { f64::NAN },
                lo,
                hi,
            }
        })
        .collect()
}

/// The 95 % Wilson score interval of `points` out of `games`.
pub fn wilson(points: f64, games: u32) -> (f64, f64) {
    if games == 0 {
        return (0.0, 1.0);
    }
    let n = games as f64;
    let p = points / n;
    let z2 = Z95 * Z95;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The 3-cycles `[a, b, c]` of the majority graph of an `n × n` payoff
/// matrix (`a` beats `b`, `b` beats `c`, `c` beats `a`; `a` the smallest).
pub fn cycles(n: usize, m: &[Cell]) -> Vec<[usize; 3]> {
    let beats = |i: usize, j: usize| m[i * n + j].games > 0 && m[i * n + j].score > 0.5;
    let mut out = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            for c in a + 1..n {
                if b != c && beats(a, b) && beats(b, c) && beats(c, a) {
                    out.push([a, b, c]);
                }
            }
        }
    }
    out
}
