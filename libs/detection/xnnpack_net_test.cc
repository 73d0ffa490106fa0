#include "detection/xnnpack_net.h"

#include <filesystem>
#include <fstream>
#include <iostream>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include "detection/reference_blobs_test_util.h"

namespace stagecap {
namespace {

const std::filesystem::path kModelDir = STAGECAP_MODEL_DIR_FOR_TESTS;

bool ModelPresent(const std::filesystem::path& p) {
  if (std::filesystem::exists(p)) return true;
  std::cout << "SKIPPED: " << p << " absent (detection_models step did not run or npm was "
            << "unreachable)\n";
  return false;
}

// The same network and input through OpenCV's DNN module (the runtime of
// the conversion tests) and through XNNPACK: the same outputs within float
// rounding, for the landmark variants it runs.
TEST_CASE("XnnpackNet runs the BlazePose landmark models as OpenCV DNN does") {
  for (const char* name : {"pose_landmark_lite.onnx", "pose_landmark_full.onnx"}) {
    const std::filesystem::path path = kModelDir / name;
    if (!ModelPresent(path)) continue;
    INFO(name);
    XnnpackNet net(path, {"Identity", "Identity_1"});
    REQUIRE(net.input_channels() == 3);
    const int H = net.input_height(), W = net.input_width();
    // A smooth image with structure (random noise would leave the net's
    // presence near 0 and the landmarks meaningless, still a valid check).
    cv::Mat nhwc(H, W, CV_32FC3);
    cv::RNG rng(7);
    rng.fill(nhwc, cv::RNG::UNIFORM, 0.0, 1.0);
    cv::dnn::Net ref = cv::dnn::readNetFromONNX(path.string());
    ref.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    ref.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    ref.setInput(cv::dnn::blobFromImage(nhwc, 1.0, cv::Size(), cv::Scalar(), false, false));
    std::vector<cv::Mat> want;
    ref.forward(want, std::vector<cv::String>{"Identity", "Identity_1"});
    const std::vector<std::vector<float>> got = net.Run(nhwc.ptr<float>());
    REQUIRE(got.size() == 2);
    for (int o = 0; o < 2; ++o) {
      REQUIRE(static_cast<size_t>(want[o].total()) == got[o].size());
      double max_abs = 0, max_diff = 0;
      const float* w = want[o].ptr<float>();
      for (size_t i = 0; i < got[o].size(); ++i) {
        max_abs = std::max(max_abs, static_cast<double>(std::abs(w[i])));
        max_diff = std::max(max_diff, static_cast<double>(std::abs(w[i] - got[o][i])));
      }
      INFO("output " << o << ": max |ref| " << max_abs << ", max difference " << max_diff);
      // Measured 4.5e-5 of the range (0.008 px of 184 for full's landmarks).
      CHECK(max_diff <= 2e-4 * std::max(1.0, max_abs));
    }
    // Reentrant over calls: the same input, the same outputs.
    CHECK(net.Run(nhwc.ptr<float>()) == got);
  }
}

// Against the original TFLite graphs (tools/models/make_reference.py's
// numpy interpreter, its input and outputs stored as <model>.ref): the bound
// the converted models meet on OpenCV DNN (onnx_reference_test.cc).
TEST_CASE("XnnpackNet agrees with the TFLite reference to 1e-3") {
  for (const char* model : {"pose_landmark_lite", "pose_landmark_full"}) {
    const std::filesystem::path onnx = kModelDir / (std::string(model) + ".onnx"),
                                ref = kModelDir / (std::string(model) + ".ref");
    if (!ModelPresent(onnx) || !ModelPresent(ref)) continue;
    INFO(model);
    auto blobs = ReadReferenceBlobs(ref);
    const cv::Mat& nchw = blobs.at("input");
    REQUIRE(nchw.dims == 4);
    const int C = nchw.size[1], H = nchw.size[2], W = nchw.size[3];
    XnnpackNet net(onnx, {"Identity", "Identity_1"});
    REQUIRE((net.input_channels() == C && net.input_height() == H && net.input_width() == W));
    std::vector<float> nhwc(static_cast<size_t>(C) * H * W);
    const float* src = nchw.ptr<float>();
    for (int c = 0; c < C; ++c)
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
          nhwc[(static_cast<size_t>(y) * W + x) * C + c] =
              src[(static_cast<size_t>(c) * H + y) * W + x];
    const auto got = net.Run(nhwc.data());
    int o = 0;
    for (const char* name : {"Identity", "Identity_1"}) {
      const cv::Mat expected = blobs.at(name).reshape(1, 1);
      REQUIRE(expected.total() == got[o].size());
      double max_ref = 0, max_diff = 0;
      for (size_t i = 0; i < got[o].size(); ++i) {
        const double e = expected.at<float>(0, static_cast<int>(i));
        max_ref = std::max(max_ref, std::abs(e));
        max_diff = std::max(max_diff, std::abs(e - got[o][i]));
      }
      std::cout << model << " " << name << ": max |xnnpack - reference| = " << max_diff
                << " (range " << max_ref << ")\n";
      CHECK(max_diff / std::max(1.0, max_ref) <= 1e-3);
      ++o;
    }
  }
}

TEST_CASE("XnnpackNet refuses what it cannot run, naming the file and the node") {
  CHECK_THROWS_WITH(XnnpackNet("/nonexistent/model.onnx", {"Identity"}),
                    Catch::Contains("/nonexistent/model.onnx"));
  const std::filesystem::path detector = kModelDir / "pose_detection.onnx";
  if (!ModelPresent(detector)) return;
  // The person detector uses Resize and Concat, outside the runner's ops.
  CHECK_THROWS_WITH(XnnpackNet(detector, {"Identity", "Identity_1"}),
                    Catch::Contains("pose_detection.onnx") && Catch::Contains("node"));
  CHECK_THROWS_WITH(XnnpackNet(kModelDir / "pose_landmark_lite.onnx", {"no_such_output"}),
                    Catch::Contains("no_such_output"));
}

}  // namespace
}  // namespace stagecap
