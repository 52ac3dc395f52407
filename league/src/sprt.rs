//! A sequential test for a gauntlet: the generalised SPRT on the
//! pentanomial model of corner-swapped bout pairs, with normalised-Elo
//! bounds (as Fishtest tests engine pairs).
//!
//! **Pairs.** A pair is two bouts on one seed with the corners swapped;
//! its score for the challenger, halved, is `a ∈ {0, ¼, ½, ¾, 1}` and the
//! five counts are the data. With `μ` the mean of `a` and `σ²` its
//! variance under a distribution `p` of the five outcomes, the normalised
//! t-value is `t = (μ − ½) / (√2 σ)` (the per-bout score over the per-bout
//! standard deviation, `√2 σ`), and normalised Elo is `nElo = 800 / ln 10 ·
//! t`.
//!
//! **The test.** H0: `nElo = elo0`, H1: `nElo = elo1`. The log-likelihood
//! ratio is `N · (L(t1) − L(t0))`, `N` the pairs and `L(t)` the largest
//! mean log-likelihood `Σ f_i ln p_i` of the observed frequencies `f` over
//! the distributions whose t-value is `t` (the GSPRT: the unknown
//! distribution replaced by its maximum-likelihood estimate under each
//! hypothesis). For a fixed mean `μ` the constraint fixes `σ` and is
//! linear in `p`, so `L` is the maximum over `μ` (golden-section search)
//! of an empirical-likelihood problem, solved by Newton's method on its
//! convex dual: `p_i = f_i / (1 + λ₁ (a_i − μ) + λ₂ ((a_i − μ)² − σ²))`.
//! Empty outcomes get a frequency of [`PRIOR`] pairs so the maximum exists.
//! Stop with H1 when the LLR reaches `ln((1 − β) / α)`, with H0 at
//! `ln(β / (1 − α))`.

/// The pair scores `a` of the five outcomes (challenger's points / 2).
pub const OUTCOMES: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];
/// Pairs added to every outcome's count (Fishtest's regularisation).
pub const PRIOR: f64 = 1e-3;

/// Normalised Elo per unit of t.
pub fn nelo_per_t() -> f64 {
    800.0 / std::f64::consts::LN_10
}

/// The test's settings; every field documents its default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sprt {
    /// H0 and H1, normalised Elo. Default 0 and 5.
    pub elo0: f64,
    pub elo1: f64,
    /// Error rates. Default 0.05 each.
    pub alpha: f64,
    pub beta: f64,
}

impl Default for Sprt {
    fn default() -> Self {
        Sprt {
            elo0: 0.0,
            elo1: 5.0,
            alpha: 0.05,
            beta: 0.05,
        }
    }
}

/// Where the test stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    H0,
    H1,
    Continue,
}

impl Sprt {
    /// (lower, upper) LLR bounds.
    pub fn bounds(&self) -> (f64, f64) {
        (
            (self.beta / (1.0 - self.alpha)).ln(),
            ((1.0 - self.beta) / self.alpha).ln(),
        )
    }

    /// The LLR of pair counts `n` (outcomes in [`OUTCOMES`] order).
    pub fn llr(&self, n: &[u64; 5]) -> f64 {
        let pairs: u64 = n.iter().sum();
        if pairs == 0 {
            return 0.0;
        }
        let f = frequencies(n);
        let t = |e: f64| e / nelo_per_t();
        pairs as f64 * (max_log_likelihood(&f, t(self.elo1)) - max_log_likelihood(&f, t(self.elo0)))
    }

    pub fn decide(&self, n: &[u64; 5]) -> Decision {
        let (lo, hi) = self.bounds();
        let llr = self.llr(n);
        if llr >= hi {
            Decision::H1
        } else if llr <= lo {
            Decision::H0
        } else {
            Decision::Continue
        }
    }
}

/// Observed frequencies with [`PRIOR`] pairs added to each outcome.
pub fn frequencies(n: &[u64; 5]) -> [f64; 5] {
    let total = n.iter().sum::<u64>() as f64 + 5.0 * PRIOR;
    n.map(|k| (k as f64 + PRIOR) / total)
}

/// The t-value of a distribution `p` over [`OUTCOMES`].
pub fn t_value(p: &[f64; 5]) -> f64 {
    let mu: f64 = p.iter().zip(OUTCOMES).map(|(p, a)| p * a).sum();
    let var: f64 = p
        .iter()
        .zip(OUTCOMES)
        .map(|(p, a)| p * (a - mu).powi(2))
        .sum();
    (mu - 0.5) / (2.0 * var).sqrt()
}

/// `max Σ f_i ln p_i` over distributions `p` with t-value `t`, and its
/// maximiser (`-∞` and `f` itself if no distribution with positive
/// weights has that t-value).
pub fn constrained_mle(f: &[f64; 5], t: f64) -> (f64, [f64; 5]) {
    let none = (f64::NEG_INFINITY, *f);
    if t == 0.0 {
        // μ = ½ with any σ: a single linear constraint.
        return match el_solve(f, &OUTCOMES.map(|a| a - 0.5), None) {
            Some(p) => (log_likelihood(f, &p), p),
            None => none,
        };
    }
    // μ − ½ = √2 t σ with σ ≤ ½: μ lies strictly between ½ and ½ + t/√2.
    let (lo, hi) = if t > 0.0 {
        (0.5, (0.5 + t / 2f64.sqrt()).min(1.0))
    } else {
        ((0.5 + t / 2f64.sqrt()).max(0.0), 0.5)
    };
    let sigma = |mu: f64| (mu - 0.5) / (2f64.sqrt() * t);
    let at = |mu: f64| -> Option<(f64, [f64; 5])> {
        if !feasible(mu, sigma(mu)) {
            return None;
        }
        let s = sigma(mu);
        let c = OUTCOMES.map(|a| a - mu);
        let d = OUTCOMES.map(|a| (a - mu).powi(2) - s * s);
        let p = el_solve(f, &c, Some(&d))?;
        Some((log_likelihood(f, &p), p))
    };
    let ll = |mu: f64| at(mu).map_or(f64::NEG_INFINITY, |r| r.0);
    // Not every μ of the interval has a distribution of that mean and σ
    // (near ½ the grid cannot make σ that small, near the far end that
    // large): the best of a grid of μ, then a golden-section search
    // around it.
    const GRID: usize = 100;
    let step = (hi - lo) / GRID as f64;
    let Some((_, m)) = (1..GRID)
        .map(|k| lo + k as f64 * step)
        .map(|mu| (ll(mu), mu))
        .filter(|(l, _)| l.is_finite())
        .max_by(|a, b| a.0.total_cmp(&b.0))
    else {
        return none;
    };
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = ((m - step).max(lo), (m + step).min(hi));
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (ll(x1), ll(x2));
    for _ in 0..200 {
        if f1 < f2 {
            a = x1;
            (x1, f1) = (x2, f2);
            x2 = a + g * (b - a);
            f2 = ll(x2);
        } else {
            b = x2;
            (x2, f2) = (x1, f1);
            x1 = b - g * (b - a);
            f1 = ll(x1);
        }
        if b - a < 1e-13 {
            break;
        }
    }
    [0.5 * (a + b), x1, x2, m]
        .into_iter()
        .filter_map(at)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or(none)
}

/// Whether some distribution over [`OUTCOMES`] with every weight positive
/// has mean `mu` and standard deviation `sigma`: its variance must lie
/// strictly between the least one of that mean (the two grid points
/// around it) and the largest (all weight on 0 and 1).
fn feasible(mu: f64, sigma: f64) -> bool {
    if !(0.0 < mu && mu < 1.0) {
        return false;
    }
    let cell = ((mu * 4.0).floor() / 4.0).min(0.75);
    let least = (mu - cell) * (cell + 0.25 - mu);
    let v = sigma * sigma;
    least < v && v < mu * (1.0 - mu)
}

fn max_log_likelihood(f: &[f64; 5], t: f64) -> f64 {
    constrained_mle(f, t).0
}

fn log_likelihood(f: &[f64; 5], p: &[f64; 5]) -> f64 {
    f.iter()
        .zip(p)
        .map(|(f, p)| {
            if *p > 0.0 {
                f * p.ln()
            } else {
                f64::NEG_INFINITY
            }
        })
        .sum()
}

/// The empirical-likelihood distribution `p_i = f_i / (1 + λ·g_i)` with
/// `Σ p_i g_i = 0` for the one or two constraint vectors `g = (c, d)`:
/// Newton's method on the convex dual `−Σ f_i ln(1 + λ·g_i)`, halving the
/// step to keep every `1 + λ·g_i` positive and the dual falling. `None`
/// when it does not converge to weights that meet the constraints (to
/// [`TOLERANCE`]): a distribution that misses them is no answer (its
/// likelihood can exceed the constrained maximum).
fn el_solve(f: &[f64; 5], c: &[f64; 5], d: Option<&[f64; 5]>) -> Option<[f64; 5]> {
    let k = if d.is_some() { 2 } else { 1 };
    let g = |i: usize| -> [f64; 2] { [c[i], d.map_or(0.0, |d| d[i])] };
    let mut lam = [0.0f64; 2];
    let dual = |lam: &[f64; 2]| -> f64 {
        (0..5)
            .map(|i| {
                let gi = g(i);
                let w = 1.0 + lam[0] * gi[0] + lam[1] * gi[1];
                if w <= 0.0 {
                    f64::INFINITY
                } else {
                    -f[i] * w.ln()
                }
            })
            .sum()
    };
    for _ in 0..500 {
        let (mut grad, mut hess) = ([0.0f64; 2], [[0.0f64; 2]; 2]);
        for (i, fi) in f.iter().enumerate() {
            let gi = g(i);
            let w = 1.0 + lam[0] * gi[0] + lam[1] * gi[1];
            for r in 0..k {
                grad[r] -= fi * gi[r] / w;
                for s in 0..k {
                    hess[r][s] += fi * gi[r] * gi[s] / (w * w);
                }
            }
        }
        let step = if k == 1 {
            [grad[0] / hess[0][0], 0.0]
        } else {
            let det = hess[0][0] * hess[1][1] - hess[0][1] * hess[1][0];
            if det.abs() < 1e-300 {
                break;
            }
            [
                (hess[1][1] * grad[0] - hess[0][1] * grad[1]) / det,
                (hess[0][0] * grad[1] - hess[1][0] * grad[0]) / det,
            ]
        };
        let now = dual(&lam);
        let mut h = 1.0;
        // Near the optimum the dual changes by less than its rounding:
        // a step that keeps it within that is taken.
        let slack = 1e-14 * now.abs().max(1.0);
        let next = loop {
            let cand = [lam[0] - h * step[0], lam[1] - h * step[1]];
            if dual(&cand) <= now + slack {
                break cand;
            }
            if h < 1e-12 {
                break lam;
            }
            h *= 0.5;
        };
        let moved = ((next[0] - lam[0]).abs()).max((next[1] - lam[1]).abs());
        lam = next;
        if moved < 1e-15 {
            break;
        }
    }
    let p: [f64; 5] = std::array::from_fn(|i| {
        let gi = g(i);
        f[i] / (1.0 + lam[0] * gi[0] + lam[1] * gi[1])
    });
    // At the optimum Σ p = 1 and Σ p g = 0 hold without normalising.
    let total: f64 = p.iter().sum();
    let miss = |v: &[f64; 5]| p.iter().zip(v).map(|(p, v)| p * v).sum::<f64>().abs();
    let ok = p.iter().all(|&x| x > 0.0)
        && (total - 1.0).abs() < TOLERANCE
        && miss(c) < TOLERANCE
        && d.is_none_or(|d| miss(d) < TOLERANCE);
    ok.then(|| p.map(|x| x / total))
}

/// How closely [`el_solve`]'s weights must meet their constraints.
pub const TOLERANCE: f64 = 1e-9;
