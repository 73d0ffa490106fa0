# Copyright 2026 The stagecap Authors. SPDX-License-Identifier: Apache-2.0
"""A small numpy interpreter of TFLite graphs (test tooling only).

Runs a model read by tflite_reader directly in its own NHWC layout, op by op,
following TFLite's semantics (SAME/VALID padding, fused activations,
half-pixel bilinear resize, DCR depth-to-space). It shares no code with the
ONNX converter, so agreement between the two checks the conversion: the
layout changes, padding rewrites and constant folding.

Computes in float64 from the fp32-expanded weights.
"""

import math
from typing import Dict, List

import numpy as np

import tflite_reader as tr


def _act(x: np.ndarray, act: int) -> np.ndarray:
    if act in (None, tr.ACT_NONE):
        return x
    if act == tr.ACT_RELU:
        return np.maximum(x, 0)
    if act == tr.ACT_RELU6:
        return np.clip(x, 0, 6)
    if act == tr.ACT_RELU_N1_TO_1:
        return np.clip(x, -1, 1)
    raise NotImplementedError(f"activation {act}")


def _same_pads(size: int, k: int, stride: int, dilation: int):
    eff = (k - 1) * dilation + 1
    out = math.ceil(size / stride)
    total = max((out - 1) * stride + eff - size, 0)
    return total // 2, total - total // 2


def _pad_spatial(x, opts, kh, kw, value=0.0):
    if opts["padding"] == tr.PAD_VALID:
        return x
    dh, dw = opts.get("dilation_h", 1), opts.get("dilation_w", 1)
    ph = _same_pads(x.shape[1], kh, opts["stride_h"], dh)
    pw = _same_pads(x.shape[2], kw, opts["stride_w"], dw)
    return np.pad(x, ((0, 0), ph, pw, (0, 0)), constant_values=value)


def _windows(x, kh, kw, sh, sw, dh=1, dw=1):
    """[N, OH, OW, kh, kw, C] view of the sliding windows of padded NHWC x."""
    n, h, w, c = x.shape
    oh = (h - ((kh - 1) * dh + 1)) // sh + 1
    ow = (w - ((kw - 1) * dw + 1)) // sw + 1
    s = x.strides
    return np.lib.stride_tricks.as_strided(
        x, shape=(n, oh, ow, kh, kw, c),
        strides=(s[0], s[1] * sh, s[2] * sw, s[1] * dh, s[2] * dw, s[3]), writeable=False)


def conv2d(x, w, b, opts):
    # w: [O, kh, kw, I]
    _, kh, kw, _ = w.shape
    xp = np.ascontiguousarray(_pad_spatial(x, opts, kh, kw))
    win = _windows(xp, kh, kw, opts["stride_h"], opts["stride_w"],
                   opts.get("dilation_h", 1), opts.get("dilation_w", 1))
    y = np.tensordot(win, w, axes=([3, 4, 5], [1, 2, 3]))
    if b is not None:
        y = y + b
    return _act(y, opts["activation"])


def depthwise_conv2d(x, w, b, opts):
    # w: [1, kh, kw, C * depth_multiplier]
    _, kh, kw, oc = w.shape
    c = x.shape[3]
    m = oc // c
    xp = np.ascontiguousarray(_pad_spatial(x, opts, kh, kw))
    win = _windows(xp, kh, kw, opts["stride_h"], opts["stride_w"],
                   opts.get("dilation_h", 1), opts.get("dilation_w", 1))
    if m != 1:
        win = np.repeat(win, m, axis=5)
    y = np.einsum("nhwijc,ijc->nhwc", win, w[0], optimize=True)
    if b is not None:
        y = y + b
    return _act(y, opts["activation"])


def max_pool2d(x, opts):
    kh, kw = opts["filter_h"], opts["filter_w"]
    xp = np.ascontiguousarray(_pad_spatial(x, opts, kh, kw, value=-np.inf))
    win = _windows(xp, kh, kw, opts["stride_h"], opts["stride_w"])
    return _act(win.max(axis=(3, 4)), opts["activation"])


def resize_bilinear(x, out_h, out_w, half_pixel, align_corners):
    n, h, w, c = x.shape

    def coords(out, size):
        i = np.arange(out, dtype=np.float64)
        if align_corners and out > 1:
            src = i * (size - 1) / (out - 1)
        elif half_pixel:
            src = (i + 0.5) * size / out - 0.5
        else:
            src = i * size / out
        src = np.maximum(src, 0) if half_pixel else src
        lo = np.floor(src).astype(int)
        hi = np.minimum(lo + 1, size - 1)
        lo = np.minimum(lo, size - 1)
        return lo, hi, src - np.floor(src)

    y0, y1, fy = coords(out_h, h)
    x0, x1, fx = coords(out_w, w)
    fy = fy[None, :, None, None]
    fx = fx[None, None, :, None]
    top = x[:, y0][:, :, x0] * (1 - fx) + x[:, y0][:, :, x1] * fx
    bot = x[:, y1][:, :, x0] * (1 - fx) + x[:, y1][:, :, x1] * fx
    return top * (1 - fy) + bot * fy


def depth_to_space(x, bs):
    n, h, w, c = x.shape
    oc = c // (bs * bs)
    y = x.reshape(n, h, w, bs, bs, oc).transpose(0, 1, 3, 2, 4, 5)
    return y.reshape(n, h * bs, w * bs, oc)


def constant_values(model: tr.Model) -> Dict[int, np.ndarray]:
    """Folds DENSIFY / DEQUANTIZE of constants; returns tensor -> float array."""
    values: Dict[int, np.ndarray] = {}
    for t in model.tensors:
        if t.data is not None:
            values[t.index] = tr.densify(t) if t.sparsity else t.data
    for op in model.operators:
        if op.op in ("DENSIFY", "DEQUANTIZE") and op.inputs[0] in values:
            values[op.outputs[0]] = values[op.inputs[0]].astype(np.float32)
    return values


def run(model: tr.Model, inputs: List[np.ndarray]) -> Dict[str, np.ndarray]:
    """inputs: one NHWC array per graph input. Returns output name -> array."""
    v = {k: (a.astype(np.float64) if a.dtype.kind == "f" else a)
         for k, a in constant_values(model).items()}
    for idx, a in zip(model.inputs, inputs):
        v[idx] = a.astype(np.float64)
    for op in model.operators:
        if op.outputs[0] in v:
            continue  # folded constant
        ins = [v[i] if i >= 0 else None for i in op.inputs]
        o = op.options
        if op.op == "CONV_2D":
            y = conv2d(ins[0], ins[1], ins[2] if len(ins) > 2 else None, o)
        elif op.op == "DEPTHWISE_CONV_2D":
            y = depthwise_conv2d(ins[0], ins[1], ins[2] if len(ins) > 2 else None, o)
        elif op.op == "ADD":
            y = _act(ins[0] + ins[1], o.get("activation"))
        elif op.op == "MAX_POOL_2D":
            y = max_pool2d(ins[0], o)
        elif op.op == "PAD":
            y = np.pad(ins[0], [tuple(int(p) for p in row) for row in ins[1]])
        elif op.op == "RESIZE_BILINEAR":
            oh, ow = (int(s) for s in ins[1])
            y = resize_bilinear(ins[0], oh, ow, o["half_pixel_centers"], o["align_corners"])
        elif op.op == "RESHAPE":
            shape = [int(s) for s in (ins[1] if len(ins) > 1 and ins[1] is not None
                                      else o["new_shape"])]
            y = ins[0].reshape(shape)
        elif op.op == "LOGISTIC":
            y = 1.0 / (1.0 + np.exp(-ins[0]))
        elif op.op == "CONCATENATION":
            y = _act(np.concatenate(ins, axis=o["axis"]), o.get("activation"))
        elif op.op == "DEPTH_TO_SPACE":
            y = depth_to_space(ins[0], o["block_size"])
        elif op.op in ("DEQUANTIZE", "DENSIFY"):
            y = ins[0].astype(np.float64)
        else:
            raise NotImplementedError(f"reference: op {op.op}")
        v[op.outputs[0]] = y
    return {model.tensors[i].name: v[i] for i in model.outputs}
