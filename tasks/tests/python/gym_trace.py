#!/usr/bin/env python3
"""Trace Gymnasium's CartPole-v1 and Pendulum-v1 for the Rust cross-check.

Usage: gym_trace.py [--steps N] [--seed S]

Draws start states and actions from NumPy's default_rng(S), steps
Gymnasium's own environment classes (`env.unwrapped`, so the TimeLimit
wrapper does not stop the run) for N steps each, and prints one JSON object
on stdout:

  {"gymnasium": VERSION, "numpy": VERSION,
   "cartpole": {"starts": [[x, x_dot, theta, theta_dot], ...],
                "actions": [0 | 1, ...],
                "states": [[...4 float64...], ...],  # state after each step
                "rewards": [...], "terminated": [...]},
   "pendulum": {"starts": [[theta, theta_dot]], "actions": [u, ...],
                "states": [[...2 float64...], ...], "rewards": [...],
                "terminated": [...]}}

CartPole: the run starts from starts[0]; whenever a step terminates, the
next step starts from the next start state (set on `env.unwrapped.state`,
with `steps_beyond_terminated` cleared, which is what `reset` does), so every
step is a step of a live episode. Pendulum: one start state, N steps straight
through the 200-step limit (Pendulum never terminates).

Pendulum actions are float32 (the action space's dtype), uniform in
[-3, 3) so that clipping to [-2, 2] is exercised; in the second half of the
run 2.5 * sign(theta_dot) is added, which spins the pendulum up into the
speed clip at 8 rad/s. They are written as the
float64 value of the float32, which round-trips exactly. Floats are printed
with Python's repr (shortest round-trip form): full float64 precision.
Exits 2 when gymnasium is missing (`pip install gymnasium`).
"""

import argparse
import json
import sys

try:
    import gymnasium as gym
    import numpy as np
except ImportError as e:
    print(f"gym_trace: {e}: pip install gymnasium", file=sys.stderr)
    sys.exit(2)


def cartpole_start(rng):
    """A start state well inside the termination bounds, wider than reset's."""
    return [
        float(rng.uniform(-1.0, 1.0)),
        float(rng.uniform(-0.5, 0.5)),
        float(rng.uniform(-0.15, 0.15)),
        float(rng.uniform(-0.5, 0.5)),
    ]


def trace_cartpole(steps, rng):
    env = gym.make("CartPole-v1").unwrapped
    env.reset(seed=0)
    actions = [int(a) for a in rng.integers(0, 2, size=steps)]
    starts, states, rewards, terminated = [], [], [], []

    def start():
        s = cartpole_start(rng)
        starts.append(s)
        env.state = np.array(s, dtype=np.float64)
        env.steps_beyond_terminated = None

    start()
    for a in actions:
        _, r, term, trunc, _ = env.step(a)
        assert not trunc, "unwrapped CartPole never truncates"
        states.append([float(v) for v in env.state])
        rewards.append(float(r))
        terminated.append(bool(term))
        if term:
            start()
    if terminated[-1]:
        starts.pop()  # drawn after the last step, never used
    return {
        "starts": starts,
        "actions": actions,
        "states": states,
        "rewards": rewards,
        "terminated": terminated,
    }


def trace_pendulum(steps, rng):
    env = gym.make("Pendulum-v1").unwrapped
    env.reset(seed=0)
    s = [float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(-1.0, 1.0))]
    env.state = np.array(s, dtype=np.float64)
    noise = rng.uniform(-3.0, 3.0, size=steps)
    actions, states, rewards, terminated = [], [], [], []
    for i in range(steps):
        u = noise[i]
        if i >= steps // 2:  # pump energy along the spin: exercise the speed clip
            u += 2.5 * np.sign(env.state[1])
        a = np.float32(u)
        actions.append(float(a))
        _, r, term, trunc, _ = env.step(np.array([a], dtype=np.float32))
        assert not trunc, "unwrapped Pendulum never truncates"
        states.append([float(v) for v in env.state])
        rewards.append(float(r))
        terminated.append(bool(term))
    return {
        "starts": [s],
        "actions": actions,
        "states": states,
        "rewards": rewards,
        "terminated": terminated,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    out = {
        "gymnasium": gym.__version__,
        "numpy": np.__version__,
        "cartpole": trace_cartpole(args.steps, rng),
        "pendulum": trace_pendulum(args.steps, rng),
    }
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    main()
