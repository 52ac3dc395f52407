//! PPO against the classic-control peers (the targets), determinism,
//! truncation bootstrapping and the NaN guard.

use striker_learner::classic::{preset, train_classic};
use striker_learner::ppo::{PpoConfig, TrainError, Trainer};
use striker_tasks::rollout::{RolloutError, VecEnv};
use striker_tasks::{ActionSpace, Classic, Env, Seat, Step};

/// Trains `task` for `steps` from seed 1 and checks the evaluation over
/// 100 episodes reaches `target` from an untrained return below `poor`.
fn solves(task: Classic, steps: u64, target: f64, poor: f64) {
    let (r, _) = train_classic(task, preset(task), steps, 1, |_| {}).unwrap();
    let first = r.curve.iter().find(|l| l.mean_return.is_finite()).unwrap();
    println!(
        "{task:?}: {} steps in {:.1} s; training return {:.1} -> {:.1}; eval {:.1} ± {:.1} over {}",
        r.env_steps,
        r.wall_s,
        first.mean_return,
        r.curve.last().unwrap().mean_return,
        r.eval.mean_return,
        r.eval.std_return,
        r.eval.episodes
    );
    let per_iteration = (preset(task).batch_size()) as u64;
    assert!(r.env_steps < steps + per_iteration, "{} steps", r.env_steps);
    assert_eq!(r.eval.episodes, 100);
    assert!(r.eval.mean_return >= target, "eval {:?}", r.eval);
    assert!(
        first.mean_return < poor,
        "the untrained policy should be poor"
    );
}

#[test]
fn cartpole_mean_return_reaches_475_within_200k_steps() {
    solves(Classic::CartPole, 200_000, 475.0, 100.0);
}

#[test]
fn pendulum_mean_return_reaches_minus_250_within_1m_steps() {
    solves(Classic::Pendulum, 1_000_000, -250.0, -900.0);
}

fn short(task: Classic, threads: usize) -> PpoConfig {
    PpoConfig {
        steps_per_env: 32,
        env_threads: threads,
        ..preset(task)
    }
}

#[test]
fn same_seed_same_training_bits_regardless_of_env_threads() {
    for task in [Classic::CartPole, Classic::Pendulum] {
        let run = |threads| {
            let (r, t) = train_classic(task, short(task, threads), 2_000, 9, |_| {}).unwrap();
            let curve: Vec<u64> = r.curve.iter().map(|l| l.policy_loss.to_bits()).collect();
            (
                curve,
                t.ac.policy.actor.params().values().to_vec(),
                r.eval.mean_return.to_bits(),
            )
        };
        let a = run(1);
        assert_eq!(a, run(1), "{task:?}: same seed, same bits");
        assert_eq!(a, run(2), "{task:?}: env threads do not change results");
        let (other, _) = train_classic(task, short(task, 1), 2_000, 10, |_| {}).unwrap();
        let other_loss: Vec<u64> = other
            .curve
            .iter()
            .map(|l| l.policy_loss.to_bits())
            .collect();
        assert_ne!(a.0, other_loss, "{task:?}: another seed differs");
    }
}

/// Reward 1 every step, never terminates, cut by a time limit after 3
/// steps; the observation never changes. With truncation bootstrapped the
/// value is the infinite-horizon 1/(1 − γ) = 10 (γ = 0.9); treated as
/// termination it would be the mean remaining truncated return, ~1.9.
struct Endless {
    t: usize,
    seat: [Seat; 1],
}

impl Endless {
    fn new() -> Self {
        let space = ActionSpace::Box {
            low: vec![-1.0],
            high: vec![1.0],
        };
        Endless {
            t: 0,
            seat: [Seat::new("agent", 1, space)],
        }
    }
}

impl Env for Endless {
    fn seats(&self) -> &[Seat] {
        &self.seat
    }
    fn reset(&mut self, obs: &mut [f32]) {
        self.t = 0;
        obs[0] = 0.5;
    }
    fn step(&mut self, _action: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        self.t += 1;
        obs[0] = 0.5;
        steps[0] = Step {
            reward: 1.0,
            terminated: false,
            truncated: self.t >= 3,
        };
    }
}

#[test]
fn time_limit_truncation_is_bootstrapped_not_terminal() {
    let config = PpoConfig {
        num_envs: 4,
        steps_per_env: 30,
        gamma: 0.9,
        actor_hidden: vec![8],
        critic_hidden: vec![8],
        normalize_observations: false,
        ..PpoConfig::default()
    };
    let envs: Vec<Box<dyn Env>> = (0..4).map(|_| Box::new(Endless::new()) as _).collect();
    let mut trainer = Trainer::new(config, VecEnv::new(envs, 1), 3).unwrap();
    for _ in 0..300 {
        trainer.iterate().unwrap();
    }
    let mut ws = Default::default();
    trainer
        .ac
        .policy
        .load_obs(&mut ws, faer::MatRef::from_row_major_slice(&[0.5], 1, 1));
    let mut v = [0.0];
    trainer.ac.policy.value_of_loaded(&mut ws, &mut v);
    assert!(
        v[0] > 8.0,
        "V = {} (10 if bootstrapped, ~1.9 if terminal)",
        v[0]
    );
}

#[test]
fn a_non_finite_reward_fails_loudly_naming_the_env_and_step() {
    let config = PpoConfig {
        num_envs: 2,
        steps_per_env: 4,
        minibatches: 2,
        actor_hidden: vec![4],
        critic_hidden: vec![4],
        ..PpoConfig::default()
    };
    let envs: Vec<Box<dyn Env>> = vec![
        Box::new(NanAfter {
            t: 0,
            finite_steps: 3,
        }),
        Box::new(NanAfter {
            t: 0,
            finite_steps: 2,
        }),
    ];
    let mut trainer = Trainer::new(config, VecEnv::new(envs, 1), 0).unwrap();
    let err = trainer.iterate().unwrap_err();
    assert!(
        matches!(
            err,
            TrainError::EnvOutput(RolloutError {
                what: "reward",
                env: 1,
                step: 2
            })
        ),
        "{err}"
    );
    assert!(
        err.to_string().contains("env lane 1 at rollout step 2"),
        "{err}"
    );
}

/// Finite rewards for `finite_steps` steps, then NaN.
struct NanAfter {
    t: usize,
    finite_steps: usize,
}

static NAN_AFTER_SEATS: std::sync::LazyLock<[Seat; 1]> =
    std::sync::LazyLock::new(|| [Seat::new("agent", 2, ActionSpace::Discrete(2))]);

impl Env for NanAfter {
    fn seats(&self) -> &[Seat] {
        &*NAN_AFTER_SEATS
    }
    fn reset(&mut self, obs: &mut [f32]) {
        obs.fill(0.0);
    }
    fn step(&mut self, _action: &[f32], obs: &mut [f32], steps: &mut [Step]) {
        self.t += 1;
        obs.fill(0.0);
        steps[0] = Step {
            reward: if self.t > self.finite_steps {
                f32::NAN
            } else {
                1.0
            },
            terminated: false,
            truncated: false,
        };
    }
}
