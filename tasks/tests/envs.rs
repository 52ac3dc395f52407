//! Contract tests of the classic-control environments: determinism by
//! seed, Gymnasium's time limits and termination rules, action handling.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use striker_tasks::{ActionSpace, CartPole, Env, Pendulum, StateError, Step};

/// Runs `episodes` episodes of random actions (from `action_seed`) and
/// returns every observation and step.
fn rollout(env: &mut dyn Env, action_seed: u64, episodes: usize) -> (Vec<f32>, Vec<Step>) {
    let mut rng = ChaCha8Rng::seed_from_u64(action_seed);
    let mut obs = vec![0.0; env.obs_dim()];
    let (mut all_obs, mut steps) = (Vec::new(), Vec::new());
    for _ in 0..episodes {
        env.reset(&mut obs);
        all_obs.extend_from_slice(&obs);
        loop {
            let action = match env.action_space() {
                ActionSpace::Discrete(n) => vec![rng.random_range(0..n) as f32],
                ActionSpace::Box { low, high } => low
                    .iter()
                    .zip(&high)
                    .map(|(l, h)| rng.random_range(*l..*h))
                    .collect(),
            };
            let step = env.step_one(&action, &mut obs);
            all_obs.extend_from_slice(&obs);
            steps.push(step);
            if step.done() {
                break;
            }
        }
    }
    (all_obs, steps)
}

fn bits(obs: &[f32]) -> Vec<u32> {
    obs.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn same_seed_gives_bit_identical_episodes() {
    type MakeEnv = fn(u64) -> Box<dyn Env>;
    let envs: [(&str, MakeEnv); 2] = [
        ("CartPole", |s| Box::new(CartPole::new(s))),
        ("Pendulum", |s| Box::new(Pendulum::new(s))),
    ];
    for (name, make) in envs {
        let (obs_a, steps_a) = rollout(make(42).as_mut(), 9, 5);
        let (obs_b, steps_b) = rollout(make(42).as_mut(), 9, 5);
        assert_eq!(bits(&obs_a), bits(&obs_b), "{name}: observations");
        assert_eq!(steps_a, steps_b, "{name}: steps");
        let (obs_c, _) = rollout(make(43).as_mut(), 9, 5);
        assert_ne!(
            obs_a[..4],
            obs_c[..4],
            "{name}: another seed, another start"
        );
    }
}

#[test]
fn successive_resets_draw_fresh_start_states_in_the_reset_box() {
    let mut env = CartPole::new(1);
    let mut obs = [0.0; 4];
    let mut firsts = Vec::new();
    for _ in 0..100 {
        env.reset(&mut obs);
        assert!(env.state().iter().all(|s| s.abs() < CartPole::RESET_BOUND));
        assert_eq!(obs, env.state().map(|s| s as f32));
        firsts.push(env.state()[0]);
    }
    firsts.dedup();
    assert_eq!(firsts.len(), 100);

    let mut env = Pendulum::new(1);
    let mut obs = [0.0; 3];
    for _ in 0..100 {
        env.reset(&mut obs);
        let [th, thdot] = env.state();
        assert!((-Pendulum::RESET_THETA..Pendulum::RESET_THETA).contains(&th));
        assert!((-Pendulum::RESET_THETA_DOT..Pendulum::RESET_THETA_DOT).contains(&thdot));
        assert_eq!(obs, [th.cos() as f32, th.sin() as f32, thdot as f32]);
    }
}

/// A linear state-feedback push that keeps the pole up and the cart near
/// the centre for well over 500 steps.
fn balance(obs: &[f32]) -> f32 {
    let [x, x_dot, theta, theta_dot] = [obs[0], obs[1], obs[2], obs[3]];
    if 0.1 * x + 0.5 * x_dot + 10.0 * theta + 2.0 * theta_dot > 0.0 {
        1.0
    } else {
        0.0
    }
}

#[test]
fn cartpole_is_truncated_at_500_steps() {
    let mut env = CartPole::new(3);
    let mut obs = [0.0; 4];
    for _ in 0..3 {
        env.reset(&mut obs);
        let mut total = 0.0;
        for t in 1..=CartPole::MAX_EPISODE_STEPS {
            let step = env.step_one(&[balance(&obs)], &mut obs);
            total += step.reward;
            assert!(
                !step.terminated,
                "the balancing push fails at step {t}: {obs:?}"
            );
            assert_eq!(step.truncated, t == 500, "step {t}");
            assert_eq!(env.elapsed_steps(), t);
        }
        assert_eq!(total, 500.0);
    }
    // Stepping on past the limit stays truncated, as Gymnasium's TimeLimit does.
    assert!(env.step_one(&[balance(&obs)], &mut obs).truncated);
    // set_state starts a new episode: the time limit starts over.
    env.set_state(&[0.0; 4]).unwrap();
    assert_eq!(env.elapsed_steps(), 0);
    assert!(!env.step_one(&[1.0], &mut obs).truncated);
}

#[test]
fn pendulum_is_truncated_at_200_steps_and_never_terminates() {
    let mut env = Pendulum::new(4);
    let mut obs = [0.0; 3];
    env.reset(&mut obs);
    for t in 1..=250u32 {
        let step = env.step_one(&[0.7], &mut obs);
        assert!(!step.terminated);
        assert_eq!(step.truncated, t >= 200, "step {t}");
        assert!(step.reward <= 0.0);
    }
    env.reset(&mut obs);
    assert_eq!(env.elapsed_steps(), 0);
    assert!(!env.step_one(&[0.0], &mut obs).truncated);
}

/// Steps once from `state` with `action` and returns the step and the next state.
fn cartpole_from(state: [f64; 4], action: f32) -> (Step, [f64; 4]) {
    let mut env = CartPole::new(0);
    env.set_state(&state).unwrap();
    let step = env.step_one(&[action], &mut [0.0; 4]);
    (step, env.state())
}

#[test]
fn cartpole_terminates_past_the_bounds_only() {
    let th = CartPole::THETA_THRESHOLD;
    // The bounds are strict: sitting exactly on them is not terminal.
    for edge in [
        [2.4, 0.0, 0.0, 0.0],
        [-2.4, 0.0, 0.0, 0.0],
        [0.0, 0.0, th, 0.0],
        [0.0, 0.0, -th, 0.0],
    ] {
        let (step, next) = cartpole_from(edge, 1.0);
        assert_eq!(
            (next[0], next[2]),
            (edge[0], edge[2]),
            "positions move with the old velocities"
        );
        assert!(!step.terminated, "{edge:?}");
    }
    // Crossing any of the four bounds terminates, with the reward of 1.
    for (start, action) in [
        ([2.39, 1.0, 0.0, 0.0], 1.0),
        ([-2.39, -1.0, 0.0, 0.0], 0.0),
        ([0.0, 0.0, th - 0.01, 1.0], 1.0),
        ([0.0, 0.0, -th + 0.01, -1.0], 0.0),
    ] {
        let (step, _) = cartpole_from(start, action);
        assert!(step.terminated && !step.truncated, "{start:?}");
        assert_eq!(step.reward, 1.0, "the terminating step is rewarded");
    }
}

#[test]
fn cartpole_rewards_zero_after_termination_like_gymnasium() {
    let mut env = CartPole::new(0);
    let mut obs = [0.0; 4];
    env.set_state(&[0.0, 0.0, 0.2, 2.0]).unwrap();
    let first = env.step_one(&[1.0], &mut obs);
    assert!(first.terminated && first.reward == 1.0);
    let after = env.step_one(&[1.0], &mut obs);
    assert!(after.terminated && after.reward == 0.0);
    // A new episode rewards its terminating step again.
    env.set_state(&[0.0, 0.0, 0.2, 2.0]).unwrap();
    assert_eq!(env.step_one(&[1.0], &mut obs), first);
}

#[test]
fn cartpole_push_direction_follows_the_action_index() {
    let (_, right) = cartpole_from([0.0; 4], 1.0);
    let (_, left) = cartpole_from([0.0; 4], 0.0);
    assert!(
        right[1] > 0.0 && left[1] < 0.0,
        "cart velocity: {right:?} {left:?}"
    );
    assert!(
        right[3] < 0.0 && left[3] > 0.0,
        "the pole tips the other way"
    );
    assert_eq!(right[1], -left[1]);
}

/// Steps once from `state` with `action` and returns the step and the next state.
fn pendulum_from(state: [f64; 2], action: f32) -> (Step, [f64; 2]) {
    let mut env = Pendulum::new(0);
    env.set_state(&state).unwrap();
    let step = env.step_one(&[action], &mut [0.0; 3]);
    (step, env.state())
}

#[test]
fn pendulum_clips_the_torque_to_the_action_box() {
    let space = Pendulum::new(0).action_space();
    assert_eq!(
        space,
        ActionSpace::Box {
            low: vec![-2.0],
            high: vec![2.0]
        }
    );
    assert_eq!(space.dim(), 1);
    let s = [0.3, -0.4];
    for (raw, clipped) in [
        (5.0, 2.0),
        (2.0001, 2.0),
        (-7.5, -2.0),
        (f32::MAX, 2.0),
        (f32::MIN, -2.0),
    ] {
        assert_eq!(
            pendulum_from(s, raw),
            pendulum_from(s, clipped),
            "{raw} acts as {clipped}"
        );
    }
    assert_ne!(
        pendulum_from(s, 1.5),
        pendulum_from(s, 2.0),
        "in-range torques are not clipped"
    );
}

#[test]
fn pendulum_cost_and_speed_clip_follow_gymnasium() {
    // Upright at rest, no torque: no cost, and upright is an equilibrium.
    let (step, next) = pendulum_from([0.0, 0.0], 0.0);
    assert_eq!((step.reward, next), (0.0, [0.0, 0.0]));
    // Hanging down at rest: the cost is π² (angle_normalize(π) = −π).
    let (step, _) = pendulum_from([std::f64::consts::PI, 0.0], 0.0);
    assert_eq!(step.reward, -(std::f64::consts::PI.powi(2)) as f32);
    // The cost is of the state before the step: 0.1 θ̇² + 0.001 u².
    let (step, next) = pendulum_from([0.0, 2.0], 1.0);
    assert!(
        (step.reward - -(0.4 + 0.001) as f32).abs() < 1e-7,
        "{}",
        step.reward
    );
    // New speed first, then the angle advances with it.
    assert_eq!(next[1], 2.0 + 3.0 * 0.05);
    assert_eq!(next[0], next[1] * 0.05);
    // The speed is clipped to ±8 before the angle update.
    let (_, next) = pendulum_from([1.0, 7.9], 2.0);
    assert_eq!(next, [1.0 + 8.0 * 0.05, 8.0]);
    let (_, next) = pendulum_from([-1.0, -7.9], -2.0);
    assert_eq!(next, [-1.0 - 8.0 * 0.05, -8.0]);
}

#[test]
fn set_state_rejects_bad_states() {
    let mut env = CartPole::new(0);
    let e = env.set_state(&[0.0; 3]).unwrap_err();
    assert_eq!(
        e,
        StateError::Length {
            env: "CartPole",
            expected: 4,
            got: 3
        }
    );
    let e = env.set_state(&[0.0, 0.0, f64::NAN, 0.0]).unwrap_err();
    assert!(
        matches!(
            e,
            StateError::NotFinite {
                index: 2,
                name: "theta",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("theta"), "{e}");
    let mut env = Pendulum::new(0);
    assert!(matches!(
        env.set_state(&[0.0, f64::INFINITY]),
        Err(StateError::NotFinite { index: 1, .. })
    ));
    assert!(matches!(
        env.set_state(&[]),
        Err(StateError::Length {
            expected: 2,
            got: 0,
            ..
        })
    ));
}

#[test]
#[should_panic(expected = "before reset")]
fn stepping_before_reset_panics() {
    CartPole::new(0).step_one(&[1.0], &mut [0.0; 4]);
}

#[test]
#[should_panic(expected = "not a valid index of Discrete(2)")]
fn cartpole_rejects_an_invalid_index() {
    let mut env = CartPole::new(0);
    env.reset(&mut [0.0; 4]);
    env.step_one(&[2.0], &mut [0.0; 4]);
}

#[test]
#[should_panic(expected = "not finite (NaN in the policy output?)")]
fn pendulum_rejects_a_nan_action() {
    let mut env = Pendulum::new(0);
    env.reset(&mut [0.0; 3]);
    env.step_one(&[f32::NAN], &mut [0.0; 3]);
}

#[test]
#[should_panic(expected = "the observation slice has 3 elements, expected 4")]
fn a_wrong_observation_length_panics() {
    CartPole::new(0).reset(&mut [0.0; 3]);
}
