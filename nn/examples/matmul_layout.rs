//! Measures faer f32 matmul for the PPO shapes: layouts and thread counts.
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use std::time::Instant;

fn time(mut f: impl FnMut()) -> f64 {
    f();
    let n = 10;
    let t = Instant::now();
    for _ in 0..n {
        f();
    }
    t.elapsed().as_secs_f64() / n as f64
}

fn main() {
    for &(b, i, o) in &[
        (6000usize, 160usize, 512usize),
        (6000, 512, 256),
        (6000, 256, 128),
        (6000, 128, 29),
    ] {
        let x = Mat::<f32>::from_fn(b, i, |r, c| ((r * 7 + c * 3) % 13) as f32 * 0.1);
        let xr = Mat::<f32>::from_fn(i, b, |r, c| ((r * 7 + c * 3) % 13) as f32 * 0.1); // x^T storage = row-major x
        let w = Mat::<f32>::from_fn(i, o, |r, c| ((r * 5 + c) % 11) as f32 * 0.01); // col-major [in,out] = row-major W[out,in] transposed view
        let mut y = Mat::<f32>::zeros(b, o);
        let mut yr = Mat::<f32>::zeros(o, b);
        let mut dw = Mat::<f32>::zeros(i, o);
        let mut dx = Mat::<f32>::zeros(b, i);
        let flops = 2.0 * (b * i * o) as f64;
        for par in [Par::Seq, Par::rayon(2)] {
            let t1 = time(|| matmul(y.as_mut(), Accum::Replace, x.as_ref(), w.as_ref(), 1.0, par));
            let t2 = time(|| {
                matmul(
                    yr.as_mut().transpose_mut(),
                    Accum::Replace,
                    xr.as_ref().transpose(),
                    w.as_ref(),
                    1.0,
                    par,
                )
            });
            // weight grad dW^T[in,out] = X^T dY
            let t3 = time(|| {
                matmul(
                    dw.as_mut(),
                    Accum::Add,
                    x.as_ref().transpose(),
                    y.as_ref(),
                    1.0,
                    par,
                )
            });
            let t4 = time(|| {
                matmul(
                    dw.as_mut(),
                    Accum::Add,
                    xr.as_ref(),
                    yr.as_ref().transpose(),
                    1.0,
                    par,
                )
            });
            // input grad dX = dY W^T
            let t5 = time(|| {
                matmul(
                    dx.as_mut(),
                    Accum::Replace,
                    y.as_ref(),
                    w.as_ref().transpose(),
                    1.0,
                    par,
                )
            });
            let t6 = time(|| {
                matmul(
                    dx.as_mut(),
                    Accum::Replace,
                    yr.as_ref().transpose(),
                    w.as_ref().transpose(),
                    1.0,
                    par,
                )
            });
            let _ = (t2, t4, t6);
            println!(
                "[{b},{i}]x[{i},{o}] {par:?}: fwd col {:.1} row {:.1} | dW col {:.1} row {:.1} | dX col {:.1} row {:.1} GFLOP/s",
                flops / t1 / 1e9,
                flops / t2 / 1e9,
                flops / t3 / 1e9,
                flops / t4 / 1e9,
                flops / t5 / 1e9,
                flops / t6 / 1e9
            );
        }
        // Split rows (forward, dX) or output columns (dW) over two Seq matmuls.
        let h = b / 2;
        let ts1 = time(|| {
            let (y0, y1) = y.as_mut().split_at_row_mut(h);
            let (x0, x1) = x.as_ref().split_at_row(h);
            rayon::join(
                || matmul(y0, Accum::Replace, x0, w.as_ref(), 1.0, Par::Seq),
                || matmul(y1, Accum::Replace, x1, w.as_ref(), 1.0, Par::Seq),
            );
        });
        let ts3 = time(|| {
            let (d0, d1) = dw.as_mut().split_at_col_mut(o / 2);
            let (g0, g1) = y.as_ref().split_at_col(o / 2);
            rayon::join(
                || matmul(d0, Accum::Add, x.as_ref().transpose(), g0, 1.0, Par::Seq),
                || matmul(d1, Accum::Add, x.as_ref().transpose(), g1, 1.0, Par::Seq),
            );
        });
        let ts5 = time(|| {
            let (d0, d1) = dx.as_mut().split_at_row_mut(h);
            let (g0, g1) = y.as_ref().split_at_row(h);
            rayon::join(
                || {
                    matmul(
                        d0,
                        Accum::Replace,
                        g0,
                        w.as_ref().transpose(),
                        1.0,
                        Par::Seq,
                    )
                },
                || {
                    matmul(
                        d1,
                        Accum::Replace,
                        g1,
                        w.as_ref().transpose(),
                        1.0,
                        Par::Seq,
                    )
                },
            );
        });
        println!(
            "[{b},{i}]x[{i},{o}] split2: fwd {:.1} | dW {:.1} | dX {:.1} GFLOP/s",
            flops / ts1 / 1e9,
            flops / ts3 / 1e9,
            flops / ts5 / 1e9
        );
    }
}
