#include "detection/overlay.h"

#include <cmath>
#include <utility>

#include <opencv2/imgproc.hpp>

namespace stagecap {

void DrawJoints(cv::Mat& image, const std::array<Joint2d, kNumCanonicalJoints>& joints,
                const cv::Scalar& bgr, int radius_px) {
  using J = CanonicalJoint;
  static const std::pair<J, J> kBones[] = {
      {J::kPelvis, J::kSpine},  {J::kSpine, J::kChest},    {J::kChest, J::kNeck},
      {J::kNeck, J::kHead},     {J::kNeck, J::kLShoulder}, {J::kLShoulder, J::kLElbow},
      {J::kLElbow, J::kLWrist}, {J::kNeck, J::kRShoulder}, {J::kRShoulder, J::kRElbow},
      {J::kRElbow, J::kRWrist}, {J::kPelvis, J::kLHip},    {J::kLHip, J::kLKnee},
      {J::kLKnee, J::kLAnkle},  {J::kLAnkle, J::kLToe},    {J::kPelvis, J::kRHip},
      {J::kRHip, J::kRKnee},    {J::kRKnee, J::kRAnkle},   {J::kRAnkle, J::kRToe}};
  auto pt = [&](J j) {
    const auto& p = joints[static_cast<int>(j)].uv_px;
    return cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  };
  auto ok = [&](J j) { return joints[static_cast<int>(j)].confidence > 0; };
  for (const auto& [a, b] : kBones) {
    if (ok(a) && ok(b)) cv::line(image, pt(a), pt(b), bgr, 2, cv::LINE_AA);
  }
  for (int j = 0; j < kNumCanonicalJoints; ++j) {
    if (!ok(static_cast<J>(j))) continue;
    // Left joints filled, right joints hollow, so a left/right swap shows.
    const std::string_view name = kCanonicalJointNames[j];
    const int thickness = name.starts_with("r_") ? 2 : cv::FILLED;
    cv::circle(image, pt(static_cast<J>(j)), radius_px, bgr, thickness, cv::LINE_AA);
  }
  // Side letters at the wrists and ankles.
  for (J j : {J::kLWrist, J::kRWrist, J::kLAnkle, J::kRAnkle}) {
    if (!ok(j)) continue;
    const bool left = kCanonicalJointNames[static_cast<int>(j)].starts_with("l_");
    cv::putText(image, left ? "L" : "R", pt(j) + cv::Point(radius_px + 2, -radius_px - 2),
                cv::FONT_HERSHEY_SIMPLEX, 0.3 + 0.1 * radius_px, bgr, 2, cv::LINE_AA);
  }
}

void DrawRoi(cv::Mat& image, const PersonRoi& roi, const cv::Scalar& bgr) {
  const cv::RotatedRect r(
      cv::Point2f(static_cast<float>(roi.center_px.x()), static_cast<float>(roi.center_px.y())),
      cv::Size2f(static_cast<float>(roi.side_px), static_cast<float>(roi.side_px)),
      static_cast<float>(roi.rotation_rad * 180.0 / 3.14159265358979));
  cv::Point2f c[4];
  r.points(c);
  for (int i = 0; i < 4; ++i) cv::line(image, c[i], c[(i + 1) % 4], bgr, 1, cv::LINE_AA);
}

}  // namespace stagecap
