//! The PPO update over one rollout: `epochs` passes, each over
//! `minibatches` shuffled minibatches. Per minibatch, with r = π/π_old:
//!
//! ```text
//! L = E[max(−A·r, −A·clip(r, 1 ± ε))]                       policy
//!   + c_v · E[max((V − R)², (V_old + clip(V − V_old, ±ε) − R)²)]  value
//!   − c_e · E[H(π)]                                          entropy
//! ```
//!
//! then the gradient of actor and critic together is clipped to
//! `max_grad_norm` and each takes an Adam step. With the adaptive schedule
//! the learning rate is set from KL(π_old ‖ π) before the step (rsl_rl).

use super::config::{PpoConfig, Schedule};
use super::policy::ActorCritic;
use super::trainer::{IterationLog, TrainError, mean};
use faer::Mat;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use striker_nn::clip_grad_norm;
use striker_tasks::policy::{AcWorkspace, gather};
use striker_tasks::rollout::Rollout;

/// Runs the update; fills the loss, KL, clip-fraction and gradient-norm
/// fields of `log`.
pub fn ppo_update(
    ac: &mut ActorCritic,
    ws: &mut AcWorkspace,
    ro: &Rollout,
    c: &PpoConfig,
    rng: &mut ChaCha8Rng,
    log: &mut IterationLog,
) -> Result<(), TrainError> {
    let total = c.batch_size();
    let mb = total / c.minibatches;
    let (d, a, p) = (ro.obs_dim, ro.action_width, ro.dist_width);
    let mut idx: Vec<usize> = (0..total).collect();
    let (mut obs, mut act, mut old_dist) = (Mat::new(), Mat::new(), Mat::new());
    let mut v = vec![0.0f32; mb];
    let mut logp = vec![0.0f32; mb];
    let mut ent = vec![0.0f32; mb];
    let mut kl = vec![0.0f32; mb];
    let mut d_logp = vec![0.0f32; mb];
    let d_ent = vec![-c.entropy_coef / mb as f32; mb];
    let mut d_v = Mat::<f32>::zeros(mb, 1);
    // Per-sample behaviour log-std `[total, A]` (a batch of several policy
    // versions) is gathered per minibatch; a shared `[A]` is used as is.
    let per_sample_std = !ro.old_log_std.is_empty() && ro.old_log_std.len() == total * a;
    let mut mb_log_std = Vec::new();
    let mut sums = [0.0f64; 6]; // policy, value, entropy, approx_kl, clipfrac, grad norm
    let mut updates = 0usize;
    for _ in 0..c.epochs {
        idx.shuffle(rng);
        for ids in idx.chunks_exact(mb) {
            gather(&ro.obs, d, ids, &mut obs);
            gather(&ro.act, a, ids, &mut act);
            gather(&ro.dist, p, ids, &mut old_dist);
            ac.policy.load_obs(ws, obs.as_ref());
            ac.policy.forward(ws, &mut v);
            let actor = &ac.policy.actor;
            actor.log_prob(&ws.actor, act.as_ref(), &mut logp);
            actor.entropy(&ws.actor, &mut ent);
            if c.schedule == Schedule::Adaptive {
                let old_log_std = if per_sample_std {
                    mb_log_std.clear();
                    for &i in ids {
                        mb_log_std.extend_from_slice(&ro.old_log_std[i * a..(i + 1) * a]);
                    }
                    &mb_log_std
                } else {
                    &ro.old_log_std
                };
                actor.kl(&ws.actor, old_dist.as_ref(), old_log_std, &mut kl);
                let mean_kl = mean(&kl);
                let mut lr = ac.actor_opt.lr();
                if mean_kl > 2.0 * c.desired_kl as f64 {
                    lr = (lr / 1.5).max(c.lr_min);
                } else if mean_kl < c.desired_kl as f64 / 2.0 && mean_kl > 0.0 {
                    lr = (lr * 1.5).min(c.lr_max);
                }
                ac.actor_opt.set_lr(lr);
                ac.critic_opt.set_lr(lr);
            }
            let (mut pl, mut vl, mut akl, mut cf) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for (k, &i) in ids.iter().enumerate() {
                let adv = ro.adv[i];
                let log_ratio = logp[k] - ro.logp[i];
                let ratio = log_ratio.exp();
                let unclipped = -adv * ratio;
                let clipped = -adv * ratio.clamp(1.0 - c.clip, 1.0 + c.clip);
                pl += unclipped.max(clipped) as f64;
                // d/d logp of max(−A·r, −A·clip(r)): −A·r where the
                // unclipped term is the larger (or they are equal).
                d_logp[k] = if unclipped >= clipped {
                    -adv * ratio / mb as f32
                } else {
                    0.0
                };
                akl += ((ratio - 1.0) - log_ratio) as f64;
                cf += ((ratio - 1.0).abs() > c.clip) as u8 as f64;
                let (ret, old_v) = (ro.ret[i], ro.val[i]);
                let e = v[k] - ret;
                let g = if c.clipped_value_loss {
                    let vc = old_v + (v[k] - old_v).clamp(-c.clip, c.clip);
                    let ec = vc - ret;
                    if e * e >= ec * ec {
                        vl += (e * e) as f64;
                        2.0 * e
                    } else {
                        vl += (ec * ec) as f64;
                        if (v[k] - old_v).abs() < c.clip {
                            2.0 * ec
                        } else {
                            0.0
                        }
                    }
                } else {
                    vl += (e * e) as f64;
                    2.0 * e
                };
                d_v[(k, 0)] = c.value_coef * g / mb as f32;
            }
            ac.policy.actor.params_mut().zero_grad();
            ac.policy.critic.params_mut().zero_grad();
            ac.policy
                .actor
                .backward(&mut ws.actor, act.as_ref(), &d_logp, &d_ent);
            ac.policy.critic.backward(&mut ws.critic, d_v.as_ref());
            let norm = clip_grad_norm(
                &mut [
                    ac.policy.actor.params_mut().grads_mut(),
                    ac.policy.critic.params_mut().grads_mut(),
                ],
                c.max_grad_norm,
            );
            if !norm.is_finite() {
                let which = [ac.policy.actor.params(), ac.policy.critic.params()]
                    .iter()
                    .find_map(|p| p.check_finite().err())
                    .map_or("gradient norm".to_string(), |e| format!("gradient ({e})"));
                return Err(TrainError::Update(which));
            }
            ac.actor_opt.step(ac.policy.actor.params_mut());
            ac.critic_opt.step(ac.policy.critic.params_mut());
            let n = mb as f64;
            for (s, x) in
                sums.iter_mut()
                    .zip([pl / n, vl / n, mean(&ent), akl / n, cf / n, norm as f64])
            {
                *s += x;
            }
            updates += 1;
        }
    }
    for params in [ac.policy.actor.params(), ac.policy.critic.params()] {
        params
            .check_finite()
            .map_err(|e| TrainError::Update(format!("parameter ({e})")))?;
    }
    let u = updates.max(1) as f64;
    log.policy_loss = sums[0] / u;
    log.value_loss = sums[1] / u;
    log.entropy = sums[2] / u;
    log.approx_kl = sums[3] / u;
    log.clipfrac = sums[4] / u;
    log.grad_norm = sums[5] / u;
    Ok(())
}
