//! Math of a latent motion space (RoboStriker Stage II, PULSE): the KL
//! divergence between diagonal Gaussians, and the projection of latents
//! onto the unit hypersphere, each with its backward pass. Rows are
//! samples: every matrix is `[batch, d]`.
//!
//! ```text
//! KL(q ‖ p) = Σ_j  log σ_p,j − log σ_q,j + (σ_q,j² + (μ_q,j − μ_p,j)²) / (2 σ_p,j²) − ½
//! ẑ = z / ‖z‖,      ∂L/∂z = (g − ẑ (ẑ · g)) / ‖z‖   with g = ∂L/∂ẑ
//! ```

use faer::{MatMut, MatRef};

/// Norms below this are treated as this in [`normalize_rows`] (a zero
/// latent has no direction).
pub const MIN_NORM: f32 = 1e-6;

/// A diagonal Gaussian per row: means and log standard deviations `[B, d]`.
#[derive(Clone, Copy, Debug)]
pub struct DiagGaussian<'a> {
    pub mean: MatRef<'a, f32>,
    pub log_std: MatRef<'a, f32>,
}

/// Gradients of a scalar loss with respect to a [`DiagGaussian`]'s
/// parameters, `[B, d]` each; [`kl_diag_backward`] adds to them.
pub struct DiagGaussianGrad<'a> {
    pub mean: MatMut<'a, f32>,
    pub log_std: MatMut<'a, f32>,
}

/// `KL(q ‖ p)` of every row into `out` `[B]`.
///
/// # Panics
/// If the shapes differ.
pub fn kl_diag(q: DiagGaussian, p: DiagGaussian, out: &mut [f32]) {
    check(&q, &p, out.len());
    for (i, o) in out.iter_mut().enumerate() {
        let mut kl = 0.0f32;
        for j in 0..q.mean.ncols() {
            let (lq, lp) = (q.log_std[(i, j)], p.log_std[(i, j)]);
            let dm = q.mean[(i, j)] - p.mean[(i, j)];
            let var_p = (2.0 * lp).exp();
            kl += lp - lq + ((2.0 * lq).exp() + dm * dm) / (2.0 * var_p) - 0.5;
        }
        *o = kl;
    }
}

/// Adds `scale[i] · ∂KL_i/∂θ` to the gradients of `q` and `p` (`scale` is
/// `∂L/∂KL_i`, e.g. `λ / B` for a batch mean).
pub fn kl_diag_backward(
    q: DiagGaussian,
    p: DiagGaussian,
    scale: &[f32],
    mut gq: DiagGaussianGrad,
    mut gp: DiagGaussianGrad,
) {
    check(&q, &p, scale.len());
    for (i, &s) in scale.iter().enumerate() {
        for j in 0..q.mean.ncols() {
            let (lq, lp) = (q.log_std[(i, j)], p.log_std[(i, j)]);
            let dm = q.mean[(i, j)] - p.mean[(i, j)];
            let inv_var_p = (-2.0 * lp).exp();
            let var_q = (2.0 * lq).exp();
            gq.mean[(i, j)] += s * dm * inv_var_p;
            gp.mean[(i, j)] -= s * dm * inv_var_p;
            gq.log_std[(i, j)] += s * (var_q * inv_var_p - 1.0);
            gp.log_std[(i, j)] += s * (1.0 - (var_q + dm * dm) * inv_var_p);
        }
    }
}

fn check(q: &DiagGaussian, p: &DiagGaussian, rows: usize) {
    let shape = (q.mean.nrows(), q.mean.ncols());
    for (what, m) in [
        ("q.log_std", q.log_std),
        ("p.mean", p.mean),
        ("p.log_std", p.log_std),
    ] {
        assert_eq!((m.nrows(), m.ncols()), shape, "KL: {what} shape");
    }
    assert_eq!(rows, shape.0, "KL: rows of the output");
}

/// `ẑ = z / max(‖z‖, MIN_NORM)` row by row into `out`; the norms into `norms` `[B]`.
pub fn normalize_rows(z: MatRef<'_, f32>, mut out: MatMut<'_, f32>, norms: &mut [f32]) {
    assert_eq!(
        (out.nrows(), out.ncols()),
        (z.nrows(), z.ncols()),
        "ẑ shape"
    );
    assert_eq!(norms.len(), z.nrows(), "norms length");
    for (i, n) in norms.iter_mut().enumerate() {
        let s: f32 = (0..z.ncols()).map(|j| z[(i, j)] * z[(i, j)]).sum();
        *n = s.sqrt().max(MIN_NORM);
        for j in 0..z.ncols() {
            out[(i, j)] = z[(i, j)] / *n;
        }
    }
}

/// `∂L/∂z` from `g = ∂L/∂ẑ`, with `ẑ` and the norms of [`normalize_rows`]
/// (written, not added, into `d_z`).
pub fn normalize_rows_backward(
    z_hat: MatRef<'_, f32>,
    norms: &[f32],
    g: MatRef<'_, f32>,
    mut d_z: MatMut<'_, f32>,
) {
    for (i, &n) in norms.iter().enumerate() {
        let dot: f32 = (0..g.ncols()).map(|j| z_hat[(i, j)] * g[(i, j)]).sum();
        for j in 0..g.ncols() {
            d_z[(i, j)] = (g[(i, j)] - z_hat[(i, j)] * dot) / n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn mat(b: usize, d: usize, f: impl Fn(usize, usize) -> f32) -> Mat<f32> {
        Mat::from_fn(b, d, f)
    }

    #[test]
    fn kl_matches_closed_forms() {
        // Same distribution: 0. Unit variances: ½‖Δμ‖². Means equal, σ_q = σ_p/2
        // per dim: log 2 + 1/8 − ½.
        let z = mat(2, 3, |_, _| 0.0);
        let m = mat(2, 3, |i, j| 0.3 * i as f32 - 0.2 * j as f32);
        let mut out = [0.0; 2];
        let g = |mean, log_std| DiagGaussian { mean, log_std };
        kl_diag(
            g(m.as_ref(), z.as_ref()),
            g(m.as_ref(), z.as_ref()),
            &mut out,
        );
        assert_eq!(out, [0.0, 0.0]);
        kl_diag(
            g(m.as_ref(), z.as_ref()),
            g(z.as_ref(), z.as_ref()),
            &mut out,
        );
        for i in 0..2 {
            let want: f32 = (0..3).map(|j| 0.5 * m[(i, j)] * m[(i, j)]).sum();
            assert!((out[i] - want).abs() < 1e-6, "{} vs {want}", out[i]);
        }
        let half = mat(2, 3, |_, _| -(2f32.ln()));
        kl_diag(
            g(z.as_ref(), half.as_ref()),
            g(z.as_ref(), z.as_ref()),
            &mut out,
        );
        let want = 3.0 * (2f32.ln() + 0.125 - 0.5);
        assert!(
            (out[0] - want).abs() < 1e-6 && (out[1] - want).abs() < 1e-6,
            "{out:?}"
        );
    }

    #[test]
    fn kl_backward_matches_finite_differences() {
        let (b, d) = (3, 4);
        let mut params: Vec<Mat<f32>> = (0..4)
            .map(|k| mat(b, d, |i, j| ((k * 7 + i * 3 + j) as f32 * 0.37).sin() * 0.8))
            .collect();
        let scale = [0.5f32, 1.0, -2.0];
        let loss = |p: &[Mat<f32>]| {
            let mut out = [0.0; 3];
            let q = DiagGaussian {
                mean: p[0].as_ref(),
                log_std: p[1].as_ref(),
            };
            let pp = DiagGaussian {
                mean: p[2].as_ref(),
                log_std: p[3].as_ref(),
            };
            kl_diag(q, pp, &mut out);
            out.iter()
                .zip(&scale)
                .map(|(k, s)| (k * s) as f64)
                .sum::<f64>()
        };
        let mut grads: Vec<Mat<f32>> = (0..4).map(|_| Mat::zeros(b, d)).collect();
        {
            let [g0, g1, g2, g3] = &mut grads[..] else {
                unreachable!()
            };
            kl_diag_backward(
                DiagGaussian {
                    mean: params[0].as_ref(),
                    log_std: params[1].as_ref(),
                },
                DiagGaussian {
                    mean: params[2].as_ref(),
                    log_std: params[3].as_ref(),
                },
                &scale,
                DiagGaussianGrad {
                    mean: g0.as_mut(),
                    log_std: g1.as_mut(),
                },
                DiagGaussianGrad {
                    mean: g2.as_mut(),
                    log_std: g3.as_mut(),
                },
            );
        }
        let h = 1e-3f32;
        for k in 0..4 {
            for i in 0..b {
                for j in 0..d {
                    let x = params[k][(i, j)];
                    params[k][(i, j)] = x + h;
                    let up = loss(&params);
                    params[k][(i, j)] = x - h;
                    let down = loss(&params);
                    params[k][(i, j)] = x;
                    let fd = (up - down) / (2.0 * h as f64);
                    let an = grads[k][(i, j)] as f64;
                    assert!(
                        (fd - an).abs() < 2e-3 * (1.0 + fd.abs()),
                        "param {k} ({i},{j}): {an} vs {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn normalisation_is_unit_and_its_backward_matches_finite_differences() {
        let (b, d) = (3, 5);
        let mut z = mat(b, d, |i, j| {
            ((i * 5 + j) as f32 * 0.71).cos() * (1.0 + i as f32)
        });
        let w = mat(b, d, |i, j| ((i + 2 * j) as f32 * 0.43).sin());
        let mut out = Mat::zeros(b, d);
        let mut norms = vec![0.0; b];
        normalize_rows(z.as_ref(), out.as_mut(), &mut norms);
        for i in 0..b {
            let n: f32 = (0..d).map(|j| out[(i, j)].powi(2)).sum::<f32>().sqrt();
            assert!((n - 1.0).abs() < 1e-6, "row {i}: ‖ẑ‖ = {n}");
        }
        // L = Σ w ⊙ ẑ.
        let loss = |z: &Mat<f32>| {
            let mut o = Mat::zeros(b, d);
            let mut n = vec![0.0; b];
            normalize_rows(z.as_ref(), o.as_mut(), &mut n);
            (0..b)
                .flat_map(|i| (0..d).map(move |j| (i, j)))
                .map(|(i, j)| (o[(i, j)] * w[(i, j)]) as f64)
                .sum::<f64>()
        };
        let mut dz = Mat::zeros(b, d);
        normalize_rows_backward(out.as_ref(), &norms, w.as_ref(), dz.as_mut());
        let h = 1e-3f32;
        for i in 0..b {
            let radial: f32 = (0..d).map(|j| dz[(i, j)] * z[(i, j)]).sum();
            assert!(
                radial.abs() < 1e-5,
                "row {i}: no gradient along z ({radial})"
            );
            for j in 0..d {
                let x = z[(i, j)];
                z[(i, j)] = x + h;
                let up = loss(&z);
                z[(i, j)] = x - h;
                let down = loss(&z);
                z[(i, j)] = x;
                let fd = (up - down) / (2.0 * h as f64);
                assert!(
                    (fd - dz[(i, j)] as f64).abs() < 2e-3,
                    "({i},{j}): {} vs {fd}",
                    dz[(i, j)]
                );
            }
        }
    }
}
