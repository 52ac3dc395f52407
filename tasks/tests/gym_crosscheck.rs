//! Cross-check of the classic-control environments against Gymnasium.
//!
//! `tests/python/gym_trace.py` steps Gymnasium's own CartPole-v1 and
//! Pendulum-v1 for 1,000 steps from start states and actions it draws with
//! a fixed seed, and prints every next state (`f64`, full precision),
//! reward and terminated flag. Here the Rust environments take the same
//! start states (`set_state`) and actions, and every next state must agree
//! within 1e-6 (absolute), terminated flags exactly, rewards exactly for
//! CartPole and to `f32` precision for Pendulum (our reward is `f32`,
//! Gymnasium's `f64`).
//!
//! CartPole: when a step terminates, both sides start the next step from
//! the next given start state. Pendulum: one start state, 1,000 steps
//! straight through the 200-step limit (Gymnasium's `env.unwrapped`; the
//! Rust env reports `truncated` from step 200 on and keeps stepping).
//!
//! The traces carry floats in their shortest round-trip form and are parsed
//! with serde_json's `float_roundtrip`, so both sides see the same `f64`s;
//! with Gymnasium 1.4 / NumPy 2.4 the states agree bit for bit. Pendulum
//! amplifies any difference (computing its `f32` torque term in `f64`
//! already breaks the 1e-6 bound within 1,000 steps), which is why the
//! test requires NumPy 2, whose promotion rules the Rust env follows.
//!
//! CI installs gymnasium with pip; locally, `STRIKER_SKIP_PYTHON=1` skips
//! this test.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;
use striker_tasks::{CartPole, Env, Pendulum};

const STEPS: usize = 1000;
const STATE_TOL: f64 = 1e-6;
const SEEDS: [u64; 2] = [0, 1];

#[derive(Debug, Deserialize)]
struct Trace {
    gymnasium: String,
    numpy: String,
    cartpole: EnvTrace,
    pendulum: EnvTrace,
}

#[derive(Debug, Deserialize)]
struct EnvTrace {
    starts: Vec<Vec<f64>>,
    actions: Vec<f64>,
    states: Vec<Vec<f64>>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
}

impl EnvTrace {
    fn check_lengths(&self, name: &str) {
        assert_eq!(self.actions.len(), STEPS, "{name}: actions");
        assert_eq!(self.states.len(), STEPS, "{name}: states");
        assert_eq!(self.rewards.len(), STEPS, "{name}: rewards");
        assert_eq!(self.terminated.len(), STEPS, "{name}: terminated");
        assert!(!self.starts.is_empty(), "{name}: no start state");
    }
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/gym_trace.py")
}

fn gym_trace(seed: u64) -> Trace {
    let out = Command::new("python3")
        .arg(script())
        .args(["--steps", &STEPS.to_string(), "--seed", &seed.to_string()])
        .output()
        .expect("run python3");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "gym_trace.py failed:\n{stderr}");
    serde_json::from_slice(&out.stdout).expect("gym_trace.py output is the documented JSON")
}

/// Largest `|a - b|` over two states; panics naming the step beyond `STATE_TOL`.
fn state_diff(env: &str, step: usize, rust: &[f64], gym: &[f64]) -> f64 {
    assert_eq!(rust.len(), gym.len(), "{env} step {step}: state length");
    let d = rust
        .iter()
        .zip(gym)
        .map(|(r, g)| (r - g).abs())
        .fold(0.0, f64::max);
    assert!(
        d <= STATE_TOL,
        "{env} step {step}: state {rust:?} differs from Gymnasium's {gym:?} by {d:e}"
    );
    d
}

/// Max abs state difference over the CartPole trace.
fn crosscheck_cartpole(t: &EnvTrace) -> f64 {
    t.check_lengths("CartPole");
    let mut env = CartPole::new(0);
    let mut obs = [0.0f32; 4];
    let mut starts = t.starts.iter();
    env.set_state(starts.next().unwrap()).expect("start state");
    let mut max_diff = 0.0f64;
    for i in 0..STEPS {
        let step = env.step_one(&[t.actions[i] as f32], &mut obs);
        max_diff = max_diff.max(state_diff("CartPole", i, &env.state(), &t.states[i]));
        assert_eq!(
            step.reward as f64, t.rewards[i],
            "CartPole step {i}: reward"
        );
        assert_eq!(
            step.terminated, t.terminated[i],
            "CartPole step {i}: terminated"
        );
        assert_eq!(
            step.truncated,
            env.elapsed_steps() >= CartPole::MAX_EPISODE_STEPS,
            "CartPole step {i}: truncated"
        );
        if step.terminated && i + 1 < STEPS {
            let s = starts.next().expect("a start state after each termination");
            env.set_state(s).expect("start state");
        }
    }
    assert!(starts.next().is_none(), "CartPole: unused start states");
    assert!(
        t.terminated.iter().filter(|&&x| x).count() >= 10,
        "CartPole: the trace should cover many terminations"
    );
    max_diff
}

/// Max abs state difference over the Pendulum trace.
fn crosscheck_pendulum(t: &EnvTrace) -> f64 {
    t.check_lengths("Pendulum");
    assert_eq!(t.starts.len(), 1, "Pendulum: one start state");
    let mut env = Pendulum::new(0);
    let mut obs = [0.0f32; 3];
    env.set_state(&t.starts[0]).expect("start state");
    let mut max_diff = 0.0f64;
    for i in 0..STEPS {
        let step = env.step_one(&[t.actions[i] as f32], &mut obs);
        max_diff = max_diff.max(state_diff("Pendulum", i, &env.state(), &t.states[i]));
        let gym_reward = t.rewards[i] as f32;
        assert!(
            (step.reward - gym_reward).abs() <= 1e-6 * gym_reward.abs().max(1.0),
            "Pendulum step {i}: reward {} vs Gymnasium's {}",
            step.reward,
            t.rewards[i]
        );
        assert!(
            !t.terminated[i] && !step.terminated,
            "Pendulum step {i}: terminated"
        );
        assert_eq!(step.truncated, i + 1 >= 200, "Pendulum step {i}: truncated");
    }
    let clipped = t
        .states
        .iter()
        .filter(|s| s[1].abs() == Pendulum::MAX_SPEED)
        .count();
    assert!(
        clipped > 0,
        "Pendulum: the trace should reach the speed clip"
    );
    max_diff
}

#[test]
fn classic_control_matches_gymnasium() {
    if std::env::var("STRIKER_SKIP_PYTHON").as_deref() == Ok("1") {
        eprintln!("STRIKER_SKIP_PYTHON=1: skipping the Gymnasium cross-check");
        return;
    }
    let probe = Command::new("python3")
        .args(["-c", "import gymnasium"])
        .output();
    match probe {
        Ok(out) if out.status.success() => {}
        other => panic!(
            "python3 with the `gymnasium` package is needed for this test: run \
             `pip install gymnasium` (or set STRIKER_SKIP_PYTHON=1 to skip). \
             Probe result: {other:?}"
        ),
    }
    for seed in SEEDS {
        let trace = gym_trace(seed);
        let numpy_major: u32 = trace
            .numpy
            .split('.')
            .next()
            .and_then(|m| m.parse().ok())
            .unwrap_or(0);
        assert!(
            numpy_major >= 2,
            "numpy {} found: Gymnasium's Pendulum computes `3 u` and `0.001 u²` in f32 only under \
             NumPy 2 (the Rust env follows NumPy 2): run `pip install 'numpy>=2'`",
            trace.numpy
        );
        let cartpole = crosscheck_cartpole(&trace.cartpole);
        let pendulum = crosscheck_pendulum(&trace.pendulum);
        println!(
            "gymnasium {} (numpy {}), seed {seed}: max |state - gym| over {STEPS} steps: \
             CartPole {cartpole:e}, Pendulum {pendulum:e}",
            trace.gymnasium, trace.numpy
        );
    }
}
