#include "segmentation/features.h"

#include <algorithm>
#include <cmath>

#include "core/options.h"

namespace stagecap {

bool FeatureOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(min_value, 0.0f);
  STAGECAP_CHECK_OPTION_LT(min_value, 1.0f);
  return true;
}

namespace {

// Phi of one pixel (both entry points: the same floats).
inline void Feature(float b, float g, float r, float min_v, float* f0, float* f1, float* f2) {
  const float mx = std::max({r, g, b}), mn = std::min({r, g, b});
  if (mx < min_v || mx <= mn) {
    *f0 = *f1 = *f2 = 0.0f;
    return;
  }
  const float d = mx - mn;
  const float s = d / mx;
  // Hue angle via the atan2 of the opponent colour axes (continuous, no sectors).
  const float alpha = r - 0.5f * (g + b);
  const float beta = 0.8660254f * (g - b);
  const float norm = std::sqrt(alpha * alpha + beta * beta);
  *f0 = s * beta / norm;
  *f1 = s * alpha / norm;
  *f2 = s;
}

}  // namespace

cv::Mat ComputeFeatures(const cv::Mat& bgr, const FeatureOptions& o) {
  CV_Assert(bgr.type() == CV_8UC3);
  cv::Mat out(bgr.size(), CV_32FC3);
  const float min_v = o.min_value * 255.0f;
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    cv::Vec3f* f = out.ptr<cv::Vec3f>(y);
    for (int x = 0; x < bgr.cols; ++x)
      Feature(in[x][0], in[x][1], in[x][2], min_v, &f[x][0], &f[x][1], &f[x][2]);
  }
  return out;
}

void ComputeFeaturePlanes(const cv::Mat& bgr, const FeatureOptions& o, float* planes,
                          size_t plane_stride) {
  CV_Assert(bgr.type() == CV_8UC3 && plane_stride >= bgr.total());
  const float min_v = o.min_value * 255.0f;
  float* p0 = planes;
  float* p1 = planes + plane_stride;
  float* p2 = planes + 2 * plane_stride;
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    const size_t row = static_cast<size_t>(y) * bgr.cols;
    for (int x = 0; x < bgr.cols; ++x)
      Feature(in[x][0], in[x][1], in[x][2], min_v, &p0[row + x], &p1[row + x], &p2[row + x]);
  }
}

}  // namespace stagecap
