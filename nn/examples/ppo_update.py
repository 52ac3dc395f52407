"""PyTorch twin of examples/ppo_update.rs: the same PPO update on the CPU.

Actor [512, 256, 128] ELU + Gaussian head and a critic of the same shape,
obs 220, 29 actions, 24k samples in minibatches of 6k: forward, clipped
surrogate + value loss, backward, clip_grad_norm_(1.0), Adam.

    python3 nn/examples/ppo_update.py [epochs] [threads]
"""
import sys
import time

import torch
from torch import nn

OBS, ACT, SAMPLES, MINIBATCH, HIDDEN = 220, 29, 24_000, 6_000, [512, 256, 128]


def mlp(out):
    layers, d = [], OBS
    for h in HIDDEN:
        layers += [nn.Linear(d, h), nn.ELU()]
        d = h
    return nn.Sequential(*layers, nn.Linear(d, out))


def main():
    epochs = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    threads = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    actor, critic = mlp(ACT), mlp(1)
    log_std = nn.Parameter(torch.zeros(ACT))
    params = [*actor.parameters(), log_std, *critic.parameters()]
    opt = torch.optim.Adam(params, lr=1e-3)
    obs = torch.rand(SAMPLES, OBS) * 2 - 1
    actions = torch.rand(SAMPLES, ACT) * 2 - 1
    old_logp = -30 + torch.rand(SAMPLES) * 2 - 1
    adv = torch.rand(SAMPLES) * 2 - 1
    returns = torch.rand(SAMPLES) * 2 - 1

    def epoch():
        for s in range(0, SAMPLES, MINIBATCH):
            o, a = obs[s:s + MINIBATCH], actions[s:s + MINIBATCH]
            dist = torch.distributions.Normal(actor(o), log_std.exp())
            logp = dist.log_prob(a).sum(-1)
            ratio = torch.exp(logp - old_logp[s:s + MINIBATCH])
            A = adv[s:s + MINIBATCH]
            surr = -torch.min(ratio * A, ratio.clamp(0.8, 1.2) * A).mean()
            v = critic(o).squeeze(-1)
            loss = surr + ((v - returns[s:s + MINIBATCH]) ** 2).mean() - 0.01 * dist.entropy().sum(-1).mean()
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(params, 1.0)
            opt.step()

    epoch()  # warm-up
    t = time.perf_counter()
    for _ in range(epochs):
        epoch()
    rate = epochs * SAMPLES / (time.perf_counter() - t)
    print(f"torch {torch.__version__}, {threads} threads: {rate:.0f} samples/s (forward + backward + Adam, actor and critic)")


if __name__ == "__main__":
    main()
