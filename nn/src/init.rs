//! Weight initialisation.
//!
//! - [`Init::Default`]: PyTorch's `nn.Linear` default, kaiming-uniform with
//!   a = √5, which works out to W, b ~ U(−1/√in, 1/√in).
//! - [`Init::Orthogonal`]: `torch.nn.init.orthogonal_(W, gain)` and b = 0,
//!   as cleanrl's `layer_init` (gain √2 hidden, 0.01 policy output, 1 value
//!   output). The orthogonal factor is the Q of a QR decomposition of a
//!   standard normal matrix with R's diagonal made positive (modified
//!   Gram–Schmidt in f64).

use rand::Rng;
use serde::{Deserialize, Serialize};

/// How a [`crate::Linear`] layer is initialised.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Init {
    /// PyTorch's default: W and b ~ U(−1/√in, 1/√in).
    #[default]
    Default,
    /// Orthogonal W scaled by `gain`, zero bias.
    Orthogonal { gain: f32 },
}

impl Init {
    /// Returns (weight \[out, in\] row-major, bias \[out\]).
    pub fn sample<R: Rng + ?Sized>(
        self,
        in_dim: usize,
        out_dim: usize,
        rng: &mut R,
    ) -> (Vec<f32>, Vec<f32>) {
        match self {
            Init::Default => {
                let bound = 1.0 / (in_dim as f32).sqrt();
                let mut u = || rng.random_range(-bound..bound);
                let w = (0..in_dim * out_dim).map(|_| u()).collect();
                let b = (0..out_dim).map(|_| u()).collect();
                (w, b)
            }
            Init::Orthogonal { gain } => {
                (orthogonal(out_dim, in_dim, gain, rng), vec![0.0; out_dim])
            }
        }
    }
}

/// A standard normal sample (Box–Muller, f64).
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A `rows × cols` row-major matrix with orthonormal rows (if rows ≤ cols)
/// or columns (otherwise), times `gain`.
pub fn orthogonal<R: Rng + ?Sized>(rows: usize, cols: usize, gain: f32, rng: &mut R) -> Vec<f32> {
    // Work on the tall orientation: n vectors of length m, m >= n.
    let (m, n) = if rows >= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let mut q: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..m).map(|_| standard_normal(rng)).collect())
        .collect();
    for j in 0..n {
        let (done, rest) = q.split_at_mut(j);
        let v = &mut rest[0];
        for u in done.iter() {
            let d: f64 = u.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
            v.iter_mut().zip(u).for_each(|(x, a)| *x -= d * a);
        }
        let norm = v
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        v.iter_mut().for_each(|x| *x /= norm);
    }
    let mut out = vec![0.0f32; rows * cols];
    for (j, v) in q.iter().enumerate() {
        for (i, &x) in v.iter().enumerate() {
            // Tall: column j of [rows, cols]; wide: row j.
            let idx = if rows >= cols {
                i * cols + j
            } else {
                j * cols + i
            };
            out[idx] = (x * gain as f64) as f32;
        }
    }
    out
}
