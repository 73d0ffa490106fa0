# Copyright 2026 The stagecap Authors. SPDX-License-Identifier: Apache-2.0
"""Unit tests of the TFLite tooling (run by CTest with /usr/bin/python3).

The reference interpreter is what the ONNX conversion is checked against, so
its ops are checked here against values worked out by hand (TFLite
semantics), independent of both the converter and OpenCV.
"""

import os
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import tflite_reader as tr  # noqa: E402
import tflite_reference as ref  # noqa: E402
import tflite_to_onnx as conv  # noqa: E402


class DensifyTest(unittest.TestCase):
    def test_csr_last_dimension(self):
        # 2 x 3 matrix [[0, 5, 0], [7, 0, 9]]: dim 0 dense, dim 1 CSR.
        dims = [tr.DimMetadata(True, 2, np.zeros(0), np.zeros(0)),
                tr.DimMetadata(False, 0, np.array([0, 1, 3]), np.array([1, 0, 2]))]
        t = tr.Tensor(0, "w", [2, 3], np.float16, np.array([5, 7, 9], np.float16),
                      tr.Sparsity([0, 1], [], dims))
        np.testing.assert_array_equal(tr.densify(t), [[0, 5, 0], [7, 0, 9]])

    def test_traversal_order(self):
        # Column-major traversal: dim 1 first (dense), dim 0 CSR.
        dims = [tr.DimMetadata(True, 3, np.zeros(0), np.zeros(0)),
                tr.DimMetadata(False, 0, np.array([0, 1, 1, 2]), np.array([1, 1]))]
        t = tr.Tensor(0, "w", [2, 3], np.float32, np.array([4, 6], np.float32),
                      tr.Sparsity([1, 0], [], dims))
        np.testing.assert_array_equal(tr.densify(t), [[0, 0, 0], [4, 0, 6]])


class ReferenceOpsTest(unittest.TestCase):
    def test_same_padding_puts_the_extra_pixel_after(self):
        # TF SAME, stride 2, kernel 3 on 8: out 4, total pad 1 -> (0, 1).
        self.assertEqual(ref._same_pads(8, 3, 2, 1), (0, 1))
        self.assertEqual(conv._same_pads(8, 3, 2, 1), (0, 1))
        self.assertEqual(ref._same_pads(7, 3, 1, 1), (1, 1))

    def test_conv_with_same_padding_and_relu6(self):
        x = np.arange(16, dtype=np.float64).reshape(1, 4, 4, 1)
        w = np.ones((1, 3, 3, 1))
        opts = {"padding": tr.PAD_SAME, "stride_w": 2, "stride_h": 2,
                "activation": tr.ACT_NONE}
        y = ref.conv2d(x, w, None, opts)
        # Pads (0, 1): output (0, 0) sums rows 0-2, cols 0-2 of x.
        self.assertEqual(y.shape, (1, 2, 2, 1))
        self.assertEqual(y[0, 0, 0, 0], x[0, 0:3, 0:3, 0].sum())
        self.assertEqual(y[0, 1, 1, 0], x[0, 2:4, 2:4, 0].sum())
        opts["activation"] = tr.ACT_RELU6
        self.assertEqual(ref.conv2d(x, w, None, opts).max(), 6)

    def test_depthwise_keeps_channels_apart(self):
        x = np.zeros((1, 3, 3, 2))
        x[0, 1, 1, 0] = 1
        x[0, 1, 1, 1] = 10
        w = np.zeros((1, 3, 3, 2))
        w[0, :, :, 0] = 2
        w[0, :, :, 1] = 3
        y = ref.depthwise_conv2d(x, w, np.array([0.5, 0.0]),
                                 {"padding": tr.PAD_VALID, "stride_w": 1, "stride_h": 1,
                                  "activation": tr.ACT_NONE})
        np.testing.assert_allclose(y[0, 0, 0], [2.5, 30])

    def test_resize_half_pixel(self):
        x = np.array([0.0, 1.0, 2.0, 3.0]).reshape(1, 1, 4, 1)
        y = ref.resize_bilinear(x, 1, 8, half_pixel=True, align_corners=False)
        # Output i samples input (i + 0.5) / 2 - 0.5, clamped at 0 and 3.
        np.testing.assert_allclose(y[0, 0, :, 0], [0, 0.25, 0.75, 1.25, 1.75, 2.25, 2.75, 3])

    def test_depth_to_space_dcr(self):
        # 4 channels at one pixel -> a 2x2 block, channel c at (c // 2, c % 2).
        x = np.array([1.0, 2.0, 3.0, 4.0]).reshape(1, 1, 1, 4)
        y = ref.depth_to_space(x, 2)
        np.testing.assert_array_equal(y[0, :, :, 0], [[1, 2], [3, 4]])

    def test_max_pool_same_pads_with_minus_infinity(self):
        x = -np.ones((1, 3, 3, 1))
        y = ref.max_pool2d(x, {"padding": tr.PAD_SAME, "stride_w": 2, "stride_h": 2,
                               "filter_w": 2, "filter_h": 2, "activation": tr.ACT_NONE})
        np.testing.assert_array_equal(y, -np.ones((1, 2, 2, 1)))


class ReaderTest(unittest.TestCase):
    def test_rejects_a_file_that_is_not_tflite(self):
        path = os.path.join(os.environ.get("TMPDIR", "/tmp"), "stagecap_not_tflite.bin")
        with open(path, "wb") as f:
            f.write(b"\x00" * 64)
        with self.assertRaises(tr.TfliteFormatError):
            tr.read_model(path)
        os.remove(path)


if __name__ == "__main__":
    unittest.main()
