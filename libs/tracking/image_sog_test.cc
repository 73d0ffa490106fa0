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

// The quad-tree read from one integral image per label (the definition):
// a block is a leaf when one label fills it, or when it reaches min_size_px
// (its majority label, the lowest on ties); depth-first, the last pushed
// child first.
std::vector<ImageGaussian> ReferenceLabelSog(const cv::Mat& labels, const cv::Rect& roi_in,
                                             const ImageSogOptions& o) {
  const cv::Rect roi = roi_in & cv::Rect(0, 0, labels.cols, labels.rows);
  std::vector<ImageGaussian> out;
  if (roi.area() == 0) return out;
  std::vector<cv::Mat> integral(256);
  for (int l = 0; l < 256; ++l) cv::integral(labels(roi) == l, integral[l], CV_64F);
  struct Block {
    int x0, y0, size;
  };
  std::vector<Block> stack;
  for (int y = roi.y; y < roi.br().y; y += o.max_size_px)
    for (int x = roi.x; x < roi.br().x; x += o.max_size_px) stack.push_back({x, y, o.max_size_px});
  while (!stack.empty()) {
    const Block b = stack.back();
    stack.pop_back();
    const int x1 = std::min(b.x0 + b.size, roi.br().x), y1 = std::min(b.y0 + b.size, roi.br().y);
    if (x1 <= b.x0 || y1 <= b.y0) continue;
    const int rx0 = b.x0 - roi.x, ry0 = b.y0 - roi.y, rx1 = x1 - roi.x, ry1 = y1 - roi.y;
    int best = 0;
    double best_count = -1;
    for (int l = 0; l < 256; ++l) {
      const cv::Mat& I = integral[l];
      const double c = I.at<double>(ry1, rx1) - I.at<double>(ry0, rx1) - I.at<double>(ry1, rx0) +
                       I.at<double>(ry0, rx0);
      if (c > best_count) {
        best_count = c;
        best = l;
      }
    }
    const bool forced = b.size <= o.min_size_px;
    if (best_count < 255.0 * (x1 - b.x0) * (y1 - b.y0) && !forced) {
      const int h = b.size / 2;
      stack.push_back({b.x0, b.y0, h});
      stack.push_back({b.x0 + h, b.y0, h});
      stack.push_back({b.x0, b.y0 + h, h});
      stack.push_back({b.x0 + h, b.y0 + h, h});
      continue;
    }
    if (best == 0) continue;
    ImageGaussian g;
    g.mean_px = Eigen::Vector2d(0.5 * (b.x0 + x1) - 0.5, 0.5 * (b.y0 + y1) - 0.5);
    g.sigma_px = o.sigma_scale * std::sqrt(static_cast<double>((x1 - b.x0) * (y1 - b.y0)));
    g.label = static_cast<std::uint8_t>(best);
    out.push_back(g);
  }
  return out;
}

TEST_CASE("label SoG: the same leaves, in the same order, as the quad-tree's definition") {
  cv::RNG rng(5);
  int leaves = 0;
  for (int trial = 0; trial < 24; ++trial) {
    // Blobs of labels 0..5 with ragged, noisy edges (mixed small blocks).
    cv::Mat labels(97 + trial % 5, 131 + trial % 7, CV_8U, cv::Scalar(0));
    for (int k = 0; k < 8; ++k) {
      cv::ellipse(labels, cv::Point(rng.uniform(0, labels.cols), rng.uniform(0, labels.rows)),
                  cv::Size(rng.uniform(3, 30), rng.uniform(3, 30)), rng.uniform(0.0, 180.0), 0,
                  360, cv::Scalar(rng.uniform(1, 6)), cv::FILLED);
    }
    for (int k = 0; k < 300; ++k)
      labels.at<std::uint8_t>(rng.uniform(0, labels.rows), rng.uniform(0, labels.cols)) =
          static_cast<std::uint8_t>(rng.uniform(0, 6));
    ImageSogOptions o;
    o.min_size_px = 1 + trial % 5;  // 1 .. 5: cells of 1, 2, 2, 4, 4 px
    o.max_size_px = trial % 2 == 0 ? 32 : 16;
    const cv::Rect roi(rng.uniform(-10, 20), rng.uniform(-10, 20), rng.uniform(40, 140),
                       rng.uniform(30, 110));
    const auto got = BuildLabelSog(labels, roi, o), want = ReferenceLabelSog(labels, roi, o);
    REQUIRE(got.size() == want.size());
    for (size_t i = 0; i < got.size(); ++i) {
      CHECK(got[i].mean_px == want[i].mean_px);
      CHECK(got[i].sigma_px == want[i].sigma_px);
      CHECK(got[i].label == want[i].label);
    }
    leaves += static_cast<int>(got.size());
  }
  CHECK(leaves > 1000);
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
