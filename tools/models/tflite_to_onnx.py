# Copyright 2026 The stagecap Authors. SPDX-License-Identifier: Apache-2.0
"""Converts the BlazePose TFLite models to ONNX that OpenCV 4.6 DNN reads.

    /usr/bin/python3 tools/models/tflite_to_onnx.py IN.tflite OUT.onnx [--outputs A,B]

What it does (facts about the models and OpenCV 4.6 this relies on):
- fp16 weights behind DEQUANTIZE and sparse weights behind DENSIFY are folded
  into fp32 initializers;
- NHWC -> NCHW: the input gets one Transpose, 4D activations stay NCHW, a
  RESHAPE of a 4D tensor is preceded by a Transpose back to NHWC so the
  element order matches TFLite's;
- TF SAME padding becomes explicit pads (computed from the static shapes);
- fused activations become Relu / Clip(min, max) -- Clip in its attribute form,
  the only one OpenCV 4.6 parses; Conv carries an explicit kernel_shape;
- RESIZE_BILINEAR -> Resize(linear, half_pixel), DEPTH_TO_SPACE -> DCR.
The model is declared opset 11 (Resize, Pad with input pads); Clip keeps its
older attribute form, which OpenCV accepts, so onnx.checker is not run.

Only the requested graph outputs are kept (dead branches are pruned), and the
ONNX input is named "input" with shape [1, 3, H, W].
"""

import argparse
import math
import sys
from typing import Dict, List, Optional

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

import tflite_reader as tr


class ConversionError(Exception):
    pass


def _same_pads(size: int, k: int, stride: int, dilation: int):
    eff = (k - 1) * dilation + 1
    out = math.ceil(size / stride)
    total = max((out - 1) * stride + eff - size, 0)
    return total // 2, total - total // 2


class Converter:
    def __init__(self, model: tr.Model):
        self.m = model
        self.nodes: List[onnx.NodeProto] = []
        self.inits: List[onnx.TensorProto] = []
        self.const: Dict[int, np.ndarray] = {}
        self.name: Dict[int, str] = {}   # tflite tensor -> onnx value (NCHW for 4D)
        self.shape: Dict[int, List[int]] = {}  # tflite (NHWC) shapes
        self.counter = 0

    def fresh(self, base: str) -> str:
        self.counter += 1
        return f"{base}_{self.counter}"

    def init(self, base: str, a: np.ndarray) -> str:
        n = self.fresh(base)
        self.inits.append(numpy_helper.from_array(a, n))
        return n

    def fold_constants(self):
        for t in self.m.tensors:
            if t.data is not None:
                self.const[t.index] = tr.densify(t) if t.sparsity else t.data
        for op in self.m.operators:
            if op.op in ("DENSIFY", "DEQUANTIZE") and op.inputs[0] in self.const:
                self.const[op.outputs[0]] = self.const[op.inputs[0]].astype(np.float32)

    def activation(self, x: str, act: int, out: str) -> str:
        if act == tr.ACT_NONE:
            return x
        if act == tr.ACT_RELU:
            self.nodes.append(helper.make_node("Relu", [x], [out]))
        elif act == tr.ACT_RELU6:
            self.nodes.append(helper.make_node("Clip", [x], [out], min=0.0, max=6.0))
        elif act == tr.ACT_RELU_N1_TO_1:
            self.nodes.append(helper.make_node("Clip", [x], [out], min=-1.0, max=1.0))
        else:
            raise ConversionError(f"unsupported fused activation {act}")
        return out

    def spatial_pads(self, in_shape, opts, kh, kw):
        if opts["padding"] == tr.PAD_VALID:
            return [0, 0, 0, 0]
        ph = _same_pads(in_shape[1], kh, opts["stride_h"], opts.get("dilation_h", 1))
        pw = _same_pads(in_shape[2], kw, opts["stride_w"], opts.get("dilation_w", 1))
        return [ph[0], pw[0], ph[1], pw[1]]

    def out_name(self, idx: int, final: Optional[str]) -> str:
        return final if final else self.fresh("t")

    def convert(self, keep_outputs: List[str]) -> onnx.ModelProto:
        m = self.m
        self.fold_constants()
        if len(m.inputs) != 1:
            raise ConversionError("expected one graph input")
        in_t = m.tensors[m.inputs[0]]
        if len(in_t.shape) != 4:
            raise ConversionError(f"input {in_t.name} is not NHWC 4D: {in_t.shape}")
        _, h, w, c = in_t.shape
        self.name[in_t.index] = "input"
        self.shape[in_t.index] = list(in_t.shape)

        out_tensors = [i for i in m.outputs if m.tensors[i].name in keep_outputs]
        if len(out_tensors) != len(keep_outputs):
            have = [m.tensors[i].name for i in m.outputs]
            raise ConversionError(f"requested outputs {keep_outputs}, model has {have}")
        final_names = {i: m.tensors[i].name for i in out_tensors}
        needed = self.live_ops(out_tensors)

        for k, op in enumerate(m.operators):
            if k not in needed or op.outputs[0] in self.const:
                continue
            self.convert_op(op, final_names.get(op.outputs[0]))

        graph_outputs = []
        for i in out_tensors:
            t = m.tensors[i]
            name = self.name[i]
            if len(t.shape) == 4:  # back to NHWC for the caller
                nhwc = t.name
                self.nodes.append(helper.make_node("Transpose", [name], [nhwc], perm=[0, 2, 3, 1]))
                name = nhwc
            elif name != t.name:
                self.nodes.append(helper.make_node("Identity", [name], [t.name]))
            graph_outputs.append(helper.make_tensor_value_info(t.name, TensorProto.FLOAT, t.shape))
        graph = helper.make_graph(
            self.nodes, "blazepose",
            [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, c, h, w])],
            graph_outputs, self.inits)
        model = helper.make_model(graph, producer_name="stagecap tflite_to_onnx",
                                  opset_imports=[helper.make_opsetid("", 11)])
        model.ir_version = 6
        return model

    def live_ops(self, outputs: List[int]):
        producer = {}
        for k, op in enumerate(self.m.operators):
            for o in op.outputs:
                producer[o] = k
        live, stack = set(), list(outputs)
        while stack:
            t = stack.pop()
            k = producer.get(t)
            if k is None or k in live:
                continue
            live.add(k)
            stack.extend(i for i in self.m.operators[k].inputs if i >= 0)
        return live

    def convert_op(self, op: tr.Operator, final: Optional[str]):
        t_out = op.outputs[0]
        out_shape = self.m.tensors[t_out].shape
        o = op.options
        x = self.name.get(op.inputs[0]) if op.inputs and op.inputs[0] >= 0 else None
        in_shape = self.shape.get(op.inputs[0]) if op.inputs else None
        if op.inputs and op.inputs[0] not in self.name:
            raise ConversionError(f"{op.op}: input {op.inputs[0]} is neither a value nor a constant")
        y = self.out_name(t_out, final)
        if op.op in ("CONV_2D", "DEPTHWISE_CONV_2D"):
            wt = self.const.get(op.inputs[1])
            if wt is None:
                raise ConversionError(f"{op.op}: non-constant weights")
            bias = self.const.get(op.inputs[2]) if len(op.inputs) > 2 and op.inputs[2] >= 0 else None
            if op.op == "CONV_2D":
                w = np.ascontiguousarray(wt.transpose(0, 3, 1, 2)).astype(np.float32)
                group = 1
            else:
                w = np.ascontiguousarray(wt.transpose(3, 0, 1, 2)).astype(np.float32)
                group = in_shape[3]
            kh, kw = w.shape[2], w.shape[3]
            pads = self.spatial_pads(in_shape, o, kh, kw)
            ins = [x, self.init("w", w)]
            if bias is not None:
                ins.append(self.init("b", bias.astype(np.float32)))
            conv_out = y if o["activation"] == tr.ACT_NONE else self.fresh("conv")
            self.nodes.append(helper.make_node(
                "Conv", ins, [conv_out], kernel_shape=[kh, kw],
                strides=[o["stride_h"], o["stride_w"]], pads=pads,
                dilations=[o.get("dilation_h", 1), o.get("dilation_w", 1)], group=group))
            self.activation(conv_out, o["activation"], y)
        elif op.op == "ADD":
            a, b = (self.value(i) for i in op.inputs)
            add_out = y if o["activation"] == tr.ACT_NONE else self.fresh("add")
            self.nodes.append(helper.make_node("Add", [a, b], [add_out]))
            self.activation(add_out, o["activation"], y)
        elif op.op == "MAX_POOL_2D":
            kh, kw = o["filter_h"], o["filter_w"]
            pads = self.spatial_pads(in_shape, o, kh, kw)
            pool_out = y if o["activation"] == tr.ACT_NONE else self.fresh("pool")
            self.nodes.append(helper.make_node(
                "MaxPool", [x], [pool_out], kernel_shape=[kh, kw],
                strides=[o["stride_h"], o["stride_w"]], pads=pads))
            self.activation(pool_out, o["activation"], y)
        elif op.op == "PAD":
            p = self.const[op.inputs[1]].astype(np.int64)  # [rank, 2] NHWC
            if len(in_shape) == 4:
                p = p[[0, 3, 1, 2]]
            pads = np.concatenate([p[:, 0], p[:, 1]]).astype(np.int64)
            self.nodes.append(helper.make_node("Pad", [x, self.init("pads", pads)], [y],
                                               mode="constant"))
        elif op.op == "RESIZE_BILINEAR":
            if o.get("align_corners"):
                raise ConversionError("RESIZE_BILINEAR with align_corners is not supported")
            oh, ow = out_shape[1], out_shape[2]
            scales = np.array([1, 1, oh / in_shape[1], ow / in_shape[2]], dtype=np.float32)
            mode = "half_pixel" if o.get("half_pixel_centers") else "asymmetric"
            self.nodes.append(helper.make_node(
                "Resize", [x, self.init("roi", np.zeros(0, np.float32)), self.init("scales", scales)],
                [y], mode="linear", coordinate_transformation_mode=mode))
        elif op.op == "RESHAPE":
            src = x
            if len(in_shape) == 4:
                src = self.fresh("nhwc")
                self.nodes.append(helper.make_node("Transpose", [x], [src], perm=[0, 2, 3, 1]))
            if len(out_shape) == 4:
                raise ConversionError("RESHAPE to 4D is not supported")
            shape = np.array(out_shape, dtype=np.int64)
            self.nodes.append(helper.make_node("Reshape", [src, self.init("shape", shape)], [y]))
        elif op.op == "LOGISTIC":
            self.nodes.append(helper.make_node("Sigmoid", [x], [y]))
        elif op.op == "CONCATENATION":
            axis = o["axis"]
            rank = len(in_shape)
            if axis < 0:
                axis += rank
            if rank == 4:
                axis = [0, 2, 3, 1][axis]
            ins = [self.value(i) for i in op.inputs]
            cat_out = y if o["activation"] == tr.ACT_NONE else self.fresh("cat")
            self.nodes.append(helper.make_node("Concat", ins, [cat_out], axis=axis))
            self.activation(cat_out, o["activation"], y)
        elif op.op == "DEPTH_TO_SPACE":
            self.nodes.append(helper.make_node("DepthToSpace", [x], [y],
                                               blocksize=o["block_size"], mode="DCR"))
        else:
            raise ConversionError(f"unsupported operator {op.op}")
        self.name[t_out] = y
        self.shape[t_out] = list(out_shape)

    def value(self, idx: int) -> str:
        if idx in self.name:
            return self.name[idx]
        if idx in self.const:
            a = self.const[idx].astype(np.float32)
            if a.ndim == 4:
                a = a.transpose(0, 3, 1, 2)
            self.name[idx] = self.init("c", np.ascontiguousarray(a))
            return self.name[idx]
        raise ConversionError(f"tensor {idx} has no value")


def convert_file(src: str, dst: str, outputs: List[str]) -> None:
    model = tr.read_model(src)
    conv = Converter(model)
    # The input transpose: callers feed NCHW, TFLite ops see NHWC semantics.
    onnx_model = conv.convert(outputs)
    onnx.save(onnx_model, dst)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--outputs", default="Identity,Identity_1",
                    help="comma-separated TFLite output names to keep")
    args = ap.parse_args(argv)
    try:
        convert_file(args.src, args.dst, [s for s in args.outputs.split(",") if s])
    except (tr.TfliteFormatError, ConversionError, OSError) as e:
        print(f"tflite_to_onnx: {args.src}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
