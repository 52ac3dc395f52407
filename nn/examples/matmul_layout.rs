//! The three products of a Linear layer (forward x·Wᵀ, weight gradient
//! dzᵀ·x, input gradient dz·W) at PPO shapes, for each [`Threading`]: the
//! measurement behind `Threading::default()`. Prints GFLOP/s, best of ten.
//!
//! `cargo run --release -p striker-nn --example matmul_layout`

use faer::{Accum, Mat, MatRef};
use std::time::Instant;
use striker_nn::Threading;

/// Best of ten runs after a warm-up (the VM is shared, the minimum is the
/// least disturbed).
fn time(mut f: impl FnMut()) -> f64 {
    f();
    (0..10)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let threads = rayon::current_num_threads();
    let shapes = [
        (6000usize, 160usize, 512usize),
        (6000, 220, 512),
        (6000, 512, 256),
        (6000, 256, 128),
        (6000, 128, 29),
    ];
    for &(b, i, o) in &shapes {
        // Batches column-major [b, features]; W row-major [o, i] like the
        // flat parameter buffer.
        let x = Mat::<f32>::from_fn(b, i, |r, c| ((r * 7 + c * 3) % 13) as f32 * 0.1);
        let w_buf: Vec<f32> = (0..o * i).map(|k| (k % 11) as f32 * 0.01).collect();
        let w = MatRef::from_row_major_slice(&w_buf, o, i);
        let mut z = Mat::<f32>::zeros(b, o);
        let mut dw_buf = vec![0.0f32; o * i];
        let mut dx = Mat::<f32>::zeros(b, i);
        let gflop = 2.0 * (b * i * o) as f64 / 1e9;
        let mut line = format!("[{b},{i}]x[{i},{o}]");
        for par in [
            Threading::Seq,
            Threading::Faer(threads),
            Threading::Split(threads),
        ] {
            let fwd = time(|| par.matmul(z.as_mut(), Accum::Replace, x.as_ref(), w.transpose()));
            let dw = time(|| {
                let dwt = faer::MatMut::from_row_major_slice_mut(&mut dw_buf, o, i).transpose_mut();
                par.matmul(dwt, Accum::Add, x.as_ref().transpose(), z.as_ref())
            });
            let dxt = time(|| par.matmul(dx.as_mut(), Accum::Replace, z.as_ref(), w));
            line += &format!(
                " | {par:?}: fwd {:.0} dW {:.0} dX {:.0}",
                gflop / fwd,
                gflop / dw,
                gflop / dxt
            );
        }
        println!("{line} GFLOP/s");
    }
}
