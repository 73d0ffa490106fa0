#pragma once
// A float32 convolutional network from an ONNX file, run by XNNPACK (the CPU
// runtime TFLite uses for the BlazePose models; Debian's libxnnpack). Built
// for the op set of our converted BlazePose landmark models
// (tools/models/tflite_to_onnx.py): Conv (dense or depthwise), Clip, Add,
// Pad (constant, zero), MaxPool, Sigmoid, and at the outputs
// Transpose(0, 2, 3, 1) + Reshape. Anything else is refused at load time
// with an error naming the file and the node.
//
// Layout: ONNX tensors are NCHW; here every 4-D tensor is stored NHWC (what
// XNNPACK runs), so Run takes an NHWC image and the outputs come in the ONNX
// outputs' row-major order (the graph's final NHWC transposes are no-ops).
// One instance runs on one thread at a time (Run is not reentrant); separate
// instances run in parallel. Weights are copied into the instance.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace stagecap {

class XnnpackNet {
 public:
  // Loads `onnx_path` keeping `outputs` (graph output names) and everything
  // they need. threads: 1 = the calling thread only; > 1 a pool of that size.
  // Throws std::runtime_error naming the file (and node) when the file cannot
  // be read, an op or attribute is outside the set above, or XNNPACK refuses
  // the graph.
  XnnpackNet(const std::filesystem::path& onnx_path, const std::vector<std::string>& outputs,
             int threads = 1);
  ~XnnpackNet();
  XnnpackNet(const XnnpackNet&) = delete;
  XnnpackNet& operator=(const XnnpackNet&) = delete;

  // The input's NHWC dims (batch 1).
  int input_height() const;
  int input_width() const;
  int input_channels() const;
  // The net's input buffer: input_height() x input_width() x
  // input_channels() floats, NHWC (padded behind for XNNPACK; owned here).
  // Write the input there and call Run() to skip a copy.
  float* input();
  // Runs on input(); one vector per requested output, in the ONNX output's order.
  std::vector<std::vector<float>> Run();
  // Copies input_nhwc (the layout of input()) into input() and runs.
  std::vector<std::vector<float>> Run(const float* input_nhwc);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagecap
