#!/usr/bin/python3
"""A ZeroMQ proxy of a stagecap stream that breaks it on purpose, by phase.

    stream_proxy.py --from tcp://127.0.0.1:A --to tcp://127.0.0.1:B --proto stagecap.proto

Phases (seconds since the first message): [0, 1.5) frames only, headers
dropped (a subscriber that joined late, or a header lost); [1.5, 3) headers
and frames claim protocol version 2; [3, 4.5) the stream as it is;
[4.5, 6) the header's skeleton changed (l_elbow's rest offset 2 cm longer);
then it stops. Bindings are generated from the .proto with protoc.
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
    t0 = None
    counts = {}
    while True:
        if not sub.poll(200):
            if t0 is not None and time.monotonic() - t0 > 6:
                break
            continue
        topic, data = sub.recv_multipart()
        now = time.monotonic()
        t0 = now if t0 is None else t0
        t = now - t0
        if t >= 6:
            break
        m = pb.StreamMessage()
        m.ParseFromString(data)
        phase = 0 if t < 1.5 else 1 if t < 3 else 2 if t < 4.5 else 3
        if m.HasField("header"):
            if phase == 0:
                continue
            if phase == 1:
                m.header.protocol_version = 2
            if phase == 3:
                for j in m.header.joints:
                    if j.name == "l_elbow":
                        j.rest_offset.x -= 0.02
        elif phase == 1:
            m.frame.protocol_version = 2
        key = (phase, "header" if m.HasField("header") else "frame")
        counts[key] = counts.get(key, 0) + 1
        pub.send_multipart([topic, m.SerializeToString()])
    print("stream proxy:", sorted(counts.items()))


if __name__ == "__main__":
    main()
