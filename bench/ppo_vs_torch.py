#!/usr/bin/env python3
"""Benchmark: Striker's PPO update against a PyTorch CPU twin, in one run.

Times samples/s of the PPO update (epochs x minibatches of forward, losses,
backward, global gradient clip and Adam on actor and critic) on:
1. `striker bench ppo --json`: the learner's real `ppo_update`
   (striker-learner on striker-nn/faer);
2. the same update in PyTorch on the CPU (below), rsl_rl's `PPO.update`
   reduced to what ours does;
and prints both, best and median over `--repeats`, and the ratio ours/torch.
It is a benchmark, not a test: it asserts no speed.

The twin matches ours (learner/src/ppo/{bench,update,policy}.rs):
- Shapes: obs -> hidden (ELU) -> act for the actor (Gaussian, state-
  independent log-std, init std 1), obs -> hidden (ELU) -> 1 for the critic;
  orthogonal init (gain sqrt 2, actor output 0.01, critic output 1), zero
  biases.
- Data: obs ~ N(0, 1) folded into a running normaliser ((x - mean) /
  (sqrt(var) + 1e-2), applied per minibatch at use, as ours does); actions
  sampled from the policy on those observations, with their log-probs,
  means and values recorded; advantages ~ N(0, 1); returns = values + adv.
- Update: per epoch a fresh permutation cut into `minibatches` minibatches;
  per minibatch: forward of both nets, KL(old || new) and the adaptive
  learning rate (rsl_rl's schedule, desired KL 0.01, under inference_mode),
  clipped surrogate (eps 0.2), clipped value loss (coefficient 1), entropy
  bonus (0.005), backward, `clip_grad_norm_` (1.0) over both nets, one
  `torch.optim.Adam` (lr 1e-3, PyTorch defaults otherwise) over both, and
  the logged means (`.item()`), as rsl_rl does.
- Distribution argument validation off (rsl_rl turns it off too).
- Threads: `torch.set_num_threads(N)` and `RAYON_NUM_THREADS=N` for ours
  (N = `--threads`, default 2, this machine's cores).
- Timing: wall time of `--iterations` updates after one warm-up update,
  `--repeats` times, ours and torch interleaved so that a disturbance hits
  both; best and median samples/s. samples/s = batch * epochs * updates /
  wall.

    cargo build --release
    python3 bench/ppo_vs_torch.py [--batch 24576 --obs 207 ...] [--json]
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time

import torch
from torch import nn

CLIP, VALUE_COEF, ENTROPY_COEF, LR, DESIRED_KL, MAX_GRAD_NORM = 0.2, 1.0, 0.005, 1e-3, 0.01, 1.0
NORM_EPS = 1e-2


def mlp(d, hidden, out, out_gain):
    layers = []
    for h in hidden:
        layers += [nn.Linear(d, h), nn.ELU()]
        d = h
    layers.append(nn.Linear(d, out))
    for i, layer in enumerate(m for m in layers if isinstance(m, nn.Linear)):
        last = i == len(hidden)
        nn.init.orthogonal_(layer.weight, gain=out_gain if last else math.sqrt(2))
        nn.init.zeros_(layer.bias)
    return nn.Sequential(*layers)


class TorchPpo:
    """The twin: networks, optimiser and one synthetic rollout."""

    def __init__(self, a):
        torch.manual_seed(a.seed)
        torch.distributions.Normal.set_default_validate_args(False)
        self.a = a
        self.actor = mlp(a.obs, a.hidden, a.act, 0.01)
        self.critic = mlp(a.obs, a.hidden, 1, 1.0)
        self.log_std = nn.Parameter(torch.zeros(a.act))  # ln(init std 1)
        self.params = [*self.actor.parameters(), self.log_std, *self.critic.parameters()]
        self.opt = torch.optim.Adam(self.params, lr=LR)
        self.lr = LR
        # Collection: normaliser statistics, then the policy on the batch.
        self.obs = torch.randn(a.batch, a.obs)
        self.norm_mean = self.obs.mean(0)
        self.norm_den = self.obs.var(0, unbiased=False).sqrt() + NORM_EPS
        with torch.no_grad():
            o = self.normalize(self.obs)
            mu = self.actor(o)
            dist = torch.distributions.Normal(mu, self.log_std.exp())
            self.actions = dist.sample()
            self.old_logp = dist.log_prob(self.actions).sum(-1)
            self.old_mu = mu
            self.old_sigma = self.log_std.exp().expand_as(mu).clone()
            self.old_v = self.critic(o).squeeze(-1)
        self.adv = torch.randn(a.batch)
        self.ret = self.old_v + self.adv

    def normalize(self, x):
        return (x - self.norm_mean) / self.norm_den

    def update(self):
        a = self.a
        mb = a.batch // a.minibatches
        sums = [0.0, 0.0, 0.0]
        for _ in range(a.epochs):
            perm = torch.randperm(a.batch)
            for k in range(a.minibatches):
                idx = perm[k * mb:(k + 1) * mb]
                o = self.normalize(self.obs[idx])
                act, adv, ret, old_v = self.actions[idx], self.adv[idx], self.ret[idx], self.old_v[idx]
                mu = self.actor(o)
                sigma = self.log_std.exp().expand_as(mu)
                dist = torch.distributions.Normal(mu, sigma)
                logp = dist.log_prob(act).sum(-1)
                entropy = dist.entropy().sum(-1)
                v = self.critic(o).squeeze(-1)
                # Adaptive learning rate from KL(old || new), rsl_rl's schedule.
                with torch.inference_mode():
                    old_mu, old_sigma = self.old_mu[idx], self.old_sigma[idx]
                    kl = torch.sum(
                        torch.log(sigma / old_sigma + 1e-5)
                        + (old_sigma.square() + (old_mu - mu).square()) / (2.0 * sigma.square())
                        - 0.5,
                        dim=-1,
                    ).mean().item()
                    if kl > DESIRED_KL * 2.0:
                        self.lr = max(1e-5, self.lr / 1.5)
                    elif 0.0 < kl < DESIRED_KL / 2.0:
                        self.lr = min(1e-2, self.lr * 1.5)
                    for g in self.opt.param_groups:
                        g["lr"] = self.lr
                ratio = torch.exp(logp - self.old_logp[idx])
                surrogate = torch.max(-adv * ratio, -adv * ratio.clamp(1.0 - CLIP, 1.0 + CLIP)).mean()
                v_clipped = old_v + (v - old_v).clamp(-CLIP, CLIP)
                value_loss = torch.max((v - ret).square(), (v_clipped - ret).square()).mean()
                loss = surrogate + VALUE_COEF * value_loss - ENTROPY_COEF * entropy.mean()
                self.opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.params, MAX_GRAD_NORM)
                self.opt.step()
                for i, x in enumerate((surrogate, value_loss, entropy.mean())):
                    sums[i] += x.item()
        return sums

    def timed(self):
        t = time.perf_counter()
        for _ in range(self.a.iterations):
            self.update()
        wall = time.perf_counter() - t
        return self.a.batch * self.a.epochs * self.a.iterations / wall


def ours(a):
    cmd = [
        a.striker, "bench", "ppo", "--json", "--seed", str(a.seed),
        "--obs", str(a.obs), "--act", str(a.act), "--batch", str(a.batch),
        "--epochs", str(a.epochs), "--minibatches", str(a.minibatches),
        "--hidden", ",".join(map(str, a.hidden)), "--iterations", str(a.iterations),
    ]
    env = dict(os.environ, RAYON_NUM_THREADS=str(a.threads))
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
    report = json.loads(out.stdout)
    if report["threads"] != a.threads:
        sys.exit(f"striker ran on {report['threads']} threads, not {a.threads}")
    return report


def summary(rates):
    return {"best": max(rates), "median": statistics.median(rates), "all": rates}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--obs", type=int, default=207, help="observation width (Stage I tracker: 93 + 3 x 38)")
    p.add_argument("--act", type=int, default=29)
    p.add_argument("--batch", type=int, default=24576, help="samples per rollout")
    p.add_argument("--epochs", type=int, default=5)
    p.add_argument("--minibatches", type=int, default=4)
    p.add_argument("--hidden", type=lambda s: [int(x) for x in s.split(",")], default=[512, 256, 128])
    p.add_argument("--iterations", type=int, default=3, help="timed updates per repeat")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--striker", default="target/release/striker")
    p.add_argument("--json", action="store_true", help="print all figures as JSON")
    a = p.parse_args()
    if a.batch % a.minibatches:
        sys.exit("--minibatches must divide --batch")
    torch.set_num_threads(a.threads)

    load_before = os.getloadavg()
    twin = TorchPpo(a)
    twin.update()  # warm-up: allocator and kernels
    our_rates, torch_rates, reports = [], [], []
    for _ in range(a.repeats):
        r = ours(a)
        reports.append(r)
        our_rates.append(r["samples_per_s"])
        torch_rates.append(twin.timed())
    load_after = os.getloadavg()

    res = {
        "shape": {k: getattr(a, k) for k in ("obs", "act", "batch", "epochs", "minibatches", "hidden")},
        "minibatch": a.batch // a.minibatches,
        "threads": a.threads,
        "iterations": a.iterations,
        "repeats": a.repeats,
        "torch_version": torch.__version__,
        "loadavg_1min": {"before": load_before[0], "after": load_after[0]},
        "striker": summary(our_rates),
        "torch": summary(torch_rates),
        "ratio_best": max(our_rates) / max(torch_rates),
        "ratio_median": statistics.median(our_rates) / statistics.median(torch_rates),
        "striker_last_report": reports[-1],
    }
    if a.json:
        print(json.dumps(res, indent=2))
        return
    print(
        f"PPO update, obs {a.obs} -> {a.hidden} ELU -> act {a.act} / value, batch {a.batch} = "
        f"{a.minibatches} x {res['minibatch']}, {a.epochs} epochs, {a.threads} threads, "
        f"{a.iterations} updates x {a.repeats} repeats"
    )
    print(f"{'':24}{'best':>12}{'median':>12}  samples/s")
    for name, s in (("striker (faer)", res["striker"]), (f"torch {torch.__version__}", res["torch"])):
        print(f"{name:24}{s['best']:12.0f}{s['median']:12.0f}")
    print(f"ours / torch: {res['ratio_best']:.2f} (best), {res['ratio_median']:.2f} (median)")
    print(f"load average (1 min): {load_before[0]:.2f} before, {load_after[0]:.2f} after")


if __name__ == "__main__":
    main()
