#include "detection/joint_detector.h"

#include <string>

namespace stagecap {

PoseFrame ToPoseFrame(const JointDetection& detection, std::int64_t frame,
                      TimestampNs timestamp_ns) {
  PoseFrame pose;
  pose.frame = frame;
  pose.timestamp_ns = timestamp_ns;
  if (!detection.person_found) return pose;
  for (int j = 0; j < kNumCanonicalJoints; ++j) {
    const Joint2d& joint = detection.joints[j];
    if (joint.confidence <= 0) continue;
    pose.joints[std::string(kCanonicalJointNames[j])] =
        Eigen::Vector3d(joint.uv_px.x(), joint.uv_px.y(), joint.confidence);
  }
  return pose;
}

JointDetection FromPoseFrame(const PoseFrame& pose) {
  JointDetection detection;
  for (const auto& [name, value] : pose.joints) {
    auto j = CanonicalJointFromName(name);
    if (!j || value.z() <= 0) continue;
    detection.joints[static_cast<int>(*j)] = {value.head<2>(), std::min(value.z(), 1.0)};
    detection.person_found = true;
  }
  return detection;
}

JointDetection ViewTracker::Detect(DetectionRequest request) {
  if (!request.roi) request.roi = roi_;
  JointDetection result = detector_.Detect(request);
  roi_ = result.person_found ? result.next_roi : std::nullopt;
  return result;
}

}  // namespace stagecap
