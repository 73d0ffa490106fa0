# Copyright 2026 The stagecap Authors. SPDX-License-Identifier: Apache-2.0
"""Runs the numpy reference interpreter on a fixed input and writes the blobs.

    /usr/bin/python3 tools/models/make_reference.py IN.tflite OUT.ref \
        --outputs Identity,Identity_1 --range 0,1

The input is a deterministic smooth image (sinusoids and Gaussian blobs, seed
fixed) scaled to --range, the model's input range. OUT.ref holds the input in
NCHW and the requested outputs, for libs/detection/onnx_reference_test.cc to
compare with OpenCV DNN's run of the converted ONNX model:

    "SCREF1" | u32 count | count x (u32 name_len, name, u32 ndims,
                                     i32 dims[ndims], f32 data[prod(dims)])
"""

import argparse
import struct
import sys
import time

import numpy as np

import tflite_reader as tr
import tflite_reference as ref


def test_image(h: int, w: int, lo: float, hi: float) -> np.ndarray:
    rng = np.random.default_rng(20260101)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img = np.zeros((h, w, 3))
    for c in range(3):
        for _ in range(4):
            fx, fy, ph = rng.uniform(0.5, 6, 2).tolist() + [rng.uniform(0, 6.3)]
            img[:, :, c] += np.sin(2 * np.pi * (fx * xx / w + fy * yy / h) + ph)
        for _ in range(6):
            cx, cy, s = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(5, 40)
            img[:, :, c] += 2 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * s * s))
    img = (img - img.min()) / (img.max() - img.min())
    return (lo + (hi - lo) * img).astype(np.float32)[None]  # NHWC


def write_blobs(path: str, blobs) -> None:
    with open(path, "wb") as f:
        f.write(b"SCREF1")
        f.write(struct.pack("<I", len(blobs)))
        for name, a in blobs:
            a = np.ascontiguousarray(a, dtype=np.float32)
            nb = name.encode()
            f.write(struct.pack("<I", len(nb)))
            f.write(nb)
            f.write(struct.pack("<I", a.ndim))
            f.write(struct.pack(f"<{a.ndim}i", *a.shape))
            f.write(a.tobytes())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--outputs", default="Identity,Identity_1")
    ap.add_argument("--range", default="0,1")
    args = ap.parse_args(argv)
    lo, hi = (float(v) for v in args.range.split(","))
    model = tr.read_model(args.src)
    _, h, w, _ = model.tensors[model.inputs[0]].shape
    x = test_image(h, w, lo, hi)
    t0 = time.time()
    outs = ref.run(model, [x])
    print(f"make_reference: {args.src}: reference run {time.time() - t0:.1f} s")
    blobs = [("input", x.transpose(0, 3, 1, 2))]
    for name in args.outputs.split(","):
        if name not in outs:
            print(f"make_reference: {args.src}: no output {name}", file=sys.stderr)
            return 1
        blobs.append((name, outs[name]))
    write_blobs(args.dst, blobs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
