#pragma once
// Recorded 2D detections as a detector backend: the per-camera joint files of
// a session (detections/<cam>.jsonl, or gt/joints2d/<cam>.jsonl), or OpenPose
// JSON folders mapped to the canonical joints. Detect() looks the request's
// camera and frame up; the image is ignored. Positions in image pixels,
// confidence [0, 1] (joint_detector.h). All files are read and validated at
// construction (DetectorError naming the file); a frame without a line, or
// a camera outside the range, gives person_found = false.

#include <filesystem>
#include <string>
#include <vector>

#include "detection/joint_detector.h"
#include "io/openpose.h"
#include "io/pose_jsonl.h"

namespace stagecap {

class FileDetector : public JointDetector {
 public:
  // One pose file per camera, in calibration order.
  explicit FileDetector(const std::vector<std::filesystem::path>& pose_files);
  // Per camera, frames indexed by their frame number.
  explicit FileDetector(std::vector<std::vector<PoseFrame>> per_camera);

  JointDetection Detect(const DetectionRequest& request) override;
  std::string Name() const override { return "file"; }
  int num_cameras() const { return static_cast<int>(frames_.size()); }

 private:
  void Index(std::vector<std::vector<PoseFrame>> per_camera);
  std::vector<std::vector<PoseFrame>> frames_;  // [camera][frame] (gaps: empty joints)
};

// Canonical joints from OpenPose BODY_25 / BODY_25B keypoints (pixels):
// pelvis = MidHip (BODY_25) or mid-hip, neck = Neck (BODY_25) or
// mid-shoulder (BODY_25B, whose Neck is the upper neck), head = mid-ear, toe = big toe; spine /
// chest at 1/3 and 2/3 from pelvis to neck. Missing sources (confidence 0) give confidence 0.
std::array<Joint2d, kNumCanonicalJoints> CanonicalFromOpenPose(
    const std::vector<Keypoint2d>& keypoints, KeypointLayout layout);

}  // namespace stagecap
