#!/usr/bin/env python3
"""Benchmark: end-to-end training samples/s with 1 and 2 actor processes on
this machine, and the scale-out efficiency between them.

For each actor count N (default 1 and 2) it starts the all-in-one trainer
(`striker train cartpole --actors N --run-dir RUN_DIR --json` by default: a
learner with N supervised actor processes on iceoryx2, the same total
number of environments split between them; `--steps` and
`learner.target_return` set out of reach so that only time stops it), lets
it run for `--seconds`, stops it like Ctrl-C does (SIGINT to its process group: the
learner drains and writes its report), and reads the learner's report (the
JSON on stdout, else `RUN_DIR/report.json`: a `LearnerReport` with
`curve`, `env_steps`, `wall_s`).

samples/s is the steady state: the updates after the first
`--skip-updates` (start-up: processes starting, first snapshots), as
Σ samples / Σ update intervals, where each update's interval is
`samples / log.steps_per_s` (the learner's own clock between updates). The
whole-run figure `env_steps / wall_s` is printed next to it.

    scale-out efficiency = samples/s(N=2) / (2 × samples/s(N=1))

1.0 is perfect scaling; on a 2-core machine the learner and two actors
share the cores, so expect less. This asserts nothing: it measures and
prints (`--json` for all figures).

    cargo build --release --features mujoco
    python3 bench/e2e_scaleout.py                       # 1 and 2 actors, 60 s each
    python3 bench/e2e_scaleout.py --seconds 120 --actors 1 2 4
    python3 bench/e2e_scaleout.py --cmd '{striker} train pendulum --actors {actors} --run-dir {run_dir} --json'

`--cmd` is the command template ({striker}, {actors}, {run_dir} are
replaced; split like a shell line); `--set KEY=VALUE` is passed on as
`--set KEY=VALUE` to every run.
"""

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_CMD = (
    "{striker} train cartpole --actors {actors} --run-dir {run_dir} --json"
    " --steps 1000000000000 --set learner.target_return=1e9"
)


def steady_rate(report, skip):
    """(samples/s over the updates after the first `skip`, updates used)."""
    curve = report.get("curve") or []
    samples = seconds = 0.0
    used = 0
    for u in curve[skip:]:
        n = float(u.get("samples", 0))
        rate = float((u.get("log") or {}).get("steps_per_s", 0.0))
        if n > 0 and rate > 0:
            samples += n
            seconds += n / rate
            used += 1
    return (samples / seconds if seconds > 0 else None), used


def whole_run_rate(report):
    steps, wall = report.get("env_steps"), report.get("wall_s")
    return steps / wall if steps and wall else None


def read_report(stdout, run_dir):
    """The learner's JSON report: stdout's JSON document, else report.json."""
    text = stdout.strip()
    if text.startswith("{"):
        try:
            return json.loads(text)
        except json.JSONDecodeError:
            pass
    path = Path(run_dir) / "report.json"
    if path.exists():
        return json.loads(path.read_text())
    return None


def run_once(args, actors, run_dir):
    line = args.cmd.format(striker=args.striker, actors=actors, run_dir=run_dir)
    cmd = shlex.split(line)
    for kv in args.set or []:
        cmd += ["--set", kv]
    print(f"[N={actors}] {' '.join(cmd)}", file=sys.stderr)
    load = load_average()
    start = time.monotonic()
    # Own process group: SIGINT reaches the trainer like a terminal's Ctrl-C.
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        out, err = proc.communicate(timeout=args.seconds)
        stopped_by_us = False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        stopped_by_us = True
        try:
            out, err = proc.communicate(timeout=args.grace)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
            raise SystemExit(
                f"N={actors}: trainer did not stop within {args.grace} s of SIGINT; "
                f"stderr tail:\n{err[-2000:]}"
            )
    wall = time.monotonic() - start
    report = read_report(out, run_dir)
    if report is None:
        raise SystemExit(
            f"N={actors}: no report (exit {proc.returncode}); stderr tail:\n{err[-2000:]}"
        )
    steady, used = steady_rate(report, args.skip_updates)
    return {
        "actors": actors,
        "load_average_at_start": load,
        "command": cmd,
        "exit_status": proc.returncode,
        "stopped_by_sigint": stopped_by_us,
        "wall_s": wall,
        "updates": len(report.get("curve") or []),
        "updates_used": used,
        "samples_per_s": steady,
        "whole_run_samples_per_s": whole_run_rate(report),
        "learner_stop": report.get("stop_reason", report.get("stop")),
        "actor_restarts": (report.get("supervisor") or {}).get("restarts"),
        "samples_per_update": (report.get("curve") or [{}])[-1].get("samples"),
        "mean_return": report.get("mean_return"),
    }


def load_average():
    try:
        return [float(v) for v in Path("/proc/loadavg").read_text().split()[:3]]
    except OSError:
        return None


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--striker", default="target/release/striker")
    p.add_argument("--cmd", default=DEFAULT_CMD, help="command template (see above)")
    p.add_argument("--actors", type=int, nargs="+", default=[1, 2])
    p.add_argument("--seconds", type=float, default=60.0, help="run time per actor count")
    p.add_argument("--grace", type=float, default=60.0, help="wait after SIGINT")
    p.add_argument("--skip-updates", type=int, default=3, help="start-up updates left out")
    p.add_argument("--set", action="append", help="KEY=VALUE passed as --set to each run")
    p.add_argument("--keep", action="store_true", help="keep the run folders")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()

    load = load_average()
    root = Path(tempfile.mkdtemp(prefix="striker-e2e-"))
    runs = []
    for n in args.actors:
        runs.append(run_once(args, n, root / f"actors-{n}"))
    by_n = {r["actors"]: r for r in runs}
    eff = None
    if 1 in by_n and 2 in by_n and by_n[1]["samples_per_s"] and by_n[2]["samples_per_s"]:
        eff = by_n[2]["samples_per_s"] / (2 * by_n[1]["samples_per_s"])
    result = {
        "cpus": os.cpu_count(),
        "load_average_at_start": load,
        "seconds_per_run": args.seconds,
        "skip_updates": args.skip_updates,
        "runs": runs,
        "scaleout_efficiency_1_to_2": eff,
        "run_folders": str(root) if args.keep else None,
    }
    if not args.keep:
        subprocess.run(["rm", "-rf", str(root)], check=False)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"end-to-end samples/s, {os.cpu_count()} cpus, load at start {load}")
    print(f"{'actors':>6} {'samples/s':>12} {'whole run':>12} {'updates':>9} {'mean return':>12} {'load':>5}")
    for r in runs:
        fmt = lambda v: f"{v:12.0f}" if v else f"{'-':>12}"
        ret = r["mean_return"]
        print(
            f"{r['actors']:>6} {fmt(r['samples_per_s'])} {fmt(r['whole_run_samples_per_s'])} "
            f"{r['updates_used']:>4}/{r['updates']:<4} {ret if ret is not None else '-':>12}"
            f" {(r['load_average_at_start'] or ['-'])[0]:>5}"
        )
    if eff is not None:
        print(f"scale-out efficiency (2 actors vs 2 × 1 actor): {eff:.2f}")


if __name__ == "__main__":
    main()
