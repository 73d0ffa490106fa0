#pragma once
// Brightness-invariant colour features (SPEC.md): Phi(x) = [sin h, cos h, s]
// from HSV, hue on the circle. Hue is undefined at low saturation, so the hue
// components are weighted by the saturation: Phi = [s sin h, s cos h, s]
// (greys collapse to the origin instead of taking a random hue). Both h and s
// are invariant to scaling RGB by a constant, i.e. to the brightness of
// white light; very dark pixels (V < min_value) carry no colour and map to 0.

#include <opencv2/core.hpp>

namespace stagecap {

struct FeatureOptions {
  float min_value = 8.0f / 255.0f;  // darker pixels get Phi = 0, [0, 1)
  bool Check() const;
};

// bgr: CV_8UC3. Returns CV_32FC3 of [s sin h, s cos h, s], s in [0, 1].
cv::Mat ComputeFeatures(const cv::Mat& bgr, const FeatureOptions& options = {});
// The same floats into three planes: component c of pixel (x, y) at
// planes[c * plane_stride + y * bgr.cols + x] (no intermediate image; the
// segmenter's layout). planes: 3 * plane_stride floats, plane_stride >=
// bgr.total(); not owned.
void ComputeFeaturePlanes(const cv::Mat& bgr, const FeatureOptions& options, float* planes,
                          size_t plane_stride);

}  // namespace stagecap
