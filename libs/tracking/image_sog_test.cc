#include "tracking/image_sog.h"

#include <catch2/catch.hpp>
#include <opencv2/imgproc.hpp>

namespace stagecap {
namespace {

TEST_CASE("label SoG: leaves tile the foreground exactly with the right labels") {
  cv::Mat labels(120, 160, CV_8U, cv::Scalar(0));
  cv::rectangle(labels, cv::Rect(10, 13, 50, 37), cv::Scalar(3), cv::FILLED);
  cv::circle(labels, {100, 70}, 25, cv::Scalar(1), cv::FILLED);
  cv::rectangle(labels, cv::Rect(90, 60, 7, 9), cv::Scalar(5), cv::FILLED);
  ImageSogOptions o;
  o.min_size_px = 1;
  const auto sog = BuildLabelSog(labels, cv::Rect(0, 0, 160, 120), o);
  // sigma = 0.5 x side: the leaf area is (2 sigma)^2; leaves of one label
  // add up to that label's pixel count.
  double area[6] = {0};
  for (const ImageGaussian& g : sog) {
    const double side = 2 * g.sigma_px;
    area[g.label] += side * side;
    // Every leaf is homogeneous at min size 1: its centre pixel has its label.
    CHECK(labels.at<std::uint8_t>(static_cast<int>(g.mean_px.y()),
                                  static_cast<int>(g.mean_px.x())) == g.label);
  }
  CHECK(area[0] == 0);  // background dropped
  for (int l : {1, 3, 5}) CHECK(area[l] == Approx(cv::countNonZero(labels == l)));
  // Big homogeneous regions get big leaves: far fewer leaves than pixels.
  CHECK(sog.size() < 600);
  // With 2 px leaves, mixed 2x2 blocks take their majority label.
  const auto coarse = BuildLabelSog(labels, cv::Rect(0, 0, 160, 120));
  CHECK(coarse.size() < sog.size());
  // Only the ROI is decomposed.
  const auto part = BuildLabelSog(labels, cv::Rect(0, 0, 64, 64), o);
  for (const auto& g : part) CHECK(g.label == 3);
}

TEST_CASE("colour SoG: flat regions give root blocks, edges give small leaves") {
  cv::Mat image(64, 64, CV_8UC3, cv::Scalar(40, 90, 200));
  cv::rectangle(image, cv::Rect(0, 0, 64, 32), cv::Scalar(200, 60, 30), cv::FILLED);
  ImageSogOptions o;
  o.max_size_px = 16;
  const auto sog = BuildColorSog(image, cv::Rect(0, 0, 64, 64), o);
  CHECK(sog.size() == 16);  // the edge is on a block boundary: 4 x 4 roots, no split
  for (const auto& g : sog) {
    const bool top = g.mean_px.y() < 32;
    // Red channel, decoded from sRGB: 30 -> 0.0130, 200 -> 0.5776.
    CHECK(g.color.x() == Approx(top ? 0.012983 : 0.577580).epsilon(1e-4));
  }
  cv::rectangle(image, cv::Rect(0, 0, 64, 37), cv::Scalar(200, 60, 30), cv::FILLED);
  const auto split = BuildColorSog(image, cv::Rect(0, 0, 64, 64), o);
  CHECK(split.size() > 16);
  double area = 0;
  for (const auto& g : split) area += 4 * g.sigma_px * g.sigma_px;
  CHECK(area == Approx(64 * 64));  // the colour SoG keeps every leaf
}

}  // namespace
}  // namespace stagecap
