#!/usr/bin/env bash
# Sim-to-sim: the committed policies (trained on MuJoCo), exported to ONNX
# and run by the deployment runtime on both engines; beside them the
# training-side evaluation of the same policies (no runtime: the task's
# own env, episodes started in the clip's state). Writes JSON here.
#   deploy/results/sim2sim.sh [path/to/striker]   (default target/release/striker)
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${1:-target/release/striker}
OUT=deploy/results
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
"$BIN" export onnx models/tracker --out "$TMP/tracker.onnx"
"$BIN" export onnx models/ls-nfsp --out "$TMP/ls-nfsp.onnx"
for engine in rapier mujoco; do
  for set in train held_out; do
    "$BIN" --engine $engine deploy run "$TMP/tracker.onnx" --clips $set --seconds 10 --json \
      > "$OUT/tracker-$set-$engine.json"
  done
  for d in 0.7 1.0 1.3; do
    "$BIN" --engine $engine --set arena.start_distance=$d deploy run "$TMP/ls-nfsp.onnx" \
      --seconds 10 --json > "$OUT/ls-nfsp-$d-$engine.json"
  done
  # The training side: the tracker's env from the clip's state (t = 0 and
  # random starts), and bouts of the boxing env against the standing opponent.
  "$BIN" --engine $engine eval tracker models/tracker --seconds 10 --window-s 10 --json \
    > "$OUT/env-tracker-$engine.json"
  "$BIN" --engine $engine eval bout --red models/ls-nfsp --bouts 20 --json \
    > "$OUT/env-ls-nfsp-$engine.json"
done
python3 - "$OUT" <<'PY'
import json, sys, glob, os
out = sys.argv[1]
rows = []
for engine in ["rapier", "mujoco"]:
    for s in ["train", "held_out"]:
        d = json.load(open(f"{out}/tracker-{s}-{engine}.json"))
        rows.append((f"tracker, {s} chains", engine, f"{d['falls']} / {len(d['runs'])}",
                     f"{d['joint_error_rad']:.3f}" if d['joint_error_rad'] is not None else "-",
                     f"{d['mpkpe_root_mm']:.1f}" if d['mpkpe_root_mm'] is not None else "-", "-",
                     d['late_cycles']))
    for dist in ["0.7", "1.0", "1.3"]:
        d = json.load(open(f"{out}/ls-nfsp-{dist}-{engine}.json"))
        rows.append((f"ls-nfsp vs standing, {dist} m", engine, f"{d['falls']} / {len(d['runs'])}", "-", "-",
                     d['hits_landed'], d['late_cycles']))
    t = json.load(open(f"{out}/env-tracker-{engine}.json"))
    for s in t["sets"][:2]:
        p = s["policy"]
        rows.append((f"env (no runtime): tracker, {s['set']} windows", engine,
                     f"{p['fall_rate']:.3f} of {p['windows']}", "-",
                     f"{p['mpkpe_local_pre_fall_mm']:.1f}", "-", "-"))
    b = json.load(open(f"{out}/env-ls-nfsp-{engine}.json"))
    rows.append((f"env (no runtime): ls-nfsp vs standing, spawn 0.6-1.5 m", engine,
                 f"{b['falls']} / {b['bouts']} bouts ({b['mean_bout_s']:.1f} s)", "-", "-",
                 f"{b['hits_per_minute']:.2f}/min", "-"))
with open(f"{out}/sim2sim.md", "w") as f:
    f.write("| policy | engine | falls | joint error (rad) | MPKPE root-rel. (mm) | hits landed | late cycles |\n|---|---|---|---|---|---|---|\n")
    for r in rows:
        f.write("| " + " | ".join(str(x) for x in r) + " |\n")
print(open(f"{out}/sim2sim.md").read())
PY
