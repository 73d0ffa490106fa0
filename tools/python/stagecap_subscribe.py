#!/usr/bin/python3
"""A skeleton-stream subscriber written from proto/stagecap.proto alone.

It shows that the stream is usable without stagecap's C++ code: the Python
bindings are generated from the .proto with Debian's protoc at start-up
(into a temporary directory), the transport is plain ZeroMQ (python3-zmq),
and the decoding is python3-protobuf. Two-frame messages: [topic, StreamMessage].

    /usr/bin/python3 tools/python/stagecap_subscribe.py \
        --endpoint tcp://127.0.0.1:5555 [--topic ACTOR] [--frames N] \
        [--idle-timeout S] [--json summary.json]

Prints one line per second (fps, latency, neck position) and, at the end, a
summary (also as JSON with --json): frames, tracked frames, joints per frame,
first/last frame number, header fields. Exit 0 when at least one frame was
decoded against a header, 1 otherwise.
"""
import argparse
import importlib
import json
import os
import subprocess
import sys
import tempfile
import time

import zmq

HERE = os.path.dirname(os.path.abspath(__file__))
# Installed: <prefix>/share/stagecap/{python,proto}; source tree: tools/python, proto.
DEFAULT_PROTO = next(
    (p for p in (os.path.join(HERE, "..", "proto", "stagecap.proto"),
                 os.path.join(HERE, "..", "..", "proto", "stagecap.proto"))
     if os.path.isfile(p)),
    os.path.join(HERE, "..", "..", "proto", "stagecap.proto"))


def load_bindings(proto_path):
    out = tempfile.mkdtemp(prefix="stagecap_pb_")
    proto_dir = os.path.dirname(os.path.abspath(proto_path))
    subprocess.run(["protoc", f"--proto_path={proto_dir}", f"--python_out={out}",
                    os.path.abspath(proto_path)], check=True)
    sys.path.insert(0, out)
    return importlib.import_module("stagecap_pb2")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--endpoint", default="tcp://127.0.0.1:5555")
    ap.add_argument("--topic", default="")
    ap.add_argument("--proto", default=DEFAULT_PROTO)
    ap.add_argument("--frames", type=int, default=0, help="stop after N frames")
    ap.add_argument("--duration", type=float, default=0, help="stop after S seconds")
    ap.add_argument("--idle-timeout", type=float, default=5.0,
                    help="stop when nothing arrived for S seconds after the first frame")
    ap.add_argument("--json", help="write the summary here")
    args = ap.parse_args()

    pb = load_bindings(args.proto)
    ctx = zmq.Context()
    sock = ctx.socket(zmq.SUB)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt_string(zmq.SUBSCRIBE, args.topic)
    sock.connect(args.endpoint)

    header = None
    frames = tracked = before_header = 0
    joints_per_frame = set()
    first = last = None
    start = last_msg = last_print = time.monotonic()
    interval = 0
    while True:
        now = time.monotonic()
        if args.frames and frames >= args.frames:
            break
        if args.duration and now - start >= args.duration:
            break
        if frames and args.idle_timeout and now - last_msg >= args.idle_timeout:
            break
        if not sock.poll(100):
            continue
        parts = sock.recv_multipart()
        if len(parts) != 2:
            continue
        msg = pb.StreamMessage()
        msg.ParseFromString(parts[1])
        kind = msg.WhichOneof("payload")
        if kind == "header":
            header = msg.header
            continue
        if kind != "frame":
            continue
        last_msg = time.monotonic()
        f = msg.frame
        if header is None:
            before_header += 1
            continue
        frames += 1
        interval += 1
        first = f.frame if first is None else first
        last = f.frame
        if len(f.canonical):
            tracked += 1
            joints_per_frame.add(len(f.canonical))
        if last_msg - last_print >= 1.0:
            neck = "-"
            if len(f.canonical):
                n = f.canonical[list(header.canonical_joints).index("neck")]
                neck = f"({n.x:+.2f} {n.y:+.2f} {n.z:+.2f})"
            print(f"{interval / (last_msg - last_print):5.1f} fps  latency {f.latency_ms:7.1f} ms  "
                  f"frame {f.frame:6d}  state {pb.TrackingState.Name(f.state)}  neck {neck}",
                  flush=True)
            interval = 0
            last_print = last_msg
    summary = {
        "frames": frames,
        "tracked": tracked,
        "before_header": before_header,
        "joints_per_frame": sorted(joints_per_frame),
        "first_frame": first,
        "last_frame": last,
        "actor": header.actor if header else None,
        "skeleton_joints": len(header.joints) if header else 0,
        "canonical_joints": list(header.canonical_joints) if header else [],
        "protocol_version": header.protocol_version if header else None,
        "method": header.method if header else None,
    }
    print("summary:", json.dumps(summary))
    if args.json:
        with open(args.json, "w") as out:
            json.dump(summary, out, indent=2)
    return 0 if frames > 0 and header is not None else 1


if __name__ == "__main__":
    sys.exit(main())
