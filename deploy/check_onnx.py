#!/usr/bin/env python3
"""Checks an exported policy with the ONNX reference tooling.

    python3 deploy/check_onnx.py F.onnx F.samples.json [--tol 1e-5]

1. `onnx.checker.check_model(model, full_check=True)` (structure, types,
   shape inference over the whole graph);
2. onnxruntime (CPU) runs the sample file's inputs (`striker export onnx
   ... --samples`: random and runtime-recorded observations) and every
   output must be within `--tol` of our forward pass's outputs stored
   beside them.

Prints one JSON line (versions, IR and opset, max |Δ| per output) and
exits 1 when a check fails.
"""
import argparse
import json
import sys

import numpy as np
import onnx
import onnxruntime as ort


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("samples")
    ap.add_argument("--tol", type=float, default=1e-5)
    args = ap.parse_args()

    model = onnx.load(args.model)
    onnx.checker.check_model(model, full_check=True)
    meta = {p.key: p.value for p in model.metadata_props}

    with open(args.samples) as f:
        samples = json.load(f)
    sess = ort.InferenceSession(args.model, providers=["CPUExecutionProvider"])
    feeds = {k: np.asarray(v, dtype=np.float32) for k, v in samples["inputs"].items()}
    names = [o.name for o in sess.get_outputs()]
    got = dict(zip(names, sess.run(names, feeds)))
    diffs = {}
    for name, want in samples["outputs"].items():
        diffs[name] = float(np.max(np.abs(got[name] - np.asarray(want, dtype=np.float32))))
    ok = all(d <= args.tol for d in diffs.values())
    print(json.dumps({
        "model": args.model,
        "onnx": onnx.__version__,
        "onnxruntime": ort.__version__,
        "ir_version": model.ir_version,
        "opset": [o.version for o in model.opset_import],
        "kind": meta.get("kind"),
        "rows": int(next(iter(feeds.values())).shape[0]),
        "max_abs_diff": diffs,
        "tol": args.tol,
        "checker": "passed",
        "ok": ok,
    }))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
