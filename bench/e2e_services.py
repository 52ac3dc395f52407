#!/usr/bin/env python3
"""End-to-end samples/s of `striker learner` + N `striker actor` processes
over iceoryx2 on this host, for any service task (default: the G1 arena
tracker), and the scale-out efficiency rate(N=2) / (2 · rate(N=1)).

The learner's environment budget per update (`learner.ppo.num_envs`, 32 for
the tracker) is split evenly over the actors, each stepping its envs on one
thread. The rate is applied env steps per second between the first update
after `--warmup` seconds and the last one of the timed window, read from the
learner's `updates.jsonl`.

    python3 bench/e2e_services.py                      # tracker, N = 1 and 2
    python3 bench/e2e_services.py --task cartpole --seconds 30
    python3 bench/e2e_services.py --striker target/debug/striker --json
"""
import argparse, json, os, signal, subprocess, sys, tempfile, time


def updates(path):
    try:
        with open(path) as f:
            return [json.loads(l) for l in f if l.strip()]
    except FileNotFoundError:
        return []


def run(args, n):
    run_dir = tempfile.mkdtemp(prefix=f"e2e-{args.task}-{n}-")
    prefix = f"e2e{os.getpid()}n{n}"
    learner = subprocess.Popen(
        [args.striker, "learner", "--iceoryx2", "--prefix", prefix, "--task", args.task,
         "--run-dir", run_dir, "--set", "learner.eval_episodes=0", "--json"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while not os.path.exists(os.path.join(run_dir, "status.json")):
        if time.time() > deadline or learner.poll() is not None:
            sys.exit(f"N={n}: the learner did not start (see {run_dir})")
        time.sleep(0.1)
    per_actor = args.num_envs // n
    actors = [subprocess.Popen(
        [args.striker, "actor", "--transport", "iceoryx2", "--prefix", prefix, "--task", args.task,
         "--envs", str(per_actor), "--id", str(i)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(n)]
    log = os.path.join(run_dir, "updates.jsonl")
    time.sleep(args.warmup)
    start = len(updates(log))
    t0 = time.time()
    time.sleep(args.seconds)
    done = updates(log)[start:]
    wall = time.time() - t0
    for p in actors + [learner]:
        p.send_signal(signal.SIGINT)
    for p in actors + [learner]:
        try:
            p.wait(timeout=60)
        except subprocess.TimeoutExpired:
            p.kill()
    samples = sum(u["samples"] for u in done)
    return {"actors": n, "envs_per_actor": per_actor, "updates": len(done),
            "samples": samples, "seconds": wall, "samples_per_s": samples / wall,
            "load_average": os.getloadavg()[0]}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--striker", default="target/release/striker")
    p.add_argument("--task", default="tracker")
    p.add_argument("--num-envs", type=int, default=32, help="learner.ppo.num_envs of the task")
    p.add_argument("--actors", type=int, nargs="+", default=[1, 2])
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--warmup", type=float, default=15.0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    rows = [run(args, n) for n in args.actors]
    by_n = {r["actors"]: r["samples_per_s"] for r in rows}
    eff = by_n[2] / (2 * by_n[1]) if 1 in by_n and 2 in by_n and by_n[1] > 0 else None
    if args.json:
        print(json.dumps({"task": args.task, "rows": rows, "efficiency_2": eff}, indent=2))
        return
    for r in rows:
        print(f"{args.task}: {r['actors']} actor(s) × {r['envs_per_actor']} envs: "
              f"{r['samples_per_s']:.0f} samples/s ({r['updates']} updates in {r['seconds']:.0f} s, load {r['load_average']:.1f})")
    if eff is not None:
        print(f"scale-out efficiency 2 vs 1: {eff:.2f}")


if __name__ == "__main__":
    main()
