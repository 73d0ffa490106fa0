#!/usr/bin/python3
"""A ZeroMQ proxy of a stagecap stream that breaks it on purpose, by phase.

    stream_proxy.py --from tcp://127.0.0.1:A --to tcp://127.0.0.1:B --proto stagecap.proto

Phases, each at least 1.5 s and 6 frames long (a daemon slowed down by a
sanitizer still fills every phase): 0 frames only, headers dropped (a
subscriber that joined late, or a header lost); 1 headers and frames claim
protocol version 2; 2 the stream as it is; 3 the header's skeleton changed
(l_elbow's rest offset 2 cm longer); then it stops. Phases 1-3 also last
until a header has passed (headers repeat about once a second). Bindings are
generated from the .proto with protoc.
"""
import argparse
import importlib
import subprocess
import sys
import tempfile
import time

import zmq


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--from", dest="src", required=True)
    ap.add_argument("--to", dest="dst", required=True)
    ap.add_argument("--proto", required=True)
    a = ap.parse_args()
    out = tempfile.mkdtemp(prefix="stagecap_pb_")
    proto_dir = a.proto.rsplit("/", 1)[0]
    subprocess.run(["protoc", f"--proto_path={proto_dir}", f"--python_out={out}", a.proto],
                   check=True)
    sys.path.insert(0, out)
    pb = importlib.import_module("stagecap_pb2")
    ctx = zmq.Context()
    sub = ctx.socket(zmq.SUB)
    sub.setsockopt(zmq.SUBSCRIBE, b"")
    sub.connect(a.src)
    pub = ctx.socket(zmq.PUB)
    pub.bind(a.dst)
    kMinSeconds, kMinFrames, kPhases = 1.5, 6, 4
    phase, phase_t0, phase_frames, phase_headers = 0, None, 0, 0
    counts = {}
    while phase < kPhases:
        if not sub.poll(200):
            if phase_t0 is not None and time.monotonic() - phase_t0 > 30:
                break  # the stream stopped
            continue
        topic, data = sub.recv_multipart()
        now = time.monotonic()
        phase_t0 = now if phase_t0 is None else phase_t0
        m = pb.StreamMessage()
        m.ParseFromString(data)
        is_header = m.HasField("header")
        if (now - phase_t0 >= kMinSeconds and phase_frames >= kMinFrames
                and (phase == 0 or phase_headers > 0)):
            phase, phase_t0, phase_frames, phase_headers = phase + 1, now, 0, 0
            if phase == kPhases:
                break
        if is_header:
            if phase == 0:
                continue
            phase_headers += 1
            if phase == 1:
                m.header.protocol_version = 2
            if phase == 3:
                for j in m.header.joints:
                    if j.name == "l_elbow":
                        j.rest_offset.x -= 0.02
        else:
            phase_frames += 1
            if phase == 1:
                m.frame.protocol_version = 2
        key = (phase, "header" if is_header else "frame")
        counts[key] = counts.get(key, 0) + 1
        pub.send_multipart([topic, m.SerializeToString()])
    print("stream proxy:", sorted(counts.items()))


if __name__ == "__main__":
    main()
