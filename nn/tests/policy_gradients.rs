//! Finite-difference checks of the Gaussian head (log-prob and entropy
//! w.r.t. mean-network parameters and log-std) and of the discriminator
//! gradient penalty.

mod common;

use common::{assert_close, central, random_mat, rng};
use faer::Mat;
use striker_nn::{
    Activation, GaussianPolicy, Mlp, MlpBuilder, MlpWorkspace, PolicyWorkspace, Threading,
};

const EPS: f32 = 1e-3;

/// L = Σ_b w_b·log p_b + c·H, in f64.
fn policy_loss(p: &GaussianPolicy, obs: &Mat<f32>, act: &Mat<f32>, w: &[f32], c: f32) -> f64 {
    let mut ws = PolicyWorkspace::new();
    let mean = p.forward(&mut ws, obs.as_ref()).to_owned();
    let mut lp = vec![0.0; obs.nrows()];
    p.log_prob(mean.as_ref(), act.as_ref(), &mut lp);
    lp.iter()
        .zip(w)
        .map(|(&l, &w)| l as f64 * w as f64)
        .sum::<f64>()
        + c as f64 * p.entropy() as f64
}

#[test]
fn gaussian_log_prob_and_entropy_gradients_match_finite_differences() {
    let mut r = rng(11);
    let mlp = MlpBuilder::new(4)
        .name("actor")
        .hidden(&[6])
        .activation(Activation::Tanh)
        .output(3)
        .build(&mut r);
    let mut policy = GaussianPolicy::new(mlp, 0.7);
    let b = 6;
    let obs = random_mat(&mut r, b, 4, 1.0);
    let act = random_mat(&mut r, b, 3, 1.5);
    let w: Vec<f32> = (0..b).map(|i| 0.3 * i as f32 - 0.8).collect();
    let c = -0.37;
    let mut ws = PolicyWorkspace::new();
    policy.forward(&mut ws, obs.as_ref());
    policy.params_mut().zero_grad();
    policy.backward(&mut ws, act.as_ref(), &w, c);
    let ana: Vec<f64> = policy.params().grads().iter().map(|&g| g as f64).collect();
    let mut probe = policy.clone();
    let mut v = policy.params().values().to_vec();
    let num: Vec<f64> = (0..v.len())
        .map(|i| {
            central(&mut v, i, EPS, |v| {
                probe.params_mut().values_mut().copy_from_slice(v);
                policy_loss(&probe, &obs, &act, &w, c)
            })
        })
        .collect();
    assert_close("gaussian params", &ana, &num);
    // The log-std entries are the last three; check them on their own too.
    let n = ana.len();
    assert_close("gaussian log_std", &ana[n - 3..], &num[n - 3..]);
}

#[test]
fn gaussian_log_prob_and_entropy_match_closed_form() {
    let mut r = rng(12);
    let mlp = MlpBuilder::new(2).output(2).build(&mut r);
    let policy = GaussianPolicy::new(mlp, 0.5);
    let mean = Mat::from_fn(1, 2, |_, j| j as f32);
    let act = Mat::from_fn(1, 2, |_, j| 1.0 - j as f32 * 0.5);
    let mut lp = [0.0];
    policy.log_prob(mean.as_ref(), act.as_ref(), &mut lp);
    // N(0, 0.25) at 1 and N(1, 0.25) at 0.5, by hand.
    let ln_n = |x: f64, m: f64| {
        -((x - m) * (x - m)) / (2.0 * 0.25) - 0.5f64.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln()
    };
    let expected = ln_n(1.0, 0.0) + ln_n(0.5, 1.0);
    assert!(
        (lp[0] as f64 - expected).abs() < 1e-5,
        "{} vs {expected}",
        lp[0]
    );
    let h = 2.0 * (0.5 + 0.5 * (2.0 * std::f64::consts::PI).ln() + 0.5f64.ln());
    assert!((policy.entropy() as f64 - h).abs() < 1e-5);
    // Samples: mean and std of many draws.
    let means = Mat::<f32>::zeros(20000, 2);
    let mut out = Mat::<f32>::zeros(20000, 2);
    policy.sample(means.as_ref(), &mut r, out.as_mut());
    let m: f64 = (0..20000).map(|i| out[(i, 0)] as f64).sum::<f64>() / 20000.0;
    let s: f64 = ((0..20000)
        .map(|i| (out[(i, 0)] as f64 - m).powi(2))
        .sum::<f64>()
        / 20000.0)
        .sqrt();
    assert!(
        m.abs() < 0.02 && (s - 0.5).abs() < 0.02,
        "sample mean {m} std {s}"
    );
}

/// P = c·Σ‖∂D/∂x‖² with ∂D/∂x from the ordinary backward (already checked).
fn penalty_value(mlp: &mut Mlp, x: &Mat<f32>, c: f32) -> f64 {
    let mut ws = MlpWorkspace::new();
    mlp.forward(&mut ws, x.as_ref());
    let ones = Mat::<f32>::from_fn(x.nrows(), 1, |_, _| 1.0);
    let g = mlp.backward_with_input_grad(&mut ws, ones.as_ref());
    let mut s = 0.0;
    for j in 0..g.ncols() {
        for i in 0..g.nrows() {
            s += (g[(i, j)] as f64).powi(2);
        }
    }
    c as f64 * s
}

fn check_penalty(act: Activation, seed: u64, threading: Threading) {
    let mut r = rng(seed);
    let mut mlp = MlpBuilder::new(5)
        .name("disc")
        .hidden(&[7, 6])
        .activation(act)
        .threading(threading)
        .output(1)
        .build(&mut r);
    let x = random_mat(&mut r, 4, 5, 1.5);
    let c = 0.8;
    let mut ws = MlpWorkspace::new();
    mlp.forward(&mut ws, x.as_ref());
    mlp.params_mut().zero_grad();
    let p = mlp.input_grad_penalty_backward(&mut ws, c);
    let mut probe = mlp.clone();
    let p_ref = penalty_value(&mut probe, &x, c);
    assert!(
        (p as f64 - p_ref).abs() <= 1e-5 * p_ref.abs().max(1.0),
        "penalty {p} vs {p_ref}"
    );
    let ana: Vec<f64> = mlp.params().grads().iter().map(|&g| g as f64).collect();
    let mut v = mlp.params().values().to_vec();
    let num: Vec<f64> = (0..v.len())
        .map(|i| {
            central(&mut v, i, EPS, |v| {
                probe.params_mut().values_mut().copy_from_slice(v);
                penalty_value(&mut probe, &x, c)
            })
        })
        .collect();
    assert_close(&format!("penalty {act:?}"), &ana, &num);
}

#[test]
fn gradient_penalty_matches_finite_differences() {
    check_penalty(Activation::Tanh, 21, Threading::Seq);
    check_penalty(Activation::Elu, 22, Threading::Seq);
    check_penalty(Activation::Tanh, 23, Threading::Split(2));
}
