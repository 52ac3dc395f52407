//! Finite-difference checks of every backward pass of `Linear`, the
//! activations and `Mlp` (w.r.t. parameters and input).

mod common;

use common::{assert_close, central, probe, random_mat, rng};
use faer::Mat;
use striker_nn::{Activation, Init, Linear, MlpBuilder, MlpWorkspace, Params, Threading};

const EPS: f32 = 1e-3;

#[test]
fn activation_derivatives_match_finite_differences() {
    for act in [
        Activation::Elu,
        Activation::Tanh,
        Activation::Relu,
        Activation::Identity,
    ] {
        for &z in &[-2.5f32, -0.7, -0.1, 0.05, 0.3, 0.9, 2.0] {
            let zd = z as f64;
            let e = 1e-3f64;
            let f = |x: f64| act.value(x as f32) as f64;
            let d1_num = (f(zd + e) - f(zd - e)) / (2.0 * e);
            let d1 = act.d1(z, act.value(z)) as f64;
            assert!(
                (d1 - d1_num).abs() < 2e-3,
                "{act:?} σ′({z}): {d1} vs {d1_num}"
            );
            let g = |x: f64| act.d1(x as f32, act.value(x as f32)) as f64;
            let d2_num = (g(zd + e) - g(zd - e)) / (2.0 * e);
            let d2 = act.d2(z, act.value(z)) as f64;
            assert!(
                (d2 - d2_num).abs() < 5e-3,
                "{act:?} σ″({z}): {d2} vs {d2_num}"
            );
        }
    }
}

#[test]
fn fast_exp_and_tanh_match_std() {
    let mut worst = (0.0f32, 0.0f32);
    for i in -8000..=8000 {
        let x = i as f32 * 0.01;
        let e = striker_nn::activation::exp(x);
        let rel = ((e as f64 - (x as f64).exp()) / (x as f64).exp()).abs() as f32;
        worst.0 = worst.0.max(rel);
        let t = striker_nn::activation::tanh(x);
        worst.1 = worst.1.max((t - x.tanh()).abs());
    }
    assert!(worst.0 < 1e-6, "exp relative error {}", worst.0);
    assert!(worst.1 < 1e-6, "tanh absolute error {}", worst.1);
}

#[test]
fn linear_backward_matches_finite_differences() {
    let mut r = rng(1);
    let mut params = Params::new("lin");
    let lin = Linear::new(&mut params, "0", 5, 4, Init::Default, &mut r);
    let x = random_mat(&mut r, 7, 5, 1.0);
    let w = random_mat(&mut r, 7, 4, 1.0);
    let run = |values: &[f32], x: &Mat<f32>| {
        let mut z = Mat::<f32>::zeros(7, 4);
        lin.forward(values, x.as_ref(), z.as_mut(), Threading::Seq);
        probe(&w, z.as_ref())
    };
    let mut dx = Mat::<f32>::zeros(7, 5);
    let values = params.values().to_vec();
    let mut grads = vec![0.0; values.len()];
    lin.backward(
        &values,
        &mut grads,
        x.as_ref(),
        w.as_ref(),
        Some(dx.as_mut()),
        Threading::Seq,
    );
    let mut v = values.clone();
    let num: Vec<f64> = (0..v.len())
        .map(|i| central(&mut v, i, EPS, |v| run(v, &x)))
        .collect();
    let ana: Vec<f64> = grads.iter().map(|&g| g as f64).collect();
    assert_close("linear params", &ana, &num);
    let mut xs: Vec<f32> = (0..35).map(|k| x[(k % 7, k / 7)]).collect();
    let num: Vec<f64> = (0..35)
        .map(|i| {
            central(&mut xs, i, EPS, |xs| {
                run(&values, &Mat::from_fn(7, 5, |r, c| xs[c * 7 + r]))
            })
        })
        .collect();
    let ana: Vec<f64> = (0..35).map(|k| dx[(k % 7, k / 7)] as f64).collect();
    assert_close("linear input", &ana, &num);
}

fn check_mlp(act: Activation, out_act: Activation, threading: Threading, seed: u64) {
    let mut r = rng(seed);
    let mut mlp = MlpBuilder::new(6)
        .name("net")
        .hidden(&[8, 7])
        .activation(act)
        .output_activation(out_act)
        .output(3)
        .threading(threading)
        .build(&mut r);
    let b = 5;
    let x = random_mat(&mut r, b, 6, 1.5);
    let w = random_mat(&mut r, b, 3, 1.0);
    let mut ws = MlpWorkspace::new();
    mlp.forward(&mut ws, x.as_ref());
    mlp.params_mut().zero_grad();
    let dx = mlp.backward_with_input_grad(&mut ws, w.as_ref()).to_owned();
    let ana: Vec<f64> = mlp.params().grads().iter().map(|&g| g as f64).collect();
    let mut probe_mlp = mlp.clone();
    let mut ws2 = MlpWorkspace::new();
    let mut v = mlp.params().values().to_vec();
    let num: Vec<f64> = (0..v.len())
        .map(|i| {
            central(&mut v, i, EPS, |v| {
                probe_mlp.params_mut().values_mut().copy_from_slice(v);
                probe(&w, probe_mlp.forward(&mut ws2, x.as_ref()))
            })
        })
        .collect();
    assert_close(&format!("mlp {act:?} params"), &ana, &num);
    let mut xs: Vec<f32> = (0..b * 6).map(|k| x[(k % b, k / b)]).collect();
    let num: Vec<f64> = (0..xs.len())
        .map(|i| {
            central(&mut xs, i, EPS, |xs| {
                let xm = Mat::from_fn(b, 6, |r, c| xs[c * b + r]);
                probe(&w, mlp.forward(&mut ws2, xm.as_ref()))
            })
        })
        .collect();
    let ana: Vec<f64> = (0..b * 6).map(|k| dx[(k % b, k / b)] as f64).collect();
    assert_close(&format!("mlp {act:?} input"), &ana, &num);
}

#[test]
fn mlp_backward_matches_finite_differences_for_each_activation() {
    check_mlp(Activation::Elu, Activation::Identity, Threading::Seq, 2);
    check_mlp(Activation::Tanh, Activation::Identity, Threading::Seq, 3);
    // ReLU: a seed whose pre-activations stay farther than EPS from the kink.
    check_mlp(Activation::Relu, Activation::Identity, Threading::Seq, 8);
    check_mlp(
        Activation::Identity,
        Activation::Identity,
        Threading::Seq,
        5,
    );
    check_mlp(Activation::Elu, Activation::Tanh, Threading::Split(2), 6);
}
