//! Initialisation: PyTorch's default bounds and orthogonality with gain.

mod common;

use common::rng;
use striker_nn::{Init, MlpBuilder};

#[test]
fn default_init_is_uniform_within_one_over_sqrt_fan_in() {
    let (w, b) = Init::Default.sample(64, 300, &mut rng(51));
    let bound = 1.0 / 8.0;
    assert!(w.iter().chain(&b).all(|x| x.abs() < bound));
    let max = w.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    assert!(max > 0.99 * bound, "samples fill the range: {max}");
    let mean = w.iter().map(|&x| x as f64).sum::<f64>() / w.len() as f64;
    let var = w.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / w.len() as f64;
    let expected = (bound as f64).powi(2) / 3.0;
    assert!(
        mean.abs() < 2e-3 && (var / expected - 1.0).abs() < 0.03,
        "mean {mean}, var {var} vs {expected}"
    );
}

#[test]
fn orthogonal_init_has_orthonormal_rows_or_columns_times_gain() {
    for &(rows, cols) in &[(4usize, 9usize), (9, 4), (6, 6)] {
        let gain = 2f32.sqrt();
        let (w, b) = Init::Orthogonal { gain }.sample(cols, rows, &mut rng(52));
        assert!(b.iter().all(|&x| x == 0.0));
        // Gram matrix of the shorter side: gain² I.
        let (n, m, at) = if rows <= cols {
            (
                rows,
                cols,
                Box::new(|i: usize, k: usize| w[i * cols + k]) as Box<dyn Fn(usize, usize) -> f32>,
            )
        } else {
            (
                cols,
                rows,
                Box::new(|j: usize, k: usize| w[k * cols + j]) as Box<dyn Fn(usize, usize) -> f32>,
            )
        };
        for i in 0..n {
            for j in 0..n {
                let dot: f64 = (0..m).map(|k| at(i, k) as f64 * at(j, k) as f64).sum();
                let expected = if i == j { 2.0 } else { 0.0 };
                assert!(
                    (dot - expected).abs() < 1e-5,
                    "[{rows}, {cols}] ({i}, {j}): {dot}"
                );
            }
        }
    }
}

#[test]
fn builder_names_layers_like_torch_sequential_and_applies_output_init() {
    let mlp = MlpBuilder::new(3)
        .name("actor")
        .hidden(&[5, 4])
        .output(2)
        .init(Init::Orthogonal { gain: 2f32.sqrt() })
        .output_init(Init::Orthogonal { gain: 0.01 })
        .build(&mut rng(53));
    let names: Vec<_> = mlp
        .params()
        .tensors()
        .iter()
        .map(|t| (t.name.as_str(), t.shape.clone()))
        .collect();
    assert_eq!(
        names,
        [
            ("actor.0.weight", vec![5, 3]),
            ("actor.0.bias", vec![5]),
            ("actor.2.weight", vec![4, 5]),
            ("actor.2.bias", vec![4]),
            ("actor.4.weight", vec![2, 4]),
            ("actor.4.bias", vec![2]),
        ]
    );
    let out = mlp.params().find("actor.4.weight").unwrap();
    assert!(
        mlp.params()
            .tensor(out)
            .iter()
            .all(|x| x.abs() <= 0.01 + 1e-6)
    );
}
