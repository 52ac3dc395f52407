#!/usr/bin/env python3
"""The deployment runtime's cycle time: the policy's forward pass, one row
a call as the 50 Hz loop runs it, in our engine (the faer nets the runtime
rebuilds from the ONNX file), in tract (tract-onnx, in the same binary)
and in onnxruntime (Python, CPU), plus the runtime's whole cycle
(observation, policy, envelope) on the simulated G1.

    python3 bench/deploy_cycle.py [--bin target/release/striker] [--calls 5000]

For each committed model (models/tracker, models/ls-nfsp) it exports the
ONNX file with check samples, then times

| row | what runs one call |
|---|---|
| `striker` | `DeployPolicy::forward` (`striker deploy bench --json`) |
| `tract` | tract's optimised plan of the same file, its state kept between calls |
| `onnxruntime` | `InferenceSession.run` on the same file |
| `runtime cycle` | one whole cycle of `striker deploy run` (observation, policy, envelope; the simulator's step excluded) |

on the runtime-recorded observations of the sample file, cycling through
them. Fairness: one thread each (ours: `Threading::Seq`; tract runs on
the calling thread; onnxruntime `intra_op_num_threads = 1`,
`inter_op_num_threads = 1`, sequential execution); the same rows; the
first 200 calls of each are a warm-up and not counted. Prints median and
p99 in µs and the ratios to ours, and the 50 Hz budget (20 ms) each uses.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import onnxruntime as ort

MODELS = ["models/tracker", "models/ls-nfsp"]
WARMUP = 200


def sh(args):
    out = subprocess.run(args, check=True, capture_output=True, text=True)
    return out.stdout


def quantiles(us):
    us = np.sort(np.asarray(us))
    return float(np.median(us)), float(us[int(round((len(us) - 1) * 0.99))])


def ort_times(path, samples, calls):
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    sess = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])
    skip = samples["random_rows"]
    rows = {k: np.asarray(v[skip:], dtype=np.float32) for k, v in samples["inputs"].items()}
    n = next(iter(rows.values())).shape[0]
    out = []
    for k in range(calls + WARMUP):
        feed = {name: r[k % n : k % n + 1] for name, r in rows.items()}
        t = time.perf_counter()
        sess.run(None, feed)
        if k >= WARMUP:
            out.append((time.perf_counter() - t) * 1e6)
    return quantiles(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/striker")
    ap.add_argument("--calls", type=int, default=5000)
    args = ap.parse_args()
    if not os.path.exists(args.bin):
        sys.exit(f"{args.bin}: build it first (cargo build --release --features mujoco)")
    print(f"onnxruntime {ort.__version__}; {args.calls} calls per row, one thread each")
    with tempfile.TemporaryDirectory() as d:
        for model in MODELS:
            name = os.path.basename(model)
            onnx_path = os.path.join(d, f"{name}.onnx")
            samples_path = os.path.join(d, f"{name}.json")
            sh([args.bin, "export", "onnx", model, "--out", onnx_path, "--samples", samples_path])
            rows = json.loads(sh([args.bin, "deploy", "bench", onnx_path, "--calls", str(args.calls), "--json"]))
            table = [(r["engine"], r["median_us"], r["p99_us"]) for r in rows]
            with open(samples_path) as f:
                samples = json.load(f)
            med, p99 = ort_times(onnx_path, samples, args.calls)
            table.append(("onnxruntime", med, p99))
            run = json.loads(sh([args.bin, "deploy", "run", onnx_path, "--seconds", "10", "--json"]))
            c = run["compute"]
            table.append(("runtime cycle", c["median_us"], c["p99_us"]))
            ours = table[0][1]
            print(f"\n{model} ({run['kind']})")
            print(f"| row | median µs | p99 µs | median / ours | p99 share of 20 ms |")
            print("|---|---|---|---|---|")
            for row, m, p in table:
                print(f"| {row} | {m:.1f} | {p:.1f} | {m / ours:.2f} | {p / 20000 * 100:.2f} % |")


if __name__ == "__main__":
    main()
