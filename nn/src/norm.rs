//! [`RunningNorm`]: observation normalisation like rsl_rl's
//! `EmpiricalNormalization`.
//!
//! State: mean \[d\], var \[d\] (population variance), count (samples seen).
//! A batch x: [B, d] with mean μ_x and variance σ²_x (both over rows,
//! computed in f64) updates it with Chan's parallel formula:
//!
//! ```text
//! count ← count + B;  r = B / count;  δ = μ_x − mean
//! mean ← mean + r·δ
//! var  ← var + r·(σ²_x − var + δ·(μ_x − mean))
//! ```
//!
//! and x is normalised as (x − mean) / (√var + ε), ε = 1e-2. Before any
//! update mean = 0 and var = 1.
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{MatMut, MatRef};

/// Running mean/variance normaliser.
#[derive(Clone, Debug, PartialEq)]
pub struct RunningNorm {
    pub(crate) mean: Vec<f32>,
    pub(crate) var: Vec<f32>,
    pub(crate) count: u64,
    /// ε added to the standard deviation. Default 1e-2 (rsl_rl).
    pub eps: f32,
    /// Whether [`RunningNorm::forward`] updates the statistics (rsl_rl's
    /// `training` mode). Default true; set false to freeze.
    pub update: bool,
    /// Stop updating once `count` reaches this (rsl_rl's `until`). Default none.
    pub until: Option<u64>,
}

impl RunningNorm {
    /// A normaliser for `dim` features: mean 0, var 1, count 0.
    pub fn new(dim: usize) -> Self {
        RunningNorm {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 0,
            eps: 1e-2,
            update: true,
            until: None,
        }
    }
    /// Features.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }
    /// Running mean \[d\].
    pub fn mean(&self) -> &[f32] {
        &self.mean
    }
    /// Running population variance \[d\].
    pub fn var(&self) -> &[f32] {
        &self.var
    }
    /// Samples seen.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Replaces the statistics (e.g. with a learner's broadcast copy);
    /// `eps`, `update` and `until` are kept. The caller checks the values
    /// (finite, `var >= 0`).
    ///
    /// # Panics
    /// If `mean` or `var` is not `[dim]`.
    pub fn set_statistics(&mut self, mean: &[f32], var: &[f32], count: u64) {
        assert_eq!(mean.len(), self.dim(), "RunningNorm mean");
        assert_eq!(var.len(), self.dim(), "RunningNorm var");
        self.mean.copy_from_slice(mean);
        self.var.copy_from_slice(var);
        self.count = count;
    }

    /// Folds the rows of x: [B, d] into the statistics (unless frozen by
    /// `until`; `update` is only consulted by [`RunningNorm::forward`]).
    pub fn observe(&mut self, x: MatRef<'_, f32>) {
        assert_eq!(x.ncols(), self.dim(), "RunningNorm features");
        let b = x.nrows();
        if b == 0 || self.until.is_some_and(|u| self.count >= u) {
            return;
        }
        self.count += b as u64;
        let rate = b as f64 / self.count as f64;
        for j in 0..self.dim() {
            let col = x.col(j);
            let mean_x = col.iter().map(|&v| v as f64).sum::<f64>() / b as f64;
            let var_x = col
                .iter()
                .map(|&v| (v as f64 - mean_x).powi(2))
                .sum::<f64>()
                / b as f64;
            let mean = self.mean[j] as f64;
            let var = self.var[j] as f64;
            let delta = mean_x - mean;
            let new_mean = mean + rate * delta;
            self.mean[j] = new_mean as f32;
            self.var[j] = (var + rate * (var_x - var + delta * (mean_x - new_mean))) as f32;
        }
    }

    /// Normalises x in place: (x − mean) / (√var + ε).
    pub fn normalize(&self, x: MatMut<'_, f32>) {
        assert_eq!(x.ncols(), self.dim(), "RunningNorm features");
        self.normalize_leading(x);
    }

    /// Normalises x `[B, k]`, `k ≤ dim`, with the statistics of the first
    /// `k` features (an observation's leading part, e.g. proprioception).
    pub fn normalize_leading(&self, mut x: MatMut<'_, f32>) {
        assert!(
            x.ncols() <= self.dim(),
            "RunningNorm: {} features > {}",
            x.ncols(),
            self.dim()
        );
        for j in 0..x.ncols() {
            let mean = self.mean[j];
            let den = self.var[j].sqrt() + self.eps;
            x.rb_mut()
                .col_mut(j)
                .iter_mut()
                .for_each(|v| *v = (*v - mean) / den);
        }
    }

    /// rsl_rl's `forward`: observe x if `update` is set, then normalise it.
    pub fn forward(&mut self, mut x: MatMut<'_, f32>) {
        if self.update {
            self.observe(x.rb());
        }
        self.normalize(x.rb_mut());
    }
}
