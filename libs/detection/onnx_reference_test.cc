// The converted ONNX models, run by OpenCV DNN, against the numpy reference
// interpreter of the original TFLite graphs (tools/models/make_reference.py):
// the reference's input and outputs are stored next to the models by the
// build's detection_models step.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>

#include <catch2/catch.hpp>
#include <opencv2/dnn.hpp>

#include "detection/reference_blobs_test_util.h"

TEST_CASE("converted BlazePose models agree with the TFLite reference to 1e-3") {
  const std::filesystem::path dir = STAGECAP_MODEL_DIR_FOR_TESTS;
  auto model = GENERATE(as<std::string>{}, "pose_landmark_lite", "pose_landmark_full",
                        "pose_landmark_heavy", "pose_detection");
  const auto onnx = dir / (model + ".onnx");
  const auto ref = dir / (model + ".ref");
  if (!std::filesystem::exists(onnx) || !std::filesystem::exists(ref)) {
    std::cout << "SKIPPED: " << onnx << " or its .ref is absent (detection_models step did not "
              << "run or npm was unreachable)\n";
    return;
  }
  auto blobs = stagecap::ReadReferenceBlobs(ref);
  cv::dnn::Net net = cv::dnn::readNetFromONNX(onnx.string());
  net.setInput(blobs.at("input"));
  std::vector<cv::Mat> outs;
  const std::vector<std::string> names = {"Identity", "Identity_1"};
  net.forward(outs, names);
  for (std::size_t i = 0; i < names.size(); ++i) {
    const cv::Mat expected = blobs.at(names[i]).reshape(1, 1);
    const cv::Mat actual = outs[i].reshape(1, 1);
    REQUIRE(actual.total() == expected.total());
    double max_ref = 0, max_diff = 0;
    cv::minMaxLoc(cv::abs(expected), nullptr, &max_ref);
    cv::minMaxLoc(cv::abs(actual - expected), nullptr, &max_diff);
    // Relative to the output's range (landmarks are crop pixels, 0..256).
    const double scale = std::max(1.0, max_ref);
    std::cout << model << " " << names[i] << ": max |opencv - reference| = " << max_diff
              << " (range " << max_ref << ", relative " << max_diff / scale << ")\n";
    CHECK(max_diff / scale <= 1e-3);
    CHECK(std::isfinite(max_diff));
  }
}
