#!/usr/bin/env python3
"""Check a Striker MCAP recording with the official Python `mcap` reader.

Usage: check_mcap.py FILE.mcap [--expect-topic TOPIC ...]

Reads every message, JSON-decodes it and checks the key fields of the
Foxglove types Striker writes. Each expected topic (default: /tf /scene
/metrics /events) must exist with at least one message and, for the
foxglove topics, carry the foxglove schema name. Prints one summary line;
exits 1 on any failure, 2 when the `mcap` package is missing
(`pip install mcap`).
"""

import argparse
import json
import sys

try:
    from mcap.reader import make_reader
except ImportError:
    print("check_mcap: the Python package 'mcap' is missing: pip install mcap", file=sys.stderr)
    sys.exit(2)

# topic -> (schema name, fields every message must have)
KNOWN = {
    "/tf": ("foxglove.FrameTransforms", ["transforms"]),
    "/scene": ("foxglove.SceneUpdate", ["entities", "deletions"]),
    "/metrics": ("striker.StepMetrics", []),
    "/events": ("foxglove.Log", ["timestamp", "level", "message"]),
}
TIME_KEYS = {"sec", "nsec"}


def check_time(value, where, errors):
    if not isinstance(value, dict) or set(value) != TIME_KEYS:
        errors.append(f"{where}: time is not {{sec, nsec}}: {value!r}")


def check_message(topic, msg, where, errors):
    if topic == "/metrics" and not isinstance(msg, dict):
        errors.append(f"{where}: metrics is not a JSON object")
        return
    for field in KNOWN.get(topic, (None, []))[1]:
        if field not in msg:
            errors.append(f"{where}: missing field '{field}'")
    if topic == "/tf":
        for t in msg.get("transforms", []):
            for k in ("parent_frame_id", "child_frame_id", "translation", "rotation"):
                if k not in t:
                    errors.append(f"{where}: transform missing '{k}'")
            check_time(t.get("timestamp"), where, errors)
    elif topic == "/scene":
        for e in msg.get("entities", []):
            for k in ("id", "frame_id", "frame_locked", "lifetime"):
                if k not in e:
                    errors.append(f"{where}: entity missing '{k}'")
            check_time(e.get("timestamp"), where, errors)
    elif topic == "/events":
        check_time(msg.get("timestamp"), where, errors)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file")
    parser.add_argument("--expect-topic", action="append", dest="topics", metavar="TOPIC")
    args = parser.parse_args()
    expected = args.topics or list(KNOWN)

    errors = []
    counts, schemas = {}, {}
    last_time = {}
    try:
        with open(args.file, "rb") as f:
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                topic = channel.topic
                counts[topic] = counts.get(topic, 0) + 1
                schemas[topic] = schema.name if schema else ""
                where = f"{topic} #{counts[topic]}"
                if message.log_time < last_time.get(topic, 0):
                    errors.append(f"{where}: log_time goes backwards")
                last_time[topic] = message.log_time
                if channel.message_encoding != "json":
                    errors.append(f"{where}: encoding {channel.message_encoding!r}, expected json")
                    continue
                try:
                    msg = json.loads(message.data)
                except ValueError as e:
                    errors.append(f"{where}: not JSON: {e}")
                    continue
                check_message(topic, msg, where, errors)
    except Exception as e:  # the reader raises several types on corrupt input
        print(f"check_mcap: FAIL {args.file}: cannot read: {type(e).__name__}: {e}")
        return 1

    for topic in expected:
        if counts.get(topic, 0) == 0:
            errors.append(f"expected topic {topic} has no messages")
        elif topic in KNOWN and schemas[topic] != KNOWN[topic][0]:
            errors.append(f"{topic}: schema {schemas[topic]!r}, expected {KNOWN[topic][0]!r}")

    summary = ", ".join(f"{t}={n}" for t, n in sorted(counts.items()))
    if errors:
        shown = "; ".join(errors[:10])
        more = f" (+{len(errors) - 10} more)" if len(errors) > 10 else ""
        print(f"check_mcap: FAIL {args.file}: {len(errors)} problems: {shown}{more}")
        return 1
    print(f"check_mcap: OK {args.file}: {sum(counts.values())} messages ({summary})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
