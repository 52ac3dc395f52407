//! Helpers shared by the integration tests: seeded data and a
//! finite-difference checker.
#![allow(dead_code)]

use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A seeded generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A [rows, cols] matrix with entries U(−scale, scale).
pub fn random_mat(rng: &mut ChaCha8Rng, rows: usize, cols: usize, scale: f32) -> Mat<f32> {
    Mat::from_fn(rows, cols, |_, _| rng.random_range(-scale..scale))
}

/// Σ w ⊙ y in f64: a linear probe loss whose gradient w.r.t. y is w.
pub fn probe(w: &Mat<f32>, y: faer::MatRef<'_, f32>) -> f64 {
    let mut s = 0.0;
    for j in 0..y.ncols() {
        for i in 0..y.nrows() {
            s += w[(i, j)] as f64 * y[(i, j)] as f64;
        }
    }
    s
}

/// Central-difference derivative of `f` w.r.t. `x[i]`, step `eps`.
pub fn central<F: FnMut(&mut [f32]) -> f64>(x: &mut [f32], i: usize, eps: f32, mut f: F) -> f64 {
    let x0 = x[i];
    x[i] = x0 + eps;
    let fp = f(x);
    x[i] = x0 - eps;
    let fm = f(x);
    x[i] = x0;
    (fp - fm) / (2.0 * eps as f64)
}

/// Asserts analytic ≈ numeric: |a − n| ≤ 1e-2·max(|a|, |n|) + 2e-3 per
/// element (f32 forward passes, eps 1e-3), and the relative error of the
/// whole vector below 1e-2.
pub fn assert_close(what: &str, analytic: &[f64], numeric: &[f64]) {
    assert_eq!(analytic.len(), numeric.len(), "{what}: lengths");
    let mut diff2 = 0.0;
    let mut norm2 = 0.0;
    for (i, (&a, &n)) in analytic.iter().zip(numeric).enumerate() {
        let tol = 1e-2 * a.abs().max(n.abs()) + 2e-3;
        assert!(
            (a - n).abs() <= tol,
            "{what}[{i}]: analytic {a}, numeric {n}"
        );
        diff2 += (a - n) * (a - n);
        norm2 += n * n;
    }
    assert!(
        norm2 > 0.0,
        "{what}: numeric gradient is all zero, the test checks nothing"
    );
    let rel = (diff2 / norm2).sqrt();
    assert!(rel < 1e-2, "{what}: relative error {rel}");
}
