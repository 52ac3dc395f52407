//! How the batched products use the cores.
//!
//! Measured on the 2-core development VM (AMD EPYC, AVX-512, faer 0.24 →
//! private-gemm-x86) for [6000, 160]·[160, 512], [6000, 512]·[512, 256] and
//! their weight/input-gradient products: faer's own `Par::rayon(2)` was
//! slower than one thread for most shapes (weight gradients by 3–4×),
//! while cutting the output into one block per thread and running a
//! sequential faer matmul on each scaled well. [`Threading::Split`] is
//! therefore the default (see `examples/matmul_layout.rs`).
//!
//! Every strategy is deterministic: the blocks are fixed by the shapes and
//! the thread count, never by scheduling, and no block sums partial results
//! from other threads. Different thread counts may differ in the last bit.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use serde::{Deserialize, Serialize};

/// Threading of matrix products and element-wise loops.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Threading {
    /// One thread.
    Seq,
    /// faer's internal parallelism, `Par::rayon(n)`.
    Faer(usize),
    /// The output cut into `n` blocks (rows, or columns for wide outputs),
    /// one sequential faer matmul per block on the rayon pool.
    Split(usize),
}

impl Default for Threading {
    /// `Split(rayon::current_num_threads())`.
    fn default() -> Self {
        Threading::Split(rayon::current_num_threads())
    }
}

/// Products smaller than this many multiply-adds run on one thread.
const MIN_PARALLEL_MNK: usize = 1 << 18;

impl Threading {
    /// Number of threads this strategy uses.
    pub fn threads(self) -> usize {
        match self {
            Threading::Seq => 1,
            Threading::Faer(n) | Threading::Split(n) => n.max(1),
        }
    }

    /// `dst = lhs · rhs` (`Accum::Replace`) or `dst += lhs · rhs` (`Add`).
    pub fn matmul(
        self,
        dst: MatMut<'_, f32>,
        beta: Accum,
        lhs: MatRef<'_, f32>,
        rhs: MatRef<'_, f32>,
    ) {
        let work = dst.nrows() * dst.ncols() * lhs.ncols();
        match self {
            Threading::Seq => matmul(dst, beta, lhs, rhs, 1.0, Par::Seq),
            _ if work < MIN_PARALLEL_MNK || self.threads() == 1 => {
                matmul(dst, beta, lhs, rhs, 1.0, Par::Seq)
            }
            Threading::Faer(n) => matmul(dst, beta, lhs, rhs, 1.0, Par::rayon(n)),
            Threading::Split(n) => split(n, dst, beta, lhs, rhs),
        }
    }
}

/// Cuts `dst` along its longer side into `n` blocks of equal size (the last
/// one shorter) and multiplies each on its own rayon task.
fn split(n: usize, dst: MatMut<'_, f32>, beta: Accum, lhs: MatRef<'_, f32>, rhs: MatRef<'_, f32>) {
    let rows = dst.nrows() >= dst.ncols();
    let len = if rows { dst.nrows() } else { dst.ncols() };
    let n = n.min(len).max(1);
    if n == 1 {
        return matmul(dst, beta, lhs, rhs, 1.0, Par::Seq);
    }
    let first = len.div_ceil(n);
    if rows {
        let (d0, d1) = dst.split_at_row_mut(first);
        let (l0, l1) = lhs.split_at_row(first);
        rayon::join(
            || matmul(d0, beta, l0, rhs, 1.0, Par::Seq),
            || split(n - 1, d1, beta, l1, rhs),
        );
    } else {
        let (d0, d1) = dst.split_at_col_mut(first);
        let (r0, r1) = rhs.split_at_col(first);
        rayon::join(
            || matmul(d0, beta, lhs, r0, 1.0, Par::Seq),
            || split(n - 1, d1, beta, lhs, r1),
        );
    }
}
