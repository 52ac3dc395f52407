//! A tiny regression that must learn, and determinism of the threaded
//! forward/backward.

mod common;

use common::{random_mat, rng};
use faer::Mat;
use striker_nn::{Activation, Adam, AdamConfig, MlpBuilder, MlpWorkspace, Threading};

#[test]
fn mlp_fits_sin_with_adam() {
    let mut r = rng(41);
    let mut mlp = MlpBuilder::new(1)
        .name("fit")
        .hidden(&[32, 32])
        .activation(Activation::Tanh)
        .output(1)
        .build(&mut r);
    let mut adam = Adam::new(AdamConfig::adam().with_lr(1e-2), mlp.params());
    let n = 128;
    let x = Mat::from_fn(n, 1, |i, _| -3.0 + 6.0 * i as f32 / (n - 1) as f32);
    let y = Mat::from_fn(n, 1, |i, _| x[(i, 0)].sin());
    let mut ws = MlpWorkspace::new();
    let mut grad = Mat::<f32>::zeros(n, 1);
    let mut losses = Vec::new();
    for _ in 0..400 {
        let out = mlp.forward(&mut ws, x.as_ref());
        let mut loss = 0.0;
        for i in 0..n {
            let e = out[(i, 0)] - y[(i, 0)];
            loss += (e * e) as f64 / n as f64;
            grad[(i, 0)] = 2.0 * e / n as f32;
        }
        losses.push(loss);
        mlp.params_mut().zero_grad();
        mlp.backward(&mut ws, grad.as_ref());
        adam.step(mlp.params_mut());
    }
    let (first, last) = (losses[0], *losses.last().unwrap());
    assert!(last * 10.0 <= first, "loss {first} → {last}");
}

/// Forward + backward at a size where products and element-wise loops run
/// on both cores: two runs give bit-identical outputs and gradients, and
/// agree with one thread to f32 rounding.
#[test]
fn threaded_forward_backward_is_deterministic() {
    let run = |threading: Threading| {
        let mut r = rng(42);
        let mut mlp = MlpBuilder::new(64)
            .hidden(&[256, 128])
            .activation(Activation::Elu)
            .output(8)
            .threading(threading)
            .build(&mut r);
        let x = random_mat(&mut r, 600, 64, 1.0);
        let d = random_mat(&mut r, 600, 8, 1.0);
        let mut ws = MlpWorkspace::new();
        let out = mlp.forward(&mut ws, x.as_ref()).to_owned();
        let dx = mlp.backward_with_input_grad(&mut ws, d.as_ref()).to_owned();
        (out, dx, mlp.params().grads().to_vec())
    };
    for threading in [Threading::Split(2), Threading::Faer(2)] {
        let a = run(threading);
        let b = run(threading);
        assert!(
            a.0 == b.0 && a.1 == b.1 && a.2 == b.2,
            "{threading:?} is not deterministic"
        );
        let s = run(Threading::Seq);
        let max_diff =
            a.2.iter()
                .zip(&s.2)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0f32, f32::max);
        let scale = s.2.iter().map(|x| x.abs()).fold(0.0f32, f32::max);
        assert!(
            max_diff <= 1e-5 * scale,
            "{threading:?} vs Seq: {max_diff} (scale {scale})"
        );
    }
}

#[test]
fn empty_batch_is_a_no_op() {
    let mut mlp = MlpBuilder::new(3)
        .hidden(&[4])
        .output(2)
        .build(&mut rng(43));
    let mut ws = MlpWorkspace::new();
    let x = Mat::<f32>::zeros(0, 3);
    assert_eq!(mlp.forward(&mut ws, x.as_ref()).nrows(), 0);
    let dx = mlp.backward_with_input_grad(&mut ws, Mat::<f32>::zeros(0, 2).as_ref());
    assert_eq!((dx.nrows(), dx.ncols()), (0, 3));
    assert!(mlp.params().grads().iter().all(|&g| g == 0.0));
}
