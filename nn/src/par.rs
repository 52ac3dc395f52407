//! How the batched products use the cores.
//!
//! Measured on the 2-core development VM (AMD EPYC, AVX-512; faer 0.24
//! dispatches f32 to private-gemm-x86), best of ten, GFLOP/s for forward /
//! weight gradient / input gradient (`examples/matmul_layout.rs`):
//!
//! | shape | `Seq` | `Faer(2)` | `Split(2)` |
//! |---|---|---|---|
//! | [6000, 160]·[160, 512] | 105 / 99 / 93 | 189 / 178 / 169 | 185 / 202 / 175 |
//! | [6000, 220]·[220, 512] | 97 / 97 / 98 | 205 / 197 / 195 | 206 / 209 / 185 |
//! | [6000, 512]·[512, 256] | 92 / 89 / 92 | 186 / 175 / 189 | 185 / 180 / 187 |
//! | [6000, 256]·[256, 128] | 88 / 83 / 94 | 183 / 174 / 194 | 187 / 201 / 211 |
//! | [6000, 128]·[128, 29] | 86 / 80 / 89 | 145 / 83 / 135 | 179 / 154 / 165 |
//!
//! Both two-thread strategies nearly double one thread; cutting the output
//! into one block per thread ([`Threading::Split`]) is as fast or faster
//! everywhere and clearly so on narrow outputs (the 29-action head), so it
//! is the default. It also degrades gracefully when the VM is shared: with
//! a build running beside it, the PPO benchmark (then an example here,
//! obs 220, 24k samples, minibatches of 6k) gave Split(2) ≈ 28k samples/s,
//! Seq 21–30k and Faer(2) 8–12k (its kernel's spinning worker threads fight
//! the other process); undisturbed it gave Split(2) 56k, Faer(2) 54k, Seq
//! 30k. The table is the undisturbed best. `striker bench ppo` now times the
//! learner's real update with the default threading, and
//! `bench/ppo_vs_torch.py` sets it against PyTorch.
//!
//! Every strategy is deterministic on a given machine: `Split` blocks are
//! fixed by the shapes and the thread count, and inside faer's parallel
//! kernel (private-gemm-x86) each output tile is summed over the full depth
//! by one thread, whichever thread takes it. Different thread counts, or
//! CPUs with other cache sizes (the kernels block the depth by cache size),
//! may differ in the last bits. `tests/training.rs` checks run-to-run
//! bit-identity.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use serde::{Deserialize, Serialize};

/// Threading of matrix products and element-wise loops.
///
/// Parallel work runs on the global rayon pool. Run a learner's update on a
/// rayon worker (inside `rayon::scope` or `ThreadPool::install`): calls from
/// other threads go through rayon's injector queue, which allocates a block
/// every ~63 calls (`tests/no_alloc.rs`).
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
