#!/usr/bin/python3
"""Feeds 2D detections to stagecapd's external detector socket (ZeroMQ PUSH).

A stand-in for a studio's own detector process (another model, a GPU box):
it sends each view's detections as the JSON messages that
libs/detection/external_detector.h documents,

    {"camera": "cam_01", "frame": 12, "timestamp_ns": ..., "joints": {"neck": [u, v, c], ...}}

here read from a session's detections/<camera>.jsonl files.

    /usr/bin/python3 tools/python/push_detections.py --endpoint tcp://127.0.0.1:5557 \
        --session SESSION [--rate 0]
"""
import argparse
import glob
import json
import os
import time

import zmq


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--endpoint", default="tcp://127.0.0.1:5557")
    ap.add_argument("--session", required=True)
    ap.add_argument("--rate", type=float, default=0, help="frames per second (0: all at once)")
    args = ap.parse_args()
    per_camera = {}
    for path in sorted(glob.glob(os.path.join(args.session, "detections", "*.jsonl"))):
        name = os.path.splitext(os.path.basename(path))[0]
        with open(path) as f:
            per_camera[name] = [json.loads(line) for line in f if line.strip()]
    if not per_camera:
        raise SystemExit(f"{args.session}: no detections/*.jsonl")
    ctx = zmq.Context()
    sock = ctx.socket(zmq.PUSH)
    sock.setsockopt(zmq.SNDHWM, 100000)
    sock.setsockopt(zmq.LINGER, 10000)  # deliver what is queued before exiting
    sock.connect(args.endpoint)
    frames = max(len(v) for v in per_camera.values())
    sent = 0
    for f in range(frames):
        for name, lines in per_camera.items():
            if f < len(lines):
                msg = dict(lines[f])
                msg["camera"] = name
                sock.send_string(json.dumps(msg))
                sent += 1
        if args.rate > 0:
            time.sleep(1.0 / args.rate)
    sock.close()
    ctx.term()
    print(f"push_detections: sent {sent} messages for {frames} frames x {len(per_camera)} cameras")


if __name__ == "__main__":
    main()
