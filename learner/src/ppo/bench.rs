//! Throughput of the real PPO update ([`ppo_update`]) on synthetic data.
//!
//! [`bench_update`] builds an [`ActorCritic`] (Gaussian policy, ELU, the
//! given hidden widths for actor and critic, every other hyperparameter
//! at the [`PpoConfig`] default: adaptive KL schedule, clipped value loss,
//! observation normalisation, global gradient clip), fills a [`Rollout`]
//! as collection would, runs one warm-up update and times `iterations`
//! more. The rollout, seeded:
//!
//! ```text
//! obs  [batch, obs_dim] ~ N(0, 1), folded into the observation normaliser
//! act  [batch, act_dim] sampled from the policy on obs; logp, dist (means)
//!                       and old_log_std recorded as at collection
//! val  [batch]          the critic on obs
//! adv  [batch] ~ N(0, 1) (already normalised), ret = val + adv
//! ```
//!
//! Each update does `epochs × minibatches` steps of forward (actor and
//! critic), losses, backward, global clip and Adam on `batch / minibatches`
//! samples, so it processes `batch · epochs` samples; samples/s is
//! `batch · epochs · iterations / wall`. The update runs on a rayon worker,
//! as a learner should run it (see [`striker_nn::Threading`]).

use super::config::{PpoConfig, PpoConfigError};
use super::policy::ActorCritic;
use super::trainer::{IterationLog, TrainError};
use super::update::ppo_update;
use faer::MatRef;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::time::Instant;
use striker_nn::init::standard_normal;
use striker_tasks::ActionSpace;
use striker_tasks::policy::{AcWorkspace, Actor};
use striker_tasks::rollout::Rollout;

/// Shape and length of an update benchmark. Defaults: the Stage I tracker.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UpdateBenchConfig {
    /// Observation width. Default 207 (proprioception 93 + 3 reference
    /// frames × 38).
    pub obs_dim: usize,
    /// Action dimension. Default 29 (the G1's joints).
    pub act_dim: usize,
    /// Samples per rollout. Default 24576.
    pub batch: usize,
    /// Passes over the rollout per update. Default 5.
    pub epochs: usize,
    /// Minibatches per pass; must divide `batch`. Default 4.
    pub minibatches: usize,
    /// Hidden widths of actor and critic. Default [512, 256, 128].
    pub hidden: Vec<usize>,
    /// Timed updates (after one warm-up). Default 3.
    pub iterations: usize,
    /// Seed of the networks, the data and the shuffling. Default 0.
    pub seed: u64,
}

impl Default for UpdateBenchConfig {
    fn default() -> Self {
        UpdateBenchConfig {
            obs_dim: 207,
            act_dim: 29,
            batch: 24_576,
            epochs: 5,
            minibatches: 4,
            hidden: vec![512, 256, 128],
            iterations: 3,
            seed: 0,
        }
    }
}

impl UpdateBenchConfig {
    /// The PPO configuration the benchmark runs: the defaults with this
    /// shape (one step of `batch` environments: the update sees only the
    /// batch size).
    pub fn ppo_config(&self) -> PpoConfig {
        PpoConfig {
            num_envs: self.batch,
            steps_per_env: 1,
            epochs: self.epochs,
            minibatches: self.minibatches,
            actor_hidden: self.hidden.clone(),
            critic_hidden: self.hidden.clone(),
            activation: "elu".into(),
            ..PpoConfig::default()
        }
    }

    fn validate(&self) -> Result<(), PpoConfigError> {
        let err = |key, value: usize, reason| {
            Err(PpoConfigError {
                key,
                value: value.to_string(),
                reason,
            })
        };
        if self.obs_dim == 0 {
            return err("bench.obs_dim", self.obs_dim, "must be >= 1");
        }
        if self.act_dim == 0 {
            return err("bench.act_dim", self.act_dim, "must be >= 1");
        }
        if self.iterations == 0 {
            return err("bench.iterations", self.iterations, "must be >= 1");
        }
        if self.minibatches > 0 && !self.batch.is_multiple_of(self.minibatches) {
            return err("bench.minibatches", self.minibatches, "must divide batch");
        }
        if let Some(&w) = self.hidden.iter().find(|&&w| w == 0) {
            return err("bench.hidden", w, "widths must be >= 1");
        }
        Ok(())
    }
}

/// What [`bench_update`] measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UpdateBench {
    pub obs_dim: usize,
    pub act_dim: usize,
    pub batch: usize,
    pub epochs: usize,
    pub minibatches: usize,
    /// Samples per minibatch, `batch / minibatches`.
    pub minibatch: usize,
    pub hidden: Vec<usize>,
    /// Timed updates.
    pub iterations: usize,
    /// Rayon threads the products ran on.
    pub threads: usize,
    /// Samples through forward + backward + Adam: `batch · epochs · iterations`.
    pub samples: u64,
    /// Wall time of the timed updates, s.
    pub wall_s: f64,
    /// `samples / wall_s`.
    pub samples_per_s: f64,
    /// Mean wall time of one update, ms.
    pub update_ms: f64,
    /// Fastest update, ms.
    pub best_update_ms: f64,
    /// Losses and diagnostics of the last update (a sanity check: finite,
    /// and the ratio moved away from 1).
    pub approx_kl: f64,
    pub clipfrac: f64,
    pub grad_norm: f64,
}

/// Times the PPO update at the shape of `config` (see the module docs).
pub fn bench_update(config: &UpdateBenchConfig) -> Result<UpdateBench, TrainError> {
    config.validate()?;
    let ppo = config.ppo_config();
    ppo.validate()?;
    // On a rayon worker, as a learner runs it (see `striker_nn::Threading`).
    rayon::scope(|_| run(config, &ppo))
}

fn run(b: &UpdateBenchConfig, ppo: &PpoConfig) -> Result<UpdateBench, TrainError> {
    let mut rng = ChaCha8Rng::seed_from_u64(b.seed);
    let space = ActionSpace::Box {
        low: vec![-1.0; b.act_dim],
        high: vec![1.0; b.act_dim],
    };
    let seat = striker_tasks::Seat::new("bench", b.obs_dim, space);
    let mut ac = ActorCritic::new(ppo, &seat, &mut rng);
    let mut ws = AcWorkspace::default();
    let ro = synthetic_rollout(&mut ac, &mut ws, b, &mut rng);

    let mut log = IterationLog::default();
    ppo_update(&mut ac, &mut ws, &ro, ppo, &mut rng, &mut log)?; // warm-up: buffers grow
    let mut times = Vec::with_capacity(b.iterations);
    let start = Instant::now();
    for _ in 0..b.iterations {
        let t = Instant::now();
        ppo_update(&mut ac, &mut ws, &ro, ppo, &mut rng, &mut log)?;
        times.push(t.elapsed().as_secs_f64());
    }
    let wall_s = start.elapsed().as_secs_f64();
    let samples = (b.batch * b.epochs * b.iterations) as u64;
    Ok(UpdateBench {
        obs_dim: b.obs_dim,
        act_dim: b.act_dim,
        batch: b.batch,
        epochs: b.epochs,
        minibatches: b.minibatches,
        minibatch: b.batch / b.minibatches,
        hidden: b.hidden.clone(),
        iterations: b.iterations,
        threads: rayon::current_num_threads(),
        samples,
        wall_s,
        samples_per_s: samples as f64 / wall_s,
        update_ms: 1e3 * wall_s / b.iterations as f64,
        best_update_ms: 1e3 * times.iter().copied().fold(f64::INFINITY, f64::min),
        approx_kl: log.approx_kl,
        clipfrac: log.clipfrac,
        grad_norm: log.grad_norm,
    })
}

/// A rollout as collection would leave it (see the module docs); rewards
/// and episode ends stay zero, the update does not read them.
fn synthetic_rollout(
    ac: &mut ActorCritic,
    ws: &mut AcWorkspace,
    b: &UpdateBenchConfig,
    rng: &mut ChaCha8Rng,
) -> Rollout {
    let (n, d, a) = (b.batch, b.obs_dim, b.act_dim);
    let mut ro = Rollout::default();
    ro.resize(n, d, a, a);
    ro.obs
        .iter_mut()
        .for_each(|x| *x = standard_normal(rng) as f32);
    let obs = MatRef::from_row_major_slice(&ro.obs, n, d);
    ac.policy.observe(obs);
    ac.policy.load_obs(ws, obs);
    ac.policy.forward(ws, &mut ro.val);
    ac.policy
        .actor
        .act(&ws.actor, rng, false, &mut ro.act, &mut ro.logp);
    let mean = ac.policy.actor.dist(&ws.actor);
    for i in 0..n {
        for j in 0..a {
            ro.dist[i * a + j] = mean[(i, j)];
        }
    }
    if let Actor::Gaussian(g) = &ac.policy.actor {
        ro.old_log_std = g.log_std().to_vec();
    }
    for i in 0..n {
        ro.adv[i] = standard_normal(rng) as f32;
        ro.ret[i] = ro.val[i] + ro.adv[i];
    }
    ro
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> UpdateBenchConfig {
        UpdateBenchConfig {
            obs_dim: 7,
            act_dim: 3,
            batch: 64,
            epochs: 2,
            minibatches: 4,
            hidden: vec![16, 8],
            iterations: 3,
            seed: 1,
        }
    }

    #[test]
    fn tiny_update_reports_consistent_numbers() {
        let r = bench_update(&tiny()).unwrap();
        assert_eq!(r.samples, 64 * 2 * 3);
        assert_eq!(r.minibatch, 16);
        assert_eq!(
            (r.obs_dim, r.act_dim, r.hidden.clone()),
            (7, 3, vec![16, 8])
        );
        assert!(r.threads >= 1);
        for (name, x) in [
            ("wall_s", r.wall_s),
            ("samples_per_s", r.samples_per_s),
            ("update_ms", r.update_ms),
            ("best_update_ms", r.best_update_ms),
            ("grad_norm", r.grad_norm),
        ] {
            assert!(x.is_finite() && x > 0.0, "{name} = {x}");
        }
        assert!(r.approx_kl.is_finite() && r.clipfrac.is_finite());
        let rate = r.samples as f64 / r.wall_s;
        assert!((r.samples_per_s - rate).abs() <= 1e-9 * rate);
        assert!((r.update_ms - 1e3 * r.wall_s / 3.0).abs() <= 1e-9 * r.update_ms);
        assert!(r.best_update_ms <= r.update_ms * (1.0 + 1e-9));
    }

    #[test]
    fn a_minibatch_count_that_does_not_divide_the_batch_is_refused() {
        let c = UpdateBenchConfig {
            minibatches: 5,
            ..tiny()
        };
        let e = bench_update(&c).unwrap_err().to_string();
        assert!(e.contains("bench.minibatches") && e.contains('5'), "{e}");
    }
}
