# Copyright 2026 The stagecap Authors. SPDX-License-Identifier: Apache-2.0
"""Minimal reader for TFLite flatbuffers (schema v3), with python3-flatbuffers.

Debian has neither the TFLite schema nor a tflite Python package, so the
tables are read by field slot, following the public TFLite schema
(tensorflow/lite/schema/schema.fbs). Only what the BlazePose models need is
read: tensors (shape, type, buffer, sparsity), operators with their builtin
options, buffers, and the graph inputs/outputs.

The result is plain Python: a Model with a list of Tensor and Operator, whose
constant tensors carry their data as numpy arrays (fp32 / fp16 / int32 ...).
"""

import dataclasses
from typing import Dict, List, Optional

import flatbuffers
import numpy as np
from flatbuffers import number_types as N
from flatbuffers.table import Table

# BuiltinOperator codes (schema.fbs).
BUILTIN_NAMES = {
    0: "ADD", 1: "AVERAGE_POOL_2D", 2: "CONCATENATION", 3: "CONV_2D",
    4: "DEPTHWISE_CONV_2D", 5: "DEPTH_TO_SPACE", 6: "DEQUANTIZE",
    9: "FULLY_CONNECTED", 14: "LOGISTIC", 17: "MAX_POOL_2D", 18: "MUL",
    19: "RELU", 21: "RELU6", 22: "RESHAPE", 23: "RESIZE_BILINEAR",
    25: "SOFTMAX", 34: "PAD", 124: "DENSIFY",
}

# TensorType -> numpy dtype.
TENSOR_TYPES = {0: np.float32, 1: np.float16, 2: np.int32, 3: np.uint8,
                4: np.int64, 6: np.bool_, 7: np.int16, 9: np.int8}

# ActivationFunctionType.
ACT_NONE, ACT_RELU, ACT_RELU_N1_TO_1, ACT_RELU6 = 0, 1, 2, 3
# Padding.
PAD_SAME, PAD_VALID = 0, 1


class TfliteFormatError(Exception):
    pass


def _table(buf: bytes, pos: int) -> Table:
    return Table(buf, pos)


def _offset(t: Table, slot: int) -> int:
    return t.Offset(4 + 2 * slot)


def _scalar(t: Table, slot: int, flags, default):
    o = _offset(t, slot)
    return t.Get(flags, o + t.Pos) if o else default


def _sub_table(t: Table, slot: int) -> Optional[Table]:
    o = _offset(t, slot)
    if not o:
        return None
    return Table(t.Bytes, t.Indirect(o + t.Pos))


def _string(t: Table, slot: int) -> str:
    o = _offset(t, slot)
    return t.String(o + t.Pos).decode("utf-8") if o else ""


def _int_vector(t: Table, slot: int) -> List[int]:
    o = _offset(t, slot)
    if not o:
        return []
    return [int(v) for v in t.GetVectorAsNumpy(N.Int32Flags, o)]


def _table_vector(t: Table, slot: int) -> List[Table]:
    o = _offset(t, slot)
    if not o:
        return []
    n = t.VectorLen(o)
    start = t.Vector(o)
    return [Table(t.Bytes, t.Indirect(start + 4 * i)) for i in range(n)]


@dataclasses.dataclass
class DimMetadata:
    dense: bool
    dense_size: int
    segments: np.ndarray
    indices: np.ndarray


@dataclasses.dataclass
class Sparsity:
    traversal_order: List[int]
    block_map: List[int]
    dims: List[DimMetadata]


@dataclasses.dataclass
class Tensor:
    index: int
    name: str
    shape: List[int]
    dtype: type
    data: Optional[np.ndarray]  # constant tensors only (raw, not densified)
    sparsity: Optional[Sparsity]


@dataclasses.dataclass
class Operator:
    op: str
    inputs: List[int]
    outputs: List[int]
    options: Dict[str, object]


@dataclasses.dataclass
class Model:
    tensors: List[Tensor]
    operators: List[Operator]
    inputs: List[int]
    outputs: List[int]


def _sparse_index_vector(t: Table, type_slot: int, value_slot: int) -> np.ndarray:
    kind = _scalar(t, type_slot, N.Uint8Flags, 0)
    sub = _sub_table(t, value_slot)
    if kind == 0 or sub is None:
        return np.zeros(0, dtype=np.int64)
    flags = {1: N.Int32Flags, 2: N.Uint16Flags, 3: N.Uint8Flags}.get(kind)
    if flags is None:
        raise TfliteFormatError(f"unknown sparse index vector type {kind}")
    o = _offset(sub, 0)
    return sub.GetVectorAsNumpy(flags, o).astype(np.int64) if o else np.zeros(0, np.int64)


def _read_options(op: str, t: Optional[Table]) -> Dict[str, object]:
    if t is None:
        return {}
    i32, u8, b = N.Int32Flags, N.Uint8Flags, N.BoolFlags
    if op == "CONV_2D":
        return {"padding": _scalar(t, 0, u8, 0), "stride_w": _scalar(t, 1, i32, 1),
                "stride_h": _scalar(t, 2, i32, 1), "activation": _scalar(t, 3, u8, 0),
                "dilation_w": _scalar(t, 4, i32, 1), "dilation_h": _scalar(t, 5, i32, 1)}
    if op == "DEPTHWISE_CONV_2D":
        return {"padding": _scalar(t, 0, u8, 0), "stride_w": _scalar(t, 1, i32, 1),
                "stride_h": _scalar(t, 2, i32, 1), "depth_multiplier": _scalar(t, 3, i32, 1),
                "activation": _scalar(t, 4, u8, 0), "dilation_w": _scalar(t, 5, i32, 1),
                "dilation_h": _scalar(t, 6, i32, 1)}
    if op in ("MAX_POOL_2D", "AVERAGE_POOL_2D"):
        return {"padding": _scalar(t, 0, u8, 0), "stride_w": _scalar(t, 1, i32, 1),
                "stride_h": _scalar(t, 2, i32, 1), "filter_w": _scalar(t, 3, i32, 1),
                "filter_h": _scalar(t, 4, i32, 1), "activation": _scalar(t, 5, u8, 0)}
    if op in ("ADD", "MUL"):
        return {"activation": _scalar(t, 0, u8, 0)}
    if op == "CONCATENATION":
        return {"axis": _scalar(t, 0, i32, 0), "activation": _scalar(t, 1, u8, 0)}
    if op == "RESHAPE":
        return {"new_shape": _int_vector(t, 0)}
    if op == "RESIZE_BILINEAR":
        return {"align_corners": bool(_scalar(t, 2, b, False)),
                "half_pixel_centers": bool(_scalar(t, 3, b, False))}
    if op == "DEPTH_TO_SPACE":
        return {"block_size": _scalar(t, 0, i32, 1)}
    return {}


def read_model(path: str) -> Model:
    with open(path, "rb") as f:
        buf = f.read()
    if len(buf) < 8 or buf[4:8] != b"TFL3":
        raise TfliteFormatError(f"{path}: not a TFLite flatbuffer (no TFL3 identifier)")
    root = _table(buf, flatbuffers.encode.Get(N.UOffsetTFlags.packer_type, buf, 0))
    opcodes = []
    for oc in _table_vector(root, 1):
        code = max(_scalar(oc, 0, N.Int8Flags, 0), _scalar(oc, 3, N.Int32Flags, 0))
        opcodes.append(BUILTIN_NAMES.get(code, f"BUILTIN_{code}"))
    buffers = []
    for bt in _table_vector(root, 4):
        o = _offset(bt, 0)
        buffers.append(bytes(bt.GetVectorAsNumpy(N.Uint8Flags, o).tobytes()) if o else b"")
    subgraphs = _table_vector(root, 2)
    if len(subgraphs) != 1:
        raise TfliteFormatError(f"{path}: expected 1 subgraph, found {len(subgraphs)}")
    sg = subgraphs[0]
    tensors = []
    for i, tt in enumerate(_table_vector(sg, 0)):
        shape = _int_vector(tt, 0)
        ttype = _scalar(tt, 1, N.Int8Flags, 0)
        if ttype not in TENSOR_TYPES:
            raise TfliteFormatError(f"{path}: tensor {i} has unsupported type {ttype}")
        dtype = TENSOR_TYPES[ttype]
        bidx = _scalar(tt, 2, N.Uint32Flags, 0)
        raw = buffers[bidx] if bidx < len(buffers) else b""
        sparsity = None
        sp = _sub_table(tt, 6)
        if sp is not None:
            dims = []
            for dm in _table_vector(sp, 2):
                dims.append(DimMetadata(
                    dense=_scalar(dm, 0, N.Int8Flags, 0) == 0,
                    dense_size=_scalar(dm, 1, N.Int32Flags, 0),
                    segments=_sparse_index_vector(dm, 2, 3),
                    indices=_sparse_index_vector(dm, 4, 5)))
            sparsity = Sparsity(_int_vector(sp, 0), _int_vector(sp, 1), dims)
        data = None
        if raw:
            data = np.frombuffer(raw, dtype=dtype).copy()
            if sparsity is None:
                data = data.reshape(shape)
        tensors.append(Tensor(i, _string(tt, 3), shape, dtype, data, sparsity))
    operators = []
    for ot in _table_vector(sg, 3):
        idx = _scalar(ot, 0, N.Uint32Flags, 0)
        op = opcodes[idx]
        operators.append(Operator(op, _int_vector(ot, 1), _int_vector(ot, 2),
                                  _read_options(op, _sub_table(ot, 4))))
    return Model(tensors, operators, _int_vector(sg, 1), _int_vector(sg, 2))


def densify(t: Tensor) -> np.ndarray:
    """Expands a sparse constant tensor (TFLite sparsity format) to dense.

    Supports what the BlazePose detector uses: any mix of DENSE and SPARSE_CSR
    dimensions, in any traversal order, without block dimensions.
    """
    sp = t.sparsity
    if sp is None:
        return t.data
    if sp.block_map:
        raise TfliteFormatError(f"tensor {t.name}: block-sparse weights are not supported")
    order = sp.traversal_order
    out = np.zeros(t.shape, dtype=t.data.dtype)
    values = t.data

    def walk(level: int, prev: int, coords: List[int]) -> None:
        dm = sp.dims[level]
        if dm.dense:
            children = [(prev * dm.dense_size + j, j) for j in range(dm.dense_size)]
        else:
            children = [(j, int(dm.indices[j]))
                        for j in range(int(dm.segments[prev]), int(dm.segments[prev + 1]))]
        for child, coord in children:
            c = coords + [coord]
            if level + 1 == len(order):
                idx = [0] * len(t.shape)
                for k, d in enumerate(order):
                    idx[d] = c[k]
                out[tuple(idx)] = values[child]
            else:
                walk(level + 1, child, c)

    walk(0, 0, [])
    return out
