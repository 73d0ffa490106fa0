#include "segmentation/features.h"

#include <cmath>

#include "core/options.h"

namespace stagecap {

bool FeatureOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(min_value, 0.0f);
  STAGECAP_CHECK_OPTION_LT(min_value, 1.0f);
  return true;
}

cv::Mat ComputeFeatures(const cv::Mat& bgr, const FeatureOptions& o) {
  CV_Assert(bgr.type() == CV_8UC3);
  cv::Mat out(bgr.size(), CV_32FC3);
  const float min_v = o.min_value * 255.0f;
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    cv::Vec3f* f = out.ptr<cv::Vec3f>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const float b = in[x][0], g = in[x][1], r = in[x][2];
      const float mx = std::max({r, g, b}), mn = std::min({r, g, b});
      if (mx < min_v || mx <= mn) {
        f[x] = cv::Vec3f(0, 0, 0);
        continue;
      }
      const float d = mx - mn;
      const float s = d / mx;
      // Hue angle via the atan2 of the opponent colour axes (continuous, no sectors).
      const float alpha = r - 0.5f * (g + b);
      const float beta = 0.8660254f * (g - b);
      const float norm = std::sqrt(alpha * alpha + beta * beta);
      f[x] = cv::Vec3f(s * beta / norm, s * alpha / norm, s);
    }
  }
  return out;
}

}  // namespace stagecap
