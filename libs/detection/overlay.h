#pragma once
// Drawing 2D joints on images for overlays (PNG contact sheets, debugging).
// Positions in image pixels (joint_detector.h); joints with confidence 0 are
// skipped. Draws in place on a CV_8UC3 image.

#include <opencv2/core.hpp>

#include "detection/joint_detector.h"

namespace stagecap {

// Dots at the joints and lines along the canonical skeleton's bones.
void DrawJoints(cv::Mat& image, const std::array<Joint2d, kNumCanonicalJoints>& joints,
                const cv::Scalar& bgr, int radius_px = 4);
void DrawRoi(cv::Mat& image, const PersonRoi& roi, const cv::Scalar& bgr);

}  // namespace stagecap
