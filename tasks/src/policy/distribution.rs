//! Action distributions over an MLP's outputs: a diagonal Gaussian with a
//! state-independent log-std (continuous actions, [`striker_nn::GaussianPolicy`])
//! or a categorical over logits (discrete actions).
//!
//! Shapes: observations `[B, obs]`, distribution parameters `[B, P]` with
//! `P` = action dim (Gaussian means) or the number of choices (logits);
//! actions `[B, A]` with `A` = action dim, or 1 (the choice index as f32).

use faer::{Mat, MatRef};
use rand::Rng;
use striker_nn::{GaussianPolicy, Mlp, MlpWorkspace, Params, PolicyWorkspace};

/// The policy network and its distribution.
#[derive(Clone, Debug)]
pub enum Actor {
    Gaussian(GaussianPolicy),
    Categorical(Mlp),
}

/// Scratch space of one [`Actor`]'s forward and backward passes.
#[derive(Clone, Debug, Default)]
pub struct ActorWorkspace {
    gauss: PolicyWorkspace,
    cat: MlpWorkspace,
    /// Categorical: log-softmax `[B, n]`, column-major.
    log_p: Vec<f32>,
    d_logits: Vec<f32>,
}

impl Actor {
    pub fn params(&self) -> &Params {
        match self {
            Actor::Gaussian(g) => g.params(),
            Actor::Categorical(m) => m.params(),
        }
    }
    pub fn params_mut(&mut self) -> &mut Params {
        match self {
            Actor::Gaussian(g) => g.params_mut(),
            Actor::Categorical(m) => m.params_mut(),
        }
    }
    pub fn mlp(&self) -> &Mlp {
        match self {
            Actor::Gaussian(g) => g.mlp(),
            Actor::Categorical(m) => m,
        }
    }
    /// Values per action row: the action dim, or 1 for a choice index.
    pub fn action_width(&self) -> usize {
        match self {
            Actor::Gaussian(g) => g.action_dim(),
            Actor::Categorical(_) => 1,
        }
    }
    /// The Gaussian's log σ per action (none for a categorical).
    pub fn log_std(&self) -> &[f32] {
        match self {
            Actor::Gaussian(g) => g.log_std(),
            Actor::Categorical(_) => &[],
        }
    }
    /// Width of the distribution parameters.
    pub fn dist_width(&self) -> usize {
        self.mlp().out_dim()
    }

    /// Runs the network; the distribution parameters stay in `ws`.
    pub fn forward(&self, ws: &mut ActorWorkspace, obs: MatRef<'_, f32>) {
        match self {
            Actor::Gaussian(g) => {
                g.forward(&mut ws.gauss, obs);
            }
            Actor::Categorical(m) => {
                let logits = m.forward(&mut ws.cat, obs);
                log_softmax(logits, &mut ws.log_p);
            }
        }
    }

    /// Distribution parameters of the last forward, `[B, P]`.
    pub fn dist<'w>(&self, ws: &'w ActorWorkspace) -> MatRef<'w, f32> {
        match self {
            Actor::Gaussian(_) => ws.gauss.mean(),
            Actor::Categorical(_) => ws.cat.output(),
        }
    }

    /// Samples actions (`deterministic`: the mean / the most likely choice)
    /// into `actions` `[B, A]` row-major, and their log-probabilities.
    pub fn act<R: Rng + ?Sized>(
        &self,
        ws: &ActorWorkspace,
        rng: &mut R,
        deterministic: bool,
        actions: &mut [f32],
        log_prob: &mut [f32],
    ) {
        match self {
            Actor::Gaussian(g) => {
                let mean = ws.gauss.mean();
                let (b, a) = (mean.nrows(), g.action_dim());
                let std: Vec<f32> = g.log_std().iter().map(|s| s.exp()).collect();
                for i in 0..b {
                    for j in 0..a {
                        let noise = if deterministic {
                            0.0
                        } else {
                            striker_nn::init::standard_normal(rng) as f32
                        };
                        actions[i * a + j] = mean[(i, j)] + std[j] * noise;
                    }
                }
                let acts = MatRef::from_row_major_slice(&actions[..b * a], b, a);
                g.log_prob(mean, acts, log_prob);
            }
            Actor::Categorical(_) => {
                let b = ws.cat.output().nrows();
                let n = ws.log_p.len() / b.max(1);
                for i in 0..b {
                    let lp = |k: usize| ws.log_p[k * b + i];
                    let k = if deterministic {
                        (0..n).max_by(|&x, &y| lp(x).total_cmp(&lp(y))).unwrap_or(0)
                    } else {
                        let u: f32 = rng.random();
                        let mut acc = 0.0;
                        (0..n)
                            .find(|&k| {
                                acc += lp(k).exp();
                                u < acc
                            })
                            .unwrap_or(n - 1)
                    };
                    actions[i] = k as f32;
                    log_prob[i] = lp(k);
                }
            }
        }
    }

    /// Log-probabilities of `actions` `[B, A]` under the last forward.
    pub fn log_prob(&self, ws: &ActorWorkspace, actions: MatRef<'_, f32>, out: &mut [f32]) {
        match self {
            Actor::Gaussian(g) => g.log_prob(ws.gauss.mean(), actions, out),
            Actor::Categorical(_) => {
                let b = actions.nrows();
                for (i, o) in out.iter_mut().enumerate() {
                    *o = ws.log_p[choice(actions[(i, 0)]) * b + i];
                }
            }
        }
    }

    /// Entropy of each row's distribution under the last forward.
    pub fn entropy(&self, ws: &ActorWorkspace, out: &mut [f32]) {
        match self {
            Actor::Gaussian(g) => out.fill(g.entropy()),
            Actor::Categorical(_) => {
                let b = out.len();
                categorical_entropy(&ws.log_p, b, ws.log_p.len() / b.max(1), out);
            }
        }
    }

    /// KL(old ‖ new) per row, `old` the distribution parameters recorded at
    /// collection and new the last forward. `old_log_std` (Gaussian only) is
    /// either `[A]`, shared by every row, or `[B, A]` row-major, one per row
    /// (a batch mixing several policy versions).
    pub fn kl(
        &self,
        ws: &ActorWorkspace,
        old: MatRef<'_, f32>,
        old_log_std: &[f32],
        out: &mut [f32],
    ) {
        match self {
            Actor::Gaussian(g) => {
                let mean = ws.gauss.mean();
                let a = g.action_dim();
                let per_row = old_log_std.len() != a;
                debug_assert!(!per_row || old_log_std.len() == out.len() * a);
                out.fill(0.0);
                for (j, &sn) in g.log_std().iter().enumerate() {
                    let vn = (2.0 * sn).exp();
                    let shared = (2.0 * old_log_std[j]).exp();
                    for (i, o) in out.iter_mut().enumerate() {
                        let (so, vo) = if per_row {
                            let so = old_log_std[i * a + j];
                            (so, (2.0 * so).exp())
                        } else {
                            (old_log_std[j], shared)
                        };
                        let d = old[(i, j)] - mean[(i, j)];
                        *o += sn - so + (vo + d * d) / (2.0 * vn) - 0.5;
                    }
                }
            }
            Actor::Categorical(_) => {
                let b = out.len();
                let n = ws.log_p.len() / b.max(1);
                let mut lp_old = Vec::new();
                log_softmax(old, &mut lp_old);
                for (i, o) in out.iter_mut().enumerate() {
                    *o = (0..n)
                        .map(|k| {
                            let (po, pn) = (lp_old[k * b + i], ws.log_p[k * b + i]);
                            po.exp() * (po - pn)
                        })
                        .sum();
                }
            }
        }
    }

    /// Accumulates the gradient of `Σ_i d_log_prob[i]·log π(a_i) +
    /// d_entropy[i]·H_i` into the actor's parameter gradients.
    pub fn backward(
        &mut self,
        ws: &mut ActorWorkspace,
        actions: MatRef<'_, f32>,
        d_log_prob: &[f32],
        d_entropy: &[f32],
    ) {
        match self {
            Actor::Gaussian(g) => {
                // The Gaussian's entropy does not depend on the state.
                let d_h: f32 = d_entropy.iter().sum();
                g.backward(&mut ws.gauss, actions, d_log_prob, d_h);
            }
            Actor::Categorical(m) => {
                let b = actions.nrows();
                let n = ws.log_p.len() / b.max(1);
                ws.d_logits.resize(b * n, 0.0);
                let mut h = vec![0.0; b];
                categorical_entropy(&ws.log_p, b, n, &mut h);
                for i in 0..b {
                    let a = choice(actions[(i, 0)]);
                    for k in 0..n {
                        let lp = ws.log_p[k * b + i];
                        let p = lp.exp();
                        let d_lp = if k == a { 1.0 } else { 0.0 } - p;
                        let d_h = -p * (lp + h[i]);
                        ws.d_logits[k * b + i] = d_log_prob[i] * d_lp + d_entropy[i] * d_h;
                    }
                }
                let d = MatRef::from_column_major_slice(&ws.d_logits, b, n);
                m.backward(&mut ws.cat, d);
            }
        }
    }
}

/// `H_i = −Σ_k p_ik log p_ik` from column-major log-probabilities `[B, n]`.
fn categorical_entropy(log_p: &[f32], b: usize, n: usize, out: &mut [f32]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = -(0..n)
            .map(|k| {
                let lp = log_p[k * b + i];
                lp.exp() * lp
            })
            .sum::<f32>();
    }
}

fn choice(a: f32) -> usize {
    debug_assert!(a >= 0.0 && a.fract() == 0.0, "choice index {a}");
    a as usize
}

/// Row-wise log-softmax of `[B, n]` logits into column-major `out`.
fn log_softmax(logits: MatRef<'_, f32>, out: &mut Vec<f32>) {
    let (b, n) = (logits.nrows(), logits.ncols());
    out.resize(b * n, 0.0);
    for i in 0..b {
        let max = (0..n)
            .map(|k| logits[(i, k)])
            .fold(f32::NEG_INFINITY, f32::max);
        let lse = max
            + (0..n)
                .map(|k| (logits[(i, k)] - max).exp())
                .sum::<f32>()
                .ln();
        for k in 0..n {
            out[k * b + i] = logits[(i, k)] - lse;
        }
    }
}

/// Copies rows `idx` of a row-major `[·, width]` buffer into a `[idx.len(), width]` matrix.
pub fn gather(src: &[f32], width: usize, idx: &[usize], out: &mut Mat<f32>) {
    out.resize_with(idx.len(), width, |_, _| 0.0);
    for j in 0..width {
        let col = out
            .col_mut(j)
            .try_as_col_major_mut()
            .expect("contiguous column");
        for (dst, &i) in col.as_slice_mut().iter_mut().zip(idx) {
            *dst = src[i * width + j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use striker_nn::MlpBuilder;

    fn categorical() -> Actor {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        Actor::Categorical(MlpBuilder::new(3).hidden(&[5]).output(4).build(&mut rng))
    }

    /// L = Σ_i w_i log π(a_i) + u_i H_i for the current parameters.
    fn loss(
        actor: &Actor,
        obs: MatRef<'_, f32>,
        act: MatRef<'_, f32>,
        w: &[f32],
        u: &[f32],
    ) -> f64 {
        let mut ws = ActorWorkspace::default();
        actor.forward(&mut ws, obs);
        let (mut lp, mut h) = (vec![0.0; w.len()], vec![0.0; w.len()]);
        actor.log_prob(&ws, act, &mut lp);
        actor.entropy(&ws, &mut h);
        (0..w.len())
            .map(|i| (w[i] * lp[i] + u[i] * h[i]) as f64)
            .sum()
    }

    #[test]
    fn categorical_backward_matches_finite_differences() {
        let mut actor = categorical();
        let obs = Mat::from_fn(3, 3, |i, j| 0.3 * i as f32 - 0.2 * j as f32 + 0.1);
        let act = Mat::from_fn(3, 1, |i, _| [2.0, 0.0, 3.0][i]);
        let (w, u) = ([0.7, -1.3, 0.4], [0.2, 0.5, -0.9]);
        let mut ws = ActorWorkspace::default();
        actor.forward(&mut ws, obs.as_ref());
        actor.params_mut().zero_grad();
        actor.backward(&mut ws, act.as_ref(), &w, &u);
        let analytic = actor.params().grads().to_vec();
        for k in 0..analytic.len() {
            let eps = 1e-3;
            let base = actor.params().values()[k];
            actor.params_mut().values_mut()[k] = base + eps;
            let up = loss(&actor, obs.as_ref(), act.as_ref(), &w, &u);
            actor.params_mut().values_mut()[k] = base - eps;
            let down = loss(&actor, obs.as_ref(), act.as_ref(), &w, &u);
            actor.params_mut().values_mut()[k] = base;
            let numeric = (up - down) / (2.0 * eps as f64);
            let err = (numeric - analytic[k] as f64).abs();
            assert!(
                err < 2e-3 * (1.0 + numeric.abs()),
                "param {k}: {numeric} vs {}",
                analytic[k]
            );
        }
    }

    #[test]
    fn kl_is_zero_against_itself_and_positive_after_a_change() {
        let mut actor = categorical();
        let obs = Mat::from_fn(2, 3, |i, j| (i + j) as f32 * 0.4);
        let mut ws = ActorWorkspace::default();
        actor.forward(&mut ws, obs.as_ref());
        let old = actor.dist(&ws).to_owned();
        let mut kl = vec![0.0; 2];
        actor.kl(&ws, old.as_ref(), &[], &mut kl);
        assert!(kl.iter().all(|k| k.abs() < 1e-6), "{kl:?}");
        for v in actor.params_mut().values_mut() {
            *v *= 1.5;
        }
        actor.forward(&mut ws, obs.as_ref());
        actor.kl(&ws, old.as_ref(), &[], &mut kl);
        assert!(kl.iter().all(|k| *k > 1e-6), "{kl:?}");
    }

    #[test]
    fn sampling_follows_the_probabilities() {
        let actor = categorical();
        let obs = Mat::from_fn(1, 3, |_, j| j as f32);
        let mut ws = ActorWorkspace::default();
        actor.forward(&mut ws, obs.as_ref());
        let probs: Vec<f32> = (0..4).map(|k| ws.log_p[k].exp()).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut counts = [0usize; 4];
        let (mut a, mut lp) = ([0.0], [0.0]);
        for _ in 0..20_000 {
            actor.act(&ws, &mut rng, false, &mut a, &mut lp);
            counts[a[0] as usize] += 1;
        }
        for k in 0..4 {
            let f = counts[k] as f32 / 20_000.0;
            assert!(
                (f - probs[k]).abs() < 0.015,
                "choice {k}: {f} vs {}",
                probs[k]
            );
        }
    }
}
