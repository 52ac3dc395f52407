//! Adam/AdamW against hand-derived numbers, gradient clipping, the NaN
//! check and RunningNorm against a direct mean/variance.

mod common;

use common::{random_mat, rng};
use faer::Mat;
use striker_nn::{Adam, AdamConfig, Params, RunningNorm, clip_grad_norm};

/// A two-element network θ = [1.0, −0.5] stepped with lr 0.1 on the
/// gradient sequence [0.5, −2], [−0.25, 1], [0.1, 3].
fn run(config: AdamConfig) -> Vec<[f32; 2]> {
    let mut p = Params::new("net");
    p.push("w", &[2], &[1.0, -0.5]);
    let mut adam = Adam::new(config.with_lr(0.1), &p);
    let mut out = Vec::new();
    for g in [[0.5, -2.0], [-0.25, 1.0], [0.1, 3.0]] {
        p.grads_mut().copy_from_slice(&g);
        adam.step(&mut p);
        out.push([p.values()[0], p.values()[1]]);
    }
    assert_eq!(adam.steps(), 3);
    out
}

fn assert_steps(got: &[[f32; 2]], expected: &[[f64; 2]]) {
    for (t, (g, e)) in got.iter().zip(expected).enumerate() {
        for k in 0..2 {
            assert!(
                (g[k] as f64 - e[k]).abs() < 2e-6,
                "step {}, θ[{k}]: {} vs {}",
                t + 1,
                g[k],
                e[k]
            );
        }
    }
}

// Expected values: PyTorch's update (m ← β₁m + (1−β₁)g, v ← β₂v + (1−β₂)g²,
// θ ← θ − lr/(1−β₁ᵗ) · m / (√v/√(1−β₂ᵗ) + ε), with g += λθ for Adam and
// θ ← θ(1 − lr·λ) first for AdamW) evaluated in f64 by a 15-line Python
// script. Step 1 by hand: m̂ = g, v̂ = g², so θ₁ = θ₀ − lr·sign(g) (up to ε).
// Step 2, θ[0] by hand: m = 0.02, v = 3.1225e-4, m̂ = 0.02/0.19, v̂ = v/0.001999,
// θ₂ = 0.9 − 0.1·0.1052632/0.3952254 = 0.8733663.

#[test]
fn adam_matches_pytorch_formulas() {
    assert_steps(
        &run(AdamConfig::adam()),
        &[
            [0.900000002, -0.400000001],
            [0.873366299, -0.373366297],
            [0.841841943, -0.412305276],
        ],
    );
}

#[test]
fn adam_with_l2_weight_decay_matches_pytorch_formulas() {
    let config = AdamConfig {
        weight_decay: 0.1,
        ..AdamConfig::adam()
    };
    assert_steps(
        &run(config),
        &[
            [0.900000002, -0.400000000],
            [0.854441367, -0.370895146],
            [0.802403794, -0.408023633],
        ],
    );
}

#[test]
fn adamw_matches_pytorch_formulas() {
    assert_steps(
        &run(AdamConfig::adamw()),
        &[
            [0.899000002, -0.399500001],
            [0.871467299, -0.372466797],
            [0.839071476, -0.411033309],
        ],
    );
}

#[test]
fn defaults_are_pytorch_defaults() {
    let a = AdamConfig::default();
    assert_eq!(
        (a.lr, a.beta1, a.beta2, a.eps, a.weight_decay, a.decoupled),
        (1e-3, 0.9, 0.999, 1e-8, 0.0, false)
    );
    let w = AdamConfig::adamw();
    assert_eq!((w.lr, w.weight_decay, w.decoupled), (1e-3, 0.01, true));
}

#[test]
fn clip_grad_norm_scales_only_above_max() {
    // Norm of (3, 4) and (12) = 13.
    let mut a = [3.0f32, 4.0];
    let mut b = [12.0f32];
    let n = clip_grad_norm(&mut [&mut a, &mut b], 1.0);
    assert_eq!(n, 13.0);
    let coef = 1.0 / (13.0 + 1e-6);
    assert_eq!(a, [3.0 * coef, 4.0 * coef]);
    assert_eq!(b, [12.0 * coef]);
    let mut c = [0.3f32, 0.4];
    let n = clip_grad_norm(&mut [&mut c], 1.0);
    assert!((n - 0.5).abs() < 1e-7);
    assert_eq!(c, [0.3, 0.4], "below max_norm: untouched");
}

#[test]
fn nan_check_names_the_tensor() {
    let mut p = Params::new("actor");
    p.push("0.weight", &[2, 2], &[0.0; 4]);
    p.push("2.weight", &[1, 2], &[1.0, 2.0]);
    assert!(p.check_finite().is_ok());
    p.values_mut()[5] = f32::NAN;
    let err = p.check_finite().unwrap_err();
    assert_eq!((err.tensor.as_str(), err.index), ("actor.2.weight", 1));
    p.grads_mut()[1] = f32::INFINITY;
    let err = p.check_grads_finite().unwrap_err();
    assert_eq!(err.tensor, "actor.0.weight.grad");
    assert!(err.to_string().contains("actor.0.weight.grad"), "{err}");
}

#[test]
fn running_norm_matches_direct_mean_and_variance() {
    let mut r = rng(31);
    let batches: Vec<Mat<f32>> = (0..4)
        .map(|k| random_mat(&mut r, 50 + 17 * k, 3, 2.0 + k as f32))
        .collect();
    let mut norm = RunningNorm::new(3);
    for b in &batches {
        norm.observe(b.as_ref());
    }
    let rows: Vec<f64> = batches
        .iter()
        .flat_map(|b| (0..b.nrows()).map(move |i| b[(i, 1)] as f64))
        .collect();
    let n = rows.len() as f64;
    let mean = rows.iter().sum::<f64>() / n;
    let var = rows.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    assert_eq!(norm.count(), rows.len() as u64);
    assert!(
        (norm.mean()[1] as f64 - mean).abs() < 1e-5,
        "{} vs {mean}",
        norm.mean()[1]
    );
    assert!(
        (norm.var()[1] as f64 - var).abs() < 1e-4 * var,
        "{} vs {var}",
        norm.var()[1]
    );
    let mut x = Mat::from_fn(1, 3, |_, j| j as f32);
    norm.normalize(x.as_mut());
    let expected = (1.0 - mean) / (var.sqrt() + 1e-2);
    assert!((x[(0, 1)] as f64 - expected).abs() < 1e-5);
}

#[test]
fn running_norm_freezes() {
    let mut norm = RunningNorm::new(2);
    let mut x = Mat::from_fn(4, 2, |i, j| (i + j) as f32);
    norm.update = false;
    norm.forward(x.as_mut());
    assert_eq!((norm.count(), norm.mean()), (0, &[0.0, 0.0][..]));
    // Untrained statistics: (x − 0) / (1 + 0.01).
    assert_eq!(x[(3, 1)], 4.0 / 1.01);
    norm.update = true;
    norm.until = Some(4);
    norm.forward(x.as_mut());
    norm.forward(x.as_mut());
    assert_eq!(norm.count(), 4, "until stops updates");
}
