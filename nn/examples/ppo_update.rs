//! PPO update throughput: actor [512, 256, 128] ELU with a Gaussian head and
//! a critic of the same shape, obs 220, 29 actions, 24k samples in
//! minibatches of 6k: forward, clipped-surrogate and value-loss gradients,
//! backward, clip_grad_norm(1.0) and Adam on both. Prints samples/s for each
//! threading strategy (compare with `ppo_update.py`, the same in PyTorch).
//!
//! `cargo run --release -p striker-nn --example ppo_update [epochs] [split|faer|seq]`

use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;
use striker_nn::{
    Activation, Adam, AdamConfig, GaussianPolicy, MlpBuilder, MlpWorkspace, PolicyWorkspace,
    Threading, clip_grad_norm,
};

const OBS: usize = 220;
const ACT: usize = 29;
const SAMPLES: usize = 24_000;
const MINIBATCH: usize = 6_000;
const HIDDEN: [usize; 3] = [512, 256, 128];

fn main() {
    let epochs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let threads = rayon::current_num_threads();
    println!(
        "PPO update: obs {OBS}, actions {ACT}, hidden {HIDDEN:?} ELU, {SAMPLES} samples, minibatch {MINIBATCH}, {threads} rayon threads"
    );
    let only = std::env::args().nth(2);
    let all = [
        ("split", Threading::Split(threads)),
        ("faer", Threading::Faer(threads)),
        ("seq", Threading::Seq),
    ];
    for (_, threading) in all
        .into_iter()
        .filter(|(n, _)| only.as_deref().is_none_or(|o| o == *n))
    {
        // On a rayon worker, as a learner runs it (see `Threading`).
        let rate = rayon::scope(|_| bench(threading, epochs));
        println!(
            "{threading:?}: {rate:.0} samples/s, best of {epochs} epochs (forward + backward + Adam, actor and critic)"
        );
    }
}

fn bench(threading: Threading, epochs: usize) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let build = |name: &str, out: usize, rng: &mut ChaCha8Rng| {
        MlpBuilder::new(OBS)
            .name(name)
            .hidden(&HIDDEN)
            .activation(Activation::Elu)
            .output(out)
            .threading(threading)
            .build(rng)
    };
    let mut policy = GaussianPolicy::new(build("actor", ACT, &mut rng), 1.0);
    let mut critic = build("critic", 1, &mut rng);
    let mut actor_opt = Adam::new(AdamConfig::adam(), policy.params());
    let mut critic_opt = Adam::new(AdamConfig::adam(), critic.params());
    let mut u = |s: f32| rng.random_range(-s..s);
    let obs = Mat::from_fn(SAMPLES, OBS, |_, _| u(1.0));
    let actions = Mat::from_fn(SAMPLES, ACT, |_, _| u(1.0));
    let old_logp: Vec<f32> = (0..SAMPLES).map(|_| -30.0 + u(1.0)).collect();
    let adv: Vec<f32> = (0..SAMPLES).map(|_| u(1.0)).collect();
    let returns: Vec<f32> = (0..SAMPLES).map(|_| u(1.0)).collect();
    let (mut pws, mut cws) = (PolicyWorkspace::new(), MlpWorkspace::new());
    let mut logp = vec![0.0; MINIBATCH];
    let mut d_logp = vec![0.0; MINIBATCH];
    let mut dv = Mat::<f32>::zeros(MINIBATCH, 1);
    let mut run_epoch = || {
        for start in (0..SAMPLES).step_by(MINIBATCH) {
            let rows = start..start + MINIBATCH;
            let o = obs.as_ref().subrows(start, MINIBATCH);
            let a = actions.as_ref().subrows(start, MINIBATCH);
            let mean = policy.forward(&mut pws, o);
            policy.log_prob(mean, a, &mut logp);
            // Clipped surrogate, loss = −mean(min(r·A, clip(r)·A)).
            for (i, k) in rows.clone().enumerate() {
                let ratio = (logp[i] - old_logp[k]).exp();
                let unclipped = ratio * adv[k] <= ratio.clamp(0.8, 1.2) * adv[k];
                let active = unclipped || (0.8..=1.2).contains(&ratio);
                d_logp[i] = if active {
                    -adv[k] * ratio / MINIBATCH as f32
                } else {
                    0.0
                };
            }
            policy.params_mut().zero_grad();
            policy.backward(&mut pws, a, &d_logp, -0.01);
            let v = critic.forward(&mut cws, o);
            for (i, k) in rows.enumerate() {
                dv[(i, 0)] = 2.0 * (v[(i, 0)] - returns[k]) / MINIBATCH as f32;
            }
            critic.params_mut().zero_grad();
            critic.backward(&mut cws, dv.as_ref());
            clip_grad_norm(
                &mut [
                    policy.params_mut().grads_mut(),
                    critic.params_mut().grads_mut(),
                ],
                1.0,
            );
            actor_opt.step(policy.params_mut());
            critic_opt.step(critic.params_mut());
        }
    };
    run_epoch(); // warm-up: buffers grow, pages fault in
    // Best epoch: the VM is shared, the fastest epoch is the least disturbed.
    let best = (0..epochs)
        .map(|_| {
            let t = Instant::now();
            run_epoch();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    SAMPLES as f64 / best
}
