//! The AMP discriminator: its gradient (LSGAN terms and the gradient
//! penalty) against central differences of its loss, real reference
//! transitions told from shuffled ones, and the style reward high on the
//! reference clips replayed kinematically, low on noise, and in between on
//! clips it never saw (the held-out motion types).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use striker_learner::amp::{AmpConfig, Discriminator, sample_rows};
use striker_nn::init::standard_normal;
use striker_sim::motion::{BuiltinSplit, MotionLibrary};
use striker_sim::robot::g1;
use striker_tasks::amp::AmpLinks;

fn noise(rng: &mut ChaCha8Rng, n: usize, scale: f32) -> Vec<f32> {
    (0..n)
        .map(|_| scale * standard_normal(rng) as f32)
        .collect()
}

#[test]
fn the_loss_gradient_matches_central_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let dim = 6;
    let reference = noise(&mut rng, 40 * dim, 1.0);
    let cfg = AmpConfig {
        hidden: vec![8, 5],
        ..AmpConfig::default()
    };
    let mut d = Discriminator::new(dim, &reference, cfg, &mut rng);
    let real = noise(&mut rng, 7 * dim, 1.0);
    let fake = noise(&mut rng, 5 * dim, 2.0);
    let log = d.gradient(&real, &fake);
    assert!(log.grad_penalty > 0.0);
    let grads = d.net.params().grads().to_vec();
    let n = grads.len();
    let eps = 1e-3f32;
    let mut worst = 0.0f64;
    for k in (0..n).step_by(3) {
        let v = d.net.params().values()[k];
        d.net.params_mut().values_mut()[k] = v + eps;
        let up = d.gradient(&real, &fake).loss;
        d.net.params_mut().values_mut()[k] = v - eps;
        let down = d.gradient(&real, &fake).loss;
        d.net.params_mut().values_mut()[k] = v;
        let fd = (up - down) / (2.0 * eps as f64);
        let err = (fd - grads[k] as f64).abs() / (fd.abs() + grads[k].abs() as f64).max(1e-2);
        worst = worst.max(err);
        assert!(
            err < 0.05,
            "param {k}: analytic {} vs central {fd}",
            grads[k]
        );
    }
    eprintln!("{n} parameters, worst relative error {worst:.2e}");
}

/// Built-in training clips' transitions and their width.
fn reference(split: BuiltinSplit) -> (Vec<f32>, usize) {
    let model = g1();
    let links = AmpLinks::default_for(&model).unwrap();
    let lib = MotionLibrary::builtin_split(&model, split);
    let dim = 2 * links.state_dim();
    (links.library_transitions(&model, &lib), dim)
}

#[test]
fn the_discriminator_tells_reference_transitions_from_shuffled_ones() {
    let (real, dim) = reference(BuiltinSplit::Train);
    assert_eq!(dim, 2 * (2 * 29 + 7 + 12));
    let rows = real.len() / dim;
    assert!(rows > 500, "{rows} reference transitions");
    let half = dim / 2;
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    // Fake: the first state of one transition, the second of another.
    let shuffled = |rng: &mut ChaCha8Rng, n: usize| {
        let mut out = Vec::with_capacity(n * dim);
        for _ in 0..n {
            let (i, j) = (rng.random_range(0..rows), rng.random_range(0..rows));
            out.extend_from_slice(&real[i * dim..i * dim + half]);
            out.extend_from_slice(&real[j * dim + half..(j + 1) * dim]);
        }
        out
    };
    let mut d = Discriminator::new(dim, &real, AmpConfig::default(), &mut rng);
    let mb = d.config.minibatch;
    let eval = |d: &mut Discriminator, rng: &mut ChaCha8Rng| {
        let (r, f) = (sample_rows(&real, dim, 512, rng), shuffled(rng, 512));
        let cr = d.logits(&r).iter().filter(|&&c| c > 0.0).count();
        let cf = d.logits(&f).iter().filter(|&&c| c < 0.0).count();
        (cr + cf) as f64 / 1024.0
    };
    let before = eval(&mut d, &mut rng);
    for _ in 0..300 {
        let (r, f) = (
            sample_rows(&real, dim, mb, &mut rng),
            shuffled(&mut rng, mb),
        );
        let log = d.step(&r, &f);
        assert!(log.loss.is_finite());
    }
    let after = eval(&mut d, &mut rng);
    eprintln!("accuracy on fresh batches: {before:.3} -> {after:.3}");
    assert!(after > 0.85, "accuracy {after}");
}

#[test]
fn style_is_high_on_reference_clips_and_low_on_noise() {
    let (real, dim) = reference(BuiltinSplit::Train);
    let (held_out, _) = reference(BuiltinSplit::HeldOut);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut d = Discriminator::new(dim, &real, AmpConfig::default(), &mut rng);
    let mb = d.config.minibatch;
    // Noise: reference transitions with every feature perturbed by one
    // standard deviation of the reference.
    let std: Vec<f32> = d.norm.var().iter().map(|v| v.sqrt()).collect();
    let noisy = |rng: &mut ChaCha8Rng, n: usize| {
        let mut x = sample_rows(&real, dim, n, rng);
        for (k, v) in x.iter_mut().enumerate() {
            *v += std[k % dim] * standard_normal(rng) as f32;
        }
        x
    };
    for _ in 0..800 {
        let (r, f) = (sample_rows(&real, dim, mb, &mut rng), noisy(&mut rng, mb));
        d.step(&r, &f);
    }
    let mean = |v: Vec<f32>| v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64;
    let seen = mean(d.style_reward(&real));
    let clips = mean(d.style_reward(&held_out));
    let noise = mean(d.style_reward(&noisy(&mut rng, 1024)));
    eprintln!(
        "style reward: training clips {seen:.3}, held-out clips {clips:.3}, noise {noise:.3}"
    );
    assert!(seen > 0.8, "training clips {seen}");
    assert!(noise < 0.3, "noise {noise}");
    assert!(clips > noise + 0.2, "held-out clips {clips}, noise {noise}");
}

#[test]
fn a_feature_the_reference_holds_still_is_left_out() {
    let (real, dim) = reference(BuiltinSplit::All);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut d = Discriminator::new(dim, &real, AmpConfig::default(), &mut rng);
    // The built-in clips hold the wrists still: their angle and velocity,
    // at t and t+1, are left out; every other feature is kept.
    let held = d.held_features();
    assert!(held > 0 && held < dim / 2, "{held} of {dim} held");
    let std: Vec<f32> = d.norm.var().iter().map(|v| v.sqrt()).collect();
    let j = std.iter().position(|&s| s < 1e-3).unwrap();
    let k = std.iter().position(|&s| s > 0.1).unwrap();
    let row = sample_rows(&real, dim, 1, &mut rng);
    let moved = |col: usize| {
        let mut r = row.clone();
        r[col] += 0.3;
        r
    };
    let base = d.logits(&row)[0];
    assert_eq!(d.logits(&moved(j))[0], base, "held feature {j}");
    assert_ne!(d.logits(&moved(k))[0], base, "moving feature {k}");
    // Training cannot separate on it either: the two sets differ only there.
    let fake: Vec<f32> = real
        .chunks(dim)
        .flat_map(|r| {
            let mut r = r.to_vec();
            r[j] += 0.3;
            r
        })
        .collect();
    for _ in 0..100 {
        let real = sample_rows(&real, dim, 128, &mut rng);
        let fake = sample_rows(&fake, dim, 128, &mut rng);
        d.step(&real, &fake);
    }
    let l = d.gradient(
        &sample_rows(&real, dim, 512, &mut rng),
        &sample_rows(&fake, dim, 512, &mut rng),
    );
    assert!(l.accuracy < 0.6, "accuracy {}", l.accuracy);
}
