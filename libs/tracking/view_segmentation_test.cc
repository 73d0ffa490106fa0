#include "tracking/view_segmentation.h"

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

TEST_CASE("ROI labels round-trip through PNG and bad buffers are refused") {
  cv::Mat labels = cv::Mat::zeros(120, 160, CV_8U);
  const cv::Rect roi(30, 20, 50, 70);
  for (int y = roi.y; y < roi.br().y; ++y)
    for (int x = roi.x; x < roi.br().x; ++x) labels.at<std::uint8_t>(y, x) = (x / 7 + y / 5) % 9;
  const std::vector<unsigned char> png = EncodeRoiLabels(labels, roi);
  REQUIRE(!png.empty());
  CHECK(png.size() < static_cast<size_t>(roi.area()));  // runs compress
  cv::Mat back;
  REQUIRE(DecodeRoiLabels(png, labels.size(), roi, &back));
  CHECK(cv::countNonZero(back != labels) == 0);
  // An empty ROI: no bytes, an all-background map.
  CHECK(EncodeRoiLabels(labels, cv::Rect()).empty());
  REQUIRE(DecodeRoiLabels({}, labels.size(), cv::Rect(), &back));
  CHECK(cv::countNonZero(back) == 0);
  // Malformed: truncated bytes, a ROI of another size, a ROI outside the map,
  // a map too large, bytes for an empty ROI.
  std::vector<unsigned char> cut(png.begin(), png.begin() + png.size() / 2);
  CHECK_FALSE(DecodeRoiLabels(cut, labels.size(), roi, &back));
  CHECK_FALSE(DecodeRoiLabels(png, labels.size(), cv::Rect(30, 20, 51, 70), &back));
  CHECK_FALSE(DecodeRoiLabels(png, labels.size(), cv::Rect(130, 20, 50, 70), &back));
  CHECK_FALSE(DecodeRoiLabels(png, cv::Size(100000, 10), roi, &back));
  CHECK_FALSE(DecodeRoiLabels(png, labels.size(), cv::Rect(), &back));
  std::vector<unsigned char> junk(200, 0x42);
  CHECK_FALSE(DecodeRoiLabels(junk, labels.size(), roi, &back));
}

}  // namespace
}  // namespace stagecap
