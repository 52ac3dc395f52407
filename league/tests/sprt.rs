//! The pentanomial GSPRT: its constrained maximum likelihood equals a
//! reference computed independently (SciPy's SLSQP maximising the same
//! likelihood under the t-value constraint), and on synthetic pair
//! outcomes drawn under H0 and under H1 it accepts the hypothesis they
//! were drawn under at about its error rates.
//!
//! The reference needs `python3` with SciPy (scripts/test installs it with
//! `choix`); `STRIKER_SKIP_PYTHON=1` skips that test.

mod common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use striker_league::sprt::{Decision, Sprt, constrained_mle, frequencies, nelo_per_t, t_value};

const COUNTS: [[u64; 5]; 6] = [
    [13, 37, 50, 25, 3],
    [2, 30, 120, 40, 8],
    [0, 10, 60, 12, 0],
    [40, 5, 10, 5, 40],
    // One-sided: every pair lost, every pair won.
    [5, 0, 0, 0, 0],
    [0, 0, 0, 0, 40],
];

#[test]
fn the_constrained_maximum_matches_a_scipy_reference() {
    if common::skip_python("the SciPy reference") {
        return;
    }
    let ts = [-0.1, -0.02, 0.0, 0.015, 0.08, 50.0 / nelo_per_t()];
    let mut ours = Vec::new();
    for n in &COUNTS {
        let f = frequencies(n);
        for &t in &ts {
            let (l, p) = constrained_mle(&f, t);
            assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            assert!(
                (t_value(&p) - t).abs() < 1e-7,
                "t({p:?}) = {} vs {t}",
                t_value(&p)
            );
            ours.push(l);
        }
    }
    let freqs: Vec<[f64; 5]> = COUNTS.iter().map(frequencies).collect();
    let script = format!(
        r#"
import json, numpy as np
from scipy.optimize import minimize
a = np.array([0, .25, .5, .75, 1.0])
def tval(p):
    mu = p @ a
    return (mu - .5) / np.sqrt(2 * (p @ (a - mu) ** 2))
out = []
for f in {freqs:?}:
    f = np.array(f)
    for t in {ts:?}:
        best = -np.inf
        for start in (f, np.full(5, .2), (f + .2) / 2):
            r = minimize(lambda p: -(f @ np.log(p)), start, method="SLSQP",
                         bounds=[(1e-12, 1)] * 5,
                         constraints=[{{"type": "eq", "fun": lambda p: p.sum() - 1}},
                                      {{"type": "eq", "fun": lambda p: tval(p) - t}}],
                         options={{"ftol": 1e-15, "maxiter": 2000}})
            if r.success and abs(tval(r.x) - t) < 1e-8:
                best = max(best, -r.fun)
        out.append(best)
print(json.dumps(out))
"#
    );
    let theirs = common::python_floats(&script, "scipy");
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        // SLSQP finds a local maximum: ours must be at least as high (to
        // 1e-6: one-sided data put the maximum near where no distribution
        // with positive weights is left), and equal where the reference
        // converged to the same point.
        assert!(a + 1e-6 >= *b, "case {k}: ours {a} below the reference {b}");
        assert!((a - b).abs() < 1e-6, "case {k}: ours {a}, reference {b}");
    }
    eprintln!(
        "{} constrained maxima agree with SLSQP within 1e-6",
        ours.len()
    );
}

/// A distribution of pair outcomes with normalised Elo `nelo`: the
/// constrained maximum-likelihood fit of a draw-heavy base at that t.
fn distribution(nelo: f64) -> [f64; 5] {
    let base = [0.05, 0.2, 0.5, 0.2, 0.05];
    constrained_mle(&base, nelo / nelo_per_t()).1
}

/// Runs sequential tests on pairs drawn from `p`; returns (H1 accepted,
/// H0 accepted, mean pairs).
fn simulate(sprt: &Sprt, p: &[f64; 5], tests: usize, seed: u64) -> (usize, usize, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut h1, mut h0, mut pairs) = (0, 0, 0usize);
    for _ in 0..tests {
        let mut n = [0u64; 5];
        loop {
            // Check every 8 pairs, as a tournament would between batches.
            for _ in 0..8 {
                let u: f64 = rng.random();
                let mut acc = 0.0;
                let k = p.iter().position(|&q| {
                    acc += q;
                    u < acc
                });
                n[k.unwrap_or(4)] += 1;
            }
            match sprt.decide(&n) {
                Decision::H1 => {
                    h1 += 1;
                    break;
                }
                Decision::H0 => {
                    h0 += 1;
                    break;
                }
                Decision::Continue => {}
            }
        }
        pairs += n.iter().sum::<u64>() as usize;
    }
    (h1, h0, pairs as f64 / tests as f64)
}

#[test]
fn it_accepts_the_hypothesis_the_pairs_were_drawn_under() {
    let sprt = Sprt {
        elo0: 0.0,
        elo1: 60.0,
        ..Sprt::default()
    };
    for (nelo, want) in [(0.0, Decision::H0), (60.0, Decision::H1)] {
        let p = distribution(nelo);
        assert!((t_value(&p) * nelo_per_t() - nelo).abs() < 1e-6);
        let (h1, h0, mean) = simulate(&sprt, &p, 200, 11 + nelo as u64);
        let right = if want == Decision::H1 { h1 } else { h0 };
        eprintln!("drawn at nElo {nelo}: H1 {h1}, H0 {h0} of 200, {mean:.0} pairs on average");
        assert!(
            right >= 180,
            "nElo {nelo}: {right} of 200 right (alpha = beta = 0.05)"
        );
    }
}

#[test]
fn the_llr_is_zero_without_pairs_and_its_sign_follows_the_score() {
    let sprt = Sprt::default();
    assert_eq!(sprt.llr(&[0; 5]), 0.0);
    assert!(sprt.llr(&[1, 10, 50, 30, 9]) > 0.0);
    assert!(sprt.llr(&[9, 30, 50, 10, 1]) < 0.0);
    let (lo, hi) = sprt.bounds();
    assert!((hi - (0.95f64 / 0.05).ln()).abs() < 1e-12 && (lo + hi).abs() < 1e-12);
}

#[test]
fn one_sided_pairs_decide_for_the_side_they_show() {
    // Found by a gauntlet: five lost pairs once gave H1 (the solver's
    // unconverged weights stood in for the constrained maximum).
    let test = Sprt {
        elo1: 50.0,
        ..Sprt::default()
    };
    for pairs in [1u64, 3, 5, 20, 200] {
        let lost = test.llr(&[pairs, 0, 0, 0, 0]);
        let won = test.llr(&[0, 0, 0, 0, pairs]);
        let drawn = test.llr(&[0, 0, pairs, 0, 0]);
        assert!(
            lost < 0.0 && drawn < 0.0 && won > 0.0,
            "{pairs}: {lost} {drawn} {won}"
        );
    }
    assert_eq!(test.decide(&[20, 0, 0, 0, 0]), Decision::H0);
    assert_eq!(test.decide(&[0, 0, 0, 0, 20]), Decision::H1);
    assert_eq!(test.decide(&[0, 0, 100, 0, 0]), Decision::H0);
}
