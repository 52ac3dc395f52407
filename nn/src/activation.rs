//! Element-wise activations with their first and second derivatives.
//!
//! | activation | σ(z) | σ′(z) | σ″(z) |
//! |---|---|---|---|
//! | `Elu` (α = 1) | z if z > 0, eᶻ − 1 else | 1, eᶻ | 0, eᶻ |
//! | `Tanh` | tanh z | 1 − t² | −2t(1 − t²) |
//! | `Relu` | max(z, 0) | 1 if z > 0 else 0 | 0 |
//! | `Identity` | z | 1 | 0 |
//!
//! The second derivative is what the gradient penalty
//! ([`crate::Mlp::input_grad_penalty_backward`]) needs. `exp` and `tanh` are
//! branch-free polynomial versions (Cephes `expf`/`tanhf`, ≤ 2 ulp on the
//! range that matters) so the loops vectorise.

use serde::{Deserialize, Serialize};

/// A hidden-layer non-linearity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// ELU with α = 1 (rsl_rl's default for locomotion policies).
    #[default]
    Elu,
    /// Hyperbolic tangent (cleanrl's default).
    Tanh,
    /// max(z, 0).
    Relu,
    /// No non-linearity.
    Identity,
}

impl Activation {
    /// σ(z).
    #[inline(always)]
    pub fn value(self, z: f32) -> f32 {
        match self {
            // Branch-free: max(z, 0) + (e^min(z, 0) − 1).
            Activation::Elu => z.max(0.0) + (exp(z.min(0.0)) - 1.0),
            Activation::Tanh => tanh(z),
            Activation::Relu => z.max(0.0),
            Activation::Identity => z,
        }
    }

    /// σ′(z), given z and h = σ(z) (whichever is cheaper is used).
    #[inline(always)]
    pub fn d1(self, z: f32, h: f32) -> f32 {
        match self {
            // h + 1 = eᶻ ≤ 1 for z ≤ 0 and z + 1 > 1 above: min(h + 1, 1).
            Activation::Elu => (h + 1.0).min(1.0),
            Activation::Tanh => 1.0 - h * h,
            Activation::Relu => {
                if z > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Activation::Identity => 1.0,
        }
    }

    /// σ″(z), given z and h = σ(z).
    #[inline(always)]
    pub fn d2(self, z: f32, h: f32) -> f32 {
        match self {
            Activation::Elu => {
                if z > 0.0 {
                    0.0
                } else {
                    h + 1.0
                }
            }
            Activation::Tanh => -2.0 * h * (1.0 - h * h),
            Activation::Relu | Activation::Identity => 0.0,
        }
    }

    /// Name used in checkpoint metadata (`elu`, `tanh`, `relu`, `identity`).
    pub fn name(self) -> &'static str {
        match self {
            Activation::Elu => "elu",
            Activation::Tanh => "tanh",
            Activation::Relu => "relu",
            Activation::Identity => "identity",
        }
    }

    /// The activation a [`name`](Self::name) names, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        [
            Activation::Elu,
            Activation::Tanh,
            Activation::Relu,
            Activation::Identity,
        ]
        .into_iter()
        .find(|a| a.name() == name)
    }

    /// `z += bias; h = σ(z)` over one column of a batch.
    pub(crate) fn forward_column(self, bias: f32, z: &mut [f32], h: &mut [f32]) {
        let h = &mut h[..z.len()];
        macro_rules! run {
            ($act:expr) => {
                simd(|| {
                    for i in 0..z.len() {
                        let v = z[i] + bias;
                        z[i] = v;
                        h[i] = $act.value(v);
                    }
                })
            };
        }
        match self {
            Activation::Elu => run!(Activation::Elu),
            Activation::Tanh => run!(Activation::Tanh),
            Activation::Relu => run!(Activation::Relu),
            Activation::Identity => run!(Activation::Identity),
        }
    }

    /// `dz = dh · σ′(z)` over one column, in place in `dh`; returns Σ dz
    /// (the bias gradient), summed in f64 in a fixed order.
    pub(crate) fn backward_column(self, z: &[f32], h: &[f32], dh: &mut [f32]) -> f32 {
        let n = dh.len();
        let (z, h) = (&z[..n], &h[..n]);
        macro_rules! run {
            ($act:expr) => {
                simd(|| {
                    for i in 0..n {
                        dh[i] *= $act.d1(z[i], h[i]);
                    }
                })
            };
        }
        match self {
            Activation::Elu => run!(Activation::Elu),
            Activation::Tanh => run!(Activation::Tanh),
            Activation::Relu => run!(Activation::Relu),
            Activation::Identity => {}
        }
        simd(|| column_sum(dh))
    }
}

/// Runs `f` compiled for AVX2 + FMA when the CPU has them (the closure and
/// the `#[inline(always)]` element functions inline into it), else as is.
/// Rust never fuses a·b + c on its own, so both paths give the same bits.
#[inline(always)]
pub(crate) fn simd<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,fma")]
        fn v3<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the features were just detected.
            return unsafe { v3(f) };
        }
    }
    f()
}

/// Σ x in eight f32 lanes (vectorises; fixed order, so deterministic).
#[inline(always)]
pub(crate) fn column_sum(x: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let mut chunks = x.chunks_exact(8);
    for c in &mut chunks {
        for (a, v) in acc.iter_mut().zip(c) {
            *a += v;
        }
    }
    let mut s: f32 = acc.iter().sum();
    for v in chunks.remainder() {
        s += v;
    }
    s
}

/// eˣ, Cephes `expf` without branches; inputs are clamped to [−87, 88].
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const C1: f32 = 0.693_359_4;
    const C2: f32 = -2.121_944_4e-4;
    const ROUND: f32 = 12_582_912.0; // 1.5 · 2²³: adding it rounds to an integer
    let x = x.clamp(-87.0, 88.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let r = x - n * C1 - n * C2;
    let r2 = r * r;
    let p = ((((1.987_569_1e-4 * r + 1.398_199_9e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r
        + 1.666_666_5e-1)
        * r
        + 5e-1;
    let y = p * r2 + r + 1.0;
    let bits = (t.to_bits() as i32 - ROUND.to_bits() as i32 + 127) << 23;
    y * f32::from_bits(bits as u32)
}

/// tanh x, Cephes `tanhf`: an odd polynomial for |x| < 0.625, else
/// 1 − 2/(e²ˣ + 1); both computed and selected so the loop vectorises.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let a = x.abs();
    let s = x * x;
    let small =
        ((((-5.704_988_7e-3 * s + 2.063_909e-2) * s - 5.373_971_6e-2) * s + 1.333_144_2e-1) * s
            - 3.333_328e-1)
            * s
            * x
            + x;
    let e = exp(2.0 * a.min(44.0));
    let large = (1.0 - 2.0 / (e + 1.0)).copysign(x);
    if a < 0.625 { small } else { large }
}
