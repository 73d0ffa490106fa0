#include "detection/file_detector.h"

#include <algorithm>
#include <map>

#include <fmt/format.h>

namespace stagecap {

FileDetector::FileDetector(const std::vector<std::filesystem::path>& pose_files) {
  std::vector<std::vector<PoseFrame>> per_camera;
  for (const auto& path : pose_files) {
    try {
      per_camera.push_back(ReadPoseFile(path));
    } catch (const std::exception& e) {
      throw DetectorError(fmt::format("recorded detections '{}': {}", path.string(), e.what()));
    }
  }
  Index(std::move(per_camera));
}

FileDetector::FileDetector(std::vector<std::vector<PoseFrame>> per_camera) {
  Index(std::move(per_camera));
}

void FileDetector::Index(std::vector<std::vector<PoseFrame>> per_camera) {
  frames_.clear();
  for (auto& frames : per_camera) {
    std::vector<PoseFrame> indexed;
    for (auto& f : frames) {
      if (f.frame < 0) continue;
      if (static_cast<std::size_t>(f.frame) >= indexed.size()) indexed.resize(f.frame + 1);
      indexed[f.frame] = std::move(f);
    }
    frames_.push_back(std::move(indexed));
  }
}

JointDetection FileDetector::Detect(const DetectionRequest& request) {
  if (request.camera < 0 || request.camera >= num_cameras() || request.frame < 0 ||
      static_cast<std::size_t>(request.frame) >= frames_[request.camera].size()) {
    return {};
  }
  return FromPoseFrame(frames_[request.camera][request.frame]);
}

std::array<Joint2d, kNumCanonicalJoints> CanonicalFromOpenPose(
    const std::vector<Keypoint2d>& keypoints, KeypointLayout layout) {
  const auto& names = KeypointNames(layout);
  std::map<std::string, Joint2d> by_name;
  for (std::size_t i = 0; i < names.size() && i < keypoints.size(); ++i) {
    by_name[names[i]] = {keypoints[i].uv, keypoints[i].confidence};
  }
  auto get = [&](const char* name) {
    auto it = by_name.find(name);
    return it == by_name.end() ? Joint2d{} : it->second;
  };
  auto mix = [](const Joint2d& a, const Joint2d& b, double t) {
    return Joint2d{(1 - t) * a.uv_px + t * b.uv_px, std::min(a.confidence, b.confidence)};
  };
  const Joint2d pelvis =
      get("MidHip").confidence > 0 ? get("MidHip") : mix(get("LHip"), get("RHip"), 0.5);
  // BODY_25B's "Neck" is the upper neck, not the mid-shoulder point.
  const Joint2d neck = layout == KeypointLayout::kBody25 && get("Neck").confidence > 0
                           ? get("Neck")
                           : mix(get("LShoulder"), get("RShoulder"), 0.5);
  std::array<Joint2d, kNumCanonicalJoints> j{};
  auto set = [&](CanonicalJoint c, const Joint2d& v) { j[static_cast<int>(c)] = v; };
  set(CanonicalJoint::kPelvis, pelvis);
  set(CanonicalJoint::kSpine, mix(pelvis, neck, 1.0 / 3));
  set(CanonicalJoint::kChest, mix(pelvis, neck, 2.0 / 3));
  set(CanonicalJoint::kNeck, neck);
  set(CanonicalJoint::kHead, mix(get("LEar"), get("REar"), 0.5));
  set(CanonicalJoint::kLShoulder, get("LShoulder"));
  set(CanonicalJoint::kLElbow, get("LElbow"));
  set(CanonicalJoint::kLWrist, get("LWrist"));
  set(CanonicalJoint::kRShoulder, get("RShoulder"));
  set(CanonicalJoint::kRElbow, get("RElbow"));
  set(CanonicalJoint::kRWrist, get("RWrist"));
  set(CanonicalJoint::kLHip, get("LHip"));
  set(CanonicalJoint::kLKnee, get("LKnee"));
  set(CanonicalJoint::kLAnkle, get("LAnkle"));
  set(CanonicalJoint::kLToe, get("LBigToe"));
  set(CanonicalJoint::kRHip, get("RHip"));
  set(CanonicalJoint::kRKnee, get("RKnee"));
  set(CanonicalJoint::kRAnkle, get("RAnkle"));
  set(CanonicalJoint::kRToe, get("RBigToe"));
  for (auto& v : j) {
    if (v.confidence <= 0) v = Joint2d{};
  }
  return j;
}

}  // namespace stagecap
