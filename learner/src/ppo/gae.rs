//! Generalised advantage estimation (Schulman et al. 2016), as a pure
//! function over a `[T, N]` rollout stored step-major (`x[t * n + e]`).
//!
//! ```text
//! δ_t = r_t + γ·(1 − d_t)·V(s_{t+1}) − V(s_t)
//! A_t = δ_t + γλ·(1 − d_t)·A_{t+1}
//! R_t = A_t + V(s_t)                  (the value targets)
//! ```
//!
//! `d_t` marks the last step of an episode, whether it *terminated* or was
//! *truncated* by a time limit. Truncation is bootstrapped, not treated as
//! termination: the caller adds `γ·V(s_final)` (the value of the
//! observation the time limit cut off) to `r_t` before calling, so no
//! value flows across the reset but the cut-off future still counts.

/// Fills `advantages` and `returns` (both `[T·N]`). `last_values` are
/// `V(s_T)` for each env (the observation after the last step).
#[allow(clippy::too_many_arguments)]
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[bool],
    last_values: &[f32],
    gamma: f32,
    lambda: f32,
    advantages: &mut [f32],
    returns: &mut [f32],
) {
    let n = last_values.len();
    let len = rewards.len();
    assert!(
        n > 0 && len.is_multiple_of(n),
        "rollout of {len} not [T, {n}]"
    );
    for (name, l) in [
        ("values", values.len()),
        ("dones", dones.len()),
        ("advantages", advantages.len()),
        ("returns", returns.len()),
    ] {
        assert_eq!(l, len, "gae: `{name}` length");
    }
    let steps = len / n;
    for e in 0..n {
        let mut next_adv = 0.0f32;
        let mut next_value = last_values[e];
        for t in (0..steps).rev() {
            let i = t * n + e;
            let live = if dones[i] { 0.0 } else { 1.0 };
            let delta = rewards[i] + gamma * live * next_value - values[i];
            next_adv = delta + gamma * lambda * live * next_adv;
            advantages[i] = next_adv;
            returns[i] = next_adv + values[i];
            next_value = values[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::gae;

    /// Direct evaluation of A_t = Σ_k (γλ)^k δ_{t+k} within the episode.
    fn reference(r: &[f32], v: &[f32], d: &[bool], last: f32, g: f32, l: f32) -> Vec<f32> {
        let t_len = r.len();
        let next_v = |t: usize| if t + 1 < t_len { v[t + 1] } else { last };
        let delta: Vec<f32> = (0..t_len)
            .map(|t| r[t] + if d[t] { 0.0 } else { g * next_v(t) } - v[t])
            .collect();
        (0..t_len)
            .map(|t| {
                let mut a = 0.0;
                let mut w = 1.0;
                for k in t..t_len {
                    a += w * delta[k];
                    if d[k] {
                        break;
                    }
                    w *= g * l;
                }
                a
            })
            .collect()
    }

    #[test]
    fn matches_the_direct_sum_and_stops_at_episode_ends() {
        // Two envs, five steps; env 0 ends an episode at t = 1, env 1 at t = 3.
        let r0 = [1.0, 0.5, -0.2, 0.3, 2.0];
        let v0 = [0.4, 0.1, 0.9, -0.3, 0.2];
        let d0 = [false, true, false, false, false];
        let r1 = [0.0, 1.0, 1.0, 1.0, -1.0];
        let v1 = [1.0, 0.8, 0.6, 0.4, 0.2];
        let d1 = [false, false, false, true, false];
        let (g, l) = (0.99, 0.95);
        let mut r = vec![0.0; 10];
        let mut v = vec![0.0; 10];
        let mut d = vec![false; 10];
        for t in 0..5 {
            (r[2 * t], v[2 * t], d[2 * t]) = (r0[t], v0[t], d0[t]);
            (r[2 * t + 1], v[2 * t + 1], d[2 * t + 1]) = (r1[t], v1[t], d1[t]);
        }
        let last = [0.7, -0.5];
        let (mut adv, mut ret) = (vec![0.0; 10], vec![0.0; 10]);
        gae(&r, &v, &d, &last, g, l, &mut adv, &mut ret);
        let want0 = reference(&r0, &v0, &d0, last[0], g, l);
        let want1 = reference(&r1, &v1, &d1, last[1], g, l);
        for t in 0..5 {
            assert!((adv[2 * t] - want0[t]).abs() < 1e-5, "env 0 t {t}");
            assert!((adv[2 * t + 1] - want1[t]).abs() < 1e-5, "env 1 t {t}");
            assert!((ret[2 * t] - (want0[t] + v0[t])).abs() < 1e-5);
        }
        // At an episode end the advantage is the one-step TD error.
        assert!((adv[2] - (0.5 - 0.1)).abs() < 1e-6);
    }

    #[test]
    fn lambda_one_gives_discounted_returns_minus_values() {
        let r = [1.0, 1.0, 1.0];
        let v = [0.0, 0.0, 0.0];
        let d = [false, false, false];
        let (mut adv, mut ret) = (vec![0.0; 3], vec![0.0; 3]);
        gae(&r, &v, &d, &[10.0], 0.5, 1.0, &mut adv, &mut ret);
        // R_0 = 1 + 0.5 + 0.25 + 0.125·10
        assert!((ret[0] - 3.0).abs() < 1e-6, "{ret:?}");
        assert!((ret[2] - 6.0).abs() < 1e-6, "{ret:?}");
    }
}
